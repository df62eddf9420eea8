"""numba compilation of the allocation pipeline: the same plain-float source, compiled.

A plain-Python function calls its helpers through its module's globals; numba needs those
helpers compiled too. ``compiled_namespace`` copies a module's functions into a fresh
globals dict in which each one is a numba dispatcher, and ``rebind`` gives any function
(including the closures the kernel factories return) that namespace. Nothing here changes
what the code computes; it only changes who runs it.
"""

from __future__ import annotations

import types
from collections.abc import Callable
from functools import cache
from typing import Any

__all__ = ["compile_pipeline"]


def _njit(func: Callable) -> Callable:
    """numba.njit with the numpy error model: a division by zero gives inf/NaN (which the
    pipeline then catches) instead of raising, so the compiled hot path cannot raise."""
    import numba

    return numba.njit(func, error_model="numpy")


def rebind(func: Callable, namespace: dict[str, Any]) -> Callable:
    """A copy of ``func`` that looks up its globals in ``namespace``."""
    return types.FunctionType(func.__code__, namespace, func.__name__, func.__defaults__,
                              func.__closure__)


@cache
def compiled_namespace(module: types.ModuleType) -> dict[str, Any]:
    """The module's globals with each of its own functions replaced by a numba dispatcher,
    and each function it imported from another recopt module by that module's compiled
    version (so ``from .exact import solve`` calls the compiled ``exact.solve``)."""
    import sys

    namespace = dict(vars(module))
    for name, obj in vars(module).items():
        if not isinstance(obj, types.FunctionType):
            continue
        if obj.__module__ == module.__name__:
            namespace[name] = _njit(rebind(obj, namespace))
        elif obj.__module__.startswith("recopt.") and obj.__module__ in sys.modules:
            namespace[name] = compiled_namespace(sys.modules[obj.__module__])[obj.__name__]
    return namespace


@cache
def compile_pipeline(solve_module: types.ModuleType, solve_name: str,
                     clip_output: bool, branches: bool = False) -> tuple[Callable, Callable]:
    """Compiled ``allocate_one`` and ``allocate_batch`` around ``solve_module.solve_name``.

    Cached per process: every allocator of a method shares one compiled pipeline (model
    coefficients and settings are arguments, not constants).
    """
    from . import _pipeline

    solve = compiled_namespace(solve_module)[solve_name]
    kernel = compiled_namespace(_pipeline)
    one = _njit(rebind(_pipeline.make_allocate_one(solve, clip_output, branches), kernel))
    batch = _njit(rebind(_pipeline.make_allocate_batch(solve, clip_output, branches), kernel))
    return one, batch
