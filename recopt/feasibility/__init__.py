"""Feasibility: which torque–stiffness demands an REC actuator can meet, where, with what supply.

At an angle the pressure box maps onto a parallelogram in the (τ, K) plane
(:func:`feasible_region`); envelopes, trajectory checks, supply sensitivity, fit
uncertainty and large sweeps build on it.
"""

from ._curved_region import NonlinearRegion, nonlinear_region
from ._region import CORNERS, FeasibleRegion, feasible_region, feasible_regions, linear_region
from ._studies import (
    Envelopes,
    TrajectoryCheck,
    check_trajectory,
    envelope_levels,
    envelopes,
    floor_sensitivity,
    supply_sensitivity,
    sweep,
    vertex_covariance,
)

__all__ = [
    "CORNERS",
    "Envelopes",
    "FeasibleRegion",
    "NonlinearRegion",
    "TrajectoryCheck",
    "check_trajectory",
    "envelope_levels",
    "envelopes",
    "feasible_region",
    "feasible_regions",
    "floor_sensitivity",
    "linear_region",
    "nonlinear_region",
    "supply_sensitivity",
    "sweep",
    "vertex_covariance",
]
