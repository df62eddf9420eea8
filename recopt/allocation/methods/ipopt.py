"""Method ``ipopt``: the nonlinear allocation by CasADi's ``nlpsol`` with IPOPT — a
general-purpose interior-point reference for ``nonlinear`` (local, from the middle of the
box; ms per call).

The objective w_τ(τ(p) − τ_d)² + w_K(K(p) − K_d)² is built from the model's own CasADi
functions (a spline model's B-spline nodes), with θ and the demand as parameters; per
call only the parameters and the (rate-limited) bounds change. A solve IPOPT does not
report as a success (converged, or to its acceptable level) is a failure (status FAILED),
never a number passed on: far out of reach an interior-point method can run out of
iterations (how often, on the muscle pair: docs/pneumatic-muscles.md). Weighted only.

Options: ``solver_options`` (passed to ``nlpsol``).
"""

from __future__ import annotations

import math
import threading
from typing import TYPE_CHECKING, Any

import numpy as np

from .._method import Kind, MethodImpl
from ..families import spline_params
from ..kernels import branch_and_bound
from ..kernels.codes import CODE_FAILED, CODE_MET, CODE_SATURATED
from ._quiet import c_stdout_silenced
from .nonlinear import check_pressure_box

if TYPE_CHECKING:
    from ...model import ModelLike
    from .._settings import AllocatorSettings

OPTIONS: tuple[str, ...] = ("solver_options",)
#: A demand counts as met when IPOPT's torque and stiffness errors are below this,
#: relative to 1 + |demand| (IPOPT converges to its tolerance, not to round-off).
MET_TOL = 1e-7


class IpoptSolve:
    """The ``solve_at`` hook of one IPOPT problem (serialised by a lock: the solver object
    is shared); the pipeline's ``model_at`` is the Gauss–Newton kernels' own evaluation of
    the model's tables, as Python."""

    def __init__(self, model: Any, settings: Any, options: dict[str, Any]) -> None:
        import casadi as ca

        f = model.functions
        p = ca.MX.sym("p", 2)
        par = ca.MX.sym("par", 4)  # theta, tau_d, k_d, the hysteresis branch z
        band, band_slope = f["band"](par[0], p[0], p[1])
        tau = f["torque"](par[0], p[0], p[1]) - par[3] * band
        k = f["stiffness"](par[0], p[0], p[1]) + par[3] * band_slope
        wt, wk = settings.weights
        obj = wt * (tau - par[1]) ** 2 + wk * (k - par[2]) ** 2
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "ipopt.tol": 1e-8, "ipopt.acceptable_tol": 1e-6, "ipopt.acceptable_iter": 3,
                "ipopt.mu_strategy": "adaptive", "ipopt.max_iter": 200,
                **options.get("solver_options", {})}
        with c_stdout_silenced():
            self.solver = ca.nlpsol("recopt_nonlinear", "ipopt", {"x": p, "p": par, "f": obj},
                                    opts)
        self._lock = threading.Lock()
        self.model = model

    def _solve(self, th: float, z: float, tau_d: float, k_d: float, lo1: float, hi1: float,
               lo2: float, hi2: float) -> tuple[float, float, bool]:
        try:
            with self._lock:
                sol = self.solver(p=[th, tau_d, k_d, z], lbx=[lo1, lo2], ubx=[hi1, hi2],
                                  x0=[0.5 * (lo1 + hi1), 0.5 * (lo2 + hi2)])
                ok = bool(self.solver.stats().get("success", False))
        except RuntimeError:
            return math.nan, math.nan, False
        if not ok:
            return math.nan, math.nan, False
        x = np.asarray(sol["x"], dtype=float).ravel()
        return float(x[0]), float(x[1]), True

    def solve_at(self, tables: Any, params: Any, th: float, z: float, tau_d: float,
                 k_d: float, lo1: float, hi1: float, lo2: float, hi2: float) -> tuple:
        """The pipeline's hook: IPOPT's answer in the box, met if both errors are below
        :data:`MET_TOL` relative, and the model's linearisation there, on branch z (clipped
        to [−1, 1]; the centre for a model without a band)."""
        z = min(max(z, -1.0), 1.0) if getattr(self.model, "band", None) is not None else 0.0
        p1, p2, ok = self._solve(th, z, tau_d, k_d, lo1, hi1, lo2, hi2)
        if not ok:
            return math.nan, math.nan, CODE_FAILED, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        p1 = min(max(p1, lo1), hi1)
        p2 = min(max(p2, lo2), hi2)
        E, r = self.model.matrices(th, p1, p2, branch=z)
        e = (float(E[0, 0]), float(E[0, 1]), float(E[1, 0]), float(E[1, 1]), float(r[0]),
             float(r[1]))
        tau = e[0] * p1 + e[1] * p2 + e[4]
        k = e[2] * p1 + e[3] * p2 + e[5]
        met = (abs(tau - tau_d) <= MET_TOL * (1 + abs(tau_d))
               and abs(k - k_d) <= MET_TOL * (1 + abs(k_d)))
        return p1, p2, CODE_MET if met else CODE_SATURATED, *e


def build(settings: AllocatorSettings, model: ModelLike) -> MethodImpl:
    """IPOPT through CasADi on the model's own functions."""
    check_pressure_box(settings, model)
    solve = IpoptSolve(model, settings, dict(settings.options))
    return MethodImpl(Kind.PYTHON, spline_params(settings, model),
                      model_at=branch_and_bound.model_at, solve_at=solve.solve_at,
                      backend=solve.solver)
