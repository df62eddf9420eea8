"""The spline family's basis, shared by its fit and the cross-validation that picks its
knots: knots at quantiles, the full knot vectors, the tensor-product design matrix and the
smoothness penalty."""

from __future__ import annotations

import math

import numpy as np

from ._limits import DEGREE
from ._spline_limits import checked_knot_vector

__all__ = ["SMOOTHING", "design_matrix", "full_knot_vector", "full_knot_vectors",
           "quantile_knots",
           "smoothness_rows"]

#: Weight of the smoothness penalty: SMOOTHING · n · ‖D C‖² with D the second differences
#: of the coefficients along θ and along p (N·m², n the captures). It decides the
#: coefficients the data leave free (basis functions with no capture under them), keeping
#: them smooth instead of arbitrary, and barely touches the rest.
SMOOTHING = 1e-4


def quantile_knots(values: np.ndarray, n: int) -> np.ndarray:
    """``n`` interior knots at quantiles of the distinct ``values``."""
    if n <= 0:
        return np.zeros(0)
    q = np.quantile(np.unique(values), np.linspace(0, 1, n + 2)[1:-1])
    return np.unique(q)


def full_knot_vectors(inner_t: np.ndarray, inner_p: np.ndarray, lo: float, hi: float,
                      p_lo: float, p_hi: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The full knot vectors in θ on [lo, hi] and in p on [0, p_top] (``DEGREE + 1``
    repeated end knots, the interior knots inside), checked, and p_top (bar)."""
    p_top = max(p_hi, p_lo + 1e-9)
    return (full_knot_vector(inner_t, lo, hi, "knots_theta"),
            full_knot_vector(inner_p, 0.0, p_top, "knots_pressure"), p_top)


def full_knot_vector(inner: np.ndarray, lo: float, hi: float, name: str) -> np.ndarray:
    """One direction's full knot vector on [lo, hi]: ``DEGREE + 1`` repeated end knots
    and the interior knots strictly inside, checked (``name`` for the message)."""
    return checked_knot_vector(np.r_[[lo] * (DEGREE + 1), inner[(inner > lo) & (inner < hi)],
                                     [hi] * (DEGREE + 1)], name)


def design_matrix(theta: np.ndarray, p: np.ndarray, tt: np.ndarray, tp: np.ndarray,
                  theta_range: tuple[float, float], p_top: float) -> np.ndarray:
    """Rows Bⱼ(θ)·Nₖ(p) over all (j, k), k fastest: the tensor-product basis at the
    captures (clamped into the knots' span). Each direction's basis is evaluated once per
    distinct value (a rig's map repeats each angle and pressure many times)."""
    from scipy.interpolate import BSpline

    lo, hi = theta_range
    th_u, th_i = np.unique(np.clip(theta, lo, hi), return_inverse=True)
    p_u, p_i = np.unique(np.clip(p, 0.0, p_top), return_inverse=True)
    bt = BSpline.design_matrix(th_u, tt, DEGREE).toarray()[th_i]
    bp = BSpline.design_matrix(p_u, tp, DEGREE).toarray()[p_i]
    return np.asarray((bt[:, :, None] * bp[:, None, :]).reshape(theta.size, -1))


def smoothness_rows(nb_t: int, nb_p: int, n_points: int) -> np.ndarray:
    """The smoothness penalty's rows: second differences of the coefficients along θ and
    along p, weighted by √(SMOOTHING · n_points)."""
    d_t = np.diff(np.eye(nb_t), 2, axis=0)
    d_p = np.diff(np.eye(nb_p), 2, axis=0)
    pen = np.vstack([np.kron(d_t, np.eye(nb_p)), np.kron(np.eye(nb_t), d_p)])
    return math.sqrt(SMOOTHING * n_points) * pen
