"""Wall-clock timing helpers of the benchmarks: medians over repeated passes, so that one
slow pass of a shared machine does not set the figure."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..allocation import Allocator

__all__ = ["per_call", "per_demand_batch", "rate"]


def rate(run: Any, n: int, repeats: int = 5) -> float:
    """Median allocations per second of ``run()`` over ``repeats`` runs of n."""
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()
        rates.append(n / (time.perf_counter() - t0))
    return float(np.median(rates))


def per_call(alloc: Allocator, th: np.ndarray, tq: np.ndarray, kk: np.ndarray,
              repeats: int = 5) -> float:
    """Median over passes of the mean time of one Python ``allocate`` call, s."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for i in range(th.size):
            alloc.allocate(th[i], tq[i], kk[i])
        times.append((time.perf_counter() - t0) / th.size)
    return float(np.median(times))


def per_demand_batch(alloc: Allocator, th: np.ndarray, tq: np.ndarray, kk: np.ndarray,
                      repeats: int = 5) -> float:
    """Median over passes of the batch time per demand, s."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        alloc.allocate_batch(th, tq, kk)
        times.append((time.perf_counter() - t0) / th.size)
    return float(np.median(times))
