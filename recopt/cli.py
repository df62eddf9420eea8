"""Command line: ``recopt demo | fit | allocate | feasibility | export-c | experiment |
bench``.

Every sub-command has ``--help``; options are never abbreviated. Exit status: 0 on
success (``allocate`` also when the allocation is not FEASIBLE: its status is in the JSON;
with ``--strict`` such an allocation exits 3); 2 for wrong arguments, unreadable or
invalid input files and unwritable outputs, each reported in one line on stderr
(``recopt COMMAND: error: ...``); 1 for an internal error (a bug in recopt), also one line,
never a traceback. Output paths are checked before any work starts (writable, not a
folder where a file is written, not one of the inputs); existing output files are refused
unless ``--force``. Warnings (e.g. a poor fit) are one line each on stderr (``recopt
COMMAND: warning: ...``). A reader that closes the pipe early (``recopt experiment list |
head -1``) ends the command quietly with status 0.
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import sys
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

from .errors import RecoptError

__all__ = ["main"]

#: The first line of the allocation benchmark's allocation.md.
ALLOCATION_TITLE = "# Allocation benchmark: every method on the same demands"

_EXIT_CODES = ("exit status: 0 success; 2 wrong arguments, invalid input files or "
               "unwritable outputs (one line on stderr); 3 'allocate --strict' with an "
               "allocation that is not FEASIBLE; 1 an internal error (a bug: one line, "
               "please report it)")
#: ``allocate --strict``: the allocation was computed but is not FEASIBLE.
EXIT_NOT_FEASIBLE = 3
#: An exception the command does not expect: a bug, reported in one line.
EXIT_INTERNAL = 1
#: The most envelope levels ``feasibility`` tabulates (the table stays within 100 columns).
MAX_LEVELS = 5
#: The files ``fit --report`` may write (hysteresis.png only for a map with sweeps).
REPORT_FILES = ("torque_map.png", "fit.png", "residuals.png", "stiffness.png",
                "hysteresis.png")


def _nonnegative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {value}")
    return value


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _time_scale(text: str) -> float:
    value = _finite_float(text)
    if not 0 < value <= 1:
        raise argparse.ArgumentTypeError(f"expected a fraction in (0, 1], got {text!r}")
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


def _checked_path(check: Callable[[str], None]) -> Callable[[str], None]:
    """``check`` with a path the system cannot look at (too long, a loop of links) refused
    as a wrong argument, not left to escape as an OSError from argparse."""

    @functools.wraps(check)
    def checked(text: str) -> None:
        try:
            check(text)
        except OSError as e:
            raise argparse.ArgumentTypeError(
                f"cannot use the path {_shown_path(text)}: {e.strerror or e}") from None

    return checked


def _shown_path(text: str) -> str:
    return repr(text) if len(text) <= 80 else repr(text[:77] + "...")


@_checked_path
def _check_output_file(text: str) -> None:
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder, expected a file name")
    parent = path.parent
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"cannot write {text!r}: {str(parent)!r} is not an "
                                         "existing folder")


@_checked_path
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
    from .errors import ConfigurationError
    from .model import load

    if args.method == "lookup" and args.torque_map is None:
        raise ConfigurationError("--method lookup inverts the rig's measured maps: pass "
                                 "their CSV with --torque-map FILE")
    if args.torque_map is not None and args.method != "lookup":
        raise ConfigurationError("--torque-map is read by --method lookup only; drop it or "
                                 "add --method lookup")
    model = load(args.model)  # either family
    options = None
    if args.method == "lookup":
        from .data import TorqueMap

        options = {"torque_map": TorqueMap.from_csv(args.torque_map)}
    theta = _angle_in_range(args, model, "allocated at")
    alloc = None
    from .allocation import family_of

    if args.method is None and family_of(model).linear_in_pressure:
        # a one-shot process: the exact QP's C port (compiled once into a cached library)
        # starts in a third of the time numba needs and gives the same answers
        from .codegen import find_c_compiler

        if find_c_compiler() is not None:
            try:
                alloc = Allocator(model, method="compiled", **_allocator_kwargs(args))
            except RecoptError:  # a compiler that cannot build it: the numba path
                alloc = None
    if alloc is None:
        alloc = Allocator(model, method=args.method, options=options,
                          **_allocator_kwargs(args))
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


def _angle_in_range(args: argparse.Namespace, model: Any, clamped: str) -> float:
    """``--theta-deg`` in rad, checked against the model's valid range by
    ``--extrapolation``: raise refuses an angle outside, clamp warns that the command works
    at the range's nearest end (``clamped`` says what it does there) and returns the
    angle as given (the allocator clamps it itself, with status OUT_OF_RANGE)."""
    from .allocation.kernels.pipeline import RANGE_SLACK
    from .errors import ConfigurationError

    theta = math.radians(args.theta_deg)
    lo, hi = (float(v) for v in model.theta_range)
    if not math.isfinite(theta) or lo - RANGE_SLACK <= theta <= hi + RANGE_SLACK:
        return theta  # a non-finite angle is the allocator's INVALID
    end = math.degrees(lo if theta < lo else hi)
    where = (f"θ = {args.theta_deg:g}° is outside the model's valid range "
             f"{math.degrees(lo):g}–{math.degrees(hi):g}°")
    if args.extrapolation == "raise":
        raise ConfigurationError(f"{where}; pass --extrapolation clamp to work at its "
                                 f"nearest end ({end:g}°)")
    warnings.warn(f"{where}: {clamped} {end:g}° (--extrapolation raise makes this an error)",
                  stacklevel=2)
    return theta


def _levels(values: Sequence[float] | None, option: str) -> Any:
    from .errors import ConfigurationError

    if values is not None and len(values) > MAX_LEVELS:
        raise ConfigurationError(f"{option} takes at most {MAX_LEVELS} values, got "
                                 f"{len(values)}")
    return values


def _range_cell(lo: float, hi: float, decimals: int) -> str:
    return "—" if not math.isfinite(lo) else f"{lo:.{decimals}f} … {hi:.{decimals}f}"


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
    k_levels = _levels(args.stiffness_levels, "--stiffness-levels")
    t_levels = _levels(args.torque_levels, "--torque-levels")
    if args.theta_deg is not None:
        if k_levels is not None or t_levels is not None:
            print("recopt feasibility: error: --stiffness-levels and --torque-levels set the "
                  "envelopes over the range; with --theta-deg the whole set at that angle is "
                  "shown: drop one or the other", file=sys.stderr)
            return 2
        theta = _angle_in_range(args, model, "the set shown is the one at")
        lo, hi = model.theta_range
        theta = min(max(theta, lo), hi)
        reg = feasible_region(model, theta, args.p_min, args.p_max)
        print(f"recopt feasibility: attainable set at θ = {math.degrees(theta):g}° for "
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
    from .feasibility import envelope_levels

    auto_k, auto_t = envelope_levels(model, p_min=args.p_min, p_max=args.p_max)
    k_levels = auto_k if k_levels is None else np.asarray(k_levels, float)
    t_levels = auto_t if t_levels is None else np.asarray(t_levels, float)
    env = envelopes(model, theta=np.linspace(*model.theta_range, 10), p_min=args.p_min,
                    p_max=args.p_max, stiffness_levels=k_levels, torque_levels=t_levels)
    print(f"recopt feasibility: envelopes over {math.degrees(model.theta_range[0]):g}–"
          f"{math.degrees(model.theta_range[1]):g}° for {args.p_min:g}–{args.p_max:g} bar")
    import textwrap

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
    print(_table(rows, header))
    if args.plot:
        from . import plotting
        from ._atomic import save_figure

        save_figure(plotting.plot_envelopes(model, p_min=args.p_min, p_max=args.p_max,
                                            stiffness_levels=k_levels, torque_levels=t_levels),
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


@dataclass
class _Plan:
    """What a command would read and write, known from its arguments alone."""

    #: Every file it writes.
    files: list[Path] = field(default_factory=list)
    #: Folders it writes into (created if missing).
    folders: list[Path] = field(default_factory=list)
    #: Folders of many outputs: refused without --force if they hold anything.
    whole: list[Path] = field(default_factory=list)
    #: Files it reads.
    inputs: list[Path] = field(default_factory=list)


def _demo_out(args: argparse.Namespace) -> Path:
    return Path(args.out if args.plant != "pam" or args.out != "recopt-demo"
                else "recopt-demo-pam")


def _plan(args: argparse.Namespace) -> _Plan:
    c = args.command
    plan = _Plan()
    if c == "fit":
        plan.inputs.append(Path(args.csv))
        plan.files.append(Path(args.output))
        if args.report:
            rep = Path(args.report)
            plan.whole.append(rep)
            plan.folders.append(rep)
            plan.files += [rep / n for n in REPORT_FILES]
    elif c == "allocate":
        plan.inputs.append(Path(args.model))
        if args.torque_map is not None:
            plan.inputs.append(Path(args.torque_map))
    elif c == "feasibility":
        plan.inputs.append(Path(args.model))
        if args.plot:
            plan.files.append(Path(args.plot))
    elif c == "export-c":
        plan.inputs.append(Path(args.model))
        plan.folders.append(Path(args.out))
        plan.files += [Path(args.out) / f"{args.prefix}.{ext}" for ext in ("h", "c")]
    elif c == "demo":
        out = _demo_out(args)
        plan.folders.append(out)
        if not args.no_figures:
            plan.whole.append(out)
        models = (("model_linear.json", "model_spline.json") if args.plant == "pam"
                  else ("model.json",))
        plan.files += [out / n for n in ("torque_map.csv", *models)]
    elif c == "experiment" and args.name != "list":
        out = Path(args.out) if args.out else Path("recopt-experiments") / args.name
        plan.folders.append(out)
        plan.files += [out / n for n in ("traces.csv", "metrics.json", f"{args.name}.png")]
    elif c == "bench" and args.out:
        plan.folders.append(Path(args.out))
        plan.files += [Path(args.out) / n for n in _bench_files(args)]
    return plan


def _same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` name one file: the same inode (hard and symbolic links
    included) or, if one does not exist yet, the same resolved path."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def _unwritable(folder: Path) -> str | None:
    """Why files cannot be written into ``folder`` (created if missing), or None.

    Permissions alone do not tell (root passes every permission check, and /proc or a
    read-only mount refuse anyway): a file, or for a missing folder a folder, is created
    there and removed again."""
    import tempfile

    existing = next(p for p in (folder, *folder.parents) if p.exists() or p == p.parent)
    if not existing.is_dir():
        return f"cannot write into '{folder}': '{existing}' exists and is not a folder"
    try:
        if existing == folder:
            fd, probe = tempfile.mkstemp(prefix=".recopt-probe-", dir=folder)
            os.close(fd)
            os.unlink(probe)
        else:
            os.rmdir(tempfile.mkdtemp(prefix=".recopt-probe-", dir=existing))
    except OSError as e:
        what = (f"a file cannot be created there ({e.strerror or e})" if existing == folder
                else f"no folder can be created in '{existing}' ({e.strerror or e})")
        return f"cannot write into '{folder}': {what}"
    return None


def _check_outputs(args: argparse.Namespace) -> str | None:
    """Why the command cannot write its outputs, or None; run before any work."""
    if args.command == "export-c":  # the prefix names the output files
        from .codegen._export import check_prefix

        try:
            check_prefix(args.prefix)
        except RecoptError as e:
            return str(e)
    plan = _plan(args)
    force = getattr(args, "force", False)
    named: dict[str, Path] = {}
    for f in plan.files:
        for i in plan.inputs:
            if _same_file(f, i):
                return (f"the output {f} is the input {i}: refusing to overwrite it (with "
                        "--force too); write it under another name")
        key = os.path.realpath(f)
        if key in named:
            return f"the outputs {named[key]} and {f} are the same file"
        named[key] = f
    folders = list(plan.folders)
    for f in plan.files:
        if f.is_dir():
            return f"'{f}' is a folder, expected a file name"
        if f.exists() and not f.is_file():  # a device such as /dev/null: written in place
            if not os.access(f, os.W_OK):
                return f"cannot write '{f}': permission denied"
            continue
        if f.is_file() and not force:
            return f"{f} exists; pass --force to overwrite"
        if f.parent not in folders:
            folders.append(f.parent)
    for d in plan.whole:
        if d.is_dir() and any(d.iterdir()) and not force:
            return f"{d}/ already holds files; pass --force to overwrite"
    for d in folders:
        reason = _unwritable(d)
        if reason is not None:
            return reason
    return None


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
    a.add_argument("--torque-map", metavar="CSV", default=None,
                   help="the rig's torque-map CSV, which --method lookup inverts (required "
                   "by it, used by no other method)")
    _add_extrapolation(a, "allocate at the nearest end of the range, status out_of_range")
    _add_allocator_arguments(a)
    a.set_defaults(func=_cmd_allocate)

    fz = sub.add_parser("feasibility", help="attainable torque–stiffness sets of a model",
                        description="Print the attainable (τ, K) set at one angle, or the "
                        "envelopes over the working range without --theta-deg.")
    fz.add_argument("model", help="model JSON file")
    fz.add_argument("--theta-deg", type=_finite_float, help="joint angle in deg")
    fz.add_argument("--p-max", type=_finite_float, default=6.0,
                    help="supply pressure, bar (6)")
    fz.add_argument("--p-min", type=_finite_float, default=0.4,
                    help="pressure floor, bar (0.4)")
    _add_extrapolation(fz, "show the set at the nearest end of the range")
    fz.add_argument("--stiffness-levels", type=_finite_float, nargs="+", metavar="K",
                    help="stiffnesses in N·m/rad at which the envelopes give the torque "
                    f"range, at most {MAX_LEVELS} (default: spread over what this model "
                    "attains)")
    fz.add_argument("--torque-levels", type=_finite_float, nargs="+", metavar="T",
                    help="torques in N·m at which the envelope figure gives the stiffness "
                    f"range, at most {MAX_LEVELS} (default: spread over what this model "
                    "attains)")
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
                   help="largest pressure step per call of <prefix>_allocate_rate, in bar "
                   "PER CALL, not bar/s (a rate of R bar/s at a control period of T s is "
                   "R*T); a step as wide as the whole pressure box never binds and warns "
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
    e.add_argument("--time-scale", type=_time_scale, default=1.0,
                   help="fraction of the experiment's duration to simulate, in (0, 1] "
                   "(default: 1)")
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


def _add_extrapolation(parser: argparse.ArgumentParser, clamp: str) -> None:
    parser.add_argument("--extrapolation", choices=("clamp", "raise"), default="clamp",
                        help="an angle outside the model's valid range: clamp (default; "
                        f"{clamp}, with a warning) or raise (an error, exit status 2)")


def _add_quiet(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress lines on stderr")


def _one_line(text: str) -> str:
    return " | ".join(line.strip() for line in str(text).splitlines() if line.strip())


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``recopt`` command; returns the exit status (see the module)."""
    parser = build_parser()
    _misspelt_first(parser, list(sys.argv[1:] if argv is None else argv))
    args, extra = parser.parse_known_args(argv)
    if extra:
        _unrecognized(parser, args.command, extra)
    _one_value_each(parser, args)
    command = f"recopt {args.command}"

    def show(message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> None:
        print(f"{command}: warning: {_one_line(str(message))}", file=sys.stderr)

    try:
        reason = _check_outputs(args)
    except OSError as e:  # a path the system cannot even look at: too long, a loop
        reason = f"cannot use the path {e.filename}: {e.strerror or e}"
    if reason is not None:
        print(f"{command}: error: {_one_line(reason)}", file=sys.stderr)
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
    except KeyboardInterrupt:
        print(f"{command}: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print(f"{command}: error: out of memory", file=sys.stderr)
        return 2
    except OverflowError as e:  # e.g. a pressure of 1e300 bar squared
        print(f"{command}: error: a number is too large to compute with ({_one_line(str(e))})",
              file=sys.stderr)
        return 2
    except Exception as e:  # a bug: one line all the same, never a traceback
        print(f"{command}: internal error: {type(e).__name__}: {_one_line(str(e))} (a bug "
              "in recopt; please report it with the command line)", file=sys.stderr)
        return EXIT_INTERNAL


def _subparser(parser: argparse.ArgumentParser, command: str) -> argparse.ArgumentParser:
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[command]


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _misspelt_first(parser: argparse.ArgumentParser, argv: list[str]) -> None:
    """A mistyped command or option, named with the nearest right one before argparse
    parses: argparse would otherwise list the choices without a suggestion, or report a
    required option as missing when it was only misspelt (``--thetadeg 30``)."""
    import difflib

    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    command = next((a for a in argv if not a.startswith("-")), None)
    if command is None:
        return
    if command not in sub.choices:
        close = difflib.get_close_matches(command, list(sub.choices), n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]}?" if close else ""
        choices = ", ".join(map(repr, sub.choices))
        parser.error(f"argument COMMAND: invalid choice: {command!r} (choose from {choices})"
                     f"{hint}")
    tokens = argv[argv.index(command) + 1:]
    rest = tokens[:tokens.index("--")] if "--" in tokens else tokens
    options = {o for action in sub.choices[command]._actions for o in action.option_strings}
    unknown: list[str] = []
    for i, a in enumerate(rest):
        if a.startswith("--") and a.split("=", 1)[0] not in options:
            unknown.append(a)
            value = rest[i + 1] if "=" not in a and i + 1 < len(rest) else None
            if value is not None and (not value.startswith("-") or _is_number(value)):
                unknown.append(value)  # its value too, as argparse lists it
    if unknown:
        _unrecognized(parser, command, unknown)


def _one_value_each(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse ``--option=--``, which argparse (3.11) reads as the end of the options and so
    as an empty list of values, past the option's type check."""
    subparser = _subparser(parser, args.command)
    for action in subparser._actions:
        if (action.option_strings and action.nargs is None
                and isinstance(getattr(args, action.dest, None), list)):
            subparser.error(f"argument {'/'.join(action.option_strings)}: expected one value")


def _unrecognized(parser: argparse.ArgumentParser, command: str,
                  extra: Sequence[str]) -> NoReturn:
    """The sub-command's own error for arguments it does not know, with the nearest of its
    options for each misspelt one (the main parser would only say ``recopt: error``)."""
    import difflib

    subparser = _subparser(parser, command)
    options = [o for action in subparser._actions for o in action.option_strings]
    hints = []
    for token in extra:
        name = token.split("=", 1)[0]
        if name.startswith("-") and name not in options:
            close = difflib.get_close_matches(name, options, n=1, cutoff=0.6)
            if close:
                hints.append(f"{close[0]} for {name}")
    message = f"unrecognized arguments: {' '.join(extra)}"
    if len(hints) == 1:
        message += f"; did you mean {hints[0].split(' for ')[0]}?"
    elif hints:
        message += f"; did you mean {', '.join(hints)}?"
    subparser.error(message)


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
