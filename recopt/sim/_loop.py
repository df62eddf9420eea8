"""The control loop: demands → allocator → valves → plant (→ load) at a fixed rate."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..allocation import Allocator
from ..allocation.observer import HysteresisObserver
from ._components import DrivenLoad, FixedLoad, FreeLoad, MassFlowValve, ProportionalValve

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


def simulate(plant: Any, allocator: Allocator, load: FixedLoad | DrivenLoad | FreeLoad,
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

    Parameters
    ----------
    plant : Plant
        E.g. :func:`recopt.virtual_srec`; needs ``joint_torque`` and ``joint_stiffness``.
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
        The valve model of both chambers (default: a proportional pressure valve).
    seed : int
        Sensor-noise seed.
    p_start : (float, float)
        Initial chamber pressures, bar.
    observer : HysteresisObserver, optional
        Hysteresis compensation: its branch (recorded as ``branch``) goes to every
        allocation; without it the allocator gets the centre model (branch 0). It is reset
        at the start of the run.
    """
    valve = valve or ProportionalValve()
    rng = np.random.default_rng(seed)
    dt = 1.0 / rate
    n = round(duration * rate)
    out = {k: np.empty(n) for k in ("t", "theta", "tau_d", "k_d", "p1_cmd", "p2_cmd", "p1",
                                   "p2", "torque", "torque_measured", "stiffness")}
    status = np.empty(n, dtype=np.int64)
    branch = np.zeros(n)
    slips = np.zeros(n)
    p1, p2 = p_start
    if isinstance(load, FreeLoad):
        theta, omega = load.theta0, 0.0
    elif isinstance(load, FixedLoad):
        theta, omega = load.theta, 0.0
    else:
        theta, omega = float(load.theta_of_t(0.0)), 0.0
    noise_p = valve.sensor_noise
    hysteresis = getattr(plant, "hysteresis", None)
    friction = None if hysteresis is None else hysteresis.state(theta)
    slip = None if friction is None else friction.value
    if observer is not None:
        observer.reset()
    angle_noise = getattr(load, "angle_noise", 0.0)
    for i in range(n):
        t = i * dt
        if isinstance(load, DrivenLoad):
            theta_next = float(load.theta_of_t(t + dt))
            omega = (theta_next - theta) / dt
        theta_meas = theta + rng.normal(0.0, angle_noise) if angle_noise else theta
        p_meas = (p1 + rng.normal(0.0, noise_p), p2 + rng.normal(0.0, noise_p))
        tau_d, k_d = demand(t, theta_meas)
        z = 0.0 if observer is None else observer.update(theta_meas)
        res = allocator.allocate(theta_meas, tau_d, k_d, p_prev=p_meas, branch=z)
        torque = _torque(plant, theta, p1, p2, omega, slip)
        branch[i] = z
        slips[i] = math.nan if slip is None else slip
        out["t"][i] = t
        out["theta"][i] = theta
        out["tau_d"][i] = tau_d
        out["k_d"][i] = k_d
        out["p1_cmd"][i] = res.p1
        out["p2_cmd"][i] = res.p2
        out["p1"][i] = p1
        out["p2"][i] = p2
        out["torque"][i] = torque
        noise_t = 0.0 if isinstance(load, FreeLoad) else load.torque_noise
        out["torque_measured"][i] = torque + (rng.normal(0.0, noise_t) if noise_t else 0.0)
        out["stiffness"][i] = float(plant.joint_stiffness(theta, p1, p2))
        status[i] = int(res.status)
        # advance one period
        if isinstance(load, FreeLoad):
            h = dt / load.substeps
            for k in range(load.substeps):
                a1 = valve.step(p1, res.p1, h)
                a2 = valve.step(p2, res.p2, h)
                p1, p2 = a1, a2
                ext = load.external_torque(t + k * h) if load.external_torque else 0.0
                acc = (_torque(plant, theta, p1, p2, omega, slip) - load.damping * omega
                       + ext) / load.inertia
                omega += h * acc
                theta += h * omega
                lo, hi = plant.theta_range
                if theta < lo or theta > hi:  # the mechanical end stops
                    theta = min(max(theta, lo), hi)
                    omega = 0.0
                if friction is not None:
                    slip = friction.update(theta)
        else:
            p1 = valve.step(p1, res.p1, dt)
            p2 = valve.step(p2, res.p2, dt)
            if isinstance(load, DrivenLoad):
                theta = theta_next
                if friction is not None:
                    slip = friction.update(theta)
    return Trace(**out, status=status, branch=branch, slip=slips, meta={
        "rate_hz": rate, "duration_s": duration, "method": allocator.method, "seed": seed,
        "load": type(load).__name__, "compensated": observer is not None,
        "p_min_bar": allocator.settings.p_min, "p_max_bar": allocator.settings.p_max})


def _torque(plant: Any, theta: float, p1: float, p2: float, omega: float,
            slip: float | None) -> float:
    """The plant's joint torque, with its friction state if it has one (a plant without a
    ``hysteresis`` element is called with the Plant protocol's arguments only)."""
    if slip is None:
        return float(plant.joint_torque(theta, p1, p2, omega))
    return float(plant.joint_torque(theta, p1, p2, omega, slip=slip))
