"""A committed experiment result is reproduced by a fresh run, also on "another CPU".

Tolerance: 1e-6 relative (+ 1e-9 absolute) on every metric. The simulation is deterministic
for a seed; what may differ on another CPU are the last bits of numpy's transcendental
functions (its SIMD exp/tan paths differ between instruction sets) in the plant model,
≈ 1e-16 relative per evaluation, and of numba's code, which LLVM compiles for the host's
instruction set (no fast-math anywhere, so no reassociation or FMA contraction; the C
export is compiled with -ffp-contract=off for the same reason). A stable closed loop
carries those bits into the metrics at far below 1e-6. A change of the code that moves a
result more than that is a change of the result: regenerate it
(python benchmarks/run_experiments.py) and say why in the commit.

The second test emulates another CPU on this one: numba compiles for a generic x86-64 and
numpy's SIMD dispatch is cut to its baseline. Before the plant's friction had a state
(Maxwell-slip), delta-pressure-drift failed it: the memoryless tanh friction's
near-zero-velocity slope acted as a ≈ 600 N·m·s/rad damper on the free joint, a stiff loop
in which exact/paper chattered at 333 Hz; the rounding differences grew into torque
differences of 2.2 N·m with 4,947 sign flips (the sign flip reported in issue 14). With
presliding friction the same comparison differs by ≤ 1e-12 N·m in the traces.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest

from recopt import VirtualRig, fit, virtual_srec
from recopt.sim import run_experiment

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "experiments"


@pytest.mark.parametrize("name", ["fixed-torque-sine"])
def test_a_committed_experiment_is_reproduced(name):
    committed = json.loads((RESULTS / name / "metrics.json").read_text())["metrics"]
    plant = virtual_srec()
    model = fit(VirtualRig(plant, seed=0).measure().torque_map, hysteresis=True)
    fresh = run_experiment(name, model, plant).metrics  # full length, as committed
    _assert_same_metrics(fresh, committed)


def _assert_same_metrics(fresh: dict, committed: dict) -> None:
    assert set(fresh) == set(committed)
    for config, metrics in committed.items():
        for key, value in metrics.items():
            got = fresh[config][key]
            if value is None:
                assert got is None, (config, key)
            else:
                assert math.isclose(got, value, rel_tol=1e-6, abs_tol=1e-9), (
                    config, key, got, value)


def _other_cpu_env() -> dict[str, str]:
    """Environment that makes this CPU compute as a plain x86-64 would (see the docstring)."""
    import numpy._core._multiarray_umath as umath

    found = [f for f in umath.__cpu_dispatch__ if umath.__cpu_features__.get(f)]
    return {**os.environ, "NUMBA_CPU_NAME": "generic", "RECOPT_NUMBA_CACHE": "0",
            "NPY_DISABLE_CPU_FEATURES": " ".join(found)}


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"),
                    reason="the emulated 'other CPU' is a generic x86-64")
def test_delta_pressure_drift_is_reproduced_on_another_instruction_set(tmp_path):
    name = "delta-pressure-drift"
    r = subprocess.run([sys.executable, "-m", "recopt.cli", "experiment", name, "-q",
                        "--out", str(tmp_path)], env=_other_cpu_env(),
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    fresh = json.loads((tmp_path / "metrics.json").read_text())["metrics"]
    committed = json.loads((RESULTS / name / "metrics.json").read_text())["metrics"]
    _assert_same_metrics(fresh, committed)
