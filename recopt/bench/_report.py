"""The allocation benchmark's results: one method's numbers, all methods' with the run's
context, and their Markdown table and JSON form."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

__all__ = ["BenchResult", "MethodResult"]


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
