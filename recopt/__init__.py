"""recopt: torque and stiffness allocation for pneumatic REC soft actuators.

Data flow: rig captures (:class:`TorqueMap`) → fitted model (:func:`fit`, :class:`RECModel`)
→ chamber pressures for a desired torque and stiffness. Units: rad, N·m, N·m/rad, s; bar.
"""

from . import units
from ._version import __version__
from .allocation import (
    DEFAULT_WEIGHTS,
    Allocation,
    AllocationBatch,
    Allocator,
    Bound,
    HysteresisObserver,
    Status,
    weights_for_deflection,
)
from .data import HysteresisEstimate, TorqueLookup, TorqueMap
from .errors import (
    ArgumentTypeError,
    BackendUnavailableError,
    CacheWarning,
    ConfigurationError,
    ExtrapolationWarning,
    FitWarning,
    InvalidDemandError,
    ModelError,
    ModelFileError,
    OutOfRangeError,
    RecoptError,
    RecoptWarning,
    TorqueMapError,
)
from .feasibility import (
    FeasibleRegion,
    check_trajectory,
    envelopes,
    feasible_region,
    feasible_regions,
)
from .model import ChamberFit, FitReport, RECModel, SplineModel, fit
from .plant import (
    JointMeasurement,
    Plant,
    RigMeasurement,
    RigProtocol,
    VirtualMusclePair,
    VirtualRig,
    VirtualSREC,
    as_plant,
    pam_rig_protocol,
    virtual_muscle_pair,
    virtual_srec,
)

__all__ = [
    "DEFAULT_WEIGHTS",
    "Allocation",
    "AllocationBatch",
    "Allocator",
    "ArgumentTypeError",
    "BackendUnavailableError",
    "Bound",
    "CacheWarning",
    "ChamberFit",
    "ConfigurationError",
    "ExtrapolationWarning",
    "FeasibleRegion",
    "FitReport",
    "FitWarning",
    "HysteresisEstimate",
    "HysteresisObserver",
    "InvalidDemandError",
    "JointMeasurement",
    "ModelError",
    "ModelFileError",
    "OutOfRangeError",
    "Plant",
    "RECModel",
    "RecoptError",
    "RecoptWarning",
    "RigMeasurement",
    "RigProtocol",
    "SplineModel",
    "Status",
    "TorqueLookup",
    "TorqueMap",
    "TorqueMapError",
    "VirtualMusclePair",
    "VirtualRig",
    "VirtualSREC",
    "__version__",
    "as_plant",
    "check_trajectory",
    "envelopes",
    "feasible_region",
    "feasible_regions",
    "fit",
    "pam_rig_protocol",
    "units",
    "virtual_muscle_pair",
    "virtual_srec",
    "weights_for_deflection",
]
