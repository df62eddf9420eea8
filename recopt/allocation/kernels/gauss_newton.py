"""The local part of the nonlinear allocation: bounded Gauss–Newton whose step is the exact
box QP, started from the best point of a coarse grid. Plain floats (numba compiles this
source for the hot path, like :mod:`.box_qp`); :mod:`.branch_and_bound` then certifies its
end as the global optimum, or finds and polishes a better one.

The problem at a fixed angle is the weighted QP's objective with the model's own τ(p) and
K(p): minimise w_τ(τ(p) − τ_d)² + w_K(K(p) − K_d)² over the (rate-limited) box, or the
lexicographic version with a priority (:mod:`.merit`). τ and K are sums of one-pressure
functions, so:

1. **Start**: the objective on a G × G grid over the box (both ends included); the best
   grid point is the start, its linearisation from the same values (on a side of the box
   without a rate limit, tables).
2. **Gauss–Newton**: at p, the model is linearised ([τ, K] ≈ [τ, K](p) + E(p)·s) and the
   exact box QP of the linearisation (:func:`.box_qp.solve`) in the step
   s — the residual as its demand, the box shifted by p — gives the step. A step is taken
   only if it lowers the objective, halving it up to ``HALVINGS`` times; where none does
   although the demand is not met (weighted), up to ``DAMPINGS`` Levenberg–Marquardt
   steps, ever more damped (:func:`damped`), are tried instead. The iteration stops when
   a step moves less than ``STEP_TOL`` or cannot lower the objective (weighted, where the
   QP does not meet the demand: already when the linearisation predicts no decrease above
   the merit tolerance, :func:`no_gain`), or after ``MAX_ITER`` iterations.
3. **Restart**: if the end's linearisation is singular because a chamber's column of E is
   zero (to ``RANK_TOL`` relative) — a muscle left slack, where the model is flat in its
   pressure and no step can see that more air would engage it — Gauss–Newton runs once
   more from that chamber's next grid pressure up, and the better end is kept.

The end: the last point (in the box, never worse than the grid start), its merit, and the
code of the QP at its linearisation: CODE_MET, CODE_SATURATED, CODE_NOT_UNIQUE, with
``converged`` False if the cap ended the iteration while steps still moved more than
``STEP_TOL``, or if no step could lower the objective although the linearisation says the
demand can be met. With a priority, each trial point gets a second-order correction back
onto the prioritised error's level set.

Cost is bounded and deterministic: at most 2·G chamber evaluations and G² sums for the
start, and at most 2 × ``MAX_ITER`` × (1 + ``HALVINGS`` + ``DAMPINGS``) model evaluations
and as many QPs after it (the restart included); one scratch array per demand (the
grid's 8·G values and G² merits) besides the cell cache (the C port keeps both on the
stack).
"""

from __future__ import annotations

import math

import numpy as np

from .box_qp import RANK_TOL
from .box_qp import solve as qp_solve
from .codes import CODE_MET, CODE_NOT_UNIQUE, CODE_SATURATED, PRIORITY_TORQUE
from .merit import better, limits, merit, merit_of
from .spline_eval import (
    NO_MEMO,
    chamber,
    fixed_slopes,
    fixed_value,
    grid_pressure,
    model,
    pair,
)

__all__ = ["DAMPINGS", "DAMPING_GROWTH", "DAMPING_START", "GRID", "HALVINGS", "MAX_ITER",
           "STEP_TOL", "damped", "descend", "grid_above", "local_solve", "no_gain"]

#: Points per axis of the start grid: the better the start, the less the global search
#: (:mod:`.branch_and_bound`) has left to do; 2·GRID chamber evaluations per demand (the
#: sizes it was chosen by are in docs/pneumatic-muscles.md).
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


def no_gain(params, e11: float, e12: float, e21: float, e22: float, d1: float, d2: float,
             s1: float, s2: float, m0: float) -> bool:
    """Whether the linearisation predicts that the full step s lowers the weighted merit
    m0 (of the residual d = demand − [τ, K]) by no more than its tolerance
    (:func:`better`). Gauss–Newton's line search then finds no lower point (a decrease
    the linearisation does not predict above the merit's rounding is not one the model
    has), so the iteration ends as after a failed search, without the search's nine trial
    points (docs/pneumatic-muscles.md has how this was checked). (Not with a priority:
    there the second-order correction moves the trial points off the linearisation's
    prediction; nor where the QP meets the demand: its prediction is zero to rounding, and
    the search decides.)"""
    f0, _ = merit_of(params, e11 * s1 + e12 * s2 - d1, e21 * s1 + e22 * s2 - d2)
    return not better(f0, 0.0, m0, 0.0)


def local_solve(cl, tp, fx, bfx, z: float, cache, it: int, v: float, base_t: float,
                base_k: float, params, tau_d: float, k_d: float, lo1: float, hi1: float,
                lo2: float, hi2: float) -> tuple:
    """The local allocation at one angle: the best point of the start grid, Gauss–Newton
    from it, and the slack restart (steps 1–3 of the module docstring).

    ``cl``, ``tp``, ``fx``: the tables (:func:`.spline_eval.cells`, the pressure knots,
    :func:`.spline_eval.fixed`); ``bfx``, ``z``: the band's fixed table and the branch
    (z = 0: the centre); ``cache``, ``it``, ``v``: the demand's evaluation state
    (:func:`.spline_eval.on_branch`); ``base_t``, ``base_k``: its passive terms; ``params``:
    w_τ, w_K, priority code, passive (1: counted once), grid points, iteration cap, and
    the box ``fx`` was built for, p_min, p_max (bar). Returns the end of :func:`descend`:
    (p1, p2, m0, m1, code, converged, τ, K, E₁₁, E₁₂, E₂₁, E₂₂).
    """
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
                vals[4 * c, a], vals[4 * c + 1, a] = fixed_value(fx, bfx, z, it, v, c, a)
            else:
                (vals[4 * c, a], vals[4 * c + 2, a], vals[4 * c + 1, a],
                 vals[4 * c + 3, a]) = chamber(cl, tp, cache, it, v, c,
                                                grid_pressure(lo, hi, a, grid))
    # e_τ = c₂ − (c₁ + base_t + τ_d), e_K = (∂c₁/∂θ + base_k − K_d) − ∂c₂/∂θ: per grid
    # point two differences with what is fixed along the row. The start (ja, jb): of the
    # points whose primary is the least to the merit tolerance (limits), the one with
    # the least secondary, the first of equals — found with one comparison each past the
    # least primary, which is taken first (the C takes it row by row, in parallel chains
    # without branches: the minimum is the same in any order)
    m0 = math.inf
    for a in range(grid):
        xa = vals[0, a] + base_t + tau_d
        ya = vals[1, a] + base_k - k_d
        for b in range(grid):
            vals[8 + a, b], vals[8 + grid + a, b] = merit_of(params, vals[4, b] - xa,
                                                              ya - vals[5, b])
            m0 = min(m0, vals[8 + a, b])
    _, upto = limits(m0)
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
    p1 = grid_pressure(lo1, hi1, ja, grid)
    p2 = grid_pressure(lo2, hi2, jb, grid)
    # the start's linearisation from the same values, a chamber's slopes on a full side
    # from the fixed tables (its cells are often not needed again)
    if full1:
        vals[2, ja], vals[3, ja] = fixed_slopes(fx, bfx, z, it, v, 0, ja)
    if full2:
        vals[6, jb], vals[7, jb] = fixed_slopes(fx, bfx, z, it, v, 1, jb)
    n1 = (p1, vals[0, ja], vals[2, ja], vals[1, ja], vals[3, ja])
    n2 = (p2, vals[4, jb], vals[6, jb], vals[5, jb], vals[7, jb])
    # 2. Gauss–Newton with the exact box QP as the step
    p1, p2, m0, m1, code, converged, tau, k, e11, e12, e21, e22 = descend(
        cl, tp, cache, it, v, base_t, base_k, params, tau_d, k_d, lo1, hi1, lo2, hi2, p1, p2,
        m0, m1, n1, n2)
    # 3. a chamber left slack (its column of E zero to RANK_TOL relative: the iteration
    # cannot see that more air would engage it) gets one restart, from its next grid
    # pressure up; the better of the two ends is the result
    if code == CODE_NOT_UNIQUE:
        up = s1 = s2 = math.nan
        flat = RANK_TOL * max(abs(e11), abs(e12), abs(e21), abs(e22))
        if abs(e11) + abs(e21) <= flat:
            up = grid_above(lo1, hi1, grid, p1)
            s1, s2 = up, p2
        elif abs(e12) + abs(e22) <= flat:
            up = grid_above(lo2, hi2, grid, p2)
            s1, s2 = p1, up
        if up == up:
            t_s, k_s, _, _, _, _ = model(cl, tp, cache, it, v, base_t, base_k, s1, s2)
            f0, f1 = merit(params, t_s, k_s, tau_d, k_d)
            q = descend(cl, tp, cache, it, v, base_t, base_k, params, tau_d, k_d, lo1, hi1,
                         lo2, hi2, s1, s2, f0, f1, NO_MEMO, NO_MEMO)
            if better(q[2], q[3], m0, m1):
                p1, p2, m0, m1, code, converged, tau, k, e11, e12, e21, e22 = q
    return p1, p2, m0, m1, code, converged, tau, k, e11, e12, e21, e22


def grid_above(lo: float, hi: float, grid: int, p: float) -> float:
    """The least of the start grid's pressures from lo to hi above p (NaN if none)."""
    for a in range(grid):
        g = grid_pressure(lo, hi, a, grid)
        if g > p:
            return g
    return math.nan


def descend(cl, tp, cache, it: int, v: float, base_t: float, base_k: float, params,
             tau_d: float, k_d: float, lo1: float, hi1: float, lo2: float, hi2: float,
             p1: float, p2: float, m0: float, m1: float, n1: tuple, n2: tuple) -> tuple:
    """Gauss–Newton from (p1, p2), whose merit is (m0, m1): the exact box QP of the
    linearisation as the step, a halving line search (with a priority, a second-order
    correction; without one, damped steps where no halving helps), at most ``params[5]``
    iterations. ``n1``, ``n2``: the chambers' memos of :func:`pair` to start with (the
    start's values, or ``NO_MEMO``). Returns (p1, p2, m0, m1, code, converged, τ, K, E₁₁,
    E₁₂, E₂₁, E₂₂) at the end."""
    max_iter = int(params[5])
    tau, k, e11, e12, e21, e22, n1, n2 = pair(cl, tp, cache, it, v, base_t, base_k, p1, p2,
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
        if params[2] == 0 and code != CODE_MET and no_gain(params, e11, e12, e21, e22, d1,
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
                c1, c2 = damped(e11, e12, e21, e22, d1, d2, params, p1, p2, lam, lo1, hi1,
                                 lo2, hi2)
                lam *= DAMPING_GROWTH
            t_c, k_c, f11, f12, f21, f22, n1, n2 = pair(cl, tp, cache, it, v, base_t, base_k,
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
                    t_c, k_c, f11, f12, f21, f22, n1, n2 = pair(cl, tp, cache, it, v,
                                                                 base_t, base_k, c1, c2,
                                                                 n1, n2)
            f0, f1 = merit(params, t_c, k_c, tau_d, k_d)
            if better(f0, f1, m0, m1):
                p1, p2, m0, m1 = c1, c2, f0, f1
                tau, k, e11, e12, e21, e22 = t_c, k_c, f11, f12, f21, f22
                accepted = True
                break
        if not accepted:  # no step lowers the objective: a stationary point, unless the
            # linearisation claims the demand is met — then it is merely uncertified
            converged = code != CODE_MET
            break
    return p1, p2, m0, m1, code, converged, tau, k, e11, e12, e21, e22


def damped(e11: float, e12: float, e21: float, e22: float, d1: float, d2: float, params,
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
