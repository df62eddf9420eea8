"""Figures of how well allocation does: the methods' benchmark (speed, errors left on
unreachable demands) and what the plant delivers for each model's allocations."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .style import method_colors, new_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..bench import BenchResult, CorpusBenchmark

__all__ = ["plot_benchmark", "plot_corpus_cost", "plot_tracking"]


def plot_benchmark(result: BenchResult) -> Figure:
    """Time per call (median, p99 whisker) and errors on unreachable demands per method."""
    fig, axes = new_figure(width=12.0, height=4.6)
    rs = result.results
    names = [r.method for r in rs]
    y = np.arange(len(rs))
    med = np.array([r.median_us for r in rs])
    p99 = np.array([r.p99_us for r in rs])
    colors = method_colors(names)
    axes[0].barh(y, med, color=colors, xerr=[np.zeros_like(med), p99 - med], capsize=3)
    for i, r in enumerate(rs):
        axes[0].text(p99[i] * 1.2, i, f"{r.median_us:.3g} µs", va="center", fontsize=8)
    axes[0].set_yticks(y, names)
    axes[0].invert_yaxis()
    axes[0].set_xscale("log")
    axes[0].set_xlim(right=float(p99.max()) * 8)
    axes[0].set_xlabel("time per allocate() call [µs] (median, whisker to p99)")
    axes[0].set_title("Speed (model evaluation included)")
    axes[0].grid(alpha=0.3, axis="x")
    t = [r.unreachable_torque_rms_nm for r in rs]
    k = [r.unreachable_stiffness_rms_nm_per_rad for r in rs]
    axes[1].barh(y - 0.2, t, height=0.4, label="torque RMS error [N·m]", color="#762a83")
    axes[1].barh(y + 0.2, k, height=0.4, label="stiffness RMS error [N·m/rad]",
                 color="#e08214")
    for i, r in enumerate(rs):
        if r.max_violation_bar > 0:
            axes[1].text(0.2, i, f"meets them by leaving the box (up to {r.max_violation_bar:.3g}"
                         " bar)", va="center", fontsize=8)
    axes[1].set_yticks(y, names)
    axes[1].invert_yaxis()
    axes[1].set_xlabel("RMS error on unreachable demands [N·m; N·m/rad]")
    axes[1].set_title("Errors left on unreachable demands")
    # below the axes: inside, it would cover the longest bars
    axes[1].legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncols=2)
    axes[1].grid(alpha=0.3, axis="x")
    m = result.machine
    fig.suptitle(f"Allocation benchmark — {m['cpu']}, {m['cores']} cores, Python "
                 f"{m['python']}, {m['date']}")
    return fig


def plot_corpus_cost(result: CorpusBenchmark) -> Figure:
    """Cost of one ``nonlinear`` call per corpus member: the Python ``allocate`` call over
    every setting's demands, and the C export's call (default settings), each a median bar
    with a whisker to the slowest demand (the benchmark's log scale, as
    :func:`plot_benchmark`).

    Parameters
    ----------
    result : CorpusBenchmark
        :func:`recopt.bench.run_corpus_benchmark`'s results.
    """
    fig, axes = new_figure(width=12.0, height=4.6)
    names = list(result.python_cost)
    y = np.arange(len(names))
    color = method_colors(["nonlinear"])[0]
    c = {m.member: m for m in result.c}
    panels = ((axes[0], [result.python_cost[m] for m in names], "µs",
               "time per Python allocate() call [µs] (median, whisker to slowest)",
               f"Python, {len(result.rows) // max(len(names), 1)} settings × {result.n:,} "
               "demands"),
              (axes[1], [(c[m].median_ns, c[m].slowest_ns) if m in c else (np.nan, np.nan)
                         for m in names], "ns",
               "time per C recopt_allocate() call [ns] (median, whisker to slowest)",
               f"C export (default settings), {result.n:,} demands"))
    for ax, cost, unit, xlabel, title in panels:
        med = np.array([v[0] for v in cost], float)
        top = np.array([v[1] for v in cost], float)
        ax.set_title(title)
        ax.set_yticks(y, names)
        ax.invert_yaxis()
        if not np.any(np.isfinite(med)):  # not run (no C compiler, or --quick)
            ax.text(0.5, 0.5, "not run", ha="center", va="center", transform=ax.transAxes)
            continue
        ax.barh(y, med, color=color, xerr=[np.zeros_like(med), top - med], capsize=3)
        for i in range(len(names)):
            if np.isfinite(med[i]):
                ax.text(top[i] * 1.2, i, f"{med[i]:.3g} / {top[i]:.3g} {unit}", va="center",
                        fontsize=8)
        ax.set_xscale("log")
        ax.set_xlim(right=float(np.nanmax(top)) * 12)
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3, axis="x")
    fig.suptitle("nonlinear allocation over the actuator corpus: cost per call")
    return fig


def plot_tracking(results: dict[str, dict[str, np.ndarray]]) -> Figure:
    """Torque and stiffness the plant delivers at the allocated pressures minus the
    demand, per model: the allocator is only as good as the model it inverts.

    Parameters
    ----------
    results : dict
        Label → arrays ``torque_error`` (N·m) and ``stiffness_error`` (N·m/rad), the
        plant's values minus the demands.
    """
    fig, axes = new_figure()
    for label, r in results.items():
        for ax, key, unit in ((axes[0], "torque_error", "N·m"),
                              (axes[1], "stiffness_error", "N·m/rad")):
            e = np.asarray(r[key])
            rms = float(np.sqrt(np.mean(e ** 2)))
            ax.hist(e, bins=80, histtype="step", lw=1.6,
                    label=f"{label}: RMS {rms:.3g} {unit}")
    axes[0].set_xlabel("plant torque − demand [N·m]")
    axes[1].set_xlabel("plant stiffness − demand [N·m/rad]")
    for ax in axes:
        ax.set_ylabel("demands per bin [count]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("What the plant delivers for demands from its own attainable set")
    return fig
