"""VirtualRig: the seed's automated torque-map measurement protocol (§2.1, Fig. 5)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np
from numpy.typing import ArrayLike

from ..data import TorqueMap
from ..errors import ConfigurationError
from ..pneumatics import MassFlowValve, ProportionalValve, ValveState
from ._protocol import RigPlant, require_plant

__all__ = ["JointMeasurement", "ReversalMeasurement", "RigMeasurement", "RigProtocol",
           "VirtualRig"]


@dataclass(frozen=True)
class RigProtocol:
    """Settings of the torque-map measurement, in SI units and bar.

    Parameters
    ----------
    theta_start, theta_stop : float
        First and last angle of the up sweep in rad (default 0–45°).
    theta_step : float
        Angle resolution δθ in rad (default 2.5°, as in the seed).
    pressure_start, pressure_stop : float
        Lowest and highest chamber pressure in bar (default 0–6 bar).
    pressure_step : float
        Pressure resolution δp in bar (default 1 bar, as in the seed).
    pressure_from : {"low", "high"}
        Whether each angle's pressure staircase starts at the lowest or the highest pressure.
    first_sweep : {"up", "down"}
        Whether the increasing-angle sweep is measured first.
    valve : ProportionalValve or MassFlowValve
        The valve of each chamber (default: ``ProportionalValve()``, the VPPM preset —
        the seed's rig and controller used the same FESTO VPPM-6L regulators, §4 — with
        its dead band and hysteresis, the valve :func:`recopt.sim.simulate` uses too). Its
        supply must reach ``pressure_stop``. The rig steps it at ``sample_rate``; each
        chamber keeps its valve state through a measurement. (Replaces the former
        ``valve_time_constant``, an analytic first-order lag of 0.25 s.)
    sample_rate : float
        Rate at which the rig samples torque and pressure, Hz.
    torque_noise : float
        Standard deviation of the torque sensor noise, N·m.
    pressure_noise : float
        Standard deviation of the pressure sensor noise, bar.
    torque_tolerance : float
        Half-width of the steady-state band for torque, N·m.
    pressure_tolerance : float
        Half-width of the steady-state band for pressure, bar.
    settle_time : float
        Time both signals must stay inside their bands before a capture, s (seed: 5 s).
    timeout : float
        Longest wait for steady state at one point, s.
    motor_speed : float
        Speed of the rig motor between angles, rad/s.
    vent_pressure : float
        Pressure below which a venting chamber counts as empty, bar.
    """

    theta_start: float = 0.0
    theta_stop: float = math.radians(45.0)
    theta_step: float = math.radians(2.5)
    pressure_start: float = 0.0
    pressure_stop: float = 6.0
    pressure_step: float = 1.0
    pressure_from: str = "low"
    first_sweep: str = "up"
    valve: ProportionalValve | MassFlowValve = field(default_factory=ProportionalValve)
    sample_rate: float = 50.0
    torque_noise: float = 0.03
    pressure_noise: float = 0.004
    torque_tolerance: float = 0.15
    pressure_tolerance: float = 0.02
    settle_time: float = 5.0
    timeout: float = 60.0
    motor_speed: float = math.radians(5.0)
    vent_pressure: float = 0.01

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise ConfigurationError(f"RigProtocol.{f.name} must be finite, got {v!r}")
        if self.pressure_from not in ("low", "high"):
            raise ConfigurationError(
                f"RigProtocol.pressure_from must be 'low' or 'high', got {self.pressure_from!r}"
            )
        if self.first_sweep not in ("up", "down"):
            raise ConfigurationError(
                f"RigProtocol.first_sweep must be 'up' or 'down', got {self.first_sweep!r}"
            )
        if not isinstance(self.valve, (ProportionalValve, MassFlowValve)):
            raise ConfigurationError(
                "RigProtocol.valve must be a ProportionalValve or MassFlowValve, got "
                f"{type(self.valve).__name__}")
        for name in ("theta_step", "pressure_step", "sample_rate",
                     "settle_time", "motor_speed", "vent_pressure"):
            if not getattr(self, name) > 0:
                raise ConfigurationError(
                    f"RigProtocol.{name} must be positive, got {getattr(self, name)!r}"
                )
        if not self.theta_stop > self.theta_start:
            raise ConfigurationError("RigProtocol needs theta_stop > theta_start")
        if not self.pressure_stop > self.pressure_start >= 0:
            raise ConfigurationError("RigProtocol needs pressure_stop > pressure_start >= 0")
        if self.pressure_stop > self.valve.supply:
            raise ConfigurationError(
                f"RigProtocol.pressure_stop ({self.pressure_stop!r} bar) exceeds the valve's "
                f"supply ({self.valve.supply!r} bar)")
        if self.timeout < self.settle_time:
            raise ConfigurationError("RigProtocol.timeout must be at least settle_time")
        for name in ("torque_noise", "pressure_noise", "torque_tolerance", "pressure_tolerance"):
            if getattr(self, name) < 0:
                raise ConfigurationError(f"RigProtocol.{name} must be >= 0")

    def angles(self) -> np.ndarray:
        """Angles of the up sweep, rad (θ₁ … θₘ; the last one is θ_stop when it fits)."""
        n = math.floor((self.theta_stop - self.theta_start) / self.theta_step + 1e-9)
        return self.theta_start + self.theta_step * np.arange(n + 1)

    def pressures(self) -> np.ndarray:
        """The pressure staircase at each angle, bar, in measurement order."""
        n = math.floor((self.pressure_stop - self.pressure_start) / self.pressure_step
                           + 1e-9)
        p = self.pressure_start + self.pressure_step * np.arange(n + 1)
        return p if self.pressure_from == "low" else p[::-1]


@dataclass(frozen=True)
class RigMeasurement:
    """What the torque-map protocol returns.

    Attributes
    ----------
    torque_map : TorqueMap
        The captures, with ``sweep`` set and extra columns ``time_s`` (capture time),
        ``settle_s`` (time from set point to capture) and ``pressure_measured_bar`` (the
        pressure sensor's mean over the capture window).
    duration : float
        Simulated duration of the whole protocol, s.
    """

    torque_map: TorqueMap
    duration: float


@dataclass(frozen=True)
class JointMeasurement:
    """Joint torque measured with both chambers pressurised (for model validation).

    Attributes
    ----------
    theta, p1, p2 : ndarray
        Angle (rad) and chamber pressures (bar) of each point.
    torque_up, torque_down : ndarray
        Steady-state joint torque reached with increasing / decreasing angle, N·m.
    """

    theta: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    torque_up: np.ndarray
    torque_down: np.ndarray

    @property
    def torque(self) -> np.ndarray:
        """Sweep-averaged joint torque in N·m (friction cancels)."""
        return 0.5 * (self.torque_up + self.torque_down)


@dataclass(frozen=True)
class ReversalMeasurement:
    """Joint torque after a reversal of the motion, at fixed chamber pressures: the
    presliding curve a hysteresis observer's width is fitted to
    (:meth:`recopt.HysteresisObserver.fit`).

    Attributes
    ----------
    theta : ndarray
        Angles of the captures in rad, in measurement order: increasing from the reversal
        point ``theta[0]``, which the joint reached sliding down.
    torque : ndarray
        Steady-state joint torque at each angle, N·m.
    p1, p2 : float
        The chamber pressures held throughout, bar.
    """

    theta: np.ndarray
    torque: np.ndarray
    p1: float
    p2: float


class VirtualRig:
    """A simulated automated test rig running the seed's measurement protocol on a plant.

    At each angle of a sweep the motor moves the actuator there and brakes; one chamber's
    pressure is stepped through the staircase with the other chamber vented; at each step
    the rig waits until torque and pressure have stayed inside their tolerance bands for
    ``settle_time`` (the protocol's valve, ``RigProtocol.valve``, is stepped toward the
    set point, with its lag, dead band and hysteresis; the sensors are noisy) and
    captures the mean over that window; then it vents the chamber and moves on. The map
    records the set pressure in ``pressure`` and the sensor's reading in
    ``pressure_measured_bar``: a regulator with a dead band and hysteresis leaves the
    chamber slightly off its set point (below it on a rising staircase). Both chambers
    are measured with increasing and then decreasing angle (or the other way round).
    Friction is held in the direction of the last motion.

    Parameters
    ----------
    plant : RigPlant
        The actuator, e.g. :func:`recopt.virtual_srec`.
    protocol : RigProtocol, optional
        Measurement settings; defaults to the seed's (2.5°, 1 bar, 0–6 bar).
    seed : int
        Seed of the sensor noise. Every measurement draws fresh noise from the rig's own
        generator, as a real rig would; two rigs with the same seed that are asked the same
        things in the same order return the same data.
    """

    def __init__(self, plant: RigPlant, protocol: RigProtocol | None = None,
                 seed: int = 0) -> None:
        require_plant(plant, "VirtualRig", rig=True)
        self.plant = plant
        self.protocol = protocol or RigProtocol()
        self.seed = seed
        self._rng = np.random.default_rng(seed)
        lo, hi = plant.theta_range
        pr = self.protocol
        if pr.theta_start < lo - 1e-12 or pr.theta_stop > hi + 1e-12:
            raise ConfigurationError(
                f"rig angles {math.degrees(pr.theta_start):g}..{math.degrees(pr.theta_stop):g} "
                f"deg leave the plant's range {math.degrees(lo):g}..{math.degrees(hi):g} deg"
            )

    # -- one steady-state capture ----------------------------------------------------------
    def _settle(
        self, rng: np.random.Generator, torque_of: object, p_from: np.ndarray,
        p_to: np.ndarray, valves: tuple[ValveState, ValveState]
    ) -> tuple[float, np.ndarray, float, np.ndarray]:
        """Step the valves from ``p_from`` toward ``p_to`` and wait for steady state.

        Returns the mean torque and pressures over the settled window, the settle time and
        the true pressures at the capture (bar). ``valves`` (one state per chamber) are
        advanced in place.
        """
        pr = self.protocol
        n = math.ceil(pr.timeout * pr.sample_rate) + 1
        w = max(1, round(pr.settle_time * pr.sample_rate))
        t = np.arange(n) / pr.sample_rate
        p_true = _valve_path(pr.valve, valves, p_from, p_to, 1.0 / pr.sample_rate, n)
        torque = torque_of(p_true[:, 0], p_true[:, 1])  # type: ignore[operator]
        torque = torque + rng.normal(0.0, pr.torque_noise, n)
        p_meas = p_true + rng.normal(0.0, pr.pressure_noise, p_true.shape)
        ok = _in_band(torque, w, pr.torque_tolerance)
        for k in range(2):
            ok &= _in_band(p_meas[:, k], w, pr.pressure_tolerance)
        hits = np.flatnonzero(ok)
        if hits.size == 0:
            raise ConfigurationError(
                f"the rig found no steady state within {pr.timeout:g} s; the tolerance bands "
                f"(±{pr.torque_tolerance:g} N·m, ±{pr.pressure_tolerance:g} bar) are too tight "
                f"for the sensor noise ({pr.torque_noise:g} N·m, {pr.pressure_noise:g} bar)"
            )
        end = int(hits[0])
        window = slice(end - w + 1, end + 1)
        return (float(torque[window].mean()), p_meas[window].mean(axis=0), float(t[end]),
                p_true[end].copy())

    def _vent_time(self, p: np.ndarray, valves: tuple[ValveState, ValveState]) -> float:
        """Time (s) the valves take to vent both chambers from ``p`` (bar) to below the
        protocol's ``vent_pressure``, stepped at its sample rate (at most ``timeout``)."""
        pr = self.protocol
        dt = 1.0 / pr.sample_rate
        a, b = float(p[0]), float(p[1])
        steps = 0
        while max(a, b) > pr.vent_pressure and steps * dt < pr.timeout:
            a = pr.valve.step(a, 0.0, dt, valves[0])
            b = pr.valve.step(b, 0.0, dt, valves[1])
            steps += 1
        return steps * dt

    # -- the torque-map protocol ---------------------------------------------------------
    def measure(self) -> RigMeasurement:
        """Run the single-chamber protocol for both chambers and both sweep directions.

        Returns
        -------
        RigMeasurement
            The torque map (with ``sweep`` column) and the simulated protocol time in s.
        """
        pr = self.protocol
        rng = self._rng
        angles = pr.angles()
        pressures = pr.pressures()
        sweeps = ("up", "down") if pr.first_sweep == "up" else ("down", "up")
        keys = ("chamber", "theta", "pressure", "torque", "sweep", "time", "settle", "p_meas")
        rows: dict[str, list] = {k: [] for k in keys}
        clock = 0.0
        position = angles[0] if sweeps[0] == "up" else angles[-1]
        vent = np.zeros(2)
        valves = (pr.valve.state(0.0), pr.valve.state(0.0))
        for chamber in (1, 2):
            for sweep in sweeps:
                direction = 1.0 if sweep == "up" else -1.0
                order = angles if sweep == "up" else angles[::-1]
                for theta in order:
                    clock += abs(theta - position) / pr.motor_speed
                    position = theta
                    theta_dot = direction * pr.motor_speed

                    def torque_of(p1: ArrayLike, p2: ArrayLike, theta: float = theta,
                                  theta_dot: float = theta_dot,
                                  chamber: int = chamber) -> np.ndarray:
                        p = p2 if chamber == 2 else p1
                        return self.plant.chamber_torque(chamber, theta, p, theta_dot)

                    p_now = vent.copy()
                    for p_set in pressures:
                        target = np.array([p_set, 0.0] if chamber == 1 else [0.0, p_set])
                        tq, p_meas, settle, p_now = self._settle(rng, torque_of, p_now,
                                                                 target, valves)
                        clock += settle
                        rows["chamber"].append(chamber)
                        rows["theta"].append(theta)
                        rows["pressure"].append(p_set)
                        rows["torque"].append(tq)
                        rows["sweep"].append(sweep)
                        rows["time"].append(clock)
                        rows["settle"].append(settle)
                        rows["p_meas"].append(p_meas[chamber - 1])
                    # vent before moving to the next angle
                    clock += self._vent_time(p_now, valves)
        tm = TorqueMap(
            rows["chamber"], rows["theta"], rows["pressure"], rows["torque"],
            sweep=rows["sweep"],
            extra={"time_s": [f"{v:.2f}" for v in rows["time"]],
                   "settle_s": [f"{v:.2f}" for v in rows["settle"]],
                   "pressure_measured_bar": [f"{v:.4f}" for v in rows["p_meas"]]},
            source="VirtualRig",
        )
        return RigMeasurement(tm, clock)

    # -- both chambers pressurised, for validation -----------------------------------------
    def measure_joint(
        self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike
    ) -> JointMeasurement:
        """Measure the joint torque with both chambers pressurised, in both directions.

        Each point is approached once with increasing and once with decreasing angle and
        captured in steady state with the same valve, noise and tolerance model as
        :meth:`measure`.

        Parameters
        ----------
        theta : array_like
            Joint angles in rad.
        p1, p2 : array_like
            Chamber pressures in bar; broadcast against ``theta``.
        """
        pr = self.protocol
        rng = self._rng
        th, q1, q2 = (a.ravel() for a in np.broadcast_arrays(
            np.asarray(theta, float), np.asarray(p1, float), np.asarray(p2, float)))
        out = {"up": np.empty(th.size), "down": np.empty(th.size)}
        for sweep, direction in (("up", 1.0), ("down", -1.0)):
            for i in range(th.size):
                def torque_of(a: ArrayLike, b: ArrayLike, t: float = th[i],
                              v: float = direction * pr.motor_speed) -> np.ndarray:
                    return self.plant.joint_torque(t, a, b, v)

                target = np.array([q1[i], q2[i]])
                valves = (pr.valve.state(0.0), pr.valve.state(0.0))  # vented before
                out[sweep][i] = self._settle(rng, torque_of, np.zeros(2), target, valves)[0]
        return JointMeasurement(th, q1, q2, out["up"], out["down"])

    def measure_reversal(self, theta: float, p1: float, p2: float,
                         travel: float = math.radians(4.0),
                         step: float = math.radians(0.05)) -> ReversalMeasurement:
        """Measure the presliding curve: with both chambers held at (p1, p2), the motor
        slides the joint down by ``travel`` onto ``theta`` and then steps it back up by
        ``step`` at a time, capturing the steady-state joint torque at each step (the
        valve, noise and tolerance model of :meth:`measure`). A plant with a
        ``hysteresis`` element carries its friction state along the path; one without
        turns its friction over at once.

        Parameters
        ----------
        theta : float
            The reversal angle, rad; θ + travel must stay in the plant's range.
        p1, p2 : float
            Chamber pressures, bar.
        travel : float
            How far the joint slides before and after the reversal, rad (default 4°: past
            every presliding element of a typical seal).
        step : float
            Angle step after the reversal, rad (default 0.05°).
        """
        lo, hi = self.plant.theta_range
        if not (lo - 1e-12 <= theta and theta + travel <= hi + 1e-12 and travel > 0
                and 0 < step <= travel):
            raise ConfigurationError(
                f"a reversal at {math.degrees(theta):g} deg with travel "
                f"{math.degrees(travel):g} deg (step {math.degrees(step):g} deg) must lie in "
                f"the plant's range {math.degrees(lo):g}..{math.degrees(hi):g} deg, with "
                "0 < step <= travel")
        pr = self.protocol
        rng = self._rng
        angles = theta + step * np.arange(round(travel / step) + 1)
        slip = getattr(self.plant, "hysteresis", None)
        state = None if slip is None else slip.state(theta + travel, -1.0)
        if state is not None:
            state.update(theta)  # slid down onto the reversal point
        torque = np.empty(angles.size)
        target = np.array([p1, p2], dtype=float)
        for i, t in enumerate(angles):
            v = pr.motor_speed if i > 0 else -pr.motor_speed
            s = None if state is None else state.update(float(t))

            def torque_of(a: ArrayLike, b: ArrayLike, t: float = t, v: float = v,
                          s: float | None = s) -> np.ndarray:
                if s is None:  # memoryless friction: the sign of the last motion
                    return self.plant.joint_torque(t, a, b, v)
                return self.plant.joint_torque(t, a, b, 0.0, slip=s)  # type: ignore[call-arg]

            held = (pr.valve.state(p1), pr.valve.state(p2))  # at rest at (p1, p2)
            torque[i] = self._settle(rng, torque_of, target, target, held)[0]
        return ReversalMeasurement(angles, torque, float(p1), float(p2))

    def measure_joint_stiffness(
        self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike, delta: float = math.radians(1.0)
    ) -> np.ndarray:
        """Measure joint stiffness by deflection: K ≈ −(T(θ+δ) − T(θ−δ)) / 2δ, N·m/rad.

        Both torques are sweep-averaged joint measurements (:meth:`measure_joint`), so the
        friction cancels. θ ± δ must stay inside the plant's range.

        Parameters
        ----------
        theta : array_like
            Joint angles in rad.
        p1, p2 : array_like
            Chamber pressures in bar.
        delta : float
            Deflection either side, rad (default 1°).
        """
        th = np.asarray(theta, float)
        lo, hi = self.plant.theta_range
        if np.any(th - delta < lo - 1e-12) or np.any(th + delta > hi + 1e-12):
            raise ConfigurationError(
                f"deflection ±{math.degrees(delta):g} deg leaves the plant's range "
                f"{math.degrees(lo):g}..{math.degrees(hi):g} deg"
            )
        plus = self.measure_joint(th + delta, p1, p2).torque
        minus = self.measure_joint(th - delta, p1, p2).torque
        return -(plus - minus) / (2.0 * delta)


def _valve_path(valve: ProportionalValve | MassFlowValve,
                valves: tuple[ValveState, ValveState], p_from: np.ndarray, p_to: np.ndarray,
                dt: float, n: int) -> np.ndarray:
    """The true pressures (bar) of both chambers at ``n`` samples ``dt`` s apart, the valves
    stepped from ``p_from`` toward the constant commands ``p_to`` (states advanced in
    place). Once neither pressure moves by more than 1e-12 bar in a sample the rest is
    held there (the commands are constant, so the valves have reached their fixed point
    to that precision)."""
    out = np.empty((n, 2))
    a, b = float(p_from[0]), float(p_from[1])
    c1, c2 = float(p_to[0]), float(p_to[1])
    s1, s2 = valves
    out[0] = a, b
    k = 1
    while k < n:
        a_next = valve.step(a, c1, dt, s1)
        b_next = valve.step(b, c2, dt, s2)
        out[k] = a_next, b_next
        k += 1
        if abs(a_next - a) <= 1e-12 and abs(b_next - b) <= 1e-12:
            break
        a, b = a_next, b_next
    out[k:] = out[k - 1]
    return out


def _in_band(x: np.ndarray, window: int, tol: float) -> np.ndarray:
    """True at sample k if the ``window`` samples ending at k stay within ±tol of their mid."""
    from scipy.ndimage import maximum_filter1d, minimum_filter1d

    # trailing window: origin shifts the filter so that it covers [k - window + 1, k]
    origin = (window - 1) // 2
    hi = maximum_filter1d(x, window, origin=origin, mode="nearest")
    lo = minimum_filter1d(x, window, origin=origin, mode="nearest")
    ok = (hi - lo) <= 2.0 * tol
    ok[: window - 1] = False
    return ok
