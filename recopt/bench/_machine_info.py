"""The machine and software versions a benchmark reports beside its figures."""

from __future__ import annotations

import os
import platform
import time

import numpy as np

__all__ = ["machine_info"]


def machine_info() -> dict[str, str]:
    """The machine a benchmark ran on, for its report: ``cpu`` (the model name from
    /proc/cpuinfo where there is one), ``cores``, the ``python``, ``numpy`` and ``numba``
    versions, and the ``date`` (YYYY-MM-DD)."""
    import numba

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu": cpu, "cores": str(os.cpu_count()), "python": platform.python_version(),
            "numpy": np.__version__, "numba": numba.__version__,
            "date": time.strftime("%Y-%m-%d")}
