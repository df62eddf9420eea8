"""What every allocation method provides to the pipeline."""

from __future__ import annotations

import types
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["MethodImpl"]


@dataclass(frozen=True)
class MethodImpl:
    """A built method, ready for the pipeline.

    Attributes
    ----------
    solve : callable
        ``solve(params, theta, e11, e12, e21, e22, r1, r2, tau_d, k_d, lo1, hi1, lo2, hi2)
        -> (p1, p2, code)`` in plain Python.
    params : ndarray
        The float parameters passed to ``solve``.
    compiled_from : module, optional
        If set, the pipeline is compiled with numba from ``compiled_from.<solve_name>`` (the
        same source as ``solve``); otherwise ``solve`` runs as Python.
    solve_name : str
        Name of the solve function in ``compiled_from``.
    clip_output : bool
        Whether the pipeline clips the pressures into the box (all but ``inverse``).
    backend : object, optional
        The solver object behind ``solve`` (an OSQP problem, a cvxpy problem, ...).
    native : object, optional
        For ``compiled``: an object whose ``one`` and ``batch`` replace the whole pipeline
        (it runs in C), with the pipeline's signatures and results.
    """

    solve: Callable
    params: np.ndarray
    compiled_from: types.ModuleType | None = None
    solve_name: str = "pipeline_solve"
    clip_output: bool = True
    backend: Any = None
    native: Any = None
