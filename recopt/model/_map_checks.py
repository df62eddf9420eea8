"""The checks a torque map passes before a model of either family is fitted to it: what
no actuator's map can hold (:func:`check_plausible`, no override) and what is physically
implausible for an antagonistic actuator (:func:`check_map_semantics`, which
``check_semantics=False`` skips)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..errors import TorqueMapError

if TYPE_CHECKING:
    from ..data import TorqueMap

__all__ = ["ABSOLUTE_PRESSURE_FLOOR", "ANGLE_SPAN_UNIT_LIMITS", "ATMOSPHERE_BAR",
           "PRESSURE_LIMIT", "PRESSURE_UNIT_LIMIT", "TORQUE_LIMIT", "TORQUE_UNIT_LIMIT",
           "check_map", "check_map_semantics", "check_plausible"]

#: What no torque map of a pneumatic or hydraulic REC actuator holds: beyond these the fit
#: refuses the data (N·m, bar, rad of angle span).
TORQUE_LIMIT = 1e5
PRESSURE_LIMIT = 1e3
#: Largest pressure (bar) a pneumatic map may hold before the semantic checks take its
#: pressures for kPa or psi written as bar (industrial supplies are ≤ 10 bar).
PRESSURE_UNIT_LIMIT = 16.0
#: Largest torque (N·m) a map may hold before the semantic checks take its torques for
#: N·mm or N·cm written as N·m (pneumatic REC and muscle joints reach tens of N·m; the
#: refusal without override is at TORQUE_LIMIT).
TORQUE_UNIT_LIMIT = 1000.0
#: A map whose lowest pressure, in each chamber, is at least this (bar) has no capture of
#: the vented chamber near 0 bar gauge: the semantic checks take it for absolute pressures
#: (a vented chamber reads ≈ 1.013 bar absolute).
ABSOLUTE_PRESSURE_FLOOR = 0.8
#: Atmospheric pressure, bar (the offset between absolute and gauge readings).
ATMOSPHERE_BAR = 1.01325
#: Angle spans (deg) outside which the semantic checks take the angles for radians written
#: as degrees (below 2π = 6.28: any span up to a full turn, in radians, read as degrees)
#: or for degrees given as radians (above 180: an antagonistic joint's range is under
#: half a turn).
ANGLE_SPAN_UNIT_LIMITS = (2 * math.pi, 180.0)


def check_map(tm: TorqueMap, name: str, semantics: bool) -> None:
    """:func:`check_plausible`, then (``semantics``) :func:`check_map_semantics`.

    Parameters
    ----------
    tm : TorqueMap
        The measured map.
    name : str
        The map's name in messages.
    semantics : bool
        Also refuse a map whose physics is implausible (a fit's ``check_semantics``).

    Raises
    ------
    TorqueMapError
        Naming the chamber and the evidence.
    """
    check_plausible(tm, name)
    if semantics:
        check_map_semantics(tm, name)


def check_plausible(tm: TorqueMap, name: str) -> None:
    """Refuse what cannot be a torque map of any actuator (no override): torques beyond
    :data:`TORQUE_LIMIT`, pressures beyond :data:`PRESSURE_LIMIT`, angles spanning more
    than a full turn.

    Parameters
    ----------
    tm : TorqueMap
        The measured map.
    name : str
        The map's name in messages.

    Raises
    ------
    TorqueMapError
        Naming the data row or the span.
    """
    for label, values, limit, unit in (("torque", np.abs(tm.torque), TORQUE_LIMIT, "N·m"),
                                       ("pressure", tm.pressure, PRESSURE_LIMIT, "bar")):
        i = int(np.argmax(values))
        if values[i] > limit:
            raise TorqueMapError(
                f"{name}: data row {i + 1} has a {label} of {float(values[i]):.6g} {unit}, "
                f"beyond {limit:g} {unit}; this cannot be a torque map of an REC actuator")
    span = float(np.ptp(tm.theta))
    if span > 2 * math.pi:
        raise TorqueMapError(
            f"{name}: the angles span {math.degrees(span):.6g} deg, more than a full turn; "
            "were degrees given where radians are expected?")



def check_map_semantics(tm: TorqueMap, name: str | None = None) -> None:
    """Refuse a torque map whose physics is implausible for an antagonistic actuator, with
    the evidence and the fix (``recopt.fit(..., check_semantics=False)`` skips this for the
    rare real case).

    * **Sign convention**: each chamber's torque must rise with its own pressure (the CSV
      holds it in the chamber's working direction; chamber 1's column is the negated joint
      torque). A chamber whose torque per bar (the least-squares slope over the pressures
      at each angle) is negative at more than half of its angles, with a mean 3 standard
      errors below zero, was written with the wrong sign — typically chamber 1 left as the
      raw joint torque.
    * **Swapped chambers or a reversed angle**: a chamber weakens as it expands (an REC
      chamber unfolds, a muscle shortens), so chamber 2's torque per bar falls with the
      angle and chamber 1's rises — what gives the joint its positive, pressure-adjustable
      stiffness. Both trends reversed, each by 3 standard errors, means the chambers'
      labels are swapped or the angle's sign is.
    * **Units**: pressures above 16 bar (``PRESSURE_UNIT_LIMIT``) are kPa or psi written
      as bar; torques above 1,000 N·m (``TORQUE_UNIT_LIMIT``) N·mm or N·cm written as N·m;
      no capture below 0.8 bar in either chamber (``ABSOLUTE_PRESSURE_FLOOR``) absolute
      pressures written as gauge; an angle span under 6.3° is radians written into the
      ``theta_deg`` column, one over 180° (``ANGLE_SPAN_UNIT_LIMITS``) degrees given where
      radians are expected.

    Parameters
    ----------
    tm : TorqueMap
        The measured map (sweeps are averaged here).
    name : str, optional
        The map's name in messages (default its ``source``).

    Raises
    ------
    TorqueMapError
        Naming the chamber and the evidence.
    """
    name = name or tm.source or "torque map"
    override = ("or pass check_semantics=False (CLI: --no-semantic-checks) if the map really "
                "is")
    p_max = float(tm.pressure.max())
    if p_max > PRESSURE_UNIT_LIMIT:
        row = int(np.argmax(tm.pressure)) + 1
        raise TorqueMapError(
            f"{name}: pressures reach {p_max:.6g} bar (data row {row}), beyond the "
            f"{PRESSURE_UNIT_LIMIT:g} bar of any pneumatic actuator: in kPa that would be "
            f"{p_max / 100:.3g} bar, in psi {p_max / 14.5038:.3g} bar. Write pressure_bar in "
            f"bar (kPa ÷ 100, psi ÷ 14.5038), {override} in bar")
    t_abs = np.abs(tm.torque)
    t_max = float(t_abs.max())
    if t_max > TORQUE_UNIT_LIMIT:
        row = int(np.argmax(t_abs)) + 1
        raise TorqueMapError(
            f"{name}: column torque_nm reaches {t_max:.6g} N·m (data row {row}; range "
            f"{float(tm.torque.min()):.6g} to {float(tm.torque.max()):.6g}), beyond the "
            f"{TORQUE_UNIT_LIMIT:g} N·m of a pneumatic REC or muscle joint: in N·mm that would "
            f"be {t_max / 1000:.3g} N·m, in N·cm {t_max / 100:.3g} N·m. Write torque_nm in "
            f"N·m (N·mm ÷ 1000, N·cm ÷ 100), {override} in N·m")
    lowest = [float(tm.pressure[tm.chamber == c].min()) for c in (1, 2)]
    # several levels, none near 0 bar (one level is the fit's own complaint)
    levels = min(np.unique(tm.pressure[tm.chamber == c]).size for c in (1, 2))
    if min(lowest) >= ABSOLUTE_PRESSURE_FLOOR and levels >= 2:
        raise TorqueMapError(
            f"{name}: column pressure_bar has no capture near 0 bar: chamber 1's lowest "
            f"pressure is {lowest[0]:.4g} bar, chamber 2's {lowest[1]:.4g} bar (range "
            f"{float(tm.pressure.min()):.4g} to {p_max:.4g} bar). Absolute pressures? A "
            f"vented chamber reads {ATMOSPHERE_BAR:.4g} bar absolute, 0 bar gauge; "
            f"pressure_bar is gauge: subtract {ATMOSPHERE_BAR:g} bar from absolute readings "
            f"(and measure the vented chamber, where the passive torque is read), {override} "
            "gauge and never vented")
    span = math.degrees(float(np.ptp(tm.theta)))
    low, high = ANGLE_SPAN_UNIT_LIMITS
    if 0 < span < low:
        raise TorqueMapError(
            f"{name}: the angles span only {span:.3g} deg, under {low:.3g} deg: that looks like "
            f"radians written into the theta_deg column ({span:.3g} rad would be "
            f"{math.degrees(span):.3g} deg). Write theta_deg in degrees (rad × 180/π), "
            f"{override} that narrow")
    if span > high:
        raise TorqueMapError(
            f"{name}: the angles span {span:.6g} deg, over {high:g} deg, more than an "
            "antagonistic joint's range: were degrees given where radians are expected "
            "(TorqueMap takes theta in rad; the CSV's theta_deg column is in degrees)? "
            f"Give the angles in the unit expected, {override} that wide")
    avg = tm.averaged()
    slopes: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for c in (1, 2):
        idx = avg.rows(c)
        th, p, y = avg.theta[idx], avg.pressure[idx], avg.torque[idx]
        angles, per = [], []
        for t in np.unique(th):
            sel = th == t
            if np.unique(p[sel]).size >= 2:
                angles.append(t)
                per.append(np.polyfit(p[sel], y[sel], 1)[0])
        slopes[c] = (np.array(angles), np.array(per))
        a, k = slopes[c]
        falling = int(np.sum(k < 0))
        # most angles falling, and clearly (the mean slope 3 standard errors below zero),
        # so that a map of noise is left to the fit's own R² warning
        clear = k.size >= 2 and float(np.mean(k)) < -3.0 * float(np.std(k, ddof=1)) / math.sqrt(
            k.size)
        if k.size and falling > k.size / 2 and (clear or k.size == 1):
            raise TorqueMapError(
                f"{name}: chamber {c}'s torque falls with its own pressure at {falling} of "
                f"{k.size} angles (median {float(np.median(k)):.3g} N·m/bar): the CSV holds "
                f"each chamber's torque in its own working direction, so chamber {c}'s "
                "must rise with its pressure"
                + (" — chamber 1's column is the joint torque negated; was it left as the raw "
                   "joint torque?" if c == 1 else "")
                + f" Negate chamber {c}'s torque_nm, or pass check_semantics=False (CLI: "
                "--no-semantic-checks) if this chamber really weakens with pressure")
    from scipy.stats import linregress

    trends, t_stats = {}, {}
    for c in (1, 2):
        a, k = slopes[c]
        if a.size >= 4 and np.ptp(a) > 0:
            fit_c = linregress(a, k)  # d(torque per bar)/dθ, N·m/(bar·rad), with its error
            trends[c] = float(fit_c.slope)
            t_stats[c] = (float(fit_c.slope / fit_c.stderr) if fit_c.stderr > 0
                          else math.copysign(math.inf, fit_c.slope))
    # both trends reversed, each clearly (3 standard errors): not a map of noise
    if len(trends) == 2 and t_stats[2] > 3.0 and t_stats[1] < -3.0:
        raise TorqueMapError(
            f"{name}: the chambers look swapped (or the angle's sign reversed): chamber 2's "
            f"torque per bar rises with the angle ({trends[2]:+.3g} N·m/(bar·rad)) and "
            f"chamber 1's falls ({trends[1]:+.3g}); a chamber weakens as it expands, so "
            "chamber 2 (which drives the angle up) must weaken as the angle grows and chamber "
            "1 as it shrinks, else the joint's stiffness is negative. Swap the chamber "
            "labels or negate theta_deg, or pass check_semantics=False (CLI: "
            "--no-semantic-checks) if this actuator really stiffens as it expands")
