"""The actuator corpus measured on the virtual rig and fitted with the spline family,
once per test session (:func:`fitted_corpus`; the ``corpus_models`` fixture in
conftest.py gives the models by name).

The measuring and fitting runs in one child process with a single BLAS thread. In this
process the fits' small least-squares solves run OpenBLAS' default two threads, which on a
shared two-core machine wait for each other: the seven fits then took 63 s instead of 8 s
(measured on this machine under a load average of 5); one thread does not depend on the
load. The child returns the models and maps pickled (both are plain data); each member's
measuring-plus-fitting time is kept in :data:`FIT_SECONDS` (0.7–2.6 s each, ≈ 9 s in all
here)."""

from __future__ import annotations

import functools
import os
import pickle
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import recopt
from recopt.plant import CorpusMember, actuator_corpus

#: Wall-clock seconds this session's child spent measuring and fitting each member.
FIT_SECONDS: dict[str, float] = {}


@dataclass(frozen=True)
class FittedMember:
    """A corpus member with its rig measurement and the spline model fitted to it."""

    member: CorpusMember
    torque_map: recopt.TorqueMap
    model: recopt.SplineModel


def measure_and_fit() -> list[tuple[str, recopt.TorqueMap, recopt.SplineModel, float]]:
    """Every member measured by ``VirtualRig(plant, protocol, seed=0)`` and fitted by
    ``recopt.fit(..., pressure_model="spline")``: (name, map, model, seconds)."""
    out = []
    for m in actuator_corpus():
        start = time.perf_counter()
        tm = recopt.VirtualRig(m.plant, m.protocol, seed=0).measure().torque_map
        model = recopt.fit(tm, pressure_model="spline")
        out.append((m.name, tm, model, time.perf_counter() - start))
    return out


@functools.lru_cache(maxsize=1)
def fitted_corpus() -> tuple[FittedMember, ...]:
    """The corpus fitted once (in a child process with one BLAS thread), in its order."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
               MKL_NUM_THREADS="1")
    with tempfile.TemporaryDirectory(prefix="recopt-corpus-") as tmp:
        path = Path(tmp) / "corpus.pickle"
        run = subprocess.run([sys.executable, __file__, str(path)], env=env,
                             capture_output=True, text=True)
        if run.returncode != 0:
            raise RuntimeError(f"fitting the corpus failed:\n{run.stderr}")
        results = pickle.loads(path.read_bytes())
    members = {m.name: m for m in actuator_corpus()}
    out = []
    for name, tm, model, seconds in results:
        FIT_SECONDS[name] = seconds
        out.append(FittedMember(members[name], tm, model))
    return tuple(out)


if __name__ == "__main__":
    Path(sys.argv[1]).write_bytes(pickle.dumps(measure_and_fit()))
