"""One Allocator shared by threads, pickled into process pools and dask: same answers.

The harness is ``benchmarks/stress_concurrency.py`` (8 threads × 10,000 calls per method
there); here it runs on sizes that keep the suite quick, every method of the registry.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

import recopt
from recopt.allocation import METHODS

_spec = importlib.util.spec_from_file_location(
    "stress_concurrency", Path(__file__).parents[1] / "benchmarks" / "stress_concurrency.py")
stress = importlib.util.module_from_spec(_spec)
sys.modules["stress_concurrency"] = stress  # its dataclass needs its module registered
_spec.loader.exec_module(stress)

#: Calls per thread: 10,000 where a call costs microseconds; fewer for the solvers whose
#: calls are serialised by their lock (osqp ≈ 80 µs, casadi ≈ 200 µs, lookup ≈ 0.7 ms,
#: cvxpy ≈ 2 ms, ipopt ≈ 30 ms a call), so that each method takes about a second.
CALLS = {"osqp": 1000, "daqp": 1000, "quadprog": 1000, "proxsuite": 500, "casadi": 500,
         "lookup": 100, "cvxpy": 50, "ipopt": 5}


@pytest.mark.parametrize("method", list(METHODS))
def test_eight_threads_give_the_serial_results(model_for, torque_map, method):
    model = model_for(method)
    try:
        alloc = stress.build(method, model, torque_map)
    except recopt.BackendUnavailableError as e:
        pytest.skip(str(e))
    th, tq, kk = stress.demands(model, CALLS.get(method, 10_000))
    report = stress.check_threads(alloc, th, tq, kk, n_threads=8)
    assert report.mismatches == 0
    assert report.stdout_intact


@pytest.mark.parametrize("method", ["exact", "osqp"])
def test_a_pickled_allocator_works_in_spawned_processes(model, torque_map, method):
    th, tq, kk = stress.demands(model, 400)
    assert stress.check_process_pool(stress.build(method, model, torque_map), th, tq, kk)


def test_a_pickled_allocator_works_on_dask_worker_processes(model, torque_map):
    pytest.importorskip("dask.distributed")
    th, tq, kk = stress.demands(model, 2000)
    assert stress.check_dask(stress.build("exact", model, torque_map), th, tq, kk)
