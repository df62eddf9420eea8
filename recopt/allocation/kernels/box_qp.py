"""The exact solution of the allocation QP over two chamber pressures.

At a fixed angle the model is affine in the pressures, ``[τ, K] = E·p + r``. With the
demand ``d = [τ_d, K_d] − r`` the allocation problem is the 2-variable box QP

    minimise  w_τ (E₁·p − d₁)² + w_K (E₂·p − d₂)²   over  lo ≤ p ≤ hi,

where E₁, E₂ are the rows of E. Its Hessian ``Q = EᵀWE`` is 2×2, so the problem is solved
in closed form, in plain floats, without iterations:

1. If E is nonsingular and both weights are positive, the unconstrained optimum is
   ``p* = E⁻¹d`` (seed Eq. 13), whatever the weights. Inside the box, it is the answer and
   the demand is met exactly.
2. Otherwise the convex optimum lies on the box's boundary, on an edge that p* lies
   beyond (from a boundary point on no such edge, the segment toward p* enters the box
   and descends): each of those one or two edges is a 1-D quadratic whose minimiser is a
   clipped stationary point; the better wins.
3. If Q is rank-one — E (nearly) singular, or a weight zero — the objective depends only on
   one direction u·p; the optimal set is the segment {u·p = s*} inside the box, and the
   least-pressure (least-norm: least air) point of that segment is returned.

Lexicographic priority (``solve_lexicographic``) is the same segment idea: first the
prioritised error is minimised over the box (a segment of optimal points), then the other
error along that segment, then the least-norm point if the segment is still not one point.

Every function here takes and returns plain floats and uses only ``math``, so a controller
engineer can port it line by line; recopt compiles the same source with numba for speed.
Result codes (:class:`~recopt.allocation.kernels.codes.Code`): ``CODE_MET``, the demand is
met; ``CODE_SATURATED``, a bound is active and the demand is not met; ``CODE_NOT_UNIQUE``,
the optimum is not unique (the least-pressure optimum is returned).
"""

from __future__ import annotations

import math

from .codes import (
    CODE_MET,
    CODE_NOT_UNIQUE,
    CODE_SATURATED,
    PRIORITY_NONE,
    PRIORITY_TORQUE,
)

__all__ = ["BOX_SLACK", "RANK_TOL", "SEGMENT_TOL", "ZERO_TOL", "pipeline_solve",
           "pipeline_solve_weighted", "solve", "solve_lexicographic", "solve_weighted"]

#: E counts as singular when ``|det E| ≤ RANK_TOL · (|E₁₁E₂₂| + |E₁₂E₂₁|)`` (cond(E) ≳ 1e10).
RANK_TOL = 1e-10
#: Relative size under which a direction counts as zero.
ZERO_TOL = 1e-12
#: Slack (bar) within which the unconstrained optimum counts as inside the box.
BOX_SLACK = 1e-12
#: An optimal segment shorter than this (bar) is a single point: the optimum is unique.
SEGMENT_TOL = 1e-9


def _clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


def _objective(e11: float, e12: float, e21: float, e22: float, d1: float, d2: float,
               wt: float, wk: float, p1: float, p2: float) -> float:
    r1 = e11 * p1 + e12 * p2 - d1
    r2 = e21 * p1 + e22 * p2 - d2
    return wt * r1 * r1 + wk * r2 * r2


def _segment(u1: float, u2: float, s: float, lo1: float, hi1: float, lo2: float,
             hi2: float) -> tuple[float, float, float, float, float, float]:
    """The segment {p : u·p = s} ∩ box for a unit vector u, as p = s·u + t·v, t ∈ [ta, tb].

    v = (−u₂, u₁) is the unit direction along the line; s·u is its point nearest the
    origin. Returns (base1, base2, v1, v2, ta, tb).
    """
    b1, b2 = s * u1, s * u2
    v1, v2 = -u2, u1
    ta, tb = -math.inf, math.inf
    for base, v, lo, hi in ((b1, v1, lo1, hi1), (b2, v2, lo2, hi2)):
        if abs(v) > ZERO_TOL:
            t_lo, t_hi = (lo - base) / v, (hi - base) / v
            if t_lo > t_hi:
                t_lo, t_hi = t_hi, t_lo
            ta = max(ta, t_lo)
            tb = min(tb, t_hi)
    if ta > tb:  # round-off at a corner: the segment is a point
        ta = tb = 0.5 * (ta + tb)
    return b1, b2, v1, v2, ta, tb


def _tiny(x: float, scale: float) -> bool:
    return abs(x) <= ZERO_TOL * (1.0 + abs(scale))


def _on_segment(a1: float, a2: float, da: float, g1: float, g2: float, dg: float,
                lo1: float, hi1: float, lo2: float, hi2: float) -> tuple[float, float, int]:
    """Minimise (a·p − da)² over the box, then (g·p − dg)² among those minimisers, then ‖p‖.

    Returns (p1, p2, code): CODE_NOT_UNIQUE if the last stage (least norm) had a segment of
    points to choose from; else CODE_MET if both residuals vanish, CODE_SATURATED if not.
    """
    na = math.hypot(a1, a2)
    if na <= ZERO_TOL * (1.0 + abs(da)):
        # no pressure moves the first error: every point of the box minimises it
        return _least_on_box(g1, g2, dg, _tiny(da, da), lo1, hi1, lo2, hi2)
    u1, u2 = a1 / na, a2 / na
    s = da / na
    s_min = min(u1 * lo1, u1 * hi1) + min(u2 * lo2, u2 * hi2)
    s_max = max(u1 * lo1, u1 * hi1) + max(u2 * lo2, u2 * hi2)
    s_star = _clip(s, s_min, s_max)
    # met within BOX_SLACK: a demand exactly on the boundary is met, whatever the rounding
    first_met = abs(s_star - s) <= BOX_SLACK
    b1, b2, v1, v2, ta, tb = _segment(u1, u2, s_star, lo1, hi1, lo2, hi2)
    gv = g1 * v1 + g2 * v2
    if abs(gv) > ZERO_TOL * (math.hypot(g1, g2) + ZERO_TOL):
        t_opt = (dg - (g1 * b1 + g2 * b2)) / gv
        t = _clip(t_opt, ta, tb)
        code = CODE_MET if first_met and abs(t - t_opt) <= BOX_SLACK else CODE_SATURATED
    else:
        # the second error is constant along the segment: least norm decides
        t = _clip(0.0, ta, tb)
        if tb - ta > SEGMENT_TOL:
            code = CODE_NOT_UNIQUE
        elif first_met and _tiny(g1 * b1 + g2 * b2 - dg, dg):
            code = CODE_MET
        else:
            code = CODE_SATURATED
    return _clip(b1 + t * v1, lo1, hi1), _clip(b2 + t * v2, lo2, hi2), code


def _least_on_box(g1: float, g2: float, dg: float, first_met: bool, lo1: float, hi1: float,
                  lo2: float, hi2: float) -> tuple[float, float, int]:
    """Minimise (g·p − dg)² over the whole box, then ‖p‖."""
    ng = math.hypot(g1, g2)
    if ng <= ZERO_TOL * (1.0 + abs(dg)):
        p1, p2 = _clip(0.0, lo1, hi1), _clip(0.0, lo2, hi2)
        if hi1 > lo1 or hi2 > lo2:
            return p1, p2, CODE_NOT_UNIQUE
        return p1, p2, CODE_MET if first_met and _tiny(dg, dg) else CODE_SATURATED
    u1, u2 = g1 / ng, g2 / ng
    s = dg / ng
    s_min = min(u1 * lo1, u1 * hi1) + min(u2 * lo2, u2 * hi2)
    s_max = max(u1 * lo1, u1 * hi1) + max(u2 * lo2, u2 * hi2)
    s_star = _clip(s, s_min, s_max)
    b1, b2, v1, v2, ta, tb = _segment(u1, u2, s_star, lo1, hi1, lo2, hi2)
    t = _clip(0.0, ta, tb)
    if tb - ta > SEGMENT_TOL:
        code = CODE_NOT_UNIQUE
    else:
        code = CODE_MET if first_met and abs(s_star - s) <= BOX_SLACK else CODE_SATURATED
    return _clip(b1 + t * v1, lo1, hi1), _clip(b2 + t * v2, lo2, hi2), code


def solve_weighted(e11: float, e12: float, e21: float, e22: float, d1: float, d2: float,
                   wt: float, wk: float, lo1: float, hi1: float, lo2: float,
                   hi2: float) -> tuple[float, float, int]:
    """Minimise w_τ (E₁·p − d₁)² + w_K (E₂·p − d₂)² over lo ≤ p ≤ hi exactly.

    Parameters
    ----------
    e11, e12, e21, e22 : float
        E(θ) row-major: ∂τ/∂p₁, ∂τ/∂p₂ (N·m/bar), ∂K/∂p₁, ∂K/∂p₂ (N·m/(rad·bar)).
    d1, d2 : float
        Demand minus r(θ): τ_d − r_τ (N·m) and K_d − r_K (N·m/rad).
    wt, wk : float
        Weights ≥ 0 in 1/(N·m)² and 1/(N·m/rad)², not both zero.
    lo1, hi1, lo2, hi2 : float
        The box in bar, lo ≤ hi.

    Returns
    -------
    p1, p2 : float
        Pressures in bar, inside the box.
    code : int
        CODE_MET (0), CODE_SATURATED (1) or CODE_NOT_UNIQUE (2).
    """
    q11 = wt * e11 * e11 + wk * e21 * e21
    q12 = wt * e11 * e12 + wk * e21 * e22
    q22 = wt * e12 * e12 + wk * e22 * e22
    b1 = wt * e11 * d1 + wk * e21 * d2
    b2 = wt * e12 * d1 + wk * e22 * d2
    det = e11 * e22 - e12 * e21
    if wt > 0.0 and wk > 0.0 and abs(det) > RANK_TOL * (abs(e11 * e22) + abs(e12 * e21)):
        # E nonsingular: the unconstrained optimum is E⁻¹d whatever the weights (seed
        # Eq. 13); solving with E, not with Q = EᵀWE, keeps the condition number unsquared
        p1 = (e22 * d1 - e12 * d2) / det
        p2 = (e11 * d2 - e21 * d1) / det
        if (lo1 - BOX_SLACK <= p1 <= hi1 + BOX_SLACK
                and lo2 - BOX_SLACK <= p2 <= hi2 + BOX_SLACK):
            return _clip(p1, lo1, hi1), _clip(p2, lo2, hi2), CODE_MET
    else:
        # Q = EᵀWE has rank one (or zero): Q ≈ λ u uᵀ, the objective depends on u·p only
        tr = q11 + q22
        if tr <= 0.0:
            return _clip(0.0, lo1, hi1), _clip(0.0, lo2, hi2), CODE_NOT_UNIQUE
        half = 0.5 * (q11 - q22)
        lam = 0.5 * tr + math.sqrt(half * half + q12 * q12)
        x1, x2 = q12, lam - q11
        y1, y2 = lam - q22, q12
        if x1 * x1 + x2 * x2 >= y1 * y1 + y2 * y2:
            n = math.hypot(x1, x2)
            u1, u2 = x1 / n, x2 / n
        else:
            n = math.hypot(y1, y2)
            u1, u2 = y1 / n, y2 / n
        # λ(u·p)² − 2(u·b)(u·p) is least at u·p = (u·b)/λ; then the least-norm point
        p1, p2, code = _least_on_box(u1, u2, (u1 * b1 + u2 * b2) / lam, True,
                                     lo1, hi1, lo2, hi2)
        return p1, p2, CODE_NOT_UNIQUE if code == CODE_NOT_UNIQUE else CODE_SATURATED
    # the optimum is on an edge that p* lies beyond (step 2 of the module docstring):
    # minimise along each of those, keep the best
    beyond = (p1 < lo1, p1 > hi1, p2 < lo2, p2 > hi2)
    best1, best2, best = lo1, lo2, math.inf
    for edge in range(4):
        if not beyond[edge]:
            continue
        if edge < 2:  # p1 fixed at lo1 / hi1, p2 free
            c1 = lo1 if edge == 0 else hi1
            c2 = _clip((b2 - q12 * c1) / q22, lo2, hi2)
        else:  # p2 fixed, p1 free
            c2 = lo2 if edge == 2 else hi2
            c1 = _clip((b1 - q12 * c2) / q11, lo1, hi1)
        f = _objective(e11, e12, e21, e22, d1, d2, wt, wk, c1, c2)
        if f < best:
            best1, best2, best = c1, c2, f
    return best1, best2, CODE_SATURATED


def solve_lexicographic(e11: float, e12: float, e21: float, e22: float, d1: float,
                        d2: float, torque_first: bool, lo1: float, hi1: float, lo2: float,
                        hi2: float) -> tuple[float, float, int]:
    """Lexicographic allocation: the prioritised error first, then the other one.

    As QCAT's sequential least squares: the prioritised squared error is minimised over the
    box; among those minimisers the other squared error; among those, the least-norm point.
    Exact: no large weight stands in for the priority.

    Parameters are as for :func:`solve_weighted`, with ``torque_first`` choosing the
    priority (True: torque, False: stiffness).
    """
    if torque_first:
        return _on_segment(e11, e12, d1, e21, e22, d2, lo1, hi1, lo2, hi2)
    return _on_segment(e21, e22, d2, e11, e12, d1, lo1, hi1, lo2, hi2)


def solve(e11: float, e12: float, e21: float, e22: float, d1: float, d2: float, wt: float,
          wk: float, priority: int, lo1: float, hi1: float, lo2: float,
          hi2: float) -> tuple[float, float, int]:
    """Weighted (``priority`` 0) or lexicographic (1: torque, 2: stiffness) allocation."""
    if priority == PRIORITY_NONE:
        return solve_weighted(e11, e12, e21, e22, d1, d2, wt, wk, lo1, hi1, lo2, hi2)
    return solve_lexicographic(e11, e12, e21, e22, d1, d2, priority == PRIORITY_TORQUE,
                               lo1, hi1, lo2, hi2)


def pipeline_solve(params, theta: float, e11: float, e12: float, e21: float, e22: float,
                   r1: float, r2: float, tau_d: float, k_d: float, lo1: float, hi1: float,
                   lo2: float, hi2: float) -> tuple[float, float, int]:
    """The ``exact`` method's solve, which the linear family's ``solve_at`` hook
    (:mod:`.linear_model`) calls: ``params = (w_τ, w_K, priority)``."""
    return solve(e11, e12, e21, e22, tau_d - r1, k_d - r2, params[0], params[1],
                 int(params[2]), lo1, hi1, lo2, hi2)


def pipeline_solve_weighted(params, theta: float, e11: float, e12: float, e21: float,
                            e22: float, r1: float, r2: float, tau_d: float, k_d: float,
                            lo1: float, hi1: float, lo2: float,
                            hi2: float) -> tuple[float, float, int]:
    """:func:`pipeline_solve` for priority 0 without the per-call dispatch on the priority
    (a branch in the batch's innermost loop that the weighted method never takes)."""
    return solve_weighted(e11, e12, e21, e22, tau_d - r1, k_d - r2, params[0], params[1],
                          lo1, hi1, lo2, hi2)
