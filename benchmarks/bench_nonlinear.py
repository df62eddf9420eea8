"""Models nonlinear in pressure on the virtual muscle pair: accuracy against the plant,
optimality against a dense grid, and cost beside the linear ``exact`` and IPOPT (the same
as ``recopt bench --plant pam``).

    python benchmarks/bench_nonlinear.py           # 10,000 demands, ~2 min, then the
                                                   # corpus (10,000 per member and setting,
                                                   # ≈ 20 min on a loaded 2-core machine)
    python benchmarks/bench_nonlinear.py --quick   # 1,000, seconds

All in one process on the same demands (the benchmark set: half reachable, a fifth of
those on the box boundary, half far out of reach). Per-call times are medians of
repeated passes, as ratios to ``exact``; IPOPT runs on the first 200 demands only (≈ 30
ms a call). Writes ``benchmarks/results/nonlinear.md``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from recopt._atomic import write_text
from recopt.bench import run_corpus_benchmark, run_nonlinear_benchmark

RESULTS = Path(__file__).resolve().parent / "results"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1,000 demands")
    parser.add_argument("--out", type=Path, default=RESULTS, help="results folder")
    args = parser.parse_args(argv)
    corpus = run_corpus_benchmark(20 if args.quick else 10_000, 2 if args.quick else 20,
                                  progress=not args.quick, c_code=not args.quick)
    report = run_nonlinear_benchmark(1000 if args.quick else 10_000, quick=args.quick,
                                     corpus=corpus)
    args.out.mkdir(parents=True, exist_ok=True)
    write_text(args.out / "nonlinear.md", report, encoding="utf-8")
    print(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
