"""Method ``lookup``: torque-only control by inverting the measured maps (seed Eq. 3).

The chamber that drives toward the demanded torque gets the pressure the measured map
needs for it; the other one sits at the floor p_min, and the torque that floor adds over
the vented state the maps were measured in (read off that chamber's own map) is added to
the demand. The stiffness demand is ignored: this is the torque-only controller the seed
starts from. Option ``torque_map`` (a
:class:`~recopt.TorqueMap`) or ``lookup`` (a :class:`~recopt.TorqueLookup`) is required.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ...data import TorqueLookup, TorqueMap
from ...errors import ConfigurationError, RecoptError
from .._method import Kind, MethodImpl
from ..kernels.codes import CODE_FAILED, CODE_MET, CODE_SATURATED

if TYPE_CHECKING:
    from ...model import ModelLike
    from .._settings import AllocatorSettings

OPTIONS: tuple[str, ...] = ("torque_map", "lookup")


class LookupBackend:
    """Scalar wrapper of :meth:`TorqueLookup.pressures_for_torque`."""

    def __init__(self, lookup: TorqueLookup, p_min: float) -> None:
        self.lookup = lookup
        self.p_min = p_min
        self.p_top = min(float(lookup.grid(c)[1][-1]) for c in (1, 2))

    def solve(self, params: Any, theta: float, e11: float, e12: float, e21: float,
              e22: float, r1: float, r2: float, tau_d: float, k_d: float, lo1: float,
              hi1: float, lo2: float, hi2: float) -> tuple[float, float, int]:
        """The pipeline's solve; code FAILED where the look-up table cannot answer (an
        angle outside the measured maps, ...): the real-time path never raises."""
        try:
            return self._solve(theta, tau_d, lo1, hi1, lo2, hi2)
        except (RecoptError, ValueError, IndexError):
            return math.nan, math.nan, CODE_FAILED

    def _solve(self, theta: float, tau_d: float, lo1: float, hi1: float, lo2: float,
               hi2: float) -> tuple[float, float, int]:
        lut = self.lookup
        a1, a2 = lut.pressures_for_torque(theta, tau_d, vent_pressure=self.p_min)
        # the idle chamber sits at the floor, not vented: compensate its torque by its map
        idle = 1 if float(a2) > float(a1) or float(a1) == self.p_min else 2
        floor = float(lut.chamber_torque(idle, theta, self.p_min)
                      - lut.chamber_torque(idle, theta, 0.0))
        demand = tau_d + floor if idle == 1 else tau_d - floor
        b1, b2 = lut.pressures_for_torque(theta, demand, vent_pressure=self.p_min)
        p1, p2 = float(b1), float(b2)
        saturated = max(p1, p2) >= self.p_top or not (lo1 <= p1 <= hi1 and lo2 <= p2 <= hi2)
        return p1, p2, CODE_SATURATED if saturated else CODE_MET


def build(settings: AllocatorSettings, model: ModelLike) -> MethodImpl:
    """The measured maps' torque-only inversion (option torque_map or lookup)."""
    options = settings.options
    lut = options.get("lookup")
    if lut is None:
        tm = options.get("torque_map")
        if not isinstance(tm, TorqueMap):
            raise ConfigurationError("method 'lookup' needs options={'torque_map': TorqueMap} "
                                     "or {'lookup': TorqueLookup}")
        lut = TorqueLookup(tm)
    elif not isinstance(lut, TorqueLookup):
        raise ConfigurationError(f"option 'lookup' must be a TorqueLookup, got "
                                 f"{type(lut).__name__}")
    backend = LookupBackend(lut, settings.p_min)
    return MethodImpl(Kind.PYTHON, np.zeros(1), solve=backend.solve, backend=backend)
