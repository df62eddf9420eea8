"""How the commands print: aligned tables, one-line messages, progress lines, JSON values."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["FIT_HEADER", "SPLINE_FIT_HEADER", "fit_rows", "json_safe", "one_line", "progress",
           "spline_fit_rows", "table"]

#: The columns of :func:`fit_rows`.
FIT_HEADER = ["chamber", "points", "RMSE [N·m]", "max [N·m]", "R²", "cond(scaled)"]
#: The columns of :func:`spline_fit_rows`.
SPLINE_FIT_HEADER = ["chamber", "points", "coefficients", "RMSE [N·m]", "max [N·m]", "R²"]


def table(rows: Sequence[Sequence[object]], header: Sequence[str]) -> str:
    """``rows`` under ``header`` in left-aligned columns, indented by four spaces."""
    cells = [[str(h) for h in header]] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join("    " + line for line in lines)


def fit_rows(report: Any) -> list[list[str]]:
    """One :func:`table` row per chamber of a fit report (columns :data:`FIT_HEADER`)."""
    return [[c.chamber, c.n_points, f"{c.rmse:.3f}", f"{c.max_error:.3f}", f"{c.r2:.5f}",
             f"{c.condition_scaled:.3g}"] for c in report.chambers]


def spline_fit_rows(report: Any) -> list[list[str]]:
    """One :func:`table` row per chamber of a spline fit report (columns
    :data:`SPLINE_FIT_HEADER`)."""
    return [[c.chamber, c.n_points, c.n_coefficients, f"{c.rmse:.3f}", f"{c.max_error:.3f}",
             f"{c.r2:.5f}"] for c in report.chambers]


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def one_line(text: str) -> str:
    """``text`` on one line: its non-blank lines stripped and joined by `` | ``."""
    return " | ".join(line.strip() for line in str(text).splitlines() if line.strip())


def progress(args: argparse.Namespace) -> Callable[[str], None] | None:
    """A step printer for long commands: one line on stderr per step (``recopt COMMAND:
    ...``), nothing with ``-q``."""
    if getattr(args, "quiet", False):
        return None
    command = f"recopt {args.command}"

    def say(line: str) -> None:
        print(f"{command}: {line} …", file=sys.stderr, flush=True)

    return say
