"""Pressure valves and loads of the closed-loop simulation."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from ..errors import ConfigurationError

__all__ = ["DrivenLoad", "FixedLoad", "FreeLoad", "MassFlowValve", "ProportionalValve"]


@dataclass(frozen=True)
class ProportionalValve:
    """A proportional pressure valve feeding one chamber: first-order lag with a slew limit.

    Defaults are for a VPPM-class proportional pressure regulator (the seed's FESTO
    VPPM-6L) on a small chamber: such regulators settle a 1-bar step in roughly 0.1–0.3 s;
    a time constant of 60 ms (≈ 0.2 s to 95 %) with a 25 bar/s slew limit reproduces that.
    The valve cannot produce less than vented (0 bar) or more than its supply.

    Parameters
    ----------
    time_constant : float
        First-order time constant, s.
    slew_rate : float
        Largest pressure rate, bar/s.
    supply : float
        Supply pressure, bar.
    sensor_noise : float
        Standard deviation of the pressure sensor, bar.
    """

    time_constant: float = 0.06
    slew_rate: float = 25.0
    supply: float = 6.0
    sensor_noise: float = 0.003

    def __post_init__(self) -> None:
        for name in ("time_constant", "slew_rate", "supply"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigurationError(f"ProportionalValve.{name} must be positive, got {v!r}")
        if not (math.isfinite(self.sensor_noise) and self.sensor_noise >= 0):
            raise ConfigurationError("ProportionalValve.sensor_noise must be >= 0")

    def step(self, p: float, p_cmd: float, dt: float) -> float:
        """The chamber pressure (bar) after ``dt`` s toward the command.

        Parameters
        ----------
        p : float
            Chamber pressure now, bar (gauge).
        p_cmd : float
            Commanded pressure, bar (gauge).
        dt : float
            Time step in s.
        """
        target = min(max(p_cmd, 0.0), self.supply)
        dp = (target - p) * (1.0 - math.exp(-dt / self.time_constant))
        limit = self.slew_rate * dt
        return p + max(-limit, min(limit, dp))


@dataclass(frozen=True)
class MassFlowValve:
    """A mass-flow proportional valve with its own pressure controller, on a chamber volume.

    The valve's spool opening u ∈ [−1, 1] (fill / exhaust) is set by a proportional
    pressure controller, u = k_p (p_cmd − p). The flow through the opening follows ISO 6358
    (sonic conductance C, critical pressure ratio b) from the supply into the chamber or
    from the chamber to atmosphere, and the chamber pressure follows the adiabatic filling
    law dp/dt = κ R T ṁ / V (the chamber's own volume change with angle is neglected).
    Pressures are gauge in bar, as everywhere in recopt; internally absolute Pa.

    Parameters
    ----------
    volume : float
        Chamber volume, m³ (default 150 cm³, an REC chamber mid-range).
    conductance : float
        Sonic conductance C of the fully open valve, m³/(s·Pa) (default 1.5e-9: choked
        filling at about 10 bar/s into the default volume, 0 → 4 bar in ≈ 0.5 s).
    critical_ratio : float
        Critical pressure ratio b.
    gain : float
        Proportional gain of the pressure controller, 1/bar.
    supply : float
        Supply pressure, bar (gauge).
    sensor_noise : float
        Standard deviation of the pressure sensor, bar.
    substeps : int
        Integration steps per call of :meth:`step`.
    """

    volume: float = 150e-6
    conductance: float = 1.5e-9
    critical_ratio: float = 0.3
    gain: float = 4.0
    supply: float = 6.0
    sensor_noise: float = 0.003
    substeps: int = 10

    _ATM = 1.01325e5  # Pa
    _KAPPA_RT = 1.4 * 287.0 * 293.15  # κ R T of air at 20 °C, J/kg
    _RHO0 = 1.185  # air density at ISO 6358 reference conditions, kg/m³

    def __post_init__(self) -> None:
        for name in ("volume", "conductance", "gain", "supply"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigurationError(f"MassFlowValve.{name} must be positive, got {v!r}")
        if not 0 <= self.critical_ratio < 1:
            raise ConfigurationError("MassFlowValve.critical_ratio must lie in [0, 1)")
        if self.substeps < 1:
            raise ConfigurationError("MassFlowValve.substeps must be >= 1")

    def mass_flow(self, p_up: float, p_down: float) -> float:
        """ISO 6358 mass flow (kg/s) of the open valve from absolute p_up to p_down (Pa).

        Parameters
        ----------
        p_up : float
            Absolute upstream pressure in Pa.
        p_down : float
            Absolute downstream pressure in Pa.
        """
        if p_up <= p_down:
            return 0.0
        ratio = p_down / p_up
        b = self.critical_ratio
        if ratio <= b:  # choked
            return self.conductance * p_up * self._RHO0
        return self.conductance * p_up * self._RHO0 * math.sqrt(
            max(0.0, 1.0 - ((ratio - b) / (1.0 - b)) ** 2))

    def step(self, p: float, p_cmd: float, dt: float) -> float:
        """The chamber pressure (bar gauge) after ``dt`` s under the pressure controller.

        Parameters
        ----------
        p : float
            Chamber pressure now, bar (gauge).
        p_cmd : float
            Commanded pressure, bar (gauge).
        dt : float
            Time step in s.
        """
        target = min(max(p_cmd, 0.0), self.supply)
        h = dt / self.substeps
        pa = (p * 1e5) + self._ATM
        supply = self.supply * 1e5 + self._ATM
        for _ in range(self.substeps):
            u = max(-1.0, min(1.0, self.gain * (target - (pa - self._ATM) / 1e5)))
            if u >= 0:
                mdot = u * self.mass_flow(supply, pa)
            else:
                mdot = u * self.mass_flow(pa, self._ATM)
            pa = min(max(pa + h * self._KAPPA_RT * mdot / self.volume, self._ATM), supply)
        return (pa - self._ATM) / 1e5


@dataclass(frozen=True)
class FixedLoad:
    """The rig lever locked at ``theta`` (rad); a torque sensor reads the joint torque."""

    theta: float
    torque_noise: float = 0.02


@dataclass(frozen=True)
class DrivenLoad:
    """The rig motor imposes θ(t) (rad); a torque sensor reads the joint torque, an angle
    sensor with noise of standard deviation ``angle_noise`` (rad) the angle the controller
    sees (default 0: the motor's encoder)."""

    theta_of_t: Callable[[float], float]
    torque_noise: float = 0.02
    angle_noise: float = 0.0


@dataclass(frozen=True)
class FreeLoad:
    """A free joint: inertia (kg·m²), viscous damping (N·m·s/rad), optional external
    torque τ_ext(t) (N·m); an angle sensor reads θ (rad).

    The dynamics ``J θ̈ = T(θ, p₁, p₂, θ̇) − b θ̇ + τ_ext`` are integrated with
    ``substeps`` semi-implicit Euler steps per control period.
    """

    theta0: float
    inertia: float = 0.02
    damping: float = 0.3
    external_torque: Callable[[float], float] | None = None
    angle_noise: float = math.radians(0.02)
    substeps: int = 10

    def __post_init__(self) -> None:
        if not (self.inertia > 0 and self.damping >= 0 and self.substeps >= 1):
            raise ConfigurationError("FreeLoad needs inertia > 0, damping >= 0, substeps >= 1")


class PositionPI:
    """An outer loop for :func:`simulate`: a PI position controller that outputs torque.

    ``τ_d = kp (θ_ref − θ) + ki ∫(θ_ref − θ) dt``, clipped to ±``torque_limit``, with the
    stiffness demand passed through — the structure of the seed's Fig. 10 with a position
    loop around it. Call it as ``demand(t, theta)``; it keeps its integrator state, so use
    one instance per run.

    Parameters
    ----------
    theta_ref : callable or float
        Reference angle θ_ref(t) in rad.
    stiffness : callable or float
        Stiffness demand K_d(t) in N·m/rad.
    kp : float
        Proportional gain, N·m/rad.
    ki : float
        Integral gain, N·m/(rad·s).
    torque_limit : float
        Bound of the torque demand, N·m (the integrator stops winding up there).
    """

    def __init__(self, theta_ref: Callable[[float], float] | float,
                 stiffness: Callable[[float], float] | float, kp: float = 40.0,
                 ki: float = 60.0, torque_limit: float = 30.0) -> None:
        self.theta_ref = theta_ref if callable(theta_ref) else (lambda t, v=theta_ref: v)
        self.stiffness = stiffness if callable(stiffness) else (lambda t, v=stiffness: v)
        self.kp, self.ki, self.torque_limit = float(kp), float(ki), float(torque_limit)
        self._integral = 0.0
        self._last_t: float | None = None

    def __call__(self, t: float, theta: float) -> tuple[float, float]:
        err = float(self.theta_ref(t)) - theta
        dt = 0.0 if self._last_t is None else t - self._last_t
        self._last_t = t
        tau = self.kp * err + self.ki * (self._integral + err * dt)
        if abs(tau) < self.torque_limit:  # anti-windup: integrate only when not saturated
            self._integral += err * dt
        return max(-self.torque_limit, min(self.torque_limit, tau)), float(self.stiffness(t))
