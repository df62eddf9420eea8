"""``recopt fit``: a model fitted to a torque-map CSV, with its report figures."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .arg_types import output_dir, output_file
from .options import add_force, add_quiet
from .outputs import OutputPlan
from .text import FIT_HEADER, fit_rows, progress, table

if TYPE_CHECKING:
    from .parser import Commands

__all__ = ["REPORT_FILES", "add_parser"]

#: The files ``fit --report`` may write (hysteresis.png only for a map with sweeps).
REPORT_FILES = ("torque_map.png", "fit.png", "residuals.png", "stiffness.png",
                "hysteresis.png")


def add_parser(commands: Commands) -> None:
    """Add ``fit`` to the ``recopt`` parser's ``commands``."""
    f = commands.add_parser("fit", help="fit a model to a torque-map CSV",
                            description="Fit τᵢ = αᵢ(θ)pᵢ + βᵢ(θ) to a torque-map CSV (columns "
                            "chamber, theta_deg, pressure_bar, torque_nm[, sweep]).")
    f.add_argument("csv", help="torque-map CSV file")
    add_force(f)
    add_quiet(f)
    f.add_argument("-o", "--output", required=True, type=output_file,
                   help="model JSON file to write")
    f.add_argument("--report", metavar="DIR", type=output_dir,
                   help="also write figures into DIR")
    f.add_argument("--alpha-degree", type=int, default=4, help="degree of α (default: 4)")
    f.add_argument("--beta-degree", type=int, default=5, help="degree of β (default: 5)")
    f.add_argument("--passive", choices=("once", "paper"), default="once",
                   help="count the passive torque once (default) or as seed Eq. 8")
    f.add_argument("--extrapolation", choices=("raise", "warn", "clamp"), default="raise",
                   help="what the model does outside the measured angle range, stored in the "
                   "model file: raise an error (default), evaluate with a warning, or clamp "
                   "to the range end (the allocator always clamps, with status OUT_OF_RANGE)")
    f.add_argument("--no-semantic-checks", action="store_true",
                   help="fit even a map whose physics looks implausible (a chamber's torque "
                   "falling with its own pressure, swapped chambers, pressures that look like "
                   "kPa or psi, angles that look like radians in theta_deg); by default such "
                   "a map is refused with the evidence and the fix")
    f.add_argument("--hysteresis", action="store_true",
                   help="also fit each chamber's hysteresis band from the up and down sweeps "
                   "(the model's branches; needs both sweeps at every point)")
    f.set_defaults(func=run, plan=plan)


def plan(args: argparse.Namespace) -> OutputPlan:
    """What ``fit`` reads and writes."""
    result = OutputPlan(inputs=[Path(args.csv)], files=[Path(args.output)])
    if args.report:
        rep = Path(args.report)
        result.whole.append(rep)
        result.folders.append(rep)
        result.files += [rep / n for n in REPORT_FILES]
    return result


def run(args: argparse.Namespace) -> int:
    """Run ``fit``: write the model, print its fit report, draw the report figures."""
    from ..data import TorqueMap
    from ..model import fit

    tm = TorqueMap.from_csv(args.csv)
    model = fit(tm, alpha_degree=args.alpha_degree, beta_degree=args.beta_degree,
                passive=args.passive, hysteresis=args.hysteresis,
                check_semantics=not args.no_semantic_checks,
                extrapolation=args.extrapolation)
    path = model.save(args.output)
    lo, hi = (math.degrees(v) for v in model.theta_range)
    print(f"recopt fit: {len(tm)} rows from {args.csv}, valid {lo:g}..{hi:g} deg, "
          f"passive={model.passive!r}")
    print(table(fit_rows(model.fit_report), FIT_HEADER))
    for b in model.fit_report.band or ():
        print(f"  hysteresis band, chamber {b.chamber}: mean half gap {b.mean_half_gap:.3g} "
              f"N·m, RMSE {b.rmse:.3g} N·m, max {b.max_error:.3g} N·m ({b.n_points} points)")
    print(f"  model written to {path}")
    if args.report:
        _write_report(args, tm, model)
    return 0


def _write_report(args: argparse.Namespace, tm: Any, model: Any) -> None:
    """The ``--report`` figures of the map ``tm`` and its fitted ``model``."""
    from .. import plotting
    from .._atomic import save_figure

    say = progress(args)
    if say is not None:  # five figures take a few seconds
        say("drawing the report figures")
    out = Path(args.report)
    out.mkdir(parents=True, exist_ok=True)
    figs = {"torque_map.png": plotting.plot_torque_map(tm),
            "fit.png": plotting.plot_fit(model, tm),
            "residuals.png": plotting.plot_residuals(model.fit_report),
            "stiffness.png": plotting.plot_stiffness(model)}
    if tm.has_sweeps:
        figs["hysteresis.png"] = plotting.plot_hysteresis(tm)
    for name, fig in figs.items():
        save_figure(fig, out / name, dpi=110)
    print(f"  report figures written to {out}/: {', '.join(figs)}")
