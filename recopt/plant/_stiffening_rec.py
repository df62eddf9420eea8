"""A rotary elastic-chamber actuator whose torque is quadratic in pressure and whose
stiffness rises with it: a REC-like map the linear family cannot represent."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ConfigurationError
from ._antagonistic_joint import AntagonisticJoint, check_chamber
from ._hysteresis import MaxwellSlip
from ._srec import check_finite, make_plant

__all__ = ["StiffeningREC", "stiffening_rec"]


@dataclass(frozen=True)
class StiffeningREC(AntagonisticJoint):
    r"""Two rotary elastic chambers whose torque grows faster than linearly with pressure.

    **Chamber torque** (in its working direction, N·m)::

        τᵢᵃ(θ, p) = gᵢ(θ) p + hᵢ(θ) p²
        gᵢ(θ) = G∞ᵢ + Aᵢ exp(−eᵢ/λᵢ),   hᵢ(θ) = H∞ᵢ + Bᵢ exp(−eᵢ/μᵢ)
        e₂ = θ − θ_lo + e₀,   e₁ = θ_hi − θ + e₀

    ``gᵢ`` is :class:`recopt.plant.VirtualSREC`'s lever (the folded membrane's extra area
    decays as the chamber unfolds over ``λᵢ``); ``hᵢ`` adds a part quadratic in pressure
    that decays faster (``μᵢ < λᵢ``): a membrane that stiffens as it inflates (its
    bulging area grows with p). Each chamber's own restoring stiffness
    ``−∂τ/∂θ = −gᵢ′ p − hᵢ′ p²`` then rises with pressure faster than linearly, and
    ``∂τᵢ/∂p = gᵢ + 2 hᵢ p`` changes with p: at a fixed angle neither the torque nor the
    stiffness is affine in pressure. Not a published model: recopt's sREC with its
    pressure nonlinearity made angle dependent and of the opposite sign (the sREC's
    ``p (1 − ν p)`` softens 3 % at 6 bar; this map stiffens by up to ≈ 60 %).

    **Passive torque** ``τₚ = −k₀ (θ − θₙ) − k₃ (θ − θₙ)³`` (a spring that stiffens
    toward the range ends) and the seal friction ``τ_f = −s (F_c + F_p (p₁ + p₂))`` of the
    sREC.

    Parameters
    ----------
    theta_lo, theta_hi : float
        Working range in rad (default 0–45°).
    lever_free1, lever_free2 : float
        ``G∞ᵢ``: torque per bar of the unfolded chamber, N·m/bar.
    lever_fold1, lever_fold2 : float
        ``Aᵢ``: extra torque per bar of the folded chamber, N·m/bar.
    lambda1, lambda2 : float
        ``λᵢ``: unfolding angle of the linear part, rad.
    quad_free1, quad_free2 : float
        ``H∞ᵢ``: quadratic torque of the unfolded chamber, N·m/bar².
    quad_fold1, quad_fold2 : float
        ``Bᵢ``: extra quadratic torque of the folded chamber, N·m/bar².
    mu1, mu2 : float
        ``μᵢ``: unfolding angle of the quadratic part, rad.
    expansion0 : float
        ``e₀``: expansion angle of a chamber at its own end of the range, rad.
    theta_natural : float
        ``θₙ``: natural equilibrium of the passive material, rad.
    k_linear : float
        ``k₀``: linear passive stiffness, N·m/rad.
    k_cubic : float
        ``k₃``: cubic passive stiffness, N·m/rad³.
    friction_coulomb : float
        ``F_c``: Coulomb friction, N·m.
    friction_pressure : float
        ``F_p``: pressure-proportional friction, N·m/bar.
    friction_velocity : float
        ``ω_ε``: velocity scale of the smoothed sign, rad/s.
    hysteresis : MaxwellSlip or None
        The friction's memory (see :class:`recopt.plant.VirtualSREC`).
    """

    theta_lo: float = 0.0
    theta_hi: float = math.radians(45.0)
    lever_free1: float = 3.0
    lever_free2: float = 3.3
    lever_fold1: float = 2.4
    lever_fold2: float = 2.0
    lambda1: float = 0.40
    lambda2: float = 0.34
    quad_free1: float = 0.12
    quad_free2: float = 0.10
    quad_fold1: float = 0.35
    quad_fold2: float = 0.40
    mu1: float = 0.16
    mu2: float = 0.20
    expansion0: float = 0.05
    theta_natural: float = math.radians(22.0)
    k_linear: float = 1.5
    k_cubic: float = 12.0
    friction_coulomb: float = 0.45
    friction_pressure: float = 0.08
    friction_velocity: float = 1e-3
    hysteresis: MaxwellSlip | None = field(default_factory=MaxwellSlip)

    def __post_init__(self) -> None:
        check_finite(self)
        if not self.theta_hi > self.theta_lo:
            raise ConfigurationError(f"StiffeningREC needs theta_hi > theta_lo, got "
                                     f"{self.theta_lo!r}..{self.theta_hi!r}")
        for name in ("lambda1", "lambda2", "mu1", "mu2", "friction_velocity"):
            if not getattr(self, name) > 0:
                raise ConfigurationError(f"StiffeningREC.{name} must be positive, got "
                                         f"{getattr(self, name)!r}")
        for name in ("lever_free1", "lever_free2", "lever_fold1", "lever_fold2",
                     "quad_free1", "quad_free2", "quad_fold1", "quad_fold2"):
            if getattr(self, name) < 0:
                raise ConfigurationError(f"StiffeningREC.{name} must be >= 0 (a chamber's "
                                         f"torque grows with its pressure), got "
                                         f"{getattr(self, name)!r}")

    def _levers(self, chamber: int, theta: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(g, dg/dθ, h, dh/dθ) of one chamber: N·m/bar, N·m/(bar·rad), N·m/bar², …"""
        check_chamber(chamber)
        if chamber == 2:
            e, de = theta - self.theta_lo + self.expansion0, 1.0
            g0, a, lam = self.lever_free2, self.lever_fold2, self.lambda2
            h0, b, mu = self.quad_free2, self.quad_fold2, self.mu2
        else:
            e, de = self.theta_hi - theta + self.expansion0, -1.0
            g0, a, lam = self.lever_free1, self.lever_fold1, self.lambda1
            h0, b, mu = self.quad_free1, self.quad_fold1, self.mu1
        fg, fh = a * np.exp(-e / lam), b * np.exp(-e / mu)
        return g0 + fg, -de * fg / lam, h0 + fh, -de * fh / mu

    def active_torque(self, chamber: int, theta: ArrayLike, pressure: ArrayLike) -> np.ndarray:
        """Pneumatic torque of one chamber in its working direction, N·m.

        Parameters
        ----------
        chamber : {1, 2}
            Chamber number.
        theta : array_like
            Joint angle in rad.
        pressure : array_like
            Chamber pressure in bar (gauge).
        """
        g, _, h, _ = self._levers(chamber, np.asarray(theta, dtype=float))
        p = np.asarray(pressure, dtype=float)
        return g * p + h * p * p

    def passive_torque(self, theta: ArrayLike) -> np.ndarray:
        """Passive torque τₚ(θ) in N·m (θ in rad)."""
        x = np.asarray(theta, dtype=float) - self.theta_natural
        return -self.k_linear * x - self.k_cubic * x ** 3

    def passive_stiffness(self, theta: ArrayLike) -> np.ndarray:
        """Passive stiffness −dτₚ/dθ in N·m/rad (θ in rad)."""
        x = np.asarray(theta, dtype=float) - self.theta_natural
        return self.k_linear + 3.0 * self.k_cubic * x * x

    _passive_torque = passive_torque

    def _stiffness(self, th: np.ndarray, p1: ArrayLike, p2: ArrayLike) -> np.ndarray:
        """−∂T/∂θ without friction, N·m/rad (see :meth:`joint_stiffness`)."""
        _, dg1, _, dh1 = self._levers(1, th)
        _, dg2, _, dh2 = self._levers(2, th)
        a, b = np.asarray(p1, dtype=float), np.asarray(p2, dtype=float)
        return (-(dg2 * b + dh2 * b * b) + (dg1 * a + dh1 * a * a)
                + self.passive_stiffness(th))


def stiffening_rec(**overrides: Any) -> StiffeningREC:
    """The stiffening REC-like plant with its documented defaults.

    Parameters
    ----------
    **overrides : float
        Any :class:`StiffeningREC` parameter to change (SI units, bar).

    Returns
    -------
    StiffeningREC
    """
    return make_plant(StiffeningREC, "stiffening_rec", overrides)
