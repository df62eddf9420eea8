"""Plants: the virtual sREC (the embedded ground truth), the virtual pneumatic-muscle pair
and the virtual test rig."""

from ._hysteresis import MaxwellSlip, SlipState
from ._pam import VirtualMusclePair, pam_rig_protocol, virtual_muscle_pair
from ._rig import JointMeasurement, ReversalMeasurement, RigMeasurement, RigProtocol, VirtualRig
from ._srec import Plant, VirtualSREC, virtual_srec

__all__ = [
    "JointMeasurement",
    "MaxwellSlip",
    "Plant",
    "ReversalMeasurement",
    "RigMeasurement",
    "RigProtocol",
    "SlipState",
    "VirtualMusclePair",
    "VirtualRig",
    "VirtualSREC",
    "pam_rig_protocol",
    "virtual_muscle_pair",
    "virtual_srec",
]
