"""Your own actuator as a :class:`~recopt.plant.Plant`: a fitted model (:class:`ModelPlant`)
or a torque function (:class:`FunctionPlant`), made by :func:`as_plant`."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ArgumentTypeError, ConfigurationError
from ._antagonistic_joint import friction_sign
from ._hysteresis import MaxwellSlip
from ._protocol import Plant, accepts_keyword

if TYPE_CHECKING:
    from ..model import ModelLike

__all__ = ["DEFAULT_FRICTION_VELOCITY", "DEFAULT_STIFFNESS_STEP", "FunctionPlant",
           "ModelPlant", "as_plant"]

#: Velocity scale ω_ε of the smoothed friction sign tanh(θ̇/ω_ε), rad/s: the built-in
#: plants' default.
DEFAULT_FRICTION_VELOCITY = 1e-3
#: Angle step h of :class:`FunctionPlant`'s finite-difference stiffness, rad (≈ 0.57
#: millidegree): the error h²/6·|∂³τ/∂θ³| + ε|τ|/h of a central difference is near its
#: least there for joints of tens of N·m over tens of degrees.
DEFAULT_STIFFNESS_STEP = 1e-5

#: What a fitted model must have to become a plant.
_MODEL_MEMBERS = ("theta_range", "torque", "stiffness")

TorqueFunction = Callable[[Any, Any, Any], Any]


class _AdaptedPlant:
    """What both adapters share: the joint torque with the friction's direction s (a
    subclass says whether it has friction and what its torque is at s)."""

    hysteresis: MaxwellSlip | None
    friction_velocity: float

    def _has_friction(self) -> bool:
        raise NotImplementedError

    def _torque_at(self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike,
                   s: np.ndarray | None) -> np.ndarray:
        raise NotImplementedError

    def joint_torque(self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike,
                     theta_dot: ArrayLike = 0.0, slip: ArrayLike | None = None
                     ) -> np.ndarray:
        """Joint torque in N·m, with friction in direction s (see the class notes).

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : float or array_like
            Chamber pressures in bar (gauge).
        theta_dot : float or array_like
            Angular velocity in rad/s (friction opposes it: s = tanh(θ̇/ω_ε) where no
            ``slip`` is given).
        slip : float or array_like, optional
            The hysteresis state s ∈ [−1, 1].
        """
        if not self._has_friction():
            return self._torque_at(theta, p1, p2, None)
        return self._torque_at(theta, p1, p2,
                               friction_sign(theta_dot, self.friction_velocity, slip))


@dataclass(frozen=True, eq=False)
class ModelPlant(_AdaptedPlant):
    r"""A fitted model as a plant: the simulator's joint is exactly the model.

    Torque and stiffness are the model's, in its own passive-torque convention (its
    ``passive`` mode: the default ``"once"`` counts the material's passive torque once, as
    a real joint has it; a ``"paper"`` model's torque counts it twice, and so does this
    plant's). Friction comes from the model's hysteresis band, if it has one
    (``recopt.fit(..., hysteresis=True)``)::

        T(θ, p₁, p₂, θ̇) = τ_s(θ, p₁, p₂),   s = slip, or tanh(θ̇/ω_ε) without one

    the model's branch s: the centre torque minus s times the band, as the rig measured
    it on its up (s = +1) and down (s = −1) sweeps. Without a band the joint has no
    friction. The stiffness is the model's centre stiffness −∂τ/∂θ (friction-free, as the
    built-in plants' ``joint_stiffness``). Outside the model's valid angle (or, for a
    spline model, pressure) range the model's ``extrapolation`` setting decides: by
    default it raises :class:`~recopt.OutOfRangeError`, naming the value.

    Parameters
    ----------
    model : RECModel or SplineModel
        Any fitted model with ``theta_range`` (rad), ``torque(theta, p1, p2)`` (N·m) and
        ``stiffness(theta, p1, p2)`` (N·m/rad); with ``has_band`` true its ``torque``
        must take ``branch``.
    hysteresis : MaxwellSlip, optional
        Friction with memory (presliding, held at rest): the simulator advances it along
        the angle and the band is scaled by its state. Needs a model with a band.
    friction_velocity : float
        ω_ε in rad/s, of the friction's smoothed sign where no state is given.

    Raises
    ------
    ArgumentTypeError
        ``model`` lacks one of ``theta_range``, ``torque``, ``stiffness`` (named).
    ConfigurationError
        ``hysteresis`` is not a MaxwellSlip, is given for a model without a band, or
        ``friction_velocity`` is not positive.
    """

    model: ModelLike
    hysteresis: MaxwellSlip | None = None
    friction_velocity: float = DEFAULT_FRICTION_VELOCITY

    def __post_init__(self) -> None:
        missing = [m for m in _MODEL_MEMBERS if not hasattr(self.model, m)]
        missing += [m for m in _MODEL_MEMBERS[1:] if m not in missing
                    and not callable(getattr(self.model, m))]
        if missing:
            raise ArgumentTypeError(
                f"ModelPlant needs a fitted model with theta_range, torque(theta, p1, p2) "
                f"and stiffness(theta, p1, p2) (an RECModel or SplineModel); "
                f"{type(self.model).__name__} has no {', '.join(repr(m) for m in missing)}")
        _check_friction("ModelPlant", self.hysteresis, self.friction_velocity,
                        self.has_band, "the model has no hysteresis band (fit it with "
                        "recopt.fit(..., hysteresis=True))")
        if self.has_band and not accepts_keyword(self.model.torque, "branch"):
            raise ArgumentTypeError(
                f"ModelPlant: {type(self.model).__name__} has a hysteresis band, so its "
                f"torque must take the keyword branch")

    @property
    def has_band(self) -> bool:
        """Whether the model has a hysteresis band, the joint's friction here."""
        return bool(getattr(self.model, "has_band", False))

    @property
    def theta_range(self) -> tuple[float, float]:
        """The model's valid angle range (low, high), rad: the joint's end stops."""
        lo, hi = self.model.theta_range
        return (float(lo), float(hi))

    def _has_friction(self) -> bool:
        return self.has_band

    def _torque_at(self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike,
                   s: np.ndarray | None) -> np.ndarray:
        if s is None:
            return np.asarray(self.model.torque(theta, p1, p2), dtype=float)
        return np.asarray(self.model.torque(theta, p1, p2, branch=s),  # type: ignore[call-arg]
                          dtype=float)

    def joint_stiffness(self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike) -> np.ndarray:
        """The model's centre stiffness K = −∂τ/∂θ in N·m/rad.

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : float or array_like
            Chamber pressures in bar (gauge).
        """
        return np.asarray(self.model.stiffness(theta, p1, p2), dtype=float)


@dataclass(frozen=True, eq=False)
class FunctionPlant(_AdaptedPlant):
    r"""A plant from your own functions of angle and pressures.

    ::

        T(θ, p₁, p₂, θ̇) = τ(θ, p₁, p₂) − s · H(θ, p₁, p₂),   s = slip, or tanh(θ̇/ω_ε)

    with τ your friction-free joint torque and H ≥ 0 an optional friction band (the
    built-in plants' is F_c + F_p (p₁ + p₂)). The stiffness is your ``stiffness`` function
    or, without one, a finite difference of τ: the quadratic through τ at c − h, c, c + h
    differentiated at θ, with c = θ moved inside [low + h, high − h], so that τ is never
    evaluated outside ``theta_range``. Its error is O(h²) everywhere in the range,
    ≈ h²/6·abs(∂³τ/∂θ³) plus round-off ≈ ε·abs(τ)/h (ε = 2.2e-16); with the default
    h = 1e-5 rad it is below 1e-5 N·m/rad on every built-in plant
    (``tests/test_plant_protocol.py`` measures it). The simulator only records the
    stiffness; its dynamics use the torque alone, so an approximate stiffness changes no
    trajectory.

    The functions are called with floats by the simulator (with arrays only when you call
    the plant with arrays).

    Parameters
    ----------
    torque : callable
        ``torque(theta, p1, p2)``: the joint torque in N·m without friction (θ in rad,
        pressures in bar).
    theta_range : (float, float)
        Working range (low, high) in rad: the joint's end stops; the functions are
        evaluated inside it.
    stiffness : callable, optional
        ``stiffness(theta, p1, p2)``: K = −∂τ/∂θ in N·m/rad; default: the finite
        difference above.
    band : callable, optional
        ``band(theta, p1, p2)``: the friction band H in N·m (≥ 0); default: no friction.
    hysteresis : MaxwellSlip, optional
        Friction with memory, scaling the band by its state; needs ``band``.
    friction_velocity : float
        ω_ε in rad/s, of the friction's smoothed sign where no state is given.
    stiffness_step : float
        h in rad, of the finite-difference stiffness; ``2h`` must be less than the range.

    Raises
    ------
    ArgumentTypeError
        A function is not callable.
    ConfigurationError
        ``theta_range`` is not two finite angles low < high, the step or
        ``friction_velocity`` is not positive (or the step too large for the range), or
        ``hysteresis`` is not a MaxwellSlip or is given without a band.
    """

    torque: TorqueFunction
    theta_range: tuple[float, float]
    stiffness: TorqueFunction | None = None
    band: TorqueFunction | None = None
    hysteresis: MaxwellSlip | None = None
    friction_velocity: float = DEFAULT_FRICTION_VELOCITY
    stiffness_step: float = DEFAULT_STIFFNESS_STEP

    def __post_init__(self) -> None:
        for name in ("torque", "stiffness", "band"):
            f = getattr(self, name)
            if not (callable(f) or (f is None and name != "torque")):
                raise ArgumentTypeError(f"FunctionPlant.{name} must be a function of "
                                        f"(theta, p1, p2); got {type(f).__name__}")
        try:
            lo, hi = (float(v) for v in self.theta_range)
        except (TypeError, ValueError):
            raise ConfigurationError(f"FunctionPlant.theta_range must be two angles (low, "
                                     f"high) in rad, got {self.theta_range!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ConfigurationError(f"FunctionPlant.theta_range must be finite with low < "
                                     f"high, got {(lo, hi)!r} rad")
        object.__setattr__(self, "theta_range", (lo, hi))
        h = self.stiffness_step
        if not (isinstance(h, (int, float)) and 0 < h and 2 * h < hi - lo):
            raise ConfigurationError(
                f"FunctionPlant.stiffness_step must be positive and less than half the range "
                f"({(hi - lo) / 2:.6g} rad), got {h!r} rad")
        _check_friction("FunctionPlant", self.hysteresis, self.friction_velocity,
                        self.band is not None, "give the friction band it scales: "
                        "band=H(theta, p1, p2) in N·m")

    def _has_friction(self) -> bool:
        return self.band is not None

    def _torque_at(self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike,
                   s: np.ndarray | None) -> np.ndarray:
        tau = np.asarray(self.torque(theta, p1, p2), dtype=float)
        if s is None or self.band is None:
            return tau
        return tau - s * np.asarray(self.band(theta, p1, p2), dtype=float)

    def joint_stiffness(self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike) -> np.ndarray:
        """Static stiffness K = −∂τ/∂θ in N·m/rad: your function, or the finite
        difference of the class notes.

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : float or array_like
            Chamber pressures in bar (gauge).
        """
        if self.stiffness is not None:
            return np.asarray(self.stiffness(theta, p1, p2), dtype=float)
        lo, hi = self.theta_range
        h = float(self.stiffness_step)
        t = np.asarray(theta, dtype=float)
        c = np.clip(t, lo + h, hi - h)
        up, mid, down = (np.asarray(self.torque(x, p1, p2), dtype=float)
                         for x in (c + h, c, c - h))
        return -((up - down) / (2.0 * h) + (t - c) * (up - 2.0 * mid + down) / (h * h))


def as_plant(source: object, **options: Any) -> Plant:
    """Make a fitted model or your own torque function a plant for
    :func:`recopt.sim.simulate`.

    The kind is the argument's: a :class:`Plant` is returned as it is; a fitted model
    (``theta_range``, ``torque``, ``stiffness``: :class:`~recopt.RECModel`,
    :class:`~recopt.SplineModel`) becomes a :class:`ModelPlant`; a function
    ``torque(theta, p1, p2)`` (N·m, of rad and bar) a :class:`FunctionPlant`.

    Parameters
    ----------
    source : model, callable or Plant
        What to simulate.
    **options
        The options of that kind: for a model ``hysteresis`` and ``friction_velocity``
        (:class:`ModelPlant`); for a function ``theta_range`` (required; rad),
        ``stiffness``, ``band``, ``hysteresis``, ``friction_velocity`` and
        ``stiffness_step`` (:class:`FunctionPlant`); none for a plant.

    Returns
    -------
    Plant
        A plant with ``theta_range`` (rad), ``joint_torque`` (N·m), ``joint_stiffness``
        (N·m/rad) and ``hysteresis``.

    Raises
    ------
    ArgumentTypeError
        ``source`` is none of the three (the message names what it lacks), or a function
        is not callable.
    ConfigurationError
        An option that is not one of that kind's (named, with the known ones), a function
        without ``theta_range``, or an option's value is invalid.
    """
    if isinstance(source, Plant):
        if options:
            raise ConfigurationError(
                f"as_plant: {type(source).__name__} is already a plant; the options "
                f"{sorted(options)} apply to models and functions")
        return source
    present = [m for m in _MODEL_MEMBERS if hasattr(source, m)]
    if present and not callable(source):
        return _build(ModelPlant, "a model", source, options)
    if callable(source):
        if "theta_range" not in options:
            raise ConfigurationError(
                "as_plant(torque_function) needs theta_range=(low, high) in rad: the "
                "joint's end stops, inside which the function is evaluated")
        return _build(FunctionPlant, "a function", source, options)
    raise ArgumentTypeError(
        f"as_plant needs a fitted model (theta_range, torque, stiffness), a torque function "
        f"torque(theta, p1, p2) or a plant (theta_range, joint_torque, joint_stiffness); "
        f"{type(source).__name__} is not callable and has none of these members")


def _build(cls: type[Any], kind: str, source: object, options: dict[str, Any]) -> Any:
    """``cls(source, **options)`` after refusing the options ``cls`` does not take."""
    known = [f.name for f in fields(cls)][1:]
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ConfigurationError(f"as_plant got unknown option(s) {unknown} for {kind} "
                                 f"({cls.__name__}); known: {known}")
    return cls(source, **options)


def _check_friction(owner: str, hysteresis: object, velocity: object, has_band: bool,
                    band_hint: str) -> None:
    """Refuse a hysteresis element that is not a MaxwellSlip or has no band to scale, and
    a velocity scale that is not positive."""
    if hysteresis is not None:
        if not isinstance(hysteresis, MaxwellSlip):
            raise ConfigurationError(f"{owner}.hysteresis must be a MaxwellSlip or None, got "
                                     f"{hysteresis!r}")
        if not has_band:
            raise ConfigurationError(f"{owner}.hysteresis scales a friction band, but "
                                     f"{band_hint}")
    if not (isinstance(velocity, (int, float)) and math.isfinite(velocity) and velocity > 0):
        raise ConfigurationError(f"{owner}.friction_velocity must be a positive number of "
                                 f"rad/s, got {velocity!r}")
