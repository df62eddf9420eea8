"""Method ``nonlinear``: bounded Gauss–Newton with the exact box QP as its step, from the
best point of a start grid (:mod:`recopt.allocation.nonlinear`), numba-compiled — the
default for models nonlinear in pressure (``SplineModel``).

Options: ``grid`` (start-grid points per axis, default
:data:`recopt.allocation.nonlinear.GRID`), ``max_iter`` (iteration cap, default
:data:`~recopt.allocation.nonlinear.MAX_ITER`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ...errors import ConfigurationError
from .. import exact, nonlinear
from .._method import Kind, MethodImpl

if TYPE_CHECKING:
    from ...model import ModelLike
    from .._settings import AllocatorSettings

OPTIONS: tuple[str, ...] = ("grid", "max_iter")


class NonlinearAllocator:
    """The compiled nonlinear pipeline with the model's tables, in the pipeline's call
    signatures (the linear tables and parameters the Allocator passes are not used)."""

    def __init__(self, model: Any, params: np.ndarray) -> None:
        from .._jit import compiled_namespace

        ns = compiled_namespace(nonlinear)
        self._one = ns["allocate_one"]
        self._batch = ns["allocate_batch"]
        self.tables = nonlinear_tables(model, params)
        self.params = np.ascontiguousarray(params, dtype=float)

    def one(self, coef: Any, params: Any, center: float, scale: float, theta_lo: float,
            theta_hi: float, theta: float, tau_d: float, k_d: float, branch: float,
            has_prev: bool, prev1: float, prev2: float, p_min: float, p_max: float,
            rate: float, hold: bool) -> tuple:
        return self._one(*self.tables, self.params, theta_lo, theta_hi, theta, tau_d, k_d,
                         has_prev, prev1, prev2, p_min, p_max, rate, hold)

    def batch(self, coef: Any, params: Any, center: float, scale: float, theta_lo: float,
              theta_hi: float, theta: np.ndarray, tau_d: np.ndarray, k_d: np.ndarray,
              branch: np.ndarray, has_prev: bool, prev1: np.ndarray, prev2: np.ndarray,
              p_min: float, p_max: float, rate: float, hold: bool, out_f: np.ndarray,
              out_i: np.ndarray) -> None:
        self._batch(*self.tables, self.params, theta_lo, theta_hi, theta, tau_d, k_d,
                    has_prev, prev1, prev2, p_min, p_max, rate, hold, out_f, out_i)


def nonlinear_tables(model: Any,
                     params: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(cells, tt, tp, fixed): what the kernels of :mod:`recopt.allocation.nonlinear` read
    of a spline model — its polynomial cells (:func:`~recopt.allocation.nonlinear.cells`),
    its two knot vectors and the cells at the fixed pressures of the box and grid in
    ``params`` (:func:`~recopt.allocation.nonlinear.fixed`)."""
    tt = np.ascontiguousarray(model.knots_theta, dtype=float)
    tp = np.ascontiguousarray(model.knots_pressure, dtype=float)
    cl = nonlinear.cells(np.asarray(model.coefficients, dtype=float), tt, tp)
    fx = nonlinear.fixed(cl, tt, tp, float(params[6]), float(params[7]), int(params[4]))
    return cl, tt, tp, fx


def nonlinear_params(settings: Any, model: Any, grid: int = nonlinear.GRID,
                     max_iter: int = nonlinear.MAX_ITER) -> np.ndarray:
    """The kernels' ``params`` (:func:`recopt.allocation.nonlinear.solve`): w_τ, w_K,
    priority code, passive counted once (1) or not (0), grid points, iteration cap, the
    box p_min, p_max (bar)."""
    priority = {None: exact.PRIORITY_NONE, "torque": exact.PRIORITY_TORQUE,
                "stiffness": exact.PRIORITY_STIFFNESS}[settings.priority]
    return np.array([settings.weights[0], settings.weights[1], float(priority),
                     1.0 if model.passive == "once" else 0.0, float(grid), float(max_iter),
                     float(settings.p_min), float(settings.p_max)])


def _positive_int(options: Any, name: str, default: int, low: int) -> int:
    value = options.get(name, default)
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ConfigurationError(f"option {name!r} must be an integer of at least {low}, got "
                                 f"{value!r}")
    return int(value)


def check_pressure_box(settings: AllocatorSettings, model: Any) -> None:
    """A spline model is only known on its fitted pressure range: the box must lie in it."""
    lo, hi = model.pressure_range
    if settings.p_min < lo - 1e-9 or settings.p_max > hi + 1e-9:
        raise ConfigurationError(
            f"the pressure box {settings.p_min:g}..{settings.p_max:g} bar leaves the spline "
            f"model's fitted range {lo:g}..{hi:g} bar; measure up to the supply pressure or "
            "lower p_max")


def build(settings: AllocatorSettings, model: ModelLike) -> MethodImpl:
    """The nonlinear method for a spline model."""
    check_pressure_box(settings, model)
    options = settings.options
    grid = _positive_int(options, "grid", nonlinear.GRID, 2)
    max_iter = _positive_int(options, "max_iter", nonlinear.MAX_ITER, 1)
    params = nonlinear_params(settings, model, grid, max_iter)
    native = NonlinearAllocator(model, params)
    return MethodImpl(Kind.NATIVE, exact.pipeline_solve, params, native=native)
