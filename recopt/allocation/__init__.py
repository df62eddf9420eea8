"""Allocation: chamber pressures for a desired torque and stiffness within the limits.

- ``kernels/``: the plain-float code numba compiles and the C export ports — the one
  pipeline (:mod:`~recopt.allocation.kernels.pipeline`) that judges every method the same
  way, the one table of codes (:mod:`~recopt.allocation.kernels.codes`), the closed-form
  box QP (:mod:`~recopt.allocation.kernels.box_qp`, the readable solution a controller
  engineer can port), the linear family's model
  (:mod:`~recopt.allocation.kernels.linear_model`), bounded Gauss–Newton for models
  nonlinear in pressure (:mod:`~recopt.allocation.kernels.gauss_newton`) and the seed's
  baselines (:mod:`~recopt.allocation.kernels.seed_baselines`).
- ``methods/``: one adapter per method, each building a :class:`MethodImpl` for the
  pipeline; :data:`METHODS` registers them with their capabilities (:class:`MethodInfo`).
- :mod:`~recopt.allocation.families`: the model families, their default methods and tables.
- :class:`Allocator` (``_allocator``) runs a method through the pipeline.
"""

from ._allocator import Allocator
from ._method import Kind, MethodImpl
from ._registry import METHODS, MethodInfo, methods_for, methods_where, qp_backends
from ._settings import (
    DEFAULT_DEFLECTION,
    DEFAULT_WEIGHTS,
    WEIGHT_RATIO_MIN,
    AllocatorSettings,
    weights_for_deflection,
)
from ._types import Allocation, AllocationBatch, Bound, Status
from .c_constants import SINGLE_PRECISION_SEARCH, SINGLE_PRECISION_TOLERANCES, shared_constants
from .families import FAMILIES, Family, family_of
from .observer import HysteresisObserver

__all__ = [
    "DEFAULT_DEFLECTION",
    "DEFAULT_WEIGHTS",
    "FAMILIES",
    "METHODS",
    "SINGLE_PRECISION_SEARCH",
    "SINGLE_PRECISION_TOLERANCES",
    "WEIGHT_RATIO_MIN",
    "Allocation",
    "AllocationBatch",
    "Allocator",
    "AllocatorSettings",
    "Bound",
    "Family",
    "HysteresisObserver",
    "Kind",
    "MethodImpl",
    "MethodInfo",
    "Status",
    "family_of",
    "methods_for",
    "methods_where",
    "qp_backends",
    "shared_constants",
    "weights_for_deflection",
]
