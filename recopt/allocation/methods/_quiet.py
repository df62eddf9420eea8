"""Keep solver libraries' unasked-for output off the terminal, without touching other threads.

Two libraries print although asked not to:

* qpOASES prints its licence banner from C to file descriptor 1 the first time CasADi
  instantiates it (the first solve of a new solver), never again afterwards.
  :func:`c_stdout_silenced` points descriptor 1 at the null device for a block. That is
  process-wide, so recopt uses it only while an allocator is *built* (one warm-up solve),
  never on the real-time path, and under a process-wide lock so that concurrent builds
  restore the descriptor in the right order.
* OSQP 1.x prints "Polishing not needed - no active set detected at optimal point" on
  polished solves with an empty active set, whatever ``verbose`` says (osqp/osqp issue
  785), and "ERROR in osqp_update_data_mat ..." for matrices that overflow, both through
  Python's ``sys.stdout``. :func:`python_stdout_muted` drops what the *calling thread*
  writes to ``sys.stdout`` during the block; other threads' output passes through.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
import threading
from collections.abc import Iterator
from typing import Any, TextIO

__all__ = ["c_stdout_silenced", "python_stdout_muted"]

_fd_lock = threading.Lock()
_proxy_lock = threading.Lock()


def _flush_c_stdio() -> None:
    """Flush C's stdio buffers, so that buffered output lands where fd 1 points now."""
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # pragma: no cover - no libc symbol table
        pass


@contextlib.contextmanager
def c_stdout_silenced() -> Iterator[None]:
    """Point fd 1 at the null device while the block runs (a no-op without a real fd 1).

    Process-wide: for building solvers, not for the real-time path.
    """
    with _fd_lock:
        try:
            fd = sys.__stdout__.fileno() if sys.__stdout__ is not None else 1
            saved = os.dup(fd)
        except (OSError, ValueError, AttributeError):
            yield
            return
        try:
            if sys.__stdout__ is not None:
                sys.__stdout__.flush()
            _flush_c_stdio()
            null = os.open(os.devnull, os.O_WRONLY)
            try:
                os.dup2(null, fd)
            finally:
                os.close(null)
            yield
        finally:
            _flush_c_stdio()  # what C buffered during the block goes to the null device
            os.dup2(saved, fd)
            os.close(saved)


class _MutingStream:
    """Stands in for ``sys.stdout``: drops writes of muted threads, forwards the rest."""

    def __init__(self, target: TextIO) -> None:
        self.target = target
        self.muted: set[int] = set()
        self.users = 0

    def write(self, s: str) -> int:
        if threading.get_ident() in self.muted:
            return len(s)
        return self.target.write(s)

    def flush(self) -> None:
        self.target.flush()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.target, name)


_proxy: _MutingStream | None = None


@contextlib.contextmanager
def python_stdout_muted() -> Iterator[None]:
    """Drop what the calling thread writes to ``sys.stdout`` while the block runs.

    While any thread is inside such a block, ``sys.stdout`` is a proxy that forwards every
    other thread's writes to the stream it replaced; the last thread out puts that stream
    back (unless someone else replaced ``sys.stdout`` meanwhile).
    """
    global _proxy
    ident = threading.get_ident()
    with _proxy_lock:
        if _proxy is None or sys.stdout is not _proxy:
            _proxy = _MutingStream(sys.stdout)
            sys.stdout = _proxy
        proxy = _proxy
        proxy.muted.add(ident)
        proxy.users += 1
    try:
        yield
    finally:
        with _proxy_lock:
            proxy.muted.discard(ident)
            proxy.users -= 1
            if proxy.users == 0:
                if sys.stdout is proxy:
                    sys.stdout = proxy.target
                if _proxy is proxy:
                    _proxy = None
