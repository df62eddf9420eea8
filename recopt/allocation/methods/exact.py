"""Method ``exact``: the closed-form box QP of :mod:`recopt.allocation.exact`."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .. import exact
from .._method import Kind, MethodImpl

if TYPE_CHECKING:
    from ...model import ModelLike
    from .._settings import AllocatorSettings

OPTIONS: tuple[str, ...] = ()


def build(settings: AllocatorSettings, model: ModelLike) -> MethodImpl:
    """The exact method: weights and priority travel as ``params``."""
    priority = {None: exact.PRIORITY_NONE, "torque": exact.PRIORITY_TORQUE,
                "stiffness": exact.PRIORITY_STIFFNESS}[settings.priority]
    params = np.array([settings.weights[0], settings.weights[1], float(priority)])
    if priority == exact.PRIORITY_NONE:
        return MethodImpl(Kind.NUMBA, exact.pipeline_solve_weighted, params, module=exact,
                          solve_name="pipeline_solve_weighted")
    return MethodImpl(Kind.NUMBA, exact.pipeline_solve, params, module=exact)
