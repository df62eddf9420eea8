"""Unit helpers.

The API of recopt is SI (angle in rad, torque in N·m, stiffness in N·m/rad, time in s) with
pressure in bar (gauge). Degrees and N·m/deg appear only in CSV column names that say so,
in plot labels and in these helpers.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "deg_to_rad",
    "nm_per_deg_to_nm_per_rad",
    "nm_per_rad_to_nm_per_deg",
    "rad_to_deg",
]

_DEG = math.pi / 180.0


def deg_to_rad(angle_deg: ArrayLike) -> np.ndarray | float:
    """Convert an angle from degrees to radians.

    Parameters
    ----------
    angle_deg : float or array_like
        Angle in deg.

    Returns
    -------
    float or ndarray
        Angle in rad.
    """
    return _scalar_or_array(angle_deg, _DEG)


def rad_to_deg(angle_rad: ArrayLike) -> np.ndarray | float:
    """Convert an angle from radians to degrees.

    Parameters
    ----------
    angle_rad : float or array_like
        Angle in rad.

    Returns
    -------
    float or ndarray
        Angle in deg.
    """
    return _scalar_or_array(angle_rad, 1.0 / _DEG)


def nm_per_deg_to_nm_per_rad(stiffness_nm_per_deg: ArrayLike) -> np.ndarray | float:
    """Convert a rotational stiffness from N·m/deg to N·m/rad.

    Parameters
    ----------
    stiffness_nm_per_deg : float or array_like
        Stiffness in N·m/deg (the unit the seed paper quotes, e.g. 0.4 N·m/deg).

    Returns
    -------
    float or ndarray
        Stiffness in N·m/rad (0.4 N·m/deg is about 22.9 N·m/rad).
    """
    return _scalar_or_array(stiffness_nm_per_deg, 1.0 / _DEG)


def nm_per_rad_to_nm_per_deg(stiffness_nm_per_rad: ArrayLike) -> np.ndarray | float:
    """Convert a rotational stiffness from N·m/rad to N·m/deg.

    Parameters
    ----------
    stiffness_nm_per_rad : float or array_like
        Stiffness in N·m/rad.

    Returns
    -------
    float or ndarray
        Stiffness in N·m/deg.
    """
    return _scalar_or_array(stiffness_nm_per_rad, _DEG)


def _scalar_or_array(value: ArrayLike, factor: float) -> np.ndarray | float:
    if np.ndim(value) == 0:
        return float(value) * factor  # type: ignore[arg-type]
    return np.asarray(value, dtype=float) * factor
