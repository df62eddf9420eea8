"""The joint-level methods that every two-chamber virtual plant shares (friction, joint
torque, the rig's reading, joint stiffness), written once in terms of each plant's own
pieces."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ConfigurationError

__all__ = ["AntagonisticJoint", "check_chamber", "friction_sign", "seal_friction"]


class AntagonisticJoint:
    """Base of the virtual plants whose two chambers (or muscles) act against each other.

    A subclass (a frozen dataclass) has the fields ``theta_lo``, ``theta_hi`` (rad),
    ``friction_coulomb`` (N·m),
    ``friction_pressure`` (N·m/bar) and ``friction_velocity`` (rad/s) and implements

    - ``active_torque(chamber, theta, pressure)``: one chamber's torque in its working
      direction, N·m;
    - ``_passive_torque(theta)``: the passive torque τₚ(θ), N·m (θ an array, rad);
    - ``_stiffness(theta, p1, p2)``: −∂T/∂θ without friction, N·m/rad (θ an array).

    Then T = τ₂ᵃ − τ₁ᵃ + τₚ + τ_f, with the seal (or braid) friction
    ``τ_f = −s (F_c + F_p (p₁ + p₂))`` of ``seal_friction``.
    """

    theta_lo: float
    theta_hi: float
    friction_coulomb: float
    friction_pressure: float
    friction_velocity: float

    @property
    def theta_range(self) -> tuple[float, float]:
        """Working range (low, high) in rad."""
        return (self.theta_lo, self.theta_hi)

    def active_torque(self, chamber: int, theta: ArrayLike, pressure: ArrayLike) -> np.ndarray:
        """One chamber's torque in its working direction, N·m (the subclass's)."""
        raise NotImplementedError

    def _passive_torque(self, theta: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _stiffness(self, theta: np.ndarray, p1: ArrayLike, p2: ArrayLike) -> np.ndarray:
        raise NotImplementedError

    def friction_torque(self, theta_dot: ArrayLike, p1: ArrayLike = 0.0,
                        p2: ArrayLike = 0.0, slip: ArrayLike | None = None) -> np.ndarray:
        """Friction torque in N·m; broadcasting.

        Parameters
        ----------
        theta_dot : array_like
            Angular velocity in rad/s (friction opposes it).
        p1, p2 : array_like
            Chamber (muscle) pressures in bar (the seals' or braid's friction grows with
            them).
        slip : array_like, optional
            The hysteresis state s ∈ [−1, 1] (:class:`~recopt.plant.SlipState`
            ``value``); given, it replaces the velocity's smoothed sign.
        """
        return seal_friction(theta_dot, p1, p2, self.friction_coulomb,
                             self.friction_pressure, self.friction_velocity, slip)

    def joint_torque(self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike,
                     theta_dot: ArrayLike = 0.0, slip: ArrayLike | None = None
                     ) -> np.ndarray:
        """Joint torque T(θ, p₁, p₂, θ̇) in N·m; broadcasting.

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : array_like
            Chamber (muscle) pressures in bar (gauge).
        theta_dot : array_like
            Angular velocity in rad/s (friction opposes it).
        slip : array_like, optional
            The hysteresis element's state s ∈ [−1, 1] (friction −s·L); default: the
            velocity's smoothed sign.
        """
        theta = np.asarray(theta, dtype=float)
        return (self.active_torque(2, theta, p2) - self.active_torque(1, theta, p1)
                + self._passive_torque(theta) + self.friction_torque(theta_dot, p1, p2, slip))

    def chamber_torque(self, chamber: int, theta: ArrayLike, pressure: ArrayLike,
                       theta_dot: ArrayLike = 0.0) -> np.ndarray:
        """The rig's reading with only ``chamber`` pressurised and the other vented, in
        that chamber's working direction, N·m (the CSV convention).

        Chamber 2 reads the joint torque, chamber 1 the negated joint torque; both
        therefore contain the passive torque of the whole actuator (with opposite signs).

        Parameters
        ----------
        chamber : {1, 2}
            The pressurised chamber (muscle).
        theta : float or array_like
            Joint angle in rad.
        pressure : array_like
            That chamber's pressure in bar.
        theta_dot : array_like
            Angular velocity in rad/s (friction opposes it).
        """
        check_chamber(chamber)
        if chamber == 2:
            return self.joint_torque(theta, 0.0, pressure, theta_dot)
        return -self.joint_torque(theta, pressure, 0.0, theta_dot)

    def joint_stiffness(self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike) -> np.ndarray:
        """True static joint stiffness K = −∂T/∂θ in N·m/rad (friction-free); broadcasting.

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : array_like
            Chamber (muscle) pressures in bar (gauge).
        """
        return self._stiffness(np.asarray(theta, dtype=float), p1, p2)


def seal_friction(theta_dot: ArrayLike, p1: ArrayLike, p2: ArrayLike, coulomb: float,
                  per_bar: float, velocity: float, slip: ArrayLike | None = None
                  ) -> np.ndarray:
    """Coulomb friction plus a part growing with the pressures on the seals or braid,
    ``−s (F_c + F_p (p₁ + p₂))`` in N·m (θ̇ rad/s, p bar, F_c N·m, F_p N·m/bar, ω_ε rad/s)
    with s the hysteresis state ``slip`` if given, else ``tanh(θ̇/ω_ε)``: the friction
    model of the virtual plants."""
    load = coulomb + per_bar * (np.asarray(p1, dtype=float) + np.asarray(p2, dtype=float))
    return -friction_sign(theta_dot, velocity, slip) * load


def friction_sign(theta_dot: ArrayLike, velocity: float,
                  slip: ArrayLike | None = None) -> np.ndarray:
    """The friction's direction s ∈ [−1, 1] (the torque is −s times the load): the
    hysteresis state ``slip`` if given, else ``tanh(θ̇/ω_ε)`` in steady sliding (θ̇ and
    ω_ε = ``velocity`` in rad/s)."""
    if slip is None:
        return np.tanh(np.asarray(theta_dot, dtype=float) / velocity)
    return np.asarray(slip, dtype=float)


def check_chamber(chamber: int) -> None:
    """Refuse a chamber number other than 1 or 2."""
    if chamber not in (1, 2):
        raise ConfigurationError(f"chamber must be 1 or 2, got {chamber!r}")
