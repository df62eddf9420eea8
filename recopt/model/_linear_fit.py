"""The linear family's fit: per chamber, least squares of the polynomial torque model
``τᵢ = αᵢ(θ) pᵢ + βᵢ(θ)`` (seed §3.3, Eqs. 4–7), and of its hysteresis band."""

from __future__ import annotations

import datetime as _dt
import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .._version import __version__
from ..errors import FitWarning, ModelError, TorqueMapError
from ._band import BandFit, check_sweeps
from ._limits import MAX_COEFFICIENTS, PASSIVE_MODES
from ._map_checks import check_map
from ._model import RECModel
from ._robust import Downweighted, fit_quality, reweighted, robust_scale
from ._schema import saveable_text

if TYPE_CHECKING:
    from ..data import TorqueMap

__all__ = ["CONDITION_WARN", "OUTLIER_Z", "PRESSURE_STRUCTURE_P", "PRESSURE_STRUCTURE_WARN",
           "R2_WARN", "ChamberFit", "FitReport", "design_matrix", "fit_linear_family",
           "pressure_structure"]

#: A chamber's R² below this gives a FitWarning: far below what a sound map fits to (see
#: docs/model.md), what a sign, unit or data mistake leaves.
R2_WARN = 0.98
#: A residual farther than this many robust standard deviations (1.4826·MAD) from the
#: median is an outlier (for Gaussian noise one point in 10¹⁵ lies that far).
OUTLIER_Z = 8.0
#: A condition number of the scaled design matrix above this gives a FitWarning: the
#: coefficients then lose ≥ 8 of their 16 digits to round-off and noise.
CONDITION_WARN = 1e8
#: The pressure-structure test (:func:`pressure_structure`) adds terms ``x^j·u^m`` to a
#: chamber's linear model, u = p / p_top, for j ≤ PRESSURE_TERMS_ANGLE_DEGREE and m in
#: PRESSURE_TERMS_POWERS: smooth, and outside the seed's model, which is affine in pressure.
PRESSURE_TERMS_ANGLE_DEGREE = 2
PRESSURE_TERMS_POWERS = (2, 3)
#: A chamber's residuals show structure in pressure when the part those terms explain has
#: an RMS of at least this fraction of the chamber torque's standard deviation (and the
#: F-test is significant, :data:`PRESSURE_STRUCTURE_P`). Calibrated on the virtual rig
#: (benchmarks/calibrate_pressure_structure.py, its numbers in
#: benchmarks/results/pressure_structure.md): every muscle map of the actuator corpus and
#: the virtual muscle pair lie above it, the virtual sREC (the seed's REC) measured with
#: sensor noise below it.
PRESSURE_STRUCTURE_WARN = 0.01
#: The F-test's p-value below which the pressure terms' improvement is not chance.
PRESSURE_STRUCTURE_P = 1e-3
#: The fit's FitWarnings name the line that called :func:`recopt.fit`: the warning's own
#: helper, the family's fit and the dispatcher lie between.
_CALLER = 4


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
    pressure_structure : float
        RMS of the part of the residuals that terms nonlinear in pressure explain, as a
        fraction of the torque's standard deviation (:func:`pressure_structure`; NaN
        where the map cannot tell, e.g. two pressure levels).
    pressure_structure_share : float
        The share of the residuals' variance those terms explain, in [0, 1].
    pressure_structure_pvalue : float
        The F-test's p-value of those terms over the fitted model.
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
    pressure_structure: float = math.nan
    pressure_structure_share: float = math.nan
    pressure_structure_pvalue: float = math.nan

    @property
    def shows_pressure_structure(self) -> bool:
        """Whether the residuals show structure in pressure: the pressure terms' part at
        least :data:`PRESSURE_STRUCTURE_WARN` of the torque's spread, and significant
        (p-value below :data:`PRESSURE_STRUCTURE_P`)."""
        return bool(self.pressure_structure >= PRESSURE_STRUCTURE_WARN
                    and self.pressure_structure_pvalue < PRESSURE_STRUCTURE_P)


@dataclass(frozen=True)
class FitReport:
    """Fit quality of both chambers; ``chambers[0]`` is chamber 1; ``band`` the hysteresis
    band's fits (``hysteresis=True``) or None."""

    chambers: tuple[ChamberFit, ChamberFit]
    alpha_degree: int
    beta_degree: int
    band: tuple[BandFit, BandFit] | None = None
    band_degrees: tuple[int, int] | None = None

    @property
    def pressure_structure_hint(self) -> str | None:
        """One sentence when a chamber's residuals show structure in pressure
        (:attr:`ChamberFit.shows_pressure_structure`): the numbers that show it and the
        suggestion to fit the spline family; None otherwise."""
        shown = [c for c in self.chambers if c.shows_pressure_structure]
        if not shown:
            return None
        parts = [f"chamber {c.chamber}: {100 * c.pressure_structure:.1f} % of its torque's "
                 f"spread, {100 * c.pressure_structure_share:.0f} % of its residual variance "
                 f"(F-test p = {c.pressure_structure_pvalue:.1e})" for c in shown]
        return ("the residuals show structure in pressure — terms nonlinear in pressure "
                "explain " + "; ".join(parts) + f" (the threshold: "
                f"{100 * PRESSURE_STRUCTURE_WARN:g} % of the spread): the torque is not "
                "linear in pressure; fit pressure_model='spline' (recopt fit "
                "--pressure-model spline)")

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



def fit_linear_family(torque_map: TorqueMap, alpha_degree: int, beta_degree: int,
                      passive: str, *, extrapolation: str, source_name: str | None,
                      hysteresis: bool, band_degrees: tuple[int, int], check_semantics: bool,
                      robust: bool) -> RECModel:
    """The linear family's fit, as :func:`recopt.fit` runs it (see there for the
    parameters): the arguments and the map checked, each chamber fitted on its own, the
    hysteresis band (``hysteresis``), the FitWarnings, the model with its report.

    Returns
    -------
    RECModel
        With ``fit_report`` (a :class:`FitReport`) and a fit summary in ``metadata``.

    Raises
    ------
    ModelError
        For invalid degrees, passive mode or band degrees.
    TorqueMapError
        If the map is implausible or does not determine the coefficients.
    """
    _check_degrees(alpha_degree, beta_degree)
    if passive not in PASSIVE_MODES:
        raise ModelError(f"passive must be one of {PASSIVE_MODES}, got {passive!r}")
    name = torque_map.source or "torque map"
    check_map(torque_map, name, check_semantics)
    avg = torque_map.averaged()
    lo, hi = _shared_angle_range(torque_map, name)
    center, scale = 0.5 * (lo + hi), 0.5 * (hi - lo)
    coefs: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    reports = []
    for c in (1, 2):
        coefs[c], chamber_fit = _fit_chamber(avg, c, name, center, scale, alpha_degree,
                                             beta_degree, robust)
        reports.append(chamber_fit)
    band = bands = None
    if hysteresis:
        band, bands = _fit_band(torque_map, name, center, scale, band_degrees)
    report = FitReport((reports[0], reports[1]), alpha_degree, beta_degree, bands,
                       band_degrees if hysteresis else None)
    for ch in report.chambers:
        _warn_about(ch, name)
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


def _check_degrees(alpha_degree: int, beta_degree: int) -> None:
    """Refuse degrees that are not integers in 0..MAX_COEFFICIENTS − 1."""
    for name, d in (("alpha_degree", alpha_degree), ("beta_degree", beta_degree)):
        if isinstance(d, bool) or not isinstance(d, (int, np.integer)) or d < 0:
            raise ModelError(f"{name} must be a non-negative integer, got {d!r}")
        if d >= MAX_COEFFICIENTS:
            raise ModelError(f"{name} must be at most {MAX_COEFFICIENTS - 1}, got {d!r}")


def _shared_angle_range(tm: TorqueMap, name: str) -> tuple[float, float]:
    """The angle range (rad) both chambers were measured on, refused if it is empty."""
    lo, hi = tm.theta_range
    if not hi > lo:
        spans = [(math.degrees(float(tm.theta[tm.rows(c)].min())),
                  math.degrees(float(tm.theta[tm.rows(c)].max())))
                 for c in (1, 2)]
        if spans[0][0] < spans[0][1] or spans[1][0] < spans[1][1]:
            raise TorqueMapError(
                f"{name}: chamber 1 covers {spans[0][0]:g}..{spans[0][1]:g} deg and chamber 2 "
                f"{spans[1][0]:g}..{spans[1][1]:g} deg; a model needs an angle range both "
                "chambers were measured on")
        raise TorqueMapError(f"{name}: all captures are at one angle; a fit needs a range")
    return lo, hi


def _check_chamber_data(avg: TorqueMap, c: int, name: str, alpha_degree: int,
                        beta_degree: int) -> None:
    """Refuse a chamber with too few distinct angles or pressures, or a constant torque."""
    need_angles = max(alpha_degree, beta_degree) + 1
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
    y = avg.torque[avg.rows(c)]
    if np.ptp(y) == 0.0:
        raise TorqueMapError(
            f"{name}: every torque of chamber {c} is {float(y[0])!r} N·m; a constant "
            "cannot be a torque map (the chamber's torque must change with pressure)")


def _fit_chamber(avg: TorqueMap, c: int, name: str, center: float, scale: float,
                 alpha_degree: int, beta_degree: int,
                 robust: bool) -> tuple[tuple[np.ndarray, np.ndarray], ChamberFit]:
    """One chamber's (α, β) coefficients in the scaled angle and its :class:`ChamberFit`."""
    import scipy.linalg  # here, not at the top: loading a model needs no scipy

    _check_chamber_data(avg, c, name, alpha_degree, beta_degree)
    idx = avg.rows(c)
    theta, p, y = avg.theta[idx], avg.pressure[idx], avg.torque[idx]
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
    resid = y - A @ sol
    rmse, r2, rss = fit_quality(y, resid, weights)
    cov = _covariance(A, weights, rss / (n - k))
    stderr = np.sqrt(np.diag(cov))
    structure, share, pvalue = pressure_structure(A, x, p, y, resid, weights)
    chamber_fit = ChamberFit(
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
        pressure_structure=structure,
        pressure_structure_share=share,
        pressure_structure_pvalue=pvalue,
    )
    return (sol[: alpha_degree + 1], sol[alpha_degree + 1:]), chamber_fit


def pressure_structure(A: np.ndarray, x: np.ndarray, p: np.ndarray, y: np.ndarray,
                       resid: np.ndarray,
                       weights: np.ndarray | None) -> tuple[float, float, float]:
    """How much of a chamber's residuals a smooth function nonlinear in pressure explains.

    The fitted model (columns ``A``) is extended by the terms ``x^j·u^m`` (u = p/p_top,
    j ≤ :data:`PRESSURE_TERMS_ANGLE_DEGREE`, m in :data:`PRESSURE_TERMS_POWERS`) and
    refitted to the residuals with the fit's weights: the weighted residual sum of squares
    falls from RSS₀ to RSS₁. A nested least-squares comparison, so the F-test applies.

    Parameters
    ----------
    A : ndarray
        The fit's design matrix (n, k).
    x : ndarray
        Scaled angle of each point, in [−1, 1].
    p : ndarray
        Pressure of each point, bar.
    y : ndarray
        Measured torque of each point, N·m.
    resid : ndarray
        Residual measured − fitted of each point, N·m.
    weights : ndarray or None
        The fit's weights (None: all 1).

    Returns
    -------
    structure : float
        √((RSS₀ − RSS₁)/TSS), TSS the weighted sum of squares of ``y`` about its mean: the
        RMS of what the pressure terms explain as a fraction of the torque's spread.
    share : float
        (RSS₀ − RSS₁)/RSS₀, the share of the residual variance they explain.
    pvalue : float
        The F-test's p-value of the added terms. All three NaN where the terms add no
        rank (fewer than three pressure levels) or no degrees of freedom are left.
    """
    import scipy.linalg
    import scipy.stats

    w = np.ones_like(y) if weights is None else weights
    sw = np.sqrt(w)
    u = p / max(float(np.max(np.abs(p))), 1e-300)
    va = np.vander(x, PRESSURE_TERMS_ANGLE_DEGREE + 1, increasing=True)
    X = np.hstack([A, *(va * (u**m)[:, None] for m in PRESSURE_TERMS_POWERS)])
    sol, _, rank, _ = scipy.linalg.lstsq(X * sw[:, None], resid * sw, lapack_driver="gelsd")
    q, dof = rank - A.shape[1], y.size - rank
    rss0 = float(np.sum(w * resid**2))
    rss1 = float(np.sum(w * (resid - X @ sol) ** 2))
    mean = float(np.sum(w * y) / np.sum(w))
    tss = float(np.sum(w * (y - mean) ** 2))
    if q <= 0 or dof <= 0 or not rss0 > 0.0 or not tss > 0.0:
        return math.nan, math.nan, math.nan
    gain = max(rss0 - rss1, 0.0)
    f = (gain / q) / (rss1 / dof) if rss1 > 0.0 else math.inf
    return (math.sqrt(gain / tss), gain / rss0, float(scipy.stats.f.sf(f, q, dof)))


def _covariance(A: np.ndarray, weights: np.ndarray, sigma2: float) -> np.ndarray:
    """Covariance σ²·(AᵀWA)⁻¹ of the coefficients, W the robust fit's weights."""
    # the plain fit's design matrix where no capture was down-weighted, unchanged
    A_w = A if np.all(weights == 1.0) else A * np.sqrt(weights)[:, None]
    # (AᵀWA)⁻¹ = V Σ⁻² Vᵀ from the SVD: non-negative variances even where AᵀA is too
    # ill-conditioned to invert directly
    _, s_vals, vt = np.linalg.svd(A_w, full_matrices=False)
    return np.asarray(sigma2 * (vt.T / s_vals**2) @ vt)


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
    check_sweeps(tm, name)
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


def _warn_about(ch: ChamberFit, name: str) -> None:
    """FitWarnings for a chamber fit: low R², outliers, ill-conditioning."""
    if ch.r2 < R2_WARN:
        warnings.warn(
            f"{name}: chamber {ch.chamber} fits poorly, R² = {ch.r2:.3g} (RMSE {ch.rmse:.3g} "
            "N·m); check the sign convention (each chamber's torque in its own working "
            "direction), the units and the data", FitWarning, stacklevel=_CALLER)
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
            FitWarning, stacklevel=_CALLER)
    if ch.condition_scaled > CONDITION_WARN:
        warnings.warn(
            f"{name}: chamber {ch.chamber}: the design matrix is ill-conditioned (condition "
            f"number {ch.condition_scaled:.3g} in the scaled angle); lower the degrees or "
            "measure more angles and pressures", FitWarning, stacklevel=_CALLER)
