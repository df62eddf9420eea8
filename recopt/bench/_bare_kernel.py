"""The bare kernel the exact batch is measured against: Horner on the E/r tables and the
weighted closed form, compiled as the pipeline compiles them, without the pipeline's
checks. It calls the allocation's own public kernels (:mod:`recopt.allocation.kernels`)."""

from __future__ import annotations

from typing import Any

from ..allocation.kernels.box_qp import solve_weighted
from ..allocation.kernels.linear_model import horner6

__all__ = ["bare_kernel"]


def _bare_loop(coef, center, scale, wt, wk, p_min, p_max, theta, tau_d, k_d, p1, p2):
    """The bare kernel: Horner on the E/r tables and the weighted closed form, writing
    p₁ and p₂ only — no checks, statuses, bounds or achieved values."""
    for n in range(theta.shape[0]):
        e = horner6(coef, (theta[n] - center) / scale)
        q1, q2, _ = solve_weighted(e[0], e[1], e[2], e[3], tau_d[n] - e[4], k_d[n] - e[5],
                                   wt, wk, p_min, p_max, p_min, p_max)
        p1[n] = q1
        p2[n] = q2


def bare_kernel() -> Any:
    """:func:`_bare_loop` compiled with the pipeline's compiler settings, calling the very
    Horner and closed-form functions the pipeline compiles."""
    from ..allocation._jit import compile_function, compiled, rebind

    # the same names as in _bare_loop's module, bound to their compiled versions
    namespace = {"__name__": __name__,  # (numba's cache rebuilds a function's module by it)
                 "horner6": compiled(horner6), "solve_weighted": compiled(solve_weighted)}
    return compile_function(rebind(_bare_loop, namespace))
