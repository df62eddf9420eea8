"""Method ``ipopt``: the nonlinear allocation by CasADi's ``nlpsol`` with IPOPT — a
general-purpose interior-point reference for ``nonlinear`` (local, from the middle of the
box; ms per call).

The objective w_τ(τ(p) − τ_d)² + w_K(K(p) − K_d)² is built from the model's own CasADi
functions (a spline model's B-spline nodes), with θ and the demand as parameters; per
call only the parameters and the (rate-limited) bounds change. A solve IPOPT does not
report as a success (converged, or to its acceptable level) is a failure (status FAILED):
on the muscle pair's benchmark demands IPOPT runs out of its 200 iterations on about one
demand in ten, all of them far out of reach (measured; tighter tolerances, more
iterations and other barrier strategies did not help). Weighted only.

Options: ``solver_options`` (passed to ``nlpsol``).
"""

from __future__ import annotations

import math
import threading
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import _pipeline, exact, nonlinear
from .._method import Kind, MethodImpl
from ._quiet import c_stdout_silenced
from .nonlinear import check_pressure_box, nonlinear_params, nonlinear_tables

if TYPE_CHECKING:
    from ...model import ModelLike
    from .._settings import AllocatorSettings

OPTIONS: tuple[str, ...] = ("solver_options",)
#: A demand counts as met when IPOPT's torque and stiffness errors are below this,
#: relative to 1 + |demand| (IPOPT converges to its tolerance, not to round-off).
MET_TOL = 1e-7


class IpoptAllocator:
    """The pipeline's steps around one IPOPT solve (serialised by a lock: the solver
    object is shared)."""

    def __init__(self, model: Any, settings: Any, options: dict[str, Any]) -> None:
        import casadi as ca

        f = model.functions
        p = ca.MX.sym("p", 2)
        par = ca.MX.sym("par", 3)  # theta, tau_d, k_d
        tau = f["torque"](par[0], p[0], p[1])
        k = f["stiffness"](par[0], p[0], p[1])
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
        self.params = nonlinear_params(settings, model)  # (for evaluating the model)
        self.tables = nonlinear_tables(model, self.params)
        self.model = model

    def _solve(self, th: float, tau_d: float, k_d: float, lo1: float, hi1: float, lo2: float,
               hi2: float) -> tuple[float, float, int]:
        try:
            with self._lock:
                sol = self.solver(p=[th, tau_d, k_d], lbx=[lo1, lo2], ubx=[hi1, hi2],
                                  x0=[0.5 * (lo1 + hi1), 0.5 * (lo2 + hi2)])
                ok = bool(self.solver.stats().get("success", False))
        except RuntimeError:
            return math.nan, math.nan, _pipeline.CODE_FAILED
        if not ok:
            return math.nan, math.nan, _pipeline.CODE_FAILED
        x = np.asarray(sol["x"], dtype=float).ravel()
        return float(x[0]), float(x[1]), exact.MET

    def one(self, coef: Any, params: Any, center: float, scale: float, theta_lo: float,
            theta_hi: float, theta: float, tau_d: float, k_d: float, branch: float,
            has_prev: bool, prev1: float, prev2: float, p_min: float, p_max: float,
            rate: float, hold: bool) -> tuple:
        P = _pipeline
        ok, th, oor, lo1, hi1, lo2, hi2, rl1, rh1, rl2, rh2 = P._enter(
            theta, tau_d, k_d, has_prev, prev1, prev2, theta_lo, theta_hi, p_min, p_max, rate)
        if not ok:
            return nonlinear._invalid(*self.tables, self.params, theta, theta_lo, theta_hi,
                                      has_prev, prev1, prev2, p_min, p_max, hold)
        p1, p2, code = self._solve(th, tau_d, k_d, lo1, hi1, lo2, hi2)
        e: tuple[float, ...] = (0.0,) * 6
        if code != P.CODE_FAILED:
            p1 = min(max(p1, lo1), hi1)
            p2 = min(max(p2, lo2), hi2)
            E, r = self.model.matrices(th, p1, p2)
            e = (float(E[0, 0]), float(E[0, 1]), float(E[1, 0]), float(E[1, 1]),
                 float(r[0]), float(r[1]))
            tau = e[0] * p1 + e[1] * p2 + e[4]
            k = e[2] * p1 + e[3] * p2 + e[5]
            met = (abs(tau - tau_d) <= MET_TOL * (1 + abs(tau_d))
                   and abs(k - k_d) <= MET_TOL * (1 + abs(k_d)))
            code = exact.MET if met else exact.SATURATED
        r = P._leave(e, p1, p2, code, True, th, oor, has_prev, prev1, prev2, p_min, hold, lo1,
                     hi1, lo2, hi2, rl1, rh1, rl2, rh2)
        if r[5] == P.FAILED:  # the fallback pressures: their torque from the model
            tau, k = nonlinear.evaluate(*self.tables, self.params, th, r[0], r[1])
            return r[0], r[1], tau, k, r[4], r[5], r[6], r[7], r[8]
        return r

    def batch(self, coef: Any, params: Any, center: float, scale: float, theta_lo: float,
              theta_hi: float, theta: np.ndarray, tau_d: np.ndarray, k_d: np.ndarray,
              branch: np.ndarray, has_prev: bool, prev1: np.ndarray, prev2: np.ndarray,
              p_min: float, p_max: float, rate: float, hold: bool, out_f: np.ndarray,
              out_i: np.ndarray) -> None:
        P = _pipeline
        for n in range(theta.shape[0]):
            r = self.one(coef, params, center, scale, theta_lo, theta_hi, theta[n], tau_d[n],
                         k_d[n], branch[n], has_prev, prev1[n], prev2[n], p_min, p_max, rate,
                         hold)
            P._store(out_f, out_i, n, r, tau_d[n], k_d[n])


def build(settings: AllocatorSettings, model: ModelLike) -> MethodImpl:
    """IPOPT through CasADi on the model's own functions."""
    check_pressure_box(settings, model)
    native = IpoptAllocator(model, settings, dict(settings.options))
    return MethodImpl(Kind.NATIVE, exact.pipeline_solve, native.params, native=native,
                      backend=native.solver)
