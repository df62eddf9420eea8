"""Look-up tables of the measured torque maps and the torque-only inversion (seed Eq. 3)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import TorqueMapError
from ._torque_map import TorqueMap

__all__ = ["TorqueLookup"]


class TorqueLookup:
    """Regular-grid look-up tables of both chambers' (sweep-averaged) torque maps.

    Torque is interpolated bilinearly in (θ, p) with scipy's ``RegularGridInterpolator``;
    outside the measured grid the query is clamped to the grid edge (a look-up table has
    nothing to say beyond its data). This is the data-map model the seed uses for
    torque-only control; it knows nothing about stiffness.

    Parameters
    ----------
    torque_map : TorqueMap
        Measured map; sweeps are averaged first. Each chamber must be measured on a full
        grid of its distinct angles × distinct pressures.

    Raises
    ------
    TorqueMapError
        If a chamber's captures do not form a full grid, or it has fewer than two angles or
        pressures.
    """

    def __init__(self, torque_map: TorqueMap) -> None:
        from scipy.interpolate import RegularGridInterpolator

        avg = torque_map.averaged()
        self._grids: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._interp: dict[int, Any] = {}
        name = torque_map.source or "torque map"
        for c in (1, 2):
            idx = avg.rows(c)
            thetas, pressures = avg.distinct(c)
            if thetas.size < 2 or pressures.size < 2:
                raise TorqueMapError(
                    f"{name}: chamber {c} needs at least 2 angles and 2 pressures for a look-up "
                    f"table, has {thetas.size} and {pressures.size}"
                )
            table = np.full((thetas.size, pressures.size), np.nan)
            ti = np.searchsorted(thetas, avg.theta[idx])
            pi = np.searchsorted(pressures, avg.pressure[idx])
            table[ti, pi] = avg.torque[idx]
            holes = np.argwhere(np.isnan(table))
            if holes.size:
                t, p = holes[0]
                raise TorqueMapError(
                    f"{name}: chamber {c} is not measured on a full grid: {len(holes)} of "
                    f"{table.size} angle×pressure points are missing, e.g. "
                    f"{np.rad2deg(thetas[t]):g} deg at {pressures[p]:g} bar"
                )
            self._grids[c] = (thetas, pressures, table)
            self._interp[c] = RegularGridInterpolator((thetas, pressures), table)

    def grid(self, chamber: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Angles (rad), pressures (bar) and the torque table (N·m, angle × pressure)."""
        return self._grids[_chamber(chamber)]

    def chamber_torque(self, chamber: int, theta: ArrayLike, pressure: ArrayLike) -> np.ndarray:
        """Interpolated single-chamber torque in N·m; broadcasting.

        Parameters
        ----------
        chamber : {1, 2}
            The chamber.
        theta : float or array_like
            Joint angle in rad.
        pressure : array_like
            That chamber's pressure in bar.
        """
        thetas, pressures, _ = self._grids[_chamber(chamber)]
        t, p = np.broadcast_arrays(np.asarray(theta, float), np.asarray(pressure, float))
        pts = np.stack(
            [np.clip(t, thetas[0], thetas[-1]), np.clip(p, pressures[0], pressures[-1])], -1
        )
        return self._interp[chamber](pts.reshape(-1, 2)).reshape(t.shape)

    def pressures_for_torque(
        self, theta: ArrayLike, torque_d: ArrayLike, vent_pressure: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Torque-only inversion of the maps, seed Eq. 3: p = f⁻¹(τ_d, θ).

        The chamber that drives toward the demanded torque is pressurised, the other one is
        vented (one-sided actuation, as the maps were measured). At each angle the map is
        interpolated in angle and inverted in pressure by linear interpolation; a demand
        beyond the map's range gets the map's extreme pressure.

        Parameters
        ----------
        theta : array_like
            Joint angle in rad.
        torque_d : array_like
            Desired joint torque in N·m.
        vent_pressure : float
            Pressure reported for the vented chamber, bar. The maps were measured with it
            at 0 bar; a controller with a passive floor reports its floor here.

        Returns
        -------
        p1, p2 : ndarray
            Chamber pressures in bar.

        Raises
        ------
        TorqueMapError
            If a chamber's torque does not increase with pressure at some angle, so the
            map cannot be inverted.
        """
        t, tau = np.broadcast_arrays(np.asarray(theta, float), np.asarray(torque_d, float))
        out = {}
        for c, demand in ((2, tau), (1, -tau)):
            thetas, pressures, table = self._grids[c]
            # torque at each grid pressure, interpolated to each queried angle
            cols = np.stack(
                [np.interp(t.ravel(), thetas, table[:, k]) for k in range(pressures.size)], -1
            )
            if np.any(np.diff(cols, axis=1) <= 0):
                raise TorqueMapError(
                    f"chamber {c}: torque does not increase with pressure at every angle; "
                    "the map cannot be inverted for torque-only control"
                )
            d = demand.ravel()
            # vectorised np.interp along pressure for each row
            k = np.clip(np.sum(cols <= d[:, None], axis=1) - 1, 0, pressures.size - 2)
            rows = np.arange(d.size)
            lo, hi = cols[rows, k], cols[rows, k + 1]
            frac = np.clip((d - lo) / (hi - lo), 0.0, 1.0)
            p = pressures[k] + frac * (pressures[k + 1] - pressures[k])
            # below the map's lowest pressure: vented is the best this chamber can do
            p = np.where(d <= cols[:, 0], pressures[0], p)
            out[c] = (p.reshape(t.shape), cols[:, 0].reshape(t.shape))
        # chamber 2 acts when the demand is above what the vented actuator gives
        vented_joint = out[2][1]
        use2 = tau >= vented_joint
        p2 = np.where(use2, out[2][0], vent_pressure)
        p1 = np.where(use2, vent_pressure, out[1][0])
        return p1, p2


def _chamber(chamber: int) -> int:
    if chamber not in (1, 2):
        raise TorqueMapError(f"chamber must be 1 or 2, got {chamber!r}")
    return chamber
