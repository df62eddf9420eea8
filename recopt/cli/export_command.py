"""``recopt export-c``: the model and its exact allocator as C99 source."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from .arg_types import output_dir
from .options import add_allocator_arguments, add_force, allocator_kwargs
from .outputs import OutputPlan

if TYPE_CHECKING:
    from .parser import Commands

__all__ = ["add_parser"]


def add_parser(commands: Commands) -> None:
    """Add ``export-c`` to the ``recopt`` parser's ``commands``."""
    x = commands.add_parser("export-c", help="export the model and exact allocator as C99",
                            description="Write <prefix>.h and <prefix>.c: the model and the "
                            "exact allocator with bounds, weights and priority baked in; C99, "
                            "<math.h> only, no allocation.")
    x.add_argument("model", help="model JSON file")
    add_force(x)
    x.add_argument("--out", required=True, metavar="DIR", type=output_dir,
                   help="output folder")
    x.add_argument("--prefix", default="recopt", help="C prefix (default: recopt)")
    x.add_argument("--precision", choices=("double", "single"), default="double",
                   help="C type: double (default; bit for bit Python) or single (float "
                   "throughout, for single-precision FPUs such as the Cortex-M4F)")
    x.add_argument("--rate-limit", type=float, default=None, metavar="BAR_PER_CALL",
                   help="largest pressure step per call of <prefix>_allocate_rate, in bar "
                   "PER CALL, not bar/s (a rate of R bar/s at a control period of T s is "
                   "R*T); a step as wide as the whole pressure box never binds and warns "
                   "(default: none)")
    x.add_argument("--on-invalid", choices=("floor", "hold"), default="floor",
                   help="invalid input: both chambers at --p-min (floor, default) or the "
                   "previous allocation (hold)")
    add_allocator_arguments(x)
    x.set_defaults(func=run, plan=plan)


def plan(args: argparse.Namespace) -> OutputPlan:
    """What ``export-c`` reads and writes; a prefix that is no C identifier (it names the
    files) raises :class:`~recopt.errors.RecoptError`."""
    from ..codegen._export import check_prefix

    check_prefix(args.prefix)
    out = Path(args.out)
    return OutputPlan(inputs=[Path(args.model)], folders=[out],
                      files=[out / f"{args.prefix}.{ext}" for ext in ("h", "c")])


def run(args: argparse.Namespace) -> int:
    """Run ``export-c``: write ``<prefix>.h`` and ``<prefix>.c``."""
    from ..allocation import Allocator
    from ..codegen import export_c
    from ..model import load

    model = load(args.model)  # either family
    alloc = Allocator(model, **allocator_kwargs(args), rate_limit=args.rate_limit,
                      on_invalid=args.on_invalid)
    paths = export_c(model, alloc.settings, args.out, prefix=args.prefix,
                     source=str(args.model), precision=args.precision)
    print(f"recopt export-c: wrote {paths['header']} and {paths['source']} "
          f"({args.precision} precision)")
    return 0
