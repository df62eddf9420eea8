"""The spline family's fit: each chamber's map as a cubic tensor-product B-spline in angle
and pressure, by (bound-constrained) penalised least squares."""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .._version import __version__
from ..errors import ModelError, TorqueMapError
from ._band import BandFit, check_sweeps
from ._knot_choice import KnotChoice, choose_knots, model_validation_error
from ._limits import DEGREE, PASSIVE_MODES
from ._map_checks import check_map, check_plausible
from ._robust import Downweighted, fit_quality, reweighted, robust_scale
from ._schema import saveable_text
from ._spline import SplineModel
from ._spline_basis import (
    SMOOTHING,
    design_matrix,
    full_knot_vectors,
    quantile_knots,
    smoothness_rows,
)

if TYPE_CHECKING:
    from ..data import TorqueMap

__all__ = ["SMOOTHING", "SplineChamberFit", "SplineFitReport", "fit_spline",
           "fit_spline_family"]


@dataclass(frozen=True)
class SplineChamberFit(Downweighted):
    """How well one chamber's spline fits its (sweep-averaged) map.

    Attributes
    ----------
    chamber : int
        1 or 2.
    n_points : int
        Number of averaged captures fitted.
    n_coefficients : int
        Number of spline coefficients (basis functions in θ × in p).
    rmse : float
        Root-mean-square residual, N·m.
    max_error : float
        Largest absolute residual, N·m.
    r2 : float
        Coefficient of determination.
    theta, pressure, residual : ndarray
        Angle (rad), pressure (bar) and residual measured − fitted (N·m) of each point.
    weights : ndarray
        The robust fit's weight of each point in [0, 1] (all 1: plain least squares);
        ``rmse`` and ``r2`` are weighted by them, ``max_error`` is over all points.
    robust_sigma : float
        Robust standard deviation of the residuals (:func:`robust_scale`), N·m.
    """

    chamber: int
    n_points: int
    n_coefficients: int
    rmse: float
    max_error: float
    r2: float
    theta: np.ndarray
    pressure: np.ndarray
    residual: np.ndarray
    weights: np.ndarray | None = None
    robust_sigma: float = math.nan


@dataclass(frozen=True)
class SplineFitReport:
    """Fit quality of both chambers of a spline model; ``chambers[0]`` is chamber 1.

    Attributes
    ----------
    chambers : (SplineChamberFit, SplineChamberFit)
        Each chamber's fit.
    interior_knots : (int, int)
        Interior knots of the model in angle and in pressure.
    monotone : bool
        Whether ∂cᵢ/∂p ≥ 0 was imposed.
    band : (BandFit, BandFit) or None
        The hysteresis band's fits (``hysteresis=True``), else None.
    knot_choice : KnotChoice
        How the knots came about: cross-validated (the default; the candidates tried and
        the model's validation error, N·m) or given (``knots=``, ``knot_vectors=``; the
        model's validation error all the same).
    """

    chambers: tuple[SplineChamberFit, SplineChamberFit]
    interior_knots: tuple[int, int]
    monotone: bool
    band: tuple[BandFit, BandFit] | None = None
    knot_choice: KnotChoice | None = None

    def summary(self) -> dict[str, dict[str, float]]:
        """Per chamber: points, coefficients, RMSE (N·m), max error (N·m), R² (and the
        band's RMSE, max error and mean half gap, N·m)."""
        out: dict[str, dict[str, float]] = {
            f"chamber{c.chamber}": {"n_points": c.n_points, "n_coefficients": c.n_coefficients,
                                    "rmse_nm": c.rmse, "max_error_nm": c.max_error, "r2": c.r2}
            for c in self.chambers}
        for b in self.band or ():
            out[f"chamber{b.chamber}"].update(band_rmse_nm=b.rmse, band_max_error_nm=b.max_error,
                                               band_mean_half_gap_nm=b.mean_half_gap)
        return out



def fit_spline_family(torque_map: TorqueMap, knots: tuple[int, int] | None, passive: str, *,
                      monotone: bool, extrapolation: str, source_name: str | None,
                      check_semantics: bool, robust: bool,
                      hysteresis: bool = False) -> SplineModel:
    """The spline family's fit, as :func:`recopt.fit` runs it (see there for the
    parameters): the map checked, then :func:`fit_spline`.

    Returns
    -------
    SplineModel
        With ``fit_report`` (a :class:`SplineFitReport`) and a summary in ``metadata``.

    Raises
    ------
    TorqueMapError
        If the map is implausible or too little data for the spline.
    ModelError
        For an invalid passive mode or knot counts.
    """
    check_map(torque_map, torque_map.source or "torque map", check_semantics)
    return fit_spline(torque_map, knots, passive, monotone=monotone,
                      extrapolation=extrapolation, source_name=source_name,
                      robust=bool(robust), hysteresis=hysteresis)


def fit_spline(torque_map: TorqueMap, knots: tuple[int, int] | None = None,
               passive: str = "once", *, monotone: bool = True,
               extrapolation: str = "raise", source_name: str | None = None,
               knot_vectors: tuple[Sequence[float], Sequence[float]] | None = None,
               robust: bool = True, hysteresis: bool = False) -> SplineModel:
    r"""Fit each chamber's map as a cubic tensor-product B-spline in (θ, p).

    Up and down sweeps are averaged first, as for the linear model. Knots: by default
    their counts in angle and in pressure are chosen by cross-validation over the
    measurement (:func:`recopt.model._knot_choice.choose_knots`): each angle's pressure
    staircase is held out in turn and predicted from the rest, and the counts with the
    least held-out torque error are kept (walked coordinate by coordinate from
    ``min(8, n_θ // 3)`` and ``min(6, n_p // 2)``, at most as many basis functions per
    direction as distinct angles or pressures, and at most 16). The knots sit at quantiles
    of the distinct measured values. Settable by count (``knots``) or as full vectors
    (``knot_vectors``); the report's ``knot_choice`` says which, with the validation
    error either way.

    What is imposed, with ``monotone=True`` (default): a chamber's torque does not
    decrease with its own pressure (more air never pulls the other way), by making the
    coefficients non-decreasing in the pressure direction — sufficient for a B-spline, and
    a bound-constrained linear least-squares problem (``scipy.optimize.lsq_linear``). It
    removes the wiggles an unconstrained fit puts into the flat slack region of a
    pneumatic muscle, where the allocator would otherwise find spurious optima. A small
    second-difference penalty (:data:`SMOOTHING`) fixes coefficients no capture determines.

    Parameters
    ----------
    torque_map : TorqueMap
        Measured single-chamber maps of both chambers, including 0 bar (vented).
    knots : (int, int), optional
        Interior knots in θ and in p (default: cross-validated, see above).
    passive : {"once", "paper"}
        How the passive torque enters the joint torque.
    monotone : bool
        Impose ∂cᵢ/∂p ≥ 0 (see above).
    extrapolation : {"raise", "warn", "clamp"}
        The model's behaviour outside the measured angle and pressure range.
    source_name : str, optional
        Name of the data source for the metadata.
    knot_vectors : (array_like, array_like), optional
        Interior knots in θ (rad) and p (bar) instead of counts.
    robust : bool
        Down-weight captures more than ``ROBUST_Z`` robust standard deviations from the
        median residual (Huber weights by iteratively reweighted least squares, the same
        rule as the linear fit, :func:`recopt.fit`); a map without such captures is fitted
        exactly as with False.
    hysteresis : bool
        Also fit each chamber's hysteresis band, half the gap between its down and up
        sweeps (``TorqueMap.hysteresis``), as a spline on the same knots by the same
        penalised least squares (not monotone: friction need not grow with pressure),
        robustly if ``robust``. Needs both sweeps at every captured point and
        ``passive="once"``. The centre model is the same as without it, bit for bit
        (see :class:`SplineModel` for the branches).

    Returns
    -------
    SplineModel
        With ``fit_report`` (a :class:`SplineFitReport`) and a summary in ``metadata``.

    Raises
    ------
    TorqueMapError
        Too little data: fewer than 4 distinct angles or pressures for a chamber, no
        capture at 0 bar, or more coefficients than captures.
    """
    if passive not in PASSIVE_MODES:
        raise ModelError(f"passive must be one of {PASSIVE_MODES}, got {passive!r}")
    name = torque_map.source or "torque map"
    check_plausible(torque_map, name)
    avg = torque_map.averaged()
    lo, hi = _shared_angle_range(torque_map, name)
    p_lo, p_hi = _pressure_range_from_vented(avg, name)
    n_th, n_p = _fewest_distinct_values(avg, name)
    choice = None
    if knots is None and knot_vectors is None:
        choice = choose_knots(avg, (lo, hi), (p_lo, p_hi), n_th, n_p, robust=robust)
        knots = choice.interior_knots
    inner_t, inner_p = _interior_knots(avg, knots, knot_vectors)
    tt, tp, p_top = full_knot_vectors(inner_t, inner_p, lo, hi, p_lo, p_hi)
    coefs, reports = [], []
    for c in (1, 2):
        C, chamber_fit = _fit_chamber(avg, c, name, tt, tp, (lo, hi), p_top, monotone, robust)
        coefs.append(C)
        reports.append(chamber_fit)
    error, folds = model_validation_error(avg, (lo, hi), (tt, tp, p_top), coefs,
                                          [np.ones(r.n_points) if r.weights is None
                                           else r.weights for r in reports], monotone)
    if choice is None:
        counts = (tt.size - 2 * (DEGREE + 1), tp.size - 2 * (DEGREE + 1))
        choice = KnotChoice("given vectors" if knot_vectors is not None else "given counts",
                            counts, error, (), folds)
    else:
        choice = dataclasses.replace(choice, validation_rmse=error)
    nb_t, nb_p = tt.size - DEGREE - 1, tp.size - DEGREE - 1
    band = band_fits = None
    if hysteresis:
        band, band_fits = _fit_band(torque_map, name, passive, tt, tp, (lo, hi), p_top,
                                    robust)
    report = SplineFitReport((reports[0], reports[1]), (nb_t - DEGREE - 1, nb_p - DEGREE - 1),
                             monotone, band_fits, choice)
    model = SplineModel(tt, tp, coefs[0], coefs[1], passive=passive, band=band,
                        extrapolation=extrapolation, metadata={
                            "source": saveable_text(source_name or name),
                            "fit_date": _dt.datetime.now(_dt.timezone.utc).isoformat(
                                timespec="seconds"),
                            "recopt_version": __version__,
                            "pressure_model": "spline",
                            "monotone": monotone,
                            "fit": report.summary()})
    model.fit_report = report
    return model


def _shared_angle_range(tm: TorqueMap, name: str) -> tuple[float, float]:
    """The angle range (rad) both chambers were measured on, refused if it is empty."""
    lo, hi = tm.theta_range
    if not hi > lo:
        raise TorqueMapError(f"{name}: a spline fit needs an angle range both chambers "
                             "were measured on")
    return lo, hi


def _pressure_range_from_vented(avg: TorqueMap, name: str) -> tuple[float, float]:
    """The measured pressures' range (bar) over both chambers, refused unless it starts at
    0 bar, where the passive torque is read."""
    p_lo = min(float(avg.pressure[avg.rows(c)].min()) for c in (1, 2))
    p_hi = max(float(avg.pressure[avg.rows(c)].max()) for c in (1, 2))
    if p_lo > 0.0:
        raise TorqueMapError(f"{name}: the lowest pressure measured is {p_lo:g} bar; a "
                             "spline model needs captures at 0 bar (vented), where the "
                             "passive torque is read")
    return p_lo, p_hi


def _fewest_distinct_values(avg: TorqueMap, name: str) -> tuple[int, int]:
    """The fewest distinct angles and pressures of a chamber, refused below the
    ``DEGREE + 1`` a cubic spline needs in each direction."""
    counts = []
    for c in (1, 2):
        thetas, pressures = avg.distinct(c)
        if thetas.size < DEGREE + 1 or pressures.size < DEGREE + 1:
            raise TorqueMapError(
                f"{name}: chamber {c} has {thetas.size} distinct angle(s) and "
                f"{pressures.size} distinct pressure(s); a cubic spline in angle and "
                f"pressure needs at least {DEGREE + 1} of each (measure more pressure "
                "levels, or fit pressure_model='linear')")
        counts.append((thetas.size, pressures.size))
    return min(n[0] for n in counts), min(n[1] for n in counts)


def _interior_knots(avg: TorqueMap, knots: tuple[int, int] | None,
                    knot_vectors: tuple[Sequence[float], Sequence[float]] | None,
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The interior knots in θ (rad) and p (bar): ``knot_vectors`` sorted, or ``knots``
    counts at quantiles of the measured values."""
    if knot_vectors is not None:
        return (np.sort(np.asarray(knot_vectors[0], float)),
                np.sort(np.asarray(knot_vectors[1], float)))
    all_theta = np.concatenate([avg.theta[avg.rows(c)] for c in (1, 2)])
    all_p = np.concatenate([avg.pressure[avg.rows(c)] for c in (1, 2)])
    k_t, k_p = knots  # type: ignore[misc]  # None only with knot_vectors
    for label, k in (("angle", k_t), ("pressure", k_p)):
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
            raise ModelError(f"knots: the {label} count must be a non-negative integer, "
                             f"got {k!r}")
    return quantile_knots(all_theta, int(k_t)), quantile_knots(all_p, int(k_p))


def _fit_chamber(avg: TorqueMap, c: int, name: str, tt: np.ndarray, tp: np.ndarray,
                 theta_range: tuple[float, float], p_top: float, monotone: bool,
                 robust: bool) -> tuple[np.ndarray, SplineChamberFit]:
    """One chamber's coefficient table C[j, k] (N·m) and its :class:`SplineChamberFit`."""
    nb_t, nb_p = tt.size - DEGREE - 1, tp.size - DEGREE - 1
    n_coef = nb_t * nb_p
    idx = avg.rows(c)
    theta, p, y = avg.theta[idx], avg.pressure[idx], avg.torque[idx]
    if theta.size <= n_coef:
        raise TorqueMapError(
            f"{name}: chamber {c} has {theta.size} averaged captures for {n_coef} spline "
            f"coefficients ({nb_t}×{nb_p}); use fewer knots or measure more points")
    A = design_matrix(theta, p, tt, tp, theta_range, p_top)
    solve = _penalised_solver(A, y, smoothness_rows(nb_t, nb_p, theta.size),
                              nb_t, nb_p, monotone)
    flat, weights = reweighted(solve, A, y, robust)
    C = flat.reshape(nb_t, nb_p)
    resid = y - A @ C.ravel()
    rmse, r2, _ = fit_quality(y, resid, weights)
    return C, SplineChamberFit(c, int(theta.size), n_coef, rmse, float(np.max(np.abs(resid))),
                               r2, theta, p, resid, weights, robust_scale(resid)[1])


def _fit_band(tm: TorqueMap, name: str, passive: str, tt: np.ndarray, tp: np.ndarray,
              theta_range: tuple[float, float], p_top: float, robust: bool
              ) -> tuple[np.ndarray, tuple[BandFit, BandFit]]:
    """Each chamber's half gap as a spline on the model's knots, by the penalised least
    squares of the chamber fit (unconstrained); (the band (2, n_θ, n_p), the fits)."""
    if passive != "once":
        raise ModelError(f"hysteresis=True needs passive='once' for a spline model (the "
                         f"unpressurised friction is counted once), got passive={passive!r}")
    check_sweeps(tm, name)
    est = tm.hysteresis()
    nb_t, nb_p = tt.size - DEGREE - 1, tp.size - DEGREE - 1
    band, fits = [], []
    for c in (1, 2):
        sel = est.chamber == c
        theta, p, h = est.theta[sel], est.pressure[sel], est.half_width[sel]
        if h.size <= nb_t * nb_p:
            raise TorqueMapError(
                f"{name}: chamber {c} has {h.size} points in both sweeps for the band's "
                f"{nb_t * nb_p} spline coefficients ({nb_t}×{nb_p}); measure both sweeps at "
                "more points or use fewer knots")
        A = design_matrix(theta, p, tt, tp, theta_range, p_top)
        solve = _penalised_solver(A, h, smoothness_rows(nb_t, nb_p, h.size), nb_t, nb_p,
                                  False)
        flat, _ = reweighted(solve, A, h, robust)
        resid = h - A @ flat
        band.append(flat.reshape(nb_t, nb_p))
        fits.append(BandFit(c, int(h.size), float(np.sqrt(np.mean(resid**2))),
                            float(np.max(np.abs(resid))), float(np.mean(h)), theta, p, resid))
    return np.stack(band), (fits[0], fits[1])


def _penalised_solver(A: np.ndarray, y: np.ndarray, pen_rows: np.ndarray, nb_t: int,
                      nb_p: int, monotone: bool) -> Callable[[np.ndarray | None], np.ndarray]:
    """``solve(w)``: the flat coefficients minimising the weighted residuals plus the
    penalty; with ``monotone``, non-decreasing along p (bound-constrained, ``lsq_linear``)."""
    from scipy.optimize import lsq_linear

    # C[j, k] = C[j, 0] + Σ_{m ≤ k} D[j, m], D ≥ 0: cumulative sums along p
    T = np.kron(np.eye(nb_t), np.tril(np.ones((nb_p, nb_p)))) if monotone else None

    def solve(w: np.ndarray | None) -> np.ndarray:
        # the data rows weighted, the smoothness penalty's not
        sw = np.ones(y.size) if w is None else np.sqrt(w)
        A_all = np.vstack([A * sw[:, None], pen_rows])
        y_all = np.r_[y * sw, np.zeros(pen_rows.shape[0])]
        if T is not None:
            lower = np.tile(np.r_[-np.inf, np.zeros(nb_p - 1)], nb_t)
            sol = lsq_linear(A_all @ T, y_all, bounds=(lower, np.inf), method="bvls",
                             tol=1e-12, lsmr_tol="auto").x
            return np.asarray(T @ sol)
        return np.asarray(np.linalg.lstsq(A_all, y_all, rcond=None)[0])

    return solve
