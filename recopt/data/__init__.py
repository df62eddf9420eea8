"""Torque maps: the measured data, CSV I/O and validation, sweep averaging, look-up tables."""

from ._lookup_table import TorqueLookup
from ._torque_map import (
    MAX_CSV_BYTES,
    REQUIRED_COLUMNS,
    SWEEPS,
    HysteresisEstimate,
    TorqueMap,
)

__all__ = ["MAX_CSV_BYTES", "REQUIRED_COLUMNS", "SWEEPS", "HysteresisEstimate", "TorqueLookup",
           "TorqueMap"]
