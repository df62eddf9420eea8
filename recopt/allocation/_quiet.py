"""Silence C libraries that print to stdout although asked not to.

OSQP 1.x prints "Polishing not needed - no active set detected at optimal point" on every
polished solve with an empty active set, whatever ``verbose`` says (osqp/osqp issue 785),
through Python's ``sys.stdout``; qpOASES prints its licence banner from C to file
descriptor 1 whenever CasADi instantiates it. Both are silenced for the duration of the
call: ``sys.stdout`` is swapped for the null device and descriptor 1 is pointed at it. The
redirection is process-wide: do not call these backends from several threads at once.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
from collections.abc import Iterator

__all__ = ["c_stdout_silenced"]

_devnull: int | None = None


class _NullStream(io.TextIOBase):
    """A text stream that discards what is written to it."""

    def write(self, s: str) -> int:
        return len(s)


_null_stream = _NullStream()


@contextlib.contextmanager
def c_stdout_silenced() -> Iterator[None]:
    """Point fd 1 at the null device while the block runs (a no-op without a real fd 1)."""
    global _devnull, _null_stream
    if _devnull is None:
        _devnull = os.open(os.devnull, os.O_WRONLY)
        _null_stream = open(os.devnull, "w")
    python_stdout = sys.stdout
    try:
        fd = sys.__stdout__.fileno() if sys.__stdout__ is not None else 1
        saved = os.dup(fd)
    except (OSError, ValueError, AttributeError):
        saved = None
    try:
        if saved is not None:
            if sys.__stdout__ is not None:
                sys.__stdout__.flush()
            os.dup2(_devnull, fd)
        sys.stdout = _null_stream
        yield
    finally:
        sys.stdout = python_stdout
        if saved is not None:
            os.dup2(saved, fd)
            os.close(saved)
