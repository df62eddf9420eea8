"""Friction with memory: a Maxwell-slip element in the angle domain (the virtual plants'
hysteresis)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigurationError

__all__ = ["MaxwellSlip", "SlipState"]


@dataclass(frozen=True)
class MaxwellSlip:
    r"""Maxwell-slip friction in the angle domain: parallel elasto-slide elements.

    Element j is a spring that slides once it is deflected by its breakaway angle Δⱼ; its
    normalised deflection sⱼ ∈ [−1, 1] follows the joint angle,
    ``sⱼ ← clip(sⱼ + dθ/Δⱼ, −1, 1)``, and the friction torque is

        τ_f = −L(p₁, p₂) · Σⱼ wⱼ sⱼ,   L = F_c + F_p (p₁ + p₂)   (N·m)

    with Σ wⱼ = 1 and the plant's load L (the seal or braid friction growing with the
    chamber pressures). In steady sliding every element slides (sⱼ = ±1) and τ_f = ∓L,
    the memoryless friction of a velocity sign; at rest the elements hold what the last
    motion left; around a reversal the presliding stiffness is ``L · Σ wⱼ/Δⱼ`` (N·m/rad)
    until the elements break away one after the other. This is the classical model of
    presliding hysteresis (Lampaert, Al-Bender & Swevers 2003), here rate independent.

    Parameters
    ----------
    widths : tuple of float
        Breakaway angles Δⱼ in rad, each > 0.
    weights : tuple of float
        Shares wⱼ of the load, each ≥ 0; normalised to sum 1.
    """

    widths: tuple[float, ...] = tuple(math.radians(w) for w in (0.3, 0.8, 1.6, 3.0))
    weights: tuple[float, ...] = (0.3, 0.3, 0.2, 0.2)

    def __post_init__(self) -> None:
        w = np.asarray(self.widths, dtype=float)
        g = np.asarray(self.weights, dtype=float)
        if w.ndim != 1 or w.size == 0 or w.shape != g.shape:
            raise ConfigurationError(
                f"MaxwellSlip needs as many weights as widths (at least one), got "
                f"{len(self.widths)} widths and {len(self.weights)} weights")
        if not (np.all(np.isfinite(w)) and np.all(w > 0)):
            raise ConfigurationError(f"MaxwellSlip.widths must be positive angles in rad, got "
                                     f"{self.widths!r}")
        if not (np.all(np.isfinite(g)) and np.all(g >= 0) and g.sum() > 0):
            raise ConfigurationError(f"MaxwellSlip.weights must be >= 0 with a positive sum, "
                                     f"got {self.weights!r}")
        object.__setattr__(self, "widths", tuple(float(v) for v in w))
        object.__setattr__(self, "weights", tuple(float(v) for v in g / g.sum()))

    @property
    def presliding_stiffness(self) -> float:
        """Σ wⱼ/Δⱼ in 1/rad: the friction's stiffness right after a reversal per N·m of
        load (times L gives N·m/rad)."""
        return float(sum(g / w for g, w in zip(self.weights, self.widths)))

    def state(self, theta: float, value: float = 0.0) -> SlipState:
        """A fresh state of these elements.

        Parameters
        ----------
        theta : float
            The joint angle now, rad.
        value : float
            Every element's normalised deflection, in [−1, 1] (0: relaxed; +1: as left by
            a motion of increasing angle).
        """
        return SlipState(self, theta, value)

    def curve(self, travel: np.ndarray) -> np.ndarray:
        """The normalised friction Σ wⱼ sⱼ after a reversal (from −1 to +1).

        Parameters
        ----------
        travel : array_like
            Travel in the increasing direction since a full slide in the decreasing one,
            rad (≥ 0).
        """
        t = np.asarray(travel, dtype=float)[..., None]
        s = np.clip(-1.0 + t / np.asarray(self.widths), -1.0, 1.0)
        return s @ np.asarray(self.weights)


class SlipState:
    """The elements' deflections of a :class:`MaxwellSlip`, advanced by the joint angle.

    Parameters
    ----------
    slip : MaxwellSlip
        The element parameters.
    theta : float
        Angle (rad) at which the elements have the deflection ``value``.
    value : float
        Initial normalised deflection of every element, in [−1, 1].
    """

    def __init__(self, slip: MaxwellSlip, theta: float, value: float = 0.0) -> None:
        self.slip = slip
        self._inv = [1.0 / w for w in slip.widths]
        self.reset(theta, value)

    def reset(self, theta: float, value: float = 0.0) -> None:
        """Set every element's deflection.

        Parameters
        ----------
        theta : float
            The joint angle now, rad.
        value : float
            The deflection, in [−1, 1].
        """
        if not (math.isfinite(theta) and math.isfinite(value) and -1.0 <= value <= 1.0):
            raise ConfigurationError(f"SlipState.reset needs a finite angle and a value in "
                                     f"[-1, 1], got {theta!r}, {value!r}")
        self.theta = float(theta)
        self.s = [float(value)] * len(self._inv)

    @property
    def value(self) -> float:
        """Σ wⱼ sⱼ ∈ [−1, 1]: the friction torque is −L times this."""
        return sum(g * s for g, s in zip(self.slip.weights, self.s))

    def update(self, theta: float) -> float:
        """Move the joint and return :attr:`value` there.

        Parameters
        ----------
        theta : float
            The new joint angle, rad.
        """
        d = theta - self.theta
        self.theta = theta
        if d != 0.0:
            self.s = [min(1.0, max(-1.0, s + d * inv)) for s, inv in zip(self.s, self._inv)]
        return self.value
