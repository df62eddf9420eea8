"""Method ``casadi``: CasADi's qpsol with qpOASES, built once with symbolic parameters.

The objective is written symbolically in the pressures and the parameters
(E, d, weights); CasADi derives the QP's Hessian and gradient from it, and qpOASES (an
active-set method) solves it. Per call only the parameter values (the normalised E, d and
weights of :class:`~._qp_backend.QPBackend`) and the bounds change.
qpOASES prints its banner on the first solve of a new solver only, so one warm-up solve
at build time runs with fd 1 silenced; calls on the real-time path redirect nothing. A
solve that qpOASES does not report as a success is a failure (status FAILED).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import casadi as ca

from .._method import Kind, MethodImpl

if TYPE_CHECKING:
    from ...model import ModelLike
    from .._settings import AllocatorSettings
from ._qp_backend import QPBackend, SolverFailed, weights_params
from ._quiet import c_stdout_silenced

OPTIONS: tuple[str, ...] = ("solver_options",)
_QPOASES = {"printLevel": "none", "error_on_fail": False, "sparse": False,
            "enableRegularisation": True, "terminationTolerance": 1e-12}


class CasadiBackend(QPBackend):
    """A CasADi qpsol over p = (p₁, p₂) with parameters (E row-major, d, w_τ, w_K)."""

    def __init__(self, settings: Any, options: dict[str, Any]) -> None:
        super().__init__()
        p = ca.SX.sym("p", 2)
        par = ca.SX.sym("par", 8)
        r_tau = par[0] * p[0] + par[1] * p[1] - par[4]
        r_k = par[2] * p[0] + par[3] * p[1] - par[5]
        f = par[6] * r_tau**2 + par[7] * r_k**2
        opts = {**_QPOASES, **options.get("solver_options", {})}
        with c_stdout_silenced():  # the banner comes with the first solve
            self.solver = ca.qpsol("recopt_allocation", "qpoases",
                                   {"x": p, "p": par, "f": f}, opts)
            self.solver(p=[1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0], lbx=[0.0, 0.0],
                        ubx=[1.0, 1.0], x0=[0.5, 0.5])

    def pressures(self, params: Any, e11: float, e12: float, e21: float, e22: float,
                  d1: float, d2: float, lo1: float, hi1: float, lo2: float,
                  hi2: float) -> tuple[float, float]:
        par = [e11, e12, e21, e22, d1, d2, params[0], params[1]]
        sol = self.solver(p=par, lbx=[lo1, lo2], ubx=[hi1, hi2],
                          x0=[0.5 * (lo1 + hi1), 0.5 * (lo2 + hi2)])
        if not self.solver.stats().get("success", False):
            raise SolverFailed(self.solver.stats().get("return_status", "unknown"))
        x = sol["x"]
        return float(x[0]), float(x[1])


def build(settings: AllocatorSettings, model: ModelLike) -> MethodImpl:
    """qpOASES through CasADi, built once with symbolic parameters."""
    backend = CasadiBackend(settings, dict(settings.options))
    return MethodImpl(Kind.PYTHON, weights_params(settings), solve=backend.solve,
                      backend=backend)
