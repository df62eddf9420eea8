"""The control loop: demands → allocator → valves → plant (→ load) at a fixed rate."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..allocation import Allocator
from ..allocation.observer import HysteresisObserver
from ..plant import Plant
from ..plant._protocol import check_plant_call, require_plant
from ..pneumatics import MassFlowValve, ProportionalValve, ValveState
from ._components import DrivenLoad, FixedLoad, FreeLoad

__all__ = ["Trace", "simulate"]

Demand = Callable[[float, float], tuple[float, float]]  # (t, θ_measured) -> (τ_d, K_d)


@dataclass
class Trace:
    """Time series of one simulation (SI units, bar). ``status`` holds Status codes."""

    t: np.ndarray
    theta: np.ndarray
    tau_d: np.ndarray
    k_d: np.ndarray
    p1_cmd: np.ndarray
    p2_cmd: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    torque: np.ndarray
    torque_measured: np.ndarray
    stiffness: np.ndarray
    status: np.ndarray
    branch: np.ndarray
    slip: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    def columns(self) -> dict[str, np.ndarray]:
        """The series by CSV column name (with units)."""
        return {"t_s": self.t, "theta_rad": self.theta, "tau_d_nm": self.tau_d,
                "k_d_nm_per_rad": self.k_d, "p1_cmd_bar": self.p1_cmd,
                "p2_cmd_bar": self.p2_cmd, "p1_bar": self.p1, "p2_bar": self.p2,
                "torque_nm": self.torque, "torque_measured_nm": self.torque_measured,
                "stiffness_nm_per_rad": self.stiffness, "status": self.status,
                "branch": self.branch, "slip": self.slip}


def simulate(plant: Plant, allocator: Allocator, load: FixedLoad | DrivenLoad | FreeLoad,
             demand: Demand, duration: float, rate: float = 1000.0,
             valve: ProportionalValve | MassFlowValve | None = None, seed: int = 0,
             p_start: tuple[float, float] = (0.4, 0.4),
             observer: HysteresisObserver | None = None) -> Trace:
    """Run the closed loop and record it.

    Each control period: read the sensors (angle, pressures), ask ``demand(t, θ)`` for
    (τ_d N·m, K_d N·m/rad) — an outer loop such as a position controller can live there —,
    with an ``observer`` turn the measured angle into the friction branch z, allocate
    (against branch z), command the valves; then advance valves and load by one period.
    A plant with a ``hysteresis`` element (:class:`~recopt.plant.MaxwellSlip`) carries its
    friction state through the run (relaxed at the start, s = 0), advanced by every change
    of the true angle; ``slip`` records it. ``stiffness`` is the plant's true static
    stiffness at the actual pressures and angle. Deterministic for a given ``seed``.

    The plant is checked before the first period: it must be a
    :class:`~recopt.plant.Plant` (``theta_range``, ``joint_torque``, ``joint_stiffness``;
    with a ``hysteresis`` element a ``joint_torque`` that takes ``slip``), and one call of
    each method at the starting state must return a finite number.

    Parameters
    ----------
    plant : Plant
        The actuator: a built-in one (:func:`recopt.virtual_srec`,
        :func:`recopt.virtual_muscle_pair`, …) or your own fitted model or torque function
        made a plant by :func:`recopt.as_plant`.
    allocator : Allocator
        Any method; called once per period with the measured angle.
    load : FixedLoad, DrivenLoad or FreeLoad
    demand : callable
        ``demand(t, theta_measured) -> (tau_d, K_d)``.
    duration : float
        Simulated time, s.
    rate : float
        Control rate, Hz (default 1 kHz).
    valve : ProportionalValve or MassFlowValve, optional
        The valve model of both chambers (default: ``ProportionalValve()``, the VPPM
        preset with its dead band and hysteresis, the rig's valve too). Each chamber
        carries its own valve state, at rest at its starting pressure.
    seed : int
        Sensor-noise seed.
    p_start : (float, float)
        Initial chamber pressures, bar.
    observer : HysteresisObserver, optional
        Hysteresis compensation: its branch (recorded as ``branch``) goes to every
        allocation; without it the allocator gets the centre model (branch 0). It is reset
        at the start of the run.

    Raises
    ------
    ArgumentTypeError
        ``plant`` is not a Plant (the message names what it lacks and, for a fitted model
        or a function, says to use :func:`recopt.as_plant`), or a call of it at the
        starting state fails on its arguments.
    ConfigurationError
        The plant's ``theta_range`` is not two angles low < high, or its torque or
        stiffness at the starting state is not finite.
    """
    require_plant(plant, "simulate")
    valve = valve or ProportionalValve()
    rng = np.random.default_rng(seed)
    dt = 1.0 / rate
    n = round(duration * rate)
    record = _Record(n)
    state = _initial_state(plant, load, p_start, valve)
    check_plant_call(plant, state.theta, state.p1, state.p2, state.slip, "simulate")
    if observer is not None:
        observer.reset()
    angle_noise = getattr(load, "angle_noise", 0.0)
    for i in range(n):
        t = i * dt
        theta_next = None
        if isinstance(load, DrivenLoad):  # the velocity over the period to come
            theta_next = float(load.theta_of_t(t + dt))
            state.omega = (theta_next - state.theta) / dt
        theta_meas, p_meas = _read_sensors(rng, state, angle_noise, valve.sensor_noise)
        tau_d, k_d = demand(t, theta_meas)
        z = 0.0 if observer is None else observer.update(theta_meas)
        res = allocator.allocate(theta_meas, tau_d, k_d, p_prev=p_meas, branch=z)
        torque = _torque(plant, state.theta, state.p1, state.p2, state.omega, state.slip)
        noise_t = 0.0 if isinstance(load, FreeLoad) else load.torque_noise
        torque_measured = torque + (rng.normal(0.0, noise_t) if noise_t else 0.0)
        record.period(i, t, state, tau_d, k_d, res, z, torque, torque_measured,
                      float(plant.joint_stiffness(state.theta, state.p1, state.p2)))
        if isinstance(load, FreeLoad):
            _advance_free(plant, load, valve, state, res.p1, res.p2, t, dt)
        else:
            _advance_prescribed(valve, state, res.p1, res.p2, dt, theta_next)
    return record.trace(meta={
        "rate_hz": rate, "duration_s": duration, "method": allocator.method, "seed": seed,
        "load": type(load).__name__, "compensated": observer is not None,
        "p_min_bar": allocator.settings.p_min, "p_max_bar": allocator.settings.p_max})


@dataclass
class _State:
    """What the loop carries from one period to the next: the true angle (rad) and angular
    velocity (rad/s), the chamber pressures (bar), the friction state (None for a plant
    without a ``hysteresis`` element) with its value ``slip``, and each chamber's valve
    state (``v1``, ``v2``)."""

    theta: float
    omega: float
    p1: float
    p2: float
    friction: Any
    slip: float | None
    v1: ValveState
    v2: ValveState


def _initial_state(plant: Plant, load: FixedLoad | DrivenLoad | FreeLoad,
                   p_start: tuple[float, float],
                   valve: ProportionalValve | MassFlowValve) -> _State:
    """At rest at the load's starting angle, the friction relaxed there, each valve at rest
    at its chamber's starting pressure."""
    p1, p2 = p_start
    if isinstance(load, FreeLoad):
        theta = load.theta0
    elif isinstance(load, FixedLoad):
        theta = load.theta
    else:
        theta = float(load.theta_of_t(0.0))
    hysteresis = getattr(plant, "hysteresis", None)
    friction = None if hysteresis is None else hysteresis.state(theta)
    slip = None if friction is None else friction.value
    return _State(theta, 0.0, p1, p2, friction, slip, valve.state(p1), valve.state(p2))


def _read_sensors(rng: np.random.Generator, state: _State, angle_noise: float,
                  pressure_noise: float) -> tuple[float, tuple[float, float]]:
    """The measured angle (rad) and chamber pressures (bar), each with its sensor's noise
    (drawn in this order: angle, p1, p2)."""
    theta_meas = state.theta + rng.normal(0.0, angle_noise) if angle_noise else state.theta
    p_meas = (state.p1 + rng.normal(0.0, pressure_noise),
              state.p2 + rng.normal(0.0, pressure_noise))
    return theta_meas, p_meas


def _advance_free(plant: Plant, load: FreeLoad, valve: ProportionalValve | MassFlowValve,
                  state: _State, p1_cmd: float, p2_cmd: float, t: float, dt: float) -> None:
    """One period of a free joint: valves and joint dynamics in ``load.substeps`` explicit
    steps, the joint stopped at the plant's mechanical end stops."""
    h = dt / load.substeps
    for k in range(load.substeps):
        a1 = valve.step(state.p1, p1_cmd, h, state.v1)
        a2 = valve.step(state.p2, p2_cmd, h, state.v2)
        state.p1, state.p2 = a1, a2
        ext = load.external_torque(t + k * h) if load.external_torque else 0.0
        acc = (_torque(plant, state.theta, state.p1, state.p2, state.omega, state.slip)
               - load.damping * state.omega + ext) / load.inertia
        state.omega += h * acc
        state.theta += h * state.omega
        lo, hi = plant.theta_range
        if state.theta < lo or state.theta > hi:  # the mechanical end stops
            state.theta = min(max(state.theta, lo), hi)
            state.omega = 0.0
        if state.friction is not None:
            state.slip = state.friction.update(state.theta)


def _advance_prescribed(valve: ProportionalValve | MassFlowValve, state: _State,
                        p1_cmd: float, p2_cmd: float, dt: float,
                        theta_next: float | None) -> None:
    """One period of a fixed or driven joint: the valves, and a driven joint moved to
    ``theta_next`` (None for a fixed one)."""
    state.p1 = valve.step(state.p1, p1_cmd, dt, state.v1)
    state.p2 = valve.step(state.p2, p2_cmd, dt, state.v2)
    if theta_next is not None:
        state.theta = theta_next
        if state.friction is not None:
            state.slip = state.friction.update(state.theta)


class _Record:
    """The :class:`Trace` arrays of ``n`` periods, filled one period at a time."""

    def __init__(self, n: int) -> None:
        self.out = {k: np.empty(n) for k in ("t", "theta", "tau_d", "k_d", "p1_cmd",
                                             "p2_cmd", "p1", "p2", "torque",
                                             "torque_measured", "stiffness")}
        self.status = np.empty(n, dtype=np.int64)
        self.branch = np.zeros(n)
        self.slip = np.zeros(n)

    def period(self, i: int, t: float, state: _State, tau_d: float, k_d: float, res: Any,
               z: float, torque: float, torque_measured: float, stiffness: float) -> None:
        """Period ``i`` at time ``t``: the state at its start, the demand, the allocation
        ``res`` against branch ``z``, and the plant's torque and stiffness."""
        out = self.out
        self.branch[i] = z
        self.slip[i] = math.nan if state.slip is None else state.slip
        out["t"][i] = t
        out["theta"][i] = state.theta
        out["tau_d"][i] = tau_d
        out["k_d"][i] = k_d
        out["p1_cmd"][i] = res.p1
        out["p2_cmd"][i] = res.p2
        out["p1"][i] = state.p1
        out["p2"][i] = state.p2
        out["torque"][i] = torque
        out["torque_measured"][i] = torque_measured
        out["stiffness"][i] = stiffness
        self.status[i] = int(res.status)

    def trace(self, meta: dict[str, Any]) -> Trace:
        """The recorded run as a :class:`Trace`."""
        return Trace(**self.out, status=self.status, branch=self.branch, slip=self.slip,
                     meta=meta)


def _torque(plant: Plant, theta: float, p1: float, p2: float, omega: float,
            slip: float | None) -> float:
    """The plant's joint torque, with its friction state if it has one (a plant without a
    ``hysteresis`` element is called with the Plant protocol's arguments only)."""
    if slip is None:
        return float(plant.joint_torque(theta, p1, p2, omega))
    return float(plant.joint_torque(theta, p1, p2, omega, slip=slip))  # type: ignore[call-arg]
