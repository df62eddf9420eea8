"""Figures: torque maps, fits, residuals, stiffness maps, validation.

Every function returns a :class:`matplotlib.figure.Figure` built without pyplot (no global
state, no display needed); save it with ``fig.savefig(path)``. Angles are drawn in
degrees. Stiffness: the figures that reproduce the seed's (model, feasibility, validation)
draw it in the seed's N·m/deg with a second axis in N·m/rad, the unit of the API and of
every table; the others (experiments, benchmarks, muscle pair) in N·m/rad, with the seed's
N·m/deg on a second axis where an experiment reproduces one of its figures. The data stay
SI.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .bench import BenchResult
    from .data import TorqueMap
    from .model import FitReport, RECModel, Validation
    from .plant import VirtualSREC

__all__ = [
    "plot_benchmark",
    "plot_envelopes",
    "plot_experiment",
    "plot_fit",
    "plot_hysteresis",
    "plot_pressure_fits",
    "plot_region",
    "plot_regions_along_theta",
    "plot_required_pressures",
    "plot_residuals",
    "plot_stiffness",
    "plot_torque_map",
    "plot_tracking",
    "plot_validation",
]

_DEG_PER_RAD = 180.0 / math.pi


def _n(value: float, spec: str = "g") -> str:
    """A number for a figure's text, with a true minus sign (U+2212) as on the ticks."""
    return format(value, spec).replace("-", "\u2212")


def _rad_axis(ax: Any, label: str = "[N·m/rad]") -> None:
    """A second y axis on the right reading a N·m/deg stiffness axis in N·m/rad."""
    ax.secondary_yaxis("right", functions=(lambda s: s * _DEG_PER_RAD,
                                           lambda k: k / _DEG_PER_RAD)).set_ylabel(label)


def _pressure_legend(ax: Any) -> None:
    """The stepped pressures' legend, beside the axes (inside, it covers the curves)."""
    ax.legend(title="pressure", fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0))


def _figure(ncols: int = 2, width: float = 11.0, height: float = 4.2) -> tuple[Figure, list]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    axes = [fig.add_subplot(1, ncols, i + 1) for i in range(ncols)]
    return fig, axes


#: More distinct pressures than this (measured rather than nominally stepped ones) are
#: drawn as points coloured by pressure with a colour bar instead of one legend entry each.
MAX_PRESSURE_LEVELS = 16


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
        sc = ax.scatter(np.asarray(th) * _DEG_PER_RAD, v, c=p, cmap="viridis", norm=norm, s=7)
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
    fig, axes = _figure()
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
                        ax.plot(torque_map.theta[sel][order] * _DEG_PER_RAD,
                                torque_map.torque[sel][order], marker=marker, ms=3, lw=0.6,
                                color=col, alpha=0.6)
                sel = (avg.chamber == c) & (avg.pressure == p)
                order = np.argsort(avg.theta[sel])
                ax.plot(avg.theta[sel][order] * _DEG_PER_RAD, avg.torque[sel][order], lw=2,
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


def plot_fit(model: RECModel, torque_map: TorqueMap) -> Figure:
    """Fitted chamber polynomials over the averaged measurements (seed Fig. 9)."""
    from matplotlib import colormaps

    fig, axes = _figure()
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
                ax.plot(th * _DEG_PER_RAD, model.chamber_torque(c, th, p), lw=1.4,
                        color=colormaps["viridis"](norm(p)))
            ax.set_title(f"chamber {c}: fit at {levels.size} pressures (lines)")
        else:  # dots and the fit at each nominal pressure
            pressures = np.unique(avg.pressure[avg.rows(c)])
            colors = _pressure_colors(pressures)
            for p in pressures:
                sel = (avg.chamber == c) & (avg.pressure == p)
                ax.plot(avg.theta[sel] * _DEG_PER_RAD, avg.torque[sel], "o", ms=3.5,
                        color=colors[p])
                ax.plot(th * _DEG_PER_RAD, model.chamber_torque(c, th, p), lw=1.6,
                        color=colors[p], label=f"{p:g} bar")
            ax.set_title(f"chamber {c}: α{c}(θ)·p + β{c}(θ), degrees "
                         f"{model.alpha[c - 1].size - 1}/{model.beta[c - 1].size - 1}")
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
    fig, axes = _figure()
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
                ax.plot(ch.theta[sel][order] * _DEG_PER_RAD, ch.residual[sel][order], "o-",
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


def plot_stiffness(
    model: RECModel,
    pressure_pairs: Sequence[tuple[float, float]] = ((0.4, 0.4), (2, 2), (4, 4), (6, 6),
                                                     (1, 5), (5, 1)),
    plant: VirtualSREC | None = None,
) -> Figure:
    """Joint stiffness over angle at several pressure pairs (seed Fig. 11).

    With ``plant``, the plant's true stiffness is drawn dashed beside the model's.
    """
    fig, axes = _figure(ncols=1, width=9.2, height=4.6)
    ax = axes[0]
    lo, hi = model.theta_range
    th = np.linspace(lo, hi, 200)
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    for i, (p1, p2) in enumerate(pressure_pairs):
        k = np.asarray(model.stiffness(th, p1, p2)) / _DEG_PER_RAD
        ax.plot(th * _DEG_PER_RAD, k, color=cmap(i), lw=1.8, label=f"p₁={p1:g}, p₂={p2:g} bar")
        if plant is not None:
            ax.plot(th * _DEG_PER_RAD, plant.joint_stiffness(th, p1, p2) / _DEG_PER_RAD,
                    color=cmap(i), lw=1, ls="--")
    ax.set_xlabel("joint angle θ [deg]")
    ax.set_ylabel("joint stiffness K = −∂τ/∂θ [N·m/deg]")
    _rad_axis(ax)
    ax.set_title(f"Model stiffness (passive={model.passive!r})"
                 + (", plant truth dashed" if plant is not None else ""))
    ax.grid(alpha=0.3)
    # beside the axes, right of the N·m/rad axis: inside, wherever it sits, it covers one
    # of the curves on some actuator (the 6/6 bar curve at 20–30° on the sREC)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.13, 1.0))
    return fig


def plot_hysteresis(torque_map: TorqueMap) -> Figure:
    """Friction hysteresis half-width (down − up)/2 over angle per chamber."""
    est = torque_map.hysteresis()
    fig, axes = _figure(ncols=1, width=7.0, height=4.0)
    ax = axes[0]
    top = 0.0
    for c, style in ((1, "o-"), (2, "s--")):  # two styles: equal gaps stay both visible
        th, hw = est.by_angle(c)
        ax.plot(th * _DEG_PER_RAD, hw, style, ms=4 if c == 1 else 3, label=f"chamber {c}")
        top = max(top, float(np.max(hw)))
    ax.set_xlabel("joint angle θ [deg]")
    ax.set_ylabel("hysteresis half-width [N·m]")
    ax.set_title("Friction estimate from the up/down sweep gap (mean over pressure)")
    ax.set_ylim(0.0, 1.35 * top if top > 0 else 1.0)  # room above the curves for the legend
    ax.grid(alpha=0.3)
    ax.legend(loc="upper center", ncols=2)
    return fig


def plot_validation(validations: Sequence[Validation]) -> Figure:
    """Joint torque and stiffness errors over angle for several model variants."""
    fig, axes = _figure()
    for v in validations:
        th = np.unique(v.theta)
        idx = np.searchsorted(th, v.theta)

        def worst(e: np.ndarray, th: np.ndarray = th, idx: np.ndarray = idx) -> np.ndarray:
            out = np.zeros(th.size)
            np.maximum.at(out, idx, np.abs(e))
            return out

        axes[0].plot(th * _DEG_PER_RAD, worst(v.torque_error), "o-", ms=3,
                     label=f"passive={v.passive!r}: RMSE {v.torque_rmse:.2f} N·m")
        if np.all(np.isfinite(v.stiffness_error)):
            axes[1].plot(th * _DEG_PER_RAD, worst(v.stiffness_error) / _DEG_PER_RAD, "o-",
                         ms=3, label=f"passive={v.passive!r}: RMSE "
                         f"{v.stiffness_rmse / _DEG_PER_RAD:.3f} N·m/deg")
    axes[0].set_ylabel("max |torque error| over pressures [N·m]")
    axes[1].set_ylabel("max |stiffness error| over pressures [N·m/deg]")
    _rad_axis(axes[1])
    for ax in axes:
        ax.set_xlabel("joint angle θ [deg]")
        ax.grid(alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=8)
            ax.set_yscale("log")
        else:
            ax.text(0.5, 0.5, "no stiffness measured", transform=ax.transAxes, ha="center")
    fig.suptitle("Model vs. both-chambers measurement on the virtual rig")
    return fig


def plot_benchmark(result: BenchResult) -> Figure:
    """Time per call (median, p99 whisker) and errors on unreachable demands per method."""
    fig, axes = _figure(width=12.0, height=4.6)
    rs = result.results
    names = [r.method for r in rs]
    y = np.arange(len(rs))
    med = np.array([r.median_us for r in rs])
    p99 = np.array([r.p99_us for r in rs])
    colors = ["#1b7837" if r.method in ("exact", "compiled") else "#2166ac"
              if r.method in ("osqp", "casadi", "cvxpy") else "#b2182b" for r in rs]
    axes[0].barh(y, med, color=colors, xerr=[np.zeros_like(med), p99 - med], capsize=3)
    for i, r in enumerate(rs):
        axes[0].text(p99[i] * 1.2, i, f"{r.median_us:.3g} µs", va="center", fontsize=8)
    axes[0].set_yticks(y, names)
    axes[0].invert_yaxis()
    axes[0].set_xscale("log")
    axes[0].set_xlim(right=float(p99.max()) * 8)
    axes[0].set_xlabel("time per allocate() call [µs] (median, whisker to p99)")
    axes[0].set_title("Speed (model evaluation included)")
    axes[0].grid(alpha=0.3, axis="x")
    t = [r.unreachable_torque_rms_nm for r in rs]
    k = [r.unreachable_stiffness_rms_nm_per_rad for r in rs]
    axes[1].barh(y - 0.2, t, height=0.4, label="torque RMS error [N·m]", color="#762a83")
    axes[1].barh(y + 0.2, k, height=0.4, label="stiffness RMS error [N·m/rad]",
                 color="#e08214")
    for i, r in enumerate(rs):
        if r.max_violation_bar > 0:
            axes[1].text(0.2, i, f"meets them by leaving the box (up to {r.max_violation_bar:.3g}"
                         " bar)", va="center", fontsize=8)
    axes[1].set_yticks(y, names)
    axes[1].invert_yaxis()
    axes[1].set_xlabel("RMS error on unreachable demands [N·m; N·m/rad]")
    axes[1].set_title("Errors left on unreachable demands")
    # below the axes: inside, it would cover the longest bars
    axes[1].legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncols=2)
    axes[1].grid(alpha=0.3, axis="x")
    m = result.machine
    fig.suptitle(f"Allocation benchmark — {m['cpu']}, {m['cores']} cores, Python "
                 f"{m['python']}, {m['date']}")
    return fig


def plot_required_pressures(
    model: RECModel,
    demands: Sequence[tuple[float, float]] = ((1.0, 0.4), (15.0, 0.2)),
    p_min: float = 0.4,
    p_max: float = 6.0,
) -> Figure:
    """Pressures over angle for fixed (τ_d [N·m], σ_d [N·m/deg]) demands (seed Fig. 12).

    Dashed: the seed's inversion E⁻¹(d − r) (``inverse``), which leaves the box where the
    demand is unreachable (shaded); solid: recopt's bounded QP (``exact``).
    """
    from .allocation import Allocator, Status

    fig, axes = _figure(ncols=len(demands), width=6.0 * len(demands), height=4.6)
    lo, hi = model.theta_range
    th = np.linspace(lo, hi, 181)
    inv = Allocator(model, method="inverse", p_min=p_min, p_max=p_max)
    qp = Allocator(model, p_min=p_min, p_max=p_max)
    for ax, (tau, sigma) in zip(axes, demands):
        k = sigma * _DEG_PER_RAD
        a = inv.allocate_batch(th, tau, k)
        b = qp.allocate_batch(th, tau, k)
        deg = th * _DEG_PER_RAD
        out = a.violation > 0
        # the whole of what the inversion asks for, negative pressures included (bounded,
        # so that a singular angle's huge values do not flatten the rest)
        finite = np.concatenate([a.p1, a.p2])
        finite = finite[np.isfinite(finite)]
        lo = max(-10.0, min(-0.5, float(finite.min()) - 0.5)) if finite.size else -1.0
        hi = min(16.0, max(p_max + 1.5, float(finite.max()) + 0.5)) if finite.size else 7.5
        ax.fill_between(deg, lo, hi, where=out, color="#fddbc7", step="mid",
                        label="unreachable: inversion leaves the box")
        ax.axhspan(p_min, p_max, color="#f0f0f0", zorder=0)
        ax.axhline(p_min, color="k", lw=0.8, ls=":")
        ax.axhline(p_max, color="k", lw=0.8, ls=":")
        ax.plot(deg, a.p1, "--", color="#2166ac", lw=1.2, label="p₁ inverse (Eq. 13)")
        ax.plot(deg, a.p2, "--", color="#b2182b", lw=1.2, label="p₂ inverse (Eq. 13)")
        ax.plot(deg, b.p1, color="#2166ac", lw=2.0, label="p₁ bounded QP")
        ax.plot(deg, b.p2, color="#b2182b", lw=2.0, label="p₂ bounded QP")
        sat = b.status == int(Status.SATURATED)
        ax.set_ylim(lo, hi)
        ax.set_title(f"τ_d = {_n(tau)} N·m, σ_d = {_n(sigma)} N·m/deg: reachable at "
                     f"{100 * (1 - np.mean(sat)):.0f} % of angles", fontsize=10)
        ax.set_xlabel("joint angle θ [deg]")
        ax.set_ylabel("chamber pressure [bar]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower center", ncols=2)
    fig.suptitle("Required pressures over angle (seed Fig. 12): inversion vs bounded QP")
    return fig


def plot_region(
    model: RECModel,
    theta: float,
    demands: Sequence[tuple[float, float]] = (),
    p_min: float = 0.4,
    supplies: Sequence[float] = (),
    uncertainty: bool = False,
) -> Figure:
    """The attainable (τ, K) set at one angle, with demands and what methods achieve.

    Each demand (τ N·m, K N·m/rad) is drawn with the bounded QP's answer (its weighted
    projection) and the clipped inversion's. ``supplies`` adds the regions for other supply
    pressures; ``uncertainty`` draws 2σ ellipses of the vertices from the fit covariance.
    """
    from matplotlib.patches import Ellipse, Polygon

    from .allocation import Allocator
    from .feasibility import linear_region as feasible_region
    from .feasibility import vertex_covariance

    fig, axes = _figure(ncols=1, width=7.5, height=5.6)
    ax = axes[0]
    p_max_main = 6.0
    for supply in [*supplies, p_max_main]:
        reg = feasible_region(model, theta, p_min, supply)
        v = reg.vertices.copy()
        v[:, 1] /= _DEG_PER_RAD
        main = supply == p_max_main
        ax.add_patch(Polygon(v, closed=True, fill=main, alpha=0.25 if main else 1.0,
                             ec="#2166ac", fc="#92c5de", lw=2 if main else 1,
                             ls="-" if main else "--",
                             label=f"attainable, {p_min:g}–{supply:g} bar"))
        if main:
            for (t, k), c in zip(v, reg.corners):
                ax.annotate(f"p = ({_n(c[0])}, {_n(c[1])})", (t, k), fontsize=7,
                            textcoords="offset points", xytext=(4, 4))
    if uncertainty and getattr(model, "fit_report", None) is not None:
        reg = feasible_region(model, theta, p_min, p_max_main)
        cov = vertex_covariance(model, theta, p_min, p_max_main)[0]
        scale = np.diag([1.0, 1.0 / _DEG_PER_RAD])
        for (t, k), c in zip(reg.vertices, cov):
            c = scale @ c @ scale
            w, vec = np.linalg.eigh(c)
            ang = math.degrees(math.atan2(vec[1, 1], vec[0, 1]))
            ax.add_patch(Ellipse((t, k / _DEG_PER_RAD), 4 * math.sqrt(max(w[1], 0)),
                                 4 * math.sqrt(max(w[0], 0)), angle=ang, fc="none",
                                 ec="#762a83", lw=1))
    if demands:
        qp = Allocator(model, p_min=p_min)
        clip = Allocator(model, method="inverse_clip", p_min=p_min)
        for i, (t, k) in enumerate(demands):
            a, b = qp.allocate(theta, t, k), clip.allocate(theta, t, k)
            lab = i == 0
            ax.plot(t, k / _DEG_PER_RAD, "k*", ms=10, label="demand" if lab else None)
            ax.plot(a.torque, a.stiffness / _DEG_PER_RAD, "o", color="#1b7837",
                    label="bounded QP achieves" if lab else None)
            ax.plot(b.torque, b.stiffness / _DEG_PER_RAD, "x", color="#b2182b", ms=8,
                    label="clipped inversion achieves" if lab else None)
            ax.plot([t, a.torque], [k / _DEG_PER_RAD, a.stiffness / _DEG_PER_RAD], "-",
                    color="#1b7837", lw=0.8)
            ax.plot([t, b.torque], [k / _DEG_PER_RAD, b.stiffness / _DEG_PER_RAD], ":",
                    color="#b2182b", lw=0.8)
    ax.autoscale_view()
    ax.set_xlabel("joint torque τ [N·m]")
    ax.set_ylabel("joint stiffness K [N·m/deg]")
    _rad_axis(ax)
    ax.set_title(f"Attainable torque–stiffness set at θ = {_n(math.degrees(theta), '.1f')}°"
                 + (" (2σ fit uncertainty of the corners)" if uncertainty else ""))
    ax.grid(alpha=0.3)
    # below the axes: demands outside the set would hide under a legend inside it
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncols=3)
    return fig


def plot_envelopes(model: RECModel, p_min: float = 0.4, p_max: float = 6.0,
                   stiffness_levels: ArrayLike | None = None,
                   torque_levels: ArrayLike | None = None) -> Figure:
    """Torque limits at fixed stiffness and stiffness limits at fixed torque, over angle.

    Parameters
    ----------
    model : RECModel
        The model.
    p_min, p_max : float
        The pressure box in bar.
    stiffness_levels : array_like, optional
        Stiffnesses in N·m/rad of the torque envelopes (default: derived from the model's
        attainable stiffness, :func:`recopt.feasibility.envelope_levels`).
    torque_levels : array_like, optional
        Torques in N·m of the stiffness envelopes (default: likewise derived).
    """
    from .feasibility import envelope_levels, envelopes

    if stiffness_levels is None or torque_levels is None:
        auto_k, auto_t = envelope_levels(model, p_min=p_min, p_max=p_max)
        stiffness_levels = auto_k if stiffness_levels is None else stiffness_levels
        torque_levels = auto_t if torque_levels is None else torque_levels
    env = envelopes(model, p_min=p_min, p_max=p_max, stiffness_levels=stiffness_levels,
                    torque_levels=torque_levels)
    fig, axes = _figure()
    deg = env.theta * _DEG_PER_RAD
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    for j, k in enumerate(env.stiffness_levels):
        c = cmap(0.85 * j / max(1, env.stiffness_levels.size - 1))
        axes[0].fill_between(deg, env.torque_min[j], env.torque_max[j], color=c, alpha=0.15)
        axes[0].plot(deg, env.torque_min[j], color=c, lw=1.5,
                     label=f"K = {k / _DEG_PER_RAD:.2g} N·m/deg ({k:.3g} N·m/rad)")
        axes[0].plot(deg, env.torque_max[j], color=c, lw=1.5)
    axes[0].set_ylabel("attainable joint torque [N·m]")
    axes[0].set_title("Torque range at fixed stiffness")
    for j, t in enumerate(env.torque_levels):
        c = cmap(0.85 * j / max(1, env.torque_levels.size - 1))
        axes[1].fill_between(deg, env.stiffness_min[j] / _DEG_PER_RAD,
                             env.stiffness_max[j] / _DEG_PER_RAD, color=c, alpha=0.15)
        axes[1].plot(deg, env.stiffness_min[j] / _DEG_PER_RAD, color=c, lw=1.5,
                     label=f"τ = {_n(t)} N·m")
        axes[1].plot(deg, env.stiffness_max[j] / _DEG_PER_RAD, color=c, lw=1.5)
    axes[1].plot(deg, env.floor_stiffness / _DEG_PER_RAD, "k--", lw=1,
                 label=f"both chambers at {p_min:g} bar")
    axes[1].set_ylabel("attainable joint stiffness [N·m/deg]")
    _rad_axis(axes[1])
    axes[1].set_title("Stiffness range at fixed torque")
    for ax in axes:
        ax.set_xlabel("joint angle θ [deg]")
        ax.grid(alpha=0.3)
        # below the axes: the bands fill the whole plot area
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.15), ncols=2)
    fig.suptitle(f"Envelopes over the working range, {p_min:g}–{p_max:g} bar")
    return fig


def plot_regions_along_theta(model: RECModel, n: int = 10, p_min: float = 0.4,
                             p_max: float = 6.0) -> Figure:
    """The attainable sets at ``n`` angles over the range, stacked in one (τ, K) plot."""
    from matplotlib import colormaps
    from matplotlib.patches import Polygon

    from .feasibility import feasible_regions

    th = np.linspace(*model.theta_range, n)
    regs = feasible_regions(model, th, p_min, p_max)
    fig, axes = _figure(ncols=1, width=7.5, height=5.6)
    ax = axes[0]
    cmap = colormaps["plasma"]
    for i in range(n):
        v = regs.vertices[i].copy()
        v[:, 1] /= _DEG_PER_RAD
        ax.add_patch(Polygon(v, closed=True, fill=False, ec=cmap(0.9 * i / max(1, n - 1)),
                             lw=1.6, label=f"{_n(math.degrees(th[i]), '.0f')}°"))
    ax.autoscale_view()
    ax.set_xlabel("joint torque τ [N·m]")
    ax.set_ylabel("joint stiffness K [N·m/deg]")
    _rad_axis(ax)
    ax.set_title(f"Attainable sets along the working range ({p_min:g}–{p_max:g} bar)")
    ax.grid(alpha=0.3)
    # beside the axes: the sets fill the plot area
    ax.legend(fontsize=7, ncols=1, title="θ", loc="upper left", bbox_to_anchor=(1.13, 1.0))
    return fig


#: Colours of the non-FEASIBLE statuses in an experiment's status strip.
_STATUS_COLORS = {"SATURATED": "tab:orange", "SINGULAR": "0.55", "ITERATION_LIMIT": "tab:brown",
                  "OUT_OF_RANGE": "tab:purple", "FAILED": "tab:red", "INVALID": "black"}


def plot_experiment(result: Any, free: bool = False) -> Figure:
    """Traces of a simulated experiment: torque, stiffness, pressures (and angle if free;
    and, with a hysteresis-compensated configuration, each configuration's torque error
    with the observer's branch z), and a strip of each configuration's allocation status.

    Stiffness is drawn in N·m/rad, as the API and the metrics give it; where the
    experiment reproduces one of the seed's figures (its description quotes N·m/deg) a
    second axis on the right reads it in the seed's N·m/deg.
    """
    from matplotlib import colormaps
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from .allocation import Status

    compensated = any(tr.meta.get("compensated") for tr in result.traces.values())
    err_span = 0.0
    n = 3 + int(free) + int(compensated)
    keys = list(result.traces)
    fig = Figure(figsize=(11, 2.6 * n + 0.2 * len(keys) + 1.2), layout="constrained")
    axes = fig.subplots(n + 1, 1, sharex=True,
                        height_ratios=[1.0] * n + [0.07 * len(keys) + 0.08])
    axes, strip = list(axes[:-1]), axes[-1]
    first = next(iter(result.traces.values()))
    axes[0].plot(first.t, first.tau_d, "k--", lw=1.2, label="demand")
    axes[1].plot(first.t, first.k_d, "k--", lw=1.2, label="demand")
    cmap = colormaps["tab10"]
    styles = ("-", "--", "-.", ":", (0, (5, 1, 1, 1)), (0, (3, 1)))
    seen: list[str] = []
    for i, (key, tr) in enumerate(result.traces.items()):
        c = cmap(i)
        # a distinct line style each, the first configuration on top: configurations
        # that agree (exact and the clipped inversion when nothing saturates) stay visible
        ls, z, lw = styles[i % len(styles)], 3 if i == 0 else 2, 1.4 if i == 0 else 1.0
        axes[0].plot(tr.t, tr.torque, color=c, lw=lw, ls=ls, zorder=z, label=key)
        axes[1].plot(tr.t, tr.stiffness, color=c, lw=lw, ls=ls, zorder=z)
        axes[2].plot(tr.t, tr.p1, color=c, lw=lw, zorder=z)
        axes[2].plot(tr.t, tr.p2, color=c, lw=lw, ls=":", zorder=z)
        if free:
            axes[3].plot(tr.t, tr.theta * _DEG_PER_RAD, color=c, lw=lw, ls=ls, zorder=z)
        if compensated and (tr.meta.get("compensated") or key == "exact/once"):
            label = f"{key} ({'compensated' if tr.meta.get('compensated') else 'centre model'})"
            err = tr.torque - tr.tau_d
            axes[-1].plot(tr.t, err, color=c, lw=1, label=label)
            settled = np.abs(err[tr.t >= 1.0])  # after the valves' start from 0.4 bar
            if settled.size:
                err_span = max(err_span, float(settled.max()))
        # the status strip: where this configuration's allocation was not FEASIBLE
        row = len(keys) - 1 - i
        dt = float(np.median(np.diff(tr.t))) if tr.t.size > 1 else 1.0
        for status in Status:
            if status is Status.FEASIBLE:
                continue
            on = np.asarray(tr.status) == int(status)
            if not on.any():
                continue
            edges = np.flatnonzero(np.diff(np.concatenate(([0], on.view(np.int8), [0]))))
            spans = [(float(tr.t[s]), float(tr.t[e - 1] - tr.t[s] + dt))
                     for s, e in zip(edges[::2], edges[1::2])]
            strip.broken_barh(spans, (row - 0.4, 0.8), color=_STATUS_COLORS[status.name],
                              lw=0)
            if status.name not in seen:
                seen.append(status.name)
    if compensated:  # the comparison that matters: the same QP with and without the branch
        ax = axes[-1]
        ax.set_ylabel("torque error [N·m]\n(from 1 s: valves start at 0.4 bar)", fontsize=8)
        ax.axhline(0.0, color="k", lw=0.6)
        if err_span > 0:
            ax.set_ylim(-1.3 * err_span, 1.3 * err_span)
        twin = ax.twinx()
        for tr in result.traces.values():
            if tr.meta.get("compensated"):
                twin.plot(tr.t, tr.branch, color="0.4", lw=0.8, ls="--", label="branch z")
        twin.set_ylabel("observer branch z [1]")
        twin.set_ylim(-1.1, 1.1)
        handles = ax.get_legend_handles_labels()[0] + twin.get_legend_handles_labels()[0]
        ax.legend(handles=handles, fontsize=7, ncols=3, loc="lower center",
                  bbox_to_anchor=(0.5, 1.0), frameon=False)
    axes[0].set_ylabel("joint torque [N·m]")
    axes[1].set_ylabel("stiffness K [N·m/rad]")
    if "N·m/deg" in result.description:  # the seed's figures give σ in N·m/deg
        right = axes[1].secondary_yaxis("right", functions=(lambda k: k / _DEG_PER_RAD,
                                                            lambda s: s * _DEG_PER_RAD))
        right.set_ylabel("σ [N·m/deg] (seed's unit)")
    axes[2].set_ylabel("pressure [bar]")
    bounds = sorted({(tr.meta["p_min_bar"], tr.meta["p_max_bar"])
                     for tr in result.traces.values()})
    for lo, hi in bounds:
        for v in (lo, hi):
            axes[2].axhline(v, color="0.3", lw=0.7, ls=(0, (6, 3)), zorder=1)
    if free:
        axes[3].set_ylabel("joint angle [deg]")
    for ax in axes:
        ax.grid(alpha=0.3)
    strip.set_yticks(range(len(keys)), labels=keys[::-1], fontsize=7)
    strip.set_ylim(-0.6, len(keys) - 0.4)
    strip.set_ylabel("status", fontsize=8)
    strip.set_xlabel("time [s]")
    status_handles = [Patch(color=_STATUS_COLORS[name], label=name) for name in seen]
    strip.legend(handles=status_handles or [Patch(color="none", label="every allocation "
                                                   "FEASIBLE")],
                 fontsize=7, ncols=max(1, len(status_handles)), loc="lower center",
                 bbox_to_anchor=(0.5, 1.0), frameon=False)
    # one legend for all panels, above them, where it covers no data
    bound_text = ", ".join(f"{lo:g} and {hi:g} bar" for lo, hi in bounds)
    key_handles = [Line2D([], [], color="0.2", lw=1.2, label="p₁ (pressure panel)"),
                   Line2D([], [], color="0.2", lw=1.2, ls=":", label="p₂"),
                   Line2D([], [], color="0.3", lw=0.7, ls=(0, (6, 3)),
                          label=f"pressure bounds ({bound_text})")]
    handles = axes[0].get_legend_handles_labels()[0]
    axes[0].legend(handles=handles + key_handles, fontsize=8, loc="lower center",
                   bbox_to_anchor=(0.5, 1.0), ncols=min(5, len(handles) + len(key_handles)),
                   frameon=False)
    import textwrap

    # wrapped: a description is a sentence or two, wider than the canvas on one line
    fig.suptitle(textwrap.fill(f"{result.name}: {result.description}", 150), fontsize=9)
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
    fig, axes = _figure()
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
                    color=colors[j % 4], label=f"measured, θ = {_n(math.degrees(th), '.3g')}°")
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


def plot_tracking(results: dict[str, dict[str, np.ndarray]]) -> Figure:
    """Torque and stiffness the plant delivers at the allocated pressures minus the
    demand, per model: the allocator is only as good as the model it inverts.

    Parameters
    ----------
    results : dict
        Label → arrays ``torque_error`` (N·m) and ``stiffness_error`` (N·m/rad), the
        plant's values minus the demands.
    """
    fig, axes = _figure()
    for label, r in results.items():
        for ax, key, unit in ((axes[0], "torque_error", "N·m"),
                              (axes[1], "stiffness_error", "N·m/rad")):
            e = np.asarray(r[key])
            rms = float(np.sqrt(np.mean(e ** 2)))
            ax.hist(e, bins=80, histtype="step", lw=1.6,
                    label=f"{label}: RMS {rms:.3g} {unit}")
    axes[0].set_xlabel("plant torque − demand [N·m]")
    axes[1].set_xlabel("plant stiffness − demand [N·m/rad]")
    for ax in axes:
        ax.set_ylabel("demands per bin [count]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("What the plant delivers for demands from its own attainable set")
    return fig
