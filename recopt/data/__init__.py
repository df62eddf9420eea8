"""Torque maps: the measured data, CSV I/O and validation, sweep averaging, look-up tables."""

from ._lookup import TorqueLookup
from ._torque_map import REQUIRED_COLUMNS, SWEEPS, HysteresisEstimate, TorqueMap

__all__ = ["REQUIRED_COLUMNS", "SWEEPS", "HysteresisEstimate", "TorqueLookup", "TorqueMap"]
