"""Command line: ``recopt demo | fit | allocate | feasibility | export-c | experiment |
bench``.

Every sub-command has ``--help``; options are never abbreviated. Exit status: 0 on
success (``allocate`` also when the allocation is not FEASIBLE: its status is in the JSON;
with ``--strict`` such an allocation exits 3); 2 for wrong arguments, unreadable or
invalid input files and unwritable outputs, each reported in one line on stderr
(``recopt COMMAND: error: ...``). Output paths are checked before any work starts;
existing output files are refused unless ``--force``. Warnings (e.g. a poor fit) are one
line each on stderr (``recopt COMMAND: warning: ...``). A reader that closes the pipe
early (``recopt experiment list | head -1``) ends the command quietly with status 0.
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from .errors import RecoptError

__all__ = ["main"]

#: The first line of the allocation benchmark's allocation.md.
ALLOCATION_TITLE = "# Allocation benchmark: every method on the same demands"

_EXIT_CODES = ("exit status: 0 success; 2 wrong arguments, invalid input files or "
               "unwritable outputs (one line on stderr); 3 'allocate --strict' with an "
               "allocation that is not FEASIBLE")
#: ``allocate --strict``: the allocation was computed but is not FEASIBLE.
EXIT_NOT_FEASIBLE = 3


def _nonnegative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {value}")
    return value


def _figure_path(text: str) -> str:
    """A figure file name whose extension matplotlib can write."""
    from matplotlib.backend_bases import FigureCanvasBase

    formats = FigureCanvasBase.get_supported_filetypes()
    ext = Path(text).suffix.lower().lstrip(".")
    if ext not in formats:
        raise argparse.ArgumentTypeError(
            f"cannot write a figure as {text!r}: the extension must be one of "
            f"{', '.join(sorted(formats))}")
    _check_output_file(text)
    return text


def _output_file(text: str) -> str:
    _check_output_file(text)
    return text


def _output_dir(text: str) -> str:
    _check_output_dir(text)
    return text


def _check_output_file(text: str) -> None:
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder, expected a file name")
    parent = path.parent
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"cannot write {text!r}: {str(parent)!r} is not an "
                                         "existing folder")


def _check_output_dir(text: str) -> None:
    path = Path(text)
    for p in (path, *path.parents):
        if p.exists():
            if not p.is_dir():
                raise argparse.ArgumentTypeError(
                    f"cannot write into {text!r}: {str(p)!r} exists and is not a folder")
            return


def _json_safe(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


class _Parser(argparse.ArgumentParser):
    """No abbreviations (``--stiffness`` must not mean ``--stiffness-nm-per-deg``: a 57×
    unit error); errors in one line."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs["allow_abbrev"] = False
        super().__init__(*args, **kwargs)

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


def _cmd_demo_pam(args: argparse.Namespace) -> int:
    from .demo import run_pam_demo

    out = args.out if args.out != "recopt-demo" else "recopt-demo-pam"
    res = run_pam_demo(out, seed=args.seed, figures=not args.no_figures,
                       progress=_progress(args))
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
    print(_table(rows, ["model", "fit RMSE [N·m]", "torque RMS [N·m]", "p95 [N·m]",
                        "max [N·m]", "stiffness RMS [N·m/rad]", "[% of range]"]))
    for role, path in res.files.items():
        print(f"  {role}: {path}")
    print(f"  done in {res.elapsed:.1f} s")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from .demo import run_demo

    if args.plant == "pam":
        return _cmd_demo_pam(args)
    res = run_demo(args.out, seed=args.seed, figures=not args.no_figures,
                   progress=_progress(args))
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
             f"{v.stiffness_rmse:.3f}", f"{v.stiffness_max:.3f}"]
            for mode, v in res.validations.items()]
    print(_table(rows, ["passive", "τ RMSE [N·m]", "τ max [N·m]", "K RMSE [N·m/rad]",
                        "K max [N·m/rad]"]))
    print("  seed Fig. 12 demands over the range: the inversion E⁻¹(d − r) vs the bounded QP")
    rows = [[f"{tau:g} N·m, {sigma:g} N·m/deg", f"{100 * v['inverse_out_of_box']:.0f} %",
             f"{v['inverse_max_violation_bar']:.2f}", f"{100 * v['qp_feasible']:.0f} %"]
            for (tau, sigma), v in res.fig12.items()]
    print(_table(rows, ["demand", "inverse leaves box", "max violation [bar]",
                        "QP meets demand"]))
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
                passive=args.passive, hysteresis=args.hysteresis,
                check_semantics=not args.no_semantic_checks,
                extrapolation=args.extrapolation)
    path = model.save(args.output)
    lo, hi = (math.degrees(v) for v in model.theta_range)
    print(f"recopt fit: {len(tm)} rows from {args.csv}, valid {lo:g}..{hi:g} deg, "
          f"passive={model.passive!r}")
    print(_table(_fit_rows(model.fit_report), _FIT_HEADER))
    for b in model.fit_report.band or ():
        print(f"  hysteresis band, chamber {b.chamber}: mean half gap {b.mean_half_gap:.3g} "
              f"N·m, RMSE {b.rmse:.3g} N·m, max {b.max_error:.3g} N·m ({b.n_points} points)")
    print(f"  model written to {path}")
    if args.report:
        from . import plotting

        say = _progress(args)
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
        from ._atomic import save_figure

        for name, fig in figs.items():
            save_figure(fig, out / name, dpi=110)
        print(f"  report figures written to {out}/: {', '.join(figs)}")
    return 0


def _cmd_allocate(args: argparse.Namespace) -> int:
    import json

    from .allocation import Allocator
    from .model import load

    model = load(args.model)  # either family
    alloc = None
    if args.method is None and model.pressure_model == "linear":
        # a one-shot process: the exact QP's C port (compiled once into a cached library)
        # starts in a third of the time numba needs and gives the same answers
        from .codegen import find_c_compiler

        if find_c_compiler() is not None:
            try:
                alloc = Allocator(model, method="compiled", **_allocator_kwargs(args))
            except RecoptError:  # a compiler that cannot build it: the numba path
                alloc = None
    if alloc is None:
        alloc = Allocator(model, method=args.method, **_allocator_kwargs(args))
    theta = math.radians(args.theta_deg)
    k = math.degrees(args.stiffness_nm_per_deg)  # N·m/deg → N·m/rad
    if args.branch != 0.0 and not getattr(model, "has_band", False):
        print(f"recopt allocate: warning: {args.model} has no hysteresis band (fit it with "
              "--hysteresis); --branch is ignored, the centre model is used", file=sys.stderr)
    res = alloc.allocate(theta, args.torque, k, branch=args.branch)
    out = {
        "method": res.method,
        "status": res.status.name.lower(),
        "p1_bar": res.p1,
        "p2_bar": res.p2,
        "torque_nm": res.torque,
        "stiffness_nm_per_rad": res.stiffness,
        "stiffness_nm_per_deg": math.radians(res.stiffness),
        "torque_error_nm": res.torque_error,
        "stiffness_error_nm_per_rad": res.stiffness_error,
        "bound1": res.bound1.name.lower(),
        "bound2": res.bound2.name.lower(),
        "violation_bar": res.violation,
        "theta_rad": res.theta,
        "demand": {"theta_deg": args.theta_deg, "torque_nm": args.torque,
                   "stiffness_nm_per_deg": args.stiffness_nm_per_deg, "branch": args.branch},
        "settings": {"p_min_bar": alloc.settings.p_min, "p_max_bar": alloc.settings.p_max,
                     "weights": list(alloc.settings.weights),
                     "priority": alloc.settings.priority},
    }
    print(json.dumps(_json_safe(out), indent=2, allow_nan=False))
    if args.strict and res.status.name != "FEASIBLE":
        return EXIT_NOT_FEASIBLE
    return 0


def _cmd_feasibility(args: argparse.Namespace) -> int:
    import numpy as np

    from .feasibility import envelopes
    from .feasibility import linear_region as feasible_region
    from .model import RECModel

    model = RECModel.load(args.model)
    if args.p_max <= args.p_min:
        print(f"recopt feasibility: error: --p-max ({args.p_max:g} bar) must exceed "
              f"--p-min ({args.p_min:g} bar)", file=sys.stderr)
        return 2
    if args.theta_deg is not None:
        theta = math.radians(args.theta_deg)
        reg = feasible_region(model, theta, args.p_min, args.p_max)
        print(f"recopt feasibility: attainable set at θ = {args.theta_deg:g}° for "
              f"{args.p_min:g}–{args.p_max:g} bar (area {reg.area:.1f} N·m·N·m/rad)")
        rows = [[f"({c[0]:g}, {c[1]:g})", f"{v[0]:.3f}", f"{v[1]:.3f}",
                 f"{math.radians(v[1]):.4f}"] for v, c in zip(reg.vertices, reg.corners)]
        print(_table(rows, ["p1, p2 [bar]", "τ [N·m]", "K [N·m/rad]", "K [N·m/deg]"]))
        tmin, tmax = (float(np.min(reg.vertices[:, 0])), float(np.max(reg.vertices[:, 0])))
        kmin, kmax = (float(np.min(reg.vertices[:, 1])), float(np.max(reg.vertices[:, 1])))
        print(f"  torque {tmin:.2f} … {tmax:.2f} N·m; stiffness {kmin:.2f} … {kmax:.2f} N·m/rad "
              f"({math.radians(kmin):.3f} … {math.radians(kmax):.3f} N·m/deg)")
        if args.plot:
            from . import plotting
            from ._atomic import save_figure

            save_figure(plotting.plot_region(model, theta, p_min=args.p_min,
                                             supplies=[args.p_max] if args.p_max != 6.0 else [],
                                             uncertainty=model.fit_report is not None),
                        args.plot, dpi=110)
            print(f"  figure written to {args.plot}")
        return 0
    env = envelopes(model, theta=np.linspace(*model.theta_range, 10), p_min=args.p_min,
                    p_max=args.p_max)
    print(f"recopt feasibility: envelopes over {math.degrees(model.theta_range[0]):g}–"
          f"{math.degrees(model.theta_range[1]):g}° for {args.p_min:g}–{args.p_max:g} bar")
    # stiffness in N·m/rad; the levels are the seed's, so their N·m/deg is kept beside
    header = ["θ [deg]"] + [f"τ at K={k:.3g} N·m/rad ({math.radians(k):.2g} N·m/deg) [N·m]"
                            for k in env.stiffness_levels] + ["floor K [N·m/rad]"]
    rows = []
    for i, t in enumerate(env.theta):
        cells = [f"{math.degrees(t):.1f}"]
        for j in range(env.stiffness_levels.size):
            lo, hi = env.torque_min[j, i], env.torque_max[j, i]
            cells.append("—" if not np.isfinite(lo) else f"{lo:.1f} … {hi:.1f}")
        cells.append(f"{env.floor_stiffness[i]:.2f}")
        rows.append(cells)
    print(_table(rows, header))
    if args.plot:
        from . import plotting
        from ._atomic import save_figure

        save_figure(plotting.plot_envelopes(model, p_min=args.p_min, p_max=args.p_max),
                    args.plot, dpi=110)
        print(f"  figure written to {args.plot}")
    return 0


def _cmd_export_c(args: argparse.Namespace) -> int:
    from .allocation import Allocator
    from .codegen import export_c
    from .model import load

    model = load(args.model)  # either family
    alloc = Allocator(model, **_allocator_kwargs(args), rate_limit=args.rate_limit,
                      on_invalid=args.on_invalid)
    paths = export_c(model, alloc.settings, args.out, prefix=args.prefix,
                     source=str(args.model), precision=args.precision)
    print(f"recopt export-c: wrote {paths['header']} and {paths['source']} "
          f"({args.precision} precision)")
    return 0


def _cmd_experiment(args: argparse.Namespace) -> int:
    from .model import fit
    from .plant import VirtualRig, virtual_srec
    from .sim import EXPERIMENTS, run_experiment

    if args.name == "list" or args.name not in EXPERIMENTS:
        if args.name != "list":
            print(f"recopt experiment: error: unknown experiment {args.name!r}; known: "
                  f"{', '.join(EXPERIMENTS)}", file=sys.stderr)
            return 2
        for name, spec in EXPERIMENTS.items():
            print(f"{name:22s} {spec.description}")
        return 0
    plant = virtual_srec()
    say = _progress(args)
    if say is not None:
        say("measuring the virtual sREC on the rig and fitting its model")
    # with the hysteresis band: its centre is the seed's model bit for bit, and the
    # compensated configuration of the hri-* experiments uses the band
    model = fit(VirtualRig(plant, seed=args.seed).measure().torque_map, hysteresis=True)
    out = Path(args.out) if args.out else Path("recopt-experiments") / args.name
    res = run_experiment(args.name, model, plant, out_dir=out, time_scale=args.time_scale,
                         seed=args.seed, progress=say)
    print(f"recopt experiment {args.name}: {res.description}")
    keys = ["max_torque_error_nm", "rms_torque_error_nm", "rms_stiffness_error_nm_per_rad",
            "max_position_deviation_deg", "max_pressure_bound_violation_bar",
            "saturated_fraction"]
    rows = [[cfg, *("—" if m[k] is None else f"{m[k]:.3g}" for k in keys)]
            for cfg, m in res.metrics.items()]
    print(_table(rows, ["config", "max τ err [N·m]", "RMS τ err [N·m]", "RMS K err [N·m/rad]",
                        "max Δθ [deg]", "max bound viol. [bar]", "saturated"]))
    print(f"  wrote {', '.join(p.name for p in res.files.values())} to {out}/")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    import json

    from . import plotting
    from ._atomic import save_figure, write_text
    from .bench import ALL_METHODS, run_benchmark, run_nonlinear_benchmark
    from .model import fit
    from .plant import VirtualRig, virtual_srec

    if args.startup or args.plant == "pam":  # a Markdown report
        (name,) = _bench_files(args)
        if args.startup:
            from .bench import run_startup_benchmark

            report = run_startup_benchmark(2 if args.quick else 5)
        else:
            report = run_nonlinear_benchmark(500 if args.quick else 10_000, quick=args.quick)
        print(report)
        if args.out:
            out = Path(args.out)
            out.mkdir(parents=True, exist_ok=True)
            write_text(out / name, report, encoding="utf-8")
            print(f"\nwrote {name} to {out}/")
        return 0

    tm = VirtualRig(virtual_srec(), seed=0).measure().torque_map
    model = fit(tm)
    methods = args.methods or ALL_METHODS
    unknown = sorted(set(methods) - set(ALL_METHODS))
    if unknown:
        print(f"recopt bench: error: unknown method(s) {unknown}; known: "
              f"{', '.join(ALL_METHODS)}", file=sys.stderr)
        return 2
    sizes = ({"n_calls": 200, "n_slow": 20, "batch_size": 20_000} if args.quick
             else {"n_calls": 4000, "n_slow": 400, "batch_size": 1_000_000})
    result = run_benchmark(model, tm, methods=methods, progress=not args.quick, **sizes)
    table = result.to_markdown()
    print(table)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        write_text(out / "allocation.md", f"{ALLOCATION_TITLE}\n\n{table}\n", encoding="utf-8")
        write_text(out / "allocation.json", json.dumps(result.as_dict(), indent=2) + "\n",
                   encoding="utf-8")
        save_figure(plotting.plot_benchmark(result), out / "allocation.png", dpi=110)
        print(f"\nwrote {', '.join(_bench_files(args))} to {out}/")
    return 0


def _add_force(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--force", action="store_true",
                        help="overwrite existing output files (default: refuse, before any "
                        "work)")


def _bench_files(args: argparse.Namespace) -> tuple[str, ...]:
    """The files ``recopt bench`` writes into ``--out``, by what it runs."""
    if args.startup:
        return ("startup.md",)
    if args.plant == "pam":
        return ("nonlinear.md",)
    return ("allocation.md", "allocation.json", "allocation.png")


def _outputs(args: argparse.Namespace) -> list[Path]:
    """The files a command would overwrite (a folder of many outputs counts as one entry if
    it holds anything): checked before the work starts unless ``--force``."""
    c = args.command
    files: list[Path] = []
    folders: list[Path] = []
    if c == "fit":
        files.append(Path(args.output))
        if args.report:
            folders.append(Path(args.report))
    elif c == "feasibility" and args.plot:
        files.append(Path(args.plot))
    elif c == "export-c":
        files += [Path(args.out) / f"{args.prefix}.{ext}" for ext in ("h", "c")]
    elif c == "demo" and not args.no_figures:
        folders.append(Path(args.out))
    elif c == "demo":
        files += [Path(args.out) / n for n in ("torque_map.csv", "model.json")]
    elif c == "experiment" and args.name != "list":
        out = Path(args.out) if args.out else Path("recopt-experiments") / args.name
        files += [out / n for n in ("traces.csv", "metrics.json", f"{args.name}.png")]
    elif c == "bench" and args.out:
        files += [Path(args.out) / n for n in _bench_files(args)]
    taken = [p for p in files if p.is_file()]
    taken += [p for p in folders if p.is_dir() and any(p.iterdir())]
    return taken


def _add_allocator_arguments(parser: argparse.ArgumentParser) -> None:
    """The allocator settings shared by ``allocate`` and ``export-c``."""
    parser.add_argument("--p-min", type=float, default=0.4, help="pressure floor, bar (0.4)")
    parser.add_argument("--p-max", type=float, default=6.0, help="supply pressure, bar (6)")
    parser.add_argument("--weights", type=float, nargs=2, metavar=("WT", "WK"),
                        help="w_τ in 1/(N·m)², w_K in 1/(N·m/rad)² for demands that cannot "
                        "both be met (default: 1 and (5°)² = 0.0076: a stiffness error is "
                        "priced as the torque error it causes at a 5° deflection, so 1 "
                        "N·m/rad of it costs as much as 0.087 N·m of torque error)")
    parser.add_argument("--priority", choices=("torque", "stiffness"), default=None,
                        help="lexicographic priority instead of weights")


def _allocator_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    kwargs = {"p_min": args.p_min, "p_max": args.p_max, "priority": args.priority}
    if args.weights is not None:
        kwargs["weights"] = tuple(args.weights)
    return kwargs


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``recopt`` command."""
    from . import __version__

    parser = _Parser(prog="recopt", description="Torque and stiffness allocation for "
                     "pneumatic REC actuators: rig data → fitted model → chamber pressures.",
                     epilog=_EXIT_CODES)
    parser.add_argument("--version", action="version", version=f"recopt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    demo = sub.add_parser("demo", help="run the whole pipeline on the embedded virtual sREC",
                          description="Measure the virtual sREC on the virtual test rig, fit "
                          "the model, validate it and write figures.")
    _add_force(demo)
    _add_quiet(demo)
    demo.add_argument("--out", default="recopt-demo", type=_output_dir,
                      help="output folder (default: %(default)s)")
    demo.add_argument("--seed", type=_nonnegative_int, default=0,
                      help="sensor-noise seed, >= 0 (default: 0)")
    demo.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    demo.add_argument("--plant", choices=("srec", "pam"), default="srec",
                      help="srec: the virtual sREC (default); pam: the virtual "
                      "pneumatic-muscle pair, fitted linear and spline side by side (output "
                      "default recopt-demo-pam)")
    demo.set_defaults(func=_cmd_demo)

    f = sub.add_parser("fit", help="fit a model to a torque-map CSV",
                       description="Fit τᵢ = αᵢ(θ)pᵢ + βᵢ(θ) to a torque-map CSV (columns "
                       "chamber, theta_deg, pressure_bar, torque_nm[, sweep]).")
    f.add_argument("csv", help="torque-map CSV file")
    _add_force(f)
    _add_quiet(f)
    f.add_argument("-o", "--output", required=True, type=_output_file,
                   help="model JSON file to write")
    f.add_argument("--report", metavar="DIR", type=_output_dir,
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
    f.set_defaults(func=_cmd_fit)

    a = sub.add_parser("allocate", help="chamber pressures for one torque/stiffness demand",
                       description="Allocate chamber pressures for a desired torque and "
                       "stiffness at one angle; prints the allocation as JSON.")
    a.add_argument("model", help="model JSON file (from 'recopt fit' or 'recopt demo')")
    a.add_argument("--theta-deg", type=float, required=True, help="joint angle in deg")
    a.add_argument("--torque", type=float, required=True, help="desired torque in N·m")
    a.add_argument("--stiffness-nm-per-deg", type=float, required=True,
                   help="desired stiffness in N·m/deg (the seed's unit)")
    from .allocation import METHODS

    a.add_argument("--method", default=None, choices=sorted(METHODS), metavar="METHOD",
                   help="allocation method, one of: " + ", ".join(sorted(METHODS))
                   + " (default for a model linear in pressure: compiled — the exact QP's C "
                   "port, the same answers as exact in a third of its start-up — where a C "
                   "compiler is found, else exact; nonlinear for a spline model)")
    a.add_argument("--strict", action="store_true",
                   help=f"exit with status {EXIT_NOT_FEASIBLE} when the allocation is not "
                   "FEASIBLE (saturated, singular, out of range, invalid; the JSON is printed "
                   "either way)")
    a.add_argument("--branch", type=float, default=0.0,
                   help="hysteresis branch z in [-1, 1] (+1 increasing angle, -1 decreasing; "
                   "default 0, the centre model; needs a model fitted with --hysteresis)")
    _add_allocator_arguments(a)
    a.set_defaults(func=_cmd_allocate)

    fz = sub.add_parser("feasibility", help="attainable torque–stiffness sets of a model",
                        description="Print the attainable (τ, K) set at one angle, or the "
                        "envelopes over the working range without --theta-deg.")
    fz.add_argument("model", help="model JSON file")
    fz.add_argument("--theta-deg", type=float, help="joint angle in deg")
    fz.add_argument("--p-max", type=float, default=6.0, help="supply pressure, bar (6)")
    fz.add_argument("--p-min", type=float, default=0.4, help="pressure floor, bar (0.4)")
    _add_force(fz)
    fz.add_argument("--plot", metavar="PNG", type=_figure_path, help="also write a figure")
    fz.set_defaults(func=_cmd_feasibility)

    x = sub.add_parser("export-c", help="export the model and exact allocator as C99",
                       description="Write <prefix>.h and <prefix>.c: the model and the exact "
                       "allocator with bounds, weights and priority baked in; C99, <math.h> "
                       "only, no allocation.")
    x.add_argument("model", help="model JSON file")
    _add_force(x)
    x.add_argument("--out", required=True, metavar="DIR", type=_output_dir,
                   help="output folder")
    x.add_argument("--prefix", default="recopt", help="C prefix (default: recopt)")
    x.add_argument("--precision", choices=("double", "single"), default="double",
                   help="C type: double (default; bit for bit Python) or single (float "
                   "throughout, for single-precision FPUs such as the Cortex-M4F)")
    x.add_argument("--rate-limit", type=float, default=None, metavar="BAR_PER_CALL",
                   help="largest pressure step per call of <prefix>_allocate_rate, bar "
                   "(default: none)")
    x.add_argument("--on-invalid", choices=("floor", "hold"), default="floor",
                   help="invalid input: both chambers at --p-min (floor, default) or the "
                   "previous allocation (hold)")
    _add_allocator_arguments(x)
    x.set_defaults(func=_cmd_export_c)

    e = sub.add_parser("experiment", help="run a simulated experiment of the seed (or 'list')",
                       description="Simulate one of the seed's experiments in closed loop, "
                       "comparing the exact QP, clipped inversion and delta-pressure, and the "
                       "passive-once and paper models; writes traces.csv, a PNG and "
                       "metrics.json.")
    from .sim._experiments import EXPERIMENTS

    e.add_argument("name", help="experiment name, or 'list' (with descriptions): "
                   + ", ".join(EXPERIMENTS))
    _add_force(e)
    _add_quiet(e)
    e.add_argument("--out", metavar="DIR", type=_output_dir, help="output folder (default: "
                   "recopt-experiments/NAME)")
    e.add_argument("--seed", type=_nonnegative_int, default=0,
                   help="noise seed, >= 0 (default: 0)")
    e.add_argument("--time-scale", type=float, default=1.0,
                   help="fraction of the experiment's duration to simulate (default: 1)")
    e.set_defaults(func=_cmd_experiment)

    b = sub.add_parser("bench", help="benchmark every allocation method side by side",
                       description="Run every allocation method on the same demands in one "
                       "process: time per call, batch throughput, accuracy vs exact.")
    b.add_argument("--quick", action="store_true", help="small sizes (seconds, for smoke tests)")
    _add_force(b)
    b.add_argument("--out", metavar="DIR", type=_output_dir,
                   help="write allocation.md/.json/.png into DIR")
    b.add_argument("--methods", nargs="+", metavar="METHOD", help="subset of methods")
    b.add_argument("--plant", choices=("srec", "pam"), default="srec",
                   help="srec: every method on the sREC model (default); pam: the muscle "
                   "pair's spline model with 'nonlinear' beside 'exact' on its linear model "
                   "and IPOPT, optimality against a dense grid, accuracy judged by the plant")
    b.add_argument("--startup", action="store_true",
                   help="instead: fresh processes to their first allocation, with and "
                   "without numba's on-disk cache, and 'recopt allocate' wall clock")
    b.set_defaults(func=_cmd_bench)
    return parser


def _progress(args: argparse.Namespace) -> Any:
    """A step printer for long commands: one line on stderr per step (``recopt COMMAND:
    ...``), nothing with ``-q``."""
    if getattr(args, "quiet", False):
        return None
    command = f"recopt {args.command}"

    def say(line: str) -> None:
        print(f"{command}: {line} …", file=sys.stderr, flush=True)

    return say


def _add_quiet(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress lines on stderr")


def _one_line(text: str) -> str:
    return " | ".join(line.strip() for line in str(text).splitlines() if line.strip())


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``recopt`` command; returns the exit status (see the module)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    command = f"recopt {args.command}"

    def show(message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> None:
        print(f"{command}: warning: {_one_line(str(message))}", file=sys.stderr)

    if not getattr(args, "force", True):
        taken = _outputs(args)
        if taken:
            what = (f"{taken[0]} exists" if taken[0].is_file()
                    else f"{taken[0]}/ already holds files")
            print(f"{command}: error: {what}; pass --force to overwrite", file=sys.stderr)
            return 2
    try:
        with warnings.catch_warnings():
            warnings.showwarning = show  # one line per warning, no source excerpt
            return int(args.func(args))
    except RecoptError as e:
        print(f"{command}: error: {_one_line(str(e))}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader closed the pipe: stop quietly
        _silence_stdout()
        return 0
    except OSError as e:  # unreadable input, unwritable output, a full disk
        what = f"{e.strerror or e}: {e.filename}" if e.filename else str(e)
        print(f"{command}: error: {_one_line(what)}", file=sys.stderr)
        return 2


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's last flush at exit does not
    raise a second BrokenPipeError (the recipe of Python's signal documentation)."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout without a file descriptor (captured in tests)
        pass


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
