"""What every allocation method provides to the pipeline: a :class:`MethodImpl`.

A method lives in ``recopt/allocation/methods/<name>.py`` and has ``OPTIONS`` (the option
names it accepts) and ``build(settings, model) -> MethodImpl``.
"""

from __future__ import annotations

import enum
import types
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Kind", "MethodImpl"]


class Kind(enum.Enum):
    """How the pipeline runs a method."""

    #: The pipeline and the method's solve are compiled together by numba from
    #: ``module.<solve_name>`` (plain-float source, no Python objects).
    NUMBA = "numba"
    #: The pipeline runs as Python around ``solve`` (solver backends, baselines).
    PYTHON = "python"
    #: ``native.one`` / ``native.batch`` replace the whole pipeline (the C library).
    NATIVE = "native"


@dataclass(frozen=True)
class MethodImpl:
    """A built method, ready for the pipeline.

    Attributes
    ----------
    kind : Kind
        How the pipeline runs it (see :class:`Kind`).
    solve : callable
        ``solve(params, theta, e11, e12, e21, e22, r1, r2, tau_d, k_d, lo1, hi1, lo2, hi2)
        -> (p1, p2, code)`` in plain Python: the method's raw answer for one problem, with
        the result codes of :mod:`recopt.allocation.exact` (plus 3, failed).
    params : ndarray
        The float parameters passed to ``solve``.
    module : module, optional
        For ``Kind.NUMBA``: the module whose ``solve_name`` is compiled (the same source
        as ``solve``).
    solve_name : str
        Name of the solve function in ``module``.
    clip_output : bool
        Whether the pipeline clips the pressures into the box (all but ``inverse``).
    backend : object, optional
        The solver object behind ``solve`` (an OSQP problem, a cvxpy problem, ...).
    native : object, optional
        For ``Kind.NATIVE``: an object whose ``one`` and ``batch`` have the pipeline's
        signatures and results.
    """

    kind: Kind
    solve: Callable[..., tuple[float, float, int]]
    params: np.ndarray
    module: types.ModuleType | None = None
    solve_name: str = "pipeline_solve"
    clip_output: bool = True
    backend: Any = None
    native: Any = None

    def __post_init__(self) -> None:
        if (self.kind is Kind.NUMBA) != (self.module is not None):
            raise ValueError("a NUMBA method names its module, and only it")
        if (self.kind is Kind.NATIVE) != (self.native is not None):
            raise ValueError("a NATIVE method has a native implementation, and only it")
