"""A committed experiment result is reproduced by a fresh run.

Tolerance: 1e-6 relative (+ 1e-9 absolute) on every metric. The simulation is deterministic
for a seed; what may differ on another CPU are the last bits of numpy's transcendental
functions (its SIMD exp/tan paths differ between instruction sets) in the plant model,
≈ 1e-16 relative per evaluation, which a stable closed loop carries into the metrics at
far below 1e-6. A change of the code that moves a result more than that is a change of the
result: regenerate it (python benchmarks/run_experiments.py) and say why in the commit.
"""

from __future__ import annotations

import json
import math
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
    assert set(fresh) == set(committed)
    for config, metrics in committed.items():
        for key, value in metrics.items():
            got = fresh[config][key]
            if value is None:
                assert got is None, (config, key)
            else:
                assert math.isclose(got, value, rel_tol=1e-6, abs_tol=1e-9), (
                    config, key, got, value)
