"""Figures of what a model attains: stiffness over angle, the pressures a demand needs,
the attainable torque–stiffness set at one angle and along the range, and its envelopes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .style import DEG_PER_RAD, add_rad_axis, new_figure, number_text

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..model import ModelLike, RECModel
    from ..plant import VirtualSREC

__all__ = ["plot_envelopes", "plot_region", "plot_regions_along_theta",
           "plot_required_pressures", "plot_stiffness"]


def plot_stiffness(
    model: RECModel,
    pressure_pairs: Sequence[tuple[float, float]] = ((0.4, 0.4), (2, 2), (4, 4), (6, 6),
                                                     (1, 5), (5, 1)),
    plant: VirtualSREC | None = None,
) -> Figure:
    """Joint stiffness over angle at several pressure pairs (seed Fig. 11).

    With ``plant``, the plant's true stiffness is drawn dashed beside the model's.
    """
    fig, axes = new_figure(ncols=1, width=9.2, height=4.6)
    ax = axes[0]
    lo, hi = model.theta_range
    th = np.linspace(lo, hi, 200)
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    for i, (p1, p2) in enumerate(pressure_pairs):
        k = np.asarray(model.stiffness(th, p1, p2)) / DEG_PER_RAD
        ax.plot(th * DEG_PER_RAD, k, color=cmap(i), lw=1.8, label=f"p₁={p1:g}, p₂={p2:g} bar")
        if plant is not None:
            ax.plot(th * DEG_PER_RAD, plant.joint_stiffness(th, p1, p2) / DEG_PER_RAD,
                    color=cmap(i), lw=1, ls="--")
    ax.set_xlabel("joint angle θ [deg]")
    ax.set_ylabel("joint stiffness K = −∂τ/∂θ [N·m/deg]")
    add_rad_axis(ax)
    ax.set_title(f"Model stiffness (passive={model.passive!r})"
                 + (", plant truth dashed" if plant is not None else ""))
    ax.grid(alpha=0.3)
    # beside the axes, right of the N·m/rad axis: inside, wherever it sits, it covers one
    # of the curves on some actuator (the 6/6 bar curve at 20–30° on the sREC)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.13, 1.0))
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
    from ..allocation import Allocator, Status

    fig, axes = new_figure(ncols=len(demands), width=6.0 * len(demands), height=4.6)
    lo, hi = model.theta_range
    th = np.linspace(lo, hi, 181)
    inv = Allocator(model, method="inverse", p_min=p_min, p_max=p_max)
    qp = Allocator(model, p_min=p_min, p_max=p_max)
    for ax, (tau, sigma) in zip(axes, demands):
        k = sigma * DEG_PER_RAD
        a = inv.allocate_batch(th, tau, k)
        b = qp.allocate_batch(th, tau, k)
        deg = th * DEG_PER_RAD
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
        ax.set_title(f"τ_d = {number_text(tau)} N·m, σ_d = {number_text(sigma)} N·m/deg: "
                     f"reachable at {100 * (1 - np.mean(sat)):.0f} % of angles", fontsize=10)
        ax.set_xlabel("joint angle θ [deg]")
        ax.set_ylabel("chamber pressure [bar]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower center", ncols=2)
    fig.suptitle("Required pressures over angle (seed Fig. 12): inversion vs bounded QP")
    return fig


def plot_region(
    model: ModelLike,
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
    For a model nonlinear in pressure the set is curved: it is drawn as the image of the
    pressure box, without demands or ellipses.
    """
    from matplotlib.patches import Ellipse, Polygon

    from ..allocation import Allocator, family_of

    if not family_of(model).linear_in_pressure:
        if demands or uncertainty:
            from ..errors import ConfigurationError

            raise ConfigurationError("plot_region draws demands and fit uncertainty for a "
                                     "model linear in pressure only; for this curved set, "
                                     "call it without demands= and uncertainty=")
        return _plot_curved_region(model, theta, p_min, (*supplies, 6.0))
    from ..feasibility import linear_region as feasible_region
    from ..feasibility import vertex_covariance

    fig, axes = new_figure(ncols=1, width=7.5, height=5.6)
    ax = axes[0]
    p_max_main = 6.0
    for supply in [*supplies, p_max_main]:
        reg = feasible_region(model, theta, p_min, supply)
        v = reg.vertices.copy()
        v[:, 1] /= DEG_PER_RAD
        main = supply == p_max_main
        ax.add_patch(Polygon(v, closed=True, fill=main, alpha=0.25 if main else 1.0,
                             ec="#2166ac", fc="#92c5de", lw=2 if main else 1,
                             ls="-" if main else "--",
                             label=f"attainable, {p_min:g}–{supply:g} bar"))
        if main:
            for (t, k), c in zip(v, reg.corners):
                ax.annotate(f"p = ({number_text(c[0])}, {number_text(c[1])})", (t, k), fontsize=7,
                            textcoords="offset points", xytext=(4, 4))
    if uncertainty and getattr(model, "fit_report", None) is not None:
        reg = feasible_region(model, theta, p_min, p_max_main)
        cov = vertex_covariance(model, theta, p_min, p_max_main)[0]
        scale = np.diag([1.0, 1.0 / DEG_PER_RAD])
        for (t, k), c in zip(reg.vertices, cov):
            c = scale @ c @ scale
            w, vec = np.linalg.eigh(c)
            ang = math.degrees(math.atan2(vec[1, 1], vec[0, 1]))
            ax.add_patch(Ellipse((t, k / DEG_PER_RAD), 4 * math.sqrt(max(w[1], 0)),
                                 4 * math.sqrt(max(w[0], 0)), angle=ang, fc="none",
                                 ec="#762a83", lw=1))
    if demands:
        qp = Allocator(model, p_min=p_min)
        clip = Allocator(model, method="inverse_clip", p_min=p_min)
        for i, (t, k) in enumerate(demands):
            a, b = qp.allocate(theta, t, k), clip.allocate(theta, t, k)
            lab = i == 0
            ax.plot(t, k / DEG_PER_RAD, "k*", ms=10, label="demand" if lab else None)
            ax.plot(a.torque, a.stiffness / DEG_PER_RAD, "o", color="#1b7837",
                    label="bounded QP achieves" if lab else None)
            ax.plot(b.torque, b.stiffness / DEG_PER_RAD, "x", color="#b2182b", ms=8,
                    label="clipped inversion achieves" if lab else None)
            ax.plot([t, a.torque], [k / DEG_PER_RAD, a.stiffness / DEG_PER_RAD], "-",
                    color="#1b7837", lw=0.8)
            ax.plot([t, b.torque], [k / DEG_PER_RAD, b.stiffness / DEG_PER_RAD], ":",
                    color="#b2182b", lw=0.8)
    ax.autoscale_view()
    ax.set_xlabel("joint torque τ [N·m]")
    ax.set_ylabel("joint stiffness K [N·m/deg]")
    add_rad_axis(ax)
    ax.set_title("Attainable torque–stiffness set at θ = "
                 f"{number_text(math.degrees(theta), '.1f')}°"
                 + (" (2σ fit uncertainty of the corners)" if uncertainty else ""))
    ax.grid(alpha=0.3)
    # below the axes: demands outside the set would hide under a legend inside it
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncols=3)
    return fig


#: Cells per side of the pressure grid whose image fills a curved attainable set.
CURVED_GRID = 48


def _plot_curved_region(model: ModelLike, theta: float, p_min: float = 0.4,
                       supplies: Sequence[float] = (6.0,)) -> Figure:
    """The attainable (τ, K) set at one angle of a model nonlinear in pressure.

    The set is the image of the pressure box, folded where the model's E is singular (a
    muscle's slack region): it is filled as the image of a ``CURVED_GRID``² grid of
    pressure cells, outlined by the images of the box's edges and of the critical curves
    (:func:`recopt.feasibility.feasible_region`), with the box's corners marked. The last
    of ``supplies`` (bar) is filled; the others are outlined.

    Parameters
    ----------
    model : ModelLike
        A model nonlinear in pressure.
    theta : float
        Angle in rad.
    p_min : float
        Pressure floor in bar.
    supplies : sequence of float
        Supply pressures in bar (the box's upper end), each drawn.
    """
    from matplotlib.collections import PolyCollection

    from ..feasibility import nonlinear_region

    fig, axes = new_figure(ncols=1, width=7.5, height=5.6)
    ax = axes[0]
    supplies = list(dict.fromkeys(float(s) for s in supplies))
    for i, supply in enumerate(supplies):
        main = i == len(supplies) - 1
        reg = nonlinear_region(model, theta, p_min, supply)
        label = f"attainable, {p_min:g}–{supply:g} bar"
        if main:
            g = np.linspace(p_min, supply, CURVED_GRID + 1)
            P1, P2 = np.meshgrid(g, g, indexing="ij")
            tau = np.asarray(model.torque(theta, P1, P2))
            k = np.asarray(model.stiffness(theta, P1, P2)) / DEG_PER_RAD
            quads = np.stack([np.stack([tau[:-1, :-1], tau[1:, :-1], tau[1:, 1:], tau[:-1, 1:]],
                                       -1),
                              np.stack([k[:-1, :-1], k[1:, :-1], k[1:, 1:], k[:-1, 1:]], -1)],
                             -1).reshape(-1, 4, 2)
            ax.add_collection(PolyCollection(list(quads), fc="#92c5de", ec="none", alpha=0.5,
                                             label=label))
        for j, curve in enumerate(reg.boundary):
            edge = j < 4  # the box's four edges come first, then the critical curves
            ax.plot(curve[:, 0], curve[:, 1] / DEG_PER_RAD, "-" if main else "--",
                    color="#2166ac" if edge else "#b2182b", lw=(2 if main else 1) if edge else 1,
                    label=(label if not main and j == 0 else
                           None if not main or j not in (0, 4) else
                           "image of the box's edges" if edge else
                           "image of the critical set (det E = 0)"))
        if main:
            for c1, c2 in ((p_min, p_min), (supply, p_min), (supply, supply), (p_min, supply)):
                t = float(model.torque(theta, c1, c2))
                kk = float(model.stiffness(theta, c1, c2)) / DEG_PER_RAD
                ax.plot(t, kk, "o", color="#2166ac", ms=4)
                ax.annotate(f"p = ({number_text(c1)}, {number_text(c2)})", (t, kk), fontsize=7,
                            textcoords="offset points", xytext=(4, 4))
    ax.autoscale_view()
    ax.set_xlabel("joint torque τ [N·m]")
    ax.set_ylabel("joint stiffness K [N·m/deg]")
    add_rad_axis(ax)
    ax.set_title("Attainable torque–stiffness set at θ = "
                 f"{number_text(math.degrees(theta), '.1f')}° (model nonlinear in pressure)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncols=2)
    return fig


def plot_envelopes(model: ModelLike, p_min: float = 0.4, p_max: float = 6.0,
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
    from ..feasibility import envelope_levels, envelopes

    if stiffness_levels is None or torque_levels is None:
        auto_k, auto_t = envelope_levels(model, p_min=p_min, p_max=p_max)
        stiffness_levels = auto_k if stiffness_levels is None else stiffness_levels
        torque_levels = auto_t if torque_levels is None else torque_levels
    env = envelopes(model, p_min=p_min, p_max=p_max, stiffness_levels=stiffness_levels,
                    torque_levels=torque_levels)
    fig, axes = new_figure()
    deg = env.theta * DEG_PER_RAD
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    for j, k in enumerate(env.stiffness_levels):
        c = cmap(0.85 * j / max(1, env.stiffness_levels.size - 1))
        axes[0].fill_between(deg, env.torque_min[j], env.torque_max[j], color=c, alpha=0.15)
        axes[0].plot(deg, env.torque_min[j], color=c, lw=1.5,
                     label=f"K = {k / DEG_PER_RAD:.2g} N·m/deg ({k:.3g} N·m/rad)")
        axes[0].plot(deg, env.torque_max[j], color=c, lw=1.5)
    axes[0].set_ylabel("attainable joint torque [N·m]")
    axes[0].set_title("Torque range at fixed stiffness")
    for j, t in enumerate(env.torque_levels):
        c = cmap(0.85 * j / max(1, env.torque_levels.size - 1))
        axes[1].fill_between(deg, env.stiffness_min[j] / DEG_PER_RAD,
                             env.stiffness_max[j] / DEG_PER_RAD, color=c, alpha=0.15)
        axes[1].plot(deg, env.stiffness_min[j] / DEG_PER_RAD, color=c, lw=1.5,
                     label=f"τ = {number_text(t)} N·m")
        axes[1].plot(deg, env.stiffness_max[j] / DEG_PER_RAD, color=c, lw=1.5)
    axes[1].plot(deg, env.floor_stiffness / DEG_PER_RAD, "k--", lw=1,
                 label=f"both chambers at {p_min:g} bar")
    axes[1].set_ylabel("attainable joint stiffness [N·m/deg]")
    add_rad_axis(axes[1])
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

    from ..feasibility import linear_region

    th = np.linspace(*model.theta_range, n)
    regs = linear_region(model, th, p_min, p_max)
    fig, axes = new_figure(ncols=1, width=7.5, height=5.6)
    ax = axes[0]
    cmap = colormaps["plasma"]
    for i in range(n):
        v = regs.vertices[i].copy()
        v[:, 1] /= DEG_PER_RAD
        ax.add_patch(Polygon(v, closed=True, fill=False, ec=cmap(0.9 * i / max(1, n - 1)),
                             lw=1.6, label=f"{number_text(math.degrees(th[i]), '.0f')}°"))
    ax.autoscale_view()
    ax.set_xlabel("joint torque τ [N·m]")
    ax.set_ylabel("joint stiffness K [N·m/deg]")
    add_rad_axis(ax)
    ax.set_title(f"Attainable sets along the working range ({p_min:g}–{p_max:g} bar)")
    ax.grid(alpha=0.3)
    # beside the axes: the sets fill the plot area
    ax.legend(fontsize=7, ncols=1, title="θ", loc="upper left", bbox_to_anchor=(1.13, 1.0))
    return fig
