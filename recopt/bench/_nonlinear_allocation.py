"""The muscle-pair benchmark: the spline model's ``nonlinear`` allocator judged by the
plant, against a dense-grid reference and IPOPT, and its cost beside ``exact`` on the
linear model and IPOPT, in one process on the same demands."""

from __future__ import annotations

import platform
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..allocation import Allocator, Status
from ._c_driver import C_PASSES, c_drivers_ns_per_call
from ._corpus_optimality import CorpusBenchmark
from ._demands import demand_set
from ._machine_info import machine_info
from ._plant_tracking import plant_tracking
from ._timing import per_call, per_demand_batch

__all__ = ["run_nonlinear_benchmark"]

#: Demands IPOPT allocates for the optimality comparison: it is a Python call around an
#: interior-point solve, orders of magnitude slower than ``nonlinear``.
IPOPT_DEMANDS = 200
#: Demands IPOPT is timed on (one pass), for the same reason.
IPOPT_TIMED = 50
#: Demands the Python calls are timed on, and the C drivers run.
TIMED_CALLS = 2000
C_DEMANDS = 4000
#: Sweeps of the demands per timed pass of the linear export in C: a single sweep of the
#: fast linear allocator is too short to time reliably.
LINEAR_REPS = 10
#: The cost rows of the report, by the model each method allocates.
_EXACT, _NONLINEAR, _IPOPT = ("exact (linear model)", "nonlinear (spline model)",
                              "ipopt (spline model)")


@dataclass
class _Setup:
    """The muscle pair, both models fitted on one rig measurement, their allocators and the
    benchmark demands (θ rad, τ N·m, K N·m/rad)."""

    plant: Any
    linear: Any
    spline: Any
    exact: Allocator
    nonlinear: Allocator
    ipopt: Allocator
    th: np.ndarray
    tq: np.ndarray
    kk: np.ndarray


@dataclass
class _Optimality:
    """``nonlinear`` against the dense grid (on all demands) and IPOPT (on the first ``m``)."""

    worse: int  # demands where nonlinear is worse than the grid reference
    gap_big: float  # largest relative gap where the optimum exceeds 1e-6
    reference_worse: int  # demands where the reference is worse
    m: int
    ipopt_failed: int
    worse_ipopt: int
    better_ipopt: int
    statuses: dict[str, int]


@dataclass
class _Cost:
    """Seconds per Python call and per demand in a batch, ns per C call, by row."""

    per_call: dict[str, float]
    batch: dict[str, float]
    c_ns: dict[str, float]
    n_c: int


def run_nonlinear_benchmark(n: int = 10_000, quick: bool = False,
                            corpus: CorpusBenchmark | None = None) -> str:
    """The muscle-pair benchmark: accuracy judged by the plant, optimality of ``nonlinear``
    against the dense-grid reference and IPOPT, and the cost of ``nonlinear`` beside the
    linear ``exact`` and IPOPT (Python call, batch, C call) — one process, same demands —
    then, with ``corpus``, its section over the whole actuator corpus.

    Parameters
    ----------
    n : int
        Benchmark demands (IPOPT, a much slower reference, runs on the first 200 only).
    quick : bool
        Noted in the report's first line (a smaller ``n``).
    corpus : CorpusBenchmark, optional
        The corpus sweep's results (:func:`~recopt.bench.run_corpus_benchmark`), appended as
        the report's last section.

    Returns
    -------
    str
        The report in Markdown.
    """
    setup = _setup(n)
    optimality = _optimality(setup)
    cost = _cost(setup, n)
    track = {name: plant_tracking(setup.plant, mdl, n=n, seed=2)
             for name, mdl in (("linear", setup.linear), ("spline", setup.spline))}
    report = _report(n, quick, track, optimality, cost)
    return report if corpus is None else f"{report}\n{corpus.to_markdown()}"


def _setup(n: int) -> _Setup:
    """The virtual muscle pair measured on its rig protocol, the linear and the spline fit,
    ``exact``, ``nonlinear`` and ``ipopt`` with default settings, and ``n`` demands."""
    from ..model import fit
    from ..plant import VirtualRig, pam_rig_protocol, virtual_muscle_pair

    plant = virtual_muscle_pair()
    tm = VirtualRig(plant, pam_rig_protocol(), seed=0).measure().torque_map
    linear = fit(tm)
    spline = fit(tm, pressure_model="spline")
    exact, nonlinear = Allocator(linear), Allocator(spline)
    ipopt = Allocator(spline, method="ipopt")
    th, tq, kk, _ = demand_set(spline, n, seed=1)
    return _Setup(plant, linear, spline, exact, nonlinear, ipopt, th, tq, kk)


def _optimality(s: _Setup) -> _Optimality:
    """``nonlinear``'s objective against the dense grid polished by L-BFGS-B, and against
    IPOPT on the first demands, with its statuses."""
    from ..allocation.reference import dense_grid_optimum

    th, tq, kk = s.th, s.tq, s.kk
    res = s.nonlinear.allocate_batch(th, tq, kk)
    _, _, f_ref = dense_grid_optimum(s.nonlinear, th, tq, kk)
    wt, wk = s.nonlinear.settings.weights
    f = wt * res.torque_error ** 2 + wk * res.stiffness_error ** 2
    gap = (f - f_ref) / (f_ref + 1e-12)
    worse = int(np.sum(f > f_ref * (1 + 1e-9) + 1e-12))
    big = f_ref > 1e-6  # where a relative gap means something
    gap_big = float(gap[big].max()) if np.any(big) else 0.0
    m = min(IPOPT_DEMANDS, th.size)
    ri = s.ipopt.allocate_batch(th[:m], tq[:m], kk[:m])
    fi = wt * ri.torque_error ** 2 + wk * ri.stiffness_error ** 2
    ok = ri.status != Status.FAILED
    worse_ipopt = int(np.sum(f[:m][ok] > fi[ok] * (1 + 1e-9) + 1e-12))
    better_ipopt = int(np.sum(fi[ok] > f[:m][ok] * (1 + 1e-6) + 1e-9))
    statuses = {st.name: int(np.sum(res.status == st)) for st in Status
                if np.any(res.status == st)}
    return _Optimality(worse, gap_big, int(np.sum(gap < -1e-9)), m, int(np.sum(~ok)),
                       worse_ipopt, better_ipopt, statuses)


def _cost(s: _Setup, n: int) -> _Cost:
    """The three allocators timed side by side on the same demands: Python calls, batches
    (not IPOPT's), and each model's exported C in a C driver (-O2) where there is a C
    compiler."""
    from ..codegen import find_c_compiler

    th, tq, kk = s.th, s.tq, s.kk
    k = min(TIMED_CALLS, n)
    calls = {_EXACT: per_call(s.exact, th[:k], tq[:k], kk[:k]),
             _NONLINEAR: per_call(s.nonlinear, th[:k], tq[:k], kk[:k]),
             _IPOPT: per_call(s.ipopt, th[:IPOPT_TIMED], tq[:IPOPT_TIMED], kk[:IPOPT_TIMED],
                              repeats=1)}
    batch = {_EXACT: per_demand_batch(s.exact, th, tq, kk),
             _NONLINEAR: per_demand_batch(s.nonlinear, th, tq, kk)}
    c_ns: dict[str, float] = {}
    n_c = min(C_DEMANDS, n)
    if find_c_compiler() is not None:
        c_ns = c_drivers_ns_per_call({_EXACT: s.linear, _NONLINEAR: s.spline},
                                     (th[:n_c], tq[:n_c], kk[:n_c], None),
                                     {_EXACT: LINEAR_REPS})
    return _Cost(calls, batch, c_ns, n_c)


def _report(n: int, quick: bool, track: dict[str, dict[str, float]], o: _Optimality,
            cost: _Cost) -> str:
    """The benchmark's Markdown: the machine, the plant's verdict, optimality, cost."""
    mach = machine_info()
    base = cost.per_call[_EXACT]
    lines = [
        "# Models nonlinear in pressure: the virtual muscle pair",
        "",
        f"`recopt bench --plant pam{' --quick' if quick else ''}` (also "
        f"`python benchmarks/bench_nonlinear.py`), {n:,} benchmark demands. Machine: "
        f"{mach['cpu']}, {mach['cores']} cores, Python {platform.python_version()}, numpy "
        f"{mach['numpy']}, numba {mach['numba']}; {mach['date']}.",
        "",
        "## Accuracy, judged by the plant",
        "",
        "Demands from the plant's own attainable set (random in-box pressures → the plant's "
        "τ and K); each model's default allocator; the plant's torque and stiffness at the "
        "allocated pressures minus the demand.",
        "",
        "| model | torque RMS N·m | p95 | max | stiffness RMS N·m/rad | % of range |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name, tr in track.items():
        lines.append(f"| {name} | {tr['torque_rms']:.3f} | {tr['torque_p95']:.3f} | "
                     f"{tr['torque_max']:.3f} | {tr['stiffness_rms']:.3f} | "
                     f"{tr['stiffness_rms_pct']:.2f} |")
    lines += [
        "",
        "## Optimality of `nonlinear`",
        "",
        f"- Against a dense 201 × 201 grid polished by L-BFGS-B: worse than 1e-9 relative "
        f"+ 1e-12 absolute on **{o.worse}** of {n:,} demands (largest relative gap where the "
        f"optimum exceeds 1e-6: {o.gap_big:.2g}; the reference is itself worse on "
        f"{o.reference_worse}).",
        f"- Against IPOPT (first {o.m} demands; IPOPT failed on {o.ipopt_failed}): worse on "
        f"{o.worse_ipopt}, better by more than 1e-6 relative on {o.better_ipopt}.",
        f"- Statuses: {o.statuses}.",
        "",
        "## Cost",
        "",
        "| method | µs per Python call | × exact | µs per demand in a batch | ns per C call |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, t in cost.per_call.items():
        b = cost.batch.get(name)
        c = cost.c_ns.get(name)
        lines.append(f"| {name} | {t * 1e6:.2f} | {t / base:.1f} | "
                     f"{'' if b is None else f'{b * 1e6:.2f}'} | "
                     f"{'' if c is None else f'{c:.0f}'} |")
    if cost.c_ns:
        lines += ["", "C: both exports in one C program (-O2), timed in turn on the first "
                  f"{cost.n_c:,} demands, {C_PASSES} passes each; the medians (the linear "
                  f"export {LINEAR_REPS} times over the demands per pass)."]
    lines.append("")
    return "\n".join(lines)
