"""Shared pieces of the QP backends (osqp, cvxpy, casadi)."""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from ..kernels import box_qp
from ..kernels.codes import CODE_FAILED, PRIORITY_NONE

__all__ = ["QPBackend", "SolverFailed", "hessian_and_gradient", "weights_params"]


def weights_params(settings: Any) -> np.ndarray:
    """``(w_τ, w_K, priority=none)``: the params the exact analysis needs."""
    return np.array([settings.weights[0], settings.weights[1], float(PRIORITY_NONE)])


class SolverFailed(Exception):
    """Raised by :meth:`QPBackend.pressures` when the solver does not report a solution."""


class QPBackend:
    """Base of the QP backends: a solver's pressures, the exact analysis's status code.

    The status describes the problem (is the demand reachable in the box, is the optimum
    unique), so it is the same whichever backend computed the pressures; it comes from the
    compiled exact solver. The one exception is a solver that fails (raises, reports a
    status other than solved, or returns a non-finite number): that call's code is
    FAILED. A subclass implements :meth:`pressures`; its solver object is shared, so
    :meth:`solve` holds the backend's lock around it (calls from several threads are
    serialised, never interleaved).
    """

    def __init__(self) -> None:
        from .._jit import compiled

        self._code: Callable = compiled(box_qp.pipeline_solve)
        self._lock = threading.Lock()

    def pressures(self, params: Any, e11: float, e12: float, e21: float, e22: float,
                  d1: float, d2: float, lo1: float, hi1: float, lo2: float,
                  hi2: float) -> tuple[float, float]:
        """The solver's own minimiser of the weighted QP (``d = demand − r``), bar."""
        raise NotImplementedError

    def solve(self, params: Any, theta: float, e11: float, e12: float, e21: float,
              e22: float, r1: float, r2: float, tau_d: float, k_d: float, lo1: float,
              hi1: float, lo2: float, hi2: float) -> tuple[float, float, int]:
        """The pipeline's solve: code FAILED if the solver fails (the pipeline falls back)."""
        try:
            with self._lock:
                p1, p2 = self.pressures(params, e11, e12, e21, e22, tau_d - r1, k_d - r2,
                                        lo1, hi1, lo2, hi2)
        except Exception:  # a solver failure must never reach the control loop
            return math.nan, math.nan, CODE_FAILED
        p1, p2 = finite_or_nan(p1), finite_or_nan(p2)
        if math.isnan(p1) or math.isnan(p2):
            return math.nan, math.nan, CODE_FAILED
        code = self._code(params, theta, e11, e12, e21, e22, r1, r2, tau_d, k_d,
                          lo1, hi1, lo2, hi2)[2]
        return p1, p2, code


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
