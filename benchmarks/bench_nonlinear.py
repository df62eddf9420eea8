"""Models nonlinear in pressure on the virtual muscle pair: accuracy against the plant,
optimality against a dense grid, and cost beside the linear ``exact`` and IPOPT.

    python benchmarks/bench_nonlinear.py           # 10,000 demands, ~2 min
    python benchmarks/bench_nonlinear.py --quick   # 1,000, seconds

All in one process on the same demands (the benchmark set: half reachable, a fifth of
those on the box boundary, half far out of reach). Per-call times are medians of
repeated passes, as ratios to ``exact``; IPOPT runs on the first 200 demands only (≈ 30
ms a call). Writes ``benchmarks/results/nonlinear.md``.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import numpy as np

import recopt
from recopt import Status
from recopt.allocation.reference import dense_grid_optimum
from recopt.bench import _machine, c_driver_ns_per_call, demand_set, plant_tracking
from recopt.codegen import find_c_compiler

RESULTS = Path(__file__).resolve().parent / "results"


def _per_call(alloc: recopt.Allocator, th: np.ndarray, tq: np.ndarray, kk: np.ndarray,
              repeats: int = 5) -> float:
    """Median over passes of the mean time of one Python ``allocate`` call, s."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for i in range(th.size):
            alloc.allocate(th[i], tq[i], kk[i])
        times.append((time.perf_counter() - t0) / th.size)
    return float(np.median(times))


def _per_demand_batch(alloc: recopt.Allocator, th: np.ndarray, tq: np.ndarray,
                      kk: np.ndarray, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        alloc.allocate_batch(th, tq, kk)
        times.append((time.perf_counter() - t0) / th.size)
    return float(np.median(times))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1,000 demands")
    parser.add_argument("--out", type=Path, default=RESULTS, help="results folder")
    args = parser.parse_args(argv)
    n = 1000 if args.quick else 10_000
    plant = recopt.virtual_muscle_pair()
    tm = recopt.VirtualRig(plant, recopt.pam_rig_protocol(), seed=0).measure().torque_map
    linear = recopt.fit(tm)
    spline = recopt.fit(tm, pressure_model="spline")
    exact, nonlinear = recopt.Allocator(linear), recopt.Allocator(spline)
    ipopt = recopt.Allocator(spline, method="ipopt")
    th, tq, kk, _ = demand_set(spline, n, seed=1)

    # optimality: against the dense grid + L-BFGS-B, and against IPOPT
    t0 = time.perf_counter()
    res = nonlinear.allocate_batch(th, tq, kk)
    _, _, f_ref = dense_grid_optimum(nonlinear, th, tq, kk)
    wt, wk = nonlinear.settings.weights
    f = wt * res.torque_error ** 2 + wk * res.stiffness_error ** 2
    gap = (f - f_ref) / (f_ref + 1e-12)
    worse = int(np.sum(f > f_ref * (1 + 1e-9) + 1e-12))
    m = min(200, n)
    ri = ipopt.allocate_batch(th[:m], tq[:m], kk[:m])
    fi = wt * ri.torque_error ** 2 + wk * ri.stiffness_error ** 2
    ok = ri.status != Status.FAILED
    worse_ipopt = int(np.sum(f[:m][ok] > fi[ok] * (1 + 1e-9) + 1e-12))
    better_ipopt = int(np.sum(fi[ok] > f[:m][ok] * (1 + 1e-6) + 1e-9))
    statuses = {s.name: int(np.sum(res.status == s)) for s in Status
                if np.any(res.status == s)}
    print(f"optimality checked in {time.perf_counter() - t0:.0f} s", file=sys.stderr)

    # cost, side by side on the same demands
    k = min(2000, n)
    cost = {"exact (linear model)": _per_call(exact, th[:k], tq[:k], kk[:k]),
            "nonlinear (spline model)": _per_call(nonlinear, th[:k], tq[:k], kk[:k]),
            "ipopt (spline model)": _per_call(ipopt, th[:50], tq[:50], kk[:50], repeats=1)}
    batch = {"exact (linear model)": _per_demand_batch(exact, th, tq, kk),
             "nonlinear (spline model)": _per_demand_batch(nonlinear, th, tq, kk)}
    c_ns: dict[str, float] = {}
    if find_c_compiler() is not None:  # the exported C of each, in a C driver (-O2)
        demands = (th[:4000], tq[:4000], kk[:4000], None)
        c_ns = {"exact (linear model)": c_driver_ns_per_call(linear, demands, reps=100),
                "nonlinear (spline model)": c_driver_ns_per_call(spline, demands, reps=10)}

    # accuracy, judged by the plant
    track = {name: plant_tracking(plant, mdl, n=n, seed=2)
             for name, mdl in (("linear", linear), ("spline", spline))}

    mach = _machine()
    base = cost["exact (linear model)"]
    lines = [
        "# Models nonlinear in pressure: the virtual muscle pair",
        "",
        f"`python benchmarks/bench_nonlinear.py{' --quick' if args.quick else ''}`, "
        f"{n:,} benchmark demands. Machine: {mach['cpu']}, {mach['cores']} cores, Python "
        f"{platform.python_version()}, numpy {mach['numpy']}, numba {mach['numba']}; "
        f"{mach['date']}.",
        "",
        "## Accuracy, judged by the plant",
        "",
        "Demands from the plant's own attainable set (random in-box pressures → the plant's "
        "τ and K); each model's default allocator; the plant's torque and stiffness at the "
        "allocated pressures minus the demand.",
        "",
        "| model | torque RMS N·m | p95 | max | stiffness RMS N·m/rad | % of range |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name, t in track.items():
        lines.append(f"| {name} | {t['torque_rms']:.3f} | {t['torque_p95']:.3f} | "
                     f"{t['torque_max']:.3f} | {t['stiffness_rms']:.3f} | "
                     f"{t['stiffness_rms_pct']:.2f} |")
    lines += [
        "",
        "## Optimality of `nonlinear`",
        "",
        f"- Against a dense 201 × 201 grid polished by L-BFGS-B: worse than 1e-9 relative "
        f"+ 1e-12 absolute on **{worse}** of {n:,} demands (largest relative gap "
        f"{gap.max():.2g}; the reference is itself worse on {int(np.sum(gap < -1e-9))}).",
        f"- Against IPOPT (first {m} demands; IPOPT failed on {int(np.sum(~ok))}): worse on "
        f"{worse_ipopt}, better by more than 1e-6 relative on {better_ipopt}.",
        f"- Statuses: {statuses}.",
        "",
        "## Cost",
        "",
        "| method | µs per Python call | × exact | µs per demand in a batch | ns per C call |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, t in cost.items():
        b = batch.get(name)
        c = c_ns.get(name)
        lines.append(f"| {name} | {t * 1e6:.2f} | {t / base:.1f} | "
                     f"{'' if b is None else f'{b * 1e6:.2f}'} | "
                     f"{'' if c is None else f'{c:.0f}'} |")
    lines.append("")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "nonlinear.md").write_text("\n".join(lines), encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
