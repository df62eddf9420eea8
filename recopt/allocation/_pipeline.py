"""The allocation pipeline shared by every method, in plain floats.

``make_allocate_one(solve)`` returns the function that turns one demand into one
allocation: input checks and fallback, angle clamping, model evaluation (Horner on the
E/r polynomials the model's CasADi expressions yield, plus branch z times the hysteresis
band's, see ``RECModel.branch_coefficients``), the pressure box with its rate limit, the
method's ``solve``, the safety clip, achieved torque and stiffness, status and bound
flags. Every method runs through it, so every method is judged the same way.
numba compiles the same source for the fast methods (see ``_jit``); the others run it as
Python.

A method's ``solve(params, theta, e11, e12, e21, e22, r1, r2, tau_d, k_d, lo1, hi1, lo2,
hi2)`` returns ``(p1, p2, code)`` with code 0 (demand met), 1 (saturated), 2 (optimum not
unique) or 3 (the solver failed); ``params`` is the method's own float array (weights,
priority, law constants), so one compiled pipeline serves every allocator of that method.
A solver that fails, or returns a non-finite pressure, gets the fallback pressures of
invalid input and status FAILED: a failure is never passed off as a saturated demand.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from . import exact

# status codes (the values of recopt.Status and of the generated C code)
FEASIBLE, SATURATED, SINGULAR, OUT_OF_RANGE, INVALID, FAILED = 0, 1, 2, 3, 4, 5
# the nonlinear method's iteration cap ended the iteration (recopt.allocation.nonlinear)
ITERATION_LIMIT = 6
# result codes of a method's solve: those of recopt.allocation.exact, plus the failure
CODE_MET, CODE_SATURATED, CODE_NOT_UNIQUE = exact.MET, exact.SATURATED, exact.NOT_UNIQUE
CODE_FAILED = 3
# bound codes per chamber (the values of recopt.Bound)
FREE, LOWER, UPPER, RATE_LOWER, RATE_UPPER = 0, 1, 2, 3, 4

#: The batch result layout, defined here only: rows of the float buffer and of the int8
#: buffer (status and bound codes fit a byte). AllocationBatch names its fields by them.
FLOAT_ROWS = ("p1", "p2", "torque", "stiffness", "theta", "violation", "torque_error",
              "stiffness_error")
INT_ROWS = ("status", "bound1", "bound2")
(ROW_P1, ROW_P2, ROW_TORQUE, ROW_STIFFNESS, ROW_THETA, ROW_VIOLATION, ROW_TORQUE_ERROR,
 ROW_STIFFNESS_ERROR) = (FLOAT_ROWS.index(name) for name in (
    "p1", "p2", "torque", "stiffness", "theta", "violation", "torque_error",
    "stiffness_error"))
ROW_STATUS, ROW_BOUND1, ROW_BOUND2 = (INT_ROWS.index(name) for name in INT_ROWS)
INT_DTYPE = "int8"

#: Inputs larger than this (in SI units) are treated as invalid, not as demands.
ABSURD = 1e9
#: A pressure within this distance (bar) of a bound sits at it.
BOUND_TOL = 1e-9
#: Angles this close (rad) outside the model's range count as inside (round-off).
RANGE_SLACK = 1e-9


def _valid(x: float) -> bool:
    return -ABSURD <= x <= ABSURD  # False for NaN and ±inf


def _bound(p: float, lo: float, hi: float, rate_lo: bool, rate_hi: bool) -> int:
    if p <= lo + BOUND_TOL:
        return RATE_LOWER if rate_lo else LOWER
    if p >= hi - BOUND_TOL:
        return RATE_UPPER if rate_hi else UPPER
    return FREE


def _rate_box(p_min: float, p_max: float, prev: float, rate: float
              ) -> tuple[float, float, bool, bool]:
    """[p_min, p_max] ∩ [prev − rate, prev + rate]; the position box wins if they miss."""
    lo = max(p_min, prev - rate)
    hi = min(p_max, prev + rate)
    if lo > hi:  # prev is farther outside the box than one step: go to the nearest bound
        lo = hi = p_min if prev < p_min else p_max
        return lo, hi, True, True
    return lo, hi, lo > p_min, hi < p_max


def _enter(theta: float, tau_d: float, k_d: float, has_prev: bool, prev1: float,
           prev2: float, theta_lo: float, theta_hi: float, p_min: float, p_max: float,
           rate: float) -> tuple:
    """Step 1: input checks, the angle clamp and the (rate-limited) box.

    Returns (ok, theta_used, out_of_range, lo1, hi1, lo2, hi2, rate_lo1, rate_hi1,
    rate_lo2, rate_hi2).
    """
    ok = _valid(theta) and _valid(tau_d) and _valid(k_d)
    if has_prev and not (_valid(prev1) and _valid(prev2)):
        ok = False
    th = theta
    out_of_range = False
    if th < theta_lo - RANGE_SLACK:
        th = theta_lo
        out_of_range = True
    elif th > theta_hi + RANGE_SLACK:
        th = theta_hi
        out_of_range = True
    lo1 = lo2 = p_min
    hi1 = hi2 = p_max
    rl1 = rh1 = rl2 = rh2 = False
    if ok and has_prev and rate < math.inf:
        lo1, hi1, rl1, rh1 = _rate_box(p_min, p_max, prev1, rate)
        lo2, hi2, rl2, rh2 = _rate_box(p_min, p_max, prev2, rate)
    return ok, th, out_of_range, lo1, hi1, lo2, hi2, rl1, rh1, rl2, rh2


def reset_state(p1: float, p2: float, has_prev: bool, prev1: float, prev2: float,
                p_min: float, hold: bool) -> tuple[bool, float, float, bool]:
    """The state after a reset to the pressures (p1, p2), bar: the one rule of
    ``Allocator.reset`` and the C export's ``<prefix>_reset`` (a port of this function).

    Valid pressures (finite, |p| <= ABSURD; outside the box too: the next step then goes
    to the nearest bound, as from any ``p_prev``) become the state. Invalid ones are the
    allocation's invalid input: the state becomes its fallback, both chambers at
    ``p_min`` (the next steps are rate-limited from the floor, never a free jump), or
    with ``hold`` the state it had (if any). Never "no previous allocation": that would
    let the next call jump by any amount.

    Returns (has_prev, state1, state2, ok).
    """
    if _valid(p1) and _valid(p2):
        return True, p1, p2, True
    if hold and has_prev:
        return True, prev1, prev2, False
    return True, p_min, p_min, False


def _invalid_theta(theta: float, theta_lo: float, theta_hi: float) -> float:
    """The angle reported for invalid input: clamped to the range, or NaN if not finite."""
    if _valid(theta):
        return min(max(theta, theta_lo), theta_hi)
    return math.nan


def _invalid(coef, center: float, scale: float, theta: float, theta_lo: float,
             theta_hi: float, has_prev: bool, prev1: float, prev2: float, p_min: float,
             p_max: float, hold: bool) -> tuple:
    """The fallback for invalid input: both chambers at the floor (the most compliant
    state), or p_prev clipped to the box with ``hold``; status INVALID."""
    if hold and has_prev and _valid(prev1) and _valid(prev2):
        p1 = min(max(prev1, p_min), p_max)
        p2 = min(max(prev2, p_min), p_max)
    else:
        p1 = p2 = p_min
    th = _invalid_theta(theta, theta_lo, theta_hi)
    tau = k = math.nan
    if th == th:
        e = _horner6(coef, (th - center) / scale)
        tau = e[0] * p1 + e[1] * p2 + e[4]
        k = e[2] * p1 + e[3] * p2 + e[5]
    b1 = _bound(p1, p_min, p_max, False, False)
    b2 = _bound(p2, p_min, p_max, False, False)
    return p1, p2, tau, k, th, INVALID, b1, b2, 0.0


def _leave(e: tuple, p1: float, p2: float, code: int, clip_output: bool, th: float,
           out_of_range: bool, has_prev: bool, prev1: float, prev2: float, p_min: float,
           hold: bool, lo1: float, hi1: float, lo2: float, hi2: float, rl1: bool,
           rh1: bool, rl2: bool, rh2: bool) -> tuple:
    """Step 3: failure fallback, the safety clip, achieved torque and stiffness, status
    and bound flags. Returns the pipeline's 9-tuple."""
    if code == CODE_FAILED or not (_valid(p1) and _valid(p2)):
        # the solver failed: never pass its numbers on; the fallback of invalid input
        code = CODE_FAILED
        if hold and has_prev:
            p1, p2 = prev1, prev2
        else:
            p1 = p2 = p_min
        p1 = min(max(p1, lo1), hi1)
        p2 = min(max(p2, lo2), hi2)
    if clip_output:
        p1 = min(max(p1, lo1), hi1)
        p2 = min(max(p2, lo2), hi2)
    violation = max(lo1 - p1, p1 - hi1, lo2 - p2, p2 - hi2, 0.0)
    tau = e[0] * p1 + e[1] * p2 + e[4]
    k = e[2] * p1 + e[3] * p2 + e[5]
    if code == CODE_FAILED:
        status = FAILED
    elif out_of_range:
        status = OUT_OF_RANGE
    elif code == CODE_NOT_UNIQUE:
        status = SINGULAR
    elif code == CODE_SATURATED:
        status = SATURATED
    else:
        status = FEASIBLE
    b1 = _bound(p1, lo1, hi1, rl1, rh1)
    b2 = _bound(p2, lo2, hi2, rl2, rh2)
    return p1, p2, tau, k, th, status, b1, b2, violation


def _no_solve(*args: object) -> tuple[float, float, int]:
    """Placeholder of ``_SOLVE`` in this module's own globals: every kernel is a
    :func:`variant` with its method's solve in its place."""
    raise TypeError("the pipeline templates run only as variant(...) with a solve")


#: A kernel variant's constants (set per variant by :func:`variant`).
_SOLVE: Callable[..., tuple[float, float, int]] = _no_solve
_CLIP_OUTPUT = True
_BRANCHES = False


def variant(template: Callable, namespace: dict, solve: Callable, clip_output: bool,
            branches: bool) -> Callable:
    """``template`` (:func:`_allocate_one` or :func:`_allocate_batch`) with its variant's
    constants as globals: the method's ``solve``, ``clip_output`` and ``branches``, over
    ``namespace`` (this module's globals, or their compiled versions). Globals, not a
    closure: a compiler treats them as constants of the function (and prunes the branch
    they decide), and the function's code alone identifies it in numba's on-disk cache."""
    import types

    ns = dict(namespace)
    ns.update(_SOLVE=solve, _CLIP_OUTPUT=clip_output, _BRANCHES=branches)
    return types.FunctionType(template.__code__, ns, template.__name__)


def make_allocate_one(solve: Callable, clip_output: bool = True,
                      branches: bool = False) -> Callable:
    """Build the one-demand pipeline around a method's ``solve``.

    With ``clip_output=False`` (the ``inverse`` baseline only) the method's pressures are
    returned as they are, so that users see how far they leave the box. With
    ``branches=True`` (a model with a hysteresis band) it evaluates the model of the
    demand's branch; without, the centre model whatever the branch (the compiler drops the
    band code: a model without a band runs the pipeline of before, as fast). Either way a
    branch that is not a number is invalid input.
    """
    return variant(_allocate_one, globals(), solve, clip_output, branches)


def make_allocate_batch(solve: Callable, clip_output: bool = True,
                        branches: bool = False) -> Callable:
    """Build the batch loop writing into preallocated outputs (see :data:`FLOAT_ROWS`,
    :data:`INT_ROWS`).

    Its loop body is ``allocate_one``'s three steps spelled out, not a call of
    ``allocate_one``: the compiler inlines small steps into the loop but not a whole
    pipeline, and the call alone halved the throughput (measured; see the benchmark's
    bare-kernel row). The steps are the same functions, so scalar and batch results are
    identical bit for bit (tested).
    """
    return variant(_allocate_batch, globals(), solve, clip_output, branches)


def _allocate_one(coef, params, center, scale, theta_lo, theta_hi, theta, tau_d, k_d,
                  branch, has_prev, prev1, prev2, p_min, p_max, rate, hold):
    """One allocation (the template of :func:`make_allocate_one`). Returns (p1, p2,
    torque, stiffness, theta_used, status, bound1, bound2, violation)."""
    ok, th, oor, lo1, hi1, lo2, hi2, rl1, rh1, rl2, rh2 = _enter(
        theta, tau_d, k_d, has_prev, prev1, prev2, theta_lo, theta_hi, p_min, p_max, rate)
    if not (ok and _valid(branch)):
        return _invalid(coef, center, scale, theta, theta_lo, theta_hi, has_prev, prev1,
                        prev2, p_min, p_max, hold)
    if _BRANCHES:
        e = _model(coef, (th - center) / scale, branch)
    else:
        e = _horner6(coef, (th - center) / scale)
    p1, p2, code = _SOLVE(params, th, e[0], e[1], e[2], e[3], e[4], e[5], tau_d, k_d,
                          lo1, hi1, lo2, hi2)
    return _leave(e, p1, p2, code, _CLIP_OUTPUT, th, oor, has_prev, prev1, prev2, p_min,
                  hold, lo1, hi1, lo2, hi2, rl1, rh1, rl2, rh2)


def _allocate_batch(coef, params, center, scale, theta_lo, theta_hi, theta, tau_d, k_d,
                    branch, has_prev, prev1, prev2, p_min, p_max, rate, hold, out_f, out_i):
    """The batch loop (the template of :func:`make_allocate_batch`)."""
    for n in range(theta.shape[0]):
        ok, th, oor, lo1, hi1, lo2, hi2, rl1, rh1, rl2, rh2 = _enter(
            theta[n], tau_d[n], k_d[n], has_prev, prev1[n], prev2[n], theta_lo,
            theta_hi, p_min, p_max, rate)
        if not (ok and _valid(branch[n])):
            r = _invalid(coef, center, scale, theta[n], theta_lo, theta_hi, has_prev,
                         prev1[n], prev2[n], p_min, p_max, hold)
        else:
            if _BRANCHES:
                e = _model(coef, (th - center) / scale, branch[n])
            else:
                e = _horner6(coef, (th - center) / scale)
            p1, p2, code = _SOLVE(params, th, e[0], e[1], e[2], e[3], e[4], e[5],
                                  tau_d[n], k_d[n], lo1, hi1, lo2, hi2)
            r = _leave(e, p1, p2, code, _CLIP_OUTPUT, th, oor, has_prev, prev1[n],
                       prev2[n], p_min, hold, lo1, hi1, lo2, hi2, rl1, rh1, rl2, rh2)
        _store(out_f, out_i, n, r, tau_d[n], k_d[n])


def _store(out_f, out_i, n: int, r: tuple, tau_d: float, k_d: float) -> None:
    """Step 4 of a batch: the pipeline's 9-tuple ``r`` into column ``n`` of the result
    buffers (see :data:`FLOAT_ROWS`, :data:`INT_ROWS`)."""
    out_f[ROW_P1, n] = r[0]
    out_f[ROW_P2, n] = r[1]
    out_f[ROW_TORQUE, n] = r[2]
    out_f[ROW_STIFFNESS, n] = r[3]
    out_f[ROW_THETA, n] = r[4]
    out_f[ROW_VIOLATION, n] = r[8]
    out_f[ROW_TORQUE_ERROR, n] = r[2] - tau_d
    out_f[ROW_STIFFNESS_ERROR, n] = r[3] - k_d
    out_i[ROW_STATUS, n] = r[5]
    out_i[ROW_BOUND1, n] = r[6]
    out_i[ROW_BOUND2, n] = r[7]


def _model(c, x: float, branch: float) -> tuple[float, float, float, float, float, float]:
    """E₁₁, E₁₂, E₂₁, E₂₂, r₁, r₂ of branch z = ``branch`` clipped to [−1, 1] at scaled
    angle x: rows 0–5 of ``c`` (the centre model) plus z times rows 6–11 (the band). z = 0
    evaluates the centre rows only, so the centre model's numbers are exactly today's."""
    e = _horner6(c, x)
    if branch != 0.0:
        e = _off_centre(e, c, x, min(max(branch, -1.0), 1.0))
    return e


def _off_centre(e: tuple, c, x: float, z: float) -> tuple[float, float, float, float, float,
                                                            float]:
    """The centre model's ``e`` plus z times the band's rows (z ≠ 0, clipped)."""
    b = _horner6_band(c, x)
    return (e[0] + z * b[0], e[1] + z * b[1], e[2] + z * b[2], e[3] + z * b[3],
            e[4] + z * b[4], e[5] + z * b[5])


def _make_horner6(o: int) -> Callable:
    """Horner on rows o … o+5 of a coefficient table (the offset is a constant of the
    returned function: the compiler unrolls the six rows as with literal indices)."""

    def horner6(c, x: float) -> tuple[float, float, float, float, float, float]:
        n = len(c[0])
        a0 = c[o][n - 1]
        a1 = c[o + 1][n - 1]
        a2 = c[o + 2][n - 1]
        a3 = c[o + 3][n - 1]
        a4 = c[o + 4][n - 1]
        a5 = c[o + 5][n - 1]
        for k in range(n - 2, -1, -1):
            a0 = a0 * x + c[o][k]
            a1 = a1 * x + c[o + 1][k]
            a2 = a2 * x + c[o + 2][k]
            a3 = a3 * x + c[o + 3][k]
            a4 = a4 * x + c[o + 4][k]
            a5 = a5 * x + c[o + 5][k]
        return a0, a1, a2, a3, a4, a5

    return horner6


#: E₁₁, E₁₂, E₂₁, E₂₂, r₁, r₂ of the centre model at scaled angle x (rows 0–5; ``c[i][k]``
#: is the x^k coefficient), and their band terms (rows 6–11).
_horner6 = _make_horner6(0)
_horner6_band = _make_horner6(6)
