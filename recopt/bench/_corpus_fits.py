"""The actuator corpus measured on the virtual rig and fitted with the spline family, for
the corpus benchmark: in a child process with a single BLAS thread.

The fits' small least-squares solves run OpenBLAS' default two threads in a process that
has already loaded numpy; on a shared two-core machine those wait for each other (the
seven fits took 63 s instead of 8 s under a load average of 5, tests/corpus.py). A child
started with ``OPENBLAS_NUM_THREADS=1`` does not depend on the load. It returns the models
pickled (plain data).
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["fitted_corpus_models", "measure_and_fit"]


def measure_and_fit() -> list[tuple[str, Any]]:
    """Every member of :func:`recopt.plant.actuator_corpus`, measured by
    ``VirtualRig(plant, protocol, seed=0)`` and fitted by ``fit(..., pressure_model=
    "spline")``, as (name, model) in the corpus' order (as tests/corpus.py does)."""
    from ..model import fit
    from ..plant import VirtualRig, actuator_corpus

    out = []
    for m in actuator_corpus():
        tm = VirtualRig(m.plant, m.protocol, seed=0).measure().torque_map
        out.append((m.name, fit(tm, pressure_model="spline")))
    return out


def fitted_corpus_models() -> list[tuple[str, Any]]:
    """:func:`measure_and_fit` run in a child process with one BLAS thread.

    Raises
    ------
    RuntimeError
        If the child fails (its standard error in the message).
    """
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
               MKL_NUM_THREADS="1")
    with tempfile.TemporaryDirectory(prefix="recopt-corpus-") as tmp:
        path = Path(tmp) / "corpus.pickle"
        run = subprocess.run([sys.executable, "-m", __name__, str(path)], env=env,
                             capture_output=True, text=True)
        if run.returncode != 0:
            raise RuntimeError(f"measuring and fitting the corpus failed:\n{run.stderr}")
        return pickle.loads(path.read_bytes())


if __name__ == "__main__":
    Path(sys.argv[1]).write_bytes(pickle.dumps(measure_and_fit()))
