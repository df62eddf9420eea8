"""Allocation: chamber pressures for a desired torque and stiffness within the limits.

One module per method, one registry (:data:`METHODS`), one pipeline that judges every
method the same way. ``exact`` (:mod:`recopt.allocation.exact`) is the readable closed
form a controller engineer can port.
"""

from ._allocator import (
    DEFAULT_DEFLECTION,
    DEFAULT_WEIGHTS,
    WEIGHT_RATIO_MIN,
    Allocator,
    AllocatorSettings,
    weights_for_deflection,
)
from ._registry import METHODS, MethodInfo
from ._types import Allocation, AllocationBatch, Bound, Status

__all__ = [
    "DEFAULT_DEFLECTION",
    "DEFAULT_WEIGHTS",
    "METHODS",
    "WEIGHT_RATIO_MIN",
    "Allocation",
    "AllocationBatch",
    "Allocator",
    "AllocatorSettings",
    "Bound",
    "MethodInfo",
    "Status",
    "weights_for_deflection",
]
