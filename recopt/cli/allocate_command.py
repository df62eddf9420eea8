"""``recopt allocate``: the chamber pressures of one torque/stiffness demand, as JSON, or
of a trajectory of demands from a CSV file into a CSV file (``--demands``, ``--out``)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import RecoptError
from .arg_types import output_file
from .exit_status import EXIT_NOT_FEASIBLE
from .options import (
    add_allocator_arguments,
    add_extrapolation,
    add_force,
    allocator_kwargs,
    angle_in_range,
)
from .outputs import OutputPlan
from .text import json_safe

if TYPE_CHECKING:
    from .parser import Commands

__all__ = ["OUTPUT_COLUMNS", "add_parser"]

#: The columns of the ``--out`` file, one row per demand of ``--demands``, in its order.
OUTPUT_COLUMNS = ("theta_rad", "p1_bar", "p2_bar", "torque_nm", "stiffness_nm_per_rad",
                  "torque_error_nm", "stiffness_error_nm_per_rad", "status", "bound1",
                  "bound2", "violation_bar")


def add_parser(commands: Commands) -> None:
    """Add ``allocate`` to the ``recopt`` parser's ``commands``."""
    from ..allocation import METHODS

    a = commands.add_parser("allocate", help="chamber pressures for torque/stiffness "
                            "demands", description="Allocate chamber pressures for a desired "
                            "torque and stiffness at one angle and print the allocation as "
                            "JSON; or, with --demands and --out, for every demand of a CSV "
                            "file, in one batch, into a CSV file (docs/csv-format.md).")
    a.add_argument("model", help="model JSON file of either family (from 'recopt fit' or "
                   "'recopt demo')")
    a.add_argument("--theta-deg", type=float, help="joint angle in deg (one demand)")
    a.add_argument("--torque", type=float, help="desired torque in N·m (one demand)")
    a.add_argument("--stiffness-nm-per-deg", type=float,
                   help="desired stiffness in N·m/deg, the seed's unit (one demand)")
    a.add_argument("--demands", metavar="CSV", default=None,
                   help="instead of one demand: a CSV file of demands, columns theta_deg or "
                   "theta_rad, torque_nm, stiffness_nm_per_rad or stiffness_nm_per_deg; "
                   "allocated in one batch into --out")
    a.add_argument("--out", metavar="CSV", type=output_file, default=None,
                   help="with --demands: the CSV file written, one row per demand: "
                   + ", ".join(OUTPUT_COLUMNS))
    add_force(a)
    a.add_argument("--method", default=None, choices=sorted(METHODS), metavar="METHOD",
                   help="allocation method, one of: " + ", ".join(sorted(METHODS))
                   + " (default: compiled — the C port of the family's own method, exact "
                   "for a model linear in pressure, nonlinear for a spline model, with the "
                   "same answers in a fraction of the start-up — where a C compiler builds "
                   "it, else that method)")
    a.add_argument("--strict", action="store_true",
                   help=f"exit with status {EXIT_NOT_FEASIBLE} when the allocation (with "
                   "--demands: any of them) is not FEASIBLE (saturated, singular, out of "
                   "range, invalid; the JSON or the file is written either way)")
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
    """What ``allocate`` reads and writes (stdout; with ``--demands`` the ``--out`` file)."""
    result = OutputPlan(inputs=[Path(args.model)])
    if args.torque_map is not None:
        result.inputs.append(Path(args.torque_map))
    if args.demands is not None:
        result.inputs.append(Path(args.demands))
    if args.out is not None:
        result.files.append(Path(args.out))
    return result


def run(args: argparse.Namespace) -> int:
    """Run ``allocate``: print the allocation as JSON (with ``--demands``: write the
    file's allocations to ``--out``); with ``--strict``, exit
    :data:`~.exit_status.EXIT_NOT_FEASIBLE` when it (any of them) is not FEASIBLE."""
    import json

    from ..errors import ConfigurationError
    from ..model import load

    if args.method == "lookup" and args.torque_map is None:
        raise ConfigurationError("--method lookup inverts the rig's measured maps: pass "
                                 "their CSV with --torque-map FILE")
    if args.torque_map is not None and args.method != "lookup":
        raise ConfigurationError("--torque-map is read by --method lookup only; drop it or "
                                 "add --method lookup")
    _check_demand_arguments(args)
    model = load(args.model)  # either family
    if args.demands is not None:
        return _run_trajectory(args, model)
    options = None
    if args.method == "lookup":
        from ..data import TorqueMap

        options = {"torque_map": TorqueMap.from_csv(args.torque_map)}
    theta = angle_in_range(args, model, "allocated at")
    alloc = _allocator(args, model, options)
    k = math.degrees(args.stiffness_nm_per_deg)  # N·m/deg → N·m/rad
    _warn_without_band(args, model)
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


def _warn_without_band(args: argparse.Namespace, model: Any) -> None:
    """A warning that ``--branch`` is ignored by a model without a hysteresis band."""
    if args.branch != 0.0 and not getattr(model, "has_band", False):
        print(f"recopt allocate: warning: {args.model} has no hysteresis band (fit it with "
              "--hysteresis); --branch is ignored, the centre model is used", file=sys.stderr)


def _check_demand_arguments(args: argparse.Namespace) -> None:
    """One demand (all three of its options) or a file of them (with --out), not both."""
    from ..errors import ConfigurationError

    one = {"--theta-deg": args.theta_deg, "--torque": args.torque,
           "--stiffness-nm-per-deg": args.stiffness_nm_per_deg}
    given = [o for o, v in one.items() if v is not None]
    if args.demands is not None:
        if given:
            raise ConfigurationError(f"{', '.join(given)} give one demand; --demands reads "
                                     "them from a file: use one or the other")
        if args.out is None:
            raise ConfigurationError("--demands writes the allocations to a CSV file: name "
                                     "it with --out FILE")
        if args.method == "lookup":
            raise ConfigurationError("--method lookup allocates one demand at a time; "
                                     "--demands needs a method with a batch path")
        return
    if args.out is not None:
        raise ConfigurationError("--out writes the allocations of --demands FILE; for one "
                                 "demand the allocation is printed as JSON")
    missing = [o for o, v in one.items() if v is None]
    if missing:
        raise ConfigurationError(f"one demand needs {', '.join(missing)} (or pass a file "
                                 "of demands with --demands FILE --out FILE)")


def _run_trajectory(args: argparse.Namespace, model: Any) -> int:
    """``--demands``: every demand of the file allocated in one batch, written to
    ``--out`` (atomically); a summary line on stdout."""
    import time

    import numpy as np

    from .._atomic import write_text
    from ..allocation import Bound, Status
    from ..allocation.kernels.pipeline import RANGE_SLACK
    from ..data import read_demands
    from ..errors import ConfigurationError

    demands = read_demands(args.demands)
    lo, hi = (float(v) for v in model.theta_range)
    outside = np.flatnonzero((demands.theta < lo - RANGE_SLACK)
                             | (demands.theta > hi + RANGE_SLACK))
    if outside.size:
        where = demands.where(int(outside[0]), "angle", f"is outside the model's valid "
                              f"range {math.degrees(lo):g}–{math.degrees(hi):g}°")
        if args.extrapolation == "raise":
            raise ConfigurationError(f"{where} ({outside.size:,} demand(s) are); pass "
                                     "--extrapolation clamp to allocate them at the "
                                     "range's nearest end")
        import warnings

        warnings.warn(f"{outside.size:,} demand(s) outside the model's valid range are "
                      f"allocated at its nearest end, status out_of_range; the first: "
                      f"{where}", stacklevel=2)
    _warn_without_band(args, model)
    alloc = _allocator(args, model, None)
    t0 = time.perf_counter()
    batch = alloc.allocate_batch(demands.theta, demands.torque, demands.stiffness,
                                 branch=None if args.branch == 0.0 else args.branch)
    seconds = time.perf_counter() - t0
    status_names = np.array([s.name.lower() for s in sorted(Status, key=int)], dtype=object)
    bound_names = np.array([b.name.lower() for b in sorted(Bound, key=int)], dtype=object)
    columns = [_numbers(batch.theta), _numbers(batch.p1), _numbers(batch.p2),
               _numbers(batch.torque), _numbers(batch.stiffness), _numbers(batch.torque_error),
               _numbers(batch.stiffness_error), status_names[batch.status].tolist(),
               bound_names[batch.bound1].tolist(), bound_names[batch.bound2].tolist(),
               _numbers(batch.violation)]
    lines = [",".join(OUTPUT_COLUMNS)]
    lines.extend(map(",".join, zip(*columns)))
    write_text(args.out, "\n".join(lines) + "\n", encoding="utf-8")
    codes, counts = np.unique(batch.status, return_counts=True)
    tally = ", ".join(f"{status_names[c]} {n:,}" for c, n in zip(codes, counts))
    print(f"recopt allocate: {len(demands):,} demands from {args.demands} allocated by "
          f"{batch.method} in {seconds:.3f} s ({tally}); written to {args.out}")
    if args.strict and np.any(batch.status != int(Status.FEASIBLE)):
        return EXIT_NOT_FEASIBLE
    return 0


def _numbers(values: Any) -> list[str]:
    """Each value as the shortest text that reads back to it; empty where not finite."""
    import numpy as np

    out = list(map(repr, values.tolist()))
    for i in np.flatnonzero(~np.isfinite(values)).tolist():
        out[i] = ""
    return out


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
