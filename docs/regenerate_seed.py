"""Write docs/seed-reproduced.md from the committed experiment metrics.

    python docs/regenerate_seed.py     # < 1 s: reads, never simulates

Reads benchmarks/results/experiments/<experiment>/metrics.json (seed 0, written by
benchmarks/run_experiments.py) and benchmarks/results/experiments/draws.json (the plant
draws, if present), and the paper's numbers with their windows and calibrated/emergent marks
from :mod:`recopt.sim.seed_reference`. A calibrated number is judged on seed 0 (the plant was
fitted to it on the nominal plant); an emergent one is given as mean ± standard deviation
over the draws, and judged on that mean (on seed 0 where there are no draws).
tests/test_seed_page.py checks that the committed page is what this script writes.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "experiments"
PAGE = ROOT / "docs" / "seed-reproduced.md"

#: The configurations beside the seed's method, by experiment (default: the QP ones).
_QP = ("exact/once", "exact/once+hysteresis")
COLUMNS: dict[str, tuple[str, ...]] = {
    "fig8-delta-pressure": ("delta_pressure/fixed", "model/once", "model/paper"),
    "pam-torque-stiffness": ("inverse_clip/paper", "exact/linear", "nonlinear/spline"),
    "pam-reversals": ("nonlinear/spline", "nonlinear/spline+hysteresis"),
}
#: Metrics tabulated without a paper's number (emergent), in this order, where present.
OTHER_METRICS = (
    ("max_torque_error_nm", "max torque error", "N·m"),
    ("rms_torque_error_nm", "RMS torque error", "N·m"),
    ("rms_stiffness_error_nm_per_rad", "RMS stiffness error", "N·m/rad"),
    ("max_position_deviation_deg", "max deviation from the start angle after the start-up",
     "deg"),
    ("max_position_excursion_deg", "max excursion after the start-up", "deg"),
    ("position_drift_deg", "position drift (least-squares line over the steady part)", "deg"),
    ("saturated_fraction", "fraction of the run clipped", ""),
    ("p1_mean_bar", "p1 band centre", "bar"), ("p1_amplitude_bar", "p1 amplitude", "bar"),
    ("p2_mean_bar", "p2 band centre", "bar"), ("p2_amplitude_bar", "p2 amplitude", "bar"),
    ("equilibrium_deg", "equilibrium (zero crossing)", "deg"),
    ("natural_equilibrium_deg", "natural equilibrium (p1 = p2 = p0)", "deg"),
    ("torque_at_low_end_nm", "torque at the low range end", "N·m"),
    ("torque_at_high_end_nm", "torque at the high range end", "N·m"),
    ("stiffness_at_equilibrium_nm_per_rad", "stiffness at the equilibrium", "N·m/rad"),
    ("up_down_gap_max_nm", "largest up/down sweep gap", "N·m"),
)


def _fmt(v: float | None, digits: int = 3) -> str:
    if v is None or not math.isfinite(v):
        return "—"
    return f"{v:.{digits}g}".replace("-", "−")


def verdict(ref: Any, seed0: float | None, draws: dict[str, Any] | None
            ) -> tuple[float | None, str]:
    """The value a reference is judged on and the verdict: "pass", "fail" or "—".

    Calibrated: seed 0. Emergent: the draws' mean where there are draws, else seed 0. A
    value passes if it lies in the reference's window ``[low, high]``.

    Parameters
    ----------
    ref : recopt.sim.seed_reference.Reference
        The paper's number and window.
    seed0 : float or None
        The metric on the nominal plant (seed 0).
    draws : dict or None
        The metric's summary over the plant draws (``mean``, ``std``, ``min``, ``max``,
        ``n``), or None.
    """
    value = seed0
    if ref.kind == "emergent" and draws is not None:
        value = draws["mean"]
    if value is None or not math.isfinite(value):
        return None, "—"
    return value, "pass" if ref.low <= value <= ref.high else "fail"


def _cell(kind: str, seed0: float | None, draws: dict[str, Any] | None) -> str:
    if draws is None:
        return _fmt(seed0) + ("" if kind == "calibrated" or seed0 is None else " (seed 0)")
    if kind == "calibrated":  # judged on seed 0; the draws show how far it holds
        return (f"{_fmt(seed0)} (draws: {_fmt(draws['mean'])} ± {_fmt(draws['std'])}, "
                f"{_fmt(draws['min'])}–{_fmt(draws['max'])}, n = {draws['n']})")
    return (f"{_fmt(draws['mean'])} ± {_fmt(draws['std'])} (n = {draws['n']}; "
            f"seed 0: {_fmt(seed0)})")


def _load(results: Path, name: str) -> dict[str, Any] | None:
    path = results / name / "metrics.json"
    return json.loads(path.read_text(encoding="utf-8")) if path.exists() else None


def _summary(seed0: dict[str, dict[str, Any]], draws: dict[str, Any] | None) -> list[str]:
    """The page's first table: every number the paper reports, in one place."""
    from recopt.sim.seed_reference import REFERENCES, SEED_METHOD

    per_draw = (draws or {}).get("experiments", {})
    lines = ["## At a glance", "",
             f"| the paper | value | kind | the seed's method (`{SEED_METHOD}`) | "
             "recopt's QP (`exact/once`) | verdict |", "|---|---|---|---|---|---|"]
    for ref in REFERENCES:
        metrics = seed0.get(ref.experiment, {}).get("metrics", {})
        cells = [_cell(ref.kind, metrics.get(c, {}).get(ref.metric),
                       per_draw.get(ref.experiment, {}).get(c, {}).get(ref.metric))
                 for c in (SEED_METHOD, "exact/once")]
        s0 = metrics.get(SEED_METHOD, {}).get(ref.metric)
        dr = per_draw.get(ref.experiment, {}).get(SEED_METHOD, {}).get(ref.metric)
        unit = f" {ref.unit}" if ref.unit else ""
        lines.append(f"| {ref.source}: {ref.label} | {_fmt(ref.value)}{unit} "
                     f"({_fmt(ref.low, 4)}–{_fmt(ref.high, 4)}) | {ref.kind} | {cells[0]} | "
                     f"{cells[1]} | {verdict(ref, s0, dr)[1]} |")
    return [*lines, ""]


def _sensitivity(doc: dict[str, Any] | None) -> list[str]:
    """The sensitivity section: the figure, and each sweep's range in the windows."""
    from recopt.sim.seed_reference import REFERENCES

    if doc is None:
        return []
    windows = {f"{r.experiment}:{r.metric}": r for r in REFERENCES}
    lines = ["## Sensitivity of the emergent numbers", "",
             f"`benchmarks/sensitivity.py` re-runs the emergent experiments with "
             f"`{doc['config']}` while one group of the plant's assumed parameters moves "
             "(the rest nominal, seed 0). Where each stays inside the paper's window:", "",
             "| sweep | values | " + " | ".join(f"`{k}` in window" for k in windows
                                               if _swept(doc, k)) + " |",
             "|---|---|" + "---|" * sum(1 for k in windows if _swept(doc, k))]
    for sweep in doc["sweeps"].values():
        cells = []
        for key, ref in windows.items():
            if not _swept(doc, key):
                continue
            inside = [_fmt(x) for x, pt in zip(sweep["x"], sweep["points"])
                      if pt.get(key) is not None and ref.low <= pt[key] <= ref.high]
            cells.append(", ".join(inside) if inside else "none")
        lines.append(f"| {sweep['parameter']} | {', '.join(_fmt(x) for x in sweep['x'])} | "
                     + " | ".join(cells) + " |")
    return [*lines, "", "![sensitivity](../benchmarks/results/experiments/sensitivity.png)",
            ""]


def _swept(doc: dict[str, Any], key: str) -> bool:
    """Whether any sweep of the sensitivity document measured metric ``key``."""
    return any(key in pt for sw in doc["sweeps"].values() for pt in sw["points"])


def render(seed0: dict[str, dict[str, Any]], draws: dict[str, Any] | None,
           experiments: list[str], sensitivity: dict[str, Any] | None = None) -> str:
    """The page's markdown from the seed-0 ``metrics.json`` documents (by experiment), the
    ``draws.json`` document (or None) and the ``sensitivity.json`` document (or None)."""
    from recopt.sim.seed_reference import (
        FIG13A_STIFFNESS_AMPLITUDE,
        FIG13A_STIFFNESS_AMPLITUDE_OTHER_READING,
        SEED_METHOD,
        references_for,
    )

    per_draw = (draws or {}).get("experiments", {})
    lines = [
        "# The seed reproduced",
        "",
        "<!-- generated by docs/regenerate_seed.py from benchmarks/results/experiments/; "
        "do not edit -->",
        "",
        "Each experiment of the seed paper beside its simulation on the virtual sREC: the "
        f"paper's number, the seed's own method (`{SEED_METHOD}`: Eq. 13 on the Eq. 8 model, "
        "clipped to the valves) and recopt's QP (`exact/once`, and `exact/once+hysteresis` "
        "where it runs). A **calibrated** number is one the virtual sREC's parameters were "
        "fitted to (agreement says the fit worked; how, in [calibrating the virtual sREC]"
        "(seed-calibration.md)); an **emergent** one is predicted. The "
        "marks and windows live in `recopt.sim.seed_reference`. Calibrated numbers are "
        "judged on seed 0 on the nominal plant, with the draws' mean ± standard deviation "
        "and range beside them (how far the calibration holds on plants within their "
        "uncertainty); emergent ones are mean ± standard deviation over "
        "plant draws within the plant's stated uncertainty (each draw measured on the rig, "
        "fitted and run with its own noise seed; `n` draws) with seed 0 beside them, and "
        "are judged on the mean. *pass* means inside the window; it judges the seed's "
        "method, the column the paper measured.",
        "",
        f"Fig. 13a's stiffness amplitude: the paper prints \"0.4 ± 15 N·m/deg\"; read here "
        f"as ± {FIG13A_STIFFNESS_AMPLITUDE:g} (a dropped \"0.\"); the other reading, "
        f"± {FIG13A_STIFFNESS_AMPLITUDE_OTHER_READING:g}, fits the paper's Fig. 13 "
        "pressures worse (see [calibrating the virtual sREC](seed-calibration.md)).",
        "",
    ]
    if draws is None:
        lines += ["No plant draws are committed yet (`draws.json`): emergent numbers are "
                  "seed 0 only.", ""]
    else:
        lines += [f"Plant draws: n = {draws['draws']} (seeds {draws['seeds'][0]}–"
                  f"{draws['seeds'][-1]}); uncertainty from {draws['uncertainty_source']}.",
                  ""]
    lines += _summary(seed0, draws)
    for name in experiments:
        doc = seed0.get(name)
        if doc is None:
            lines += [f"## {name}", "", "No committed metrics.", ""]
            continue
        metrics = doc["metrics"]
        default = (SEED_METHOD, *_QP)
        cols = [c for c in COLUMNS.get(name, default) if c in metrics or c == SEED_METHOD]
        lines += [f"## {name}", "", doc["description"] + ".", ""]
        head = ["quantity", "paper", "window", "kind", *[f"`{c}`" for c in cols], "verdict"]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        refs = references_for(name)
        for ref in refs:
            cells = []
            judged = "—"
            for c in cols:
                s0 = metrics.get(c, {}).get(ref.metric)
                dr = per_draw.get(name, {}).get(c, {}).get(ref.metric)
                cells.append(_cell(ref.kind, s0, dr))
                if c == SEED_METHOD:
                    judged = verdict(ref, s0, dr)[1]
            unit = f" {ref.unit}" if ref.unit else ""
            lines.append(f"| {ref.label} ({ref.source}) | {_fmt(ref.value)}{unit} | "
                         f"{_fmt(ref.low, 4)}–{_fmt(ref.high, 4)} | {ref.kind} | "
                         + " | ".join(cells) + f" | {judged} |")
        done = {r.metric for r in refs}
        for key, label, unit in OTHER_METRICS:
            if key in done or all(metrics.get(c, {}).get(key) is None for c in cols):
                continue
            cells = [_cell("emergent", metrics.get(c, {}).get(key),
                           per_draw.get(name, {}).get(c, {}).get(key)) for c in cols]
            lines.append(f"| {label}{f' [{unit}]' if unit else ''} | — | — | emergent | "
                         + " | ".join(cells) + " | — |")
        lines.append("")
    lines += _sensitivity(sensitivity)
    return "\n".join(lines)


def regenerate(results: Path = RESULTS) -> str:
    """The page as the metrics in ``results`` (default: the committed ones) give it."""
    from recopt.sim import EXPERIMENTS

    names = list(EXPERIMENTS)
    seed0 = {n: d for n in names if (d := _load(results, n)) is not None}
    path = results / "draws.json"
    draws = json.loads(path.read_text(encoding="utf-8")) if path.exists() else None
    path = results / "sensitivity.json"
    sensitivity = json.loads(path.read_text(encoding="utf-8")) if path.exists() else None
    return render(seed0, draws, names, sensitivity)


def main(argv: list[str] | None = None) -> None:
    """Write docs/seed-reproduced.md (or ``--out``) from ``--results``."""
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=RESULTS)
    ap.add_argument("--out", type=Path, default=PAGE)
    args = ap.parse_args(argv)
    from recopt._atomic import write_text

    write_text(args.out, regenerate(args.results), encoding="utf-8")  # never half a page
    print(f"wrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
