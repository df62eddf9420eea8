"""Allocation for models nonlinear in pressure: bounded Gauss–Newton whose step is the
exact box QP, started from the best point of a coarse grid. Plain floats (numba compiles
this source for the hot path, like :mod:`.box_qp`).

The problem at a fixed angle is the weighted QP's objective with the model's own τ(p) and
K(p): minimise w_τ(τ(p) − τ_d)² + w_K(K(p) − K_d)² over the (rate-limited) box, or the
lexicographic version with a priority. τ and K are sums of one-pressure functions, so:

1. **Start**: the objective on a G × G grid over the box (both ends included); the best
   grid point is the start, its linearisation from the same values (on a side of the box
   without a rate limit, tables). This is what keeps the iteration out of a poor local
   minimum: a local minimum must beat every grid point to be chosen.
2. **Gauss–Newton**: at p, the model is linearised ([τ, K] ≈ [τ, K](p) + E(p)·s) and the
   exact box QP of the linearisation (:func:`.box_qp.solve`) in the step
   s — the residual as its demand, the box shifted by p — gives the step. A step is taken
   only if it lowers the objective, halving it up to ``HALVINGS`` times; where none does
   although the demand is not met (weighted), up to ``DAMPINGS`` Levenberg–Marquardt
   steps, ever more damped (:func:`_damped`), are tried instead. The iteration stops when
   a step moves less than ``STEP_TOL`` or cannot lower the objective (weighted, where the
   QP does not meet the demand: already when the linearisation predicts no decrease above
   the merit tolerance, :func:`_no_gain`), or after ``MAX_ITER`` iterations.
3. **Restart**: if the end's linearisation is singular because a chamber's column of E is
   zero (to ``RANK_TOL`` relative) — a muscle left slack, where the model is flat in its
   pressure and no step can see that more air would engage it — Gauss–Newton runs once
   more from that chamber's next grid pressure up, and the better end is kept.
4. **Result**: the last point (in the box, never worse than the grid start) and the code
   of the QP at its linearisation: CODE_MET, CODE_SATURATED, CODE_NOT_UNIQUE — or
   CODE_ITERATION_CAP if the cap ended the iteration while steps still moved more than
   ``STEP_TOL``, or if no step could lower the objective although the linearisation says
   the demand can be met (the result is then not certified). With a priority, each trial
   point gets a second-order correction back onto the prioritised error's level set.

Cost is bounded and deterministic: at most 2·G chamber evaluations and G² sums for the
start, and at most 2 × ``MAX_ITER`` × (1 + ``HALVINGS`` + ``DAMPINGS``) model evaluations
and as many QPs after it (the restart included); two scratch arrays per demand (the cell
cache, and the grid's 8·G values and G² merits) are the only allocations (the C port
keeps both on the stack).

The model is given as tables built once (:func:`recopt.allocation.families.spline_tables`): each
chamber's tensor-product B-spline in the power basis per knot cell (:func:`cells`), the
two knot vectors, and the chambers and their ∂/∂p at the fixed pressures of the full
box's start grid and of the passive terms as cubics in the angle (:func:`fixed`). A
chamber evaluation is then a knot span (a count of knots, no search), a cubic in the
pressure, and — once per cell and demand — cubics in the angle for that cell's
coefficients (both in Estrin's form, :func:`_chamber`). The same source is compiled by
numba and ported line by line to C (``recopt.codegen``), the two bit for bit alike.
"""

from __future__ import annotations

import math

import numpy as np

from .box_qp import RANK_TOL
from .box_qp import solve as qp_solve
from .codes import (
    CODE_ITERATION_CAP,
    CODE_MET,
    CODE_NOT_UNIQUE,
    CODE_SATURATED,
    PRIORITY_STIFFNESS,
    PRIORITY_TORQUE,
)

__all__ = ["DAMPINGS", "DAMPING_GROWTH", "DAMPING_START", "GRID", "HALVINGS", "MAX_ITER",
           "MERIT_FLOOR", "MERIT_TOL", "STEP_TOL", "cells", "chamber_grid", "evaluate",
           "fixed", "fixed_pressures", "linearisation", "model_at", "objective", "solve",
           "solve_at"]

#: Points per axis of the start grid: a local minimum must beat every grid point to be
#: chosen, so the grid is what keeps the iteration out of poor basins; more points, more
#: structure resolved, at 2·GRID chamber evaluations per demand (the sizes it was chosen
#: by are in docs/pneumatic-muscles.md).
GRID = 5
#: Most Gauss–Newton iterations.
MAX_ITER = 50
#: Most halvings of a step that does not lower the objective.
HALVINGS = 8
#: Levenberg–Marquardt steps tried when the line search finds no lower point (weighted
#: objective, demand not met), their damping λ (the merit's units per bar², as EᵀWE)
#: from DAMPING_START × trace(EᵀWE), × DAMPING_GROWTH each.
DAMPINGS = 6
DAMPING_START = 1e-3
DAMPING_GROWTH = 10.0
#: A step shorter than this times ``(1 + |p|)`` in both pressures ends the iteration:
#: converged.
STEP_TOL = 1e-10
#: Two merits whose primaries differ by at most this, relative, are equal in the primary
#: (then the secondary decides); the floor keeps the tolerance positive at zero.
MERIT_TOL = 1e-12
MERIT_FLOOR = 1e-300


def cells(coef, tt, tp) -> np.ndarray:
    """Each chamber's spline as one polynomial per knot cell, the form the hot path
    evaluates: ``out[c, i, j, m, n]`` (m < 4) is the coefficient of v^m·u^n on the cell of
    angle span i + 3 and pressure span j + 3 (see :func:`_span`), v = θ − tt[i + 3] (rad),
    u = p − tp[j + 3] (bar); rows m = 4, 5 are those of the ∂/∂θ cubic (:func:`_slope_rows`).
    The same tensor-product B-spline in the power basis, by scipy's ``PPoly.from_spline``
    along each axis in turn; built once per model, in Python.

    ``coef`` (2, n_θ, n_p): the chambers' B-spline coefficients (N·m); ``tt``, ``tp``: the
    knot vectors."""
    from scipy.interpolate import PPoly

    n_t, n_p = coef.shape[1], coef.shape[2]
    out = np.empty((2, n_t - 3, n_p - 3, 4, 4))
    for c in range(2):
        # along p, each angle coefficient's spline: [i, 3 − n, j] is u^n on interval j
        along_p = np.array([PPoly.from_spline((tp, coef[c, i], 3)).c for i in range(n_t)])
        for j in range(3, n_p):
            for n in range(4):  # along θ, each of those coefficients' spline
                along_t = PPoly.from_spline((tt, along_p[:, 3 - n, j], 3)).c
                out[c, :, j - 3, :, n] = along_t[::-1, 3:n_t].T
    return _slope_rows(out, -2)


def _slope_rows(cubic: np.ndarray, axis: int) -> np.ndarray:
    """``cubic`` with two rows appended along ``axis``, which holds a cubic's coefficients
    f₀…f₃: 3·f₃ and 2·f₂, so that its derivative is (3f₃·x + 2f₂)·x + f₁ without the two
    products per evaluation (the same numbers: each product rounds once either way)."""
    f = np.moveaxis(cubic, axis, 0)
    return np.moveaxis(np.concatenate([f, [3.0 * f[3], 2.0 * f[2]]]), 0, axis)


def fixed(cl, tt, tp, p_min: float, p_max: float, grid: int) -> np.ndarray:
    """Each chamber and its ∂/∂p at the pressures every demand of the full box
    [p_min, p_max] evaluates at (:func:`fixed_pressures`: the start grid's and, last, 0 bar
    for the passive terms) as cubics in the angle: ``out[i, c, m, a]`` multiplies v^m
    (rad^m) on span i + 3, in the chamber's value (N·m) for m < 4 and in its ∂/∂p
    (N·m/bar) at v^(m − 6) for 6 ≤ m < 10; rows 4, 5 and 10, 11 are those of the cubics'
    ∂/∂θ (:func:`_slope_rows`). From :func:`cells`, Horner in u; a demand reads one row i.
    Built once per allocator, in Python."""
    n_p = tp.shape[0] - 4
    out = np.empty((cl.shape[1], 2, 8, grid + 1))
    for a, p in enumerate(fixed_pressures(p_min, p_max, grid)):
        ip = _span(tp, n_p, p)
        u = p - tp[ip]
        w = cl[:, :, ip - 3, :4]  # (2, angle spans, m, n)
        out[:, :, :4, a] = (((w[..., 3] * u + w[..., 2]) * u + w[..., 1]) * u
                            + w[..., 0]).transpose(1, 0, 2)
        out[:, :, 4:, a] = ((3.0 * w[..., 3] * u + 2.0 * w[..., 2]) * u
                            + w[..., 1]).transpose(1, 0, 2)
    return np.concatenate([_slope_rows(out[:, :, :4], 2), _slope_rows(out[:, :, 4:], 2)],
                          axis=2)


def fixed_pressures(p_min: float, p_max: float, grid: int) -> list[float]:
    """The pressures (bar) :func:`fixed` tabulates: the start grid's over the full box
    (:func:`_grid_pressure`) and, last, 0 bar (the passive terms)."""
    return [_grid_pressure(p_min, p_max, a, grid) for a in range(grid)] + [0.0]


def _span(t, n_basis: int, x: float) -> int:
    """Index i (3 ≤ i < n_basis) of the knot interval t[i] ≤ x < t[i+1]; the end
    intervals take what lies beyond them. Counts the interior knots at or below x: the
    same comparisons whatever x is, no search (a NaN x gets span 3)."""
    i = 3
    for m in range(4, n_basis):
        if x >= t[m]:
            i += 1
    return i


def _demand(cl, tt, theta: float) -> tuple:
    """A demand's evaluation state: an empty cell cache (see :func:`_chamber`) and the
    angle's span and offset into it (rad)."""
    it = _span(tt, tt.shape[0] - 4, theta)
    return np.zeros((2, cl.shape[2], 13)), it, theta - tt[it]


def _fixed(fx, it: int, v: float, c: int, a: int) -> tuple[float, float]:
    """Chamber c's value and ∂/∂θ at the a-th of the :func:`fixed` pressures and the
    demand's angle (span ``it``, offset v): Horner in v."""
    f = fx[it - 3, c]
    return (((f[3, a] * v + f[2, a]) * v + f[1, a]) * v + f[0, a],
            (f[4, a] * v + f[5, a]) * v + f[1, a])


def _fixed_slopes(fx, it: int, v: float, c: int, a: int) -> tuple[float, float]:
    """:func:`_fixed` for chamber c's ∂/∂p: its ∂/∂p and ∂²/∂θ∂p there."""
    f = fx[it - 3, c]
    return (((f[9, a] * v + f[8, a]) * v + f[7, a]) * v + f[6, a],
            (f[10, a] * v + f[11, a]) * v + f[7, a])


def _passive(fx, it: int, v: float, params) -> tuple[float, float]:
    """The passive terms counted once: half of c₂ − c₁ and of their ∂/∂θ at 0 bar (the
    last :func:`fixed` pressure; zero with ``passive="paper"``)."""
    if params[3] > 0.5:
        a = fx.shape[3] - 1
        w1, d1 = _fixed(fx, it, v, 0, a)
        w2, d2 = _fixed(fx, it, v, 1, a)
        return 0.5 * (w2 - w1), 0.5 * (d2 - d1)
    return 0.0, 0.0


def _chamber(cl, tp, cache, it: int, v: float, c: int, p: float) -> tuple:
    """Chamber c's value, ∂/∂p, ∂/∂θ and ∂²/∂θ∂p at p and the demand's angle (span
    ``it``, offset v). The cell's cubic in u at this angle — its value's and its ∂/∂θ's
    coefficients, cubics in v, and each one's :func:`_slope_rows` — is computed on the
    cell's first use in the demand and kept in ``cache[c, j]`` (its last entry 1 once
    filled). Both polynomials are evaluated in Estrin's form, (f₃x + f₂)x² + (f₁x + f₀):
    the hot path waits on them in every step, and this form's two halves run side by
    side (two multiply-adds deep instead of Horner's three)."""
    ip = _span(tp, tp.shape[0] - 4, p)
    w = cache[c, ip - 3]
    if w[12] == 0.0:
        a = cl[c, it - 3, ip - 3]
        v2 = v * v
        for n in range(4):
            w[n] = (a[3, n] * v + a[2, n]) * v2 + (a[1, n] * v + a[0, n])
            w[4 + n] = a[4, n] * v2 + (a[5, n] * v + a[1, n])
        w[8] = 3.0 * w[3]
        w[9] = 2.0 * w[2]
        w[10] = 3.0 * w[7]
        w[11] = 2.0 * w[6]
        w[12] = 1.0
    u = p - tp[ip]
    u2 = u * u
    val = (w[3] * u + w[2]) * u2 + (w[1] * u + w[0])
    dp = w[8] * u2 + (w[9] * u + w[1])
    dt = (w[7] * u + w[6]) * u2 + (w[5] * u + w[4])
    dtp = w[10] * u2 + (w[11] * u + w[5])
    return val, dp, dt, dtp


def _model(cl, tp, cache, it: int, v: float, base_t: float, base_k: float, p1: float,
           p2: float) -> tuple:
    """τ, K and E at (p1, p2): τ = c₂ − c₁ − base_t, K = −(∂c₂/∂θ − ∂c₁/∂θ − base_k)."""
    v1, dp1, dt1, dtp1 = _chamber(cl, tp, cache, it, v, 0, p1)
    v2, dp2, dt2, dtp2 = _chamber(cl, tp, cache, it, v, 1, p2)
    tau = v2 - v1 - base_t
    k = -(dt2 - dt1 - base_k)
    return tau, k, -dp1, dp2, dtp1, -dtp2


def _pair(cl, tp, cache, it: int, v: float, base_t: float, base_k: float, p1: float,
          p2: float, m1: tuple, m2: tuple) -> tuple:
    """:func:`_model` with each chamber's last evaluation remembered (``m1``, ``m2``: its
    pressure, value, ∂/∂p, ∂/∂θ, ∂²/∂θ∂p): on a box edge one pressure stays put, and its
    chamber is not evaluated again. Returns (τ, K, E₁₁, E₁₂, E₂₁, E₂₂, m1, m2), the same
    numbers as :func:`_model`."""
    if p1 != m1[0]:
        a, dp, dt, dtp = _chamber(cl, tp, cache, it, v, 0, p1)
        m1 = (p1, a, dp, dt, dtp)
    if p2 != m2[0]:
        a, dp, dt, dtp = _chamber(cl, tp, cache, it, v, 1, p2)
        m2 = (p2, a, dp, dt, dtp)
    tau = m2[1] - m1[1] - base_t
    k = -(m2[3] - m1[3] - base_k)
    return tau, k, -m1[2], m2[2], m1[4], -m2[4], m1, m2


#: A chamber memo of :func:`_pair` that matches no pressure.
_NO_MEMO = (math.nan, 0.0, 0.0, 0.0, 0.0)


def _grid_pressure(lo: float, hi: float, a: int, grid: int) -> float:
    """The a-th of the start grid's ``grid`` pressures from lo to hi, both included (bar);
    :func:`fixed` tabulates the chambers at these for the full box."""
    return lo + (hi - lo) * (a / (grid - 1))


def _merit(params, tau: float, k: float, tau_d: float, k_d: float) -> tuple[float, float]:
    """(primary, secondary) objective: weighted → (w_τ e_τ² + w_K e_K², 0); with a priority
    the prioritised term first."""
    return _merit_of(params, tau - tau_d, k - k_d)


def _merit_of(params, et: float, ek: float) -> tuple[float, float]:
    """:func:`_merit` of the errors e_τ = τ − τ_d and e_K = K − K_d."""
    ft = params[0] * et * et
    fk = params[1] * ek * ek
    if params[2] == PRIORITY_TORQUE:
        return ft, fk
    if params[2] == PRIORITY_STIFFNESS:
        return fk, ft
    return ft + fk, 0.0


def _limits(b0: float) -> tuple[float, float]:
    """The primaries below which a merit is lower than one of primary b0, and at or below
    which the secondary decides: b0 ∓ its tolerance (NaN, inf for b0 = inf)."""
    tol = MERIT_TOL * (abs(b0) + MERIT_FLOOR)
    return b0 - tol, b0 + tol


def _better(a0: float, a1: float, b0: float, b1: float) -> bool:
    """Whether merit (a0, a1) is lower than (b0, b1): the primary decides unless the two
    are equal to rounding, then the secondary."""
    below, upto = _limits(b0)
    return a0 < below or (a0 <= upto and a1 < b1)


def _no_gain(params, e11: float, e12: float, e21: float, e22: float, d1: float, d2: float,
             s1: float, s2: float, m0: float) -> bool:
    """Whether the linearisation predicts that the full step s lowers the weighted merit
    m0 (of the residual d = demand − [τ, K]) by no more than its tolerance
    (:func:`_better`). Gauss–Newton's line search then finds no lower point (a decrease
    the linearisation does not predict above the merit's rounding is not one the model
    has), so the iteration ends as after a failed search, without the search's nine trial
    points (docs/pneumatic-muscles.md has how this was checked). (Not with a priority:
    there the second-order correction moves the trial points off the linearisation's
    prediction; nor where the QP meets the demand: its prediction is zero to rounding, and
    the search decides.)"""
    f0, _ = _merit_of(params, e11 * s1 + e12 * s2 - d1, e21 * s1 + e22 * s2 - d2)
    return not _better(f0, 0.0, m0, 0.0)


def solve(cl, tt, tp, fx, params, theta: float, tau_d: float, k_d: float,
          lo1: float, hi1: float, lo2: float, hi2: float) -> tuple:
    """The nonlinear allocation at one angle.

    ``cl``: the chambers' polynomial cells (:func:`cells`, N·m); ``tt``, ``tp``: knot
    vectors (rad, bar); ``fx``: the fixed-pressure cubics (:func:`fixed`); ``params``:
    w_τ, w_K, priority code, passive (1: counted once), grid points, iteration cap, and
    the box ``fx`` was built for, p_min, p_max (bar). Returns (p1, p2, code, e11, e12,
    e21, e22, r1, r2): the pressures, the result code and the linearisation at them
    ([τ, K] = E·p + r there).
    """
    cache, it, v = _demand(cl, tt, theta)
    base_t, base_k = _passive(fx, it, v, params)
    grid = int(params[4])
    # 1. the start: the best point of a grid over the box. Each chamber is evaluated once
    # per grid pressure (one small scratch array: 2·grid evaluations instead of grid²); on
    # a side of the box that is the full [p_min, p_max] (no rate limit this call), from
    # the fixed tables
    # chamber c's value, ∂/∂θ, ∂/∂p, ∂²/∂θ∂p in rows 4c…4c + 3; rows 8 + a and
    # 8 + grid + a: the merit's primary and secondary at the grid points (a, ·)
    vals = np.empty((8 + 2 * grid, grid))
    full1 = lo1 == params[6] and hi1 == params[7]
    full2 = lo2 == params[6] and hi2 == params[7]
    for c in range(2):
        lo, hi = (lo1, hi1) if c == 0 else (lo2, hi2)
        for a in range(grid):
            if full1 if c == 0 else full2:  # the slopes only at the start (below)
                vals[4 * c, a], vals[4 * c + 1, a] = _fixed(fx, it, v, c, a)
            else:
                (vals[4 * c, a], vals[4 * c + 2, a], vals[4 * c + 1, a],
                 vals[4 * c + 3, a]) = _chamber(cl, tp, cache, it, v, c,
                                                _grid_pressure(lo, hi, a, grid))
    # e_τ = c₂ − (c₁ + base_t + τ_d), e_K = (∂c₁/∂θ + base_k − K_d) − ∂c₂/∂θ: per grid
    # point two differences with what is fixed along the row. The start (ja, jb): of the
    # points whose primary is the least to the merit tolerance (_limits), the one with
    # the least secondary, the first of equals — found with one comparison each past the
    # least primary, which is taken first (the C takes it row by row, in parallel chains
    # without branches: the minimum is the same in any order)
    m0 = math.inf
    for a in range(grid):
        xa = vals[0, a] + base_t + tau_d
        ya = vals[1, a] + base_k - k_d
        for b in range(grid):
            vals[8 + a, b], vals[8 + grid + a, b] = _merit_of(params, vals[4, b] - xa,
                                                              ya - vals[5, b])
            m0 = min(m0, vals[8 + a, b])
    _, upto = _limits(m0)
    best = 0
    m1 = math.inf
    for j in range(grid * grid):
        a, b = j // grid, j % grid
        if vals[8 + a, b] <= upto and vals[8 + grid + a, b] < m1:
            best, m1 = j, vals[8 + grid + a, b]
            if params[2] == 0:
                break  # every secondary is 0: none after it is lower
    ja, jb = best // grid, best % grid
    m0 = vals[8 + ja, jb]
    p1 = _grid_pressure(lo1, hi1, ja, grid)
    p2 = _grid_pressure(lo2, hi2, jb, grid)
    # the start's linearisation from the same values, a chamber's slopes on a full side
    # from the fixed tables (its cells are often not needed again)
    if full1:
        vals[2, ja], vals[3, ja] = _fixed_slopes(fx, it, v, 0, ja)
    if full2:
        vals[6, jb], vals[7, jb] = _fixed_slopes(fx, it, v, 1, jb)
    n1 = (p1, vals[0, ja], vals[2, ja], vals[1, ja], vals[3, ja])
    n2 = (p2, vals[4, jb], vals[6, jb], vals[5, jb], vals[7, jb])
    # 2. Gauss–Newton with the exact box QP as the step
    p1, p2, m0, m1, code, converged, tau, k, e11, e12, e21, e22 = _descend(
        cl, tp, cache, it, v, base_t, base_k, params, tau_d, k_d, lo1, hi1, lo2, hi2, p1, p2,
        m0, m1, n1, n2)
    # 3. a chamber left slack (its column of E zero to RANK_TOL relative: the iteration
    # cannot see that more air would engage it) gets one restart, from its next grid
    # pressure up; the better of the two ends is the result
    if code == CODE_NOT_UNIQUE:
        up = s1 = s2 = math.nan
        flat = RANK_TOL * max(abs(e11), abs(e12), abs(e21), abs(e22))
        if abs(e11) + abs(e21) <= flat:
            up = _grid_above(lo1, hi1, grid, p1)
            s1, s2 = up, p2
        elif abs(e12) + abs(e22) <= flat:
            up = _grid_above(lo2, hi2, grid, p2)
            s1, s2 = p1, up
        if up == up:
            t_s, k_s, _, _, _, _ = _model(cl, tp, cache, it, v, base_t, base_k, s1, s2)
            f0, f1 = _merit(params, t_s, k_s, tau_d, k_d)
            q = _descend(cl, tp, cache, it, v, base_t, base_k, params, tau_d, k_d, lo1, hi1,
                         lo2, hi2, s1, s2, f0, f1, _NO_MEMO, _NO_MEMO)
            if _better(q[2], q[3], m0, m1):
                p1, p2, m0, m1, code, converged, tau, k, e11, e12, e21, e22 = q
    r1 = tau - (e11 * p1 + e12 * p2)
    r2 = k - (e21 * p1 + e22 * p2)
    if not converged:
        code = CODE_ITERATION_CAP
    return p1, p2, code, e11, e12, e21, e22, r1, r2


def _grid_above(lo: float, hi: float, grid: int, p: float) -> float:
    """The least of the start grid's pressures from lo to hi above p (NaN if none)."""
    for a in range(grid):
        g = _grid_pressure(lo, hi, a, grid)
        if g > p:
            return g
    return math.nan


def _descend(cl, tp, cache, it: int, v: float, base_t: float, base_k: float, params,
             tau_d: float, k_d: float, lo1: float, hi1: float, lo2: float, hi2: float,
             p1: float, p2: float, m0: float, m1: float, n1: tuple, n2: tuple) -> tuple:
    """Gauss–Newton from (p1, p2), whose merit is (m0, m1): the exact box QP of the
    linearisation as the step, a halving line search (with a priority, a second-order
    correction; without one, damped steps where no halving helps), at most ``params[5]``
    iterations. ``n1``, ``n2``: the chambers' memos of :func:`_pair` to start with (the
    start's values, or ``_NO_MEMO``). Returns (p1, p2, m0, m1, code, converged, τ, K, E₁₁,
    E₁₂, E₂₁, E₂₂) at the end."""
    max_iter = int(params[5])
    tau, k, e11, e12, e21, e22, n1, n2 = _pair(cl, tp, cache, it, v, base_t, base_k, p1, p2,
                                                n1, n2)
    code = CODE_SATURATED
    converged = False
    for _ in range(max_iter):
        # the QP of the linearisation in the step s = q − p: the demand is the residual,
        # the box shifted by p (the same problem as in q, without the cancellation of
        # forming r = [τ, K] − E·p)
        d1 = tau_d - tau
        d2 = k_d - k
        s1, s2, code = qp_solve(e11, e12, e21, e22, d1, d2, params[0], params[1],
                                int(params[2]), lo1 - p1, hi1 - p1, lo2 - p2, hi2 - p2)
        if abs(s1) <= STEP_TOL * (1.0 + abs(p1)) and abs(s2) <= STEP_TOL * (1.0 + abs(p2)):
            converged = True
            break
        if params[2] == 0 and code != CODE_MET and _no_gain(params, e11, e12, e21, e22, d1,
                                                            d2, s1, s2, m0):
            converged = True  # a stationary point on the box's boundary
            break
        # trial points: the step, halved up to HALVINGS times; then, if the demand is not
        # met (weighted), Levenberg–Marquardt targets ever more damped: where the
        # linearisation misleads (its target, far off, is no better a 256th of the way),
        # they turn toward steepest descent
        t1, t2 = s1, s2  # the step halved h times (exactly: by a power of two)
        lam = 0.0  # the damping, set once the halvings have failed (0: none to try)
        accepted = False
        for h in range(HALVINGS + 1 + DAMPINGS):
            if h <= HALVINGS:
                c1 = min(max(p1 + t1, lo1), hi1)
                c2 = min(max(p2 + t2, lo2), hi2)
                t1 *= 0.5
                t2 *= 0.5
            else:
                if h == HALVINGS + 1 and code != CODE_MET and params[2] == 0:
                    lam = DAMPING_START * (params[0] * (e11 * e11 + e12 * e12)
                                           + params[1] * (e21 * e21 + e22 * e22))
                if not lam > 0.0:
                    break
                c1, c2 = _damped(e11, e12, e21, e22, d1, d2, params, p1, p2, lam, lo1, hi1,
                                 lo2, hi2)
                lam *= DAMPING_GROWTH
            t_c, k_c, f11, f12, f21, f22, n1, n2 = _pair(cl, tp, cache, it, v, base_t, base_k,
                                                         c1, c2, n1, n2)
            if params[2] != 0:
                # with a priority the prioritised error acts as a constraint: a second-order
                # correction (one Newton step back onto it, least norm) keeps the curvature
                # of the step along it from rejecting every step (SQP's Maratos effect)
                if params[2] == PRIORITY_TORQUE:
                    g1, g2, err = f11, f12, t_c - tau_d
                else:
                    g1, g2, err = f21, f22, k_c - k_d
                gg = g1 * g1 + g2 * g2
                if gg > 0.0:
                    c1 = min(max(c1 - err * g1 / gg, lo1), hi1)
                    c2 = min(max(c2 - err * g2 / gg, lo2), hi2)
                    t_c, k_c, f11, f12, f21, f22, n1, n2 = _pair(cl, tp, cache, it, v,
                                                                 base_t, base_k, c1, c2,
                                                                 n1, n2)
            f0, f1 = _merit(params, t_c, k_c, tau_d, k_d)
            if _better(f0, f1, m0, m1):
                p1, p2, m0, m1 = c1, c2, f0, f1
                tau, k, e11, e12, e21, e22 = t_c, k_c, f11, f12, f21, f22
                accepted = True
                break
        if not accepted:  # no step lowers the objective: a stationary point, unless the
            # linearisation claims the demand is met — then it is merely uncertified
            converged = code != CODE_MET
            break
    return p1, p2, m0, m1, code, converged, tau, k, e11, e12, e21, e22


def _damped(e11: float, e12: float, e21: float, e22: float, d1: float, d2: float, params,
            p1: float, p2: float, lam: float, lo1: float, hi1: float, lo2: float,
            hi2: float) -> tuple[float, float]:
    """The Levenberg–Marquardt target p + s: s minimises the linearisation's objective in
    the step (residual d) plus λ‖s‖² (λ > 0; (EᵀWE + λI)·s = EᵀW·d by Cramer's rule),
    clipped to the box — for λ large a short step down the gradient, projected onto the
    box."""
    wt, wk = params[0], params[1]
    a = wt * e11 * e11 + wk * e21 * e21 + lam
    b = wt * e11 * e12 + wk * e21 * e22
    c = wt * e12 * e12 + wk * e22 * e22 + lam
    g1 = wt * e11 * d1 + wk * e21 * d2
    g2 = wt * e12 * d1 + wk * e22 * d2
    det = a * c - b * b
    return (min(max(p1 + (c * g1 - b * g2) / det, lo1), hi1),
            min(max(p2 + (a * g2 - b * g1) / det, lo2), hi2))


def linearisation(cl, tt, tp, fx, params, theta: float, p1: float, p2: float) -> tuple:
    """(τ, K, E₁₁, E₁₂, E₂₁, E₂₂) of the tables at one point (θ in the valid range)."""
    cache, it, v = _demand(cl, tt, theta)
    base_t, base_k = _passive(fx, it, v, params)
    return _model(cl, tp, cache, it, v, base_t, base_k, p1, p2)


def evaluate(cl, tt, tp, fx, params, theta: float, p1: float, p2: float) -> tuple:
    """(τ, K) of the tables at one point (θ in the valid range)."""
    m = linearisation(cl, tt, tp, fx, params, theta, p1, p2)
    return m[0], m[1]


def objective(cl, tt, tp, fx, params, theta: float, tau_d: float, k_d: float,
              p1: float, p2: float) -> tuple:
    """The weighted objective w_τ(τ − τ_d)² + w_K(K − K_d)² at (p1, p2) and its gradient
    (for references and cross-checks; not on the hot path)."""
    tau, k, e11, e12, e21, e22 = linearisation(cl, tt, tp, fx, params, theta, p1, p2)
    et = params[0] * (tau - tau_d)
    ek = params[1] * (k - k_d)
    f = et * (tau - tau_d) + ek * (k - k_d)
    return f, 2.0 * (et * e11 + ek * e21), 2.0 * (et * e12 + ek * e22)


def chamber_grid(cl, tt, tp, fx, theta: float, chamber: int, pressures, out) -> None:
    """Chamber ``chamber`` (0 or 1) at ``theta`` and each of ``pressures``: value into
    ``out[0]``, ∂/∂θ into ``out[1]`` (for the dense-grid reference)."""
    cache, it, v = _demand(cl, tt, theta)
    for i in range(pressures.shape[0]):
        a, _, dt, _ = _chamber(cl, tp, cache, it, v, chamber, pressures[i])
        out[0, i] = a
        out[1, i] = dt


def model_at(tables, params, th: float, z: float, p1: float, p2: float) -> tuple[float,
                                                                                 float]:
    """The pipeline's hook: torque (N·m) and stiffness (N·m/rad) at (p1, p2) bar, angle
    ``th``; ``tables`` = (cells, tt, tp, fixed). The family has no hysteresis band: z is
    not read."""
    cl, tt, tp, fx = tables
    return evaluate(cl, tt, tp, fx, params, th, p1, p2)


def solve_at(tables, params, th: float, z: float, tau_d: float, k_d: float, lo1: float,
             hi1: float, lo2: float, hi2: float) -> tuple:
    """The pipeline's hook: :func:`solve` at angle ``th`` (z is not read). Returns (p1, p2,
    code, E₁₁, E₁₂, E₂₁, E₂₂, r₁, r₂)."""
    cl, tt, tp, fx = tables
    return solve(cl, tt, tp, fx, params, th, tau_d, k_d, lo1, hi1, lo2, hi2)
