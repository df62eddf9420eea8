"""The seed's own control laws as solves of the linear family (baselines to compare with):
the closed-form inversion of Eq. 13 and the delta-pressure principle of Eq. 2.

Plain floats, as every kernel: numba compiles this source for the pipeline. Each solve has
the signature of :func:`recopt.allocation.kernels.box_qp.pipeline_solve`.
"""

from __future__ import annotations

from .box_qp import RANK_TOL
from .codes import CODE_MET, CODE_NOT_UNIQUE, CODE_SATURATED

__all__ = ["SINGULAR_TOL", "delta_pressure_solve", "inverse_solve"]

#: E counts as singular by the same test as in the exact method.
SINGULAR_TOL = RANK_TOL


def inverse_solve(params, theta: float, e11: float, e12: float, e21: float, e22: float,
                  r1: float, r2: float, tau_d: float, k_d: float, lo1: float, hi1: float,
                  lo2: float, hi2: float) -> tuple[float, float, int]:
    """p = E⁻¹ d with d = [τ_d, K_d] − r (seed Eq. 13); met inside the box, saturated
    outside, not unique where E is singular (then the least-norm solution of the better
    conditioned row, a·p = d)."""
    d1 = tau_d - r1
    d2 = k_d - r2
    det = e11 * e22 - e12 * e21
    if abs(det) <= SINGULAR_TOL * (abs(e11 * e22) + abs(e12 * e21)):
        n1 = e11 * e11 + e12 * e12
        n2 = e21 * e21 + e22 * e22
        if n1 >= n2 and n1 > 0.0:
            return e11 * d1 / n1, e12 * d1 / n1, CODE_NOT_UNIQUE
        if n2 > 0.0:
            return e21 * d2 / n2, e22 * d2 / n2, CODE_NOT_UNIQUE
        return 0.0, 0.0, CODE_NOT_UNIQUE
    p1 = (e22 * d1 - e12 * d2) / det
    p2 = (e11 * d2 - e21 * d1) / det
    inside = lo1 <= p1 <= hi1 and lo2 <= p2 <= hi2
    return p1, p2, CODE_MET if inside else CODE_SATURATED


def delta_pressure_solve(params, theta: float, e11: float, e12: float, e21: float,
                         e22: float, r1: float, r2: float, tau_d: float, k_d: float,
                         lo1: float, hi1: float, lo2: float,
                         hi2: float) -> tuple[float, float, int]:
    """p₁,₂ = p₀ ± Δp, Δp = −τ_d / g (seed Eq. 2); ``params = (p₀ or NaN, g, r_K(θ_ref),
    (E₂₁ + E₂₂)(θ_ref))`` (NaN p₀: from the stiffness demand at the reference angle);
    saturated where the pipeline will clip."""
    p0 = params[0]
    if p0 != p0:
        p0 = (k_d - params[2]) / params[3]
    dp = -tau_d / params[1]
    p1 = p0 + dp
    p2 = p0 - dp
    inside = lo1 <= p1 <= hi1 and lo2 <= p2 <= hi2
    return p1, p2, CODE_MET if inside else CODE_SATURATED
