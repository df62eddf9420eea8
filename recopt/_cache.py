"""Where recopt keeps what it builds once per machine (compiled C libraries, numba's
compiled pipeline)."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["cache_root"]


def cache_root() -> Path:
    """``$RECOPT_CACHE_DIR``, else ``$XDG_CACHE_HOME/recopt``, else ``~/.cache/recopt``."""
    base = os.environ.get("RECOPT_CACHE_DIR")
    if base:
        return Path(base)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return Path(xdg) / "recopt" if xdg else Path.home() / ".cache" / "recopt"
