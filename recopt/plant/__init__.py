"""Plants: what recopt needs of an actuator (:class:`Plant`, :class:`RigPlant`), the virtual
sREC (the embedded ground truth), the virtual pneumatic-muscle pair, the actuator corpus
(muscle pairs from published models and a measured force map, a cam transmission, a
stiffening REC), the virtual test rig, and :func:`as_plant`, which makes your own fitted
model or torque function a plant for the simulator."""

from ._actuator_corpus import CorpusMember, actuator_corpus, corpus_member
from ._adapter import FunctionPlant, ModelPlant, as_plant
from ._hysteresis import MaxwellSlip, SlipState
from ._muscle_models import (
    FESTO_DMSP20_FORCE_TABLE,
    AntagonisticMusclePair,
    CamTransmission,
    ChouHannafordMuscle,
    Muscle,
    TabulatedMuscle,
    TonduLopezMuscle,
    festo_dmsp20_muscle,
)
from ._pam import VirtualMusclePair, pam_rig_protocol, virtual_muscle_pair
from ._plant_draws import draw_plant, plant_uncertainty
from ._protocol import Plant, RigPlant, require_plant
from ._rig import JointMeasurement, ReversalMeasurement, RigMeasurement, RigProtocol, VirtualRig
from ._srec import UNCALIBRATED_SREC, VirtualSREC, uncalibrated_srec, virtual_srec
from ._stiffening_rec import StiffeningREC, stiffening_rec

__all__ = [
    "FESTO_DMSP20_FORCE_TABLE",
    "UNCALIBRATED_SREC",
    "AntagonisticMusclePair",
    "CamTransmission",
    "ChouHannafordMuscle",
    "CorpusMember",
    "FunctionPlant",
    "JointMeasurement",
    "MaxwellSlip",
    "ModelPlant",
    "Muscle",
    "Plant",
    "ReversalMeasurement",
    "RigMeasurement",
    "RigPlant",
    "RigProtocol",
    "SlipState",
    "StiffeningREC",
    "TabulatedMuscle",
    "TonduLopezMuscle",
    "VirtualMusclePair",
    "VirtualRig",
    "VirtualSREC",
    "actuator_corpus",
    "as_plant",
    "corpus_member",
    "draw_plant",
    "festo_dmsp20_muscle",
    "pam_rig_protocol",
    "plant_uncertainty",
    "require_plant",
    "stiffening_rec",
    "uncalibrated_srec",
    "virtual_muscle_pair",
    "virtual_srec",
]
