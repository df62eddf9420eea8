"""Per-chamber least-squares fit of the polynomial torque model (seed §3.3, Eqs. 4–7)."""

from __future__ import annotations

import datetime as _dt
import math
import os
import warnings
from dataclasses import dataclass
from typing import Literal, overload

import numpy as np

from ..data import TorqueMap
from ..errors import FitWarning, ModelError, TorqueMapError
from ._model import MAX_COEFFICIENTS, PASSIVE_MODES, RECModel
from ._robust import Downweighted, fit_quality, reweighted, robust_scale
from ._schema import saveable_text
from ._spline import SplineModel, fit_spline

__all__ = ["ChamberFit", "FitReport", "fit"]

#: A chamber's R² below this gives a FitWarning (the virtual sREC fits to 0.9999).
R2_WARN = 0.98
#: A residual farther than this many robust standard deviations (1.4826·MAD) from the
#: median is an outlier (for Gaussian noise one point in 10¹⁵ lies that far).
OUTLIER_Z = 8.0
#: A condition number of the scaled design matrix above this gives a FitWarning: the
#: coefficients then lose ≥ 8 of their 16 digits to round-off and noise.
CONDITION_WARN = 1e8
#: What no torque map of a pneumatic or hydraulic REC actuator holds: beyond these the fit
#: refuses the data (N·m, bar, rad of angle span).
TORQUE_LIMIT = 1e5
PRESSURE_LIMIT = 1e3
#: Largest pressure (bar) a pneumatic map may hold before the semantic checks take its
#: pressures for kPa or psi written as bar (industrial supplies are ≤ 10 bar).
PRESSURE_UNIT_LIMIT = 16.0
#: Largest torque (N·m) a map may hold before the semantic checks take its torques for
#: N·mm or N·cm written as N·m (pneumatic REC and muscle joints reach tens of N·m; the
#: refusal without override is at TORQUE_LIMIT).
TORQUE_UNIT_LIMIT = 1000.0
#: A map whose lowest pressure, in each chamber, is at least this (bar) has no capture of
#: the vented chamber near 0 bar gauge: the semantic checks take it for absolute pressures
#: (a vented chamber reads ≈ 1.013 bar absolute).
ABSOLUTE_PRESSURE_FLOOR = 0.8
#: Atmospheric pressure, bar (the offset between absolute and gauge readings).
ATMOSPHERE_BAR = 1.01325
#: Angle spans (deg) outside which the semantic checks take the angles for radians written
#: as degrees (below 2π = 6.28: any span up to a full turn, in radians, read as degrees)
#: or for degrees given as radians (above 180: an antagonistic joint's range is under
#: half a turn).
ANGLE_SPAN_UNIT_LIMITS = (2 * math.pi, 180.0)


@dataclass(frozen=True)
class ChamberFit(Downweighted):
    """How well one chamber's polynomial fits its (sweep-averaged) map.

    Attributes
    ----------
    chamber : int
        1 or 2.
    n_points : int
        Number of averaged captures fitted.
    rmse : float
        Root-mean-square residual, N·m.
    max_error : float
        Largest absolute residual, N·m.
    r2 : float
        Coefficient of determination.
    alpha_stderr, beta_stderr : ndarray
        Standard errors of the α and β coefficients (scaled angle), N·m/bar and N·m.
    covariance : ndarray
        Covariance of all coefficients, ordered α then β (scaled angle).
    theta, pressure, residual : ndarray
        Angle (rad), pressure (bar) and residual measured − fitted (N·m) of each point.
    condition_scaled, condition_rad, condition_deg : float
        2-norm condition number of the design matrix with the scaled angle x ∈ [−1, 1], with
        θ in rad, and with θ in degrees.
    weights : ndarray
        The robust fit's weight of each point in [0, 1] (all 1 for a plain least-squares
        fit); ``rmse`` and ``r2`` are weighted by them, ``max_error`` is over all points.
    robust_sigma : float
        Robust standard deviation of the residuals (:func:`robust_scale`), N·m.
    """

    chamber: int
    n_points: int
    rmse: float
    max_error: float
    r2: float
    alpha_stderr: np.ndarray
    beta_stderr: np.ndarray
    covariance: np.ndarray
    theta: np.ndarray
    pressure: np.ndarray
    residual: np.ndarray
    condition_scaled: float
    condition_rad: float
    condition_deg: float
    weights: np.ndarray | None = None
    robust_sigma: float = math.nan


@dataclass(frozen=True)
class BandFit:
    """How well one chamber's hysteresis band ``h = a(x) p + b(x)`` fits the half gaps
    between its down and up sweeps (``TorqueMap.hysteresis``).

    Attributes
    ----------
    chamber : int
        1 or 2.
    n_points : int
        Points measured in both sweeps.
    rmse, max_error : float
        Root-mean-square and largest absolute residual, N·m.
    mean_half_gap : float
        Mean measured half gap, N·m (the band's typical amplitude).
    theta, pressure, residual : ndarray
        Angle (rad), pressure (bar) and residual measured − fitted half gap (N·m).
    """

    chamber: int
    n_points: int
    rmse: float
    max_error: float
    mean_half_gap: float
    theta: np.ndarray
    pressure: np.ndarray
    residual: np.ndarray


@dataclass(frozen=True)
class FitReport:
    """Fit quality of both chambers; ``chambers[0]`` is chamber 1; ``band`` the hysteresis
    band's fits (``hysteresis=True``) or None."""

    chambers: tuple[ChamberFit, ChamberFit]
    alpha_degree: int
    beta_degree: int
    band: tuple[BandFit, BandFit] | None = None
    band_degrees: tuple[int, int] | None = None

    def summary(self) -> dict[str, dict[str, float]]:
        """Per chamber RMSE, max error (N·m), R² and condition numbers (and the band's
        RMSE, max error and mean half gap, N·m), as plain floats."""
        out = self._chamber_summary()
        for b in self.band or ():
            out[f"chamber{b.chamber}"].update(band_rmse_nm=b.rmse, band_max_error_nm=b.max_error,
                                               band_mean_half_gap_nm=b.mean_half_gap)
        return out

    def _chamber_summary(self) -> dict[str, dict[str, float]]:
        return {
            f"chamber{c.chamber}": {
                "n_points": c.n_points,
                "rmse_nm": c.rmse,
                "max_error_nm": c.max_error,
                "r2": c.r2,
                "condition_scaled": c.condition_scaled,
                "condition_rad": c.condition_rad,
                "condition_deg": c.condition_deg,
            }
            for c in self.chambers
        }


def design_matrix(x: np.ndarray, p: np.ndarray, alpha_degree: int, beta_degree: int) -> np.ndarray:
    """Columns ``x^j p`` (j ≤ alpha_degree) then ``x^k`` (k ≤ beta_degree), seed Eq. 7."""
    va = np.vander(x, alpha_degree + 1, increasing=True)
    vb = np.vander(x, beta_degree + 1, increasing=True)
    return np.hstack([va * p[:, None], vb])


@overload
def fit(torque_map: TorqueMap | str | os.PathLike[str], alpha_degree: int = ...,
        beta_degree: int = ...,
        passive: str = ..., *, extrapolation: str = ..., source_name: str | None = ...,
        pressure_model: Literal["linear"] = ..., knots: None = ...,
        monotone: bool = ..., hysteresis: bool = ...,
        band_degrees: tuple[int, int] = ..., check_semantics: bool = ...,
        robust: bool = ...) -> RECModel: ...


@overload
def fit(torque_map: TorqueMap | str | os.PathLike[str], alpha_degree: int = ...,
        beta_degree: int = ...,
        passive: str = ..., *, extrapolation: str = ..., source_name: str | None = ...,
        pressure_model: Literal["spline"], knots: tuple[int, int] | None = ...,
        monotone: bool = ..., hysteresis: Literal[False] = ...,
        band_degrees: tuple[int, int] = ..., check_semantics: bool = ...,
        robust: bool = ...) -> SplineModel: ...


@overload
def fit(torque_map: TorqueMap | str | os.PathLike[str], alpha_degree: int = ...,
        beta_degree: int = ...,
        passive: str = ..., *, extrapolation: str = ..., source_name: str | None = ...,
        pressure_model: str = ..., knots: tuple[int, int] | None = ...,
        monotone: bool = ..., hysteresis: bool = ...,
        band_degrees: tuple[int, int] = ...,
        check_semantics: bool = ..., robust: bool = ...) -> RECModel | SplineModel: ...


def fit(
    torque_map: TorqueMap | str | os.PathLike[str],
    alpha_degree: int = 4,
    beta_degree: int = 5,
    passive: str = "once",
    *,
    extrapolation: str = "raise",
    source_name: str | None = None,
    pressure_model: str = "linear",
    knots: tuple[int, int] | None = None,
    monotone: bool = True,
    hysteresis: bool = False,
    band_degrees: tuple[int, int] = (2, 2),
    check_semantics: bool = True,
    robust: bool = True,
) -> RECModel | SplineModel:
    r"""Fit ``τᵢ = αᵢ(θ) pᵢ + βᵢ(θ)`` to each chamber's map by linear least squares
    (``pressure_model="linear"``, the default, the seed's model), or a cubic B-spline in
    angle and pressure per chamber (``"spline"``, see :func:`recopt.model.fit_spline`).

    Up and down sweeps are averaged first (seed §2.1: the average cancels friction). Each
    chamber is fitted on its own (seed Eq. 7) with ``scipy.linalg.lstsq``, in the scaled
    angle ``x = (θ − θ_mid)/θ_half`` that maps the measured range onto [−1, 1].

    Why scaled: with θ in degrees the column θ⁵ reaches 45⁵ ≈ 1.8·10⁸ while the constant
    column is 1. On the default virtual-rig map (0–45°, 0–6 bar) the design matrix has a
    2-norm condition number of 4.7·10⁸ with θ in degrees, 2.6·10⁴ in rad (θ < 1 makes the
    high powers tiny instead) and 1.5·10² in the scaled angle. Each report keeps all three
    (:class:`ChamberFit`), measured on the data at hand.

    Robust by default (``robust=True``): a capture whose residual lies more than
    ``ROBUST_Z`` = 8 robust standard deviations (:func:`robust_scale`) from the median — a spike, a
    mistyped value — is down-weighted by Huber's weight ``ROBUST_Z / z`` (iteratively
    reweighted least squares), so a few spikes no longer bend the whole polynomial. A map
    without such captures is fitted by plain least squares, bit for bit; ``robust=False``
    always does that. The weights are in the report
    (:attr:`ChamberFit.weights`, :attr:`ChamberFit.downweighted`).

    Parameters
    ----------
    torque_map : TorqueMap or path
        Measured single-chamber maps of both chambers, or the path of a torque-map CSV
        (read with :meth:`TorqueMap.from_csv`).
    alpha_degree : int
        Degree of αᵢ (seed: 4).
    beta_degree : int
        Degree of βᵢ (seed: 5).
    passive : {"once", "paper"}
        How the passive torque enters the joint torque; see :class:`RECModel`.
    extrapolation : {"raise", "warn", "clamp"}
        The model's behaviour outside the measured angle range.
    source_name : str, optional
        Name of the data source recorded in the model's metadata (default: the map's
        ``source``).
    pressure_model : {"linear", "spline"}
        The model family: affine in each chamber's pressure (seed) or nonlinear in it.
    knots : (int, int), optional
        ``"spline"`` only: interior knots in angle and pressure (default from the data).
    monotone : bool
        ``"spline"`` only: impose that a chamber's torque does not fall with its own
        pressure.
    hysteresis : bool
        ``"linear"`` only: also fit each chamber's hysteresis band, half the gap between
        its down and up sweeps, as ``hᵢ = aᵢ(x) pᵢ + bᵢ(x)`` by least squares (the model's
        branches, see :class:`RECModel`). Needs both sweeps at every captured angle and
        pressure. The centre model is the same as without it, bit for bit.
    band_degrees : (int, int)
        Degrees of aᵢ and bᵢ of the band (default 2 and 2: friction changes slowly with
        angle; the fit report's band RMSE says whether that holds).
    check_semantics : bool
        Refuse maps whose physics is implausible (a chamber's torque falling with its own
        pressure: the sign-convention mistake; swapped chambers), see
        :func:`check_map_semantics`. False only for an actuator that really behaves so.
    robust : bool
        Down-weight outlying captures (Huber M-estimate, see above) in either family; False:
        plain least squares.

    Returns
    -------
    RECModel or SplineModel
        The model, valid over the measured angle range, with ``fit_report`` set and a fit
        summary in ``metadata``.

    Raises
    ------
    TorqueMapError
        If a chamber has fewer distinct angles or pressures than the degrees need, or its
        design matrix is rank-deficient.
    ModelError
        For invalid degrees, passive mode or ``robust``.
    TypeError
        If ``torque_map`` is neither a TorqueMap nor a path.
    """
    import scipy.linalg  # here, not at the top: loading a model needs no scipy

    if isinstance(torque_map, (str, os.PathLike)):
        torque_map = TorqueMap.from_csv(torque_map)
    elif not isinstance(torque_map, TorqueMap):
        raise TypeError(f"fit() takes a TorqueMap or the path of a torque-map CSV (str or "
                        f"os.PathLike), got {type(torque_map).__name__}")
    if not isinstance(robust, (bool, np.bool_)):
        raise ModelError(f"robust must be True or False, got {robust!r}")
    if pressure_model == "spline":
        if hysteresis:
            raise ModelError("hysteresis=True fits a band to the linear model; a spline model "
                             "has no hysteresis band yet (use pressure_model='linear')")
        if (alpha_degree, beta_degree) != (4, 5):
            raise ModelError("alpha_degree and beta_degree belong to the linear model; a "
                             "spline model's resolution is set by knots=(n_theta, n_p)")
        _check_plausible(torque_map, torque_map.source or "torque map")
        if check_semantics:
            check_map_semantics(torque_map, torque_map.source or "torque map")
        return fit_spline(torque_map, knots, passive, monotone=monotone,
                          extrapolation=extrapolation, source_name=source_name,
                          robust=bool(robust))
    if pressure_model != "linear":
        raise ModelError(f"pressure_model must be 'linear' or 'spline', got "
                         f"{pressure_model!r}")
    if knots is not None:
        raise ModelError("knots belong to pressure_model='spline'; the linear model's "
                         "resolution is set by alpha_degree and beta_degree")

    for name, d in (("alpha_degree", alpha_degree), ("beta_degree", beta_degree)):
        if isinstance(d, bool) or not isinstance(d, (int, np.integer)) or d < 0:
            raise ModelError(f"{name} must be a non-negative integer, got {d!r}")
        if d >= MAX_COEFFICIENTS:
            raise ModelError(f"{name} must be at most {MAX_COEFFICIENTS - 1}, got {d!r}")
    if passive not in PASSIVE_MODES:
        raise ModelError(f"passive must be one of {PASSIVE_MODES}, got {passive!r}")
    name = torque_map.source or "torque map"
    _check_plausible(torque_map, name)
    if check_semantics:
        check_map_semantics(torque_map, name)
    avg = torque_map.averaged()
    lo, hi = torque_map.theta_range
    if not hi > lo:
        spans = [(math.degrees(float(torque_map.theta[torque_map.rows(c)].min())),
                  math.degrees(float(torque_map.theta[torque_map.rows(c)].max())))
                 for c in (1, 2)]
        if spans[0][0] < spans[0][1] or spans[1][0] < spans[1][1]:
            raise TorqueMapError(
                f"{name}: chamber 1 covers {spans[0][0]:g}..{spans[0][1]:g} deg and chamber 2 "
                f"{spans[1][0]:g}..{spans[1][1]:g} deg; a model needs an angle range both "
                "chambers were measured on")
        raise TorqueMapError(f"{name}: all captures are at one angle; a fit needs a range")
    center, scale = 0.5 * (lo + hi), 0.5 * (hi - lo)
    coefs: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    reports = []
    need_angles = max(alpha_degree, beta_degree) + 1
    for c in (1, 2):
        idx = avg.rows(c)
        thetas, pressures = avg.distinct(c)
        if thetas.size < need_angles:
            raise TorqueMapError(
                f"{name}: chamber {c} has {thetas.size} distinct angle(s); alpha_degree="
                f"{alpha_degree} and beta_degree={beta_degree} need at least {need_angles}"
            )
        if pressures.size < 2:
            raise TorqueMapError(
                f"{name}: chamber {c} has {pressures.size} distinct pressure(s); separating "
                "alpha (slope in pressure) from beta needs at least 2"
            )
        theta, p, y = avg.theta[idx], avg.pressure[idx], avg.torque[idx]
        if np.ptp(y) == 0.0:
            raise TorqueMapError(
                f"{name}: every torque of chamber {c} is {float(y[0])!r} N·m; a constant "
                "cannot be a torque map (the chamber's torque must change with pressure)")
        x = (theta - center) / scale
        A = design_matrix(x, p, alpha_degree, beta_degree)
        n, k = A.shape
        sol, _, rank, sv = scipy.linalg.lstsq(A, y, lapack_driver="gelsd")
        if rank < k:
            raise TorqueMapError(
                f"{name}: chamber {c}: the captures do not determine all {k} coefficients "
                f"(design matrix rank {rank}); measure more angles at two or more pressures"
            )
        if n <= k:
            raise TorqueMapError(
                f"{name}: chamber {c} has {n} averaged captures for {k} coefficients; a fit "
                "with an error estimate needs more captures than coefficients")
        def solve(w: np.ndarray | None, A: np.ndarray = A, y: np.ndarray = y,
                  first: np.ndarray = sol) -> np.ndarray:
            if w is None:
                return first
            sw = np.sqrt(w)
            return np.asarray(scipy.linalg.lstsq(A * sw[:, None], y * sw,
                                                 lapack_driver="gelsd")[0])

        sol, weights = reweighted(solve, A, y, robust)
        coefs[c] = (sol[: alpha_degree + 1], sol[alpha_degree + 1:])
        resid = y - A @ sol
        rmse, r2, rss = fit_quality(y, resid, weights)
        sigma2 = rss / (n - k)
        # the plain fit's design matrix where no capture was down-weighted, unchanged
        A_w = A if np.all(weights == 1.0) else A * np.sqrt(weights)[:, None]
        # (AᵀWA)⁻¹ = V Σ⁻² Vᵀ from the SVD: non-negative variances even where AᵀA is too
        # ill-conditioned to invert directly
        _, s_vals, vt = np.linalg.svd(A_w, full_matrices=False)
        cov = sigma2 * (vt.T / s_vals**2) @ vt
        stderr = np.sqrt(np.diag(cov))
        reports.append(ChamberFit(
            chamber=c,
            n_points=n,
            rmse=rmse,
            max_error=float(np.max(np.abs(resid))),
            r2=r2,
            alpha_stderr=stderr[: alpha_degree + 1],
            beta_stderr=stderr[alpha_degree + 1:],
            covariance=cov,
            theta=theta,
            pressure=p,
            residual=resid,
            condition_scaled=float(sv[0] / sv[-1]),
            condition_rad=float(np.linalg.cond(design_matrix(theta, p, alpha_degree,
                                                             beta_degree))),
            condition_deg=float(np.linalg.cond(design_matrix(np.rad2deg(theta), p,
                                                             alpha_degree, beta_degree))),
            weights=weights,
            robust_sigma=robust_scale(resid)[1],
        ))
    band = bands = None
    if hysteresis:
        band, bands = _fit_band(torque_map, name, center, scale, band_degrees)
    report = FitReport((reports[0], reports[1]), alpha_degree, beta_degree, bands,
                       band_degrees if hysteresis else None)
    for ch in report.chambers:
        _warn_about(ch, name)
    from .._version import __version__

    model = RECModel(
        coefs[1][0], coefs[2][0], coefs[1][1], coefs[2][1], (lo, hi),
        center=center, scale=scale, passive=passive, extrapolation=extrapolation,
        metadata={
            "source": saveable_text(source_name or name),
            "fit_date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "recopt_version": __version__,
            "alpha_degree": alpha_degree,
            "beta_degree": beta_degree,
            # the pressures the affine map was fitted on: an Allocator warns beyond them
            "pressure_range_bar": [float(torque_map.pressure.min()),
                                   float(torque_map.pressure.max())],
            "fit": report.summary(),
            **({"band_degrees": list(band_degrees)} if hysteresis else {}),
        },
        band=band,
    )
    model.fit_report = report
    return model


def _fit_band(tm: TorqueMap, name: str, center: float, scale: float,
              degrees: tuple[int, int]) -> tuple[tuple, tuple[BandFit, BandFit]]:
    """Each chamber's half gap h = a(x)·p + b(x) by least squares; ((a1, a2, b1, b2), fits)."""
    import scipy.linalg

    try:
        da, db = (int(d) for d in degrees)
        if any(isinstance(d, bool) or int(d) != d for d in degrees):
            raise ValueError
    except (TypeError, ValueError):
        raise ModelError(f"band_degrees must be two non-negative integers, got "
                         f"{degrees!r}") from None
    if not (0 <= da < MAX_COEFFICIENTS and 0 <= db < MAX_COEFFICIENTS):
        raise ModelError(f"band_degrees must lie in 0..{MAX_COEFFICIENTS - 1}, got {degrees!r}")
    if not tm.has_sweeps:
        raise TorqueMapError(f"{name}: hysteresis=True needs both an 'up' and a 'down' sweep "
                             "(the 'sweep' column); this map has no sweep column or one "
                             "direction only")
    sweep = np.asarray(tm.sweep)
    for c in (1, 2):
        rows = tm.chamber == c
        points = {s: {(float(t), float(p)) for t, p in zip(tm.theta[rows & (sweep == s)],
                                                           tm.pressure[rows & (sweep == s)])}
                  for s in ("up", "down")}
        for have, lack in (("up", "down"), ("down", "up")):
            missing = sorted(points[have] - points[lack])
            if missing:
                t, p = missing[0]
                raise TorqueMapError(
                    f"{name}: hysteresis=True needs both sweeps at every point; chamber {c} "
                    f"has {len(missing)} point(s) measured '{have}' but not '{lack}', the "
                    f"first at theta = {math.degrees(t):g} deg, pressure = {p:g} bar")
    est = tm.hysteresis()
    coef: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    fits = []
    for c in (1, 2):
        sel = est.chamber == c
        theta, p, h = est.theta[sel], est.pressure[sel], est.half_width[sel]
        A = design_matrix((theta - center) / scale, p, da, db)
        if np.unique(theta).size <= max(da, db) or np.unique(p).size < 2 or h.size <= A.shape[1]:
            raise TorqueMapError(
                f"{name}: chamber {c}'s {h.size} points in both sweeps "
                f"({np.unique(theta).size} angle(s), {np.unique(p).size} pressure(s)) do not "
                f"determine a band of degrees {(da, db)}; measure more or lower band_degrees")
        sol, _, rank, _ = scipy.linalg.lstsq(A, h, lapack_driver="gelsd")
        if rank < A.shape[1]:
            raise TorqueMapError(f"{name}: chamber {c}: the sweeps do not determine the band's "
                                 f"{A.shape[1]} coefficients (rank {rank})")
        coef[c] = (sol[: da + 1], sol[da + 1:])
        resid = h - A @ sol
        fits.append(BandFit(c, int(h.size), float(np.sqrt(np.mean(resid**2))),
                            float(np.max(np.abs(resid))), float(np.mean(h)), theta, p, resid))
    band = (coef[1][0], coef[2][0], coef[1][1], coef[2][1])
    return band, (fits[0], fits[1])


def _check_plausible(tm: TorqueMap, name: str) -> None:
    """Refuse what cannot be a torque map of any actuator (no override)."""
    for label, values, limit, unit in (("torque", np.abs(tm.torque), TORQUE_LIMIT, "N·m"),
                                       ("pressure", tm.pressure, PRESSURE_LIMIT, "bar")):
        i = int(np.argmax(values))
        if values[i] > limit:
            raise TorqueMapError(
                f"{name}: data row {i + 1} has a {label} of {float(values[i]):.6g} {unit}, "
                f"beyond {limit:g} {unit}; this cannot be a torque map of an REC actuator")
    span = float(np.ptp(tm.theta))
    if span > 2 * math.pi:
        raise TorqueMapError(
            f"{name}: the angles span {math.degrees(span):.6g} deg, more than a full turn; "
            "were degrees given where radians are expected?")


def check_map_semantics(tm: TorqueMap, name: str | None = None) -> None:
    """Refuse a torque map whose physics is implausible for an antagonistic actuator, with
    the evidence and the fix (``recopt.fit(..., check_semantics=False)`` skips this for the
    rare real case).

    * **Sign convention**: each chamber's torque must rise with its own pressure (the CSV
      holds it in the chamber's working direction; chamber 1's column is the negated joint
      torque). A chamber whose torque per bar (the least-squares slope over the pressures
      at each angle) is negative at more than half of its angles, with a mean 3 standard
      errors below zero, was written with the wrong sign — typically chamber 1 left as the
      raw joint torque.
    * **Swapped chambers or a reversed angle**: a chamber weakens as it expands (an REC
      chamber unfolds, a muscle shortens), so chamber 2's torque per bar falls with the
      angle and chamber 1's rises — what gives the joint its positive, pressure-adjustable
      stiffness. Both trends reversed, each by 3 standard errors, means the chambers'
      labels are swapped or the angle's sign is.
    * **Units**: pressures above 16 bar (``PRESSURE_UNIT_LIMIT``) are kPa or psi written
      as bar; torques above 1,000 N·m (``TORQUE_UNIT_LIMIT``) N·mm or N·cm written as N·m;
      no capture below 0.8 bar in either chamber (``ABSOLUTE_PRESSURE_FLOOR``) absolute
      pressures written as gauge; an angle span under 6.3° is radians written into the
      ``theta_deg`` column, one over 180° (``ANGLE_SPAN_UNIT_LIMITS``) degrees given where
      radians are expected.

    Parameters
    ----------
    tm : TorqueMap
        The measured map (sweeps are averaged here).
    name : str, optional
        The map's name in messages (default its ``source``).

    Raises
    ------
    TorqueMapError
        Naming the chamber and the evidence.
    """
    name = name or tm.source or "torque map"
    override = ("or pass check_semantics=False (CLI: --no-semantic-checks) if the map really "
                "is")
    p_max = float(tm.pressure.max())
    if p_max > PRESSURE_UNIT_LIMIT:
        row = int(np.argmax(tm.pressure)) + 1
        raise TorqueMapError(
            f"{name}: pressures reach {p_max:.6g} bar (data row {row}), beyond the "
            f"{PRESSURE_UNIT_LIMIT:g} bar of any pneumatic actuator: in kPa that would be "
            f"{p_max / 100:.3g} bar, in psi {p_max / 14.5038:.3g} bar. Write pressure_bar in "
            f"bar (kPa ÷ 100, psi ÷ 14.5038), {override} in bar")
    t_abs = np.abs(tm.torque)
    t_max = float(t_abs.max())
    if t_max > TORQUE_UNIT_LIMIT:
        row = int(np.argmax(t_abs)) + 1
        raise TorqueMapError(
            f"{name}: column torque_nm reaches {t_max:.6g} N·m (data row {row}; range "
            f"{float(tm.torque.min()):.6g} to {float(tm.torque.max()):.6g}), beyond the "
            f"{TORQUE_UNIT_LIMIT:g} N·m of a pneumatic REC or muscle joint: in N·mm that would "
            f"be {t_max / 1000:.3g} N·m, in N·cm {t_max / 100:.3g} N·m. Write torque_nm in "
            f"N·m (N·mm ÷ 1000, N·cm ÷ 100), {override} in N·m")
    lowest = [float(tm.pressure[tm.chamber == c].min()) for c in (1, 2)]
    # several levels, none near 0 bar (one level is the fit's own complaint)
    levels = min(np.unique(tm.pressure[tm.chamber == c]).size for c in (1, 2))
    if min(lowest) >= ABSOLUTE_PRESSURE_FLOOR and levels >= 2:
        raise TorqueMapError(
            f"{name}: column pressure_bar has no capture near 0 bar: chamber 1's lowest "
            f"pressure is {lowest[0]:.4g} bar, chamber 2's {lowest[1]:.4g} bar (range "
            f"{float(tm.pressure.min()):.4g} to {p_max:.4g} bar). Absolute pressures? A "
            f"vented chamber reads {ATMOSPHERE_BAR:.4g} bar absolute, 0 bar gauge; "
            f"pressure_bar is gauge: subtract {ATMOSPHERE_BAR:g} bar from absolute readings "
            f"(and measure the vented chamber, where the passive torque is read), {override} "
            "gauge and never vented")
    span = math.degrees(float(np.ptp(tm.theta)))
    low, high = ANGLE_SPAN_UNIT_LIMITS
    if 0 < span < low:
        raise TorqueMapError(
            f"{name}: the angles span only {span:.3g} deg, under {low:.3g} deg: that looks like "
            f"radians written into the theta_deg column ({span:.3g} rad would be "
            f"{math.degrees(span):.3g} deg). Write theta_deg in degrees (rad × 180/π), "
            f"{override} that narrow")
    if span > high:
        raise TorqueMapError(
            f"{name}: the angles span {span:.6g} deg, over {high:g} deg, more than an "
            "antagonistic joint's range: were degrees given where radians are expected "
            "(TorqueMap takes theta in rad; the CSV's theta_deg column is in degrees)? "
            f"Give the angles in the unit expected, {override} that wide")
    avg = tm.averaged()
    slopes: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for c in (1, 2):
        idx = avg.rows(c)
        th, p, y = avg.theta[idx], avg.pressure[idx], avg.torque[idx]
        angles, per = [], []
        for t in np.unique(th):
            sel = th == t
            if np.unique(p[sel]).size >= 2:
                angles.append(t)
                per.append(np.polyfit(p[sel], y[sel], 1)[0])
        slopes[c] = (np.array(angles), np.array(per))
        a, k = slopes[c]
        falling = int(np.sum(k < 0))
        # most angles falling, and clearly (the mean slope 3 standard errors below zero),
        # so that a map of noise is left to the fit's own R² warning
        clear = k.size >= 2 and float(np.mean(k)) < -3.0 * float(np.std(k, ddof=1)) / math.sqrt(
            k.size)
        if k.size and falling > k.size / 2 and (clear or k.size == 1):
            raise TorqueMapError(
                f"{name}: chamber {c}'s torque falls with its own pressure at {falling} of "
                f"{k.size} angles (median {float(np.median(k)):.3g} N·m/bar): the CSV holds "
                f"each chamber's torque in its own working direction, so chamber {c}'s "
                "must rise with its pressure"
                + (" — chamber 1's column is the joint torque negated; was it left as the raw "
                   "joint torque?" if c == 1 else "")
                + f" Negate chamber {c}'s torque_nm, or pass check_semantics=False (CLI: "
                "--no-semantic-checks) if this chamber really weakens with pressure")
    from scipy.stats import linregress

    trends, t_stats = {}, {}
    for c in (1, 2):
        a, k = slopes[c]
        if a.size >= 4 and np.ptp(a) > 0:
            fit_c = linregress(a, k)  # d(torque per bar)/dθ, N·m/(bar·rad), with its error
            trends[c] = float(fit_c.slope)
            t_stats[c] = (float(fit_c.slope / fit_c.stderr) if fit_c.stderr > 0
                          else math.copysign(math.inf, fit_c.slope))
    # both trends reversed, each clearly (3 standard errors): not a map of noise
    if len(trends) == 2 and t_stats[2] > 3.0 and t_stats[1] < -3.0:
        raise TorqueMapError(
            f"{name}: the chambers look swapped (or the angle's sign reversed): chamber 2's "
            f"torque per bar rises with the angle ({trends[2]:+.3g} N·m/(bar·rad)) and "
            f"chamber 1's falls ({trends[1]:+.3g}); a chamber weakens as it expands, so "
            "chamber 2 (which drives the angle up) must weaken as the angle grows and chamber "
            "1 as it shrinks, else the joint's stiffness is negative. Swap the chamber "
            "labels or negate theta_deg, or pass check_semantics=False (CLI: "
            "--no-semantic-checks) if this actuator really stiffens as it expands")


def _warn_about(ch: ChamberFit, name: str) -> None:
    """FitWarnings for a chamber fit: low R², outliers, ill-conditioning."""
    if ch.r2 < R2_WARN:
        warnings.warn(
            f"{name}: chamber {ch.chamber} fits poorly, R² = {ch.r2:.3g} (RMSE {ch.rmse:.3g} "
            "N·m); check the sign convention (each chamber's torque in its own working "
            "direction), the units and the data", FitWarning, stacklevel=3)
    r = ch.residual
    med = float(np.median(r))
    robust = 1.4826 * float(np.median(np.abs(r - med)))
    # 1 µN·m, below any torque sensor's resolution: round-off residuals of an exact fit
    # are no outliers
    z = np.abs(r - med) / max(robust, 1e-6)
    out = np.flatnonzero(z > OUTLIER_Z)
    if out.size:
        w = int(out[np.argmax(z[out])])
        warnings.warn(
            f"{name}: chamber {ch.chamber} has {out.size} outlier(s) beyond {OUTLIER_Z:g} "
            f"robust standard deviations; the worst at {math.degrees(ch.theta[w]):.4g} deg, "
            f"{ch.pressure[w]:.4g} bar, residual {r[w]:.4g} N·m (robust sigma "
            f"{robust:.3g} N·m)" + (
                f"; the robust fit down-weighted it to {float(ch.weights[w]):.3g} "
                "(robust=False fits every point in full)"
                if ch.weights is not None and ch.weights[w] < 1.0 else ""),
            FitWarning, stacklevel=3)
    if ch.condition_scaled > CONDITION_WARN:
        warnings.warn(
            f"{name}: chamber {ch.chamber}: the design matrix is ill-conditioned (condition "
            f"number {ch.condition_scaled:.3g} in the scaled angle); lower the degrees or "
            "measure more angles and pressures", FitWarning, stacklevel=3)
