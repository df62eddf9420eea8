"""The spline fit's default knots, chosen by cross-validation over the measurement: leave
one angle's pressure staircase out, predict it from the rest, and keep the knot counts
whose held-out torque error is least.

Why one angle out. At each angle of a sweep the rig steps one chamber through its
pressure staircase (:class:`recopt.VirtualRig`); the averaged map is a grid of angles ×
pressures per chamber. Holding out one angle's staircase asks the spline to predict a
whole column of the grid from its neighbours, which is what the angle knots decide and
where the allocator uses the model (between the measured angles); it needs nothing but
the map (no sweep column). Holding out one pressure level instead doubles the pressure
gap around that level, and a muscle's knee (the slack threshold) then falls into a gap
the full map does not have: that choice wants far too few pressure knots (on recopt's own
muscle pair 0 × 2, whose torque error against the plant is 2.4 × the best fixed count's;
benchmarks/results/knots.md). Holding out one sweep (fit the up sweep, predict the down
one) picks about as well on the corpus, but it predicts the very points it was fitted on,
so it sees the noise and not what lies between the measured angles, its error holds the
friction band (no prediction error to report), and a map without both sweeps has none.

How it is cheap. The spline fit is (robustly reweighted, monotone-constrained) linear
least squares in the coefficients. For the choice the constraint is dropped and the
robust weights are held fixed (from a first fit with the starting counts), so each
candidate is one penalised least-squares problem: with G = AᵀWA + λPᵀP factored once, a
held-out set S's prediction residuals are (I − H_SS)⁻¹ r_S, H_SS = A_S G⁻¹ A_Sᵀ (all in
the √W-weighted rows), exact for that problem and a small solve per fold instead of a
refit; each direction's B-splines at the map's distinct angles and pressures are
evaluated once per count. The candidates are
searched line by line from the former default (``min(8, n_θ // 3)``, ``min(6, n_p // 2)``):
all pressure counts at that angle count, then all angle counts at the pressure count kept,
then neighbours while one is better — 22–29 candidates on the corpus' maps, not the
whole grid of 130. On a rig's map (every angle × pressure once, no capture
down-weighted) AᵀA is the Kronecker product of the two directions' Grams, and where both
chambers were measured at the same points one hat matrix serves both. The chosen
model's own error (:func:`model_validation_error`, the report's) holds the steps along p
that its monotone fit keeps at 0, and so follows from the same formula.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from ._limits import DEGREE
from ._robust import reweighted
from ._spline_basis import (
    SMOOTHING,
    design_matrix,
    full_knot_vector,
    full_knot_vectors,
    quantile_knots,
)

if TYPE_CHECKING:
    from ..data import TorqueMap

__all__ = ["KNOT_CHOICES", "KNOT_GAIN", "MAX_FITTED_BASIS", "KnotCandidate", "KnotChoice",
           "choose_knots", "knot_bounds", "model_validation_error",
           "validation_error"]

#: How a spline fit's knots came about: chosen by cross-validation (the default), or
#: given as counts (``knots=``) or as vectors (``knot_vectors=``).
KNOT_CHOICES: tuple[str, ...] = ("cross-validated", "given counts", "given vectors")
#: Most basis functions per direction the cross-validation tries (the model files allow
#: ``MAX_BASIS``; more than 16 would make the allocator's tables larger without a map
#: with more than 16 distinct angles or pressures to support them).
MAX_FITTED_BASIS = 16
#: A knot more is kept only if it lowers the validation error by more than this share:
#: among knot counts the data cannot tell apart, the smaller model (smaller C tables,
#: fewer cells for the allocator to search).
KNOT_GAIN = 0.01


@dataclass(frozen=True)
class KnotCandidate:
    """One knot count the cross-validation tried.

    Attributes
    ----------
    interior_knots : (int, int)
        Interior knots in angle and in pressure.
    validation_rmse : float
        Root-mean-square torque error at the held-out captures, N·m (weighted by the
        robust fit's weights; inf where the counts need more coefficients than the map
        has captures).
    """

    interior_knots: tuple[int, int]
    validation_rmse: float


@dataclass(frozen=True)
class KnotChoice:
    """How a spline fit's knots were chosen, for its :class:`SplineFitReport`.

    Attributes
    ----------
    source : str
        One of :data:`KNOT_CHOICES`.
    interior_knots : (int, int)
        The interior knots in angle and pressure the model has.
    validation_rmse : float
        The held-out torque error of those knots (leave one angle out), N·m; also for
        given knots, so that a choice can be compared with the default's.
    candidates : tuple of KnotCandidate
        Every count tried, in the order tried (for given knots only those).
    folds : int
        Number of staircases held out in turn (interior angles of both chambers).
    """

    source: str
    interior_knots: tuple[int, int]
    validation_rmse: float
    candidates: tuple[KnotCandidate, ...]
    folds: int


def knot_bounds(n_theta: int, n_pressure: int) -> tuple[int, int]:
    """The most interior knots in angle and in pressure the cross-validation tries: as
    many basis functions as distinct values (at most :data:`MAX_FITTED_BASIS`), so that
    every coefficient has captures under it.

    Parameters
    ----------
    n_theta, n_pressure : int
        Fewest distinct angles and pressures of a chamber.
    """
    return (min(n_theta, MAX_FITTED_BASIS) - DEGREE - 1,
            min(n_pressure, MAX_FITTED_BASIS) - DEGREE - 1)


@dataclass(frozen=True)
class _Chamber:
    """One chamber's averaged captures, their fixed robust weights' square roots, the
    index of each capture's angle and pressure among the map's distinct ones, and the
    row indices of each held-out staircase."""

    theta: np.ndarray
    pressure: np.ndarray
    torque: np.ndarray
    sqrt_w: np.ndarray
    theta_index: np.ndarray
    pressure_index: np.ndarray
    folds: tuple[np.ndarray, ...]

    @functools.cached_property
    def grid(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The chamber's distinct angle and pressure indices if its captures are every
        (angle, pressure) pair once with weight 1 (the rig's map): then AᵀA is the
        Kronecker product of the two directions' Grams."""
        ti, pi = np.unique(self.theta_index), np.unique(self.pressure_index)
        pairs = np.unique(self.theta_index * (pi.max() + 1) + self.pressure_index)
        if pairs.size == self.theta.size == ti.size * pi.size and np.all(self.sqrt_w == 1.0):
            return ti, pi
        return None


#: A candidate's basis: the full knot vectors in θ and p, p_top (bar), and each
#: direction's B-splines at the map's distinct angles and pressures.
_Basis = tuple[np.ndarray, np.ndarray, float, np.ndarray, np.ndarray]


class _Data:
    """What every candidate is scored on: both chambers, the ranges, the distinct angles
    and pressures, and each direction's basis per knot count (a line scan holds one
    count fixed, so its basis is evaluated once)."""

    def __init__(self, avg: TorqueMap, theta_range: tuple[float, float],
                 pressure_range: tuple[float, float]) -> None:
        lo, hi = theta_range
        self.theta_range = theta_range
        self.pressure_range = pressure_range
        self.all_theta = np.concatenate([avg.theta[avg.rows(c)] for c in (1, 2)])
        self.all_p = np.concatenate([avg.pressure[avg.rows(c)] for c in (1, 2)])
        self.theta_sites, t_index = np.unique(np.clip(self.all_theta, lo, hi),
                                              return_inverse=True)
        self.p_sites, p_index = np.unique(np.maximum(self.all_p, 0.0), return_inverse=True)
        self.chambers: list[_Chamber] = []
        start = 0
        for c in (1, 2):
            idx = avg.rows(c)
            th = avg.theta[idx]
            folds = tuple(np.flatnonzero(th == a) for a in np.unique(th) if lo < a < hi)
            end = start + idx.size
            self.chambers.append(_Chamber(th, avg.pressure[idx], avg.torque[idx],
                                          np.ones(th.size), t_index[start:end],
                                          p_index[start:end], folds))
            start = end
        one, two = self.chambers
        #: Both chambers measured at the same points in the same order (a rig's map): one
        #: design matrix and hat matrix serve both.
        self.alike = (np.array_equal(one.theta, two.theta)
                      and np.array_equal(one.pressure, two.pressure))
        self._theta_basis: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._p_basis: dict[int, tuple[np.ndarray, float, np.ndarray]] = {}

    def _vectors(self, counts: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, float]:
        lo, hi = self.theta_range
        return full_knot_vectors(quantile_knots(self.all_theta, counts[0]),
                                 quantile_knots(self.all_p, counts[1]), lo, hi,
                                 *self.pressure_range)

    def basis(self, counts: tuple[int, int]) -> _Basis:
        """The basis of interior knot counts at quantiles (as the fit places them)."""
        from scipy.interpolate import BSpline

        k_t, k_p = counts
        if k_t not in self._theta_basis:
            tt = full_knot_vector(quantile_knots(self.all_theta, k_t), *self.theta_range,
                                  "knots_theta")
            self._theta_basis[k_t] = (tt, BSpline.design_matrix(
                self.theta_sites, tt, DEGREE).toarray())
        if k_p not in self._p_basis:
            p_top = max(self.pressure_range[1], self.pressure_range[0] + 1e-9)
            tp = full_knot_vector(quantile_knots(self.all_p, k_p), 0.0, p_top,
                                  "knots_pressure")
            self._p_basis[k_p] = (tp, p_top, BSpline.design_matrix(
                np.minimum(self.p_sites, p_top), tp, DEGREE).toarray())
        tt, bt = self._theta_basis[k_t]
        tp, p_top, bp = self._p_basis[k_p]
        return tt, tp, p_top, bt, bp

    def basis_of(self, vectors: tuple[np.ndarray, np.ndarray, float]) -> _Basis:
        """The basis of full knot vectors ``(tt, tp, p_top)``."""
        from scipy.interpolate import BSpline

        tt, tp, p_top = vectors
        return (tt, tp, p_top, BSpline.design_matrix(self.theta_sites, tt, DEGREE).toarray(),
                BSpline.design_matrix(np.minimum(self.p_sites, p_top), tp, DEGREE).toarray())


@functools.lru_cache(maxsize=64)
def _penalty_gram(nb_t: int, nb_p: int) -> np.ndarray:
    """PᵀP of the fit's smoothness rows (:func:`smoothness_rows`) over SMOOTHING · n,
    formed from the one-direction second-difference Grams instead of the rows."""
    d_t = np.diff(np.eye(nb_t), 2, axis=0)
    d_p = np.diff(np.eye(nb_p), 2, axis=0)
    gram = np.kron(d_t.T @ d_t, np.eye(nb_p)) + np.kron(np.eye(nb_t), d_p.T @ d_p)
    gram.flags.writeable = False
    return gram


def _fold_windows(ch: _Chamber, tt: np.ndarray, nb_p: int
                  ) -> list[tuple[np.ndarray, np.ndarray]]:
    """The held-out staircases in batches of equal size: per batch the rows (F × s) and
    the first column of A they touch (F): one angle meets at most DEGREE + 1 basis
    functions in θ, so its rows of A are zero outside the 4·nb_p columns from there."""
    nb_t = tt.size - DEGREE - 1
    by_size: dict[int, list[np.ndarray]] = {}
    for rows in ch.folds:
        by_size.setdefault(rows.size, []).append(rows)
    out = []
    for group in by_size.values():
        rows = np.array(group)
        angle = ch.theta[rows[:, 0]]
        first = np.clip(np.searchsorted(tt, angle, side="right") - DEGREE - 1, 0,
                        nb_t - DEGREE - 1)
        out.append((rows, first * nb_p))
    return out


def _chamber_error(ch: _Chamber, basis: _Basis,
                   torques: np.ndarray | None = None) -> tuple[float, float]:
    """Σ w·e² (N·m²) of one chamber's held-out residuals over its folds, and Σ w; with
    ``torques`` (n × k), of each column fitted on the chamber's captures and weights (both
    chambers at once where they were measured at the same points alike)."""
    from scipy.linalg import lapack

    tt, tp, _, bt, bp = basis
    nb_t, nb_p = tt.size - DEGREE - 1, tp.size - DEGREE - 1
    A = (bt[ch.theta_index][:, :, None] * bp[ch.pressure_index][:, None, :]).reshape(
        ch.theta.size, -1) * ch.sqrt_w[:, None]
    if ch.grid is not None:
        b_t, b_p = bt[ch.grid[0]], bp[ch.grid[1]]
        G = np.kron(b_t.T @ b_t, b_p.T @ b_p)
    else:
        G = A.T @ A
    G += (SMOOTHING * ch.theta.size) * _penalty_gram(nb_t, nb_p)
    chol, info = lapack.dpotrf(G, lower=True)
    if info != 0:
        return math.inf, 1.0
    y = ch.torque[:, None] if torques is None else torques
    r = ch.sqrt_w[:, None] * y
    r = r - A @ lapack.dpotrs(chol, A.T @ r, lower=True)[0]
    g_inv = lapack.dpotrs(chol, np.eye(G.shape[0]), lower=True)[0]
    sq = w = 0.0
    for rows, first in _fold_windows(ch, tt, nb_p):
        width = (DEGREE + 1) * nb_p
        a_s = sliding_window_view(A, width, axis=1)[rows, first[:, None]]  # F × s × c
        g_s = sliding_window_view(g_inv, (width, width))[first, first]  # F × c × c
        h = a_s @ g_s @ a_s.transpose(0, 2, 1)
        e = np.linalg.solve(np.eye(rows.shape[1]) - h, r[rows])
        sq += float(np.sum(e * e))
        w += float(np.sum(ch.sqrt_w[rows] ** 2)) * y.shape[1]
    return sq, w


def validation_error(data: _Data, counts: tuple[int, int] | None = None, *,
                     vectors: tuple[np.ndarray, np.ndarray, float] | None = None) -> float:
    """Leave-one-angle-out RMS torque error (N·m) over both chambers of the penalised
    spline fit with these knots (``counts`` at quantiles, or full ``vectors``
    ``(tt, tp, p_top)``); inf if a chamber has no more captures than coefficients."""
    basis = data.basis_of(vectors) if vectors is not None else data.basis(counts or (0, 0))
    n_coef = (basis[0].size - DEGREE - 1) * (basis[1].size - DEGREE - 1)
    if any(ch.theta.size <= n_coef for ch in data.chambers):
        return math.inf
    one, two = data.chambers
    if data.alike and np.array_equal(one.sqrt_w, two.sqrt_w):
        sq, w = _chamber_error(one, basis, np.stack([one.torque, two.torque], axis=1))
    else:
        (s1, w1), (s2, w2) = _chamber_error(one, basis), _chamber_error(two, basis)
        sq, w = s1 + s2, w1 + w2
    return math.sqrt(sq / w) if w > 0 else math.inf


def _fix_robust_weights(data: _Data, vectors: tuple[np.ndarray, np.ndarray, float]) -> None:
    """Fix each chamber's weights to the robust fit's (Huber, :func:`reweighted`) of the
    unconstrained penalised fit with these knots ``(tt, tp, p_top)``: a spike then weighs
    as little in every candidate's fit and error as in the model's."""
    import scipy.linalg as sl

    tt, tp, p_top = vectors
    nb_t, nb_p = tt.size - DEGREE - 1, tp.size - DEGREE - 1
    for i, ch in enumerate(data.chambers):
        if ch.theta.size <= nb_t * nb_p:
            continue  # the fit refuses these knots, with its own message
        A = design_matrix(ch.theta, ch.pressure, tt, tp, data.theta_range, p_top)
        pen = (SMOOTHING * ch.theta.size) * _penalty_gram(nb_t, nb_p)
        y = ch.torque

        def solve(w: np.ndarray | None, A: np.ndarray = A, pen: np.ndarray = pen,
                  y: np.ndarray = y) -> np.ndarray:
            aw = A if w is None else A * w[:, None]
            return np.asarray(sl.solve(aw.T @ A + pen, aw.T @ y, assume_a="pos"))

        _, w = reweighted(solve, A, y, True)
        data.chambers[i] = _Chamber(ch.theta, ch.pressure, ch.torque, np.sqrt(w),
                                    ch.theta_index, ch.pressure_index, ch.folds)


def _search(score: Callable[[tuple[int, int]], float], start: tuple[int, int],
            top: tuple[int, int]) -> tuple[int, int]:
    """Counts in [0, top]: every pressure count at the starting angle count, then every
    angle count at the pressure count kept (on each line the fewest knots whose score is
    within :data:`KNOT_GAIN` of the line's least), then steps to a neighbour (one knot
    more or fewer in either direction) while one scores better by more than
    :data:`KNOT_GAIN`. Whole lines, because the score is not unimodal along one: on the
    muscle pairs no interior angle knot at all beats 1–2 and ties with 3–4."""
    best = start
    for axis in (1, 0):
        line = [(best[0], j) if axis else (j, best[1]) for j in range(top[axis] + 1)]
        scores = [score(k) for k in line]
        least = min(scores)
        best = next(k for k, v in zip(line, scores) if v <= least * (1.0 + KNOT_GAIN))
    while True:
        near = [(best[0] + a, best[1] + b) for a, b in ((0, 1), (0, -1), (1, 0), (-1, 0))
                if 0 <= best[0] + a <= top[0] and 0 <= best[1] + b <= top[1]]
        step = min(near, key=score)
        if not score(step) < score(best) * (1.0 - KNOT_GAIN):
            return best
        best = step


def choose_knots(avg: TorqueMap, theta_range: tuple[float, float],
                 pressure_range: tuple[float, float], n_theta: int, n_pressure: int, *,
                 robust: bool) -> KnotChoice:
    """The interior knot counts of a default spline fit, by leave-one-angle-out
    cross-validation (see the module's docstring).

    Parameters
    ----------
    avg : TorqueMap
        The sweep-averaged map of both chambers.
    theta_range : (float, float)
        The angle range both chambers were measured on, rad.
    pressure_range : (float, float)
        Lowest and highest measured pressure, bar.
    n_theta, n_pressure : int
        Fewest distinct angles and pressures of a chamber.
    robust : bool
        Weight the captures as the robust fit does (weights fixed from a first fit with
        the starting counts).

    Returns
    -------
    KnotChoice
        ``source="cross-validated"``, every candidate tried and the least error.
    """
    data = _Data(avg, theta_range, pressure_range)
    top = knot_bounds(n_theta, n_pressure)
    start = (min(8, n_theta // 3, top[0]), min(6, n_pressure // 2, top[1]))
    if robust:
        _fix_robust_weights(data, data._vectors(start))
    tried: dict[tuple[int, int], float] = {}

    def score(counts: tuple[int, int]) -> float:
        if counts not in tried:
            tried[counts] = validation_error(data, counts)
        return tried[counts]

    best = _search(score, start, top)
    return KnotChoice("cross-validated", best, tried[best],
                      tuple(KnotCandidate(k, v) for k, v in tried.items()),
                      sum(len(ch.folds) for ch in data.chambers))


def _cumulative(x: np.ndarray, nb_p: int) -> np.ndarray:
    """``x @ kron(I, tril(ones((nb_p, nb_p))))``: each block of ``nb_p`` columns summed
    from the right (column k of a block becomes the sum of its columns k and after)."""
    blocks = x.reshape(x.shape[0], -1, nb_p)
    return np.asarray(blocks[..., ::-1].cumsum(axis=-1)[..., ::-1].reshape(x.shape))


def model_validation_error(avg: TorqueMap, theta_range: tuple[float, float],
                           vectors: tuple[np.ndarray, np.ndarray, float],
                           coefficients: Sequence[np.ndarray], weights: Sequence[np.ndarray],
                           monotone: bool) -> tuple[float, int]:
    """The fitted model's own leave-one-angle-out RMS torque error (N·m), and the number of
    staircases held out.

    The fit is penalised least squares in the coefficients, with its robust ``weights``
    and, if ``monotone``, the steps of the coefficients along p that the bound-constrained
    solution holds at 0 (the active set): with those held, the model is the plain
    least-squares solution in the free steps (the optimality conditions of the bounded
    problem), and each staircase's held-out residuals follow from the hat matrix as for
    the candidates. What refitting would change beyond that is which steps are held
    (benchmarks/results/knots.md compares it with refitting).

    Parameters
    ----------
    avg : TorqueMap
        The sweep-averaged map the model was fitted to.
    theta_range : (float, float)
        Its angle range, rad.
    vectors : (ndarray, ndarray, float)
        The model's full knot vectors in θ (rad) and p (bar), and p_top (bar).
    coefficients : sequence of ndarray
        Each chamber's coefficient table C[j, k], N·m.
    weights : sequence of ndarray
        Each chamber's robust weights, one per averaged capture.
    monotone : bool
        Whether the fit held the steps along p non-negative.
    """
    from scipy.linalg import lapack

    tt, tp, p_top = vectors
    nb_t, nb_p = tt.size - DEGREE - 1, tp.size - DEGREE - 1
    data = _Data(avg, theta_range, (0.0, p_top))
    pen = _penalty_gram(nb_t, nb_p)
    if monotone:  # in the steps: C[j, k] = Σ_{m ≤ k} D[j, m], so X·T sums X's columns back
        pen = _cumulative(_cumulative(pen, nb_p).T, nb_p)
    sq = w = 0.0
    for ch, coef, wts in zip(data.chambers, coefficients, weights):
        grid = np.ones((nb_t, nb_p), dtype=bool)
        if monotone:
            grid[:, 1:] = np.diff(coef, axis=1) > 1e-12 * max(1.0, float(np.max(np.abs(coef))))
        free = grid.ravel()
        sqrt_w = np.sqrt(wts)
        A = design_matrix(ch.theta, ch.pressure, tt, tp, theta_range, p_top)
        if monotone:
            A = _cumulative(A, nb_p)
        A = A[:, free] * sqrt_w[:, None]
        G = A.T @ A + (SMOOTHING * ch.theta.size) * pen[np.ix_(free, free)]
        chol, info = lapack.dpotrf(G, lower=True)
        if info != 0:
            return math.inf, 0
        r = sqrt_w * ch.torque
        r = r - A @ lapack.dpotrs(chol, A.T @ r, lower=True)[0]
        g_inv = lapack.dpotrs(chol, np.eye(G.shape[0]), lower=True)[0]
        for rows, _ in _fold_windows(ch, tt, nb_p):
            a_s = A[rows]  # F × s × free columns
            h = a_s @ g_inv @ a_s.transpose(0, 2, 1)
            e = np.linalg.solve(np.eye(rows.shape[1]) - h, r[rows][:, :, None])
            sq += float(np.sum(e * e))
            w += float(np.sum(wts[rows]))
    return (math.sqrt(sq / w) if w > 0 else math.inf), sum(len(c.folds) for c in data.chambers)
