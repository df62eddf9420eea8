"""Plants: the virtual sREC (the embedded ground truth) and the virtual test rig."""

from ._rig import JointMeasurement, RigMeasurement, RigProtocol, VirtualRig
from ._srec import Plant, VirtualSREC, virtual_srec

__all__ = [
    "JointMeasurement",
    "Plant",
    "RigMeasurement",
    "RigProtocol",
    "VirtualRig",
    "VirtualSREC",
    "virtual_srec",
]
