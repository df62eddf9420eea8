"""The ``recopt`` command's entry point: parse, check the outputs, run the command, and
turn what it raises into one line on stderr and an exit status (see :mod:`recopt.cli`)."""

from __future__ import annotations

import sys
import warnings
from collections.abc import Sequence
from typing import Any

from ..errors import RecoptError
from .commands import build_parser
from .exit_status import EXIT_INTERNAL
from .outputs import check_outputs
from .strict_parsing import misspelt_first, one_value_each, unrecognized
from .text import one_line

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``recopt`` command; returns the exit status (see the module)."""
    parser = build_parser()
    misspelt_first(parser, list(sys.argv[1:] if argv is None else argv))
    args, extra = parser.parse_known_args(argv)
    if extra:
        unrecognized(parser, args.command, extra)
    one_value_each(parser, args)
    command = f"recopt {args.command}"

    def show(message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> None:
        print(f"{command}: warning: {one_line(str(message))}", file=sys.stderr)

    try:
        reason = check_outputs(args)
    except OSError as e:  # a path the system cannot even look at: too long, a loop
        reason = f"cannot use the path {e.filename}: {e.strerror or e}"
    if reason is not None:
        print(f"{command}: error: {one_line(reason)}", file=sys.stderr)
        return 2
    try:
        with warnings.catch_warnings():
            warnings.showwarning = show  # one line per warning, no source excerpt
            return int(args.func(args))
    except RecoptError as e:
        print(f"{command}: error: {one_line(str(e))}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader closed the pipe: stop quietly
        _silence_stdout()
        return 0
    except OSError as e:  # unreadable input, unwritable output, a full disk
        what = f"{e.strerror or e}: {e.filename}" if e.filename else str(e)
        print(f"{command}: error: {one_line(what)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{command}: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print(f"{command}: error: out of memory", file=sys.stderr)
        return 2
    except OverflowError as e:  # e.g. a pressure of 1e300 bar squared
        print(f"{command}: error: a number is too large to compute with ({one_line(str(e))})",
              file=sys.stderr)
        return 2
    except Exception as e:  # a bug: one line all the same, never a traceback
        print(f"{command}: internal error: {type(e).__name__}: {one_line(str(e))} (a bug "
              "in recopt; please report it with the command line)", file=sys.stderr)
        return EXIT_INTERNAL


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's last flush at exit does not
    raise a second BrokenPipeError (the recipe of Python's signal documentation)."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout without a file descriptor (captured in tests)
        pass
