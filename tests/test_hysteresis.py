"""Hysteresis: the plant's friction memory, the band model, the observer, compensated
allocation in Python and C, and the closed loop."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

import recopt
from recopt import (
    Allocator,
    ConfigurationError,
    HysteresisObserver,
    ModelError,
    ModelFileError,
    RECModel,
    Status,
    TorqueMap,
    TorqueMapError,
    fit,
)
from recopt.codegen import find_c_compiler
from recopt.plant import MaxwellSlip, VirtualRig
from recopt.pneumatics import ProportionalValve
from recopt.sim import DrivenLoad, FixedLoad, run_experiment, simulate

DEG = math.pi / 180
needs_cc = pytest.mark.skipif(find_c_compiler() is None, reason="no C compiler")


@pytest.fixture(scope="module")
def band_model(torque_map) -> RECModel:
    return fit(torque_map, hysteresis=True)


@pytest.fixture(scope="module")
def observer(band_model, plant) -> HysteresisObserver:
    rev = VirtualRig(plant, seed=3).measure_reversal(20 * DEG, 2.0, 2.0)
    return HysteresisObserver.fit(band_model, rev, deadband=0.08 * DEG)


# -- the plant's friction with memory ---------------------------------------------------------
def test_maxwell_slip_slides_holds_at_rest_and_presslides():
    slip = MaxwellSlip()
    st = slip.state(0.0)
    assert st.value == 0.0  # relaxed
    assert st.update(0.2) == 1.0  # steady sliding up: every element slides
    assert st.update(0.2) == 1.0  # at rest it holds what the motion left
    # presliding after a reversal: the stiffness Σ w/Δ, then the curve of the elements
    d = 1e-5
    assert (st.update(0.2 - d) - 1.0) / -d == pytest.approx(slip.presliding_stiffness)
    st.reset(0.0, -1.0)
    travel = np.radians(np.linspace(0.0, 7.0, 71))  # past twice the widest element (3°)
    path = np.array([st.update(t) for t in travel])
    np.testing.assert_allclose(path, slip.curve(travel), rtol=0, atol=1e-15)
    assert path[0] == -1.0 and path[-1] == 1.0 and np.all(np.diff(path) >= 0)
    assert sum(slip.weights) == pytest.approx(1.0)


def test_maxwell_slip_refuses_bad_parameters():
    with pytest.raises(ConfigurationError, match="as many weights as widths"):
        MaxwellSlip(widths=(0.01, 0.02), weights=(1.0,))
    with pytest.raises(ConfigurationError, match="widths must be positive angles in rad"):
        MaxwellSlip(widths=(0.0,), weights=(1.0,))
    with pytest.raises(ConfigurationError, match="weights must be >= 0 with a positive sum"):
        MaxwellSlip(widths=(0.01,), weights=(-1.0,))
    with pytest.raises(ConfigurationError, match=r"needs a finite angle and a value in \[-1, 1\]"):
        MaxwellSlip().state(0.0, 2.0)
    with pytest.raises(ConfigurationError, match="hysteresis must be a MaxwellSlip or None"):
        recopt.virtual_srec(hysteresis=0.3)


def test_steady_sliding_friction_is_the_velocity_sign_friction(plant):
    th, p1, p2 = 20 * DEG, 2.0, 3.0
    up = plant.joint_torque(th, p1, p2, 0.1)
    assert plant.joint_torque(th, p1, p2, 0.0, slip=1.0) == pytest.approx(up, abs=1e-12)
    load = plant.friction_coulomb + plant.friction_pressure * (p1 + p2)
    assert (plant.joint_torque(th, p1, p2, slip=-1.0) - plant.joint_torque(th, p1, p2, slip=1.0)
            == pytest.approx(2 * load))


def test_the_rig_gap_is_one_to_two_newton_metres(torque_map):
    """The seed's up/down sweep gap (§4.3) survives the friction with memory."""
    gap = 2 * torque_map.hysteresis().half_width
    assert 0.8 < gap.min() and gap.max() < 2.0


# -- the band model ---------------------------------------------------------------------------
def test_the_band_model_keeps_the_centre_model_bit_for_bit(torque_map, model, band_model):
    assert band_model.has_band and not model.has_band
    assert band_model.without_band() == model
    np.testing.assert_array_equal(band_model.matrix_coefficients, model.matrix_coefficients)
    th = np.linspace(0.0, 45 * DEG, 19)
    np.testing.assert_array_equal(band_model.torque(th, 2.0, 3.0), model.torque(th, 2.0, 3.0))
    np.testing.assert_array_equal(band_model.torque(th, 2.0, 3.0, branch=0.0),
                                  model.torque(th, 2.0, 3.0))
    # without a band every branch is the centre
    np.testing.assert_array_equal(model.torque(th, 2.0, 3.0, branch=1.0),
                                  model.torque(th, 2.0, 3.0))
    r = band_model.fit_report
    assert r.band is not None and all(b.rmse < 0.02 for b in r.band)
    assert "band_rmse_nm" in band_model.metadata["fit"]["chamber1"]


def test_the_band_model_against_the_plant_in_steady_sliding(plant, band_model, model):
    """Steady sliding in each direction over the range and 0.4–6 bar: the branch torque's
    RMS error ≤ 0.25 × the band amplitude; the centre model's error is the friction."""
    th, p1, p2 = np.meshgrid(np.linspace(0.0, 45 * DEG, 19), np.linspace(0.4, 6.0, 8),
                             np.linspace(0.4, 6.0, 8), indexing="ij")
    amp = np.asarray(plant.friction_coulomb + plant.friction_pressure * (p1 + p2))
    for z, v in ((1.0, 0.1), (-1.0, -0.1)):
        truth = plant.joint_torque(th, p1, p2, v)
        err = band_model.torque(th, p1, p2, branch=z) - truth
        assert np.sqrt(np.mean(err**2)) <= 0.25 * np.sqrt(np.mean(amp**2))
        centre = model.torque(th, p1, p2) - truth
        assert np.sqrt(np.mean(centre**2)) > 0.8 * np.sqrt(np.mean(amp**2))
    np.testing.assert_allclose(band_model.band_torque(th, p1, p2), amp, rtol=0.03)


def test_branches_are_consistent(band_model):
    th = np.linspace(2 * DEG, 43 * DEG, 9)
    p1, p2 = 1.5, 4.0
    h = band_model.band_torque(th, p1, p2)
    up, down = (band_model.torque(th, p1, p2, branch=z) for z in (1.0, -1.0))
    np.testing.assert_allclose(0.5 * (down - up), h, rtol=1e-12)
    np.testing.assert_allclose(band_model.torque(th, p1, p2, branch=0.5),
                               band_model.torque(th, p1, p2) - 0.5 * h, rtol=1e-12)
    # stiffness along a branch is −∂τ_z/∂θ (z fixed): central difference, step 1e-6 rad
    # (truncation ~1e-12, rounding ~1e-10 of the torque's size)
    d = 1e-6
    fd = -(band_model.torque(th + d, p1, p2, branch=0.7)
           - band_model.torque(th - d, p1, p2, branch=0.7)) / (2 * d)
    np.testing.assert_allclose(band_model.stiffness(th, p1, p2, branch=0.7), fd, rtol=1e-6)
    E, r = band_model.matrices(th, branch=-0.3)
    np.testing.assert_allclose(E[:, 0, 0] * p1 + E[:, 0, 1] * p2 + r[:, 0],
                               band_model.torque(th, p1, p2, branch=-0.3), rtol=1e-12)
    # broadcasting: one angle, many branches
    z = np.linspace(-1, 1, 5)
    assert band_model.torque(0.3, p1, p2, branch=z).shape == (5,)
    with pytest.raises(ModelError, match=r"branch must lie in \[-1, 1\].*got 1.5"):
        band_model.torque(0.3, p1, p2, branch=1.5)
    with pytest.raises(ModelError, match=r"branch must lie in \[-1, 1\].*got nan"):
        band_model.stiffness(0.3, p1, p2, branch=math.nan)


def test_band_files_round_trip_and_old_files_still_load(tmp_path, band_model, model):
    path = band_model.save(tmp_path / "band.json")
    doc = json.loads(path.read_text())
    assert doc["version"] == 2 and "band_alpha" in doc["chambers"]["1"]
    back = RECModel.load(path)
    assert back == band_model and back.has_band
    np.testing.assert_array_equal(back.band_coefficients, band_model.band_coefficients)
    old = json.loads(model.save(tmp_path / "old.json").read_text())
    assert old["version"] == 1 and "band_alpha" not in old["chambers"]["1"]
    assert RECModel.load(tmp_path / "old.json") == model
    # a version-1 file with band fields is malformed, named
    old["chambers"]["1"]["band_alpha"] = [0.0]
    (tmp_path / "bad.json").write_text(json.dumps(old))
    with pytest.raises(ModelFileError, match="unknown field.*band_alpha"):
        RECModel.load(tmp_path / "bad.json")


def _subset(tm: TorqueMap, keep: np.ndarray) -> TorqueMap:
    return TorqueMap(tm.chamber[keep], tm.theta[keep], tm.pressure[keep], tm.torque[keep],
                     sweep=list(np.asarray(tm.sweep)[keep]), source="subset.csv")


def test_hysteresis_fit_errors_name_what_is_missing(torque_map):
    up_only = _subset(torque_map, np.asarray(torque_map.sweep) == "up")
    with pytest.raises(TorqueMapError, match="needs both an 'up' and a 'down' sweep"):
        fit(up_only, hysteresis=True)
    # one down capture missing: named by chamber, angle and pressure
    sweep = np.asarray(torque_map.sweep)
    drop = np.flatnonzero((sweep == "down") & (torque_map.chamber == 2))[7]
    keep = np.ones(len(sweep), dtype=bool)
    keep[drop] = False
    partial = _subset(torque_map, keep)
    th, p = math.degrees(torque_map.theta[drop]), torque_map.pressure[drop]
    with pytest.raises(TorqueMapError, match=rf"chamber 2 has 1 point\(s\) measured 'up' but "
                       rf"not 'down', the first at theta = {th:g} deg, pressure = {p:g} bar"):
        fit(partial, hysteresis=True)
    # the spline family's band: the same sweep checks, and its own refusals
    with pytest.raises(TorqueMapError, match="needs both an 'up' and a 'down' sweep"):
        fit(up_only, pressure_model="spline", hysteresis=True)
    with pytest.raises(TorqueMapError, match=rf"chamber 2 has 1 point\(s\) measured 'up' but "
                       rf"not 'down', the first at theta = {th:g} deg"):
        fit(partial, pressure_model="spline", hysteresis=True)
    with pytest.raises(ModelError, match="band_degrees belong to the linear model's band"):
        fit(torque_map, pressure_model="spline", hysteresis=True, band_degrees=(1, 1))
    with pytest.raises(ModelError, match="hysteresis=True needs passive='once' for a spline"):
        fit(torque_map, passive="paper", pressure_model="spline", hysteresis=True)
    with pytest.raises(ModelError, match="band_degrees must be two non-negative integers"):
        fit(torque_map, hysteresis=True, band_degrees=(2.5, 1))
    with pytest.raises(ModelError, match="band_degrees must lie in 0..20"):
        fit(torque_map, hysteresis=True, band_degrees=(2, 30))


# -- compensated allocation -------------------------------------------------------------------
def test_compensated_allocation(band_model, model):
    a, c = Allocator(band_model), Allocator(model)
    rng = np.random.default_rng(5)
    th = rng.uniform(0, 45 * DEG, 500)
    tq = rng.uniform(-20, 20, 500)
    kk = rng.uniform(5, 50, 500)
    # z = 0 is today's allocation, bit for bit
    zero = a.allocate_batch(th, tq, kk, branch=np.zeros(500))
    base = c.allocate_batch(th, tq, kk)
    for name in ("p1", "p2", "torque", "stiffness", "status"):
        np.testing.assert_array_equal(getattr(zero, name), getattr(base, name))
    z = rng.uniform(-1, 1, 500)
    res = a.allocate_batch(th, tq, kk, branch=z)
    # what the allocator reports is the branch model at its pressures
    np.testing.assert_allclose(res.torque, band_model.torque(th, res.p1, res.p2, branch=z),
                               rtol=1e-12, atol=1e-12)
    met = res.status == Status.FEASIBLE
    assert met.sum() > 100 and np.max(np.abs(res.torque_error[met])) < 1e-9
    one = [a.allocate(th[i], tq[i], kk[i], branch=z[i]) for i in range(50)]
    np.testing.assert_array_equal([r.p1 for r in one], res.p1[:50])
    # a second QP backend agrees on the branch problem
    osqp = Allocator(band_model, method="osqp").allocate_batch(th[:50], tq[:50], kk[:50],
                                                               branch=z[:50])
    np.testing.assert_allclose(osqp.p1, res.p1[:50], atol=1e-4)


def test_bad_branches_on_the_real_time_path_never_raise(band_model):
    a = Allocator(band_model)
    r = a.allocate(0.3, 5.0, 20.0, branch=math.nan)
    assert r.status is Status.INVALID and r.p1 == r.p2 == 0.4
    for bad in (math.inf, "x", None):
        assert a.allocate(0.3, 5.0, 20.0, branch=bad).status is Status.INVALID  # type: ignore[arg-type]
    # beyond ±1: clipped
    assert a.allocate(0.3, 5.0, 20.0, branch=7.0).p1 == a.allocate(0.3, 5.0, 20.0, branch=1.0).p1
    b = a.allocate_batch([0.3, 0.3], [5.0, 5.0], [20.0, 20.0], branch=[math.nan, -3.0])
    assert list(b.status) == [Status.INVALID, Status.FEASIBLE]
    strict = Allocator(band_model, on_invalid="raise")
    with pytest.raises(recopt.InvalidDemandError, match="branch=nan"):
        strict.allocate(0.3, 5.0, 20.0, branch=math.nan)


# -- the observer -----------------------------------------------------------------------------
def test_observer_on_a_scripted_path_with_reversals_rests_and_noise():
    w, b = 0.5 * DEG, 0.08 * DEG
    obs = HysteresisObserver(w, b)
    rng = np.random.default_rng(0)
    path = np.concatenate([np.linspace(10, 20, 2001), np.full(3000, 20.0),
                           np.linspace(20, 12, 1601), np.full(3000, 12.0)]) * DEG
    noisy = path + rng.normal(0, 0.02 * DEG, path.size)
    z = np.array([obs.update(t) for t in noisy])
    up_end, rest1, down_end = 2000, slice(2100, 5000), 6600
    assert z[up_end] > 0.999  # long travel up: the increasing branch
    assert np.ptp(z[rest1]) < 1e-3  # no chatter at rest: noise stays inside the deadband
    assert z[down_end] < -0.999
    assert np.ptp(z[down_end + 100:]) < 1e-3
    # after the reversal z crosses 0 after ≈ w·ln 2 of travel: the deadband's travel is
    # added back when the reversal is confirmed, but the noise peaks of the rest before it
    # have moved the play output by up to ≈ b, which the crossing may come early by
    cross = np.flatnonzero(z[5000:] < 0)[0]
    travel = (path[5000] - path[5000 + cross]) / DEG
    assert math.log(2) * w / DEG - b / DEG - 0.02 <= travel <= math.log(2) * w / DEG + 0.02
    # NaN, inf and junk are ignored; reset starts again
    before = obs.branch
    for bad in (math.nan, math.inf, 1e12, "x"):
        assert obs.update(bad) == before  # type: ignore[arg-type]
    obs.reset(branch=-0.5)
    assert obs.branch == -0.5 and math.isnan(obs.play_output)


def test_observer_refuses_bad_parameters():
    with pytest.raises(ConfigurationError, match="width must be a positive angle in rad"):
        HysteresisObserver(0.0)
    with pytest.raises(ConfigurationError, match="deadband must be an angle >= 0 in rad"):
        HysteresisObserver(0.01, -1.0)
    with pytest.raises(ConfigurationError, match=r"branch must be in \[-1, 1\]"):
        HysteresisObserver(0.01, branch=2.0)


def test_observer_width_is_fitted_to_a_rig_reversal(band_model, plant, observer):
    info = observer.fit_info
    assert info is not None and info["rmse_nm"] < 0.1
    # the plant's reversal curve crosses zero where the fitted Dahl curve does (within
    # 0.2°: the Dahl curve is a one-element model of four elements)
    travel = np.radians(np.linspace(0, 4, 4001))
    plant_cross = travel[np.argmax(plant.hysteresis.curve(travel) >= 0)]
    assert observer.width * math.log(2) == pytest.approx(plant_cross, abs=0.2 * DEG)
    rev = VirtualRig(plant, seed=3).measure_reversal(20 * DEG, 2.0, 2.0)
    with pytest.raises(ConfigurationError, match="needs at least 5 captures"):
        HysteresisObserver.fit(band_model, type(rev)(rev.theta[:3], rev.torque[:3], 2.0, 2.0))
    with pytest.raises(ConfigurationError, match="must lie in the plant's range"):
        VirtualRig(plant).measure_reversal(44 * DEG, 2.0, 2.0)


@needs_cc
def test_c_observer_and_compensated_allocation_are_python_bit_for_bit(band_model):
    """≥ 10,000 steps of the observer and ≥ 10,000 compensated demands (with bad input):
    the C export computes exactly what Python does (the issue asks 1e-12 relative)."""
    py = Allocator(band_model)
    c = Allocator(band_model, method="compiled")
    rng = np.random.default_rng(11)
    n = 12_000
    th = rng.uniform(-5 * DEG, 50 * DEG, n)
    tq = rng.uniform(-35, 35, n)
    kk = rng.uniform(-5, 80, n)
    z = rng.uniform(-1.3, 1.3, n)
    z[::101] = math.nan
    th[::97] = math.inf
    a, b = py.allocate_batch(th, tq, kk, branch=z), c.allocate_batch(th, tq, kk, branch=z)
    for name in ("p1", "p2", "torque", "stiffness", "status"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    # stateful: a rate limit and hold through the C's previous allocation
    lim = Allocator(band_model, rate_limit=0.05, on_invalid="hold")
    clim = Allocator(band_model, method="compiled", rate_limit=0.05, on_invalid="hold")
    for i in range(2000):
        x, y = lim.allocate(th[i], tq[i], kk[i], branch=z[i]), clim.allocate(
            th[i], tq[i], kk[i], branch=z[i])
        assert (x.p1, x.p2, x.status) == (y.p1, y.p2, y.status)
    angles = np.cumsum(rng.normal(0, 0.05 * DEG, n))
    angles[::503] = math.nan
    obs = HysteresisObserver(0.4 * DEG, 0.05 * DEG, branch=0.25)
    zp = np.array([obs.update(t) for t in angles])
    ret, zc = c.backend.observer_run(0.4 * DEG, 0.05 * DEG, angles, branch=0.25)
    assert ret == 0
    np.testing.assert_array_equal(zp, zc)
    assert np.ptp(zp) > 1.0  # the path has reversals: the test sees the branch move
    ret, zc = c.backend.observer_run(-1.0, 0.0, angles[:10])
    assert ret == int(Status.INVALID) and np.all(zc == 0.0)  # bad parameters: the centre


# -- closed loop ------------------------------------------------------------------------------
def test_compensation_in_the_closed_loop(band_model, plant):
    """hri-deflection with the ideal valve (what the friction observer compensates, alone):
    max error ≤ 0.4 ×, RMS ≤ 0.5 × the uncompensated run. With the default VPPM valve its
    dead band d and hysteresis h leave each chamber up to d + h/2 off its command, a torque
    error of up to (α₁ + α₂)(d + h/2) that no friction observer sees (on the calibrated
    plant's stronger chambers it alone breaks the 0.4 ×): there the compensated max error
    stays within the ideal valve's plus that bound. hri-reversals (default valve): no
    chatter at rest (pressure ripple within 1.5 × the uncompensated run)."""
    pair = ["exact/once", "exact/once+hysteresis"]
    res = run_experiment("hri-deflection", band_model, plant, configs=pair,
                         valve=ProportionalValve.ideal())
    m = res.metrics
    plain, comp = m["exact/once"], m["exact/once+hysteresis"]
    assert comp["max_torque_error_nm"] <= 0.4 * plain["max_torque_error_nm"]
    assert comp["rms_torque_error_nm"] <= 0.5 * plain["rms_torque_error_nm"]
    tr = res.traces["exact/once+hysteresis"]
    assert tr.meta["compensated"] and np.ptp(tr.branch) > 1.9  # the branch turned over
    vppm = ProportionalValve()
    assert vppm.dead_band > 0 and vppm.hysteresis > 0  # the default is the imperfect VPPM
    gains = np.array([np.abs(band_model.matrices(t)[0][0]).sum()  # α₁ + α₂, N·m/bar
                      for t in np.linspace(5 * DEG, 35 * DEG, 31)])  # the run's angles
    valve_error = float(gains.max()) * (vppm.dead_band + vppm.hysteresis / 2)
    real = run_experiment("hri-deflection", band_model, plant, configs=pair).metrics
    assert real["exact/once+hysteresis"]["max_torque_error_nm"] <= (
        comp["max_torque_error_nm"] + valve_error)
    rev = run_experiment("hri-reversals", band_model, plant, configs=pair).metrics
    plain, comp = rev["exact/once"], rev["exact/once+hysteresis"]
    assert comp["rest_pressure_ripple_bar"] <= 1.5 * plain["rest_pressure_ripple_bar"]
    assert comp["rms_torque_error_nm"] <= 0.5 * plain["rms_torque_error_nm"]


def test_compensation_does_no_harm_when_nothing_moves(band_model, plant, observer):
    a = Allocator(band_model)

    def demand(t, th):
        return (-15.0, 0.4 / DEG)

    load = FixedLoad(35 * DEG)
    plain = simulate(plant, a, load, demand, 1.0)
    comp = simulate(plant, a, load, demand, 1.0, observer=observer)
    np.testing.assert_array_equal(plain.p1_cmd, comp.p1_cmd)
    np.testing.assert_array_equal(comp.branch, 0.0)
    # a noisy encoder on a still lever: the deadband keeps the branch at the centre
    noisy = DrivenLoad(lambda t: 35 * DEG, angle_noise=0.02 * DEG)
    comp = simulate(plant, a, noisy, demand, 1.0, observer=observer)
    assert np.max(np.abs(comp.branch)) < 0.1


def test_cli_fits_a_band_and_allocates_on_a_branch(tmp_path, capsys, torque_map, plant):
    from recopt.cli import main

    csv = torque_map.to_csv(tmp_path / "rig.csv")
    path = tmp_path / "band.json"
    assert main(["fit", str(csv), "-o", str(path), "--hysteresis"]) == 0
    text = capsys.readouterr().out
    # the band's half gap is the plant's friction at the pressures the rig captured at
    # (which its sensor recorded; the regulator leaves them slightly below the set points)
    gap = float(re.search(r"hysteresis band, chamber 1: mean half gap ([0-9.]+) N·m",
                          text).group(1))
    one = np.asarray(torque_map.chamber) == 1
    p_read = np.asarray(torque_map.extra["pressure_measured_bar"], float)[one]
    expected = plant.friction_coulomb + plant.friction_pressure * float(np.mean(p_read))
    assert gap == pytest.approx(expected, abs=0.005)  # printed to 3 digits, sensor noise
    assert json.loads(path.read_text())["version"] == 2
    args = ["allocate", str(path), "--theta-deg", "20", "--torque", "5",
            "--stiffness-nm-per-deg", "0.3"]
    assert main([*args, "--branch", "1"]) == 0
    up = json.loads(capsys.readouterr().out)
    assert main(args) == 0
    centre = json.loads(capsys.readouterr().out)
    assert up["demand"]["branch"] == 1.0 and up["p1_bar"] != centre["p1_bar"]
    plain = tmp_path / "plain.json"
    assert main(["fit", str(csv), "-o", str(plain)]) == 0
    capsys.readouterr()
    assert main(["allocate", str(plain), *args[2:], "--branch", "1"]) == 0
    assert capsys.readouterr().err.strip() == (
        f"recopt allocate: warning: {plain} has no hysteresis band (fit it with --hysteresis); "
        "--branch is ignored, the centre model is used")
