"""The start-up benchmark: fresh processes from interpreter start to their first
allocation."""

from __future__ import annotations

import time

import numpy as np

from ._machine_info import machine_info

__all__ = ["run_startup_benchmark"]


#: What a fresh process runs for :func:`run_startup_benchmark`: load a model file, build an
#: Allocator with the method given as argv[1], allocate once; it prints the seconds from
#: interpreter start to the first allocation.
_STARTUP_SCRIPT = """
import sys
import time
t0 = time.perf_counter()
import recopt
m = recopt.RECModel.load({path!r})
a = recopt.Allocator(m, method=sys.argv[1])
r = a.allocate(0.3, 5.0, 20.0)
t1 = time.perf_counter()
print(t1 - t0, r.status.name)
"""


def run_startup_benchmark(runs: int = 5) -> str:
    """Fresh processes from start to their first allocation: with numba's on-disk cache of
    the compiled pipeline (warm: after one run on the machine) and without it
    (``RECOPT_NUMBA_CACHE=0``); with ``method="compiled"`` (the exported C, compiled ahead
    of time into a cached shared library: no numba in the process); and ``recopt
    allocate`` for one demand, wall clock.

    Parameters
    ----------
    runs : int
        Fresh processes per row (the median is reported, with the range).

    Returns
    -------
    str
        The report in Markdown.
    """
    import os
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    from ..codegen import find_c_compiler
    from ..model import fit
    from ..plant import VirtualRig, virtual_srec

    def median_range(values: list[float]) -> str:
        v = sorted(values)
        return f"{float(np.median(v)):.2f} s ({v[0]:.2f}–{v[-1]:.2f})"

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "model.json"
        fit(VirtualRig(virtual_srec(), seed=0).measure().torque_map).save(path)
        script = _STARTUP_SCRIPT.format(path=str(path))

        def first_allocation(env: dict[str, str], method: str = "exact") -> float:
            out = subprocess.run([sys.executable, "-c", script, method], capture_output=True,
                                 text=True, check=True, env=env).stdout.split()
            return float(out[0])

        base = dict(os.environ)
        cold = {**base, "RECOPT_NUMBA_CACHE": "0"}
        first_allocation(base)  # the first run on the machine fills the cache
        warm = [first_allocation(base) for _ in range(runs)]
        uncached = [first_allocation(cold) for _ in range(max(2, runs // 2))]
        aot: list[float] = []
        if find_c_compiler() is not None:
            first_allocation(base, "compiled")  # builds and caches the shared library
            aot = [first_allocation(base, "compiled") for _ in range(runs)]

        def cli_wall(*extra: str) -> float:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "recopt.cli", "allocate", str(path),
                            "--theta-deg", "20", "--torque", "5",
                            "--stiffness-nm-per-deg", "0.3", *extra], capture_output=True,
                           check=True)
            return time.perf_counter() - t0

        cli = [cli_wall() for _ in range(runs)]
        cli_exact = [cli_wall("--method", "exact") for _ in range(runs)]
    m = machine_info()
    return "\n".join([
        "# Start-up: a fresh process to its first allocation", "",
        f"`recopt bench --startup`, {runs} fresh processes per row (median, range). "
        f"Machine: {m.get('cpu', '?')}, Python {m.get('python', '?')}, numba "
        f"{m.get('numba', '?')}.", "",
        "| | time |", "|---|---:|",
        f"| import, load the model, `Allocator(model)`, first `allocate` — numba's cache "
        f"warm | {median_range(warm)} |",
        f"| the same without the cache (`RECOPT_NUMBA_CACHE=0`) | {median_range(uncached)} |",
        "| the same with `Allocator(model, method=\"compiled\")` (the exported C, compiled "
        "once into a cached library; no numba) | "
        + (median_range(aot) if aot else "no C compiler here") + " |",
        f"| `recopt allocate` for one demand, wall clock (its default: `compiled` where a C "
        f"compiler is found) | {median_range(cli)} |",
        f"| the same with `--method exact` (numba, cache warm) | {median_range(cli_exact)} |",
        "", "Most of the warm time with numba is importing and initialising numba itself "
        "(≈ 0.25 s import, its typing registries on the first dispatch); `compiled` "
        "computes what `exact` computes (to ≤ 3e-15 bar: the allocation benchmark's max "
        "Δp vs exact), so a process that must start fast can use it.", ""])
