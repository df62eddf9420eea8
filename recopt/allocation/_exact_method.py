"""Method ``exact``: the closed-form box QP of :mod:`recopt.allocation.exact`."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import exact
from ._method import MethodImpl

OPTIONS: tuple[str, ...] = ()


def build(settings: Any, options: dict[str, Any], model: Any) -> MethodImpl:
    """The exact method: weights and priority travel as ``params``."""
    priority = {None: exact.PRIORITY_NONE, "torque": exact.PRIORITY_TORQUE,
                "stiffness": exact.PRIORITY_STIFFNESS}[settings.priority]
    params = np.array([settings.weights[0], settings.weights[1], float(priority)])
    return MethodImpl(exact.pipeline_solve, params, compiled_from=exact)
