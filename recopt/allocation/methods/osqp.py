"""Method ``osqp``: one OSQP problem, set up once, every call from the same state.

Tolerances: OSQP's defaults (eps_abs = eps_rel = 1e-3, no polishing) leave errors near
1e-2 bar and bound violations near 1e-3 bar on this problem. Here eps_abs = eps_rel =
1e-12 and polishing is on. Polishing solves the KKT system of the detected active set
exactly; an interior optimum (no active set, no polishing) rests on the ADMM tolerance,
which at 1e-10 still left 1.6e-6 bar on demands with cond(W^½E) ≈ 1e3 and at 1e-12 leaves
≲ 3e-8 bar. These tolerances are absolute: they hold because the problem OSQP is handed is
normalised (:class:`~._qp_backend.QPBackend`: Hessian norm 0.25 … 4, whatever the weights'
and the model's scale; unnormalised, weights of 1e-20 made every iterate "solved" at once).
The answer matches ``exact`` to 1e-6 bar on well-posed demands (tested).

Every call starts from the same state: warm starting is off, the step size ρ (which OSQP
adapts during a solve and would carry into the next) is reset to its initial value, and
data scaling is off (OSQP keeps the scaling of earlier data across updates, so a scaled
solve depends on the calls before it; a 2×2 problem needs no equilibration, and without
it the answers match ``exact`` more closely). Otherwise the same demand gives results a
few ulp apart in a batch, in a loop and from several threads; this way every call's
answer depends on its inputs only. A solve that OSQP does not report
as solved (non-convex after an overflowing update, iteration limit, ...) is a failure
(status FAILED), and the solver is set up anew so that the next call starts clean.
OSQP 1.x prints a line on polished solves with no active set even when not verbose
(osqp/osqp issue 785) and error lines for overflowing matrices, through Python's
``sys.stdout``; they are muted for the calling thread only.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .._method import Kind, MethodImpl

if TYPE_CHECKING:
    from ...model import ModelLike
    from .._settings import AllocatorSettings
from ._qp_backend import QPBackend, SolverFailed, hessian_and_gradient, weights_params
from ._quiet import python_stdout_muted

OPTIONS: tuple[str, ...] = ("eps_abs", "eps_rel", "max_iter", "polishing", "rho", "scaling")
DEFAULTS: dict[str, Any] = {"eps_abs": 1e-12, "eps_rel": 1e-12, "max_iter": 100000,
                            "polishing": True, "rho": 0.1, "scaling": 0}
#: OSQP's statuses that carry a solution.
_SOLVED = ("OSQP_SOLVED", "OSQP_SOLVED_INACCURATE")


class OSQPBackend(QPBackend):
    """A 2-variable OSQP problem: P = 2Q (upper triangle, 3 entries), q = −2b, A = I."""

    def __init__(self, options: dict[str, Any]) -> None:
        super().__init__()
        import osqp
        import scipy.sparse as sp

        self._settings = {**DEFAULTS, **options}
        # the sparsity pattern of P stays the full upper triangle even when P12 is 0
        self._P = sp.csc_matrix((np.array([2.0, 0.0, 2.0]), np.array([0, 0, 1]),
                                 np.array([0, 1, 3])), shape=(2, 2))
        self._A = sp.csc_matrix(np.eye(2))
        self._osqp = osqp
        self._solved = tuple(int(osqp.SolverStatus[name]) for name in _SOLVED)
        self._setup()
        self._Px = np.empty(3)
        self._q = np.empty(2)
        self._lo = np.empty(2)
        self._hi = np.empty(2)

    def _setup(self) -> None:
        self.solver = self._osqp.OSQP()
        with python_stdout_muted():
            self.solver.setup(self._P, np.zeros(2), self._A, np.zeros(2), np.ones(2),
                              verbose=False, warm_starting=False, polish_refine_iter=10,
                              **self._settings)

    def pressures(self, params: Any, e11: float, e12: float, e21: float, e22: float,
                  d1: float, d2: float, lo1: float, hi1: float, lo2: float,
                  hi2: float) -> tuple[float, float]:
        """OSQP's own answer, before the pipeline's safety clip."""
        q11, q12, q22, b1, b2 = hessian_and_gradient(params, e11, e12, e21, e22, d1, d2)
        self._Px[:] = (2.0 * q11, 2.0 * q12, 2.0 * q22)
        self._q[:] = (-2.0 * b1, -2.0 * b2)
        self._lo[:] = (lo1, lo2)
        self._hi[:] = (hi1, hi2)
        with python_stdout_muted():  # OSQP prints on polish despite verbose=False
            self.solver.update_settings(rho=self._settings["rho"])  # no memory of the last
            self.solver.update(Px=self._Px, q=self._q, l=self._lo, u=self._hi)
            res = self.solver.solve(raise_error=False)
        if res.info.status_val not in self._solved:
            self._setup()  # a failed update can leave a broken factorisation behind
            raise SolverFailed(res.info.status)
        x = res.x
        return float(x[0]), float(x[1])


def build(settings: AllocatorSettings, model: ModelLike) -> MethodImpl:
    """One OSQP problem, set up once."""
    backend = OSQPBackend(dict(settings.options))
    return MethodImpl(Kind.PYTHON, weights_params(settings), solve=backend.solve,
                      backend=backend)
