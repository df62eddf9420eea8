"""Model validation against joint measurements with both chambers pressurised."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ModelError
from ._protocol import ModelLike

__all__ = ["Validation", "validate"]


@dataclass(frozen=True)
class Validation:
    """Model predictions against measured joint torque (and stiffness).

    Attributes
    ----------
    passive : str
        The model's passive mode.
    torque_rmse, torque_max : float
        RMS and largest absolute torque error (model − measured), N·m.
    stiffness_rmse, stiffness_max : float
        The same for stiffness, N·m/rad (NaN without stiffness measurements).
    theta, p1, p2 : ndarray
        Points (rad, bar).
    torque_error, stiffness_error : ndarray
        Model − measured at each point, N·m and N·m/rad.
    """

    passive: str
    torque_rmse: float
    torque_max: float
    stiffness_rmse: float
    stiffness_max: float
    theta: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    torque_error: np.ndarray
    stiffness_error: np.ndarray


def validate(
    model: ModelLike,
    theta: ArrayLike,
    p1: ArrayLike,
    p2: ArrayLike,
    torque: ArrayLike,
    stiffness: ArrayLike | None = None,
) -> Validation:
    """Compare a model with measured joint torque (and stiffness) at given points.

    Parameters
    ----------
    model : ModelLike
        The model to check (either family: its ``torque`` and ``stiffness``).
    theta : array_like
        Joint angles in rad.
    p1, p2 : array_like
        Chamber pressures in bar.
    torque : array_like
        Measured joint torque in N·m (sweep-averaged, so friction cancels).
    stiffness : array_like, optional
        Measured joint stiffness in N·m/rad.

    Returns
    -------
    Validation
        Errors model − measurement and their RMS and maximum.
    """
    arrays = [np.asarray(a, float) for a in (theta, p1, p2, torque)]
    try:
        th, q1, q2, tq = np.broadcast_arrays(*arrays)
    except ValueError as e:
        raise ModelError(f"validate: theta, p1, p2 and torque do not broadcast: {e}") from None
    te = np.asarray(model.torque(th, q1, q2)) - tq
    if stiffness is None:
        ke = np.full(te.shape, np.nan)
    else:
        ke = np.asarray(model.stiffness(th, q1, q2)) - np.broadcast_to(
            np.asarray(stiffness, float), te.shape)

    def rms(e: np.ndarray) -> float:
        return float(np.sqrt(np.mean(e**2)))

    return Validation(
        passive=str(getattr(model, "passive", "once")),
        torque_rmse=rms(te),
        torque_max=float(np.max(np.abs(te))),
        stiffness_rmse=rms(ke),
        stiffness_max=float(np.max(np.abs(ke))),
        theta=th, p1=q1, p2=q2, torque_error=te, stiffness_error=ke,
    )
