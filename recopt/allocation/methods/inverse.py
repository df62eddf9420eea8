"""Methods ``inverse`` and ``inverse_clip``: the seed's closed-form inversion (Eq. 13).

``inverse`` returns p = E⁻¹([τ_d, K_d] − r) as it is — outside the box when the demand is
unreachable, so users see the violation (``Allocation.violation``). ``inverse_clip`` clips
it into the box: the naive fix, which meets neither demand when one bound is active.
Where E is singular the least-norm solution of E·p = d is used (status SINGULAR).
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

import numpy as np

from .._method import Kind, MethodImpl

if TYPE_CHECKING:
    from ...model import ModelLike
    from .._settings import AllocatorSettings
from ..exact import RANK_TOL

OPTIONS: tuple[str, ...] = ()
#: E counts as singular by the same test as in the exact method.
SINGULAR_TOL = RANK_TOL


def pipeline_solve(params, theta: float, e11: float, e12: float, e21: float, e22: float,
                   r1: float, r2: float, tau_d: float, k_d: float, lo1: float, hi1: float,
                   lo2: float, hi2: float) -> tuple[float, float, int]:
    """p = E⁻¹ d with d = [τ_d, K_d] − r; code 0 inside the box, 1 outside, 2 singular."""
    d1 = tau_d - r1
    d2 = k_d - r2
    det = e11 * e22 - e12 * e21
    if abs(det) <= SINGULAR_TOL * (abs(e11 * e22) + abs(e12 * e21)):
        # rank ≤ 1: least-norm solution of the better-conditioned row, a·p = da
        n1 = e11 * e11 + e12 * e12
        n2 = e21 * e21 + e22 * e22
        if n1 >= n2 and n1 > 0.0:
            return e11 * d1 / n1, e12 * d1 / n1, 2
        if n2 > 0.0:
            return e21 * d2 / n2, e22 * d2 / n2, 2
        return 0.0, 0.0, 2
    p1 = (e22 * d1 - e12 * d2) / det
    p2 = (e11 * d2 - e21 * d1) / det
    inside = lo1 <= p1 <= hi1 and lo2 <= p2 <= hi2
    return p1, p2, 0 if inside else 1


def build(settings: AllocatorSettings, model: ModelLike) -> MethodImpl:
    return MethodImpl(Kind.NUMBA, pipeline_solve, np.zeros(1), module=sys.modules[__name__],
                      clip_output=settings.method == "inverse_clip")


