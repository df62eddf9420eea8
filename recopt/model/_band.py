"""What both families' hysteresis bands share: the check that a map's up and down sweeps
cover the same points, and :class:`BandFit`, how well a chamber's band fits its half gaps.
Imports nothing of the package but ``recopt.errors``."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import TorqueMapError

if TYPE_CHECKING:
    from ..data import TorqueMap

__all__ = ["BandFit", "check_sweeps"]


@dataclass(frozen=True)
class BandFit:
    """How well one chamber's hysteresis band fits the half gaps between its down and up
    sweeps (``TorqueMap.hysteresis``).

    Attributes
    ----------
    chamber : int
        1 or 2.
    n_points : int
        Points measured in both sweeps.
    rmse, max_error : float
        Root-mean-square and largest absolute residual, N·m.
    mean_half_gap : float
        Mean measured half gap, N·m (the band's typical amplitude).
    theta, pressure, residual : ndarray
        Angle (rad), pressure (bar) and residual measured − fitted half gap (N·m).
    """

    chamber: int
    n_points: int
    rmse: float
    max_error: float
    mean_half_gap: float
    theta: np.ndarray
    pressure: np.ndarray
    residual: np.ndarray


def check_sweeps(tm: TorqueMap, name: str) -> None:
    """Refuse a map for a band fit unless both chambers were measured in both sweeps at
    every captured point.

    Raises
    ------
    TorqueMapError
        Without a sweep column or with one direction only, or naming the first point
        measured in one sweep and not the other.
    """
    if not tm.has_sweeps:
        raise TorqueMapError(f"{name}: hysteresis=True needs both an 'up' and a 'down' sweep "
                             "(the 'sweep' column); this map has no sweep column or one "
                             "direction only")
    sweep = np.asarray(tm.sweep)
    for c in (1, 2):
        rows = tm.chamber == c
        points = {s: {(float(t), float(p)) for t, p in zip(tm.theta[rows & (sweep == s)],
                                                           tm.pressure[rows & (sweep == s)])}
                  for s in ("up", "down")}
        for have, lack in (("up", "down"), ("down", "up")):
            missing = sorted(points[have] - points[lack])
            if missing:
                t, p = missing[0]
                raise TorqueMapError(
                    f"{name}: hysteresis=True needs both sweeps at every point; chamber {c} "
                    f"has {len(missing)} point(s) measured '{have}' but not '{lack}', the "
                    f"first at theta = {math.degrees(t):g} deg, pressure = {p:g} bar")
