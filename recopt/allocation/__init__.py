"""Allocation: chamber pressures for a desired torque and stiffness within the limits.

One module per method (``recopt/allocation/methods/``), one registry (:data:`METHODS`),
one pipeline (``_pipeline``) that judges every method the same way. ``exact``
(:mod:`recopt.allocation.exact`) is the readable closed form a controller engineer can port.
"""

from ._allocator import Allocator
from ._method import Kind, MethodImpl
from ._registry import METHODS, MethodInfo, methods_for
from ._settings import (
    DEFAULT_DEFLECTION,
    DEFAULT_WEIGHTS,
    WEIGHT_RATIO_MIN,
    AllocatorSettings,
    weights_for_deflection,
)
from ._shared import SINGLE_PRECISION_TOLERANCES, shared_constants
from ._types import Allocation, AllocationBatch, Bound, Status
from .observer import HysteresisObserver

__all__ = [
    "DEFAULT_DEFLECTION",
    "DEFAULT_WEIGHTS",
    "METHODS",
    "SINGLE_PRECISION_TOLERANCES",
    "WEIGHT_RATIO_MIN",
    "Allocation",
    "AllocationBatch",
    "Allocator",
    "AllocatorSettings",
    "Bound",
    "HysteresisObserver",
    "Kind",
    "MethodImpl",
    "MethodInfo",
    "Status",
    "methods_for",
    "shared_constants",
    "weights_for_deflection",
]
