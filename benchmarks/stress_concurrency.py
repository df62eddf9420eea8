"""Concurrency stress: one Allocator per method shared by many threads; process pools; dask.

    python benchmarks/stress_concurrency.py           # 8 threads × 10,000 calls per method
    python benchmarks/stress_concurrency.py --quick   # small sizes, seconds

For every method of ``recopt.allocation.METHODS``: one Allocator, called serially on a set
of demands, then by 8 threads at once, each thread calling it on every demand in its own
random order. Every concurrent result must equal the serial result bit for bit (the
fields of ``Allocation`` but the wall time), ``sys.stdout`` and file descriptor 1 must be
what they were, and nothing may crash. Then the Allocator is pickled into a process pool
(spawned workers, so nothing is inherited by fork) and into a dask cluster of worker
processes, whose ``allocate_batch`` results must equal the serial batch. The full run
writes ``benchmarks/results/concurrency.md``; the test suite imports these functions and
runs them on small sizes.
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import recopt
from recopt._atomic import write_text
from recopt.allocation import METHODS
from recopt.bench import demand_set

#: Fields of an Allocation that must agree (all but the wall time).
_FIELDS = 9


@dataclass
class ThreadReport:
    """What one method did under threads."""

    method: str
    threads: int
    calls_per_thread: int
    mismatches: int
    stdout_intact: bool
    seconds: float


def build(method: str, model: recopt.RECModel, torque_map: recopt.TorqueMap
          ) -> recopt.Allocator:
    """The Allocator of ``method`` with the options it needs."""
    options = {"torque_map": torque_map} if method == "lookup" else None
    return recopt.Allocator(model, method=method, options=options)


def demands(model: recopt.RECModel, n: int, seed: int = 11
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n demands, half reachable, half not, plus a few invalid ones."""
    th, tq, kk, _ = demand_set(model, n, seed=seed)
    if n >= 20:
        tq[::97] = np.nan
        th[5::101] = 2.0  # outside the valid range: clamped
    return th, tq, kk


def _key(result: tuple) -> tuple:
    """An Allocation's fields, comparable bit for bit (NaN equals NaN here)."""
    return tuple(("nan" if x != x else x) for x in result[:_FIELDS])


def _fd1() -> tuple[int, int] | None:
    try:
        st = os.fstat(1)
    except OSError:
        return None
    return st.st_dev, st.st_ino


def check_threads(alloc: recopt.Allocator, th: np.ndarray, tq: np.ndarray, kk: np.ndarray,
                  n_threads: int = 8) -> ThreadReport:
    """Serial results, then ``n_threads`` threads each calling every demand in its own
    order; counts results that differ from the serial ones."""
    serial = [_key(alloc.allocate(th[i], tq[i], kk[i])) for i in range(th.size)]
    stdout, fd1 = sys.stdout, _fd1()
    results: list[list[tuple] | None] = [None] * n_threads
    errors: list[BaseException] = []

    def work(j: int) -> None:
        order = np.random.default_rng(j).permutation(th.size)
        out: list[tuple] = [()] * th.size
        try:
            for i in order:
                out[i] = _key(alloc.allocate(th[i], tq[i], kk[i]))
        except BaseException as e:  # a crash of the method: reported, not hidden
            errors.append(e)
        results[j] = out

    threads = [threading.Thread(target=work, args=(j,)) for j in range(n_threads)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    elapsed = time.perf_counter() - t0
    if errors:
        raise errors[0]
    mismatches = sum(r != s for res in results for r, s in zip(res or [], serial))
    return ThreadReport(alloc.method, n_threads, th.size, mismatches,
                        sys.stdout is stdout and _fd1() == fd1, elapsed)


def _same(a: recopt.AllocationBatch, b: recopt.AllocationBatch) -> bool:
    names = ("p1", "p2", "torque", "stiffness", "torque_error", "stiffness_error", "status",
             "bound1", "bound2", "violation", "theta")
    return all(np.array_equal(getattr(a, n), getattr(b, n), equal_nan=True) for n in names)


def check_process_pool(alloc: recopt.Allocator, th: np.ndarray, tq: np.ndarray,
                       kk: np.ndarray, workers: int = 2, chunks: int = 4) -> bool:
    """The pickled Allocator's batches in spawned worker processes equal the serial one."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    ref = alloc.allocate_batch(th, tq, kk)
    parts = [np.array_split(a, chunks) for a in (th, tq, kk)]
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        got = list(pool.map(alloc.allocate_batch, *parts))
    return all(_same(g, alloc.allocate_batch(a, b, c)) for g, a, b, c in zip(got, *parts)) \
        and sum(len(g) for g in got) == len(ref)


def check_dask(alloc: recopt.Allocator, th: np.ndarray, tq: np.ndarray, kk: np.ndarray,
               chunks: int = 4) -> bool:
    """The same through a dask cluster of one worker process (so the Allocator travels
    pickled, as it would to a remote machine)."""
    from dask.distributed import Client, LocalCluster

    parts = [np.array_split(a, chunks) for a in (th, tq, kk)]
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        futures = client.map(alloc.allocate_batch, *parts, pure=False)
        got = client.gather(futures)
    return all(_same(g, alloc.allocate_batch(a, b, c)) for g, a, b, c in zip(got, *parts))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="small sizes (seconds)")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(argv)
    tm = recopt.VirtualRig(recopt.virtual_srec(), seed=0).measure().torque_map
    linear = recopt.fit(tm)
    pam = recopt.VirtualRig(recopt.virtual_muscle_pair(), recopt.pam_rig_protocol(),
                            seed=0).measure().torque_map
    spline = recopt.fit(pam, pressure_model="spline")
    n = 200 if args.quick else 10_000
    rows = []
    for method in METHODS:
        model = linear if "linear" in METHODS[method].families else spline
        th, tq, kk = demands(model, min(n, 50) if method == "ipopt" else n)  # ≈ 30 ms a call
        try:
            alloc = build(method, model, tm)
        except recopt.BackendUnavailableError as e:
            print(f"{method}: skipped ({e})")
            continue
        r = check_threads(alloc, th, tq, kk)
        rows.append(r)
        print(f"{method:15s} {r.threads} threads × {r.calls_per_thread} calls: "
              f"{r.mismatches} mismatches, stdout intact: {r.stdout_intact}, "
              f"{r.seconds:.1f} s", flush=True)
    th, tq, kk = demands(linear, n)
    exact = build("exact", linear, tm)
    pool_ok = check_process_pool(exact, th, tq, kk)
    osqp_pool_ok = check_process_pool(build("osqp", linear, tm), th[:200], tq[:200], kk[:200])
    dask_ok = check_dask(exact, th, tq, kk)
    print(f"process pool (spawn): exact {pool_ok}, osqp {osqp_pool_ok}; dask: {dask_ok}")
    failed = any(r.mismatches or not r.stdout_intact for r in rows) or not (
        pool_ok and osqp_pool_ok and dask_ok)
    if not args.quick:
        from recopt.bench import machine_info

        m = machine_info()
        lines = ["| method | threads × calls | mismatches vs serial | stdout intact | wall s |",
                 "|---|---:|---:|---|---:|"]
        lines += [f"| `{r.method}` | {r.threads} × {r.calls_per_thread} | {r.mismatches} | "
                  f"{'yes' if r.stdout_intact else 'NO'} | {r.seconds:.1f} |" for r in rows]
        lines += ["", f"Process pool (2 spawned workers, pickled Allocator): exact "
                  f"{'identical' if pool_ok else 'DIFFERENT'}, osqp "
                  f"{'identical' if osqp_pool_ok else 'DIFFERENT'}; dask (1 worker process): "
                  f"{'identical' if dask_ok else 'DIFFERENT'}.", "",
                  f"Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}; "
                  f"{m['date']}."]
        args.out.mkdir(parents=True, exist_ok=True)
        write_text(args.out / "concurrency.md",
                   "# Threads and processes sharing an Allocator\n\n" + "\n".join(lines) + "\n",
                   encoding="utf-8")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
