"""Shared pieces of the QP backends (osqp, cvxpy, casadi, and any later one).

A backend implements :meth:`QPBackend.pressures`; :meth:`QPBackend.solve` around it
normalises the problem that the solver sees and judges the answer it returns (see the
class's docstring), so every backend gets the same scaling and the same honest status.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from ..kernels import box_qp
from ..kernels.codes import (
    CODE_FAILED,
    CODE_ITERATION_CAP,
    CODE_MET,
    CODE_NOT_UNIQUE,
    CODE_SATURATED,
    PRIORITY_NONE,
)
from ..kernels.pipeline import BOUND_TOL

__all__ = ["BACKEND_TOL", "ROUNDOFF", "QPBackend", "SolverFailed", "answer_code",
           "finite_or_nan", "hessian_and_gradient", "normalisation", "weights_params"]

#: The QP backends' stated tolerance, in bar (``QPBackend.tolerance``; a backend may state
#: its own): an answer meets the demand if its torque and stiffness errors are at most
#: what a change of this many bar in each chamber makes, and is optimal if its objective
#: exceeds the optimum's by at most what such a change from the optimum can add.
BACKEND_TOL = 1e-6
#: Relative round-off allowed on top of :data:`BACKEND_TOL` when an error or the
#: objective is evaluated (in units of the terms that make it up).
ROUNDOFF = 1e-12


def weights_params(settings: Any) -> np.ndarray:
    """``(w_τ, w_K, priority=none)``: the params the exact analysis needs."""
    return np.array([settings.weights[0], settings.weights[1], float(PRIORITY_NONE)])


class SolverFailed(Exception):
    """Raised by :meth:`QPBackend.pressures` when the solver does not report a solution."""


def normalisation(wt: float, wk: float, e11: float, e12: float, e21: float,
                  e22: float) -> tuple[float, float, float]:
    """The uniform scaling that every backend's problem is handed in.

    Parameters
    ----------
    wt, wk : float
        The weights, 1/(N·m)² and 1/(N·m/rad)², ≥ 0, not both zero.
    e11, e12, e21, e22 : float
        E row-major, N·m/bar and N·m/(rad·bar).

    Returns
    -------
    omega_t, omega_k : float
        The weights divided by a power of two that puts the larger in [0.5, 1).
    sigma : float
        A power of two by which E and d are multiplied, so that the largest entry of
        W^½E (with the normalised weights) lies in [0.5, 1): the Hessian EᵀWE then has a
        norm between 0.25 and 4, whatever the model's and the weights' scale. Powers of
        two scale without rounding, and a uniform factor does not move the minimiser.
    """
    w = max(wt, wk)
    omega_t, omega_k = wt, wk
    if 0.0 < w < math.inf:
        shift = -math.frexp(w)[1]
        omega_t, omega_k = math.ldexp(wt, shift), math.ldexp(wk, shift)
    a = max(math.sqrt(omega_t) * max(abs(e11), abs(e12)),
            math.sqrt(omega_k) * max(abs(e21), abs(e22)))
    sigma = math.ldexp(1.0, -math.frexp(a)[1]) if 0.0 < a < math.inf else 1.0
    return omega_t, omega_k, sigma


def _at_optimum_bound(p: float, opt: float, lo: float, hi: float, tol: float) -> float:
    """p put on the bound where the optimum's coordinate ``opt`` lies, if within ``tol``."""
    if abs(opt - lo) <= BOUND_TOL and abs(p - lo) <= tol:
        return lo
    if abs(opt - hi) <= BOUND_TOL and abs(p - hi) <= tol:
        return hi
    return p


def answer_code(p1: float, p2: float, opt1: float, opt2: float, opt_code: int, e11: float,
                e12: float, e21: float, e22: float, d1: float, d2: float, wt: float,
                wk: float, lo1: float, hi1: float, lo2: float, hi2: float,
                tol: float) -> tuple[float, float, int]:
    """A backend's answer in the box, and the code that describes it.

    Parameters
    ----------
    p1, p2 : float
        The backend's pressures, bar (finite).
    opt1, opt2, opt_code : float, float, int
        The exact solution of the same problem and its code (the certificate).
    e11, e12, e21, e22, d1, d2 : float
        The problem's E and d = demand − r (any uniform scaling of both).
    wt, wk : float
        The weights (any uniform scaling).
    lo1, hi1, lo2, hi2 : float
        The box, bar.
    tol : float
        The backend's stated tolerance, bar (see :data:`BACKEND_TOL`).

    Returns
    -------
    p1, p2 : float
        The answer clipped into the box; a chamber within ``tol`` of the bound at which
        the optimum sits is put on it (as the safety clip does from outside).
    code : int
        CODE_MET if the answer's torque and stiffness errors are within what ``tol`` bar
        per chamber makes (plus :data:`ROUNDOFF`) — CODE_NOT_UNIQUE instead where the
        optimum is not unique; otherwise, if the answer is optimal to ``tol`` (objective
        within what a step of ``tol`` bar from the optimum can add), CODE_NOT_UNIQUE or,
        with a chamber at a bound, CODE_SATURATED; otherwise — the demand is reachable and
        the answer misses it, or the answer is not the best compromise —
        CODE_ITERATION_CAP: the solver stopped before the optimum.
    """
    p1 = _at_optimum_bound(min(max(p1, lo1), hi1), opt1, lo1, hi1, tol)
    p2 = _at_optimum_bound(min(max(p2, lo2), hi2), opt2, lo2, hi2, tol)
    et = e11 * p1 + e12 * p2 - d1
    ek = e21 * p1 + e22 * p2 - d2
    rt = ROUNDOFF * (abs(e11 * p1) + abs(e12 * p2) + abs(d1))
    rk = ROUNDOFF * (abs(e21 * p1) + abs(e22 * p2) + abs(d2))
    if (abs(et) <= tol * (abs(e11) + abs(e12)) + rt
            and abs(ek) <= tol * (abs(e21) + abs(e22)) + rk):
        return p1, p2, CODE_NOT_UNIQUE if opt_code == CODE_NOT_UNIQUE else CODE_MET
    if opt_code == CODE_MET:  # reachable, and this answer does not reach it
        return p1, p2, CODE_ITERATION_CAP
    # optimal: f(p) − f(p*) = ∇f(p*)·δ + δᵀQδ ≤ tol·|∇f(p*)|₁ + tol²·Σ|Qᵢⱼ| for |δ|∞ ≤ tol
    st = e11 * opt1 + e12 * opt2 - d1
    sk = e21 * opt1 + e22 * opt2 - d2
    g1 = 2.0 * (wt * e11 * st + wk * e21 * sk)
    g2 = 2.0 * (wt * e12 * st + wk * e22 * sk)
    q = wt * (abs(e11) + abs(e12)) ** 2 + wk * (abs(e21) + abs(e22)) ** 2
    slack = (tol * (abs(g1) + abs(g2)) + tol * tol * q
             + 4.0 * (wt * (abs(et) + abs(st) + rt) * rt + wk * (abs(ek) + abs(sk) + rk) * rk))
    optimal = wt * et * et + wk * ek * ek <= wt * st * st + wk * sk * sk + slack
    if not optimal:
        return p1, p2, CODE_ITERATION_CAP
    if opt_code == CODE_NOT_UNIQUE:
        return p1, p2, CODE_NOT_UNIQUE
    at_bound = (p1 <= lo1 + BOUND_TOL or p1 >= hi1 - BOUND_TOL
                or p2 <= lo2 + BOUND_TOL or p2 >= hi2 - BOUND_TOL)
    return p1, p2, CODE_SATURATED if at_bound else CODE_ITERATION_CAP


class QPBackend:
    """Base of the QP backends: a solver's pressures, and a status that describes them.

    A subclass implements :meth:`pressures` (the solver's minimiser of the weighted box
    QP it is given); :meth:`solve`, which the pipeline calls, does the rest, the same for
    every backend:

    1. **Normalisation.** The solver is handed the problem scaled by powers of two
       (:func:`normalisation`): weights whose larger is in [0.5, 1) and E, d such that
       the Hessian EᵀWE has a norm between 0.25 and 4. Weights scaled uniformly by any
       factor, and models (with their demands) scaled by 1e-6 … 1e6, give the solver the
       same numbers up to rounding, so the same allocation to its tolerance; unscaled, a
       solver's absolute tolerances (OSQP's eps_abs, Clarabel's, qpOASES') decide
       nothing on a problem of objective 1e-18 and too much on one of 1e18.
       :meth:`pressures` must therefore read the weights from ``params``, not from the
       settings.
    2. **The status describes the answer** (:func:`answer_code`), to the backend's
       stated :attr:`tolerance` (:data:`BACKEND_TOL` = 1e-6 bar unless a backend states
       its own): the answer's torque and stiffness errors, computed from its (clipped)
       pressures and the model's E and r of the call, are compared with what
       ``tolerance`` bar per chamber makes. Met: FEASIBLE (SINGULAR where the optimum is
       not unique). Not met, but optimal to the tolerance — its objective within what a
       step of ``tolerance`` bar from the exact optimum (compiled
       :mod:`~recopt.allocation.kernels.box_qp`, the certificate) can add — and with a
       chamber at a bound: SATURATED (SINGULAR where the optimum is not unique). Else
       the solver stopped short of the optimum (the demand is reachable and the answer
       misses it, or the compromise is not the best): ITERATION_LIMIT, with the
       solver's pressures. A backend that misses the optimum never says FEASIBLE or
       SATURATED.
    3. **Bounds.** The answer is clipped into the box, and a chamber within
       ``tolerance`` of the bound at which the optimum sits is put on it, so that the
       bound flags (1e-9 bar) name the bound the solver meant.

    A solver that fails (raises, reports a status other than solved, or returns a
    non-finite number) gives code FAILED (the pipeline's fallback). The solver object is
    shared, so :meth:`solve` holds the backend's lock around it (calls from several
    threads are serialised, never interleaved).
    """

    #: The stated tolerance (bar) of this backend's answers, see :data:`BACKEND_TOL`.
    tolerance: float = BACKEND_TOL

    def __init__(self) -> None:
        from .._jit import compiled

        self._exact: Callable = compiled(box_qp.solve)
        self._lock = threading.Lock()

    def pressures(self, params: Any, e11: float, e12: float, e21: float, e22: float,
                  d1: float, d2: float, lo1: float, hi1: float, lo2: float,
                  hi2: float) -> tuple[float, float]:
        """The solver's own minimiser of ``w_τ (E₁·p − d₁)² + w_K (E₂·p − d₂)²`` over the
        box, bar, with ``(w_τ, w_K) = params[0], params[1]`` (normalised by
        :meth:`solve`)."""
        raise NotImplementedError

    def solve(self, params: Any, theta: float, e11: float, e12: float, e21: float,
              e22: float, r1: float, r2: float, tau_d: float, k_d: float, lo1: float,
              hi1: float, lo2: float, hi2: float) -> tuple[float, float, int]:
        """The pipeline's solve: the backend's pressures and the code of that answer
        (FAILED if the solver fails: the pipeline falls back)."""
        wt, wk, sigma = normalisation(params[0], params[1], e11, e12, e21, e22)
        e11, e12, e21, e22 = sigma * e11, sigma * e12, sigma * e21, sigma * e22
        d1, d2 = sigma * (tau_d - r1), sigma * (k_d - r2)
        priority = int(params[2])
        try:
            with self._lock:
                p1, p2 = self.pressures((wt, wk, float(priority)), e11, e12, e21, e22, d1,
                                        d2, lo1, hi1, lo2, hi2)
        except Exception:  # a solver failure must never reach the control loop
            return math.nan, math.nan, CODE_FAILED
        p1, p2 = finite_or_nan(p1), finite_or_nan(p2)
        if math.isnan(p1) or math.isnan(p2):
            return math.nan, math.nan, CODE_FAILED
        opt1, opt2, opt_code = self._exact(e11, e12, e21, e22, d1, d2, wt, wk, priority,
                                           lo1, hi1, lo2, hi2)
        return answer_code(p1, p2, opt1, opt2, opt_code, e11, e12, e21, e22, d1, d2, wt, wk,
                           lo1, hi1, lo2, hi2, self.tolerance)


def hessian_and_gradient(params: Any, e11: float, e12: float, e21: float, e22: float,
                         d1: float, d2: float) -> tuple[float, float, float, float, float]:
    """Q = EᵀWE (q11, q12, q22) and b = EᵀWd of f(p) = pᵀQp − 2bᵀp + const."""
    wt, wk = params[0], params[1]
    q11 = wt * e11 * e11 + wk * e21 * e21
    q12 = wt * e11 * e12 + wk * e21 * e22
    q22 = wt * e12 * e12 + wk * e22 * e22
    b1 = wt * e11 * d1 + wk * e21 * d2
    b2 = wt * e12 * d1 + wk * e22 * d2
    return q11, q12, q22, b1, b2


def finite_or_nan(x: float) -> float:
    """A backend's number, or NaN if it is not a finite float (the pipeline then falls back)."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        return math.nan
    return v if math.isfinite(v) else math.nan
