"""Method ``proxsuite``: ProxQP (proxsuite's dense backend), one QP initialised once.

ProxQP (Bambade et al., "PROX-QP: Yet another Quadratic Programming Solver for Robotics
and beyond", RSS 2022) is a primal-dual proximal augmented-Lagrangian method. One
``proxqp.dense.QP`` with two variables and the box as its native box constraints is
initialised once; each call updates H = 2Q/s, g = −2b/s and the box, and solves. s is
the largest diagonal entry of Q, so the data are O(1) whatever the weights' or the
model's scale (the minimiser does not change); the preconditioner is off for the same
reason (a 2×2 problem at that scale needs none).

Tolerances: ProxQP's default eps_abs = 1e-5 leaves ~1e-5 bar; here eps_abs = 1e-10
(eps_rel 0), which costs a few more iterations. Every call starts from the same state:
the initial guess is the equality-constrained one (computed from the call's own data,
ProxQP's default; the warm starts carry the previous call's answer and multipliers in).
A singular H (E of rank one) needs nothing more: the proximal term regularises it. A
status other than solved (iteration limit, infeasible, ...) is a failure (status FAILED)
and the QP is initialised anew, so that the next call starts clean. ``options`` set
ProxQP's settings of those names (``eps_abs``, ``eps_rel``, ``max_iter``, ...).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .._method import Kind, MethodImpl

if TYPE_CHECKING:
    from ...model import ModelLike
    from .._settings import AllocatorSettings
from ._qp_backend import QPBackend, SolverFailed, hessian_and_gradient, weights_params

OPTIONS: tuple[str, ...] = ("eps_abs", "eps_rel", "max_iter", "max_iter_in", "check_duality_gap",
                            "eps_duality_gap_abs", "eps_duality_gap_rel",
                            "default_rho", "default_mu_eq", "default_mu_in")
DEFAULTS: dict[str, Any] = {"eps_abs": 1e-12, "eps_rel": 0.0, "max_iter": 1000,
                            "check_duality_gap": True, "eps_duality_gap_abs": 1e-12,
                            "eps_duality_gap_rel": 0.0}


class ProxsuiteBackend(QPBackend):
    """One dense ProxQP problem: n = 2, no equality or general inequality rows, the box
    as box constraints."""

    def __init__(self, options: dict[str, Any]) -> None:
        super().__init__()
        from proxsuite import proxqp

        self._proxqp = proxqp
        self._settings = {**DEFAULTS, **options}
        self._solved = proxqp.QPSolverOutput.PROXQP_SOLVED
        self._H = np.eye(2)
        self._g = np.zeros(2)
        self._lo = np.zeros(2)
        self._hi = np.ones(2)
        self._setup()

    def _setup(self) -> None:
        """A new QP, initialised on an identity problem (the data buffers untouched)."""
        proxqp = self._proxqp
        self.solver = proxqp.dense.QP(2, 0, 0, True)
        s = self.solver.settings
        for name, value in self._settings.items():
            setattr(s, name, value)
        s.initial_guess = proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
        s.verbose = False
        self.solver.init(np.eye(2), np.zeros(2), None, None, None, None, None, np.zeros(2),
                         np.ones(2), compute_preconditioner=False)

    def pressures(self, params: Any, e11: float, e12: float, e21: float, e22: float,
                  d1: float, d2: float, lo1: float, hi1: float, lo2: float,
                  hi2: float) -> tuple[float, float]:
        """ProxQP's own answer, before the pipeline's safety clip."""
        q11, q12, q22, b1, b2 = hessian_and_gradient(params, e11, e12, e21, e22, d1, d2)
        s = max(q11, q22)
        s = 2.0 / s if s > 0.0 else 1.0
        H = self._H
        H[0, 0], H[0, 1], H[1, 0], H[1, 1] = s * q11, s * q12, s * q12, s * q22
        self._g[0], self._g[1] = -s * b1, -s * b2
        self._lo[0], self._lo[1] = lo1, lo2
        self._hi[0], self._hi[1] = hi1, hi2
        try:
            self.solver.update(H=H, g=self._g, l_box=self._lo, u_box=self._hi)
            self.solver.solve()
        except (ValueError, RuntimeError) as e:
            self._setup()
            raise SolverFailed(str(e)) from e
        res = self.solver.results
        if res.info.status != self._solved:
            self._setup()
            raise SolverFailed(str(res.info.status))
        x = res.x
        return float(x[0]), float(x[1])


def build(settings: AllocatorSettings, model: ModelLike) -> MethodImpl:
    """One ProxQP problem, initialised once."""
    backend = ProxsuiteBackend(dict(settings.options))
    return MethodImpl(Kind.PYTHON, weights_params(settings), solve=backend.solve,
                      backend=backend)
