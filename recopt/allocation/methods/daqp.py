"""Method ``daqp``: DAQP, the dual active-set solver for small dense QPs, one workspace.

DAQP (Arnström, Bemporad and Axehill, "A dual active-set solver for embedded quadratic
programming using recursive LDLᵀ updates", IEEE TAC 2022) is built for exactly this kind
of problem: a few variables, simple bounds, a real-time loop. Its ``daqp.Model`` is set
up once (its workspace is allocated at build time, no allocation per solve); each call
writes H = 2Q/s, f = −2b/s and the box into preallocated arrays, updates the model and
solves. s is the largest diagonal entry of Q, so the data DAQP sees are O(1) whatever
the weights' or the model's scale (the minimiser does not change).

Every call starts from the same state: the constraint senses are reset to "inactive
inequality" on every update (otherwise DAQP warm starts from the previous call's active
set, and an answer would depend on the calls before it). A singular H (E of rank one)
is handled by DAQP's own proximal-point regularisation (its default ``eps_prox``
< 0: on only when the Cholesky factor of H fails); those iterations start from the
workspace's last iterate, so such a solve is repeated from a freshly set-up workspace
(≈ 1 in 10 of the test problems, the rank-one ones). The chambers at a bound of DAQP's
active set (a nonzero multiplier) are returned at that bound exactly. An exit flag ≤ 0 (infeasible,
cycling, iteration limit, ...) is a failure (status FAILED) and the model is set up
anew, so that the next call starts clean. Settings (``options``) are DAQP's own:
``primal_tol``, ``dual_tol``, ``iter_limit``, ... (see ``daqp.Model().settings``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .._method import Kind, MethodImpl

if TYPE_CHECKING:
    from ...model import ModelLike
    from .._settings import AllocatorSettings
from ._qp_backend import QPBackend, SolverFailed, hessian_and_gradient, weights_params

OPTIONS: tuple[str, ...] = ("primal_tol", "dual_tol", "zero_tol", "pivot_tol",
                            "progress_tol", "cycle_tol", "iter_limit", "eps_prox",
                            "eta_prox", "sing_tol", "refactor_tol")


class DAQPBackend(QPBackend):
    """One ``daqp.Model`` over p = (p₁, p₂) with the box as DAQP's simple bounds (no
    general constraint rows)."""

    def __init__(self, options: dict[str, Any]) -> None:
        super().__init__()
        import daqp

        self._daqp = daqp
        self._options = dict(options)
        self._H = np.eye(2)
        self._f = np.zeros(2)
        self._A = np.zeros((0, 2))  # no general constraints: the bounds are simple bounds
        self._hi = np.ones(2)
        self._lo = np.zeros(2)
        self._sense = np.zeros(2, dtype=np.int32)  # both bounds inactive: a cold start
        self._setup()

    def _setup(self) -> None:
        """A new workspace, set up on an identity problem (the data buffers untouched)."""
        self.solver = self._daqp.Model()
        flag = self.solver.setup(np.eye(2), np.zeros(2), self._A, np.ones(2), np.zeros(2),
                                 self._sense)[0]
        if flag < 0:  # pragma: no cover - DAQP sets an identity problem up
            raise RuntimeError(f"DAQP setup failed (exit flag {flag})")
        if self._options:
            self.solver.settings = self._options

    def pressures(self, params: Any, e11: float, e12: float, e21: float, e22: float,
                  d1: float, d2: float, lo1: float, hi1: float, lo2: float,
                  hi2: float) -> tuple[float, float]:
        """DAQP's own answer, before the pipeline's safety clip."""
        q11, q12, q22, b1, b2 = hessian_and_gradient(params, e11, e12, e21, e22, d1, d2)
        s = max(q11, q22)
        s = 2.0 / s if s > 0.0 else 1.0
        H = self._H
        H[0, 0], H[0, 1], H[1, 0], H[1, 1] = s * q11, s * q12, s * q12, s * q22
        self._f[0], self._f[1] = -s * b1, -s * b2
        self._lo[0], self._lo[1] = lo1, lo2
        self._hi[0], self._hi[1] = hi1, hi2
        x, flag, info = self._update_and_solve()
        if flag > 0 and info["nodes"] > 1:
            # proximal-point iterations (H singular) start from the workspace's last
            # iterate: solve again from a fresh workspace, so that the answer does not
            # depend on the calls before
            self._setup()
            x, flag, info = self._update_and_solve()
        if flag <= 0:
            self._setup()  # a failed solve leaves its working set behind
            raise SolverFailed(f"DAQP exit flag {flag}")
        # the active set's bounds exactly (DAQP's x meets them to its primal tolerance):
        # a simple bound's multiplier is negative at the lower bound, positive at the upper
        lam = info["lam"]
        p1 = lo1 if lam[0] < 0.0 else hi1 if lam[0] > 0.0 else float(x[0])
        p2 = lo2 if lam[1] < 0.0 else hi2 if lam[1] > 0.0 else float(x[1])
        return p1, p2

    def _update_and_solve(self) -> tuple[Any, int, dict[str, Any]]:
        flag = self.solver.update(H=self._H, f=self._f, bupper=self._hi, blower=self._lo,
                                  sense=self._sense)
        if flag < 0:
            return None, flag, {}
        x, _, flag, info = self.solver.solve()
        return x, flag, info


def build(settings: AllocatorSettings, model: ModelLike) -> MethodImpl:
    """One DAQP workspace, set up once."""
    backend = DAQPBackend(dict(settings.options))
    return MethodImpl(Kind.PYTHON, weights_params(settings), solve=backend.solve,
                      backend=backend)
