"""Fit uncertainty of a spline model: the coefficient covariance of its penalised,
monotone least-squares fit, and its propagation to torque and stiffness.

Why the fit's covariance and not a bootstrap over the sweeps: the rig measures each
chamber and pressure level with one up and one down sweep, and the two differ by the
hysteresis band, a systematic offset; resampling two sweeps measures that offset, not the
noise the fit averages out. A residual bootstrap would need a refit (a bound-constrained
solve per chamber) per replicate, hundreds of them. The fit is linear in the data once its
active set is fixed, so its covariance follows in one solve:

    Ĉ = G·AᵀW·y,   G = T_F (T_Fᵀ (AᵀWA + PᵀP) T_F)⁻¹ T_Fᵀ,   Cov Ĉ = σ² G AᵀWA Gᵀ

with A the tensor-product basis at the captures, W the robust fit's weights, P the
smoothness penalty's rows, T the monotone parametrisation (cumulative sums along p) and
T_F its columns whose bound is not active (a pressure step of exactly zero: the slack
region). σ² is the weighted residual variance over n − tr(A G AᵀW) degrees of freedom.
Without penalty or active bounds it is the linear family's σ²(AᵀWA)⁻¹. It holds while
the noise keeps the active set (tested: the covariance reproduces the coefficients from
the report's captures, and agrees with re-measurements of the virtual rig, see
benchmarks/results/studies.md).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import ConfigurationError
from ..model._limits import DEGREE
from ..model._spline_fit import SMOOTHING

__all__ = ["chamber_fit_covariance", "spline_value_jacobian"]


def _fit_report(model: Any) -> Any:
    report = getattr(model, "fit_report", None)
    if report is None or not hasattr(report, "chambers"):
        raise ConfigurationError("vertex_covariance needs a model fitted by recopt.fit "
                                 "(its fit report carries the captures the covariance is "
                                 "computed from); a model read from a file has none")
    return report


def _basis(model: Any, theta: np.ndarray, p: np.ndarray, nu_theta: int = 0) -> np.ndarray:
    """Rows Bⱼ(θ)·Nₖ(p) (or ∂θ Bⱼ · Nₖ) over all (j, k), k fastest, at the points."""
    from scipy.interpolate import NdBSpline

    nb_t = model.knots_theta.size - DEGREE - 1
    nb_p = model.knots_pressure.size - DEGREE - 1
    unit = np.eye(nb_t * nb_p).reshape(nb_t, nb_p, nb_t * nb_p)
    spl = NdBSpline((model.knots_theta, model.knots_pressure), unit, DEGREE)
    lo, hi = model.theta_range
    pts = np.stack([np.clip(theta, lo, hi), np.clip(p, *model.pressure_range)], -1)
    return np.asarray(spl(pts, nu=(nu_theta, 0)))


def _penalty(nb_t: int, nb_p: int, n_points: int) -> np.ndarray:
    d_t = np.diff(np.eye(nb_t), 2, axis=0)
    d_p = np.diff(np.eye(nb_p), 2, axis=0)
    pen = np.vstack([np.kron(d_t, np.eye(nb_p)), np.kron(np.eye(nb_t), d_p)])
    return math.sqrt(SMOOTHING * n_points) * pen


def chamber_fit_covariance(model: Any, chamber: int) -> tuple[np.ndarray, np.ndarray]:
    """Covariance of one chamber's flat coefficients (N·m², k fastest) and the coefficients
    the same linearised fit gives from the report's captures (N·m; equal to the model's
    when the linearisation is the fit's).

    Parameters
    ----------
    model : SplineModel
        A model fitted by ``recopt.fit(..., pressure_model="spline")``.
    chamber : {1, 2}
        The chamber.

    Returns
    -------
    covariance : ndarray, shape (n_coef, n_coef)
    coefficients : ndarray, shape (n_coef,)
    """
    report = _fit_report(model)
    fit = report.chambers[chamber - 1]
    coef = np.asarray(model.coefficients[chamber - 1], float)
    nb_t, nb_p = coef.shape
    A = _basis(model, np.asarray(fit.theta, float), np.asarray(fit.pressure, float))
    w = np.ones(A.shape[0]) if fit.weights is None else np.asarray(fit.weights, float)
    y = A @ coef.ravel() + np.asarray(fit.residual, float)
    P = _penalty(nb_t, nb_p, A.shape[0])
    AtWA = A.T @ (A * w[:, None])
    if report.monotone:
        T = np.kron(np.eye(nb_t), np.tril(np.ones((nb_p, nb_p))))
        step = np.diff(coef, axis=1)
        active = np.zeros((nb_t, nb_p), bool)
        active[:, 1:] = np.abs(step) <= 1e-12 * max(1.0, float(np.max(np.abs(coef))))
        T = T[:, ~active.ravel()]
    else:
        T = np.eye(nb_t * nb_p)
    M = T.T @ (AtWA + P.T @ P) @ T
    G = T @ np.linalg.solve(M, T.T)
    solved = G @ (A.T @ (w * y))
    resid = y - A @ solved
    edf = float(np.trace(G @ AtWA))
    sigma2 = float(np.sum(w * resid ** 2)) / max(A.shape[0] - edf, 1.0)
    return sigma2 * G @ AtWA @ G.T, solved


def spline_value_jacobian(model: Any, theta: np.ndarray, p1: np.ndarray,
                          p2: np.ndarray) -> np.ndarray:
    """∂[τ, K]/∂(coefficients of chamber 1, then of chamber 2) at the points, shape
    (n, 2, 2 · n_coef): the spline model is linear in its coefficients.

    Parameters
    ----------
    model : SplineModel
        The model.
    theta : ndarray
        Angles in rad.
    p1, p2 : ndarray
        Pressures in bar.
    """
    th = np.asarray(theta, float).ravel()
    a, b = (np.broadcast_to(np.asarray(v, float), th.shape).ravel() for v in (p1, p2))
    half = 0.5 if model.passive == "once" else 0.0
    zero = np.zeros_like(th)
    rows = []
    for nu, sign in ((0, 1.0), (1, -1.0)):  # τ, then K = −∂τ/∂θ
        base = _basis(model, th, zero, nu)
        one = -_basis(model, th, a, nu) + half * base
        two = _basis(model, th, b, nu) - half * base
        rows.append(sign * np.concatenate([one, two], axis=1))
    return np.stack(rows, 1)
