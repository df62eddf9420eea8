"""The spline fit's cross-validated knots, judged by each corpus plant's truth, and what
choosing them costs.

    python benchmarks/bench_knots.py            # every member × every count (~3 min)
    python benchmarks/bench_knots.py --quick    # two members, fewer counts (~40 s)

Per member of ``recopt.plant.actuator_corpus()`` (measured by ``VirtualRig(plant,
protocol, seed=0)``):

1. the default fit (knots by leave-one-angle-out cross-validation) and the fit with every
   fixed count it may choose from (``knot_bounds``), each judged by the plant's own torque
   and stiffness on a dense grid (41 angles × 25 × 25 pressures over the protocol's box);
2. what the other held-out sets would have chosen, by the same hat-matrix formula on the
   plain penalised fit (every count): one pressure level out, and one sweep out (fit on the
   up sweep, predict the down sweep, and back);
3. the reported validation error (the model's own, its active set held) against refitting
   the real (monotone, robust) fit with each staircase left out, at the chosen knots;
4. the default fit's CPU time against the fit before this change (``main``'s merge base,
   exported by ``git archive``, timed in child processes with one BLAS thread,
   alternating), on every member and on ``virtual_muscle_pair()`` with
   ``pam_rig_protocol()``.

Writes ``benchmarks/results/knots.md``.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy: see tests/corpus.py

import numpy as np

import recopt
from recopt._atomic import write_text
from recopt.bench import machine_info
from recopt.bench._knots import KnotCheck, check_knots, refitted_validation_error
from recopt.model._knot_choice import knot_bounds
from recopt.model._spline_basis import (
    SMOOTHING,
    design_matrix,
    full_knot_vectors,
    quantile_knots,
    smoothness_rows,
)
from recopt.plant import actuator_corpus

RESULTS = Path(__file__).resolve().parent / "results"
REPO = Path(__file__).resolve().parent.parent
#: Timing: child processes per checkout (alternating) and fits per process.
ROUNDS, REPEATS = 3, 5

_TIMER = r"""
import sys, time, recopt
print(recopt.__file__)
paths = sys.argv[1:]
for path in paths:
    tm = recopt.TorqueMap.from_csv(path)
    model = recopt.fit(tm, pressure_model="spline")
    knots = model.fit_report.interior_knots
    cpu, given = [], []
    for _ in range(REPEATS):
        c = time.process_time()
        recopt.fit(tm, pressure_model="spline")
        cpu.append(time.process_time() - c)
        c = time.process_time()
        recopt.fit(tm, pressure_model="spline", knots=knots)
        given.append(time.process_time() - c)
    print(path, min(cpu), min(given))
"""


def _maps(names: list[str] | None) -> dict[str, tuple[object, recopt.TorqueMap]]:
    out = {}
    for m in actuator_corpus():
        if names is None or m.name in names:
            out[m.name] = (m, recopt.VirtualRig(m.plant, m.protocol, seed=0).measure()
                           .torque_map)
    return out


def _counts(tm: recopt.TorqueMap) -> tuple[int, int]:
    avg = tm.averaged()
    return (min(avg.distinct(c)[0].size for c in (1, 2)),
            min(avg.distinct(c)[1].size for c in (1, 2)))


# -- the other held-out sets, by the hat-matrix formula on the plain penalised fit --------
def _other_scores(tm: recopt.TorqueMap, counts: list[tuple[int, int]]
                  ) -> dict[str, dict[tuple[int, int], float]]:
    """Per scheme ("pressure level", "sweep"), the RMS held-out torque error (N·m) of the
    plain penalised fit with each count."""
    avg = tm.averaged()
    lo, hi = tm.theta_range
    p_hi = float(avg.pressure.max())
    all_t = np.concatenate([avg.theta[avg.rows(c)] for c in (1, 2)])
    all_p = np.concatenate([avg.pressure[avg.rows(c)] for c in (1, 2)])
    out: dict[str, dict[tuple[int, int], float]] = {"pressure level": {}, "sweep": {}}
    for k in counts:
        tt, tp, p_top = full_knot_vectors(quantile_knots(all_t, k[0]),
                                          quantile_knots(all_p, k[1]), lo, hi, 0.0, p_hi)
        nb_t, nb_p = tt.size - 4, tp.size - 4
        level_sq = level_n = sweep_sq = sweep_n = 0.0
        for c in (1, 2):
            rows = avg.rows(c)
            th, p, y = avg.theta[rows], avg.pressure[rows], avg.torque[rows]
            A = design_matrix(th, p, tt, tp, (lo, hi), p_top)
            pen = smoothness_rows(nb_t, nb_p, th.size)
            G = A.T @ A + pen.T @ pen
            g_inv = np.linalg.inv(G)
            r = y - A @ (g_inv @ (A.T @ y))
            for lv in np.unique(p)[1:-1]:
                s = np.flatnonzero(p == lv)
                h = A[s] @ g_inv @ A[s].T
                e = np.linalg.solve(np.eye(s.size) - h, r[s])
                level_sq, level_n = level_sq + float(e @ e), level_n + s.size
            # one sweep out: fit the up sweep's captures, predict the down sweep's
            sel = tm.chamber == c
            for train, test in (("up", "down"), ("down", "up")):
                a = sel & (np.asarray(tm.sweep) == train)
                b = sel & (np.asarray(tm.sweep) == test)
                A_a = design_matrix(tm.theta[a], tm.pressure[a], tt, tp, (lo, hi), p_top)
                pen_a = math.sqrt(SMOOTHING * int(a.sum())) * pen / math.sqrt(
                    SMOOTHING * th.size)
                coef = np.linalg.solve(A_a.T @ A_a + pen_a.T @ pen_a, A_a.T @ tm.torque[a])
                e = tm.torque[b] - design_matrix(tm.theta[b], tm.pressure[b], tt, tp,
                                                 (lo, hi), p_top) @ coef
                sweep_sq, sweep_n = sweep_sq + float(e @ e), sweep_n + e.size
        out["pressure level"][k] = math.sqrt(level_sq / level_n)
        out["sweep"][k] = math.sqrt(sweep_sq / sweep_n)
    return out


def _plain_score(tm: recopt.TorqueMap, counts: tuple[int, int]) -> float:
    """The plain penalised fit's leave-one-angle-out error (N·m) with these counts, as the
    cross-validation scores a candidate."""
    model = recopt.fit(tm, pressure_model="spline", knots=counts, monotone=False)
    return model.fit_report.knot_choice.validation_rmse


# -- timing ---------------------------------------------------------------------------------
def _time_fits(maps: dict[str, recopt.TorqueMap]) -> dict[str, dict[str, float]]:
    """CPU ms of the default spline fit per map, ``before`` (main's merge base) and
    ``after`` (this checkout), and of the fit with its own knots given (``"... given"``):
    the least over ROUNDS child processes × REPEATS fits."""
    base = subprocess.run(["git", "merge-base", "HEAD", "main"], cwd=REPO, text=True,
                          capture_output=True, check=True).stdout.strip()
    out: dict[str, dict[str, float]] = {name: {} for name in maps}
    with tempfile.TemporaryDirectory(prefix="recopt-knots-") as tmp:
        old = Path(tmp) / "before"
        old.mkdir()
        archive = subprocess.run(["git", "archive", base, "recopt"], cwd=REPO,
                                 capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(old)], input=archive, check=True)
        paths = {}
        for name, tm in maps.items():
            paths[str(tm.to_csv(Path(tmp) / f"{name}.csv"))] = name
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
                   MKL_NUM_THREADS="1")
        code = _TIMER.replace("REPEATS", str(REPEATS))
        for _ in range(ROUNDS):
            for label, where in (("before", old), ("after", REPO)):
                # run in the temporary folder: with ``-c`` the working folder comes first
                # on sys.path, before PYTHONPATH
                run = subprocess.run([sys.executable, "-c", code, *paths],
                                     env=dict(env, PYTHONPATH=str(where)), text=True,
                                     capture_output=True, check=True, cwd=tmp)
                imported, *lines = run.stdout.splitlines()
                if not Path(imported).is_relative_to(where):
                    raise RuntimeError(f"the {label} timing imported {imported}, not the "
                                       f"code in {where}")
                for line in lines:
                    path, best, given = line.rsplit(" ", 2)
                    name = paths[path]
                    for key, value in ((label, best), (f"{label} given", given)):
                        ms = 1e3 * float(value)
                        out[name][key] = min(out[name].get(key, math.inf), ms)
    out["_base"] = {"commit": base}  # type: ignore[dict-item]
    return out


def _level_offsets(member: object, tm: recopt.TorqueMap) -> str:
    """Chamber 1's sweep-averaged captures minus the plant's chamber torque at the set
    pressure, mean per pressure level (N·m): what the rig's regulator adds to the map."""
    avg = tm.averaged()
    rows = avg.rows(1)
    th, p, y = avg.theta[rows], avg.pressure[rows], avg.torque[rows]
    diff = y - member.plant.chamber_torque(1, th, p, 0.0)  # type: ignore[attr-defined]
    return ", ".join(f"{lv:g}: {np.mean(diff[p == lv]):+.3f}" for lv in np.unique(p))


def _row(check: KnotCheck, other: dict[str, dict[tuple[int, int], float]]) -> str:
    (bt, et), (bk, ek) = check.best(0), check.best(1)
    t, k = check.default_errors
    ft, fk = check.fixed[check.former]
    picks = []
    for scheme in ("pressure level", "sweep"):
        pick = min(other[scheme], key=other[scheme].get)
        picks.append(f"{pick}: {check.fixed[pick][0] / et:.2f}×")
    return (f"| `{check.name}` | {check.chosen} | {check.selection_rmse:.4f} | "
            f"{check.candidates} | {t:.4f} | {bt}: {et:.4f} | **{t / et:.3f}** | {k:.3f} | "
            f"{bk}: {ek:.3f} | {k / ek:.2f} | {check.former}: {ft:.4f} / {fk:.3f} | "
            f"{picks[0]} | {picks[1]} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="two members, every other angle count")
    parser.add_argument("--out", type=Path, default=RESULTS, help="results folder")
    args = parser.parse_args(argv)
    names = ["recopt-pam", "festo-dmsp20"] if args.quick else None
    start = time.perf_counter()
    maps = _maps(names)
    rows, cross, worst, offsets, beyond = [], [], 0.0, [], []
    for name, (member, tm) in maps.items():
        top = knot_bounds(*_counts(tm))
        n_th, n_p = _counts(tm)
        counts = sorted({(a, b) for a in range(0, top[0] + 1, 2 if args.quick else 1)
                         for b in range(top[1] + 1)} | {(min(8, n_th // 3), min(6, n_p // 2))})
        check = check_knots(member, tm, counts)
        rows.append(_row(check, _other_scores(tm, counts)))
        worst = max(worst, check.ratio(0))
        if check.ratio(0) > 1.1:
            offsets.append(f"- `{name}`: {check.chosen} validates at "
                           f"{check.selection_rmse:.4f} N·m, the best fixed count "
                           f"{check.best(0)[0]} at {_plain_score(tm, check.best(0)[0]):.4f}; "
                           f"the map minus the plant (chamber 1, sweep-averaged, mean per "
                           f"level, bar: N·m): {_level_offsets(member, tm)}.")
        model = recopt.fit(tm, pressure_model="spline")
        refit = refitted_validation_error(tm, model)
        wider = [k for k in [(check.chosen[0], top[1] + j) for j in (1, 2, 3)] + [(14, 12)]
                 if (k[0] + 4) * (k[1] + 4) < n_th * n_p]  # fewer coefficients than captures
        errs = check_knots(member, tm, wider).fixed
        beyond.append(f"| `{name}` | {check.chosen}: {check.default_errors[0]:.4f} / "
                      f"{check.default_errors[1]:.3f} | " + " | ".join(
                          f"{k}: {errs[k][0]:.4f} / {errs[k][1]:.3f}" if k in errs else "—"
                          for k in [(check.chosen[0], top[1] + j) for j in (1, 2, 3)]
                          + [(14, 12)]) + " |")
        own = model.fit_report.knot_choice.validation_rmse
        cross.append(f"| `{name}` | {check.chosen} | {check.selection_rmse:.4f} | "
                     f"{own:.4f} | {refit:.4f} | {own / refit:.3f} |")
        print(rows[-1], flush=True)
    pam = recopt.VirtualRig(recopt.virtual_muscle_pair(), recopt.pam_rig_protocol(),
                            seed=0).measure().torque_map
    timing = _time_fits({**{n: tm for n, (_, tm) in maps.items()}, "virtual-pam": pam})
    base = timing.pop("_base")["commit"]
    t_rows = [f"| `{n}` | {v['before']:.0f} | {v['after']:.0f} | "
              f"{v['after'] / v['before']:.2f}× | {v['after given']:.0f} | "
              f"{v['after'] - v['after given']:.0f} |" for n, v in timing.items()]
    ratios = [v["after"] / v["before"] for v in timing.values()]
    info = machine_info()
    load = os.getloadavg()
    text = "\n".join([
        "# Spline knots chosen by cross-validation, judged by the plants",
        "",
        f"`python benchmarks/bench_knots.py{' --quick' if args.quick else ''}` "
        f"({time.perf_counter() - start:.0f} s). Machine: {info['cpu']}, {info['cores']} "
        f"cores, Python {info['python']}, numpy {info['numpy']}, {info['date']}; load "
        f"average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} at the end (shared).",
        "",
        "Each member measured by `VirtualRig(plant, protocol, seed=0)`. The default fit "
        "(`recopt.fit(tm, pressure_model=\"spline\")`) chooses its interior knot counts "
        "(angle, pressure) by leave-one-angle-out cross-validation; each fixed count "
        "(`knots=(k_θ, k_p)`, every count the cross-validation may choose: "
        + ("every other angle count, " if args.quick else "")
        + "up to as many basis functions per direction as distinct values, at most 16) "
        "is fitted and judged the same way: torque RMS (N·m) and stiffness RMS (N·m/rad) "
        "against the plant's own `joint_torque` and `joint_stiffness` on a dense grid "
        "(41 angles × 25 × 25 pressures, 0 to supply, over the protocol's angles).",
        "",
        "| member | chosen | plain fit's validation RMS, N·m | counts tried | τ RMS "
        "| best fixed τ | **τ / best** | K RMS | best fixed K | K / best | former default τ / K "
        "| pressure-level-out's pick: τ / best | sweep-out's pick: τ / best |",
        "|---|---|---:|---:|---:|---|---:|---:|---|---:|---|---|---|",
        *rows,
        "",
        f"Worst torque ratio to the best fixed count: **{worst:.3f}**. Where it is above "
        "1.1, the held-out error of the best fixed count, and what the map holds beside "
        "the plant:",
        "",
        *offsets,
        "",
        "**The validation error against refitting.** The choice compares candidates by "
        "the plain penalised fit's error (no monotonicity, the robust weights held; the "
        "table's validation column); the report's `validation_rmse` is the fitted model's "
        "own, with the steps along p its monotone fit holds at 0 held, both by the "
        "hat-matrix formula. Against refitting `fit_spline` itself (monotone, robust) with "
        "each staircase left out, at the chosen knots:",
        "",
        "| member | chosen | plain fit's, N·m | model's (reported), N·m | refitted, N·m "
        "| reported / refitted |",
        "|---|---|---:|---:|---:|---:|",
        *cross,
        "",
        "**Beyond the bound.** Along pressure the held-out staircases never test what lies "
        "between the measured levels (the held-out captures sit at the same levels), so "
        "their error keeps falling with more pressure knots, and the bound (as many basis "
        "functions as levels) is what sets the pressure count on the muscle pairs. More "
        "pressure knots than that (the coefficients between levels then decided by the "
        "smoothness penalty), judged by the plant the same way (τ RMS N·m / K RMS N·m/rad):",
        "",
        "| member | chosen | pressure bound + 1 | + 2 | + 3 | (14, 12) (— : more "
        "coefficients than captures) |",
        "|---|---|---|---|---|---|",
        *beyond,
        "",
        f"**Cost of a default fit** (CPU ms, the least of {ROUNDS} child processes × "
        f"{REPEATS} fits, before = `main`'s merge base {base[:10]}, alternating):",
        "",
        "| map | before, ms | after, ms | ratio | after, its knots given, ms "
        "| the choice's share, ms |",
        "|---|---:|---:|---:|---:|---:|",
        *t_rows,
        "",
        f"Ratio {min(ratios):.2f}–{max(ratios):.2f}×. The fit with the chosen knots given "
        "(the same model, no cross-validation) is the rest: the chosen models have more "
        "pressure knots than the former default, and the monotone fit (bounded least "
        "squares) costs more with more coefficients.",
        "",
    ])
    args.out.mkdir(parents=True, exist_ok=True)
    write_text(args.out / "knots.md", text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
