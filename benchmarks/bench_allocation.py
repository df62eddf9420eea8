"""Allocation benchmark: every method on the same demands, side by side in one process.

    python benchmarks/bench_allocation.py            # full sizes, writes benchmarks/results/
    python benchmarks/bench_allocation.py --quick    # seconds; the test suite runs this

Same as ``recopt bench --out benchmarks/results``. Targets on a 2-core machine: ``exact``
≤ 5 µs per call, ≥ 10× faster than ``osqp`` and ≥ 200× faster than ``cvxpy``;
``allocate_batch`` ≥ 10 million allocations per second on one core. The script prints the
table and checks the targets (it reports, it does not fail: speed is measured, not tested).
"""

from __future__ import annotations

import sys
from pathlib import Path

from recopt.cli import main

TARGETS = {"exact_us": 5.0, "vs_osqp": 10.0, "vs_cvxpy": 200.0, "batch_per_s": 10e6}


def check_targets(results_json: Path) -> list[str]:
    """One line per target: measured value and whether it is met."""
    import json

    data = json.loads(results_json.read_text(encoding="utf-8"))
    by = {r["method"]: r for r in data["results"]}
    ratio = data["ratios"]
    ex = by["exact"]
    lines = [f"exact median {ex['median_us']:.2f} µs/call (target ≤ {TARGETS['exact_us']:g}): "
             f"{'met' if ex['median_us'] <= TARGETS['exact_us'] else 'MISSED'}"]
    for m, key in (("osqp", "vs_osqp"), ("cvxpy", "vs_cvxpy")):
        if m in ratio:
            lines.append(f"{m} / exact = {ratio[m]:.0f}× (target ≥ {TARGETS[key]:g}×): "
                         f"{'met' if ratio[m] >= TARGETS[key] else 'MISSED'}")
    lines.append(f"exact batch {ex['batch_per_s'] / 1e6:.1f} M allocations/s on one core "
                 f"(target ≥ 10 M/s): "
                 f"{'met' if ex['batch_per_s'] >= TARGETS['batch_per_s'] else 'MISSED'}")
    return lines


if __name__ == "__main__":
    out = Path(__file__).parent / "results"
    quick = "--quick" in sys.argv[1:]
    args = ["bench", "--out", str(out if not quick else out / "quick")]
    status = main(args + (["--quick"] if quick else []))
    target = (out if not quick else out / "quick") / "allocation.json"
    for line in check_targets(target):
        print(line)
    sys.exit(status)
