"""Torque maps whose physics is implausible are refused before fitting, with the evidence
and the fix (the sign-convention mistake, swapped chambers), and the override works."""

from __future__ import annotations

import numpy as np
import pytest

from recopt import TorqueMap, TorqueMapError, fit
from recopt.cli import main
from recopt.model import check_map_semantics


def _variant(tm: TorqueMap, chamber=None, theta=None, torque=None) -> TorqueMap:
    return TorqueMap(tm.chamber if chamber is None else chamber,
                     tm.theta if theta is None else theta, tm.pressure,
                     tm.torque if torque is None else torque, sweep=list(tm.sweep),
                     source="rig.csv")


def test_chamber_1_left_as_the_raw_joint_torque_is_refused(torque_map):
    t = torque_map.torque.copy()
    t[torque_map.chamber == 1] *= -1  # the joint torque, not the chamber's own direction
    bad = _variant(torque_map, torque=t)
    msg = (r"rig.csv: chamber 1's torque falls with its own pressure at 19 of 19 angles "
           r"\(median -4.\d+ N·m/bar\).*was it left as the raw joint torque\? Negate chamber "
           r"1's torque_nm, or pass check_semantics=False")
    with pytest.raises(TorqueMapError, match=msg):
        fit(bad)
    with pytest.raises(TorqueMapError, match=msg):
        fit(bad, pressure_model="spline")
    # the override, for an actuator that really behaves so: the fit runs (and shows the
    # negative stiffness the issue warned about)
    m = fit(bad, check_semantics=False)
    assert float(m.stiffness(0.4, 3.0, 3.0)) < 0


@pytest.mark.parametrize("how", ["swapped", "negated angle"])
def test_swapped_chambers_or_a_reversed_angle_are_refused(torque_map, how):
    bad = (_variant(torque_map, chamber=3 - torque_map.chamber) if how == "swapped"
           else _variant(torque_map, theta=-torque_map.theta))
    with pytest.raises(TorqueMapError, match=r"the chambers look swapped \(or the angle's sign "
                       r"reversed\): chamber 2's torque per bar rises with the angle "
                       r"\(\+2.\d+ N·m/\(bar·rad\)\) and chamber 1's falls"):
        check_map_semantics(bad)
    fit(bad, check_semantics=False)


def test_real_maps_and_noise_pass(torque_map):
    check_map_semantics(torque_map)  # the virtual sREC
    from recopt.plant import VirtualRig, pam_rig_protocol, virtual_muscle_pair

    # the muscle pair: slack (flat) at low pressure, but rising where it pulls
    check_map_semantics(VirtualRig(virtual_muscle_pair(), pam_rig_protocol(), seed=0)
                        .measure().torque_map)
    rng = np.random.default_rng(3)
    noise = _variant(torque_map, torque=rng.normal(0, 1, torque_map.torque.size))
    check_map_semantics(noise)  # no clear trend: left to the fit's R² warning


def test_the_cli_refuses_in_one_line_and_has_the_override(tmp_path, capsys, torque_map):
    t = torque_map.torque.copy()
    t[torque_map.chamber == 1] *= -1
    csv = _variant(torque_map, torque=t).to_csv(tmp_path / "rig.csv")
    assert main(["fit", str(csv), "-o", str(tmp_path / "m.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("recopt fit: error: ")
    assert "chamber 1's torque falls with its own pressure" in err
    assert "--no-semantic-checks" in err
    assert main(["fit", str(csv), "-o", str(tmp_path / "m.json"),
                 "--no-semantic-checks"]) == 0
