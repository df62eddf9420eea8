"""``recopt allocate``: the chamber pressures of one torque/stiffness demand, as JSON."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import RecoptError
from .exit_status import EXIT_NOT_FEASIBLE
from .options import add_allocator_arguments, add_extrapolation, allocator_kwargs, angle_in_range
from .outputs import OutputPlan
from .text import json_safe

if TYPE_CHECKING:
    from .parser import Commands

__all__ = ["add_parser"]


def add_parser(commands: Commands) -> None:
    """Add ``allocate`` to the ``recopt`` parser's ``commands``."""
    from ..allocation import METHODS

    a = commands.add_parser("allocate", help="chamber pressures for one torque/stiffness "
                            "demand", description="Allocate chamber pressures for a desired "
                            "torque and stiffness at one angle; prints the allocation as JSON.")
    a.add_argument("model", help="model JSON file (from 'recopt fit' or 'recopt demo')")
    a.add_argument("--theta-deg", type=float, required=True, help="joint angle in deg")
    a.add_argument("--torque", type=float, required=True, help="desired torque in N·m")
    a.add_argument("--stiffness-nm-per-deg", type=float, required=True,
                   help="desired stiffness in N·m/deg (the seed's unit)")
    a.add_argument("--method", default=None, choices=sorted(METHODS), metavar="METHOD",
                   help="allocation method, one of: " + ", ".join(sorted(METHODS))
                   + " (default: compiled — the C port of the family's own method, exact "
                   "for a model linear in pressure, nonlinear for a spline model, with the "
                   "same answers in a fraction of the start-up — where a C compiler builds "
                   "it, else that method)")
    a.add_argument("--strict", action="store_true",
                   help=f"exit with status {EXIT_NOT_FEASIBLE} when the allocation is not "
                   "FEASIBLE (saturated, singular, out of range, invalid; the JSON is printed "
                   "either way)")
    a.add_argument("--branch", type=float, default=0.0,
                   help="hysteresis branch z in [-1, 1] (+1 increasing angle, -1 decreasing; "
                   "default 0, the centre model; needs a model fitted with --hysteresis)")
    a.add_argument("--torque-map", metavar="CSV", default=None,
                   help="the rig's torque-map CSV, which --method lookup inverts (required "
                   "by it, used by no other method)")
    add_extrapolation(a, "allocate at the nearest end of the range, status out_of_range")
    add_allocator_arguments(a)
    a.set_defaults(func=run, plan=plan)


def plan(args: argparse.Namespace) -> OutputPlan:
    """What ``allocate`` reads (it writes nothing but stdout)."""
    result = OutputPlan(inputs=[Path(args.model)])
    if args.torque_map is not None:
        result.inputs.append(Path(args.torque_map))
    return result


def run(args: argparse.Namespace) -> int:
    """Run ``allocate``: print the allocation as JSON; with ``--strict``, exit
    :data:`~.exit_status.EXIT_NOT_FEASIBLE` when it is not FEASIBLE."""
    import json

    from ..errors import ConfigurationError
    from ..model import load

    if args.method == "lookup" and args.torque_map is None:
        raise ConfigurationError("--method lookup inverts the rig's measured maps: pass "
                                 "their CSV with --torque-map FILE")
    if args.torque_map is not None and args.method != "lookup":
        raise ConfigurationError("--torque-map is read by --method lookup only; drop it or "
                                 "add --method lookup")
    model = load(args.model)  # either family
    options = None
    if args.method == "lookup":
        from ..data import TorqueMap

        options = {"torque_map": TorqueMap.from_csv(args.torque_map)}
    theta = angle_in_range(args, model, "allocated at")
    alloc = _allocator(args, model, options)
    k = math.degrees(args.stiffness_nm_per_deg)  # N·m/deg → N·m/rad
    if args.branch != 0.0 and not getattr(model, "has_band", False):
        print(f"recopt allocate: warning: {args.model} has no hysteresis band (fit it with "
              "--hysteresis); --branch is ignored, the centre model is used", file=sys.stderr)
    res = alloc.allocate(theta, args.torque, k, branch=args.branch)
    out = {
        "method": res.method,
        "status": res.status.name.lower(),
        "p1_bar": res.p1,
        "p2_bar": res.p2,
        "torque_nm": res.torque,
        "stiffness_nm_per_rad": res.stiffness,
        "stiffness_nm_per_deg": math.radians(res.stiffness),
        "torque_error_nm": res.torque_error,
        "stiffness_error_nm_per_rad": res.stiffness_error,
        "bound1": res.bound1.name.lower(),
        "bound2": res.bound2.name.lower(),
        "violation_bar": res.violation,
        "theta_rad": res.theta,
        "demand": {"theta_deg": args.theta_deg, "torque_nm": args.torque,
                   "stiffness_nm_per_deg": args.stiffness_nm_per_deg, "branch": args.branch},
        "settings": {"p_min_bar": alloc.settings.p_min, "p_max_bar": alloc.settings.p_max,
                     "weights": list(alloc.settings.weights),
                     "priority": alloc.settings.priority},
    }
    print(json.dumps(json_safe(out), indent=2, allow_nan=False))
    if args.strict and res.status.name != "FEASIBLE":
        return EXIT_NOT_FEASIBLE
    return 0


def _allocator(args: argparse.Namespace, model: Any, options: dict[str, Any] | None) -> Any:
    """The allocator of ``--method``; without it the compiled one where a C compiler
    builds it (either family), else the family's default method."""
    from ..allocation import Allocator

    if args.method is None:
        # a one-shot process: the C port of the family's method (compiled once into a
        # cached library, found again without generating it) needs no JIT compilation at
        # start-up and gives the same answers (start-up times in
        # benchmarks/results/startup.md)
        from ..codegen import find_c_compiler

        if find_c_compiler() is not None:
            try:
                return Allocator(model, method="compiled", **allocator_kwargs(args))
            except RecoptError:  # a compiler that cannot build it: the numba path
                pass
    return Allocator(model, method=args.method, options=options, **allocator_kwargs(args))
