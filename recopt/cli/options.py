"""The options several commands share, each added by one function, with their readers."""

from __future__ import annotations

import argparse
import math
import warnings
from typing import Any

__all__ = ["add_allocator_arguments", "add_extrapolation", "add_force", "add_quiet",
           "allocator_kwargs", "angle_in_range"]


def add_force(parser: argparse.ArgumentParser) -> None:
    """``--force``: overwrite existing outputs."""
    parser.add_argument("--force", action="store_true",
                        help="overwrite existing output files (default: refuse, before any "
                        "work)")


def add_quiet(parser: argparse.ArgumentParser) -> None:
    """``-q/--quiet``: no progress lines."""
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress lines on stderr")


def add_extrapolation(parser: argparse.ArgumentParser, clamp: str) -> None:
    """``--extrapolation``, read by :func:`angle_in_range`; ``clamp`` says what the command
    does at the range's nearest end."""
    parser.add_argument("--extrapolation", choices=("clamp", "raise"), default="clamp",
                        help="an angle outside the model's valid range: clamp (default; "
                        f"{clamp}, with a warning) or raise (an error, exit status 2)")


def add_allocator_arguments(parser: argparse.ArgumentParser) -> None:
    """The allocator settings shared by ``allocate`` and ``export-c``."""
    parser.add_argument("--p-min", type=float, default=0.4, help="pressure floor, bar (0.4)")
    parser.add_argument("--p-max", type=float, default=6.0, help="supply pressure, bar (6)")
    parser.add_argument("--weights", type=float, nargs=2, metavar=("WT", "WK"),
                        help="w_τ in 1/(N·m)², w_K in 1/(N·m/rad)² for demands that cannot "
                        "both be met (default: 1 and (5°)² = 0.0076: a stiffness error is "
                        "priced as the torque error it causes at a 5° deflection, so 1 "
                        "N·m/rad of it costs as much as 0.087 N·m of torque error)")
    parser.add_argument("--priority", choices=("torque", "stiffness"), default=None,
                        help="lexicographic priority instead of weights")


def allocator_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """The :func:`add_allocator_arguments` options as :class:`~recopt.Allocator` keywords."""
    kwargs = {"p_min": args.p_min, "p_max": args.p_max, "priority": args.priority}
    if args.weights is not None:
        kwargs["weights"] = tuple(args.weights)
    return kwargs


def angle_in_range(args: argparse.Namespace, model: Any, clamped: str) -> float:
    """``--theta-deg`` in rad, checked against the model's valid range by
    ``--extrapolation``: raise refuses an angle outside, clamp warns that the command works
    at the range's nearest end (``clamped`` says what it does there) and returns the
    angle as given (the allocator clamps it itself, with status OUT_OF_RANGE)."""
    from ..allocation.kernels.pipeline import RANGE_SLACK
    from ..errors import ConfigurationError

    theta = math.radians(args.theta_deg)
    lo, hi = (float(v) for v in model.theta_range)
    if not math.isfinite(theta) or lo - RANGE_SLACK <= theta <= hi + RANGE_SLACK:
        return theta  # a non-finite angle is the allocator's INVALID
    end = math.degrees(lo if theta < lo else hi)
    where = (f"θ = {args.theta_deg:g}° is outside the model's valid range "
             f"{math.degrees(lo):g}–{math.degrees(hi):g}°")
    if args.extrapolation == "raise":
        raise ConfigurationError(f"{where}; pass --extrapolation clamp to work at its "
                                 f"nearest end ({end:g}°)")
    warnings.warn(f"{where}: {clamped} {end:g}° (--extrapolation raise makes this an error)",
                  stacklevel=2)
    return theta
