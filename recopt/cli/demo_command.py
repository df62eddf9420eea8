"""``recopt demo``: the whole pipeline on the embedded virtual sREC (or muscle pair)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from .arg_types import nonnegative_int, output_dir
from .options import add_force, add_quiet
from .outputs import OutputPlan
from .text import FIT_HEADER, fit_rows, progress, table

if TYPE_CHECKING:
    from .parser import Commands

__all__ = ["add_parser"]


def add_parser(commands: Commands) -> None:
    """Add ``demo`` to the ``recopt`` parser's ``commands``."""
    demo = commands.add_parser("demo", help="run the whole pipeline on the embedded virtual "
                               "sREC", description="Measure the virtual sREC on the virtual "
                               "test rig, fit the model, validate it and write figures.")
    add_force(demo)
    add_quiet(demo)
    demo.add_argument("--out", default="recopt-demo", type=output_dir,
                      help="output folder (default: %(default)s)")
    demo.add_argument("--seed", type=nonnegative_int, default=0,
                      help="sensor-noise seed, >= 0 (default: 0)")
    demo.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    demo.add_argument("--plant", choices=("srec", "pam"), default="srec",
                      help="srec: the virtual sREC (default); pam: the virtual "
                      "pneumatic-muscle pair, fitted linear and spline side by side (output "
                      "default recopt-demo-pam)")
    demo.set_defaults(func=run, plan=plan)


def _out(args: argparse.Namespace) -> Path:
    """The output folder: ``--out``, whose default for the muscle pair is its own."""
    return Path(args.out if args.plant != "pam" or args.out != "recopt-demo"
                else "recopt-demo-pam")


def plan(args: argparse.Namespace) -> OutputPlan:
    """What ``demo`` writes."""
    out = _out(args)
    result = OutputPlan(folders=[out])
    if not args.no_figures:
        result.whole.append(out)
    models = (("model_linear.json", "model_spline.json") if args.plant == "pam"
              else ("model.json",))
    result.files += [out / n for n in ("torque_map.csv", *models)]
    return result


def run(args: argparse.Namespace) -> int:
    """Run ``demo``; print what it measured, fitted and validated."""
    from ..demo import run_demo

    if args.plant == "pam":
        return _run_pam(args)
    res = run_demo(args.out, seed=args.seed, figures=not args.no_figures,
                   progress=progress(args))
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
    print(table(fit_rows(res.model.fit_report), FIT_HEADER))
    v0 = next(iter(res.validations.values()))
    print(f"  model vs. both-chambers joint measurement ({v0.theta.size} points, "
          "0.4–6 bar, sweep-averaged):")
    rows = [[mode, f"{v.torque_rmse:.3f}", f"{v.torque_max:.3f}",
             f"{v.stiffness_rmse:.3f}", f"{v.stiffness_max:.3f}"]
            for mode, v in res.validations.items()]
    print(table(rows, ["passive", "τ RMSE [N·m]", "τ max [N·m]", "K RMSE [N·m/rad]",
                       "K max [N·m/rad]"]))
    print("  seed Fig. 12 demands over the range: the inversion E⁻¹(d − r) vs the bounded QP")
    rows = [[f"{tau:g} N·m, {sigma:g} N·m/deg", f"{100 * v['inverse_out_of_box']:.0f} %",
             f"{v['inverse_max_violation_bar']:.2f}", f"{100 * v['qp_feasible']:.0f} %"]
            for (tau, sigma), v in res.fig12.items()]
    print(table(rows, ["demand", "inverse leaves box", "max violation [bar]",
                       "QP meets demand"]))
    if res.files:
        print(f"  wrote {len(res.files)} files to {Path(args.out).resolve()}/:")
        print("    " + ", ".join(p.name for p in res.files.values()))
    print(f"  done in {res.elapsed:.1f} s")
    return 0


def _run_pam(args: argparse.Namespace) -> int:
    """``demo --plant pam``: the muscle pair fitted linear and spline, side by side."""
    from ..demo import run_pam_demo

    out = args.out if args.out != "recopt-demo" else "recopt-demo-pam"
    res = run_pam_demo(out, seed=args.seed, figures=not args.no_figures,
                       progress=progress(args))
    tm = res.torque_map
    print(f"recopt demo --plant pam: virtual pneumatic-muscle pair (two McKibben muscles, "
          f"20 mm × 300 mm, on a 30 mm pulley) measured on the virtual rig (seed {args.seed})")
    print(f"  rig: {len(tm)} steady-state captures ({tm.distinct(1)[0].size} angles × "
          f"{tm.distinct(1)[1].size} pressures × 2 muscles × 2 sweeps)")
    rows = []
    for name, m in res.models.items():
        rep = m.fit_report.chambers
        t = res.tracking[name]
        rows.append([name, f"{max(c.rmse for c in rep):.3f}", f"{t['torque_rms']:.3f}",
                     f"{t['torque_p95']:.3f}", f"{t['torque_max']:.3f}",
                     f"{t['stiffness_rms']:.3f}", f"{t['stiffness_rms_pct']:.2f}"])
    n = 10_000
    print(f"  each model's allocator on {n:,} demands from the plant's own attainable set, "
          "judged by the plant:")
    print(table(rows, ["model", "fit RMSE [N·m]", "torque RMS [N·m]", "p95 [N·m]",
                       "max [N·m]", "stiffness RMS [N·m/rad]", "[% of range]"]))
    for role, path in res.files.items():
        print(f"  {role}: {path}")
    print(f"  done in {res.elapsed:.1f} s")
    return 0
