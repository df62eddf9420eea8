"""What recopt needs of an actuator: :class:`Plant` (what the closed-loop simulator calls)
and :class:`RigPlant` (a plant the virtual rig can also measure chamber by chamber), and
the checks that refuse an object which is not one, naming what it lacks."""

from __future__ import annotations

import inspect
import math
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ArgumentTypeError, ConfigurationError

__all__ = ["PLANT_MEMBERS", "Plant", "RigPlant", "accepts_keyword", "check_plant_call",
           "require_plant"]


@runtime_checkable
class Plant(Protocol):
    """What :func:`recopt.sim.simulate` needs of an actuator, real or simulated.

    Angles in rad, angular velocity in rad/s, pressures in bar (gauge), torque in N·m,
    stiffness in N·m/rad. Every built-in plant (:class:`~recopt.plant.VirtualSREC`,
    :class:`~recopt.plant.VirtualMusclePair`, the corpus' actuators) is one; a fitted model
    or a pair of functions becomes one through :func:`~recopt.plant.as_plant`.

    **Optional: friction with memory.** A plant may have an attribute ``hysteresis``: None,
    or a :class:`~recopt.plant.MaxwellSlip` (anything whose ``state(theta)`` returns an
    object with a ``value`` in [−1, 1] and an ``update(theta) -> value`` method). Then the
    simulator carries that state along the true angle and calls
    ``joint_torque(theta, p1, p2, theta_dot, slip=s)`` with its value ``s`` (+1 as left by
    increasing angle: friction −L, the branch z = +1 of a fitted model), so such a plant's
    ``joint_torque`` must take ``slip``.
    """

    @property
    def theta_range(self) -> tuple[float, float]:
        """Working range (low, high) of the joint angle in rad: a free joint's mechanical
        end stops in the simulator."""
        ...

    def joint_torque(self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike,
                     theta_dot: ArrayLike = 0.0) -> np.ndarray:
        """Joint torque T(θ, p₁, p₂, θ̇) = τ₂ − τ₁ (+ passive, + friction) in N·m.

        The simulator calls it with floats; the built-in plants also broadcast arrays.

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : float or array_like
            Chamber pressures in bar (gauge).
        theta_dot : float or array_like
            Angular velocity in rad/s (friction opposes it).
        """
        ...

    def joint_stiffness(self, theta: ArrayLike, p1: ArrayLike,
                        p2: ArrayLike) -> np.ndarray:
        """Static joint stiffness K = −∂T/∂θ in N·m/rad, without friction.

        The simulator records it (``Trace.stiffness``); the dynamics use only the torque.

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : float or array_like
            Chamber pressures in bar (gauge).
        """
        ...


@runtime_checkable
class RigPlant(Plant, Protocol):
    """A :class:`Plant` the virtual rig (:class:`~recopt.plant.VirtualRig`) can measure:
    it also says what a rig reads with one chamber pressurised and the other vented."""

    def chamber_torque(self, chamber: int, theta: ArrayLike, pressure: ArrayLike,
                       theta_dot: ArrayLike = 0.0) -> np.ndarray:
        """What a rig reads with only ``chamber`` pressurised, in that chamber's direction,
        N·m (the torque-map CSV convention).

        Parameters
        ----------
        chamber : {1, 2}
            The pressurised chamber.
        theta : float or array_like
            Joint angle in rad.
        pressure : float or array_like
            That chamber's pressure in bar.
        theta_dot : float or array_like
            Angular velocity in rad/s (friction opposes it).
        """
        ...


#: The members of :class:`Plant`, every one required.
PLANT_MEMBERS: tuple[str, ...] = ("theta_range", "joint_torque", "joint_stiffness")
_MISSING = object()


def require_plant(plant: object, where: str = "simulate", rig: bool = False) -> None:
    """Refuse an object that is not a :class:`Plant` (or :class:`RigPlant`), naming what it
    lacks.

    Checked without calling the plant: the members of :class:`Plant` are there (and the
    two methods callable), ``theta_range`` is two finite angles low < high, and a
    ``hysteresis`` element, if the plant has one that is not None, has a ``state`` method
    and ``joint_torque`` takes ``slip``; with ``rig`` also a callable ``chamber_torque``.

    Parameters
    ----------
    plant : object
        The candidate.
    where : str
        Who asks (opens the message).
    rig : bool
        Also require what the virtual rig reads, ``chamber_torque`` (a :class:`RigPlant`).

    Raises
    ------
    ArgumentTypeError
        A member is missing or not callable, or ``hysteresis`` is not an element; the
        message names them and, for a fitted model or a function, the adapter to use.
    ConfigurationError
        ``theta_range`` is not two finite angles with low < high.
    """
    name = type(plant).__name__
    missing = [m for m in PLANT_MEMBERS
               if inspect.getattr_static(plant, m, _MISSING) is _MISSING]
    if missing:
        raise ArgumentTypeError(
            f"{where} needs a plant with theta_range, joint_torque(theta, p1, p2, "
            f"theta_dot) and joint_stiffness(theta, p1, p2) (recopt.plant.Plant); {name} "
            f"has no {', '.join(repr(m) for m in missing)}{_hint(plant)}")
    if rig and not callable(getattr(plant, "chamber_torque", None)):
        raise ArgumentTypeError(
            f"{where} needs a plant it can measure chamber by chamber, with "
            f"chamber_torque(chamber, theta, pressure, theta_dot) (recopt.plant.RigPlant); "
            f"{name} has no 'chamber_torque'")
    for m in ("joint_torque", "joint_stiffness"):
        if not callable(getattr(plant, m)):
            raise ArgumentTypeError(f"{where} needs plant.{m} to be a method; {name}.{m} is "
                                    f"a {type(getattr(plant, m)).__name__}")
    rng = plant.theta_range  # type: ignore[attr-defined]
    try:
        lo, hi = (float(v) for v in rng)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{where} needs plant.theta_range to be two angles (low, "
                                 f"high) in rad; {name}.theta_range is {rng!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ConfigurationError(f"{where} needs plant.theta_range finite with low < high; "
                                 f"{name}.theta_range is {(lo, hi)!r} rad")
    element = getattr(plant, "hysteresis", None)
    if element is None:
        return
    if not callable(getattr(element, "state", None)):
        raise ArgumentTypeError(
            f"{where}: {name}.hysteresis must be None or a friction element such as "
            f"recopt.plant.MaxwellSlip (with a state(theta) method); it is "
            f"{type(element).__name__}")
    if not accepts_keyword(plant.joint_torque, "slip"):  # type: ignore[attr-defined]
        raise ArgumentTypeError(
            f"{where}: {name} has a hysteresis element, so its joint_torque must take the "
            f"keyword slip (the element's state in [-1, 1]); joint_torque"
            f"{inspect.signature(plant.joint_torque)} does not")  # type: ignore[attr-defined]


def check_plant_call(plant: Plant, theta: float, p1: float, p2: float,
                     slip: float | None = None, where: str = "simulate") -> None:
    """Call the plant once as the simulator will (at its starting state) and refuse a
    call that fails on its arguments or returns no finite number.

    Parameters
    ----------
    plant : Plant
        A plant :func:`require_plant` passed.
    theta : float
        Joint angle in rad.
    p1, p2 : float
        Chamber pressures in bar.
    slip : float, optional
        The hysteresis element's state; given, ``joint_torque`` is called with it.
    where : str
        Who asks (opens the message).

    Raises
    ------
    ArgumentTypeError
        A method raised TypeError (a wrong signature) or returned something that is not a
        number; the message shows the call.
    ConfigurationError
        A method returned NaN or an infinity.
    """
    extra = {} if slip is None else {"slip": slip}
    calls = (("joint_torque", "N·m", lambda: plant.joint_torque(theta, p1, p2, 0.0, **extra)),
             ("joint_stiffness", "N·m/rad", lambda: plant.joint_stiffness(theta, p1, p2)))
    for method, unit, call in calls:
        args = (f"theta={theta!r}, p1={p1!r}, p2={p2!r}"
                + (", theta_dot=0.0" + (f", slip={slip!r}" if extra else "")
                   if method == "joint_torque" else ""))
        shown = f"{type(plant).__name__}.{method}({args})"
        try:
            value = call()
        except TypeError as e:
            raise ArgumentTypeError(f"{where}: {shown} failed: {e}") from e
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ArgumentTypeError(f"{where}: {shown} returned {value!r}, not a number in "
                                    f"{unit}"[:300]) from None
        if not math.isfinite(number):
            raise ConfigurationError(f"{where}: {shown} returned {number!r}, not a finite "
                                     f"number in {unit}")


def accepts_keyword(method: Any, keyword: str) -> bool:
    """Whether ``method`` can be called with the keyword argument ``keyword`` (True where
    its signature cannot be read: the call will tell).

    Parameters
    ----------
    method : callable
        The function or bound method.
    keyword : str
        The argument's name.
    """
    try:
        params = inspect.signature(method).parameters.values()
    except (TypeError, ValueError):
        return True
    return any((p.name == keyword and p.kind is not p.POSITIONAL_ONLY)
               or p.kind is p.VAR_KEYWORD for p in params)


def _hint(plant: object) -> str:
    """What to use instead, for a fitted model or a function."""
    if all(callable(getattr(plant, m, None)) for m in ("torque", "stiffness")):
        return ("; it looks like a fitted model: make it a plant with "
                "recopt.plant.as_plant(model)")
    if callable(plant):
        return ("; for a torque function tau(theta, p1, p2) use "
                "recopt.plant.as_plant(tau, theta_range=(lo, hi))")
    return ""
