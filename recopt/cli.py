"""Command line: ``recopt demo | fit``.

Every sub-command has ``--help``; wrong arguments and recopt errors print one line on
stderr and exit with status 2.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from .errors import RecoptError

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _table(rows: Sequence[Sequence[object]], header: Sequence[str]) -> str:
    cells = [[str(h) for h in header]] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join("    " + line for line in lines)


def _fit_rows(report) -> list[list[str]]:  # type: ignore[no-untyped-def]
    return [[c.chamber, c.n_points, f"{c.rmse:.3f}", f"{c.max_error:.3f}", f"{c.r2:.5f}",
             f"{c.condition_scaled:.3g}"] for c in report.chambers]


_FIT_HEADER = ["chamber", "points", "RMSE [N·m]", "max [N·m]", "R²", "cond(scaled)"]


def _cmd_demo(args: argparse.Namespace) -> int:
    from .demo import run_demo

    res = run_demo(args.out, seed=args.seed, figures=not args.no_figures)
    tm = res.torque_map
    n_angles = [tm.distinct(c)[0].size for c in (1, 2)]
    n_press = [tm.distinct(c)[1].size for c in (1, 2)]
    print(f"recopt demo: virtual sREC measured on the virtual test rig (seed {args.seed})")
    print(f"  rig: {len(tm)} steady-state captures ({n_angles[0]} angles × {n_press[0]} "
          f"pressures × 2 chambers × 2 sweeps), {res.protocol_duration / 60:.0f} min of "
          "simulated rig time")
    hyst = tm.hysteresis()
    print(f"  friction hysteresis (down − up)/2: {hyst.half_width.min():.2f} – "
          f"{hyst.half_width.max():.2f} N·m")
    print(f"  fit τᵢ = αᵢ(θ)·pᵢ + βᵢ(θ), degrees {res.model.alpha_degree}/"
          f"{res.model.beta_degree}, scaled angle:")
    print(_table(_fit_rows(res.model.fit_report), _FIT_HEADER))
    v0 = next(iter(res.validations.values()))
    print(f"  model vs. both-chambers joint measurement ({v0.theta.size} points, "
          "0.4–6 bar, sweep-averaged):")
    rows = [[mode, f"{v.torque_rmse:.3f}", f"{v.torque_max:.3f}",
             f"{math.radians(v.stiffness_rmse):.4f}", f"{math.radians(v.stiffness_max):.4f}"]
            for mode, v in res.validations.items()]
    print(_table(rows, ["passive", "τ RMSE [N·m]", "τ max [N·m]", "K RMSE [N·m/deg]",
                        "K max [N·m/deg]"]))
    if res.files:
        print(f"  wrote {len(res.files)} files to {Path(args.out).resolve()}/:")
        print("    " + ", ".join(p.name for p in res.files.values()))
    print(f"  done in {res.elapsed:.1f} s")
    return 0


def _cmd_fit(args: argparse.Namespace) -> int:
    from .data import TorqueMap
    from .model import fit

    tm = TorqueMap.from_csv(args.csv)
    model = fit(tm, alpha_degree=args.alpha_degree, beta_degree=args.beta_degree,
                passive=args.passive)
    path = model.save(args.output)
    lo, hi = (math.degrees(v) for v in model.theta_range)
    print(f"recopt fit: {len(tm)} rows from {args.csv}, valid {lo:g}..{hi:g} deg, "
          f"passive={model.passive!r}")
    print(_table(_fit_rows(model.fit_report), _FIT_HEADER))
    print(f"  model written to {path}")
    if args.report:
        from . import plotting

        out = Path(args.report)
        out.mkdir(parents=True, exist_ok=True)
        figs = {"torque_map.png": plotting.plot_torque_map(tm),
                "fit.png": plotting.plot_fit(model, tm),
                "residuals.png": plotting.plot_residuals(model.fit_report),
                "stiffness.png": plotting.plot_stiffness(model)}
        if tm.has_sweeps:
            figs["hysteresis.png"] = plotting.plot_hysteresis(tm)
        for name, fig in figs.items():
            fig.savefig(out / name, dpi=110)
        print(f"  report figures written to {out}/: {', '.join(figs)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``recopt`` command."""
    from . import __version__

    parser = _Parser(prog="recopt", description="Torque and stiffness allocation for "
                     "pneumatic REC actuators: rig data → fitted model → chamber pressures.")
    parser.add_argument("--version", action="version", version=f"recopt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    demo = sub.add_parser("demo", help="run the whole pipeline on the embedded virtual sREC",
                          description="Measure the virtual sREC on the virtual test rig, fit "
                          "the model, validate it and write figures.")
    demo.add_argument("--out", default="recopt-demo", help="output folder (default: %(default)s)")
    demo.add_argument("--seed", type=int, default=0, help="sensor-noise seed (default: 0)")
    demo.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    demo.set_defaults(func=_cmd_demo)

    f = sub.add_parser("fit", help="fit a model to a torque-map CSV",
                       description="Fit τᵢ = αᵢ(θ)pᵢ + βᵢ(θ) to a torque-map CSV (columns "
                       "chamber, theta_deg, pressure_bar, torque_nm[, sweep]).")
    f.add_argument("csv", help="torque-map CSV file")
    f.add_argument("-o", "--output", required=True, help="model JSON file to write")
    f.add_argument("--report", metavar="DIR", help="also write figures into DIR")
    f.add_argument("--alpha-degree", type=int, default=4, help="degree of α (default: 4)")
    f.add_argument("--beta-degree", type=int, default=5, help="degree of β (default: 5)")
    f.add_argument("--passive", choices=("once", "paper"), default="once",
                   help="count the passive torque once (default) or as seed Eq. 8")
    f.set_defaults(func=_cmd_fit)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``recopt`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (RecoptError, FileNotFoundError, IsADirectoryError, PermissionError) as e:
        print(f"recopt {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
