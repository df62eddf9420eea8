"""Run every simulated experiment at full length and tabulate the metrics.

    python benchmarks/run_experiments.py      # writes benchmarks/results/experiments/

Each experiment also writes its traces.csv, PNG and metrics.json into its own folder.
"""

from __future__ import annotations

import time
from pathlib import Path

from recopt import VirtualRig, fit, virtual_srec
from recopt._atomic import write_text
from recopt.sim import EXPERIMENTS, run_experiment

COLS = (("max_torque_error_nm", "max τ err [N·m]"), ("rms_torque_error_nm", "RMS τ err [N·m]"),
        ("rms_stiffness_error_nm_per_rad", "RMS K err [N·m/rad]"),
        ("max_position_deviation_deg", "max Δθ [deg]"),
        ("max_pressure_bound_violation_bar", "max bound violation [bar]"),
        ("saturated_fraction", "saturated"))


def main() -> None:
    out = Path(__file__).parent / "results" / "experiments"
    plant = virtual_srec()
    # with the hysteresis band (the centre model is the seed's, bit for bit)
    model = fit(VirtualRig(plant, seed=0).measure().torque_map, hysteresis=True)
    lines = ["| experiment | config | " + " | ".join(c[1] for c in COLS) + " |",
             "|---|---|" + "---:|" * len(COLS)]
    t0 = time.perf_counter()
    for name in EXPERIMENTS:
        res = run_experiment(name, model, plant, out_dir=out / name)
        for cfg, m in res.metrics.items():
            cells = ["—" if m[k] is None else f"{m[k]:.3g}" for k, _ in COLS]
            lines.append(f"| {name} | `{cfg}` | " + " | ".join(cells) + " |")
    table = "\n".join(lines)
    elapsed = time.perf_counter() - t0
    write_text(out / "experiments.md", "# Closed-loop experiments: metrics\n\n" + table
               + f"\n\nAll experiments: {elapsed:.0f} s wall clock.\n", encoding="utf-8")
    print(table)
    print(f"\n{elapsed:.0f} s")


if __name__ == "__main__":
    main()
