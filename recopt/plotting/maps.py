"""Figures of the rig's torque maps and the fits to them: the maps, the fitted curves,
their residuals, the friction hysteresis, torque over pressure, and the model against a
joint measurement.

A map at nominally stepped pressures is drawn one line per pressure with a legend; one at
measured pressures (more distinct values than :data:`MAX_PRESSURE_LEVELS`), as points
coloured by pressure with a colour bar.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .style import DEG_PER_RAD, add_rad_axis, new_figure, number_text

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..data import TorqueMap
    from ..model import FitReport, ModelLike, RECModel, SplineModel, Validation

__all__ = ["MAX_PRESSURE_LEVELS", "plot_fit", "plot_hysteresis", "plot_pressure_fits",
           "plot_residuals", "plot_torque_map", "plot_validation"]


#: More distinct pressures than this (measured rather than nominally stepped ones) are
#: drawn as points coloured by pressure with a colour bar instead of one legend entry each.
MAX_PRESSURE_LEVELS = 16


def _pressure_legend(ax: Any) -> None:
    """The stepped pressures' legend, beside the axes (inside, it covers the curves)."""
    ax.legend(title="pressure", fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0))


def _stepped(pressures: ArrayLike) -> bool:
    return np.unique(np.asarray(pressures, float)).size <= MAX_PRESSURE_LEVELS


def _pressure_scatter(fig: Figure, axes: list, theta: list, values: list,
                      pressures: list) -> Any:
    """Points (θ in deg, value) coloured by their pressure on each axes, one colour bar."""
    from matplotlib.colors import Normalize

    p_all = np.concatenate([np.asarray(p, float) for p in pressures])
    norm = Normalize(float(p_all.min()), float(p_all.max()))
    sc = None
    for ax, th, v, p in zip(axes, theta, values, pressures):
        sc = ax.scatter(np.asarray(th) * DEG_PER_RAD, v, c=p, cmap="viridis", norm=norm, s=7)
    assert sc is not None
    fig.colorbar(sc, ax=axes, label="measured pressure [bar]", shrink=0.9)
    return norm


def _levels(pressures: ArrayLike) -> np.ndarray:
    """Pressures to draw a fit at, for measured pressures: the means of the clusters the
    readings form around their set points (split where a gap is 10 × the median gap), or
    six evenly spaced ones if they form no more than one or more than the legend limit."""
    u = np.unique(np.asarray(pressures, float))
    gaps = np.diff(u)
    cut = np.flatnonzero(gaps > 10 * np.median(gaps)) + 1 if gaps.size else np.array([], int)
    clusters = np.split(u, cut)
    if 2 <= len(clusters) <= MAX_PRESSURE_LEVELS:
        return np.array([c.mean() for c in clusters])
    return np.linspace(u.min(), u.max(), 6)


def _pressure_colors(pressures: ArrayLike) -> dict[float, tuple]:
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    levels = sorted(float(p) for p in np.asarray(pressures, float).ravel())
    n = max(len(levels) - 1, 1)
    return {p: cmap(0.9 * i / n) for i, p in enumerate(levels)}


def plot_torque_map(torque_map: TorqueMap, title: str | None = None) -> Figure:
    """Measured torque over angle per chamber and pressure (seed Fig. 6).

    Up and down sweeps are drawn thin (▲ / ▼), their average thick: the gap is the
    friction hysteresis the average cancels.
    """
    fig, axes = new_figure()
    avg = torque_map.averaged()
    measured = not _stepped(avg.pressure)
    if measured:  # points with a colour bar
        rows = [avg.rows(c) for c in (1, 2)]
        _pressure_scatter(fig, axes, [avg.theta[r] for r in rows], [avg.torque[r] for r in rows],
                          [avg.pressure[r] for r in rows])
    for ax, c in zip(axes, (1, 2)):
        if not measured:  # one line per nominal pressure, with both sweeps
            pressures = np.unique(avg.pressure[avg.rows(c)])
            colors = _pressure_colors(pressures)
            for p in pressures:
                col = colors[p]
                if torque_map.sweep is not None:
                    for s, marker in (("up", "^"), ("down", "v")):
                        sel = (torque_map.chamber == c) & (torque_map.pressure == p) & (
                            torque_map.sweep == s)
                        order = np.argsort(torque_map.theta[sel])
                        ax.plot(torque_map.theta[sel][order] * DEG_PER_RAD,
                                torque_map.torque[sel][order], marker=marker, ms=3, lw=0.6,
                                color=col, alpha=0.6)
                sel = (avg.chamber == c) & (avg.pressure == p)
                order = np.argsort(avg.theta[sel])
                ax.plot(avg.theta[sel][order] * DEG_PER_RAD, avg.torque[sel][order], lw=2,
                        color=col, label=f"{p:g} bar")
        ax.set_title(f"chamber {c}" + (" (drives θ up)" if c == 2 else " (drives θ down)"))
        ax.set_xlabel("joint angle θ [deg]")
        ax.set_ylabel(f"torque τ{c} [N·m]")
        ax.grid(alpha=0.3)
    if measured:
        fig.suptitle(title or "Measured torque maps (pressures as measured; up and down "
                     "sweeps apart)")
    else:
        _pressure_legend(axes[1])
        fig.suptitle(title or "Measured torque maps: up ▲ / down ▼ sweeps and their average")
    return fig


def _fit_title(model: ModelLike, c: int) -> str:
    """The title of chamber ``c``'s panel of :func:`plot_fit`: the model's form."""
    m: Any = model  # the family's own members
    if hasattr(m, "alpha"):
        return (f"chamber {c}: α{c}(θ)·p + β{c}(θ), degrees "
                f"{m.alpha[c - 1].size - 1}/{m.beta[c - 1].size - 1}")
    n_t, n_p = (int(k.size) - 8 for k in (m.knots_theta, m.knots_pressure))
    return f"chamber {c}: cubic spline in (θ, p), {n_t}×{n_p} interior knots"


def plot_fit(model: RECModel | SplineModel, torque_map: TorqueMap) -> Figure:
    """Fitted chamber polynomials over the averaged measurements (seed Fig. 9)."""
    from matplotlib import colormaps

    fig, axes = new_figure()
    avg = torque_map.averaged()
    lo, hi = model.theta_range
    th = np.linspace(lo, hi, 200)
    measured = not _stepped(avg.pressure)
    if measured:  # points with a colour bar, the fit at the readings' clusters
        rows = [avg.rows(c) for c in (1, 2)]
        norm = _pressure_scatter(fig, axes, [avg.theta[r] for r in rows],
                                 [avg.torque[r] for r in rows], [avg.pressure[r] for r in rows])
        levels = _levels(avg.pressure)
    for ax, c in zip(axes, (1, 2)):
        if measured:
            for p in levels:
                ax.plot(th * DEG_PER_RAD, model.chamber_torque(c, th, p), lw=1.4,
                        color=colormaps["viridis"](norm(p)))
            ax.set_title(f"chamber {c}: fit at {levels.size} pressures (lines)")
        else:  # dots and the fit at each nominal pressure
            pressures = np.unique(avg.pressure[avg.rows(c)])
            colors = _pressure_colors(pressures)
            for p in pressures:
                sel = (avg.chamber == c) & (avg.pressure == p)
                ax.plot(avg.theta[sel] * DEG_PER_RAD, avg.torque[sel], "o", ms=3.5,
                        color=colors[p])
                ax.plot(th * DEG_PER_RAD, model.chamber_torque(c, th, p), lw=1.6,
                        color=colors[p], label=f"{p:g} bar")
            ax.set_title(_fit_title(model, c))
        ax.set_xlabel("joint angle θ [deg]")
        ax.set_ylabel(f"torque τ{c} [N·m]")
        ax.grid(alpha=0.3)
    if measured:
        fig.suptitle("Fit (lines) of the captures (points by measured pressure; up and down "
                     "sweeps apart: no two share a pressure)")
    else:
        _pressure_legend(axes[1])
        fig.suptitle("Polynomial fit (lines) of the sweep-averaged maps (dots)")
    return fig


def plot_residuals(report: FitReport) -> Figure:
    """Fit residuals (measured − fitted) over angle, coloured by pressure."""
    fig, axes = new_figure()
    measured = not _stepped(np.concatenate([ch.pressure for ch in report.chambers]))
    if measured:  # points with a colour bar
        _pressure_scatter(fig, axes, [ch.theta for ch in report.chambers],
                          [ch.residual for ch in report.chambers],
                          [ch.pressure for ch in report.chambers])
    for ax, ch in zip(axes, report.chambers):
        if not measured:  # one line per nominal pressure
            pressures = np.unique(ch.pressure)
            colors = _pressure_colors(pressures)
            for p in pressures:
                sel = ch.pressure == p
                order = np.argsort(ch.theta[sel])
                ax.plot(ch.theta[sel][order] * DEG_PER_RAD, ch.residual[sel][order], "o-",
                        ms=3, lw=0.8, color=colors[p], label=f"{p:g} bar")
        ax.axhline(0, color="k", lw=0.8)
        ax.set_title(f"chamber {ch.chamber}\nRMSE {ch.rmse:.3f} N·m, max {ch.max_error:.3f} "
                     f"N·m, R² {ch.r2:.5f}", fontsize=10)
        ax.set_xlabel("joint angle θ [deg]")
        ax.set_ylabel("residual [N·m]")
        ax.grid(alpha=0.3)
    if not measured:
        _pressure_legend(axes[1])
    fig.suptitle("Fit residuals: what the polynomial form does not capture")
    return fig


def plot_hysteresis(torque_map: TorqueMap) -> Figure:
    """Friction hysteresis half-width (down − up)/2 over angle per chamber."""
    est = torque_map.hysteresis()
    fig, axes = new_figure(ncols=1, width=7.0, height=4.0)
    ax = axes[0]
    top = 0.0
    for c, style in ((1, "o-"), (2, "s--")):  # two styles: equal gaps stay both visible
        th, hw = est.by_angle(c)
        ax.plot(th * DEG_PER_RAD, hw, style, ms=4 if c == 1 else 3, label=f"chamber {c}")
        top = max(top, float(np.max(hw)))
    ax.set_xlabel("joint angle θ [deg]")
    ax.set_ylabel("hysteresis half-width [N·m]")
    ax.set_title("Friction estimate from the up/down sweep gap (mean over pressure)")
    ax.set_ylim(0.0, 1.35 * top if top > 0 else 1.0)  # room above the curves for the legend
    ax.grid(alpha=0.3)
    ax.legend(loc="upper center", ncols=2)
    return fig


def plot_pressure_fits(torque_map: TorqueMap, models: dict[str, Any],
                       angles_deg: Sequence[float] = (-25.0, 0.0, 25.0)) -> Figure:
    """Each chamber's measured torque over its pressure at a few angles, with the fits of
    each model family: where a linear-in-pressure model misses a muscle's slack knee.

    Parameters
    ----------
    torque_map : TorqueMap
        The rig's captures (sweep-averaged here).
    models : dict
        Label → fitted model (``chamber_torque(c, θ, p)``).
    angles_deg : sequence of float
        Angles to show, deg (the nearest measured ones are used).
    """
    fig, axes = new_figure()
    avg = torque_map.averaged()
    styles = ("--", "-", ":")
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red")
    for ax, c in zip(axes, (1, 2)):
        rows = avg.rows(c)
        measured = np.unique(avg.theta[rows])
        for j, a in enumerate(angles_deg):
            th = float(measured[np.argmin(np.abs(measured - math.radians(a)))])
            sel = rows[np.isclose(avg.theta[rows], th)]
            order = np.argsort(avg.pressure[sel])
            ax.plot(avg.pressure[sel][order], avg.torque[sel][order], "o", ms=4,
                    color=colors[j % 4],
                    label=f"measured, θ = {number_text(math.degrees(th), '.3g')}°")
            p = np.linspace(0.0, float(avg.pressure[sel].max()), 200)
            for k, (label, model) in enumerate(models.items()):
                ax.plot(p, model.chamber_torque(c, th, p), styles[k % 3], lw=1.4,
                        color=colors[j % 4], label=label if j == 0 else None)
        ax.set_title(f"chamber {c}")
        ax.set_xlabel("pressure p [bar]")
        ax.set_ylabel(f"torque τ{c} [N·m]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper left")
    fig.suptitle("Torque over pressure: measurements and each model's fit")
    return fig


def plot_validation(validations: Sequence[Validation]) -> Figure:
    """Joint torque and stiffness errors over angle for several model variants."""
    fig, axes = new_figure()
    for v in validations:
        th = np.unique(v.theta)
        idx = np.searchsorted(th, v.theta)

        def worst(e: np.ndarray, th: np.ndarray = th, idx: np.ndarray = idx) -> np.ndarray:
            out = np.zeros(th.size)
            np.maximum.at(out, idx, np.abs(e))
            return out

        axes[0].plot(th * DEG_PER_RAD, worst(v.torque_error), "o-", ms=3,
                     label=f"passive={v.passive!r}: RMSE {v.torque_rmse:.2f} N·m")
        if np.all(np.isfinite(v.stiffness_error)):
            axes[1].plot(th * DEG_PER_RAD, worst(v.stiffness_error) / DEG_PER_RAD, "o-",
                         ms=3, label=f"passive={v.passive!r}: RMSE "
                         f"{v.stiffness_rmse / DEG_PER_RAD:.3f} N·m/deg")
    axes[0].set_ylabel("max |torque error| over pressures [N·m]")
    axes[1].set_ylabel("max |stiffness error| over pressures [N·m/deg]")
    for ax in axes:
        ax.set_xlabel("joint angle θ [deg]")
        ax.grid(alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=8)
            ax.set_yscale("log")
        else:
            ax.text(0.5, 0.5, "no stiffness measured", transform=ax.transAxes, ha="center")
    add_rad_axis(axes[1])  # after the log scale, which would reset its tick labels
    fig.suptitle("Model vs. both-chambers measurement on the virtual rig")
    return fig
