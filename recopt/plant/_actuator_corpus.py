"""The actuator corpus: plants recopt was not tuned to, each with its source, parameters
and the rig protocol that measures it — what the nonlinear family's tests and
benchmarks run over, not one plant."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, is_dataclass
from typing import Any

from ..errors import ConfigurationError
from ._muscle_models import (
    AntagonisticMusclePair,
    CamTransmission,
    ChouHannafordMuscle,
    TonduLopezMuscle,
    festo_dmsp20_muscle,
)
from ._pam import pam_rig_protocol
from ._protocol import RigPlant
from ._rig import RigProtocol
from ._stiffening_rec import stiffening_rec

__all__ = ["CorpusMember", "actuator_corpus", "corpus_member"]

_DEG = math.pi / 180.0
#: The rig waits at most this long for a steady state in the corpus protocols, s: the
#: valve settles within ≈ 2 s and the capture needs 5 s of it, so 20 s is ample and the
#: simulated rig runs three times faster than with the seed's 60 s.
_TIMEOUT = 10.0


@dataclass(frozen=True)
class CorpusMember:
    """One actuator of the corpus.

    Attributes
    ----------
    name : str
        Short identifier (``"festo-dmsp20"``).
    description : str
        One line on what it is.
    source : str
        The published model or measurement it is built from.
    plant : RigPlant
        The virtual actuator (``joint_torque``, ``chamber_torque``, ``joint_stiffness``).
    protocol : RigProtocol
        The rig protocol that measures it: angle range and step, pressures 0 to
        ``supply`` bar.
    """

    name: str
    description: str
    source: str
    plant: RigPlant
    protocol: RigProtocol

    @property
    def supply(self) -> float:
        """The highest pressure the protocol measures (the supply), bar."""
        return float(self.protocol.pressure_stop)

    def parameters(self) -> dict[str, Any]:
        """The plant's parameters (SI units, bar), nested for muscles and transmission;
        the friction's hysteresis element and a force table are left out (see the
        plant's documentation)."""
        return _parameters(self.plant)


def _parameters(obj: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in fields(obj):
        if f.name in ("hysteresis", "table"):
            continue
        value = getattr(obj, f.name)
        out[f.name] = _parameters(value) if is_dataclass(value) else value
    return out


def _protocol(lo_deg: float, hi_deg: float, step_deg: float) -> RigProtocol:
    return RigProtocol(theta_start=lo_deg * _DEG, theta_stop=hi_deg * _DEG,
                       theta_step=step_deg * _DEG, pressure_start=0.0, pressure_stop=6.0,
                       pressure_step=0.5, timeout=_TIMEOUT)


def actuator_corpus() -> tuple[CorpusMember, ...]:
    """The actuator corpus, in a fixed order.

    1. ``recopt-pam`` — recopt's own muscle pair (the one its nonlinear allocator was
       tuned on), for reference;
    2. ``chou-hannaford`` — small McKibben muscles with a thick bladder, narrow slack;
    3. ``tondu-lopez-late`` — Tondu–Lopez muscles whose slack threshold rises to 75 % of
       the supply at the ends of the range;
    4. ``festo-dmsp20`` — a pair of Festo DMSP-20 fluidic muscles from the data sheet's
       measured force map (threshold 0.03 → 4.3 bar);
    5. ``unequal-pair`` — a 20 mm and a 12 mm muscle of different lengths and thresholds;
    6. ``cam-pair`` — Tondu–Lopez muscles on mirrored cams, lever r₀(1 ± c sin θ);
    7. ``stiffening-rec`` — a REC-like rotary actuator with torque quadratic in pressure.

    Every member's protocol measures 0–6 bar in 0.5 bar steps (13 pressures) over its
    range in 21–25 angles; ``recopt.fit(VirtualRig(m.plant, m.protocol).measure()
    .torque_map, pressure_model="spline")`` fits it (the fit's error against each plant
    is in docs/pneumatic-muscles.md, "Actuator corpus").

    Returns
    -------
    tuple of CorpusMember
    """
    pam = AntagonisticMusclePair()  # = virtual_muscle_pair(), tested
    chou = ChouHannafordMuscle()
    late = TonduLopezMuscle(length=0.25, diameter=0.016, braid_angle=20.0 * _DEG,
                            end_correction=1.1, threshold0=0.3, threshold_slope=22.0,
                            slack_width=0.08)
    festo = festo_dmsp20_muscle()
    big = TonduLopezMuscle(length=0.30, diameter=0.020, braid_angle=23.0 * _DEG,
                           end_correction=1.25, threshold0=0.2, threshold_slope=5.0)
    small = TonduLopezMuscle(length=0.20, diameter=0.012, braid_angle=26.0 * _DEG,
                             end_correction=1.15, threshold0=0.5, threshold_slope=12.0,
                             slack_width=0.03)
    standard = TonduLopezMuscle()
    return (
        CorpusMember(
            "recopt-pam",
            "recopt's own McKibben pair (20 × 300 mm, 30 mm pulley, ±30°), knee 0.5–1.1 bar",
            "Tondu & Lopez (2000) static model with recopt's VirtualMusclePair defaults (the "
            "same plant as virtual_muscle_pair())",
            pam, pam_rig_protocol(timeout=_TIMEOUT)),
        CorpusMember(
            "chou-hannaford",
            "small McKibben pair (12.5 × 150 mm, 1.6 mm bladder, 12 mm pulley, ±40°), "
            "slack below 0.15–0.37 bar",
            "Chou & Hannaford (1996), ideal-cylinder force with the wall-thickness "
            "correction",
            AntagonisticMusclePair(chou, chou, CamTransmission(0.012), 0.08, 0.08,
                                   -40.0 * _DEG, 40.0 * _DEG, k_passive=0.3,
                                   friction_coulomb=0.08, friction_pressure=0.015),
            _protocol(-40.0, 40.0, 4.0)),
        CorpusMember(
            "tondu-lopez-late",
            "Tondu–Lopez pair (16 × 250 mm, braid 20°, k = 1.1, 25 mm pulley, ±40°), "
            "slack below 1.4–4.5 bar (75 % of supply) at the contracted end",
            "Tondu & Lopez (2000) static model, threshold p₀ + c·ε with c = 22 bar",
            AntagonisticMusclePair(late, late, CamTransmission(0.025), 0.12, 0.12,
                                   -40.0 * _DEG, 40.0 * _DEG, k_passive=0.8),
            _protocol(-40.0, 40.0, 4.0)),
        CorpusMember(
            "festo-dmsp20",
            "two Festo DMSP-20-300 fluidic muscles on a 47.5 mm pulley, ±45°, slack below "
            "0.03–4.3 bar (71 % of supply) as they shorten to 25 %",
            "Festo data sheet Fluidic Muscle DMSP/MAS, force–contraction diagram of the "
            "DMSP-20 (digitised by the Agile and Adaptive Robotics Lab, Bipedal_Robot "
            "FestoLookup.m)",
            AntagonisticMusclePair(festo, festo, CamTransmission(0.0475), 0.1255, 0.1255,
                                   -45.0 * _DEG, 45.0 * _DEG, k_passive=1.0,
                                   friction_coulomb=0.5, friction_pressure=0.1),
            _protocol(-45.0, 45.0, 4.5)),
        CorpusMember(
            "unequal-pair",
            "unequal muscles: 20 × 300 mm (knee 0.3–0.7 bar) against 12 × 200 mm "
            "(knee 1.0–2.2 bar), 20 mm pulley, ±30°",
            "Tondu & Lopez (2000) static model, two parameter sets",
            AntagonisticMusclePair(big, small, CamTransmission(0.020), 0.06, 0.09,
                                   -30.0 * _DEG, 30.0 * _DEG, k_passive=0.5),
            _protocol(-30.0, 30.0, 2.5)),
        CorpusMember(
            "cam-pair",
            "recopt's muscles on mirrored cams r(θ) = 30 mm · (1 ± 0.4 sin θ), ±30°",
            "Tondu & Lopez (2000) muscles; cam lever r₀(1 ± c sin θ) (a variable-radius "
            "pulley)",
            AntagonisticMusclePair(standard, standard,
                                   CamTransmission(0.030, 0.4), 0.10, 0.10,
                                   -30.0 * _DEG, 30.0 * _DEG),
            _protocol(-30.0, 30.0, 2.5)),
        CorpusMember(
            "stiffening-rec",
            "REC-like rotary actuator, 0–45°, τᵢ = gᵢ(θ)p + hᵢ(θ)p²: torque and stiffness "
            "rise faster than linearly with pressure",
            "recopt's sREC lever model with an angle-dependent quadratic pressure term "
            "(constructed, not published)",
            stiffening_rec(), _protocol(0.0, 45.0, 2.25)),
    )


def corpus_member(name: str) -> CorpusMember:
    """The corpus member called ``name``.

    Parameters
    ----------
    name : str
        One of the names of :func:`actuator_corpus`.

    Returns
    -------
    CorpusMember

    Raises
    ------
    ConfigurationError
        For an unknown name (the message lists the known ones).
    """
    members = actuator_corpus()
    for m in members:
        if m.name == name:
            return m
    raise ConfigurationError(f"no corpus member {name!r}; known: "
                             f"{[m.name for m in members]}")
