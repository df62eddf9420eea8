"""The nonlinear allocator over the whole actuator corpus: per member and setting, how
many results are uncertified, how far from the dense-grid optimum (and IPOPT) the weighted
ones end, and what one ``allocate`` call costs (median and slowest), in Python and in the
exported C."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..allocation import Allocator, Status
from ._c_driver import c_driver_ns_per_demand
from ._corpus_fits import fitted_corpus_models

__all__ = ["ABS_FLOOR", "REL_TOL", "SETTINGS", "CorpusBenchmark", "run_corpus_benchmark"]

#: The settings every member is allocated with: (label, Allocator keywords). The first
#: five are weighted on the full box (compared with the dense grid and IPOPT); the rate
#: limit is 0.3 bar per call, the calls in sequence (each one's box around the previous
#: demand's answer).
SETTINGS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("weights (1, 0.01)", {"weights": (1.0, 0.01)}),
    ("weights (1, 1)", {"weights": (1.0, 1.0)}),
    ("weights (1e-6, 1)", {"weights": (1e-6, 1.0)}),
    ("weights (1, 1e-6)", {"weights": (1.0, 1e-6)}),
    ("p_min 0", {"p_min": 0.0}),
    ("priority torque", {"priority": "torque"}),
    ("priority stiffness", {"priority": "stiffness"}),
    ("rate limit 0.3 bar", {"rate_limit": 0.3}),
)
#: Settings compared with the dense-grid reference (weighted, full box).
WEIGHTED = 5
#: "Worse than the reference": objective f > f_ref·(1 + REL_TOL) + ABS_FLOOR·max(w_τ, w_K)
#: (f in w_τ·(N·m)² + w_K·(N·m/rad)²; the floor is a 1e-6 N·m torque error at weight 1).
REL_TOL = 1e-9
ABS_FLOOR = 1e-12
#: A relative gap (f − f_ref)/f_ref is reported only where f_ref exceeds this
#: (objective units at weight 1): below it a relative figure compares rounding.
GAP_FLOOR = 1e-6
#: Noise added to the attainable demands: N(0, 6 N·m) on torque, N(0, 8 N·m/rad) on
#: stiffness (as issue 24's test).
NOISE = (6.0, 8.0)
#: Timed passes over each member's demands per setting (each call's figure: its least).
PY_PASSES = 2
#: Passes of the per-demand C driver.
C_PASSES = 5


@dataclass
class SettingRow:
    """One member × setting: the counts, gaps and Python call cost."""

    member: str
    setting: str
    n: int
    uncertified: int
    statuses: dict[str, int]
    median_us: float
    p99_us: float
    slowest_us: float
    deterministic: bool  # the timed passes returned the same pressures
    worse: int | None = None  # than the dense grid (weighted full box only)
    gap: float | None = None  # largest relative gap where f_ref > GAP_FLOOR
    reference_worse: int | None = None
    ipopt_m: int = 0
    ipopt_failed: int = 0
    worse_ipopt: int | None = None
    better_ipopt: int | None = None


@dataclass
class MemberC:
    """One member's exported C (default settings), demand by demand."""

    member: str
    n: int
    timer_ns: float
    median_ns: float
    p99_ns: float
    slowest_ns: float
    same_as_python: int  # demands whose pressures are bit for bit Python's


@dataclass
class CorpusBenchmark:
    """The corpus benchmark's results (:func:`run_corpus_benchmark`)."""

    n: int
    ipopt_per_setting: int
    rows: list[SettingRow] = field(default_factory=list)
    c: list[MemberC] = field(default_factory=list)
    python_cost: dict[str, tuple[float, float]] = field(default_factory=dict)
    seconds: float = 0.0

    def to_markdown(self) -> str:
        """The corpus section of the nonlinear benchmark's report (Markdown)."""
        return _markdown(self)


def corpus_demands(model: Any, n: int, seed: int, p_min: float = 0.4,
                   p_max: float = 6.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Attainable demands plus noise: θ uniform over the model's range, pressures uniform
    in the box, the model's τ and K there plus N(0, 6 N·m) and N(0, 8 N·m/rad).

    Returns
    -------
    (theta, tau_d, k_d) : tuple of ndarray
        rad, N·m, N·m/rad.
    """
    rng = np.random.default_rng(seed)
    lo, hi = model.theta_range
    th = rng.uniform(lo, hi, n)
    p = rng.uniform(p_min, p_max, (n, 2))
    tq = model.torque(th, p[:, 0], p[:, 1]) + rng.normal(0.0, NOISE[0], n)
    kk = model.stiffness(th, p[:, 0], p[:, 1]) + rng.normal(0.0, NOISE[1], n)
    return th, np.asarray(tq, float), np.asarray(kk, float)


def run_corpus_benchmark(n: int = 10_000, ipopt_per_setting: int = 20,
                         progress: bool = False, c_code: bool = True) -> CorpusBenchmark:
    """Every corpus member, fitted once, allocated by ``nonlinear`` on ``n`` demands under
    each of :data:`SETTINGS`, calls in sequence, each call timed.

    Parameters
    ----------
    n : int
        Demands per member (the same for every setting but ``p_min 0``, whose attainable
        demands come from its own box).
    ipopt_per_setting : int
        Demands per weighted setting also allocated by IPOPT (≈ 10 ms a call).
    progress : bool
        A tqdm progress bar on standard error.
    c_code : bool
        Time each member's C export demand by demand (where there is a C compiler).

    Returns
    -------
    CorpusBenchmark
    """
    from ..codegen import find_c_compiler

    start = time.perf_counter()
    models = fitted_corpus_models()
    do_c = c_code and find_c_compiler() is not None
    steps_per_member = len(SETTINGS) + 2 * WEIGHTED + int(do_c)
    bar = _progress(progress, len(models) * steps_per_member)
    out = CorpusBenchmark(n, ipopt_per_setting)
    all_times: dict[str, list[np.ndarray]] = {}
    for j, (name, model) in enumerate(models):
        base = corpus_demands(model, n, seed=100 + j)
        floor0 = corpus_demands(model, n, seed=200 + j, p_min=0.0)
        for k, (label, kw) in enumerate(SETTINGS):
            demands = floor0 if kw.get("p_min") == 0.0 else base
            alloc = Allocator(model, **kw)
            res, ns, same = _timed_sequence(alloc, *demands)
            row = _row(name, label, res, ns, same)
            bar.update(1)
            if k < WEIGHTED:
                _compare(row, alloc, model, kw, demands, res, ipopt_per_setting, bar)
            out.rows.append(row)
            all_times.setdefault(name, []).append(ns)
        if do_c:
            out.c.append(_c_member(name, model, base))
            bar.update(1)
    bar.close()
    for name, parts in all_times.items():
        t = np.concatenate(parts)
        out.python_cost[name] = (float(np.median(t)) / 1e3, float(t.max()) / 1e3)
    out.seconds = time.perf_counter() - start
    return out


class _NoBar:
    def update(self, k: int) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(on: bool, total: int) -> Any:
    """tqdm over the sweep's steps (a member's setting, reference or C run), or nothing."""
    if not on:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc="corpus benchmark", unit="step", leave=False)


def _timed_sequence(alloc: Allocator, th: np.ndarray, tq: np.ndarray, kk: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, bool]:
    """Every demand allocated in sequence by single ``allocate`` calls (Python floats, as a
    control loop passes them), :data:`PY_PASSES` times from the same start (``reset()``),
    each call timed by ``perf_counter_ns``.

    Returns
    -------
    (results, ns, same) : (ndarray, ndarray, bool)
        Per demand (p₁, p₂, torque error, stiffness error, status) from the first pass,
        each call's least time over the passes (ns), and whether every pass returned the
        same pressures.
    """
    thl, tql, kkl = th.tolist(), tq.tolist(), kk.tolist()
    n = len(thl)
    res = np.empty((n, 5))
    best = np.full(n, np.inf)
    same = True
    clock = time.perf_counter_ns
    for k in range(PY_PASSES):
        alloc.reset()
        times = np.empty(n)
        p = np.empty((n, 2))
        allocate = alloc.allocate
        for i in range(n):
            t0 = clock()
            r = allocate(thl[i], tql[i], kkl[i])
            t1 = clock()
            times[i] = t1 - t0
            p[i, 0], p[i, 1] = r.p1, r.p2
            if k == 0:
                res[i] = (r.p1, r.p2, r.torque_error, r.stiffness_error, int(r.status))
        np.minimum(best, times, out=best)
        same = same and bool(np.array_equal(p, res[:, :2]))
    return res, best, same


def _row(name: str, label: str, res: np.ndarray, ns: np.ndarray, same: bool) -> SettingRow:
    status = res[:, 4].astype(int)
    statuses = {s.name: int(np.sum(status == s)) for s in Status if np.any(status == s)}
    return SettingRow(name, label, status.size, int(np.sum(status == Status.ITERATION_LIMIT)),
                      statuses, float(np.median(ns)) / 1e3, float(np.quantile(ns, 0.99)) / 1e3,
                      float(ns.max()) / 1e3, same)


def _compare(row: SettingRow, alloc: Allocator, model: Any, kw: dict[str, Any],
             demands: tuple[np.ndarray, ...], res: np.ndarray, m_ipopt: int, bar: Any) -> None:
    """Fill ``row``'s comparison with the dense grid (every demand) and IPOPT (the first
    ``m_ipopt``), by the weighted objective."""
    from ..allocation.reference import dense_grid_optimum

    th, tq, kk = demands
    wt, wk = alloc.settings.weights
    f = wt * res[:, 2] ** 2 + wk * res[:, 3] ** 2
    _, _, f_ref = dense_grid_optimum(alloc, th, tq, kk)
    floor = ABS_FLOOR * max(wt, wk)
    row.worse = int(np.sum(f > f_ref * (1 + REL_TOL) + floor))
    big = f_ref > GAP_FLOOR * max(wt, wk)
    row.gap = float(((f[big] - f_ref[big]) / f_ref[big]).max()) if np.any(big) else 0.0
    row.reference_worse = int(np.sum(f_ref > f * (1 + REL_TOL) + floor))
    bar.update(1)
    m = min(m_ipopt, th.size)
    row.ipopt_m = m
    if m == 0:
        bar.update(1)
        return
    ri = Allocator(model, method="ipopt", **kw).allocate_batch(th[:m], tq[:m], kk[:m])
    fi = wt * ri.torque_error ** 2 + wk * ri.stiffness_error ** 2
    ok = ri.status != Status.FAILED
    row.ipopt_failed = int(np.sum(~ok))
    row.worse_ipopt = int(np.sum(f[:m][ok] > fi[ok] * (1 + REL_TOL) + floor))
    row.better_ipopt = int(np.sum(fi[ok] > f[:m][ok] * (1 + 1e-6) + floor))
    bar.update(1)


def _c_member(name: str, model: Any, demands: tuple[np.ndarray, ...]) -> MemberC:
    """The member's C export (default settings) timed demand by demand, and its pressures
    against the Python batch's on the same demands."""
    alloc = Allocator(model)
    timer, ns, pc = c_driver_ns_per_demand(model, demands, passes=C_PASSES,
                                           settings=alloc.settings)
    th, tq, kk = demands
    py = alloc.allocate_batch(th, tq, kk)
    same = int(np.sum((pc[:, 0] == py.p1) & (pc[:, 1] == py.p2)))
    return MemberC(name, ns.size, timer, float(np.median(ns)), float(np.quantile(ns, 0.99)),
                   float(ns.max()), same)


def _num(v: float | None, spec: str) -> str:
    return "" if v is None else format(v, spec)


def _markdown(b: CorpusBenchmark) -> str:
    members = list(dict.fromkeys(r.member for r in b.rows))
    total = sum(r.n for r in b.rows)
    unc = sum(r.uncertified for r in b.rows)
    weighted = [r for r in b.rows if r.worse is not None]
    worse = sum(r.worse or 0 for r in weighted)
    worst = max((r.gap or 0.0 for r in weighted), default=0.0)
    ip = [r for r in weighted if r.ipopt_m]
    lines = [
        "## The actuator corpus",
        "",
        f"Every member of `recopt.plant.actuator_corpus()` ({len(members)}), measured on its "
        "rig protocol and fitted once (`fit(tm, pressure_model=\"spline\")`); "
        f"{b.n:,} demands per member and setting: attainable ones (θ uniform over the "
        "range, pressures uniform in the box → the model's τ and K) plus noise "
        f"N(0, {NOISE[0]:g} N·m) and N(0, {NOISE[1]:g} N·m/rad) (for `p_min 0` drawn from "
        "its own box). `nonlinear` allocates them in sequence by single `allocate` calls "
        "(the rate limit's box around the previous demand's answer).",
        "",
        f"- **Uncertified** (`ITERATION_LIMIT`): **{unc}** of {total:,} results "
        f"({unc / max(total, 1) * 1e4:.2g} in 10⁴).",
        f"- **Against the dense grid** (201 × 201 + L-BFGS-B, the five weighted full-box "
        f"settings): worse than {REL_TOL:g} relative + {ABS_FLOOR:g}·max(w_τ, w_K) absolute "
        f"on **{worse}** of {sum(r.n for r in weighted):,}; largest relative gap where the "
        f"optimum exceeds {GAP_FLOOR:g}·max(w_τ, w_K): {worst:.2g}.",
    ]
    if ip:
        lines.append(
            f"- **Against IPOPT** (the first {b.ipopt_per_setting} demands of each weighted "
            f"setting, {sum(r.ipopt_m for r in ip):,} in all; IPOPT failed on "
            f"{sum(r.ipopt_failed for r in ip)}): worse on "
            f"**{sum(r.worse_ipopt or 0 for r in ip)}**, better by more than 1e-6 relative "
            f"on {sum(r.better_ipopt or 0 for r in ip)}.")
    if not all(r.deterministic for r in b.rows):
        lines.append("- **Not deterministic**: a timed pass returned other pressures on "
                     + ", ".join(f"{r.member}/{r.setting}" for r in b.rows
                                 if not r.deterministic) + ".")
    lines += [
        "",
        "Per call: each `allocate` call timed by `perf_counter_ns` (model evaluation, "
        f"checks and result object included), {PY_PASSES} passes over the demands from the "
        "same start, each call's least time; median, 99th percentile and slowest over the "
        "demands. \"ref worse\": demands where the dense grid is the worse one.",
        "",
        "| member | setting | uncertified | worse than grid | worst rel. gap | ref worse "
        "| worse than IPOPT | median µs | p99 µs | slowest µs | statuses |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in b.rows:
        ipopt = "" if r.worse_ipopt is None else f"{r.worse_ipopt} of {r.ipopt_m - r.ipopt_failed}"
        st = ", ".join(f"{k.lower()} {v}" for k, v in r.statuses.items())
        lines.append(f"| {r.member} | {r.setting} | {r.uncertified} | {_num(r.worse, 'd')} | "
                     f"{_num(r.gap, '.2g')} | {_num(r.reference_worse, 'd')} | {ipopt} | "
                     f"{r.median_us:.1f} | {r.p99_us:.1f} | {r.slowest_us:.0f} | {st} |")
    if b.c:
        timer = min(c.timer_ns for c in b.c)
        lines += [
            "",
            "### The C export, demand by demand",
            "",
            "Each member's export (default settings, double) in a C program of its own "
            f"(-O2): the clock read around every call, each demand in {C_PASSES} passes, its "
            f"least time; each figure includes one clock read (≈ {timer:.0f} ns here). "
            "\"= Python\": demands whose pressures are bit for bit the Python batch's.",
            "",
            "| member | demands | median ns | p99 ns | slowest ns | = Python |",
            "|---|---:|---:|---:|---:|---:|",
        ]
        for c in b.c:
            lines.append(f"| {c.member} | {c.n:,} | {c.median_ns:.0f} | {c.p99_ns:.0f} | "
                         f"{c.slowest_ns:.0f} | {c.same_as_python:,} of {c.n:,} |")
    lines += ["", f"The corpus sweep took {b.seconds / 60:.1f} min.", ""]
    return "\n".join(lines)
