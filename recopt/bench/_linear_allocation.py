"""The allocation benchmark: every method of linear models on the same demands, side by
side in one process, timed and compared with ``exact``."""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..allocation import (
    DEFAULT_WEIGHTS,
    Allocator,
    Kind,
    Status,
    methods_for,
    methods_where,
)
from ..model import RECModel
from ._bare_kernel import bare_kernel
from ._c_driver import c_driver_ns_per_call
from ._demands import demand_set, turning_point_model
from ._machine_info import machine_info
from ._report import BenchResult, MethodResult
from ._timing import rate

__all__ = ["ALL_METHODS", "SLOW_METHODS", "run_benchmark"]

#: Every method that allocates linear models, in the registry's order.
ALL_METHODS: tuple[str, ...] = tuple(methods_for("linear"))
#: Methods whose scalar path is a Python loop around a solver (fewer calls are timed).
SLOW_METHODS = frozenset(methods_where(slow=True))


def _objective(res: dict[str, np.ndarray], tau: np.ndarray, k: np.ndarray,
               w: Sequence[float]) -> np.ndarray:
    return w[0] * (res["torque"] - tau) ** 2 + w[1] * (res["stiffness"] - k) ** 2


def run_benchmark(model: RECModel, torque_map: Any = None,
                  methods: Sequence[str] = ALL_METHODS, n_calls: int = 2000,
                  n_slow: int = 200, batch_size: int = 1_000_000, seed: int = 0,
                  progress: bool = False) -> BenchResult:
    """Run every method on the same demands and collect times and accuracy.

    Parameters
    ----------
    model : RECModel
        The model to allocate for; demands are drawn for it and for its turning-point
        variant (half each).
    torque_map : TorqueMap, optional
        Needed by ``lookup`` (skipped without it).
    methods : sequence of str
        Methods to run; ``exact`` is always run first as the reference.
    n_calls : int
        Scalar calls timed per method (``n_slow`` for cvxpy).
    batch_size : int
        Size of the batch for the throughput of compiled methods (Python-path methods
        are timed on ``n_calls``).
    seed : int
        Seed of the demand set.
    progress : bool
        Show a tqdm progress bar per method.
    """
    from tqdm import tqdm

    from ..codegen import find_c_compiler

    methods = ["exact", *[m for m in methods if m != "exact"]]
    if torque_map is None:
        methods = [m for m in methods if m != "lookup"]
    if find_c_compiler() is None:
        methods = [m for m in methods if m != "compiled"]
    w = DEFAULT_WEIGHTS
    half = n_calls // 2
    models = (model, turning_point_model(model))
    sets = [demand_set(mdl, n, seed + i) for i, (mdl, n) in enumerate(
        zip(models, (n_calls - half, half)))]
    results: list[MethodResult] = []
    ref: dict[int, dict[str, np.ndarray]] = {}
    limit_stats: dict[str, float] = {}
    for method in methods:
        allocs = [Allocator(mdl, method=method, options=_options(method, torque_map, j))
                  for j, mdl in enumerate(models)]
        times: list[float] = []
        outs = []
        limit = n_slow if method in SLOW_METHODS else n_calls
        for j, (a, (th, tq, kk, _)) in enumerate(zip(allocs, sets)):
            m = min(th.size, max(1, limit // 2))
            it = tqdm(range(m), desc=f"{method} ({'fitted' if j == 0 else 'turning'})",
                      disable=not progress, leave=False)
            rows = []
            for i in it:
                t0 = time.perf_counter()
                r = a.allocate(th[i], tq[i], kk[i])
                times.append(time.perf_counter() - t0)
                rows.append(r)
            outs.append(rows)
        # batch throughput on the fitted model
        th, tq, kk, reach = sets[0]
        if allocs[0].kind in (Kind.NUMBA, Kind.NATIVE):
            rng = np.random.default_rng(seed + 7)
            idx = rng.integers(0, th.size, batch_size)
            bth, btq, bkk = th[idx], tq[idx], kk[idx]
            out = allocs[0].allocate_batch(bth, btq, bkk)  # the buffers reused below
            batch_rate = rate(functools.partial(allocs[0].allocate_batch, bth, btq, bkk,
                                                 out=out), batch_size)
            bsize = batch_size
            if method == "exact":
                limit_stats = _batch_at_the_limit(allocs[0], model, bth, btq, bkk, batch_rate)
        else:
            m = min(th.size, limit)
            t0 = time.perf_counter()
            allocs[0].allocate_batch(th[:m], tq[:m], kk[:m])
            batch_rate, bsize = m / (time.perf_counter() - t0), m
        # accuracy against exact, on the demands both answered
        dp = gap = viol = 0.0
        failed = 0
        terr: list[float] = []
        kerr: list[float] = []
        for j, rows in enumerate(outs):
            th, tq, kk, reach = sets[j]
            n = len(rows)
            got = _stack(rows)
            if method == "exact":
                ref[j] = got
            base = {k: v[:n] for k, v in ref[j].items()}
            ok = got["status"] != Status.FAILED
            failed += int(np.sum(~ok))
            f_got = _objective(got, tq[:n], kk[:n], w)[ok]
            f_ref = _objective(base, tq[:n], kk[:n], w)[ok]
            gap = max(gap, float(np.max((f_got - f_ref) / (1.0 + f_ref), initial=0.0)))
            viol = max(viol, float(np.max(got["violation"])))
            if j == 0:
                # pressures are unique only where E is well conditioned: the fitted model
                dp = max(float(np.max(np.abs(got["p1"] - base["p1"])[ok], initial=0.0)),
                         float(np.max(np.abs(got["p2"] - base["p2"])[ok], initial=0.0)))
                # errors on the same unreachable demands for every method
                common = min(n, n_slow // 2)
                un = ~reach[:common] & ok[:common]
                terr.extend((got["torque"][:common] - tq[:common])[un])
                kerr.extend((got["stiffness"][:common] - kk[:common])[un])
        t_us = np.array(times) * 1e6
        results.append(MethodResult(
            method=method, calls=len(times), median_us=float(np.median(t_us)),
            p99_us=float(np.percentile(t_us, 99)), batch_per_s=batch_rate, batch_size=bsize,
            max_dp_bar=dp, max_objective_gap=gap, max_violation_bar=viol,
            unreachable_torque_rms_nm=float(np.sqrt(np.mean(np.square(terr)))),
            unreachable_stiffness_rms_nm_per_rad=float(np.sqrt(np.mean(np.square(kerr)))),
            failed=failed))
    settings = {"n_calls": n_calls, "n_slow": n_slow, "batch_size": batch_size,
                "seed": seed, "weights": [round(v, 6) for v in w], **limit_stats}
    if "compiled" in methods:
        settings["c_driver_ns_per_call"] = round(c_driver_ns_per_call(model, sets[0]), 1)
    return BenchResult(results, machine_info(), settings)


def _batch_at_the_limit(alloc: Allocator, model: RECModel, th: np.ndarray, tq: np.ndarray,
                        kk: np.ndarray, reused_rate: float) -> dict[str, float]:
    """The batch's rate beside the bare kernel's, same demands, same process."""
    bare = bare_kernel()
    coef = np.ascontiguousarray(model.matrix_coefficients)
    p1, p2 = np.empty(th.size), np.empty(th.size)
    args = (coef, model.center, model.scale, *alloc.settings.weights, alloc.settings.p_min,
            alloc.settings.p_max, th, tq, kk, p1, p2)
    bare(*args)  # compile
    bare_rate = rate(functools.partial(bare, *args), th.size)
    fresh_rate = rate(functools.partial(alloc.allocate_batch, th, tq, kk), th.size)
    return {"bare_kernel_per_s": round(bare_rate), "exact_batch_fresh_per_s": round(fresh_rate),
            "exact_batch_reused_per_s": round(reused_rate),
            "batch_vs_bare": round(reused_rate / bare_rate, 3)}


def _options(method: str, torque_map: Any, which: int) -> dict[str, Any] | None:
    if method == "lookup":
        return {"torque_map": torque_map}
    if method == "delta_pressure" and which == 1:
        # the turning-point model's stiffness does not rise with pressure mid-range, where
        # delta_pressure would read its nominal stiffness law: use a fixed offset instead
        return {"offset_pressure": 3.0}
    return None


def _stack(rows: list) -> dict[str, np.ndarray]:
    """Allocation fields of a list of results as arrays."""
    return {name: np.array([getattr(r, name) for r in rows])
            for name in ("p1", "p2", "torque", "stiffness", "violation", "status")}
