"""Plants: the virtual sREC (the embedded ground truth), the virtual pneumatic-muscle pair
and the virtual test rig."""

from ._pam import VirtualMusclePair, pam_rig_protocol, virtual_muscle_pair
from ._rig import JointMeasurement, RigMeasurement, RigProtocol, VirtualRig
from ._srec import Plant, VirtualSREC, virtual_srec

__all__ = [
    "JointMeasurement",
    "Plant",
    "RigMeasurement",
    "RigProtocol",
    "VirtualMusclePair",
    "VirtualRig",
    "VirtualSREC",
    "pam_rig_protocol",
    "virtual_muscle_pair",
    "virtual_srec",
]
