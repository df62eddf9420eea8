"""Torque maps: the measured data, CSV I/O and validation, sweep averaging, look-up tables;
demand trajectories read from CSV by the same parser."""

from ._demands import DEMAND_COLUMNS, MAX_DEMANDS, DemandTrajectory, read_demands
from ._lookup_table import TorqueLookup
from ._torque_map import (
    MAX_CSV_BYTES,
    REQUIRED_COLUMNS,
    SWEEPS,
    HysteresisEstimate,
    TorqueMap,
)

__all__ = ["DEMAND_COLUMNS", "MAX_CSV_BYTES", "MAX_DEMANDS", "REQUIRED_COLUMNS", "SWEEPS",
           "DemandTrajectory", "HysteresisEstimate", "TorqueLookup", "TorqueMap",
           "read_demands"]
