"""The corpus benchmark's parts that its quick CLI run does not reach: the C driver that
times an export demand by demand, and the demands it draws."""

from __future__ import annotations

import numpy as np
import pytest

from recopt import Allocator
from recopt.bench import c_driver_ns_per_demand, corpus_demands
from recopt.codegen import find_c_compiler


@pytest.mark.skipif(find_c_compiler() is None, reason="no C compiler")
def test_per_demand_c_driver_returns_each_demands_time_and_the_pythons_pressures(
        corpus_models):
    model = corpus_models["festo-dmsp20"]
    th, tq, kk = corpus_demands(model, 40, seed=3)
    timer, ns, pressures = c_driver_ns_per_demand(model, (th, tq, kk), passes=2)
    py = Allocator(model).allocate_batch(th, tq, kk)
    # independent of the timing: the C program ran every demand, in order
    assert np.array_equal(pressures[:, 0], py.p1) and np.array_equal(pressures[:, 1], py.p2)
    assert ns.shape == (40,) and np.all(ns >= timer) and timer > 0
    assert np.all(ns < 1e7)  # a call is never 10 ms


def test_corpus_demands_are_attainable_plus_the_stated_noise(corpus_models):
    model = corpus_models["cam-pair"]
    th, tq, kk = corpus_demands(model, 4000, seed=5, p_min=0.0)
    rng = np.random.default_rng(5)  # the same draws, without the noise
    th0 = rng.uniform(*model.theta_range, 4000)
    p = rng.uniform(0.0, 6.0, (4000, 2))
    assert np.array_equal(th, th0)
    dt = tq - model.torque(th0, p[:, 0], p[:, 1])
    dk = kk - model.stiffness(th0, p[:, 0], p[:, 1])
    assert abs(np.std(dt) - 6.0) < 0.3 and abs(np.std(dk) - 8.0) < 0.4
