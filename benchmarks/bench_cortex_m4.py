"""The C export on an emulated Cortex-M4F: instructions per call, flash, RAM, stack, and
the agreement of the float build with Python — for both precisions and every priority.

    python benchmarks/bench_cortex_m4.py           # 2,000 demands (double: 300), ~4 min
    python benchmarks/bench_cortex_m4.py --quick   # 200 (double: 50), seconds

Needs arm-none-eabi-gcc, newlib and qemu-system-arm (Debian: gcc-arm-none-eabi,
libnewlib-arm-none-eabi, qemu-system-arm). Every number is deterministic (instruction
counts from QEMU's execution trace, sizes from the object, stack from GCC's call graph
and a painted stack), except the host's ns per call, which is timed. Writes
``benchmarks/results/cortex_m4.md`` and ``cortex_m4.png``.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import numpy as np

import recopt
from recopt._atomic import save_figure, write_text
from recopt.bench import c_driver_ns_per_call, demand_set, machine_info, turning_point_model
from recopt.codegen import compare_precisions, cortex_m4_unavailable, run_cortex_m4

RESULTS = Path(__file__).resolve().parent / "results"
PRIORITIES = (None, "torque", "stiffness")
RATE = 0.05  # bar per call (50 bar/s at 1 kHz)


def _demands(model: recopt.RECModel, n: int, seed: int) -> tuple[np.ndarray, ...]:
    """The benchmark set (half reachable, a fifth of those on the boundary, half far out
    of reach) with a few bad and out-of-range inputs."""
    th, tq, kk, _ = demand_set(model, n, seed=seed)
    tq[5::97] = np.nan
    th[13::79] = model.theta_range[1] + 0.2
    return th, tq, kk


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small demand sets")
    parser.add_argument("--out", type=Path, default=RESULTS, help="results folder")
    args = parser.parse_args(argv)
    reason = cortex_m4_unavailable()
    if reason:
        print(f"bench_cortex_m4: {reason}", file=sys.stderr)
        return 2
    n_single, n_double = (200, 50) if args.quick else (2000, 300)
    plant = recopt.virtual_srec()
    model = recopt.fit(recopt.VirtualRig(plant, seed=0).measure().torque_map)
    models = {"sREC": model, "turning point": turning_point_model(model)}
    rows, counts = [], {}
    t0 = time.perf_counter()
    for precision, n in (("single", n_single), ("double", n_double)):
        for name, mdl in models.items():
            if precision == "double" and name != "sREC":
                continue  # double is the same code; one model shows its cost
            for priority in PRIORITIES:
                settings = recopt.Allocator(mdl, priority=priority, rate_limit=RATE,
                                            on_invalid="hold").settings
                th, tq, kk = _demands(mdl, n, seed=31)
                run = run_cortex_m4(mdl, settings, th, tq, kk, precision=precision)
                agree = compare_precisions(mdl, settings, th, tq, kk,
                                           single=run.stateless).summary()
                both = np.concatenate([run.instructions_stateless, run.instructions_stateful])
                counts[(precision, name, priority)] = run
                rows.append({
                    "precision": precision, "model": name, "priority": priority or "weighted",
                    "n": n, "instr_median": int(np.median(run.instructions_stateless)),
                    "instr_max": int(run.instructions_stateless.max()),
                    "instr_rate_median": int(np.median(run.instructions_stateful)),
                    "instr_rate_max": int(run.instructions_stateful.max()),
                    "instr_worst": int(both.max()),
                    "flash": run.flash["total"], "text": run.flash["text"],
                    "rodata": run.flash["rodata"], "ram": run.flash["data"] + run.flash["bss"],
                    "stack_static": run.stack_static, "stack_measured": run.stack_measured,
                    "calls": ", ".join(run.undefined) or "none",
                    "status_differs": int(agree["status_differs"]),
                    "not_borderline": int(agree["status_differs_not_borderline"]),
                    "dp_max": agree["pressure_error_max"],
                    "dp_over_bound": agree["pressure_error_over_bound_max"],
                })
                print(f"{precision:6s} {name:13s} {priority or 'weighted':9s} "
                      f"instructions median {rows[-1]['instr_median']}, worst "
                      f"{rows[-1]['instr_worst']}; flash {run.flash['total']} B; stack "
                      f"{run.stack_static}/{run.stack_measured} B "
                      f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    demands = demand_set(model, 4000, seed=0)
    host = {p: c_driver_ns_per_call(model, demands, precision=p) for p in ("double", "single")}
    args.out.mkdir(parents=True, exist_ok=True)
    _write_markdown(args.out / "cortex_m4.md", rows, host, args.quick)
    _plot(args.out / "cortex_m4.png", counts)
    return 0


def _write_markdown(path: Path, rows: list[dict], host: dict[str, float], quick: bool) -> None:
    m = machine_info()
    lines = [
        "# The C export on an emulated Cortex-M4F",
        "",
        "`python benchmarks/bench_cortex_m4.py" + (" --quick" if quick else "") + "`: "
        "arm-none-eabi-gcc 12.2 `-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 "
        "-mfloat-abi=hard -O2 -ffp-contract=off -fno-math-errno`, QEMU `mps2-an386`. "
        "Settings baked in: bounds 0.4–6 bar, default weights, rate limit "
        f"{RATE} bar per call, `hold`. Instructions per call are counted exactly from QEMU's "
        "execution trace (one instruction per block; the allocator's code and every library "
        "function it calls), without and with the state (`recopt_allocate`, "
        "`recopt_allocate_rate`). Flash = .text + .rodata + .data of the allocator with its "
        "model; RAM = .data + .bss; stack: GCC's call graph (-fstack-usage, "
        "-fcallgraph-info=su) / the painted stack's high-water mark. Agreement: the target's "
        "results against Python's double (status differences, of which not borderline; the "
        "largest pressure difference relative to the box, and relative to its stated bound).",
        "",
        "| precision | model | priority | demands | instr. median | max | with state median "
        "| max | flash B | RAM B | stack B (static/measured) | library calls | status diff "
        "(not borderline) | max Δp/box | Δp/bound |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---|---|---|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['precision']} | {r['model']} | {r['priority']} | {r['n']} | "
            f"{r['instr_median']} | {r['instr_max']} | {r['instr_rate_median']} | "
            f"{r['instr_rate_max']} | {r['flash']} | {r['ram']} | "
            f"{r['stack_static'] if r['stack_static'] is not None else 'n/a'}/"
            f"{r['stack_measured']} | {r['calls']} | {r['status_differs']} "
            f"({r['not_borderline']}) | {r['dp_max']:.2g} | {r['dp_over_bound']:.2g} |")
    single = [r for r in rows if r["precision"] == "single"]
    lines += [
        "",
        f"Single, worst over every case: {max(r['instr_worst'] for r in single)} instructions "
        f"per call, {max(r['flash'] for r in single)} B of flash, "
        f"{max(r['stack_static'] or 0 for r in single)} B of stack (budgets 1,500, 6,144, "
        "256). Double on this FPU is emulated in software (libgcc), hence its cost.",
        "",
        f"On the host ({m['cpu']}, {platform.system()}), the C driver (`-O2`, 4,000 "
        f"benchmark demands): double {host['double']:.1f} ns per call, single "
        f"{host['single']:.1f} ns per call.",
        "",
        f"Machine: {m['cpu']}, Python {platform.python_version()}; "
        f"{time.strftime('%Y-%m-%d')}.",
        "",
        "![instructions per call](cortex_m4.png)",
        "",
    ]
    write_text(path, "\n".join(lines), encoding="utf-8")


def _plot(path: Path, counts: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for ax, precision in zip(axes, ("single", "double")):
        for (prec, name, priority), run in counts.items():
            if prec != precision or name != "sREC":
                continue
            label = priority or "weighted"
            both = np.concatenate([run.instructions_stateless, run.instructions_stateful])
            ax.hist(both, bins=40, histtype="step", linewidth=1.5, label=label)
        if precision == "single":
            ax.axvline(1500, color="0.3", linestyle="--", linewidth=1)
            ax.text(1490, ax.get_ylim()[1] * 0.9, "budget 1,500", ha="right", fontsize=9)
        ax.set_xlabel("instructions per call (stateless and with state)")
        ax.set_ylabel("calls")
        ax.set_title(f"{precision} precision on a Cortex-M4F (sREC model)", fontsize=11)
        ax.legend(title="priority", fontsize=9)
    save_figure(fig, path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
