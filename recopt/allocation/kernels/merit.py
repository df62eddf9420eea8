"""The nonlinear allocation's objective and how two values of it compare: weighted, one
number; with a priority, the prioritised error's term first (a lexicographic pair). Both
the local descent (:mod:`.gauss_newton`) and the global search (:mod:`.branch_and_bound`)
compare with these. Plain floats (numba-compiled; ported to C).
"""

from __future__ import annotations

from .codes import PRIORITY_STIFFNESS, PRIORITY_TORQUE

__all__ = ["MERIT_FLOOR", "MERIT_TOL", "better", "limits", "merit", "merit_of"]

#: Two merits whose primaries differ by at most this, relative, are equal in the primary
#: (then the secondary decides); the floor keeps the tolerance positive at zero.
MERIT_TOL = 1e-12
MERIT_FLOOR = 1e-300


def merit(params, tau: float, k: float, tau_d: float, k_d: float) -> tuple[float, float]:
    """(primary, secondary) objective: weighted → (w_τ e_τ² + w_K e_K², 0); with a priority
    the prioritised term first."""
    return merit_of(params, tau - tau_d, k - k_d)


def merit_of(params, et: float, ek: float) -> tuple[float, float]:
    """:func:`merit` of the errors e_τ = τ − τ_d and e_K = K − K_d."""
    ft = params[0] * et * et
    fk = params[1] * ek * ek
    if params[2] == PRIORITY_TORQUE:
        return ft, fk
    if params[2] == PRIORITY_STIFFNESS:
        return fk, ft
    return ft + fk, 0.0


def limits(b0: float) -> tuple[float, float]:
    """The primaries below which a merit is lower than one of primary b0, and at or below
    which the secondary decides: b0 ∓ its tolerance (NaN, inf for b0 = inf)."""
    tol = MERIT_TOL * (abs(b0) + MERIT_FLOOR)
    return b0 - tol, b0 + tol


def better(a0: float, a1: float, b0: float, b1: float) -> bool:
    """Whether merit (a0, a1) is lower than (b0, b1): the primary decides unless the two
    are equal to rounding, then the secondary."""
    below, upto = limits(b0)
    return a0 < below or (a0 <= upto and a1 < b1)


