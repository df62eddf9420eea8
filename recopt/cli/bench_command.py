"""``recopt bench``: every allocation method side by side, or the start-up benchmark."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from .arg_types import output_dir, positive_int
from .options import add_force
from .outputs import OutputPlan

if TYPE_CHECKING:
    from .parser import Commands

__all__ = ["ALLOCATION_TITLE", "add_parser"]

#: Demands per corpus member and setting of ``--plant pam`` (and with ``--quick``).
CORPUS_DEMANDS = 10_000
CORPUS_DEMANDS_QUICK = 20
#: IPOPT's demands per weighted setting and member (≈ 10 ms a call), and with ``--quick``.
CORPUS_IPOPT, CORPUS_IPOPT_QUICK = 20, 2

#: The first line of the allocation benchmark's allocation.md.
ALLOCATION_TITLE = "# Allocation benchmark: every method on the same demands"


def add_parser(commands: Commands) -> None:
    """Add ``bench`` to the ``recopt`` parser's ``commands``."""
    b = commands.add_parser("bench", help="benchmark every allocation method side by side",
                            description="Run every allocation method on the same demands in "
                            "one process: time per call, batch throughput, accuracy vs exact.")
    b.add_argument("--quick", action="store_true", help="small sizes (seconds, for smoke tests)")
    add_force(b)
    b.add_argument("--out", metavar="DIR", type=output_dir,
                   help="write allocation.md/.json/.png into DIR")
    b.add_argument("--methods", nargs="+", metavar="METHOD", help="subset of methods")
    b.add_argument("--plant", choices=("srec", "pam"), default="srec",
                   help="srec: every method on the sREC model (default); pam: the muscle "
                   "pair's spline model with 'nonlinear' beside 'exact' on its linear model "
                   "and IPOPT, optimality against a dense grid, accuracy judged by the plant; "
                   "then every member of the actuator corpus")
    b.add_argument("--corpus-demands", metavar="N", type=positive_int,
                   help="with --plant pam: demands per corpus member and setting (default "
                   f"{CORPUS_DEMANDS:,}; {CORPUS_DEMANDS_QUICK} with --quick)")
    b.add_argument("--startup", action="store_true",
                   help="instead: fresh processes to their first allocation, with and "
                   "without numba's on-disk cache, and 'recopt allocate' wall clock")
    b.set_defaults(func=run, plan=plan)


def _files(args: argparse.Namespace) -> tuple[str, ...]:
    """The files ``recopt bench`` writes into ``--out``, by what it runs."""
    if args.startup:
        return ("startup.md",)
    if args.plant == "pam":
        return ("nonlinear.md", "nonlinear_corpus.png")
    return ("allocation.md", "allocation.json", "allocation.png")


def plan(args: argparse.Namespace) -> OutputPlan:
    """What ``bench`` writes (nothing without ``--out``)."""
    if not args.out:
        return OutputPlan()
    return OutputPlan(folders=[Path(args.out)],
                      files=[Path(args.out) / n for n in _files(args)])


def run(args: argparse.Namespace) -> int:
    """Run ``bench``: print its Markdown report, write it into ``--out``."""
    if args.startup or args.plant == "pam":
        return _run_report(args)
    import json

    from .. import plotting
    from .._atomic import save_figure, write_text
    from ..bench import ALL_METHODS, run_benchmark
    from ..model import fit
    from ..plant import VirtualRig, virtual_srec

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
        print(f"\nwrote {', '.join(_files(args))} to {out}/")
    return 0


def _run_report(args: argparse.Namespace) -> int:
    """``--startup`` or ``--plant pam``: one Markdown report (and the corpus' figure)."""
    from .._atomic import save_figure, write_text
    from ..bench import run_corpus_benchmark, run_nonlinear_benchmark, run_startup_benchmark

    names = _files(args)
    figure = None
    if args.startup:
        report = run_startup_benchmark(2 if args.quick else 5)
    else:
        n = args.corpus_demands or (CORPUS_DEMANDS_QUICK if args.quick else CORPUS_DEMANDS)
        corpus = run_corpus_benchmark(n, CORPUS_IPOPT_QUICK if args.quick else CORPUS_IPOPT,
                                      progress=not args.quick, c_code=not args.quick)
        report = run_nonlinear_benchmark(500 if args.quick else 10_000, quick=args.quick,
                                         corpus=corpus)
        if args.out:
            from .. import plotting

            figure = plotting.plot_corpus_cost(corpus)
    print(report)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        write_text(out / names[0], report, encoding="utf-8")
        if figure is not None:
            save_figure(figure, out / names[1], dpi=110)
        print(f"\nwrote {', '.join(names)} to {out}/")
    return 0
