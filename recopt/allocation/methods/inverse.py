"""Methods ``inverse`` and ``inverse_clip``: the seed's closed-form inversion (Eq. 13).

``inverse`` returns p = E⁻¹([τ_d, K_d] − r) as it is — outside the box when the demand is
unreachable, so users see the violation (``Allocation.violation``). ``inverse_clip`` clips
it into the box: the naive fix, which meets neither demand when one bound is active.
Where E is singular the least-norm solution of E·p = d is used (status SINGULAR).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .._method import Kind, MethodImpl
from ..kernels.seed_baselines import inverse_solve

if TYPE_CHECKING:
    from ...model import ModelLike
    from .._settings import AllocatorSettings

OPTIONS: tuple[str, ...] = ()


def build(settings: AllocatorSettings, model: ModelLike) -> MethodImpl:
    """Eq. 13 (:func:`~recopt.allocation.kernels.seed_baselines.inverse_solve`), clipped
    into the box for ``inverse_clip`` only."""
    return MethodImpl(Kind.NUMBA, np.zeros(1), solve=inverse_solve,
                      clip_output=settings.method == "inverse_clip")
