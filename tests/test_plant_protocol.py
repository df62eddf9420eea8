"""The Plant protocol and the adapters that make a fitted model or a torque function a
plant for the simulator (issue 26, item 5): every built-in plant conforms; an adapted
model in the loop of its own allocator meets the demand; a function plant built from a
built-in plant's static torque and friction band runs the same trace as that plant; a
wrong object is refused up front with a message that says what is missing."""

from __future__ import annotations

import inspect
import math
import re
import shutil

import numpy as np
import pytest

import recopt
from recopt import ArgumentTypeError, ConfigurationError
from recopt.plant import (
    FunctionPlant,
    MaxwellSlip,
    ModelPlant,
    Plant,
    RigPlant,
    actuator_corpus,
    as_plant,
    require_plant,
)
from recopt.pneumatics import ProportionalValve
from recopt.sim import DrivenLoad, FixedLoad, FreeLoad, PositionPI, simulate

DEG = math.pi / 180.0


def _builtin_plants() -> list[tuple[str, Plant]]:
    out = [("virtual_srec", recopt.virtual_srec()),
           ("uncalibrated_srec", recopt.plant.uncalibrated_srec()),
           ("virtual_srec without hysteresis", recopt.virtual_srec(hysteresis=None)),
           ("virtual_muscle_pair", recopt.virtual_muscle_pair()),
           ("stiffening_rec", recopt.plant.stiffening_rec())]
    return out + [(m.name, m.plant) for m in actuator_corpus()]


BUILTIN = _builtin_plants()


def _static_torque(plant):
    """The plant's friction-free joint torque: its friction state held at 0 (no load)."""
    def torque(theta, p1, p2):
        return plant.joint_torque(theta, p1, p2, 0.0, slip=0.0)
    return torque


def _seal_band(plant):
    """The built-in plants' friction band F_c + F_p (p₁ + p₂), N·m."""
    def band(theta, p1, p2):
        return plant.friction_coulomb + plant.friction_pressure * (np.asarray(p1, float)
                                                                   + np.asarray(p2, float))
    return band


# -- conformance -------------------------------------------------------------------------

def test_every_plant_class_of_the_package_is_checked_here():
    """Each class recopt.plant exports whose instances are plants has an instance in the
    list the conformance test walks (a new plant class must join it)."""
    exported = [getattr(recopt.plant, n) for n in recopt.plant.__all__]
    plant_classes = {c for c in exported if inspect.isclass(c) and hasattr(c, "joint_torque")
                     and c not in (Plant, RigPlant)}  # the protocols themselves
    covered = {type(p) for _, p in BUILTIN} | {ModelPlant, FunctionPlant}
    assert plant_classes and plant_classes <= covered, plant_classes - covered


@pytest.mark.parametrize(("name", "actuator"), BUILTIN, ids=[n for n, _ in BUILTIN])
def test_every_builtin_plant_is_a_plant(name, actuator):
    plant = actuator
    assert isinstance(plant, Plant) and isinstance(plant, RigPlant)
    require_plant(plant)  # no exception: a plant simulate accepts
    torque = inspect.signature(plant.joint_torque).parameters
    assert list(torque)[:4] == ["theta", "p1", "p2", "theta_dot"]
    assert torque["theta_dot"].default == 0.0
    assert "slip" in torque  # every built-in plant has (or may have) friction with memory
    assert list(inspect.signature(plant.joint_stiffness).parameters) == ["theta", "p1", "p2"]
    lo, hi = plant.theta_range
    assert lo < hi
    # vectorised as the protocol documents: broadcasting over angle and both pressures
    th = np.linspace(lo, hi, 5)[:, None, None]
    p = np.linspace(0.0, 6.0, 4)
    T = plant.joint_torque(th, p[None, :, None], p[None, None, :])
    K = plant.joint_stiffness(th, p[None, :, None], p[None, None, :])
    assert T.shape == K.shape == (5, 4, 4) and np.all(np.isfinite(T)) and np.all(np.isfinite(K))
    assert float(plant.joint_torque(th[2, 0, 0], 1.0, 2.0)) == T[2, 1, 2] or \
        math.isclose(float(plant.joint_torque(th[2, 0, 0], p[1], p[2])), T[2, 1, 2],
                     rel_tol=1e-15, abs_tol=1e-12)


def test_the_adapters_are_plants(model, spline_model):
    for plant in (as_plant(model), as_plant(spline_model),
                  as_plant(lambda th, p1, p2: 0.0, theta_range=(0.0, 1.0))):
        assert isinstance(plant, Plant) and not isinstance(plant, RigPlant)
        require_plant(plant)
    assert isinstance(as_plant(model), ModelPlant)
    assert isinstance(as_plant(lambda th, p1, p2: 0.0, theta_range=(0.0, 1.0)), FunctionPlant)
    srec = recopt.virtual_srec()
    assert as_plant(srec) is srec  # a plant stays itself
    assert recopt.as_plant is as_plant and recopt.Plant is Plant


# -- the model adapter -------------------------------------------------------------------

@pytest.fixture(scope="module")
def band_model(measurement):
    return recopt.fit(measurement.torque_map, hysteresis=True)


@pytest.mark.parametrize("family", ["linear", "spline"])
def test_a_model_plant_is_the_model(family, model, spline_model):
    m = model if family == "linear" else spline_model
    plant = as_plant(m)
    lo, hi = m.theta_range
    th = np.linspace(lo, hi, 7)[:, None]
    p1, p2 = np.linspace(0.4, 6.0, 5), np.linspace(6.0, 0.4, 5)
    assert plant.theta_range == m.theta_range
    np.testing.assert_array_equal(plant.joint_torque(th, p1, p2, 0.3), m.torque(th, p1, p2))
    np.testing.assert_array_equal(plant.joint_stiffness(th, p1, p2), m.stiffness(th, p1, p2))
    assert plant.hysteresis is None and not plant.has_band  # no band: no friction


def test_a_model_plants_friction_is_its_band(band_model):
    """With a band, the joint torque is the centre torque minus s times the band H
    (RECModel.band_torque), s the hysteresis state or tanh(θ̇/ω_ε) in steady sliding."""
    plant = as_plant(band_model, hysteresis=MaxwellSlip())
    th = np.linspace(2, 43, 9)[:, None] * DEG
    p1, p2 = np.array([0.4, 2.0, 5.5]), np.array([3.0, 0.4, 6.0])
    centre = band_model.torque(th, p1, p2)
    H = band_model.band_torque(th, p1, p2)
    assert np.all(H > 0)
    for s in (-1.0, -0.3, 0.0, 0.7, 1.0):
        np.testing.assert_allclose(plant.joint_torque(th, p1, p2, slip=s), centre - s * H,
                                   rtol=0, atol=1e-12)
    for v, s in ((1.0, 1.0), (-1.0, -1.0), (0.0, 0.0)):  # |θ̇| = 1 rad/s ≫ ω_ε: sliding
        np.testing.assert_allclose(plant.joint_torque(th, p1, p2, v), centre - s * H,
                                   rtol=0, atol=1e-12)
    np.testing.assert_array_equal(plant.joint_stiffness(th, p1, p2),
                                  band_model.stiffness(th, p1, p2))


@pytest.mark.parametrize(("family", "theta_deg", "tau_d", "k_d", "status"),
                         [("linear", 25.0, 2.0, 30.0, "FEASIBLE"),
                          ("linear", 12.0, -2.0, 30.0, "FEASIBLE"),
                          ("linear", 8.0, -3.0, 40.0, "SATURATED"),
                          ("spline", 10.0, 2.0, 20.0, "FEASIBLE"),
                          ("spline", -15.0, -4.0, 25.0, "FEASIBLE")])
def test_a_fitted_model_in_its_own_allocators_loop_meets_the_demand(
        family, theta_deg, tau_d, k_d, status, model, spline_model):
    """The model as the plant, allocated by the same model (the exact QP; the spline
    model's allocation through ``method="compiled"``, the same allocation in C, which
    builds in a second where numba compiles ``nonlinear`` for a minute) through an ideal
    valve at a locked lever: in steady state (the last second of 2.5 s) the joint
    delivers what the allocator says it delivers — the demand, for a feasible one — to
    1e-9 N·m and 1e-7 N·m/rad, what is left of the valve's lag (exp(−1.5 s / 0.06 s) of
    the pressure step by then)."""
    m = model if family == "linear" else spline_model
    if family == "spline" and shutil.which("cc") is None:
        pytest.skip("method='compiled' needs a C compiler (cc)")
    alloc = recopt.Allocator(m, method="exact" if family == "linear" else "compiled")
    theta = theta_deg * DEG
    res = alloc.allocate(theta, tau_d, k_d)
    assert res.status == recopt.Status[status]
    trace = simulate(as_plant(m), alloc, FixedLoad(theta, torque_noise=0.0),
                     lambda t, th: (tau_d, k_d), 2.5, valve=ProportionalValve.ideal())
    steady = trace.t >= 1.5
    assert np.all(trace.status[steady] == res.status)
    np.testing.assert_allclose(trace.p1[steady], res.p1, rtol=0, atol=1e-9)
    np.testing.assert_allclose(trace.p2[steady], res.p2, rtol=0, atol=1e-9)
    np.testing.assert_allclose(trace.torque[steady], res.torque, rtol=0, atol=1e-9)
    np.testing.assert_allclose(trace.stiffness[steady], res.stiffness, rtol=0, atol=1e-7)
    if status == "FEASIBLE":
        assert abs(res.torque - tau_d) <= 1e-9 and abs(res.stiffness - k_d) <= 1e-7


def test_a_band_model_plant_carries_its_friction_state(band_model):
    """Driven back and forth, a band model with a Maxwell-slip element: the recorded
    slip is the element advanced along the recorded angle, and the recorded torque is the
    model's branch at that slip (recomputed from the trace's columns)."""
    slip = MaxwellSlip()
    plant = as_plant(band_model, hysteresis=slip)
    alloc = recopt.Allocator(band_model)
    load = DrivenLoad(lambda t: (22.0 + 6.0 * math.sin(2 * math.pi * t)) * DEG,
                      torque_noise=0.0)
    trace = simulate(plant, alloc, load, lambda t, th: (1.0, 30.0), 1.5)
    state = slip.state(trace.theta[0])
    expected = np.array([state.update(float(t)) for t in trace.theta])
    np.testing.assert_allclose(trace.slip, expected, rtol=0, atol=1e-15)
    assert expected.min() < -0.99 and expected.max() > 0.99  # both branches reached
    np.testing.assert_allclose(
        trace.torque, band_model.torque(trace.theta, trace.p1, trace.p2, branch=trace.slip),
        rtol=0, atol=1e-12)


# -- the function adapter ----------------------------------------------------------------

SIM_PLANTS = [("virtual_srec", recopt.virtual_srec()),
              ("virtual_srec without hysteresis", recopt.virtual_srec(hysteresis=None)),
              ("virtual_muscle_pair", recopt.virtual_muscle_pair())]


@pytest.mark.parametrize(("name", "actuator"), SIM_PLANTS, ids=[n for n, _ in SIM_PLANTS])
def test_a_function_plant_equal_to_a_builtin_plant_runs_its_trace(name, actuator, model,
                                                                  spline_model):
    """A free joint under a position loop that reverses (the friction state swings from
    −1 to +1): the function plant built from the plant's friction-free torque (its state
    held at 0), its seal-friction band and its hysteresis element runs the built-in
    plant's trace to 1e-12 (rad, bar, N·m; measured: bit for bit); the one without a
    stiffness function records the stiffness to 2e-5 N·m/rad (its finite difference)."""
    plant = actuator
    linear = isinstance(plant, recopt.VirtualSREC)
    if not linear and shutil.which("cc") is None:
        pytest.skip("the spline model's method='compiled' needs a C compiler (cc)")
    m, method = (model, "exact") if linear else (spline_model, "compiled")
    lo, hi = plant.theta_range
    mid, swing = 0.5 * (lo + hi), 0.18 * (hi - lo)
    options = dict(theta_range=plant.theta_range, band=_seal_band(plant),
                   hysteresis=plant.hysteresis, friction_velocity=plant.friction_velocity)
    exact = as_plant(_static_torque(plant), stiffness=plant.joint_stiffness, **options)
    by_difference = as_plant(_static_torque(plant), **options)

    def run(p):
        pi = PositionPI(lambda t: mid + swing * math.sin(2 * math.pi * 0.7 * t), 20.0)
        return simulate(p, recopt.Allocator(m, method=method), FreeLoad(mid), pi, 1.5,
                        seed=1)

    ref = run(plant)
    if plant.hysteresis is not None:
        assert np.nanmin(ref.slip) < -0.99 and np.nanmax(ref.slip) > 0.99
    for other, k_tol in ((run(exact), 1e-12), (run(by_difference), 2e-5)):
        for column in ("theta", "p1", "p2", "torque", "torque_measured"):
            np.testing.assert_allclose(getattr(other, column), getattr(ref, column),
                                       rtol=0, atol=1e-12, err_msg=column)
        np.testing.assert_array_equal(np.isnan(other.slip), np.isnan(ref.slip))
        np.testing.assert_allclose(other.slip, ref.slip, rtol=0, atol=1e-12)
        np.testing.assert_allclose(other.stiffness, ref.stiffness, rtol=0, atol=k_tol)


@pytest.mark.parametrize(("name", "actuator"), BUILTIN, ids=[n for n, _ in BUILTIN])
def test_the_finite_difference_stiffness_is_the_plants(name, actuator):
    """Over the whole range (ends included) and 0–6 bar, the default step's stiffness is
    the plant's analytic one to 2e-5 N·m/rad (measured largest: 8.9e-6 on festo-dmsp20's
    tabulated force map, 3.5e-7 on the sREC), and the torque function is never called
    outside the range."""
    plant = actuator
    lo, hi = plant.theta_range
    seen = []

    def torque(theta, p1, p2):
        seen.append((np.min(theta), np.max(theta)))
        return plant.joint_torque(theta, p1, p2)

    fp = FunctionPlant(torque, plant.theta_range)
    th = np.linspace(lo, hi, 201)[:, None, None]
    p = np.linspace(0.0, 6.0, 7)
    P1, P2 = p[None, :, None], p[None, None, :]
    np.testing.assert_allclose(fp.joint_stiffness(th, P1, P2), plant.joint_stiffness(th, P1, P2),
                               rtol=0, atol=2e-5)
    assert min(s[0] for s in seen) >= lo and max(s[1] for s in seen) <= hi
    for t in (lo, lo + 3e-6, hi - 3e-6, hi):  # scalars at the ends, within a step of them
        assert math.isclose(float(fp.joint_stiffness(t, 1.0, 2.0)),
                            float(plant.joint_stiffness(t, 1.0, 2.0)), abs_tol=2e-5)


# -- refused, with what is missing -------------------------------------------------------

def _run(plant, theta=0.3):
    model = recopt.RECModel([1.0], [1.0], [0.0], [0.0], (0.0, 0.8))
    return simulate(plant, recopt.Allocator(model), FixedLoad(theta), lambda t, th: (0.0, 1.0),
                    0.01)


class _Lacking:
    """Has theta_range and joint_torque, no joint_stiffness."""

    theta_range = (0.0, 0.8)

    def joint_torque(self, theta, p1, p2, theta_dot=0.0):
        return 0.0


def test_simulate_refuses_a_model_and_says_to_adapt_it(model):
    with pytest.raises(ArgumentTypeError, match=re.escape(
            "simulate needs a plant with theta_range, joint_torque(theta, p1, p2, theta_dot) "
            "and joint_stiffness(theta, p1, p2) (recopt.plant.Plant); RECModel has no "
            "'joint_torque', 'joint_stiffness'; it looks like a fitted model: make it a plant "
            "with recopt.plant.as_plant(model)")):
        _run(model)


def test_simulate_refuses_a_function_and_says_to_adapt_it():
    with pytest.raises(ArgumentTypeError, match=re.escape(
            "function has no 'theta_range', 'joint_torque', 'joint_stiffness'; for a torque "
            "function tau(theta, p1, p2) use recopt.plant.as_plant(tau, theta_range=(lo, hi))"
            )):
        _run(lambda theta, p1, p2: 0.0)


def test_simulate_names_the_missing_member():
    with pytest.raises(ArgumentTypeError, match=r"_Lacking has no 'joint_stiffness'$"):
        _run(_Lacking())


def test_simulate_refuses_a_member_that_is_not_a_method():
    plant = _Lacking()
    plant.joint_stiffness = 3.0
    with pytest.raises(ArgumentTypeError, match=re.escape(
            "simulate needs plant.joint_stiffness to be a method; _Lacking.joint_stiffness is "
            "a float")):
        _run(plant)


@pytest.mark.parametrize(("value", "message"), [
    (0.5, "simulate needs plant.theta_range to be two angles (low, high) in rad; "
          "_Lacking.theta_range is 0.5"),
    ((0.8, 0.0), "simulate needs plant.theta_range finite with low < high; "
                 "_Lacking.theta_range is (0.8, 0.0) rad"),
    ((0.0, math.inf), "_Lacking.theta_range is (0.0, inf) rad")])
def test_simulate_refuses_a_bad_range(value, message):
    plant = _Lacking()
    plant.joint_stiffness = lambda theta, p1, p2: 1.0
    plant.theta_range = value
    with pytest.raises(ConfigurationError, match=re.escape(message)):
        _run(plant)


def test_simulate_refuses_a_hysteresis_element_it_cannot_advance():
    plant = _Lacking()
    plant.joint_stiffness = lambda theta, p1, p2: 1.0
    plant.hysteresis = "maxwell"
    with pytest.raises(ArgumentTypeError, match=re.escape(
            "simulate: _Lacking.hysteresis must be None or a friction element such as "
            "recopt.plant.MaxwellSlip (with a state(theta) method); it is str")):
        _run(plant)
    plant.hysteresis = MaxwellSlip()  # its joint_torque takes no slip
    with pytest.raises(ArgumentTypeError, match=re.escape(
            "simulate: _Lacking has a hysteresis element, so its joint_torque must take the "
            "keyword slip (the element's state in [-1, 1]); joint_torque(theta, p1, p2, "
            "theta_dot=0.0) does not")):
        _run(plant)


def test_simulate_shows_the_first_call_that_fails():
    """A function of the wrong arity, a torque that is not a number or not finite: refused
    before the first period, with the call."""
    wrong_arity = as_plant(lambda theta, p: 0.0, theta_range=(0.0, 0.8))
    with pytest.raises(ArgumentTypeError, match=re.escape(
            "simulate: FunctionPlant.joint_torque(theta=0.3, p1=0.4, p2=0.4, theta_dot=0.0) "
            "failed: ")) as err:
        _run(wrong_arity)
    assert "positional argument" in str(err.value)
    with pytest.raises(ConfigurationError, match=re.escape(
            "simulate: FunctionPlant.joint_torque(theta=0.3, p1=0.4, p2=0.4, theta_dot=0.0) "
            "returned nan, not a finite number in N·m")):
        _run(as_plant(lambda theta, p1, p2: math.nan, theta_range=(0.0, 0.8)))
    plant = _Lacking()
    plant.joint_stiffness = lambda theta, p1, p2: "stiff"
    with pytest.raises(ArgumentTypeError, match=re.escape(
            "simulate: _Lacking.joint_stiffness(theta=0.3, p1=0.4, p2=0.4) returned 'stiff', "
            "not a number in N·m/rad")):
        _run(plant)


def test_a_model_outside_its_range_says_so(model):
    """The model's own range check, before the first period: the fixed lever at 50° is
    outside the fitted 0–45°."""
    with pytest.raises(recopt.OutOfRangeError, match=r"theta = 0\.87\d* rad \(50 deg\) is "
                       r"outside the model's valid range"):
        simulate(as_plant(model), recopt.Allocator(model), FixedLoad(50 * DEG),
                 lambda t, th: (0.0, 30.0), 0.01)


class _TorqueOnly:
    def torque(self, theta, p1, p2):
        return 0.0


class _BandWithoutBranch:
    """Says it has a band but its torque takes no branch."""

    theta_range = (0.0, 0.8)
    has_band = True

    def torque(self, theta, p1, p2):
        return 0.0

    def stiffness(self, theta, p1, p2):
        return 1.0


@pytest.mark.parametrize(("make", "error", "message"), [
    (lambda m, s: as_plant(object()), ArgumentTypeError,
     "as_plant needs a fitted model (theta_range, torque, stiffness), a torque function "
     "torque(theta, p1, p2) or a plant (theta_range, joint_torque, joint_stiffness); object "
     "is not callable and has none of these members"),
    (lambda m, s: as_plant(_TorqueOnly()), ArgumentTypeError,
     "ModelPlant needs a fitted model with theta_range, torque(theta, p1, p2) and "
     "stiffness(theta, p1, p2) (an RECModel or SplineModel); _TorqueOnly has no "
     "'theta_range', 'stiffness'"),
    (lambda m, s: as_plant(_BandWithoutBranch()), ArgumentTypeError,
     "ModelPlant: _BandWithoutBranch has a hysteresis band, so its torque must take the "
     "keyword branch"),
    (lambda m, s: as_plant(lambda th, p1, p2: 0.0), ConfigurationError,
     "as_plant(torque_function) needs theta_range=(low, high) in rad"),
    (lambda m, s: as_plant(m, theta_range=(0, 1)), ConfigurationError,
     "as_plant got unknown option(s) ['theta_range'] for a model (ModelPlant); known: "
     "['hysteresis', 'friction_velocity']"),
    (lambda m, s: as_plant(lambda th, p1, p2: 0.0, theta_range=(0, 1), stifness=None),
     ConfigurationError, "as_plant got unknown option(s) ['stifness'] for a function "
     "(FunctionPlant); known: ['theta_range', 'stiffness', 'band', 'hysteresis', "
     "'friction_velocity', 'stiffness_step']"),
    (lambda m, s: as_plant(recopt.virtual_srec(), hysteresis=None), ConfigurationError,
     "as_plant: VirtualSREC is already a plant; the options ['hysteresis'] apply to models "
     "and functions"),
    (lambda m, s: as_plant(m, hysteresis=MaxwellSlip()), ConfigurationError,
     "ModelPlant.hysteresis scales a friction band, but the model has no hysteresis band "
     "(fit it with recopt.fit(..., hysteresis=True))"),
    (lambda m, s: as_plant(s, hysteresis=MaxwellSlip()), ConfigurationError,
     "ModelPlant.hysteresis scales a friction band, but the model has no hysteresis band"),
    (lambda m, s: as_plant(m, hysteresis=0.5), ConfigurationError,
     "ModelPlant.hysteresis must be a MaxwellSlip or None, got 0.5"),
    (lambda m, s: as_plant(m, friction_velocity=0.0), ConfigurationError,
     "ModelPlant.friction_velocity must be a positive number of rad/s, got 0.0"),
    (lambda m, s: FunctionPlant(lambda th, p1, p2: 0.0, (0.0, 1.0),
                                hysteresis=MaxwellSlip()), ConfigurationError,
     "FunctionPlant.hysteresis scales a friction band, but give the friction band it "
     "scales: band=H(theta, p1, p2) in N·m"),
    (lambda m, s: FunctionPlant(3.0, (0.0, 1.0)), ArgumentTypeError,
     "FunctionPlant.torque must be a function of (theta, p1, p2); got float"),
    (lambda m, s: FunctionPlant(lambda th, p1, p2: 0.0, (0.0, 1.0), stiffness=2.0),
     ArgumentTypeError, "FunctionPlant.stiffness must be a function of (theta, p1, p2); "
     "got float"),
    (lambda m, s: FunctionPlant(lambda th, p1, p2: 0.0, (1.0, 0.0)), ConfigurationError,
     "FunctionPlant.theta_range must be finite with low < high, got (1.0, 0.0) rad"),
    (lambda m, s: FunctionPlant(lambda th, p1, p2: 0.0, "0..1"), ConfigurationError,
     "FunctionPlant.theta_range must be two angles (low, high) in rad, got '0..1'"),
    (lambda m, s: FunctionPlant(lambda th, p1, p2: 0.0, (0.0, 1.0), stiffness_step=0.6),
     ConfigurationError, "FunctionPlant.stiffness_step must be positive and less than half "
     "the range (0.5 rad), got 0.6 rad"),
    (lambda m, s: FunctionPlant(lambda th, p1, p2: 0.0, (0.0, 1.0), stiffness_step=0.0),
     ConfigurationError, "FunctionPlant.stiffness_step must be positive"),
])
def test_the_adapters_refuse_with_what_is_wrong(make, error, message, model, spline_model):
    with pytest.raises(error, match="^" + re.escape(message)):
        make(model, spline_model)


def test_the_rig_refuses_a_plant_it_cannot_measure(model):
    """An adapted model is a plant for the simulator, not one the rig can read chamber by
    chamber."""
    with pytest.raises(ArgumentTypeError, match=re.escape(
            "VirtualRig needs a plant it can measure chamber by chamber, with "
            "chamber_torque(chamber, theta, pressure, theta_dot) (recopt.plant.RigPlant); "
            "ModelPlant has no 'chamber_torque'")):
        recopt.VirtualRig(as_plant(model))
    with pytest.raises(ArgumentTypeError, match=r"^VirtualRig needs a plant with theta_range"):
        recopt.VirtualRig(model)
