"""Method ``nonlinear``: bounded Gauss–Newton with the exact box QP as its step, from the
best point of a start grid (:mod:`recopt.allocation.kernels.gauss_newton`), numba-compiled — the
default for models nonlinear in pressure (``SplineModel``).

Options: ``grid`` (start-grid points per axis, default
:data:`recopt.allocation.kernels.gauss_newton.GRID`), ``max_iter`` (iteration cap, default
:data:`~recopt.allocation.kernels.gauss_newton.MAX_ITER`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ...errors import ConfigurationError
from .._method import Kind, MethodImpl
from ..families import spline_params
from ..kernels import branch_and_bound, gauss_newton

if TYPE_CHECKING:
    from ...model import ModelLike
    from .._settings import AllocatorSettings

__all__ = ["OPTIONS", "build", "check_pressure_box"]

OPTIONS: tuple[str, ...] = ("grid", "max_iter")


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
    grid = _positive_int(options, "grid", gauss_newton.GRID, 2)
    max_iter = _positive_int(options, "max_iter", gauss_newton.MAX_ITER, 1)
    params = spline_params(settings, model, grid, max_iter)
    return MethodImpl(Kind.NUMBA, params, model_at=branch_and_bound.model_at,
                      solve_at=branch_and_bound.solve_at)
