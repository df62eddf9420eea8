"""The spline fit's cross-validated knots judged by the plant: on a corpus member's
measured map, the default fit's error against the plant's own torque and stiffness on a
dense grid, beside every fixed knot count the cross-validation may choose from.

Used by ``benchmarks/bench_knots.py`` (the whole corpus, the whole grid of counts) and
``tests/test_knots.py`` (a cheap subset).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["KnotCheck", "check_knots", "refitted_validation_error", "truth_errors",
           "truth_grid"]

#: Points of the dense grid per axis: angle × chamber-1 pressure × chamber-2 pressure.
GRID = (41, 25, 25)


@dataclass(frozen=True)
class KnotCheck:
    """One member's cross-validated default against fixed knot counts.

    Attributes
    ----------
    name : str
        The member.
    chosen : (int, int)
        The interior knots the cross-validation chose (angle, pressure).
    validation_rmse : float
        The default model's own leave-one-angle-out torque error (the report's), N·m.
    selection_rmse : float
        The plain penalised fit's with the chosen counts, which the choice compared, N·m.
    candidates : int
        How many counts it tried.
    default_errors : (float, float)
        The default fit's torque RMS (N·m) and stiffness RMS (N·m/rad) against the plant.
    fixed : dict
        (angle count, pressure count) → the same two errors of the fit with those counts.
    former : (int, int)
        The former default counts, ``min(8, n_θ // 3)``, ``min(6, n_p // 2)``.
    """

    name: str
    chosen: tuple[int, int]
    validation_rmse: float
    selection_rmse: float
    candidates: int
    default_errors: tuple[float, float]
    fixed: dict[tuple[int, int], tuple[float, float]]
    former: tuple[int, int]

    def best(self, which: int) -> tuple[tuple[int, int], float]:
        """The fixed counts with the least torque (``which=0``) or stiffness (1) error,
        and that error."""
        k = min(self.fixed, key=lambda c: self.fixed[c][which])
        return k, self.fixed[k][which]

    def ratio(self, which: int) -> float:
        """The default's torque (0) or stiffness (1) error over the best fixed count's."""
        return self.default_errors[which] / self.best(which)[1]


def truth_grid(member: Any) -> tuple[np.ndarray, ...]:
    """The dense grid over a member's protocol box (its angles × 0 to supply bar on both
    chambers, :data:`GRID` points) and the plant's joint torque (N·m) and stiffness
    (N·m/rad) there: (θ, p₁, p₂, τ, K), flat arrays."""
    pr = member.protocol
    grid = np.meshgrid(np.linspace(pr.theta_start, pr.theta_stop, GRID[0]),
                       np.linspace(0.0, member.supply, GRID[1]),
                       np.linspace(0.0, member.supply, GRID[2]), indexing="ij")
    th, p1, p2 = (g.ravel() for g in grid)
    return (th, p1, p2, member.plant.joint_torque(th, p1, p2),
            member.plant.joint_stiffness(th, p1, p2))


def truth_errors(model: Any, grid: tuple[np.ndarray, ...]) -> tuple[float, float]:
    """A model's torque RMS (N·m) and stiffness RMS (N·m/rad) against the plant on
    :func:`truth_grid`'s points."""
    th, p1, p2, tau, k = grid
    et = model.torque(th, p1, p2) - tau
    ek = model.stiffness(th, p1, p2) - k
    return math.sqrt(float(np.mean(et ** 2))), math.sqrt(float(np.mean(ek ** 2)))


def check_knots(member: Any, torque_map: Any,
                counts: Iterable[tuple[int, int]] | None = None) -> KnotCheck:
    """Fit a member's map with the default (cross-validated) knots and with each of
    ``counts`` (default: every count the cross-validation may choose,
    :func:`recopt.model._knot_choice.knot_bounds`), and judge each by the plant.

    Parameters
    ----------
    member : CorpusMember
        The actuator (its plant and protocol).
    torque_map : TorqueMap
        Its measurement.
    counts : iterable of (int, int), optional
        The fixed interior knot counts (angle, pressure) to compare with.

    Returns
    -------
    KnotCheck
    """
    from ..model import fit
    from ..model._knot_choice import knot_bounds

    grid = truth_grid(member)
    model = fit(torque_map, pressure_model="spline")
    choice = model.fit_report.knot_choice
    avg = torque_map.averaged()
    n_th = min(avg.distinct(c)[0].size for c in (1, 2))
    n_p = min(avg.distinct(c)[1].size for c in (1, 2))
    if counts is None:
        top = knot_bounds(n_th, n_p)
        counts = [(a, b) for a in range(top[0] + 1) for b in range(top[1] + 1)]
    fixed = {}
    for k in counts:
        fixed[k] = truth_errors(fit(torque_map, pressure_model="spline", knots=k), grid)
    scores = {c.interior_knots: c.validation_rmse for c in choice.candidates}
    return KnotCheck(member.name, choice.interior_knots, choice.validation_rmse,
                     scores[choice.interior_knots], len(choice.candidates),
                     truth_errors(model, grid), fixed,
                     (min(8, n_th // 3), min(6, n_p // 2)))


def refitted_validation_error(torque_map: Any, model: Any, *, monotone: bool = True,
                              robust: bool = True) -> float:
    """Leave-one-angle-out RMS torque error (N·m) of :func:`recopt.model.fit_spline`
    itself with the model's knots, the slow way: each interior angle's captures (both
    chambers, both sweeps) left out, the map refitted, their sweep averages predicted.

    Parameters
    ----------
    torque_map : TorqueMap
        The measured map the model was fitted to.
    model : SplineModel
        Its knots are kept for every refit.
    monotone, robust : bool
        The refits' options (as :func:`recopt.model.fit_spline`).
    """
    from ..data import TorqueMap
    from ..model import fit_spline

    tt, tp = model.knots_theta, model.knots_pressure
    vectors = (tt[4:-4], tp[4:-4])
    lo, hi = tt[0], tt[-1]
    sweep = None if torque_map.sweep is None else np.asarray(torque_map.sweep)
    sq = n = 0.0
    for a in np.unique(torque_map.theta):
        if not lo < a < hi:
            continue
        out = torque_map.theta == a

        def part(rows: np.ndarray) -> TorqueMap:
            return TorqueMap(torque_map.chamber[rows], torque_map.theta[rows],
                             torque_map.pressure[rows], torque_map.torque[rows],
                             None if sweep is None else sweep[rows])

        refit = fit_spline(part(~out), knot_vectors=vectors, monotone=monotone,
                           robust=robust)
        held = part(out).averaged()
        for c in (1, 2):
            rows = held.rows(c)
            e = held.torque[rows] - refit.chamber_torque(c, held.theta[rows],
                                                         held.pressure[rows])
            sq, n = sq + float(e @ e), n + rows.size
    return math.sqrt(sq / n)
