"""The nonlinear allocation's global optimum, certified: the end of the local search
(:mod:`.gauss_newton`) as the incumbent, then a branch and bound over pressure boxes that
either proves no point of the box is better by more than the tolerance or finds a better
one and polishes it. Plain floats (numba-compiled; the C export ports it line by line).

**Why it can prove anything.** At a fixed angle τ = t₁(p₁) + t₂(p₂) + passive and
K = k₁(p₁) + k₂(p₂) + passive, each tᵢ, kᵢ a piecewise cubic in its own pressure. On a box
B around its centre m, each error is its linearisation there plus what the linearisation
leaves of each chamber, a cubic per knot span whose exact range on B's side is cheap
(:func:`.spline_eval.leftovers`): [e_τ, e_K](p) ∈ e(m) + E(m)(p − m) + [R_τ] × [R_K].
So the errors B can reach lie in a zonotope — the linearisation's image of B (a
parallelogram) widened by the leftovers' rectangle — and the distance from the origin to
it in the weighted norm (:func:`_distance`) bounds the objective on B from below: second
order in the box's size (no cluster of boxes around a minimum), exact along the
leftovers' directions (a stiff error's leftover does not count where only the soft error
is left: extreme weight ratios certify too), and zero leftover where a map is affine in
its pressure (a slack muscle's flat stretch).

**Weighted.** A box is dropped when a bound is within the tolerance of the incumbent's
objective. Three bounds, cheapest first: the dual bound (:func:`_dual`: the least over
the box of the errors' combination along the incumbent's gradient — each chamber's exact
range of one cubic per span — weak Lagrangian duality, which on the whole box certifies
the incumbent outright wherever the attainable errors lie beyond the objective's tangent
there); then, where the objective's gradient range on the box excludes zero in a pressure
(the monotonicity test), the box is dropped if its least value is on a face inside the
allocation box (the neighbouring box holds it) and moved to that face otherwise; then the
zonotope bound above; and about the incumbent the Taylor bound (:func:`_taylor`: f* plus
the least over the hull of the box and the incumbent of the incumbent's gradient times
the step plus the step's quadratic form in the Hessian's interval bounds, each chamber's
exact curvature bound from :func:`.spline_eval.leftovers`) — at a minimum on a bound of
the allocation box the gradient's outward part pays for a negative curvature across it,
so boxes far larger than a convexity test's are excluded there; the same bound about a
box's trial point where that point is within ``TRIAL_NEAR`` of the incumbent (where the
optimum is not unique — a slack chamber free along its flat stretch — the incumbent's
neighbourhood is not the only one to certify). The others are halved
along the side that leaves the larger share of the leftover, best bound first. Each
bounded box also offers the linearisation's minimiser as a trial point; one better than
the incumbent is polished by Gauss–Newton (:func:`.gauss_newton.descend`) and becomes the
incumbent. The result is certified when no box is left: objective f ≤ f_lower +
``CERT_REL`` · f + floor, the floor ``CERT_ABS`` squared times w_τ·T² + w_K·S², T and S
the torque and stiffness scales of the demand (the sum of the magnitudes of τ_d, the
passive torque and both chambers' values at the box's centre; likewise for the
stiffness): rounding in those terms, not the optimiser, decides below it.

**With a priority.** The least prioritised error over the box is exact: each chamber's
range on its side (:func:`.spline_eval.value_range`) gives the range of the sum. The
answer must have its prioritised error within the band: ``BAND_REL`` relative (plus
``BAND_ABS`` · scale) of that least one; the incumbent is first moved onto the band by up
to ``ONTO_BAND`` Newton steps (:func:`_onto_band`: the local search stops within its own
tolerance of the level curve, which may be just outside it). Among the band's points the
other error is minimised by the same branch and bound. A box's bound is the largest of
the dual bound (one combination of the two errors with the incumbent's multiplier,
:func:`_dual`), the least of the other error's linearisation over the part of the box
where the prioritised error's linearisation can still be within the band (a polygon: the
least of a linear function is at a vertex, :func:`_band_bound`) less the leftover, and
the anchored bound (:func:`_anchored`: where the prioritised error moves one way from the
incumbent's projection in both pressures, the band's points lie within the band's width
over its slope of that point — first order in the band's width, which certifies a
minimum where the band meets an edge of the allocation box, or shrinks to a corner, at
any box size). Before that, the monotonicity test along the band (:func:`_band_monotone`,
from the derivatives' exact ranges, :func:`.spline_eval.slope_range`): where the other
error keeps its sign and the Jacobian's determinant keeps its sign on the box, the other
error falls strictly along every level curve of the prioritised one in one direction, so
its least over the band is on a side those curves can leave by: the box is dropped where
every such side is inside the allocation box, moved to the one that is not otherwise.

**Cost** is deterministic and bounded: at most ``NODES`` box bounds (each: the dual
bound's two ranges, then at most three times — the box and up to two faces — two chamber
evaluations at the centre, the curvature and the leftovers' ranges over the spans the box
touches, one box QP, and for the Taylor bound as much once more; with a priority, the
derivatives' ranges instead of the curvature, and for the anchored bound one model
evaluation and at most four quadrants' derivative ranges), ``POLISH`` descents, and
with a priority the two chambers' ranges and ``ONTO_BAND`` model evaluations. A demand
not settled within ``NODES`` boxes, or
with more than ``LIVE`` boxes waiting, is flagged uncertified (code ITERATION_CAP): the
best point found is returned.
"""

from __future__ import annotations

import math

import numpy as np

from .box_qp import solve as qp_solve
from .codes import (
    CODE_ITERATION_CAP,
    CODE_MET,
    CODE_NOT_UNIQUE,
    CODE_SATURATED,
    PRIORITY_NONE,
    PRIORITY_TORQUE,
)
from .gauss_newton import descend, local_solve
from .merit import MERIT_TOL, better, merit
from .spline_eval import (
    NO_MEMO,
    chamber,
    combination_range,
    evaluate,
    leftovers,
    model,
    on_branch,
    slope_range,
    value_range,
)

__all__ = ["BAND_ABS", "BAND_REL", "CERT_ABS", "CERT_REL", "EXCLUSION", "LIVE",
           "NODES", "ONTO_BAND", "POLISH", "TRIAL_NEAR", "certify", "model_at", "solve",
           "solve_at"]

#: The certificate's relative tolerance on the objective (and, with a priority, on the
#: prioritised error's least value).
CERT_REL = 1e-9
#: Its absolute floor, relative to the demand's torque and stiffness scales (module
#: docstring); also what "met" means: each error within CERT_ABS of its scale.
CERT_ABS = 1e-9
#: With a priority, the band's relative part: how far above the least prioritised error
#: the answer's may be — the local search's own tolerance for equal primaries
#: (:data:`.merit.MERIT_TOL`), so a priority's answer never gives up more of the
#: prioritised error than the descent would.
BAND_REL = MERIT_TOL
#: With a priority, the band's absolute part, relative to the prioritised error's scale:
#: a point of the band may beat one on the level curve in the other error by this much
#: times their sensitivity ratio, so it must stay below what the certificate resolves
#: (CERT_REL of the other error); Gauss–Newton's polished ends are within rounding of
#: the level curve, far inside it.
BAND_ABS = 1e-13
#: Most boxes bounded per demand.
NODES = 800
#: Most boxes waiting to be split at once.
LIVE = 96
#: Most Gauss–Newton polishes of better points the search finds.
POLISH = 4
#: With a priority, most Newton steps of the incumbent onto the band before the search.
ONTO_BAND = 2
#: The Taylor bound about a box's trial point is tried where that point's objective is
#: within this relative distance of the incumbent's.
TRIAL_NEAR = 1e-6
#: The exclusion test is tried on a box whose hull with the incumbent is at most this many
#: times its size along each side.
EXCLUSION = 4.0


def _box_terms(cl, tp, cache, it: int, v: float, base_t: float, base_k: float,
               tau_d: float, k_d: float, weighted: bool, a1: float, b1: float, a2: float,
               b2: float) -> tuple:
    """The box's centre and half-widths, the errors and E at the centre, each chamber's
    curvature bounds on its side (for the weighted tests; zero with a priority, which
    reads none), the range of what the linearisation leaves of each error on the box
    (:func:`.spline_eval.leftovers`, one pass per chamber) and each side's share of it
    (the squared weighted widths: the side to split)."""
    m1 = 0.5 * (a1 + b1)
    m2 = 0.5 * (a2 + b2)
    h1 = 0.5 * (b1 - a1)
    h2 = 0.5 * (b2 - a2)
    v1, d1, t1, q1 = chamber(cl, tp, cache, it, v, 0, m1)
    v2, d2, t2, q2 = chamber(cl, tp, cache, it, v, 1, m2)
    et = v2 - v1 - base_t - tau_d
    ek = -(t2 - t1 - base_k) - k_d
    # e_τ = c₂ − c₁ − …, e_K = ∂c₁/∂θ − ∂c₂/∂θ + …: each chamber's leftover enters with
    # its sign
    v1_lo, v1_hi, k1_lo, k1_hi, cv1, cd1 = leftovers(cl, tp, cache, it, v, 0, a1, b1, m1, v1,
                                                     d1, t1, q1, weighted)
    v2_lo, v2_hi, k2_lo, k2_hi, cv2, cd2 = leftovers(cl, tp, cache, it, v, 1, a2, b2, m2, v2,
                                                     d2, t2, q2, weighted)
    rt_lo = v2_lo - v1_hi
    rt_hi = v2_hi - v1_lo
    rk_lo = k1_lo - k2_hi
    rk_hi = k1_hi - k2_lo
    share1 = (v1_hi - v1_lo) * (v1_hi - v1_lo), (k1_hi - k1_lo) * (k1_hi - k1_lo)
    share2 = (v2_hi - v2_lo) * (v2_hi - v2_lo), (k2_hi - k2_lo) * (k2_hi - k2_lo)
    return (m1, m2, h1, h2, et, ek, -d1, d2, q1, -q2, cv1, cd1, cv2, cd2, rt_lo, rt_hi,
            rk_lo, rk_hi, share1[0], share1[1], share2[0], share2[1])


def _least_combination(cl, tp, cache, it: int, v: float, base_t: float, base_k: float,
                       tau_d: float, k_d: float, nt: float, nk: float, a1: float, b1: float,
                       a2: float, b2: float) -> float:
    """The least of n_τ e_τ + n_K e_K over the box [a1, b1] × [a2, b2], exactly (to
    rounding): the errors are sums of one-pressure terms, so it is the sum of each
    chamber's least of its cubic combination on its side
    (:func:`.spline_eval.combination_range`)."""
    # n·e = (−n_τ c₁ + n_K ∂c₁/∂θ) + (n_τ c₂ − n_K ∂c₂/∂θ) + n_τ(−base_t − τ_d)
    #       + n_K(base_k − K_d)
    return (combination_range(cl, tp, cache, it, v, 0, -nt, nk, a1, b1)[0]
            + combination_range(cl, tp, cache, it, v, 1, nt, -nk, a2, b2)[0]
            + nt * (-base_t - tau_d) + nk * (base_k - k_d))


def _dual(cl, tp, cache, it: int, v: float, base_t: float, base_k: float, params,
          tau_d: float, k_d: float, band: float, lo1: float, hi1: float, lo2: float,
          hi2: float, end: tuple, a1: float, b1: float, a2: float, b2: float) -> float:
    """A lower bound of the merit on the box [a1, b1] × [a2, b2] (as :func:`_bound`'s)
    from one linear combination of the errors, whose least over the box is exact
    (:func:`_least_combination`): weak Lagrangian duality with the incumbent's multiplier.
    Exact in the chambers' nonlinearity, where the linearisation's bound
    (:func:`_distance`) is only second order in the box's size; on the whole box it proves
    the incumbent optimal whenever the attainable errors lie beyond the objective's
    tangent there.

    Weighted: n = W e*, the objective's gradient direction at the incumbent; where the
    least m of n·e is positive every error of the box lies beyond the line n·e = m, whose
    nearest point to the origin in the weighted norm is at m²/(nᵀW⁻¹n) (Cauchy–Schwarz).

    With a priority: s·e_o + μ·e_p, e_p the prioritised error, e_o the other, s the sign
    of the incumbent's e_o and μ its multiplier (the least-squares fit of −s∇e_o by
    μ∇e_p over the pressures not at a bound of the allocation box: any μ gives a bound,
    that one makes it tight at the incumbent). On the band |e_p| ≤ band, |e_o| ≥ m − |μ|·band,
    so w_o·(m − |μ|·band)² bounds the other error's term there."""
    wt, wk = params[0], params[1]
    et = end[6] - tau_d
    ek = end[7] - k_d
    if params[2] == PRIORITY_NONE:
        nt = wt * et
        nk = wk * ek
        m = _least_combination(cl, tp, cache, it, v, base_t, base_k, tau_d, k_d, nt, nk,
                               a1, b1, a2, b2)
        if not m > 0.0:
            return 0.0
        return m * m / (nt * nt / wt + nk * nk / wk)
    torque = params[2] == PRIORITY_TORQUE
    # rows of E: ∇e_τ = (E₁₁, E₁₂), ∇e_K = (E₂₁, E₂₂)
    gp1, gp2, go1, go2 = ((end[8], end[9], end[10], end[11]) if torque
                          else (end[10], end[11], end[8], end[9]))
    s = 1.0 if (ek if torque else et) >= 0.0 else -1.0
    free1 = lo1 < end[0] < hi1
    free2 = lo2 < end[1] < hi2
    if not (free1 or free2):
        free1 = free2 = True
    num = (gp1 * go1 if free1 else 0.0) + (gp2 * go2 if free2 else 0.0)
    den = (gp1 * gp1 if free1 else 0.0) + (gp2 * gp2 if free2 else 0.0)
    mu = -s * num / den if den > 0.0 else 0.0
    nt, nk = (mu, s) if torque else (s, mu)
    m = _least_combination(cl, tp, cache, it, v, base_t, base_k, tau_d, k_d, nt, nk, a1,
                           b1, a2, b2) - abs(mu) * band
    if not m > 0.0:
        return 0.0
    return (wk if torque else wt) * m * m


def _interval_product(x_lo: float, x_hi: float, y_lo: float,
                      y_hi: float) -> tuple[float, float]:
    """The range of the product of intervals [x_lo, x_hi] and [y_lo, y_hi]."""
    a = x_lo * y_lo
    b = x_lo * y_hi
    c = x_hi * y_lo
    d = x_hi * y_hi
    return min(min(a, b), min(c, d)), max(max(a, b), max(c, d))


def _product(x: float, r: float, y: float, s: float) -> tuple[float, float]:
    """The range of the product of [x − r, x + r] and [y − s, y + s] (r, s ≥ 0)."""
    return _interval_product(x - r, x + r, y - s, y + s)


def _gradient_range(params, t: tuple) -> tuple[float, float, float, float]:
    """The range of ½∂f/∂p₁ and ½∂f/∂p₂ of the weighted objective on a box
    (:func:`_box_terms` ``t``): w_τ e_τ ∂e_τ/∂pᵢ + w_K e_K ∂e_K/∂pᵢ, in interval
    arithmetic from the errors' and E's ranges."""
    (_, _, h1, h2, et, ek, e11, e12, e21, e22, cv1, cd1, cv2, cd2) = t[:14]
    wt, wk = params[0], params[1]
    rt = abs(e11) * h1 + abs(e12) * h2 + 0.5 * (cv1 * h1 * h1 + cv2 * h2 * h2)
    rk = abs(e21) * h1 + abs(e22) * h2 + 0.5 * (cd1 * h1 * h1 + cd2 * h2 * h2)
    a_lo, a_hi = _product(et, rt, e11, cv1 * h1)
    b_lo, b_hi = _product(ek, rk, e21, cd1 * h1)
    c_lo, c_hi = _product(et, rt, e12, cv2 * h2)
    d_lo, d_hi = _product(ek, rk, e22, cd2 * h2)
    return (wt * a_lo + wk * b_lo, wt * a_hi + wk * b_hi, wt * c_lo + wk * d_lo,
            wt * c_hi + wk * d_hi)


def _least_square(x: float, r: float) -> float:
    """The least square of [x − r, x + r]."""
    g = abs(x) - r
    return g * g if g > 0.0 else 0.0


def _quadratic_least(g1: float, g2: float, d1: float, d2: float, o: float, l1: float,
                     u1: float, l2: float, u2: float) -> float:
    """The least of g₁x + g₂y + d₁x² + 2oxy + d₂y² over [l1, u1] × [l2, u2], exactly (to
    rounding): its interior stationary point where the form is positive definite, else the
    least over the four sides (each a quadratic in one variable: its ends and, where
    convex, its vertex)."""
    least = math.inf
    det = d1 * d2 - o * o
    if d1 > 0.0 and det > 0.0:
        x = (o * g2 - d2 * g1) / (2.0 * det)
        y = (o * g1 - d1 * g2) / (2.0 * det)
        if l1 <= x <= u1 and l2 <= y <= u2:
            return g1 * x + g2 * y + d1 * x * x + 2.0 * o * x * y + d2 * y * y
    for k in range(4):
        # side k: x fixed at l1 or u1 (k < 2), or y fixed at l2 or u2; c + b·s + a·s² in
        # the free variable s ∈ [lo, hi]
        if k < 2:
            x = l1 if k == 0 else u1
            c, b, a, lo, hi = g1 * x + d1 * x * x, g2 + 2.0 * o * x, d2, l2, u2
        else:
            y = l2 if k == 2 else u2
            c, b, a, lo, hi = g2 * y + d2 * y * y, g1 + 2.0 * o * y, d1, l1, u1
        least = min(least, c + (b + a * lo) * lo, c + (b + a * hi) * hi)
        if a > 0.0:
            s = -b / (2.0 * a)
            if lo < s < hi:
                least = min(least, c + (b + a * s) * s)
    return least


def _taylor(params, end: tuple, tau_d: float, k_d: float, t: tuple, u1: float, w1: float,
            u2: float, w2: float) -> float:
    """A lower bound of the weighted objective on the box [u1, w1] × [u2, w2] that holds
    the incumbent ``end`` (its terms ``t``, :func:`_box_terms`), second order about it.
    With e = e* + Δ and n = W e*, f − f* = 2n·Δ + ‖Δ‖²_W exactly, and both parts split
    by chamber, Δ = Δa(p₁) + Δb(p₂):

    - 2n·Δa = 2(φ(p₁) − φ(x₁)), φ = n·a a piecewise cubic (C²: simple interior knots):
      by Taylor ≥ g₁δ₁ − C₁δ₁², g the gradient at the incumbent and C₁ = |n_τ|·(the
      chamber's largest |∂²c/∂p²| on the side) + |n_K|·(that of ∂c/∂θ) — the incumbent's
      own errors times the curvature, not the box's largest errors;
    - ‖Δa + Δb‖²_W with Δa's components δ₁ times a slope within the box's curvature
      bound of E's at its centre (the mean value theorem per component): a quadratic
      form in δ with interval coefficients.

    So f ≥ f* + the least over the box of g·δ + d₁δ₁² + 2oδ₁δ₂ + d₂δ₂², the off-diagonal
    o at its worst for the sign of δ₁δ₂: the box is split at the incumbent into its
    quadrants (:func:`_quadratic_least`). At a constrained minimum the gradient points
    out of the allocation box and the bound holds over boxes far larger than a convexity
    test's (the multiplier pays for a negative curvature across the bound)."""
    (_, _, h1, h2, _, _, e11, e12, e21, e22, cv1, cd1, cv2, cd2) = t[:14]
    wt, wk = params[0], params[1]
    nt = wt * (end[6] - tau_d)
    nk = wk * (end[7] - k_d)
    g1 = 2.0 * (nt * end[8] + nk * end[10])
    g2 = 2.0 * (nt * end[9] + nk * end[11])
    d1 = (wt * _least_square(e11, cv1 * h1) + wk * _least_square(e21, cd1 * h1)
          - (abs(nt) * cv1 + abs(nk) * cd1))
    d2 = (wt * _least_square(e12, cv2 * h2) + wk * _least_square(e22, cd2 * h2)
          - (abs(nt) * cv2 + abs(nk) * cd2))
    a_lo, a_hi = _product(e11, cv1 * h1, e12, cv2 * h2)
    b_lo, b_hi = _product(e21, cd1 * h1, e22, cd2 * h2)
    o_lo = wt * a_lo + wk * b_lo
    o_hi = wt * a_hi + wk * b_hi
    x1, x2 = end[0], end[1]
    l1, r1, l2, r2 = u1 - x1, w1 - x1, u2 - x2, w2 - x2
    least = math.inf
    for q in range(4):
        a1, b1 = (l1, 0.0) if q & 1 == 0 else (0.0, r1)
        a2, b2 = (l2, 0.0) if q & 2 == 0 else (0.0, r2)
        if a1 > b1 or a2 > b2:
            continue
        # δ₁δ₂ ≥ 0 in quadrants 0 and 3: the off-diagonal's least value; else its greatest
        o = o_lo if q == 0 or q == 3 else o_hi
        least = min(least, _quadratic_least(g1, g2, d1, d2, o, a1, b1, a2, b2))
    return end[2] + least


def _band_monotone(cl, tp, cache, it: int, v: float, params, t: tuple, lo1: float,
                   hi1: float, lo2: float, hi2: float, a1: float, b1: float, a2: float,
                   b2: float) -> int:
    """The monotonicity test along the band, with a priority: where the other error e_o
    keeps its sign over the box and the Jacobian's determinant gp₁go₂ − gp₂go₁ keeps its
    sign (so ∇e_p ≠ 0), |e_o| falls strictly along every level curve of the prioritised
    error in one direction, d = σ(gp₂, −gp₁); each such curve leaves the box (none closes
    inside it: ∇e_p ≠ 0 on a convex box), so the least of |e_o| over the band's part of
    the box lies on a side the curves can leave by — the sides d's components' signs
    allow. Returns −1 if every such side is inside the allocation box (the neighbouring
    boxes hold them: drop the box), 0, 1, 2, 3 for the one such side on its edge (a₁, b₁,
    a₂, b₂: move to that face), 4 if no conclusion."""
    if not (a1 < b1 and a2 < b2):
        return 4
    h1, h2 = t[2], t[3]
    if params[2] == PRIORITY_TORQUE:  # e_o = e_K: its centre value, E's row, leftover
        c, f1, f2, r_lo, r_hi = t[5], t[8], t[9], t[16], t[17]
    else:
        c, f1, f2, r_lo, r_hi = t[4], t[6], t[7], t[14], t[15]
    spread = abs(f1) * h1 + abs(f2) * h2
    if c - spread + r_lo > 0.0:
        s = 1.0
    elif c + spread + r_hi < 0.0:
        s = -1.0
    else:
        return 4  # e_o may vanish in the box
    p1_lo, p1_hi, o1_lo, o1_hi = _side_slopes(cl, tp, cache, it, v, params, 0, a1, b1)
    p2_lo, p2_hi, o2_lo, o2_hi = _side_slopes(cl, tp, cache, it, v, params, 1, a2, b2)
    x_lo, x_hi = _interval_product(p1_lo, p1_hi, o2_lo, o2_hi)
    y_lo, y_hi = _interval_product(p2_lo, p2_hi, o1_lo, o1_hi)
    d_lo, d_hi = x_lo - y_hi, x_hi - y_lo
    # along the level curves' tangent (−gp₂, gp₁), s·e_o changes at the rate s·D: it
    # falls along (gp₂, −gp₁) where s·D > 0, so σ = s·sign(D)
    if d_lo > 0.0:
        sigma = s
    elif d_hi < 0.0:
        sigma = -s
    else:
        return 4
    # d₁ = σ·gp₂, d₂ = −σ·gp₁: the sides the curves can leave by
    if sigma > 0.0:
        d1_lo, d1_hi, d2_lo, d2_hi = p2_lo, p2_hi, -p1_hi, -p1_lo
    else:
        d1_lo, d1_hi, d2_lo, d2_hi = -p2_hi, -p2_lo, p1_lo, p1_hi
    found = -1
    count = 0
    for k in range(4):
        lo_, hi_ = (d1_lo, d1_hi) if k < 2 else (d2_lo, d2_hi)
        if k % 2 == 0:  # side a: reachable where d may be negative
            if not lo_ < 0.0:
                continue
            edge = (a1 <= lo1) if k == 0 else (a2 <= lo2)
        else:
            if not hi_ > 0.0:
                continue
            edge = (b1 >= hi1) if k == 1 else (b2 >= hi2)
        if edge:
            count += 1
            found = k
    if count == 0:
        return -1
    return found if count == 1 else 4


def _error_slopes(cl, tp, cache, it: int, v: float, c: int, lo: float,
                  hi: float) -> tuple[float, float, float, float]:
    """The exact ranges over pressures [lo, hi] of chamber c's part of ∂e_τ/∂pᵢ and
    ∂e_K/∂pᵢ (:func:`.spline_eval.slope_range`): (τ_lo, τ_hi, K_lo, K_hi). e_τ = c₂ − c₁ −
    …, e_K = ∂c₁/∂θ − ∂c₂/∂θ + …: chamber 1 enters e_τ with a minus sign, chamber 2 e_K."""
    v_lo, v_hi = slope_range(cl, tp, cache, it, v, c, 0, lo, hi)
    k_lo, k_hi = slope_range(cl, tp, cache, it, v, c, 4, lo, hi)
    if c == 0:
        return -v_hi, -v_lo, k_lo, k_hi
    return v_lo, v_hi, -k_hi, -k_lo


def _side_slopes(cl, tp, cache, it: int, v: float, params, c: int, lo: float,
                 hi: float) -> tuple[float, float, float, float]:
    """:func:`_error_slopes` as the prioritised error's and the other error's: (gp_lo,
    gp_hi, go_lo, go_hi)."""
    t_lo, t_hi, q_lo, q_hi = _error_slopes(cl, tp, cache, it, v, c, lo, hi)
    if params[2] == PRIORITY_TORQUE:
        return t_lo, t_hi, q_lo, q_hi
    return q_lo, q_hi, t_lo, t_hi


def _anchored(cl, tp, cache, it: int, v: float, base_t: float, base_k: float, params,
              band: float, end: tuple, tau_d: float, k_d: float, a1: float, b1: float,
              a2: float, b2: float) -> float:
    """With a priority, a lower bound of the other error's term over the band's part of
    the box, first order in the band's width: about the anchor a — the incumbent's
    projection onto the box — in each quadrant of the box about a (a at a corner) where
    the prioritised error's slope in each pressure keeps its sign, e_p(p) − e_p(a) is a
    sum of one-pressure terms ΔAᵢ of one sign σ (a at the end of each side from which
    e_p moves the same way), so a band point's terms obey |ΔAᵢ| ≤ η = band − σe_p(a)
    (none if η < 0), its pressures lie within η/gᵢ,min of a's, and its other error within
    Σ G_o,ᵢ·η/gᵢ,min of e_o(a). This is where the optimum is a vertex: the band meets an
    edge of the allocation box (a face about the incumbent), or the prioritised error is
    unreachable and the band shrinks to a corner, both certified at any box size, where a
    bound second order in the box's size needs boxes of 1e-5 bar. 0 where a quadrant's
    slopes change sign or its signs differ (the band crosses it)."""
    torque = params[2] == PRIORITY_TORQUE
    x1 = min(max(end[0], a1), b1)
    x2 = min(max(end[1], a2), b2)
    tau, k = model(cl, tp, cache, it, v, base_t, base_k, x1, x2)[:2]
    ep = tau - tau_d if torque else k - k_d
    eo = abs(k - k_d) if torque else abs(tau - tau_d)
    least = math.inf
    for q in range(4):
        # the quadrant's sides: below or above the anchor (the whole side if it has no
        # length), skipping a side of no length where the other has some
        lo1, hi1 = (a1, x1) if q & 1 == 0 else (x1, b1)
        lo2, hi2 = (a2, x2) if q & 2 == 0 else (x2, b2)
        if (lo1 == hi1 and q & 1 == 1) or (lo2 == hi2 and q & 2 == 2):
            continue
        if (lo1 == hi1 and a1 < b1) or (lo2 == hi2 and a2 < b2):
            continue
        sigma = 0.0
        spread = 0.0  # Σ G_o,ᵢ / gᵢ,min
        ok = True
        for c in range(2):
            lo, hi = (lo1, hi1) if c == 0 else (lo2, hi2)
            if lo == hi:
                continue
            gp_lo, gp_hi, go_lo, go_hi = _side_slopes(cl, tp, cache, it, v, params, c, lo,
                                                      hi)
            if gp_lo > 0.0:
                sgn, g_min = 1.0, gp_lo
            elif gp_hi < 0.0:
                sgn, g_min = -1.0, -gp_hi
            else:
                ok = False
                break
            up = (lo == (x1 if c == 0 else x2))  # the side runs up from the anchor
            si = sgn if up else -sgn
            if sigma != 0.0 and si != sigma:
                ok = False
                break
            sigma = si
            spread += max(abs(go_lo), abs(go_hi)) / g_min
        if not ok:
            return 0.0
        if sigma == 0.0:  # the anchor alone
            if abs(ep) <= band:
                least = min(least, eo)
            continue
        eta = band - sigma * ep
        if eta < 0.0:
            continue  # no band point in the quadrant
        least = min(least, eo - spread * eta)
    if least == math.inf:
        return math.inf
    if not least > 0.0:
        return 0.0
    return (params[1] if torque else params[0]) * least * least


def _bound(cl, tp, cache, it: int, v: float, base_t: float, base_k: float, params,
           tau_d: float, k_d: float, band: float, lo1: float, hi1: float, lo2: float,
           hi2: float, a1: float, b1: float, a2: float, b2: float) -> tuple:
    """A lower bound of the merit on the box [a1, b1] × [a2, b2] (weighted: of the
    objective; with a priority: of the other error's term, over the part of the box where
    the prioritised error can be within ``band``; inf if nowhere), the side to split
    (0 or 1), the trial point (the linearisation's box minimiser), the box it bounded
    (the face, after the monotonicity test).

    Weighted, where the objective is monotone in a pressure over the box (the gradient's
    range excludes 0: the monotonicity test of interval branch and bound), its least value
    lies on one face: inf if that face is inside the allocation's box [lo1, hi1] ×
    [lo2, hi2] (the neighbouring box holds it), else the bound of that face. With a
    priority, the same along the band (:func:`_band_monotone`)."""
    weighted = params[2] == PRIORITY_NONE
    t = _box_terms(cl, tp, cache, it, v, base_t, base_k, tau_d, k_d, weighted, a1, b1, a2,
                   b2)
    if weighted:
        for _ in range(2):
            g1_lo, g1_hi, g2_lo, g2_hi = _gradient_range(params, t)
            if a1 < b1 and (g1_lo > 0.0 or g1_hi < 0.0):
                if (a1 > lo1) if g1_lo > 0.0 else (b1 < hi1):
                    return math.inf, 0, a1, a2, a1, b1, a2, b2, t
                if g1_lo > 0.0:
                    b1 = a1
                else:
                    a1 = b1
            elif a2 < b2 and (g2_lo > 0.0 or g2_hi < 0.0):
                if (a2 > lo2) if g2_lo > 0.0 else (b2 < hi2):
                    return math.inf, 0, a1, a2, a1, b1, a2, b2, t
                if g2_lo > 0.0:
                    b2 = a2
                else:
                    a2 = b2
            else:
                break
            t = _box_terms(cl, tp, cache, it, v, base_t, base_k, tau_d, k_d, True, a1, b1,
                           a2, b2)
    else:
        k = _band_monotone(cl, tp, cache, it, v, params, t, lo1, hi1, lo2, hi2, a1, b1, a2,
                           b2)
        if k == -1:
            return math.inf, 0, a1, a2, a1, b1, a2, b2, t
        if k < 4:
            if k == 0:
                b1 = a1
            elif k == 1:
                a1 = b1
            elif k == 2:
                b2 = a2
            else:
                a2 = b2
            t = _box_terms(cl, tp, cache, it, v, base_t, base_k, tau_d, k_d, False, a1, b1,
                           a2, b2)
    (m1, m2, h1, h2, et, ek, e11, e12, e21, e22) = t[:10]
    rt_lo, rt_hi, rk_lo, rk_hi = t[14], t[15], t[16], t[17]
    wt, wk = params[0], params[1]
    score1 = wt * t[18] + wk * t[19]
    score2 = wt * t[20] + wk * t[21]
    side = 0 if score1 >= score2 else 1
    if score1 == 0.0 and score2 == 0.0:
        side = 0 if h1 >= h2 else 1
    # the leftover's range as a centre shift and a half-width
    st_ = 0.5 * (rt_lo + rt_hi)
    rt = 0.5 * (rt_hi - rt_lo)
    sk_ = 0.5 * (rk_lo + rk_hi)
    rk = 0.5 * (rk_hi - rk_lo)
    s1, s2, _ = qp_solve(e11, e12, e21, e22, -et, -ek, wt, wk, int(params[2]), -h1, h1,
                         -h2, h2)
    c1 = min(max(m1 + s1, a1), b1)
    c2 = min(max(m2 + s2, a2), b2)
    if params[2] == PRIORITY_NONE:
        st = math.sqrt(wt)
        sk = math.sqrt(wk)
        lb = _distance(st * (et + st_), sk * (ek + sk_), st * e11 * h1, sk * e21 * h1,
                       st * e12 * h2, sk * e22 * h2, st * rt, sk * rk)
        return lb * lb, side, c1, c2, a1, b1, a2, b2, t
    if params[2] == PRIORITY_TORQUE:
        lb = _band_bound(et + st_, e11, e12, rt, ek + sk_, e21, e22, rk, band, h1, h2)
        return wk * lb, side, c1, c2, a1, b1, a2, b2, t
    lb = _band_bound(ek + sk_, e21, e22, rk, et + st_, e11, e12, rt, band, h1, h2)
    return wt * lb, side, c1, c2, a1, b1, a2, b2, t


def _distance(cx: float, cy: float, g1x: float, g1y: float, g2x: float, g2y: float,
              rx: float, ry: float) -> float:
    """A lower bound of the distance from the origin to the zonotope centred at (cx, cy)
    with generators (g1x, g1y), (g2x, g2y), (rx, 0), (0, ry) — the errors the box can
    reach, in the weighted norm's coordinates: the linearisation's parallelogram widened
    by the remainder's rectangle. By duality any unit n gives −n·c − Σ|n·gᵢ| ≤ the
    distance; the largest over the edges' normals and the directions to the vertices is
    the distance itself (the nearest point lies on an edge or is a vertex). Exact in the
    remainder's directions: the remainder lowers the bound only along the direction in
    which it moves the errors toward zero (in the weighted norm), unlike the triangle
    inequality's ‖ℓ‖ − ‖R‖, which loses the stiff error's whole remainder even where
    only the soft one is left."""
    best = 0.0
    for j in range(4):  # ± the normal of each generator (one norm for both signs)
        if j == 0:
            nx, ny = -g1y, g1x
        elif j == 1:
            nx, ny = -g2y, g2x
        elif j == 2:
            nx, ny = 0.0, rx
        else:
            nx, ny = -ry, 0.0
        norm = math.sqrt(nx * nx + ny * ny)
        if not norm > 0.0:
            continue
        nx /= norm
        ny /= norm
        a = -(nx * cx + ny * cy)
        spread = (abs(nx * g1x + ny * g1y) + abs(nx * g2x + ny * g2y) + abs(nx * rx)
                  + abs(ny * ry))
        best = max(best, a - spread, -a - spread)
    for b in range(16):  # toward the origin from vertex c + Σ ±gᵢ (signs: the bits of b)
        s1 = 1.0 if b & 1 else -1.0
        s2 = 1.0 if b & 2 else -1.0
        s3 = 1.0 if b & 4 else -1.0
        s4 = 1.0 if b & 8 else -1.0
        vx = cx + s1 * g1x + s2 * g2x + s3 * rx
        vy = cy + s1 * g1y + s2 * g2y + s4 * ry
        vv = vx * vx + vy * vy
        if not vv > best * best:
            continue  # its direction cannot give more than its distance |v| ≤ best
        norm = math.sqrt(vv)
        nx = -vx / norm
        ny = -vy / norm
        d = -(nx * cx + ny * cy) - (abs(nx * g1x + ny * g1y) + abs(nx * g2x + ny * g2y)
                                     + abs(nx * rx) + abs(ny * ry))
        best = max(best, d)
    return best


def _band_bound(p0: float, g1: float, g2: float, rp: float, s0: float, f1: float,
                f2: float, rs: float, band: float, h1: float, h2: float) -> float:
    """The least squared other error on a box (half-widths h1, h2 about its centre) over
    the points where the prioritised error can be within ``band``: its linearisation
    p0 + g·s within band + rp (the remainder bound). That part of the box is a polygon;
    the other error's linearisation s0 + f·s takes its extremes at the polygon's
    vertices — box corners inside the band, and where the band's two edge lines cross
    the box's sides — and its distance from zero, less its remainder bound rs, squared,
    is the bound (inf if the polygon is empty)."""
    lim = band + rp
    least = math.inf
    most = -math.inf
    for k in range(12):
        if k < 4:  # the corners
            x1 = h1 if k % 2 == 0 else -h1
            x2 = h2 if k < 2 else -h2
            if abs(p0 + g1 * x1 + g2 * x2) > lim:
                continue
        else:  # band edge e (±lim) across side k: x1 = ±h1 or x2 = ±h2
            edge = lim if k < 8 else -lim
            j = k % 4
            if j < 2:
                x1 = h1 if j == 0 else -h1
                if g2 == 0.0:
                    continue
                x2 = (edge - p0 - g1 * x1) / g2
                if not abs(x2) <= h2:
                    continue
            else:
                x2 = h2 if j == 2 else -h2
                if g1 == 0.0:
                    continue
                x1 = (edge - p0 - g2 * x2) / g1
                if not abs(x1) <= h1:
                    continue
        val = s0 + f1 * x1 + f2 * x2
        least = min(least, val)
        most = max(most, val)
    if least > most:
        return math.inf
    gap = (least if least > 0.0 else (-most if most < 0.0 else 0.0)) - rs
    return gap * gap if gap > 0.0 else 0.0


def _prioritised(params, tau: float, k: float, tau_d: float, k_d: float) -> float:
    """The prioritised error's magnitude at a point of torque τ and stiffness K."""
    return abs(tau - tau_d) if params[2] == PRIORITY_TORQUE else abs(k - k_d)


def _improves(params, band: float, c0: float, c1: float, cp: float, i0: float, i1: float,
              ip: float) -> bool:
    """Whether a point of merit (c0, c1) and prioritised error cp is better than the
    incumbent's (i0, i1, ip). Weighted: the merit (:func:`.merit.better`). With a priority:
    within the band, the other error decides; a point within it beats one outside it;
    outside it, the merit decides."""
    if params[2] == PRIORITY_NONE:
        return better(c0, c1, i0, i1)
    inside_c = cp <= band
    inside_i = ip <= band
    if inside_c and inside_i:
        return c1 < i1
    if inside_c or inside_i:
        return inside_c
    return better(c0, c1, i0, i1)


def _least_prioritised(cl, tp, cache, it: int, v: float, base_t: float, base_k: float,
                       params, tau_d: float, k_d: float, lo1: float, hi1: float, lo2: float,
                       hi2: float) -> float:
    """The least prioritised error over the box, exactly (to rounding): the sum's range is
    the sum of each chamber's range on its side."""
    if params[2] == PRIORITY_TORQUE:  # e_τ = c₂ − c₁ − base_t − τ_d
        a_lo, a_hi = value_range(cl, tp, cache, it, v, 0, 0, lo1, hi1)
        b_lo, b_hi = value_range(cl, tp, cache, it, v, 1, 0, lo2, hi2)
        lo = b_lo - a_hi - base_t - tau_d
        hi = b_hi - a_lo - base_t - tau_d
    else:  # e_K = ∂c₁/∂θ − ∂c₂/∂θ + base_k − K_d
        a_lo, a_hi = value_range(cl, tp, cache, it, v, 0, 4, lo1, hi1)
        b_lo, b_hi = value_range(cl, tp, cache, it, v, 1, 4, lo2, hi2)
        lo = a_lo - b_hi + base_k - k_d
        hi = a_hi - b_lo + base_k - k_d
    return lo if lo > 0.0 else (-hi if hi < 0.0 else 0.0)


def _scales(cl, tp, cache, it: int, v: float, base_t: float, base_k: float, tau_d: float,
            k_d: float, lo1: float, hi1: float, lo2: float, hi2: float) -> tuple[float, float]:
    """The demand's torque and stiffness scales (N·m, N·m/rad): the magnitudes of the
    terms whose sum is each error, at the box's centre."""
    v1, _, t1, _ = chamber(cl, tp, cache, it, v, 0, 0.5 * (lo1 + hi1))
    v2, _, t2, _ = chamber(cl, tp, cache, it, v, 1, 0.5 * (lo2 + hi2))
    return (abs(tau_d) + abs(base_t) + abs(v1) + abs(v2),
            abs(k_d) + abs(base_k) + abs(t1) + abs(t2))


def _end_at(cl, tp, cache, it: int, v: float, base_t: float, base_k: float, p1: float,
            p2: float, f0: float, f1: float) -> tuple:
    """A point as an end of :func:`.gauss_newton.descend` (code SATURATED, converged)."""
    tau, k, e11, e12, e21, e22 = model(cl, tp, cache, it, v, base_t, base_k, p1, p2)
    return p1, p2, f0, f1, CODE_SATURATED, True, tau, k, e11, e12, e21, e22


def _cut(params, band: float, floor: float, end: tuple, inc_p: float) -> float:
    """The bound a box must stay below to be worth splitting: the incumbent's value (the
    objective; with a priority the other error's term if the prioritised one is within
    the band, else inf) less the certificate's tolerance."""
    if params[2] == PRIORITY_NONE:
        ub = end[2]
    elif inc_p <= band:
        ub = end[3]
    else:
        return math.inf  # no point of the band yet: every box that reaches it is kept
    return ub - (CERT_REL * ub + floor)


def _visit(cl, tp, cache, it: int, v: float, base_t: float, base_k: float, params,
           tau_d: float, k_d: float, band: float, floor: float, lo1: float, hi1: float,
           lo2: float, hi2: float, a1: float, b1: float, a2: float, b2: float, end: tuple,
           inc_p: float, polishes: int, boxes, n_live: int) -> tuple:
    """Bound the box [a1, b1] × [a2, b2]; if it may hold a better point, try its trial
    point (polished by Gauss–Newton if better than the incumbent, up to ``POLISH``
    times in all) and, if it still may, add it to the waiting boxes. Returns (end, inc_p,
    polishes, n_live, full): the incumbent, its prioritised error, the polishes so far, the
    waiting boxes' count, and whether a box had to be added to a full list."""
    lb0 = _dual(cl, tp, cache, it, v, base_t, base_k, params, tau_d, k_d, band, lo1, hi1,
                lo2, hi2, end, a1, b1, a2, b2)
    if not lb0 < _cut(params, band, floor, end, inc_p):
        return end, inc_p, polishes, n_live, False
    lb, side, c1, c2, r1, s1, r2, s2, t = _bound(cl, tp, cache, it, v, base_t, base_k, params,
                                                 tau_d, k_d, band, lo1, hi1, lo2, hi2, a1,
                                                 b1, a2, b2)
    lb = max(lb, lb0)
    if not lb < _cut(params, band, floor, end, inc_p):
        return end, inc_p, polishes, n_live, False
    if params[2] != PRIORITY_NONE:
        # about the incumbent's projection, first order in the band's width
        # (:func:`_anchored`)
        lb = max(lb, _anchored(cl, tp, cache, it, v, base_t, base_k, params, band, end,
                               tau_d, k_d, r1, s1, r2, s2))
        if not lb < _cut(params, band, floor, end, inc_p):
            return end, inc_p, polishes, n_live, False
    else:
        # about the incumbent, Taylor's theorem bounds the objective on the hull of the
        # box it bounded (the face, after the monotonicity test) and the incumbent
        # (:func:`_taylor`), where that hull is at most EXCLUSION times the box
        x1, x2 = end[0], end[1]
        u1, w1 = min(r1, x1), max(s1, x1)
        u2, w2 = min(r2, x2), max(s2, x2)
        if w1 - u1 <= EXCLUSION * (s1 - r1) and w2 - u2 <= EXCLUSION * (s2 - r2):
            if u1 != r1 or w1 != s1 or u2 != r2 or w2 != s2:  # else that box's own terms
                t = _box_terms(cl, tp, cache, it, v, base_t, base_k, tau_d, k_d, True, u1,
                               w1, u2, w2)
            lb = max(lb, _taylor(params, end, tau_d, k_d, t, u1, w1, u2, w2))
            if not lb < _cut(params, band, floor, end, inc_p):
                return end, inc_p, polishes, n_live, False
    t_c, k_c, c11, c12, c21, c22 = model(cl, tp, cache, it, v, base_t, base_k, c1, c2)
    f0, f1 = merit(params, t_c, k_c, tau_d, k_d)
    cp = _prioritised(params, t_c, k_c, tau_d, k_d)
    if (params[2] == PRIORITY_NONE and r1 == a1 and s1 == b1 and r2 == a2 and s2 == b2
            and f0 < end[2] * (1.0 + TRIAL_NEAR)):
        # a trial point about as good as the incumbent: Taylor's theorem about it, on the
        # box (where the optimum is not unique, the incumbent's neighbourhood is not the
        # only one to certify)
        trial = (c1, c2, f0, f1, CODE_SATURATED, True, t_c, k_c, c11, c12, c21, c22)
        lb = max(lb, _taylor(params, trial, tau_d, k_d, t, a1, b1, a2, b2))
        if not lb < _cut(params, band, floor, end, inc_p):
            return end, inc_p, polishes, n_live, False
    if _improves(params, band, f0, f1, cp, end[2], end[3], inc_p):
        end = _end_at(cl, tp, cache, it, v, base_t, base_k, c1, c2, f0, f1)
        inc_p = cp
        if polishes < POLISH:
            polishes += 1
            q = descend(cl, tp, cache, it, v, base_t, base_k, params, tau_d, k_d, lo1, hi1,
                        lo2, hi2, c1, c2, f0, f1, NO_MEMO, NO_MEMO)
            qp = _prioritised(params, q[6], q[7], tau_d, k_d)
            if _improves(params, band, q[2], q[3], qp, f0, f1, cp):
                end, inc_p = q, qp
        if not lb < _cut(params, band, floor, end, inc_p):
            return end, inc_p, polishes, n_live, False
    if n_live == boxes.shape[0]:
        return end, inc_p, polishes, n_live, True
    boxes[n_live, 0] = a1
    boxes[n_live, 1] = b1
    boxes[n_live, 2] = a2
    boxes[n_live, 3] = b2
    boxes[n_live, 4] = lb
    boxes[n_live, 5] = side
    return end, inc_p, polishes, n_live + 1, False


def _onto_band(cl, tp, cache, it: int, v: float, base_t: float, base_k: float, params,
               tau_d: float, k_d: float, band: float, least: float, lo1: float,
               hi1: float, lo2: float, hi2: float, end: tuple, inc_p: float) -> tuple:
    """With a priority, one Newton step of the incumbent onto the band: toward the
    prioritised error's least value over the box (±``least``, the incumbent's sign) along
    its gradient in the pressures not at a bound, clipped to the box; the point replaces
    the incumbent if better (:func:`_improves`). The local search ends within its own
    tolerance of the level curve, which may be outside the band (1e-13 of the error's
    scale); an incumbent outside it can drop no box. Returns (end, inc_p)."""
    torque = params[2] == PRIORITY_TORQUE
    ep = end[6] - tau_d if torque else end[7] - k_d
    g1, g2 = (end[8], end[9]) if torque else (end[10], end[11])
    if not lo1 < end[0] < hi1:
        g1 = 0.0
    if not lo2 < end[1] < hi2:
        g2 = 0.0
    gg = g1 * g1 + g2 * g2
    if not gg > 0.0:
        return end, inc_p
    step = (math.copysign(least, ep) - ep) / gg
    p1 = min(max(end[0] + step * g1, lo1), hi1)
    p2 = min(max(end[1] + step * g2, lo2), hi2)
    tau, k = model(cl, tp, cache, it, v, base_t, base_k, p1, p2)[:2]
    f0, f1 = merit(params, tau, k, tau_d, k_d)
    cp = _prioritised(params, tau, k, tau_d, k_d)
    if _improves(params, band, f0, f1, cp, end[2], end[3], inc_p):
        return _end_at(cl, tp, cache, it, v, base_t, base_k, p1, p2, f0, f1), cp
    return end, inc_p


def certify(cl, tp, cache, it: int, v: float, base_t: float, base_k: float, params,
            tau_d: float, k_d: float, lo1: float, hi1: float, lo2: float, hi2: float,
            end: tuple) -> tuple:
    """The branch and bound from the local search's ``end`` (:func:`.gauss_newton.descend`'s
    tuple). Returns (certified, met, end): whether the end — ``end`` or a better point
    found and polished — is certified globally optimal to the tolerance, whether it meets
    the demand (each error within ``CERT_ABS`` of its scale), and that end."""
    scale_t, scale_k = _scales(cl, tp, cache, it, v, base_t, base_k, tau_d, k_d, lo1, hi1,
                               lo2, hi2)
    wt, wk = params[0], params[1]
    least = 0.0
    if params[2] == PRIORITY_NONE:
        band = 0.0
        floor = CERT_ABS * CERT_ABS * (wt * scale_t * scale_t + wk * scale_k * scale_k)
    else:
        least = _least_prioritised(cl, tp, cache, it, v, base_t, base_k, params, tau_d, k_d,
                                   lo1, hi1, lo2, hi2)
        if params[2] == PRIORITY_TORQUE:
            band = least * (1.0 + BAND_REL) + BAND_ABS * scale_t
            floor = CERT_ABS * CERT_ABS * wk * scale_k * scale_k
        else:
            band = least * (1.0 + BAND_REL) + BAND_ABS * scale_k
            floor = CERT_ABS * CERT_ABS * wt * scale_t * scale_t
    boxes = np.empty((LIVE, 6))
    inc_p = _prioritised(params, end[6], end[7], tau_d, k_d)
    if params[2] != PRIORITY_NONE:
        for _ in range(ONTO_BAND):
            if inc_p <= band:
                break
            end, inc_p = _onto_band(cl, tp, cache, it, v, base_t, base_k, params, tau_d,
                                    k_d, band, least, lo1, hi1, lo2, hi2, end, inc_p)
    polishes = 0
    n_live = 0
    full = False
    # an incumbent within the tolerance of zero needs no box: no bound is below zero
    if _cut(params, band, floor, end, inc_p) > 0.0:
        end, inc_p, polishes, n_live, full = _visit(
            cl, tp, cache, it, v, base_t, base_k, params, tau_d, k_d, band, floor, lo1, hi1,
            lo2, hi2, lo1, hi1, lo2, hi2, end, inc_p, 0, boxes, 0)
    nodes = 1
    certified = False
    while not full:
        cut = _cut(params, band, floor, end, inc_p)
        best = -1
        best_lb = math.inf
        for i in range(n_live):
            if boxes[i, 4] < best_lb:
                best, best_lb = i, boxes[i, 4]
        if best < 0 or not best_lb < cut:
            certified = True  # every box left is within the tolerance of the incumbent
            break
        if nodes + 2 > NODES:
            break  # the budget is spent: uncertified
        a1, b1, a2, b2 = boxes[best, 0], boxes[best, 1], boxes[best, 2], boxes[best, 3]
        split = boxes[best, 5]
        n_live -= 1
        for j in range(6):
            boxes[best, j] = boxes[n_live, j]
        for half in range(2):
            if split == 0.0:
                mid = 0.5 * (a1 + b1)
                h1, h2, h3, h4 = (a1, mid, a2, b2) if half == 0 else (mid, b1, a2, b2)
            else:
                mid = 0.5 * (a2 + b2)
                h1, h2, h3, h4 = (a1, b1, a2, mid) if half == 0 else (a1, b1, mid, b2)
            end, inc_p, polishes, n_live, full = _visit(
                cl, tp, cache, it, v, base_t, base_k, params, tau_d, k_d, band, floor, lo1,
                hi1, lo2, hi2, h1, h2, h3, h4, end, inc_p, polishes, boxes, n_live)
            nodes += 1
            if full:
                break
    met = (abs(end[6] - tau_d) <= CERT_ABS * scale_t
           and abs(end[7] - k_d) <= CERT_ABS * scale_k)
    return certified, met, end


def solve(cl, tt, tp, fx, bcl, bfx, params, theta: float, z: float, tau_d: float,
          k_d: float, lo1: float, hi1: float, lo2: float, hi2: float) -> tuple:
    """The nonlinear allocation at one angle: the local search, then its certificate.

    ``cl``: the chambers' polynomial cells (:func:`.spline_eval.cells`, N·m); ``tt``,
    ``tp``: knot vectors (rad, bar); ``fx``: the fixed-pressure cubics
    (:func:`.spline_eval.fixed`); ``bcl``, ``bfx``: the hysteresis band's (empty without
    one) and ``z`` the branch in [−1, 1] (0 the centre; read only with a band); ``params``:
    w_τ, w_K, priority code, passive (1: counted once), grid points, iteration cap, and the
    box ``fx`` was built for, p_min, p_max (bar). Returns (p1, p2, code, e11, e12, e21, e22,
    r1, r2): the pressures, the result code and the linearisation at them ([τ, K] = E·p + r
    there). The code describes the answer: CODE_MET if it meets the demand (each error
    within ``CERT_ABS`` of its scale); else, if certified, CODE_NOT_UNIQUE where its
    linearisation is singular and CODE_SATURATED elsewhere; CODE_ITERATION_CAP if not
    certified.
    """
    cache, it, v, z, base_t, base_k = on_branch(cl, tt, fx, bcl, bfx, params, theta, z)
    end = local_solve(cl, tp, fx, bfx, z, cache, it, v, base_t, base_k, params, tau_d, k_d,
                      lo1, hi1, lo2, hi2)
    certified, met, end = certify(cl, tp, cache, it, v, base_t, base_k, params, tau_d, k_d,
                                  lo1, hi1, lo2, hi2, end)
    p1, p2 = end[0], end[1]
    tau, k, e11, e12, e21, e22 = end[6], end[7], end[8], end[9], end[10], end[11]
    if not certified:
        code = CODE_ITERATION_CAP
    elif met:
        code = CODE_MET
    elif end[4] == CODE_NOT_UNIQUE:
        code = CODE_NOT_UNIQUE
    else:
        code = CODE_SATURATED
    r1 = tau - (e11 * p1 + e12 * p2)
    r2 = k - (e21 * p1 + e22 * p2)
    return p1, p2, code, e11, e12, e21, e22, r1, r2


def model_at(tables, params, th: float, z: float, p1: float, p2: float) -> tuple[float,
                                                                                 float]:
    """The pipeline's hook: torque (N·m) and stiffness (N·m/rad) at (p1, p2) bar, angle
    ``th``, on hysteresis branch z (clipped to [−1, 1]); ``tables`` = (cells, tt, tp,
    fixed, band cells, band fixed)."""
    cl, tt, tp, fx, bcl, bfx = tables
    return evaluate(cl, tt, tp, fx, bcl, bfx, params, th, min(max(z, -1.0), 1.0), p1, p2)


def solve_at(tables, params, th: float, z: float, tau_d: float, k_d: float, lo1: float,
             hi1: float, lo2: float, hi2: float) -> tuple:
    """The pipeline's hook: :func:`solve` at angle ``th`` on hysteresis branch z (clipped
    to [−1, 1]). Returns (p1, p2, code, E₁₁, E₁₂, E₂₁, E₂₂, r₁, r₂)."""
    cl, tt, tp, fx, bcl, bfx = tables
    return solve(cl, tt, tp, fx, bcl, bfx, params, th, min(max(z, -1.0), 1.0), tau_d, k_d,
                 lo1, hi1, lo2, hi2)
