"""Feasibility: which torque–stiffness demands an REC actuator can meet, where, with what supply.

At an angle the pressure box maps onto a parallelogram in the (τ, K) plane
(:func:`feasible_region`) for a model linear in pressure, onto a curved set for a spline
model; envelopes, trajectory checks, supply sensitivity, fit uncertainty and large sweeps
build on it, for both families, batched over angles.
"""

from ._curved_region import (
    BoundarySamples,
    NonlinearRegion,
    boundary_samples,
    nonlinear_region,
    region_areas,
)
from ._region import CORNERS, FeasibleRegion, feasible_region, feasible_regions, linear_region
from ._studies import (
    Envelopes,
    SweepSummary,
    TrajectoryCheck,
    check_trajectory,
    envelope_levels,
    envelopes,
    floor_sensitivity,
    supply_sensitivity,
    sweep,
    sweep_summary,
    vertex_covariance,
)

__all__ = [
    "CORNERS",
    "BoundarySamples",
    "Envelopes",
    "FeasibleRegion",
    "NonlinearRegion",
    "SweepSummary",
    "TrajectoryCheck",
    "boundary_samples",
    "check_trajectory",
    "envelope_levels",
    "envelopes",
    "feasible_region",
    "feasible_regions",
    "floor_sensitivity",
    "linear_region",
    "nonlinear_region",
    "region_areas",
    "supply_sensitivity",
    "sweep",
    "sweep_summary",
    "vertex_covariance",
]
