"""The start-up benchmark: fresh processes from interpreter start to their first
allocation."""

from __future__ import annotations

import math
import os
import time

import numpy as np

from ._machine_info import machine_info

__all__ = ["run_startup_benchmark"]


#: What a fresh process runs for :func:`run_startup_benchmark`: load the model file argv[2]
#: (either family), build an Allocator with the method argv[1], allocate once at the angle
#: argv[3] (rad); it prints the seconds from interpreter start to the first allocation.
_STARTUP_SCRIPT = """
import sys
import time
t0 = time.perf_counter()
import recopt
m = recopt.model.load(sys.argv[2])
a = recopt.Allocator(m, method=sys.argv[1])
r = a.allocate(float(sys.argv[3]), 5.0, 20.0)
t1 = time.perf_counter()
print(t1 - t0, r.status.name)
"""


def run_startup_benchmark(runs: int = 5) -> str:
    """Fresh processes from start to their first allocation: with numba's on-disk cache of
    the compiled pipeline (warm: after one run on the machine) and without it
    (``RECOPT_NUMBA_CACHE=0``); with ``method="compiled"`` (the exported C, compiled ahead
    of time into a cached shared library: no numba in the process); and ``recopt
    allocate`` for one demand, wall clock. Then the same for a spline model (the virtual
    muscle pair's): ``nonlinear`` with numba's cache warm, ``compiled``, and ``recopt
    allocate`` (its default, ``compiled``, found again in the cache without generating
    the C) and with ``--method nonlinear``.

    Parameters
    ----------
    runs : int
        Fresh processes per row (the median is reported, with the range).

    Returns
    -------
    str
        The report in Markdown.
    """
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    from ..codegen import find_c_compiler
    from ..model import fit
    from ..plant import VirtualRig, pam_rig_protocol, virtual_muscle_pair, virtual_srec

    def median_range(values: list[float]) -> str:
        v = sorted(values)
        return f"{float(np.median(v)):.2f} s ({v[0]:.2f}–{v[-1]:.2f})"

    load_before = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "model.json"
        fit(VirtualRig(virtual_srec(), seed=0).measure().torque_map).save(path)
        spline = Path(tmp) / "spline.json"
        fit(VirtualRig(virtual_muscle_pair(), pam_rig_protocol(), seed=0).measure().torque_map,
            pressure_model="spline").save(spline)

        def first_allocation(env: dict[str, str], method: str = "exact",
                             model: Path = path, theta: str = "0.3") -> float:
            out = subprocess.run([sys.executable, "-c", _STARTUP_SCRIPT, method, str(model),
                                  theta], capture_output=True, text=True, check=True,
                                 env=env).stdout.split()
            return float(out[0])

        base = dict(os.environ)
        cold = {**base, "RECOPT_NUMBA_CACHE": "0"}
        first_allocation(base)  # the first run on the machine fills the cache
        warm = [first_allocation(base) for _ in range(runs)]
        uncached = [first_allocation(cold) for _ in range(max(2, runs // 2))]
        have_cc = find_c_compiler() is not None

        def cli_wall(*extra: str, model: Path = path, theta: str = "20") -> float:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "recopt.cli", "allocate", str(model),
                            "--theta-deg", theta, "--torque", "5",
                            "--stiffness-nm-per-deg", "0.3", *extra], capture_output=True,
                           check=True)
            return time.perf_counter() - t0

        # the muscle pair's spline model (its angle range is ±30°) beside the linear one,
        # run by run, so that the machine's drift falls on both alike
        first_allocation(base, "nonlinear", spline, "0.1")  # numba's cache of its kernels
        if have_cc:  # build and cache both libraries (and the spline one's inputs index)
            first_allocation(base, "compiled")
            first_allocation(base, "compiled", spline, "0.1")
        rows: dict[str, list[float]] = {k: [] for k in (
            "aot", "cli", "cli_exact", "s_numba", "s_aot", "s_cli", "s_cli_numba")}
        for _ in range(runs):
            if have_cc:
                rows["aot"].append(first_allocation(base, "compiled"))
                rows["s_aot"].append(first_allocation(base, "compiled", spline, "0.1"))
            rows["cli"].append(cli_wall())
            if have_cc:
                rows["s_cli"].append(cli_wall(model=spline, theta="5"))
            rows["cli_exact"].append(cli_wall("--method", "exact"))
            rows["s_cli_numba"].append(cli_wall("--method", "nonlinear", model=spline,
                                                theta="5"))
            rows["s_numba"].append(first_allocation(base, "nonlinear", spline, "0.1"))
        aot, cli, cli_exact = rows["aot"], rows["cli"], rows["cli_exact"]
        s_numba, s_aot, s_cli = rows["s_numba"], rows["s_aot"], rows["s_cli"]
        s_cli_numba = rows["s_cli_numba"]
    load_after = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    m = machine_info()
    return "\n".join([
        "# Start-up: a fresh process to its first allocation", "",
        f"`recopt bench --startup`, {runs} fresh processes per row (median, range; the "
        "rows after the first two run in turn, one process of each per round). "
        f"Machine: {m.get('cpu', '?')}, Python {m.get('python', '?')}, numba "
        f"{m.get('numba', '?')}; load average (1 min) {load_before:.1f} at the start, "
        f"{load_after:.1f} at the end, on {os.cpu_count()} logical CPUs.", "",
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
        f"| spline model (the muscle pair's): import, load, `Allocator(model, "
        f"method=\"nonlinear\")`, first `allocate` — numba's cache warm | "
        f"{median_range(s_numba)} |",
        "| the same with `method=\"compiled\"` (the nonlinear method's C, found in the cache "
        "by a hash of its inputs: no C generated) | "
        + (median_range(s_aot) if s_aot else "no C compiler here") + " |",
        "| `recopt allocate` on the spline model, wall clock (its default: `compiled`) | "
        + (median_range(s_cli) if s_cli else "no C compiler here") + " |",
        f"| the same with `--method nonlinear` (numba, cache warm) | "
        f"{median_range(s_cli_numba)} |",
        "", "Most of the warm time with numba is importing and initialising numba itself "
        "(≈ 0.25 s import, its typing registries on the first dispatch); `compiled` "
        "computes what `exact` computes (to ≤ 3e-15 bar: the allocation benchmark's max "
        "Δp vs exact), so a process that must start fast can use it.", ""])
