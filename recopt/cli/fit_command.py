"""``recopt fit``: a model fitted to a torque-map CSV, with its report figures."""

from __future__ import annotations

import argparse
import math
import textwrap
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .arg_types import knot_counts, nonnegative_int, output_dir, output_file
from .options import add_force, add_quiet
from .outputs import OutputPlan
from .text import FIT_HEADER, SPLINE_FIT_HEADER, fit_rows, progress, spline_fit_rows, table

if TYPE_CHECKING:
    from .parser import Commands

__all__ = ["REPORT_FILES", "add_parser"]

#: The files ``fit --report`` may write (hysteresis.png only for a map with sweeps).
REPORT_FILES = ("torque_map.png", "fit.png", "residuals.png", "stiffness.png",
                "hysteresis.png")


def add_parser(commands: Commands) -> None:
    """Add ``fit`` to the ``recopt`` parser's ``commands``."""
    f = commands.add_parser("fit", help="fit a model to a torque-map CSV",
                            description="Fit τᵢ = αᵢ(θ)pᵢ + βᵢ(θ) (--pressure-model linear, "
                            "the default) or a cubic spline in angle and pressure per chamber "
                            "(--pressure-model spline) to a torque-map CSV (columns chamber, "
                            "theta_deg, pressure_bar, torque_nm[, sweep]).")
    f.add_argument("csv", help="torque-map CSV file")
    add_force(f)
    add_quiet(f)
    f.add_argument("-o", "--output", required=True, type=output_file,
                   help="model JSON file to write")
    f.add_argument("--report", metavar="DIR", type=output_dir,
                   help="also write figures into DIR")
    f.add_argument("--pressure-model", choices=("linear", "spline"), default="linear",
                   help="the model family: linear in each chamber's pressure (the seed's, "
                   "default) or a spline in angle and pressure (pneumatic muscles; the linear "
                   "fit's report suggests it when its residuals show structure in pressure)")
    f.add_argument("--knots", type=knot_counts, metavar="NT,NP",
                   help="--pressure-model spline: interior knots in angle and in pressure "
                   "(default: chosen by the fit from the data; its report says how)")
    f.add_argument("--alpha-degree", type=nonnegative_int, default=None,
                   help="--pressure-model linear: degree of α (default: 4)")
    f.add_argument("--beta-degree", type=nonnegative_int, default=None,
                   help="--pressure-model linear: degree of β (default: 5)")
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
    from ..allocation import family_of
    from ..data import TorqueMap
    from ..model import fit

    family = _family_arguments(args)
    tm = TorqueMap.from_csv(args.csv)
    model = fit(tm, passive=args.passive, hysteresis=args.hysteresis,
                check_semantics=not args.no_semantic_checks,
                extrapolation=args.extrapolation, pressure_model=args.pressure_model,
                **family)
    path = model.save(args.output)
    lo, hi = (math.degrees(v) for v in model.theta_range)
    print(f"recopt fit: {len(tm)} rows from {args.csv}, valid {lo:g}..{hi:g} deg, "
          f"passive={model.passive!r}, pressure model {args.pressure_model}")
    report = model.fit_report
    linear = family_of(model).linear_in_pressure
    if linear:
        print(table(fit_rows(report), FIT_HEADER))
    else:
        print(table(spline_fit_rows(report), SPLINE_FIT_HEADER))
        for line in _spline_report_lines(report):
            print(f"  {line}")
    for b in report.band or ():
        print(f"  hysteresis band, chamber {b.chamber}: mean half gap "
              f"{b.mean_half_gap:.3g} N·m, RMSE {b.rmse:.3g} N·m, max {b.max_error:.3g} "
              f"N·m ({b.n_points} points)")
    if linear:
        hint = report.pressure_structure_hint
        if hint is not None:
            print(textwrap.fill(f"note: {hint}", 96, initial_indent="  ",
                                subsequent_indent="    "))
    print(f"  model written to {path}")
    if args.report:
        _write_report(args, tm, model)
    return 0


def _family_arguments(args: argparse.Namespace) -> dict[str, Any]:
    """The family's own options as :func:`recopt.fit` keywords; the other family's refused
    in the command's words."""
    from ..allocation import FAMILIES
    from ..errors import ConfigurationError

    if not FAMILIES[args.pressure_model].linear_in_pressure:
        given = [o for o, v in (("--alpha-degree", args.alpha_degree),
                                ("--beta-degree", args.beta_degree)) if v is not None]
        if given:
            verb = "sets" if len(given) == 1 else "set"
            raise ConfigurationError(f"{' and '.join(given)} {verb} the linear model's "
                                     "polynomials; a spline model's resolution is set by "
                                     "--knots NT,NP (or drop --pressure-model spline)")
        return {"knots": args.knots}
    if args.knots is not None:
        raise ConfigurationError("--knots sets a spline model's resolution; add "
                                 "--pressure-model spline, or set the linear model's with "
                                 "--alpha-degree and --beta-degree")
    return {"alpha_degree": 4 if args.alpha_degree is None else args.alpha_degree,
            "beta_degree": 5 if args.beta_degree is None else args.beta_degree}


def _spline_report_lines(report: Any) -> list[str]:
    """What a spline fit's report holds beside its per-chamber table (the band's lines
    follow for either family): the knots and how they came about, and the constraint."""
    choice = report.knot_choice
    n_t, n_p = report.interior_knots
    lines = [f"interior knots: {n_t} in angle, {n_p} in pressure"]
    if choice is not None and choice.source == "cross-validated":
        lines.append(f"  chosen by cross-validation ({len(choice.candidates)} counts tried, "
                     f"each angle's pressure staircase held out in turn; --knots "
                     f"overrides): held-out torque RMSE {choice.validation_rmse:.3g} N·m")
    elif choice is not None:
        lines.append(f"  {choice.source}: held-out torque RMSE "
                     f"{choice.validation_rmse:.3g} N·m")
    return [*lines, f"monotone in each chamber's own pressure: {report.monotone}"]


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
