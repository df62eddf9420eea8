"""What every allocation method provides to the pipeline: a :class:`MethodImpl`.

A method lives in ``recopt/allocation/methods/<name>.py`` and has ``OPTIONS`` (the option
names it accepts) and ``build(settings, model) -> MethodImpl``. It supplies what the
pipeline (:mod:`recopt.allocation.kernels.pipeline`) cannot know: either a box ``solve`` on
the linear family's model (the linear family's hooks wrap it), or both hooks itself, or —
``compiled`` only — a whole pipeline of its own.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Kind", "MethodImpl"]


class Kind(enum.Enum):
    """How the pipeline runs a method."""

    #: The pipeline and the method's functions (plain-float kernels, see
    #: ``recopt.allocation.kernels``) are compiled together by numba.
    NUMBA = "numba"
    #: The pipeline runs as Python around the method's functions (solver backends,
    #: baselines).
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
    params : ndarray
        The method's float parameters, passed to its functions on every call.
    solve : callable, optional
        For a method of the linear family: ``solve(params, theta, e11, e12, e21, e22, r1,
        r2, tau_d, k_d, lo1, hi1, lo2, hi2) -> (p1, p2, code)``, its answer to one box
        problem (codes of :class:`~recopt.allocation.kernels.codes.Code`). For
        ``Kind.NUMBA`` a kernel function (its module's compiled version is used).
    model_at, solve_at : callable, optional
        For a method that solves the model itself: the pipeline's two hooks (see
        :mod:`recopt.allocation.kernels.pipeline`), instead of ``solve``.
    clip_output : bool
        Whether the pipeline clips the pressures into the box (all but ``inverse``).
    backend : object, optional
        The solver object behind it (an OSQP problem, a cvxpy problem, the C library ...).
    native : object, optional
        For ``Kind.NATIVE``: an object whose ``one`` and ``batch`` have the pipeline's
        signatures and results.
    """

    kind: Kind
    params: np.ndarray
    solve: Callable[..., tuple[float, float, int]] | None = None
    model_at: Callable[..., tuple[float, float]] | None = None
    solve_at: Callable[..., tuple] | None = None
    clip_output: bool = True
    backend: Any = None
    native: Any = None

    def __post_init__(self) -> None:
        if (self.kind is Kind.NATIVE) != (self.native is not None):
            raise ValueError("a NATIVE method has a native implementation, and only it")
        hooks = self.model_at is not None and self.solve_at is not None
        if self.kind is not Kind.NATIVE and (self.solve is not None) == hooks:
            raise ValueError("a method supplies either a box solve or both hooks")
