"""The allocation benchmark: every method on the same demands, side by side in one process.

Per method: median and 99th-percentile wall time per :meth:`Allocator.allocate` call
(model evaluation, checks and result object included), batch throughput of
:meth:`Allocator.allocate_batch`, and accuracy against ``exact`` on the same demands —
largest pressure difference, largest objective gap, largest bound violation — and, on the
unreachable demands, the RMS torque and stiffness errors each method leaves.

Two models: the virtual sREC fitted on the virtual rig (well conditioned everywhere), and
a "turning-point" variant whose α polynomials have a minimum mid-range, so that E is
singular there and nearly singular around it.
"""

from __future__ import annotations

import functools
import os
import platform
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .allocation import DEFAULT_WEIGHTS, Allocator, Kind, Status
from .allocation.kernels.box_qp import solve_weighted
from .allocation.kernels.linear_model import horner6
from .model import ModelLike, RECModel

__all__ = ["BenchResult", "MethodResult", "demand_set", "run_benchmark", "turning_point_model"]

ALL_METHODS: tuple[str, ...] = ("exact", "compiled", "osqp", "casadi", "cvxpy", "inverse",
                                "inverse_clip", "delta_pressure", "lookup")
#: Methods whose scalar path is a Python loop around a solver (fewer calls are timed).
SLOW_METHODS = frozenset({"cvxpy"})


@dataclass
class MethodResult:
    """One method's numbers (times in µs, rates in allocations/s, pressures in bar).

    ``max_dp_bar`` is measured on the fitted model's demands (where the optimum is unique),
    ``max_objective_gap`` — (f − f_exact)/(1 + f_exact) — on both models' demands, the
    RMS errors on the same ``n_slow/2`` unreachable-or-not demands of the fitted model for
    every method (over the unreachable ones among them). ``failed`` counts the timed calls
    whose solver failed (status FAILED); they are left out of the accuracy columns.
    """

    method: str
    calls: int
    median_us: float
    p99_us: float
    batch_per_s: float
    batch_size: int
    max_dp_bar: float
    max_objective_gap: float
    max_violation_bar: float
    unreachable_torque_rms_nm: float
    unreachable_stiffness_rms_nm_per_rad: float
    failed: int = 0


@dataclass
class BenchResult:
    """All methods' results and the run's context."""

    results: list[MethodResult]
    machine: dict[str, str]
    settings: dict[str, Any] = field(default_factory=dict)

    def by_method(self) -> dict[str, MethodResult]:
        """The results keyed by method name."""
        return {r.method: r for r in self.results}

    def ratios(self) -> dict[str, float]:
        """Median time per call of each method over that of ``exact``."""
        ref = self.by_method()["exact"].median_us
        return {r.method: r.median_us / ref for r in self.results}

    def as_dict(self) -> dict[str, Any]:
        """Machine, settings, per-method results and ratios as JSON-ready dicts."""
        return {"machine": self.machine, "settings": self.settings,
                "results": [asdict(r) for r in self.results], "ratios": self.ratios()}

    def to_markdown(self) -> str:
        """The results as a markdown table, with the machine and the ratios."""
        rat = self.ratios()
        lines = [
            "| method | median µs/call | p99 µs/call | × exact | batch allocs/s | max Δp vs exact,"
            " fitted model [bar] | max objective gap vs exact | max bound violation [bar] | "
            "τ RMS error, unreachable [N·m] | K RMS error, unreachable [N·m/rad] | failed |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for r in self.results:
            lines.append(
                f"| `{r.method}` | {r.median_us:.2f} | {r.p99_us:.2f} | {rat[r.method]:.1f} | "
                f"{_si(r.batch_per_s)} | {r.max_dp_bar:.1e} | {r.max_objective_gap:.1e} | "
                f"{r.max_violation_bar:.2g} | {r.unreachable_torque_rms_nm:.2f} | "
                f"{r.unreachable_stiffness_rms_nm_per_rad:.2f} | {r.failed} |")
        m = self.machine
        lines.append("")
        if "bare_kernel_per_s" in self.settings:
            st = self.settings
            lines.append(f"Batch at the limit: `allocate_batch` (exact, `out=` reused) "
                         f"{_si(st['exact_batch_reused_per_s'])} allocations/s = "
                         f"{st['batch_vs_bare']:.2f}× the bare kernel (Horner + closed form, "
                         f"writing p₁, p₂ only) {_si(st['bare_kernel_per_s'])}/s on the same "
                         f"demands in the same process; with fresh result arrays "
                         f"{_si(st['exact_batch_fresh_per_s'])}/s.")
            lines.append("")
        if "c_driver_ns_per_call" in self.settings:
            lines.append(f"C driver (`recopt_allocate` in a C program, -O2, same demands): "
                         f"{self.settings['c_driver_ns_per_call']} ns per call.")
            lines.append("")
        lines.append(f"Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, "
                     f"numpy {m['numpy']}, numba {m['numba']}; {m['date']}. "
                     f"Settings: {self.settings}.")
        return "\n".join(lines)


def _si(x: float) -> str:
    for unit, scale in (("G", 1e9), ("M", 1e6), ("k", 1e3)):
        if x >= scale:
            return f"{x / scale:.2f} {unit}"
    return f"{x:.0f}"


def turning_point_model(model: RECModel) -> RECModel:
    """``model`` with α₁, α₂ replaced by parabolas in the scaled angle (minimum at x = 0).

    Both α′ vanish mid-range, so the stiffness row of E is zero there: E is singular at
    the middle angle and nearly singular around it — the case of a fitted α with a turning
    point inside the range.
    """
    a1 = float(np.polynomial.polynomial.polyval(0.0, model.alpha[0]))
    a2 = float(np.polynomial.polynomial.polyval(0.0, model.alpha[1]))
    return RECModel([a1, 0.0, 0.15 * a1], [a2, 0.0, 0.12 * a2], *model.beta, model.theta_range,
                    center=model.center, scale=model.scale, passive=model.passive,
                    extrapolation=model.extrapolation, metadata={"variant": "turning point"})


def demand_set(model: ModelLike, n: int, seed: int = 0, p_min: float = 0.4,
               p_max: float = 6.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Angles (rad), torques (N·m), stiffnesses (N·m/rad) and a reachable mask.

    Half reachable (the model's τ and K at pressures in the box, a fifth of them at
    corners or edges), half unreachable (beyond the attainable set in torque, stiffness
    or both). Either model family.
    """
    rng = np.random.default_rng(seed)
    lo, hi = model.theta_range
    theta = rng.uniform(lo, hi, n)
    p = rng.uniform(p_min, p_max, (n, 2))
    edge = rng.random(n) < 0.2
    p[edge, 0] = rng.choice([p_min, p_max], int(edge.sum()))
    if model.pressure_model == "linear":
        E, r = model.matrices(theta)
        y = np.einsum("nij,nj->ni", E, p) + r
    else:  # E and r depend on p: the model's own torque and stiffness
        y = np.stack([model.torque(theta, p[:, 0], p[:, 1]),
                      model.stiffness(theta, p[:, 0], p[:, 1])], -1)
    reachable = rng.random(n) < 0.5
    # unreachable: push the demand far out along a random direction
    angle = rng.uniform(0, 2 * np.pi, n)
    far = y + np.stack([25.0 * np.cos(angle), 40.0 * np.sin(angle)], -1)
    y = np.where(reachable[:, None], y, far)
    return theta, y[:, 0], y[:, 1], reachable


def _machine() -> dict[str, str]:
    import numba

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu": cpu, "cores": str(os.cpu_count()), "python": platform.python_version(),
            "numpy": np.__version__, "numba": numba.__version__,
            "date": time.strftime("%Y-%m-%d")}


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

    from .codegen import find_c_compiler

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
            batch_rate = _rate(functools.partial(allocs[0].allocate_batch, bth, btq, bkk,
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
    return BenchResult(results, _machine(), settings)


def _rate(run: Any, n: int, repeats: int = 5) -> float:
    """Median allocations per second of ``run()`` over ``repeats`` runs of n."""
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()
        rates.append(n / (time.perf_counter() - t0))
    return float(np.median(rates))


def _bare_loop(coef, center, scale, wt, wk, p_min, p_max, theta, tau_d, k_d, p1, p2):
    """The bare kernel: Horner on the E/r tables and the weighted closed form, writing
    p₁ and p₂ only — no checks, statuses, bounds or achieved values."""
    for n in range(theta.shape[0]):
        e = horner6(coef, (theta[n] - center) / scale)
        q1, q2, _ = solve_weighted(e[0], e[1], e[2], e[3], tau_d[n] - e[4], k_d[n] - e[5],
                                   wt, wk, p_min, p_max, p_min, p_max)
        p1[n] = q1
        p2[n] = q2


def bare_kernel() -> Any:
    """:func:`_bare_loop` compiled with the pipeline's compiler settings, calling the very
    Horner and closed-form functions the pipeline compiles."""
    from .allocation._jit import compile_function, compiled, rebind

    # the same names as in _bare_loop's module, bound to their compiled versions
    namespace = {"__name__": __name__,  # (numba's cache rebuilds a function's module by it)
                 "horner6": compiled(horner6), "solve_weighted": compiled(solve_weighted)}
    return compile_function(rebind(_bare_loop, namespace))


def _batch_at_the_limit(alloc: Allocator, model: RECModel, th: np.ndarray, tq: np.ndarray,
                        kk: np.ndarray, reused_rate: float) -> dict[str, float]:
    """The batch's rate beside the bare kernel's, same demands, same process."""
    bare = bare_kernel()
    coef = np.ascontiguousarray(model.matrix_coefficients)
    p1, p2 = np.empty(th.size), np.empty(th.size)
    args = (coef, model.center, model.scale, *alloc.settings.weights, alloc.settings.p_min,
            alloc.settings.p_max, th, tq, kk, p1, p2)
    bare(*args)  # compile
    bare_rate = _rate(functools.partial(bare, *args), th.size)
    fresh_rate = _rate(functools.partial(alloc.allocate_batch, th, tq, kk), th.size)
    return {"bare_kernel_per_s": round(bare_rate), "exact_batch_fresh_per_s": round(fresh_rate),
            "exact_batch_reused_per_s": round(reused_rate),
            "batch_vs_bare": round(reused_rate / bare_rate, 3)}


_C_DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
@INCLUDES@
static const @R@ TH[] = {@TH@};
static const @R@ TQ[] = {@TQ@};
static const @R@ KK[] = {@KK@};
static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e9 + t.tv_nsec;
}
int main(void) {
    const int n = (int)(sizeof TH / sizeof TH[0]), passes = @PASSES@;
    double sum = 0.0, t0;
    int i, k, pass;
@WARMUP@
    for (pass = 0; pass < passes; ++pass) {
@PASS@
        printf("\n");
    }
    fprintf(stderr, "%.17g\n", sum);
    return 0;
}
"""

#: Timed passes of every export in :func:`c_drivers_ns_per_call` (its figure: their median).
C_PASSES = 31
#: The C driver's code per export P, each pass timing reps passes over the demands.
_C_TIMED = r"""        t0 = now();
        for (k = 0; k < @REPS@; ++k)
            for (i = 0; i < n; ++i) { @P@_allocate(TH[i], TQ[i], KK[i], &a_@P@); sum += a_@P@.p1; }
        printf("%.3f ", (now() - t0) / ((double)@REPS@ * n));"""


def c_drivers_ns_per_call(models: dict[str, ModelLike], demands: tuple,
                          reps: dict[str, int] | None = None, passes: int = C_PASSES,
                          precision: str = "double") -> dict[str, float]:
    """ns per ``<prefix>_allocate`` call of each model's export, side by side: one C program
    (-O2) holds every export and times them in turn, pass after pass, on ``demands``; each
    one's figure is its median over the passes, so that a slower spell of the machine
    affects all of them alike and not the one it happens to fall on.

    The driver (timing with clock_gettime) is the benchmark's, not part of the exported API.

    Parameters
    ----------
    models : dict
        Name → model to export (default settings).
    demands : tuple
        (θ rad, τ_d N·m, K_d N·m/rad, ...) arrays.
    reps : dict, optional
        Name → passes over the demands timed together in one pass (default 1; more for a
        fast export, so that a pass lasts long enough to time).
    passes : int
        Passes of every export.
    precision : {"double", "single"}
        The exports' C type (the demands are written in it).

    Returns
    -------
    dict
        Name → median nanoseconds per call.
    """
    import subprocess
    import tempfile
    from pathlib import Path

    from .codegen import export_c, find_c_compiler

    cc = find_c_compiler()
    th, tq, kk, _ = demands
    names = list(models)
    prefixes = [f"recopt{j}" for j in range(len(names))]
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        for name, prefix in zip(names, prefixes):
            export_c(models[name], Allocator(models[name]).settings, t, prefix=prefix,
                     precision=precision)

        def fmt(values: np.ndarray) -> str:
            if precision == "double":
                return ", ".join(repr(float(v)) for v in values)
            return ", ".join(f"{float(np.float32(v))!r}f" for v in values)

        warmup = "\n".join(f"    {p}_allocation a_{p};\n    for (i = 0; i < n; ++i) "
                           f"{{ {p}_allocate(TH[i], TQ[i], KK[i], &a_{p}); sum += a_{p}.p1; }}"
                           for p in prefixes)
        timed = "\n".join(_C_TIMED.replace("@P@", p)
                          .replace("@REPS@", str((reps or {}).get(name, 1)))
                          for name, p in zip(names, prefixes))
        includes = "".join(f'#include "{p}.h"\n' for p in prefixes)
        src = (_C_DRIVER.replace("@INCLUDES@", includes)
               .replace("@TH@", fmt(th)).replace("@TQ@", fmt(tq)).replace("@KK@", fmt(kk))
               .replace("@PASSES@", str(passes)).replace("@WARMUP@", warmup)
               .replace("@PASS@", timed)
               .replace("@R@", "double" if precision == "double" else "float"))
        (t / "bench.c").write_text(src, encoding="utf-8")
        exe = t / "bench"
        subprocess.run([str(cc), "-std=c99", "-O2", "-ffp-contract=off", "-o", str(exe),
                        str(t / "bench.c"), *(str(t / f"{p}.c") for p in prefixes), "-lm"],
                       check=True, capture_output=True)
        out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    times = np.array([[float(x) for x in line.split()] for line in out.splitlines()])
    return {name: float(np.median(times[:, j])) for j, name in enumerate(names)}


def c_driver_ns_per_call(model: ModelLike, demands: tuple, reps: int = 20,
                         precision: str = "double") -> float:
    """ns per ``recopt_allocate`` call of one model's export in a C program compiled with
    -O2, on ``demands``: :func:`c_drivers_ns_per_call` with this model alone, ``reps``
    passes over the demands per timed pass."""
    return c_drivers_ns_per_call({"model": model}, demands, {"model": reps},
                                 precision=precision)["model"]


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


def plant_tracking(plant: Any, model: ModelLike, n: int = 10_000, seed: int = 0,
                   p_min: float = 0.4, p_max: float = 6.0,
                   errors: dict[str, np.ndarray] | None = None) -> dict[str, float]:
    """How well allocating with ``model`` serves the real plant, judged by the plant.

    Demands are drawn from the plant's own attainable set: random in-box pressures and
    angles give the plant's true (static, friction-free) τ and K; the model's default
    allocator (``exact`` for a linear model, ``nonlinear`` for a spline one) allocates
    them, and the plant's torque and stiffness at the allocated pressures are compared
    with the demand.

    Parameters
    ----------
    plant : Plant
        The ground truth (``joint_torque``, ``joint_stiffness``).
    model : ModelLike
        The fitted model.
    n : int
        Number of demands.
    seed : int
        Seed of the demands.
    p_min, p_max : float
        The box, bar.
    errors : dict, optional
        Filled with the arrays ``torque_error`` (N·m) and ``stiffness_error`` (N·m/rad).

    Returns
    -------
    dict
        ``torque_rms``, ``torque_p95``, ``torque_max`` (N·m); ``stiffness_rms``,
        ``stiffness_p95`` (N·m/rad); ``stiffness_range`` (N·m/rad, of the demands) and
        ``stiffness_rms_pct`` (RMS in % of that range); ``feasible`` (fraction the model
        calls FEASIBLE).
    """
    rng = np.random.default_rng(seed)
    lo, hi = model.theta_range
    th = rng.uniform(lo, hi, n)
    p = rng.uniform(p_min, p_max, (n, 2))
    tau = np.asarray(plant.joint_torque(th, p[:, 0], p[:, 1]))
    k = np.asarray(plant.joint_stiffness(th, p[:, 0], p[:, 1]))
    res = Allocator(model, p_min=p_min, p_max=p_max).allocate_batch(th, tau, k)
    et = np.asarray(plant.joint_torque(th, res.p1, res.p2)) - tau
    ek = np.asarray(plant.joint_stiffness(th, res.p1, res.p2)) - k
    k_range = float(np.ptp(k))
    rms_k = float(np.sqrt(np.mean(ek ** 2)))
    if errors is not None:
        errors["torque_error"], errors["stiffness_error"] = et, ek
    return {"torque_rms": float(np.sqrt(np.mean(et ** 2))),
            "torque_p95": float(np.percentile(np.abs(et), 95)),
            "torque_max": float(np.max(np.abs(et))),
            "stiffness_rms": rms_k, "stiffness_p95": float(np.percentile(np.abs(ek), 95)),
            "stiffness_range": k_range, "stiffness_rms_pct": 100.0 * rms_k / k_range,
            "feasible": float(np.mean(res.status == Status.FEASIBLE))}


def _per_call(alloc: Allocator, th: np.ndarray, tq: np.ndarray, kk: np.ndarray,
              repeats: int = 5) -> float:
    """Median over passes of the mean time of one Python ``allocate`` call, s."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for i in range(th.size):
            alloc.allocate(th[i], tq[i], kk[i])
        times.append((time.perf_counter() - t0) / th.size)
    return float(np.median(times))


def _per_demand_batch(alloc: Allocator, th: np.ndarray, tq: np.ndarray, kk: np.ndarray,
                      repeats: int = 5) -> float:
    """Median over passes of the batch time per demand, s."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        alloc.allocate_batch(th, tq, kk)
        times.append((time.perf_counter() - t0) / th.size)
    return float(np.median(times))


def run_nonlinear_benchmark(n: int = 10_000, quick: bool = False) -> str:
    """The muscle-pair benchmark: accuracy judged by the plant, optimality of ``nonlinear``
    against the dense-grid reference and IPOPT, and the cost of ``nonlinear`` beside the
    linear ``exact`` and IPOPT (Python call, batch, C call) — one process, same demands.

    Parameters
    ----------
    n : int
        Benchmark demands (IPOPT runs on the first 200 only, ≈ 30 ms a call).
    quick : bool
        Noted in the report's first line (a smaller ``n``).

    Returns
    -------
    str
        The report in Markdown.
    """
    from .allocation.reference import dense_grid_optimum
    from .codegen import find_c_compiler
    from .model import fit
    from .plant import VirtualRig, pam_rig_protocol, virtual_muscle_pair

    plant = virtual_muscle_pair()
    tm = VirtualRig(plant, pam_rig_protocol(), seed=0).measure().torque_map
    linear = fit(tm)
    spline = fit(tm, pressure_model="spline")
    exact, nonlinear = Allocator(linear), Allocator(spline)
    ipopt = Allocator(spline, method="ipopt")
    th, tq, kk, _ = demand_set(spline, n, seed=1)

    # optimality: against the dense grid + L-BFGS-B, and against IPOPT
    res = nonlinear.allocate_batch(th, tq, kk)
    _, _, f_ref = dense_grid_optimum(nonlinear, th, tq, kk)
    wt, wk = nonlinear.settings.weights
    f = wt * res.torque_error ** 2 + wk * res.stiffness_error ** 2
    gap = (f - f_ref) / (f_ref + 1e-12)
    worse = int(np.sum(f > f_ref * (1 + 1e-9) + 1e-12))
    big = f_ref > 1e-6  # where a relative gap means something
    gap_big = float(gap[big].max()) if np.any(big) else 0.0
    m = min(200, n)
    ri = ipopt.allocate_batch(th[:m], tq[:m], kk[:m])
    fi = wt * ri.torque_error ** 2 + wk * ri.stiffness_error ** 2
    ok = ri.status != Status.FAILED
    worse_ipopt = int(np.sum(f[:m][ok] > fi[ok] * (1 + 1e-9) + 1e-12))
    better_ipopt = int(np.sum(fi[ok] > f[:m][ok] * (1 + 1e-6) + 1e-9))
    statuses = {s.name: int(np.sum(res.status == s)) for s in Status
                if np.any(res.status == s)}

    # cost, side by side on the same demands
    k = min(2000, n)
    cost = {"exact (linear model)": _per_call(exact, th[:k], tq[:k], kk[:k]),
            "nonlinear (spline model)": _per_call(nonlinear, th[:k], tq[:k], kk[:k]),
            "ipopt (spline model)": _per_call(ipopt, th[:50], tq[:50], kk[:50], repeats=1)}
    batch = {"exact (linear model)": _per_demand_batch(exact, th, tq, kk),
             "nonlinear (spline model)": _per_demand_batch(nonlinear, th, tq, kk)}
    c_ns: dict[str, float] = {}
    n_c = min(4000, n)  # demands the C drivers run
    linear_reps = 10  # the linear export is fast: ten sweeps of the demands per pass
    if find_c_compiler() is not None:  # the exported C of each, in a C driver (-O2)
        c_ns = c_drivers_ns_per_call({"exact (linear model)": linear,
                                      "nonlinear (spline model)": spline},
                                     (th[:n_c], tq[:n_c], kk[:n_c], None),
                                     {"exact (linear model)": linear_reps})

    # accuracy, judged by the plant
    track = {name: plant_tracking(plant, mdl, n=n, seed=2)
             for name, mdl in (("linear", linear), ("spline", spline))}

    mach = _machine()
    base = cost["exact (linear model)"]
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
        f"+ 1e-12 absolute on **{worse}** of {n:,} demands (largest relative gap where the "
        f"optimum exceeds 1e-6: {gap_big:.2g}; the reference is itself worse on "
        f"{int(np.sum(gap < -1e-9))}).",
        f"- Against IPOPT (first {m} demands; IPOPT failed on {int(np.sum(~ok))}): worse on "
        f"{worse_ipopt}, better by more than 1e-6 relative on {better_ipopt}.",
        f"- Statuses: {statuses}.",
        "",
        "## Cost",
        "",
        "| method | µs per Python call | × exact | µs per demand in a batch | ns per C call |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, t in cost.items():
        b = batch.get(name)
        c = c_ns.get(name)
        lines.append(f"| {name} | {t * 1e6:.2f} | {t / base:.1f} | "
                     f"{'' if b is None else f'{b * 1e6:.2f}'} | "
                     f"{'' if c is None else f'{c:.0f}'} |")
    if c_ns:
        lines += ["", "C: both exports in one C program (-O2), timed in turn on the first "
                  f"{n_c:,} demands, {C_PASSES} passes each; the medians (the linear "
                  f"export {linear_reps} times over the demands per pass)."]
    lines.append("")
    return "\n".join(lines)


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

    from .codegen import find_c_compiler
    from .model import fit
    from .plant import VirtualRig, virtual_srec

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
    m = _machine()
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
