"""``recopt feasibility``: a model's attainable torque–stiffness set at one angle, or its
envelopes over the working range."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .arg_types import figure_path, finite_float
from .options import add_extrapolation, add_force, angle_in_range
from .outputs import OutputPlan
from .text import table

if TYPE_CHECKING:
    from ..model import ModelLike
    from .parser import Commands

__all__ = ["MAX_LEVELS", "add_parser"]

#: The most envelope levels ``feasibility`` tabulates (the table stays within 100 columns).
MAX_LEVELS = 5


def add_parser(commands: Commands) -> None:
    """Add ``feasibility`` to the ``recopt`` parser's ``commands``."""
    fz = commands.add_parser("feasibility", help="attainable torque–stiffness sets of a model",
                             description="Print the attainable (τ, K) set at one angle, or "
                             "the envelopes over the working range without --theta-deg.")
    fz.add_argument("model", help="model JSON file")
    fz.add_argument("--theta-deg", type=finite_float, help="joint angle in deg")
    fz.add_argument("--p-max", type=finite_float, default=6.0,
                    help="supply pressure, bar (6)")
    fz.add_argument("--p-min", type=finite_float, default=0.4,
                    help="pressure floor, bar (0.4)")
    add_extrapolation(fz, "show the set at the nearest end of the range")
    fz.add_argument("--stiffness-levels", type=finite_float, nargs="+", metavar="K",
                    help="stiffnesses in N·m/rad at which the envelopes give the torque "
                    f"range, at most {MAX_LEVELS} (default: spread over what this model "
                    "attains)")
    fz.add_argument("--torque-levels", type=finite_float, nargs="+", metavar="T",
                    help="torques in N·m at which the envelope figure gives the stiffness "
                    f"range, at most {MAX_LEVELS} (default: spread over what this model "
                    "attains)")
    add_force(fz)
    fz.add_argument("--plot", metavar="PNG", type=figure_path, help="also write a figure")
    fz.set_defaults(func=run, plan=plan)


def plan(args: argparse.Namespace) -> OutputPlan:
    """What ``feasibility`` reads and writes."""
    result = OutputPlan(inputs=[Path(args.model)])
    if args.plot:
        result.files.append(Path(args.plot))
    return result


def run(args: argparse.Namespace) -> int:
    """Run ``feasibility``: the set at ``--theta-deg``, else the envelopes (either model
    family)."""
    from ..model import load

    model = load(args.model)
    if args.p_max <= args.p_min:
        print(f"recopt feasibility: error: --p-max ({args.p_max:g} bar) must exceed "
              f"--p-min ({args.p_min:g} bar)", file=sys.stderr)
        return 2
    k_levels = _levels(args.stiffness_levels, "--stiffness-levels")
    t_levels = _levels(args.torque_levels, "--torque-levels")
    if args.theta_deg is None:
        return _envelopes(args, model, k_levels, t_levels)
    if k_levels is not None or t_levels is not None:
        print("recopt feasibility: error: --stiffness-levels and --torque-levels set the "
              "envelopes over the range; with --theta-deg the whole set at that angle is "
              "shown: drop one or the other", file=sys.stderr)
        return 2
    from ..allocation import family_of

    if not family_of(model).linear_in_pressure:
        return _curved_set_at_angle(args, model)
    return _set_at_angle(args, model)


def _levels(values: Sequence[float] | None, option: str) -> Any:
    """``values`` of ``option``, refused beyond :data:`MAX_LEVELS` of them."""
    from ..errors import ConfigurationError

    if values is not None and len(values) > MAX_LEVELS:
        raise ConfigurationError(f"{option} takes at most {MAX_LEVELS} values, got "
                                 f"{len(values)}")
    return values


def _set_at_angle(args: argparse.Namespace, model: ModelLike) -> int:
    """The attainable set at ``--theta-deg``: its corners, ranges and figure."""
    import numpy as np

    from ..feasibility import linear_region as feasible_region

    theta = angle_in_range(args, model, "the set shown is the one at")
    lo, hi = model.theta_range
    theta = min(max(theta, lo), hi)
    reg = feasible_region(model, theta, args.p_min, args.p_max)
    print(f"recopt feasibility: attainable set at θ = {math.degrees(theta):g}° for "
          f"{args.p_min:g}–{args.p_max:g} bar (area {reg.area:.1f} N·m·N·m/rad)")
    rows = [[f"({c[0]:g}, {c[1]:g})", f"{v[0]:.3f}", f"{v[1]:.3f}",
             f"{math.radians(v[1]):.4f}"] for v, c in zip(reg.vertices, reg.corners)]
    print(table(rows, ["p1, p2 [bar]", "τ [N·m]", "K [N·m/rad]", "K [N·m/deg]"]))
    tmin, tmax = (float(np.min(reg.vertices[:, 0])), float(np.max(reg.vertices[:, 0])))
    kmin, kmax = (float(np.min(reg.vertices[:, 1])), float(np.max(reg.vertices[:, 1])))
    print(f"  torque {tmin:.2f} … {tmax:.2f} N·m; stiffness {kmin:.2f} … {kmax:.2f} N·m/rad "
          f"({math.radians(kmin):.3f} … {math.radians(kmax):.3f} N·m/deg)")
    if args.plot:
        from .. import plotting
        from .._atomic import save_figure

        save_figure(plotting.plot_region(model, theta, p_min=args.p_min,
                                         supplies=[args.p_max] if args.p_max != 6.0 else [],
                                         uncertainty=getattr(model, "fit_report",
                                                             None) is not None),
                    args.plot, dpi=110)
        print(f"  figure written to {args.plot}")
    return 0


def _curved_set_at_angle(args: argparse.Namespace, model: ModelLike) -> int:
    """The attainable set at ``--theta-deg`` of a model nonlinear in pressure: the images
    of the box's corners, the set's ranges and its figure."""
    import numpy as np

    from ..feasibility import nonlinear_region

    theta = angle_in_range(args, model, "the set shown is the one at")
    lo, hi = model.theta_range
    theta = min(max(theta, lo), hi)
    reg = nonlinear_region(model, theta, args.p_min, args.p_max)
    print(f"recopt feasibility: attainable set at θ = {math.degrees(theta):g}° for "
          f"{args.p_min:g}–{args.p_max:g} bar (nonlinear in pressure: a curved set, bounded "
          f"by the images of the box's edges and of {len(reg.boundary) - 4} critical "
          "curve(s))")
    corners = [(args.p_min, args.p_min), (args.p_max, args.p_min), (args.p_max, args.p_max),
               (args.p_min, args.p_max)]
    rows = []
    for c1, c2 in corners:
        tau, k = float(model.torque(theta, c1, c2)), float(model.stiffness(theta, c1, c2))
        rows.append([f"({c1:g}, {c2:g})", f"{tau:.3f}", f"{k:.3f}", f"{math.radians(k):.4f}"])
    print(table(rows, ["p1, p2 [bar]", "τ [N·m]", "K [N·m/rad]", "K [N·m/deg]"]))
    points = np.concatenate(reg.boundary)
    tmin, tmax = float(points[:, 0].min()), float(points[:, 0].max())
    kmin, kmax = float(points[:, 1].min()), float(points[:, 1].max())
    print(f"  torque {tmin:.2f} … {tmax:.2f} N·m; stiffness {kmin:.2f} … {kmax:.2f} N·m/rad "
          f"({math.radians(kmin):.3f} … {math.radians(kmax):.3f} N·m/deg)")
    if args.plot:
        from .. import plotting
        from .._atomic import save_figure

        save_figure(plotting.plot_region(model, theta, p_min=args.p_min,
                                         supplies=[args.p_max] if args.p_max != 6.0 else []),
                    args.plot, dpi=110)
        print(f"  figure written to {args.plot}")
    return 0


def _envelopes(args: argparse.Namespace, model: ModelLike, k_levels: Any,
               t_levels: Any) -> int:
    """The envelopes over the working range, at the given or the model's own levels."""
    import textwrap

    import numpy as np

    from ..feasibility import envelope_levels, envelopes

    auto_k, auto_t = envelope_levels(model, p_min=args.p_min, p_max=args.p_max)
    k_levels = auto_k if k_levels is None else np.asarray(k_levels, float)
    t_levels = auto_t if t_levels is None else np.asarray(t_levels, float)
    env = envelopes(model, theta=np.linspace(*model.theta_range, 10), p_min=args.p_min,
                    p_max=args.p_max, stiffness_levels=k_levels, torque_levels=t_levels)
    print(f"recopt feasibility: envelopes over {math.degrees(model.theta_range[0]):g}–"
          f"{math.degrees(model.theta_range[1]):g}° for {args.p_min:g}–{args.p_max:g} bar")
    source = ("as given" if args.stiffness_levels is not None
              else "spread over what this model attains (--stiffness-levels sets them)")
    print(textwrap.fill(
        f"attainable torque [N·m] at each stiffness K [N·m/rad] (N·m/deg in parentheses), "
        f"— where that K is out of reach; K levels {source}; floor K: the stiffness "
        f"[N·m/rad] with both chambers at {args.p_min:g} bar", 96, initial_indent="  ",
        subsequent_indent="  "))
    header = (["θ [deg]"] + [f"K={k:.3g} ({math.radians(k):.2g})" for k in env.stiffness_levels]
              + ["floor K"])
    # about three significant digits for this actuator's torques, whatever its size
    top = np.abs(np.concatenate([env.torque_min.ravel(), env.torque_max.ravel()]))
    top = float(np.max(top[np.isfinite(top)], initial=0.0))
    decimals = 2 if top < 10 else 1 if top < 1000 else 0
    rows = []
    for i, t in enumerate(env.theta):
        cells = [f"{math.degrees(t):.1f}"]
        for j in range(env.stiffness_levels.size):
            cells.append(_range_cell(env.torque_min[j, i], env.torque_max[j, i], decimals))
        cells.append(f"{env.floor_stiffness[i]:.2f}")
        rows.append(cells)
    print(table(rows, header))
    if args.plot:
        from .. import plotting
        from .._atomic import save_figure

        save_figure(plotting.plot_envelopes(model, p_min=args.p_min, p_max=args.p_max,
                                            stiffness_levels=k_levels, torque_levels=t_levels),
                    args.plot, dpi=110)
        print(f"  figure written to {args.plot}")
    return 0


def _range_cell(lo: float, hi: float, decimals: int) -> str:
    return "—" if not math.isfinite(lo) else f"{lo:.{decimals}f} … {hi:.{decimals}f}"
