"""Method ``exact``: the closed-form box QP of :mod:`recopt.allocation.kernels.box_qp`."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .._method import Kind, MethodImpl
from ..kernels import box_qp
from ..kernels.codes import Priority

if TYPE_CHECKING:
    from ...model import ModelLike
    from .._settings import AllocatorSettings

OPTIONS: tuple[str, ...] = ()


def build(settings: AllocatorSettings, model: ModelLike) -> MethodImpl:
    """The exact method: weights and priority travel as ``params``."""
    priority = Priority.of(settings.priority)
    params = np.array([settings.weights[0], settings.weights[1], float(priority)])
    solve = (box_qp.pipeline_solve_weighted if priority is Priority.NONE
             else box_qp.pipeline_solve)
    return MethodImpl(Kind.NUMBA, params, solve=solve)
