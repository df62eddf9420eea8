"""How far the single-precision C export is from the double one, demand by demand.

The double export agrees with the Python hot path bit for bit, so it is the reference.
The float build solves a problem whose matrices are rounded to float (relative error
≈ ε_f = 2⁻²³ per entry), so its pressures can differ by about cond(E)·ε_f times the box,
and a demand whose optimum lies within that distance of a bound can be FEASIBLE in one
precision and SATURATED in the other: a *borderline* demand, defined here so that it can
be counted and tested.

A spline model's float build runs a bounded local search without the double build's
certificate (:data:`recopt.allocation.SINGLE_PRECISION_SEARCH`), so besides the rounding
borderlines it can end in another local minimum than the certified one: a *search miss*,
counted apart (its objective is worse than the double's by more than rounding). The
comparison linearises a spline model at the double's pressures.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..allocation import SINGLE_PRECISION_TOLERANCES, Status, family_of
from ._arguments import model_and_settings
from ._compile_library import compile_library

__all__ = [
    "EPS_SINGLE",
    "OUTPUT_FACTOR",
    "PRESSURE_FACTOR",
    "SEARCH_MISS_GAP",
    "PrecisionComparison",
    "compare_precisions",
]

#: Float's relative rounding unit ε_f = 2⁻²³ (the spacing of floats at 1).
EPS_SINGLE = 2.0 ** -23
#: The stated agreement: |p_single − p_double| ≤ PRESSURE_FACTOR · κ · ε_f ·
#: (p_max − p_min + ‖x‖∞) on every valid demand, x = E⁻¹([τ_d, K_d] − r) the unconstrained
#: solution in bar, κ = cond(E) (weighted: the larger of cond(E) and cond(W^½E), W the
#: weights). cond(E)·ε_f·(size of the solution) is the perturbation theory of a 2×2
#: solve with float-rounded data (far-off demands have large x and lose more digits on
#: the box edge); 8 covers the Horner evaluation and the solve's own roundings.
PRESSURE_FACTOR = 8.0
#: The stated agreement of torque and stiffness: |τ_single − τ_double| ≤ |E₁₁||Δp₁| +
#: |E₁₂||Δp₂| + OUTPUT_FACTOR · ε_f · scale_τ (and K alike, row 2 of E), scale_τ the sum
#: of the magnitudes of the terms the torque is formed from (|τ_d| and each chamber's
#: |τᵢ| at the double's pressures, the passive torque): the model's float tables and
#: their evaluation round each term by a few ε_f.
OUTPUT_FACTOR = 64.0
#: A float end whose objective exceeds the double's by more than this (relative, as
#: :attr:`PrecisionComparison.objective_gap`) is a search miss: another local minimum.
SEARCH_MISS_GAP = 1e-4


@dataclass(frozen=True)
class PrecisionComparison:
    """Single against double on one demand set (arrays, one entry per demand).

    Attributes
    ----------
    double, single : dict of ndarray
        The two builds' results (``p1``, ``p2`` bar; ``torque`` N·m; ``stiffness``
        N·m/rad; ``status``).
    pressure_error : ndarray
        ``max(|Δp1|, |Δp2|)`` / (p_max − p_min), relative to the box (NaN where invalid).
    bound : ndarray
        The stated bound of ``pressure_error``: PRESSURE_FACTOR · κ · ε_f · (1 + ‖x‖∞ /
        (p_max − p_min)), κ as in :data:`PRESSURE_FACTOR`.
    objective_gap : ndarray
        (f(p_single) − f(p_double)) / (f(p_double) + f_scale) in the double model, f the
        allocation's objective w_τ(τ − τ_d)² + w_K(K − K_d)² (with a priority: the
        prioritised term alone), f_scale its weights times (1 N·m)² and (1 N·m/rad)²:
        relative where f is large, in units of a 1 N·m error where the demand is met.
    borderline : ndarray of bool
        Demands whose status float rounding may decide (see :func:`compare_precisions`).
    output_error, output_bound : ndarray
        ``max(|Δτ| / bound_τ, |ΔK| / bound_K)``: torque (N·m) and stiffness (N·m/rad)
        differences over their stated bounds (:data:`OUTPUT_FACTOR`), and that ratio's
        limit 1 (NaN where invalid).
    search_miss : ndarray of bool
        Where the float end's objective is worse than the double's by more than
        :data:`SEARCH_MISS_GAP` (a local search that found another local minimum), or its
        trial budget ran out before it converged (ITERATION_LIMIT where the double is
        certified); none for the linear family's exact solve.
    """

    double: dict[str, np.ndarray]
    single: dict[str, np.ndarray]
    pressure_error: np.ndarray
    bound: np.ndarray
    objective_gap: np.ndarray
    borderline: np.ndarray
    output_error: np.ndarray
    search_miss: np.ndarray

    @property
    def status_differs(self) -> np.ndarray:
        """Where the two statuses differ."""
        return np.asarray(self.double["status"] != self.single["status"])

    def summary(self) -> dict[str, float]:
        """Counts and extremes: demands, status differences (all, not borderline, and
        neither borderline nor a search miss), borderline demands, search misses,
        pressure error (median, 99.9th percentile, max, and the largest ratio to its bound
        off and on borderline demands, both without search misses), torque and stiffness
        error over their bound (max, same demands), objective gap (max)."""
        ok = np.isfinite(self.pressure_error)
        err = self.pressure_error[ok]
        ratio = self.pressure_error / self.bound
        inner = ok & ~self.borderline & ~self.search_miss
        edge = ok & self.borderline & ~self.search_miss
        differs = self.status_differs
        return {
            "demands": float(self.pressure_error.size),
            "status_differs": float(self.status_differs.sum()),
            "status_differs_not_borderline": float((self.status_differs
                                                    & ~self.borderline).sum()),
            "status_differs_rounding": float((differs & ~self.borderline
                                              & ~self.search_miss).sum()),
            "borderline": float(self.borderline.sum()),
            "search_miss": float(self.search_miss.sum()),
            "status_differs_search_miss": float((differs & self.search_miss).sum()),
            "status_differs_borderline": float((differs & self.borderline
                                                & ~self.search_miss).sum()),
            "pressure_error_median": float(np.median(err)),
            "pressure_error_p999": float(np.percentile(err, 99.9)),
            "pressure_error_max": float(err.max()),
            "pressure_error_over_bound_max": float(ratio[inner].max(initial=0.0)),
            "pressure_error_over_bound_max_borderline": float(ratio[edge].max(initial=0.0)),
            "output_error_over_bound_max": float(self.output_error[inner].max(initial=0.0)),
            "objective_gap_max": float(np.nanmax(self.objective_gap)),
        }


def compare_precisions(model: Any, settings: Any, theta: np.ndarray, torque_d: np.ndarray,
                       stiffness_d: np.ndarray, cache_dir: Any = None,
                       single: dict[str, np.ndarray] | None = None) -> PrecisionComparison:
    """Run the double and the single C export on the same demands and compare them.

    A demand is *borderline* when float rounding may decide its status: (a) the double
    allocator's own status changes when the demand is moved so that its optimum shifts by
    ±δ in p1 or p2 (d ± E·δ·eⱼ), δ the stated pressure agreement (``bound`` times the
    box); (b) E is nearly singular for float, ``|det E| ≤ 2 ·
    RANK_TOL_single · (|E₁₁E₂₂| + |E₁₂E₂₁|)``; (c) θ lies within 2 · RANGE_SLACK_single of
    an end of the valid range; or (d) with a priority, the prioritised row g of E is zero
    for float's test, ``‖g‖ ≤ 2 · ZERO_TOL_single · (1 + |d|)`` with d that row's demand less
    r (a row scaled down as a whole — a turning point of both αᵢ — leaves det E relative to
    its scale far from zero, so (b) misses it). For a spline model E and r are its
    linearisation at the double's pressures, and two more: (e) the double's search is
    itself uncertified (ITERATION_LIMIT), or (f) the double misses the demand by less than
    twice the float build's test of "met" (``NL_CERT_ABS`` of single precision times the
    error's scale), which rounding may pass.

    Parameters
    ----------
    model : ModelLike or Allocator
        The model (then ``settings`` is needed), or an ``exact`` Allocator.
    settings : AllocatorSettings
        The settings both builds bake in (no rate limit is used here).
    theta : ndarray
        Joint angles in rad.
    torque_d : ndarray
        Desired torques in N·m.
    stiffness_d : ndarray
        Desired stiffnesses in N·m/rad.
    cache_dir : path, optional
        Where the two libraries are cached (see :func:`compile_library`).
    single : dict of ndarray, optional
        Single-precision results computed elsewhere (e.g. on the target by
        :func:`recopt.codegen.run_cortex_m4`) to compare instead of the host float build's.

    Returns
    -------
    PrecisionComparison
    """
    model, settings = model_and_settings(model, settings)
    theta, torque_d, stiffness_d = (np.asarray(a, dtype=float)
                                    for a in (theta, torque_d, stiffness_d))
    lib_d = compile_library(model, settings, cache_dir=cache_dir)
    rd = lib_d.allocate_batch(theta, torque_d, stiffness_d)
    if single is None:
        lib_s = compile_library(model, settings, cache_dir=cache_dir, precision="single")
        single = lib_s.allocate_batch(theta, torque_d, stiffness_d)
    rs = {k: np.asarray(v, dtype=float) if k != "status" else np.asarray(v)
          for k, v in single.items()}
    box = settings.p_max - settings.p_min
    lo, hi = model.theta_range
    with np.errstate(invalid="ignore"):
        th = np.clip(np.where(np.abs(theta) <= 1e9, theta, lo), lo, hi)
    valid = (rd["status"] != Status.INVALID) & (rs["status"] != Status.INVALID)
    linear = family_of(model).linear_in_pressure
    if linear:
        E, r = model.matrices(th)
    else:  # the linearisation at the double's pressures
        E, r = model.matrices(th, np.where(valid, rd["p1"], settings.p_min),
                              np.where(valid, rd["p2"], settings.p_min))
    wt, wk = settings.weights
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = np.linalg.cond(E)
        if settings.priority is None:  # the weighted problem's own conditioning counts too
            cond = np.maximum(cond, np.linalg.cond(E * np.sqrt([wt, wk])[None, :, None]))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        det = E[:, 0, 0] * E[:, 1, 1] - E[:, 0, 1] * E[:, 1, 0]
        e1, e2 = torque_d - r[:, 0], stiffness_d - r[:, 1]
        x = np.maximum(np.abs(E[:, 1, 1] * e1 - E[:, 0, 1] * e2),
                       np.abs(E[:, 0, 0] * e2 - E[:, 1, 0] * e1)) / np.abs(det)
        bound = PRESSURE_FACTOR * cond * EPS_SINGLE * (1.0 + x / box)
    bound = np.where(np.isnan(bound), np.inf, bound)
    with np.errstate(invalid="ignore"):
        err = np.maximum(np.abs(rs["p1"] - rd["p1"]), np.abs(rs["p2"] - rd["p2"])) / box
    err = np.where(valid, err, np.nan)

    if settings.priority == "torque":
        wk = 0.0
    elif settings.priority == "stiffness":
        wt = 0.0

    def objective(res: dict[str, np.ndarray]) -> np.ndarray:
        y = E @ np.stack([res["p1"], res["p2"]], -1)[..., None]
        return wt * (y[:, 0, 0] + r[:, 0] - torque_d) ** 2 + wk * (y[:, 1, 0] + r[:, 1]
                                                                    - stiffness_d) ** 2

    with np.errstate(invalid="ignore", over="ignore"):
        fd, fs = objective(rd), objective(rs)
        gap = np.where(valid, (fs - fd) / (fd + wt + wk), np.nan)

    # torque and stiffness against their bound (OUTPUT_FACTOR)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        d1, d2 = np.abs(rs["p1"] - rd["p1"]), np.abs(rs["p2"] - rd["p2"])
        ratios = []
        for row, demand, key in ((0, torque_d, "torque"), (1, stiffness_d, "stiffness")):
            scale = (np.abs(demand) + np.abs(E[:, row, 0] * rd["p1"])
                     + np.abs(E[:, row, 1] * rd["p2"]) + np.abs(r[:, row]))
            limit = (np.abs(E[:, row, 0]) * d1 + np.abs(E[:, row, 1]) * d2
                     + OUTPUT_FACTOR * EPS_SINGLE * scale)
            ratios.append(np.abs(rs[key] - rd[key]) / limit)
        out_err = np.where(valid, np.maximum(*ratios), np.nan)
        # a search miss: a worse local end, or the float's trial budget spent before it
        # converged (ITERATION_LIMIT where the double's is certified)
        miss = (valid & ((gap > SEARCH_MISS_GAP)
                         | ((rs["status"] == Status.ITERATION_LIMIT)
                            & (rd["status"] != Status.ITERATION_LIMIT)))
                if not linear else np.zeros(theta.size, bool))

    # (a) the double status moves when the optimum is shifted by ±δ in one pressure
    delta = np.where(np.isfinite(bound), bound * box, np.inf)
    borderline = np.zeros(theta.size, dtype=bool)
    for j in (0, 1):
        for sign in (-1.0, 1.0):
            shift = sign * np.minimum(delta, 10 * box)[:, None] * E[:, :, j]
            moved = lib_d.allocate_batch(theta, torque_d + shift[:, 0],
                                         stiffness_d + shift[:, 1])
            borderline |= moved["status"] != rd["status"]
    # (b) nearly singular for float's rank test; (c) at an end of the valid range
    det = np.abs(det)
    scale = np.abs(E[:, 0, 0] * E[:, 1, 1]) + np.abs(E[:, 0, 1] * E[:, 1, 0])
    borderline |= det <= 2 * SINGLE_PRECISION_TOLERANCES["RANK_TOL"] * scale
    slack = 2 * SINGLE_PRECISION_TOLERANCES["RANGE_SLACK"]
    with np.errstate(invalid="ignore"):
        borderline |= (np.abs(theta - lo) <= slack) | (np.abs(theta - hi) <= slack)
    # (d) the prioritised row is zero for float's test (allocator_template.c's on_segment)
    if settings.priority is not None:
        row = 0 if settings.priority == "torque" else 1
        dev = (torque_d if row == 0 else stiffness_d) - r[:, row]
        with np.errstate(invalid="ignore"):
            borderline |= (np.hypot(E[:, row, 0], E[:, row, 1])
                           <= 2 * SINGLE_PRECISION_TOLERANCES["ZERO_TOL"] * (1 + np.abs(dev)))
    if not linear:
        # (e) the double is itself uncertified; (f) it misses the demand by less than
        # twice what the float build counts as met
        borderline |= rd["status"] == Status.ITERATION_LIMIT
        cert = 2 * SINGLE_PRECISION_TOLERANCES["NL_CERT_ABS"]
        with np.errstate(invalid="ignore"):
            near = np.ones(theta.size, dtype=bool)
            for row, demand, key in ((0, torque_d, "torque"), (1, stiffness_d, "stiffness")):
                scale = (np.abs(demand) + np.abs(E[:, row, 0] * rd["p1"])
                         + np.abs(E[:, row, 1] * rd["p2"]) + np.abs(r[:, row]))
                near &= np.abs(rd[key] - demand) <= cert * scale
        borderline |= near & (rd["status"] != Status.FEASIBLE)
    return PrecisionComparison(rd, rs, err, bound, gap, borderline, out_err, miss)
