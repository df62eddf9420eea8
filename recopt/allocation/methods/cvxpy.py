"""Method ``cvxpy``: the readable reference formulation, a DPP problem built once.

    minimise ‖W^½ (E p − d)‖²  subject to  lo ≤ p ≤ hi

with E, d, W^½, lo, hi as cvxpy Parameters, so cvxpy canonicalises once and each call only
substitutes numbers. Solved by Clarabel (an interior-point method, independent of OSQP's
ADMM). The problem it is handed is normalised (:class:`~._qp_backend.QPBackend`: the
Hessian's norm within 0.25 … 4), so its absolute tolerances mean the same on every model
and weight scale. They are tightened to a duality gap of 1e-16 and feasibility and KKT
ratio of 1e-12: where the optimum meets the demand on a bound (an active bound with zero
multiplier) interior-point iterates approach it like the square root of the gap. Of 4,905
reachable random problems (``tests/allocation_cases.py``, a quarter on an edge), the
former 1e-10/1e-8 left 1,034 more than the stated 1e-6 bar off (203 more than 1e-4 bar);
these leave 11 (1 more than 1e-4 bar), reported ITERATION_LIMIT, and none fails. Tighter
feasibility tolerances end "optimal_inaccurate" more often and worse.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from .._method import Kind, MethodImpl

if TYPE_CHECKING:
    from ...model import ModelLike
    from .._settings import AllocatorSettings
from ._qp_backend import QPBackend, SolverFailed, weights_params

OPTIONS: tuple[str, ...] = ("solver", "solver_options")
#: cvxpy statuses that carry a solution.
_SOLVED = ("optimal", "optimal_inaccurate")
_CLARABEL = {"tol_gap_abs": 1e-16, "tol_gap_rel": 1e-16, "tol_feas": 1e-12,
             "tol_ktratio": 1e-12, "max_iter": 200}


class CvxpyBackend(QPBackend):
    """The parametrised cvxpy problem and its parameters."""

    def __init__(self, settings: Any, options: dict[str, Any]) -> None:
        super().__init__()
        import cvxpy as cp

        self.p = cp.Variable(2, name="p")
        self.E = cp.Parameter((2, 2), name="E_weighted")
        self.d = cp.Parameter(2, name="d_weighted")
        self.lo = cp.Parameter(2, name="lo")
        self.hi = cp.Parameter(2, name="hi")
        self.problem = cp.Problem(cp.Minimize(cp.sum_squares(self.E @ self.p - self.d)),
                                  [self.p >= self.lo, self.p <= self.hi])
        if not self.problem.is_dpp():  # pragma: no cover - a guard for future edits
            raise RuntimeError("the allocation problem must be DPP")
        self.solver = options.get("solver", "CLARABEL")
        self.solver_options = dict(options.get("solver_options",
                                               _CLARABEL if self.solver == "CLARABEL" else {}))

    def pressures(self, params: Any, e11: float, e12: float, e21: float, e22: float,
                  d1: float, d2: float, lo1: float, hi1: float, lo2: float,
                  hi2: float) -> tuple[float, float]:
        st, sk = math.sqrt(params[0]), math.sqrt(params[1])
        # numpy arrays, not nested lists: cvxpy reads a nested list column by column
        self.E.value = np.array([[st * e11, st * e12], [sk * e21, sk * e22]])
        self.d.value = np.array([st * d1, sk * d2])
        self.lo.value = np.array([lo1, lo2])
        self.hi.value = np.array([hi1, hi2])
        self.problem.solve(solver=self.solver, warm_start=True, **self.solver_options)
        x = self.p.value
        if self.problem.status not in _SOLVED or x is None:
            raise SolverFailed(self.problem.status)
        return float(x[0]), float(x[1])


def build(settings: AllocatorSettings, model: ModelLike) -> MethodImpl:
    """The DPP problem, canonicalised once."""
    backend = CvxpyBackend(settings, dict(settings.options))
    return MethodImpl(Kind.PYTHON, weights_params(settings), solve=backend.solve,
                      backend=backend)
