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

    **Measured pressures.** A map whose pressures are the sensor's readings rather than
    the nominal steps (every capture a little off its set point) is no grid. Then each
    angle's captures are resampled onto common pressure levels — as many as the median
    angle has captures, evenly spaced over the pressures every angle covers — by linear
    interpolation in pressure at that angle (which is what the bilinear table assumes
    between its nodes anyway); :attr:`resampled` says so.

    Parameters
    ----------
    torque_map : TorqueMap
        Measured map; sweeps are averaged first. Each chamber is measured on a full grid of
        its distinct angles × distinct pressures, or at measured pressures (≥ 2 per angle).

    Raises
    ------
    TorqueMapError
        If a chamber's captures form neither a full grid nor ≥ 2 pressures at each of ≥ 2
        angles over a common pressure range.
    """

    def __init__(self, torque_map: TorqueMap) -> None:
        from scipy.interpolate import RegularGridInterpolator

        avg = torque_map.averaged()
        self._grids: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._interp: dict[int, Any] = {}
        #: Whether measured (non-stepped) pressures were resampled onto common levels.
        self.resampled = False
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
            per_angle = np.bincount(ti, minlength=thetas.size)
            if np.isnan(table).any() and pressures.size > 2 * np.median(per_angle):
                # measured pressures: each sweep's captures resampled onto common levels at
                # each angle, then the sweeps averaged (their pressures differ, so the map's
                # own averaging could not pair them)
                pressures, table = _resample_sweeps(name, c, torque_map)
                self.resampled = True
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


def _resample_sweeps(name: str, chamber: int, tm: TorqueMap) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_resample` per sweep (all captures as one without a sweep column), on the
    levels every sweep covers, averaged over the sweeps."""
    rows = tm.chamber == chamber
    sweeps = [rows] if tm.sweep is None else [rows & (np.asarray(tm.sweep) == s)
                                              for s in np.unique(np.asarray(tm.sweep)[rows])]
    thetas = np.unique(tm.theta[rows])
    parts = [_resample(name, chamber, thetas, tm.theta[sel], tm.pressure[sel], tm.torque[sel])
             for sel in sweeps]
    lo = max(p[0][0] for p in parts)
    hi = min(p[0][-1] for p in parts)
    levels = np.linspace(lo, hi, min(p[0].size for p in parts))
    tables = [np.array([np.interp(levels, lv, row) for row in tab]) for lv, tab in parts]
    return levels, np.mean(tables, axis=0)


def _resample(name: str, chamber: int, thetas: np.ndarray, theta: np.ndarray,
              pressure: np.ndarray, torque: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each angle's (pressure, torque) captures interpolated linearly onto common pressure
    levels: (levels, table angle × level)."""
    lows, highs, counts = [], [], []
    for t in thetas:
        sel = theta == t
        if np.unique(pressure[sel]).size < 2:
            raise TorqueMapError(
                f"{name}: chamber {chamber} has fewer than 2 pressures at "
                f"{np.rad2deg(t):g} deg; a look-up table needs two or more at every angle")
        lows.append(pressure[sel].min())
        highs.append(pressure[sel].max())
        counts.append(sel.sum())
    lo, hi = max(lows), min(highs)
    if not hi > lo:
        raise TorqueMapError(
            f"{name}: chamber {chamber}'s angles share no pressure range (the highest lowest "
            f"pressure is {lo:g} bar, the lowest highest {hi:g} bar)")
    levels = np.linspace(lo, hi, max(2, int(np.median(counts))))
    table = np.empty((thetas.size, levels.size))
    for i, t in enumerate(thetas):
        sel = theta == t
        order = np.argsort(pressure[sel])
        table[i] = np.interp(levels, pressure[sel][order], torque[sel][order])
    return levels, table
