"""recopt: torque and stiffness allocation for pneumatic REC soft actuators.

Data flow: rig captures (:class:`TorqueMap`) → fitted model (:func:`fit`, :class:`RECModel`)
→ chamber pressures for a desired torque and stiffness. Units: rad, N·m, N·m/rad, s; bar.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("recopt")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

from . import units
from .data import HysteresisEstimate, TorqueLookup, TorqueMap
from .errors import (
    BackendUnavailableError,
    ConfigurationError,
    ExtrapolationWarning,
    ModelError,
    ModelFileError,
    OutOfRangeError,
    RecoptError,
    RecoptWarning,
    TorqueMapError,
)
from .model import ChamberFit, FitReport, RECModel, fit
from .plant import (
    JointMeasurement,
    RigMeasurement,
    RigProtocol,
    VirtualRig,
    VirtualSREC,
    virtual_srec,
)

__all__ = [
    "BackendUnavailableError",
    "ChamberFit",
    "ConfigurationError",
    "ExtrapolationWarning",
    "FitReport",
    "HysteresisEstimate",
    "JointMeasurement",
    "ModelError",
    "ModelFileError",
    "OutOfRangeError",
    "RECModel",
    "RecoptError",
    "RecoptWarning",
    "RigMeasurement",
    "RigProtocol",
    "TorqueLookup",
    "TorqueMap",
    "TorqueMapError",
    "VirtualRig",
    "VirtualSREC",
    "__version__",
    "fit",
    "units",
    "virtual_srec",
]
