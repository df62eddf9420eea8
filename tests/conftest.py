"""Shared fixtures: the virtual sREC, one rig measurement and the model fitted to it.

The suite never touches the user's cache (``~/.cache/recopt``): before recopt is imported,
``RECOPT_CACHE_DIR`` is set to a temporary folder of this session (mode 0700, removed at
exit), which the subprocesses the tests start inherit through ``os.environ``; numba's
compiled pipeline is kept there, so only the session's first process compiles it."""

from __future__ import annotations

import atexit
import math
import os
import shutil
import tempfile

SESSION_CACHE = tempfile.mkdtemp(prefix="recopt-test-cache-")
os.environ["RECOPT_CACHE_DIR"] = SESSION_CACHE
atexit.register(shutil.rmtree, SESSION_CACHE, ignore_errors=True)

import numpy as np  # noqa: E402  (after the cache is set)
import pytest  # noqa: E402

import recopt  # noqa: E402


@pytest.fixture(scope="session")
def plant() -> recopt.VirtualSREC:
    return recopt.virtual_srec()


@pytest.fixture(scope="session")
def measurement(plant) -> recopt.RigMeasurement:
    return recopt.VirtualRig(plant, seed=0).measure()


@pytest.fixture(scope="session")
def torque_map(measurement) -> recopt.TorqueMap:
    return measurement.torque_map


@pytest.fixture(scope="session")
def model(torque_map) -> recopt.RECModel:
    return recopt.fit(torque_map)


@pytest.fixture(scope="session")
def dense_grid(plant):
    """A dense grid over the working range and the 0.4–6 bar box (rad, bar)."""
    lo, hi = plant.theta_range
    th = np.linspace(lo, hi, 46)
    p = np.linspace(0.4, 6.0, 15)
    return np.meshgrid(th, p, p, indexing="ij")


DEG = math.pi / 180.0


@pytest.fixture(scope="session")
def pam() -> recopt.VirtualMusclePair:
    return recopt.virtual_muscle_pair()


@pytest.fixture(scope="session")
def pam_measurement(pam) -> recopt.RigMeasurement:
    return recopt.VirtualRig(pam, recopt.pam_rig_protocol(), seed=0).measure()


@pytest.fixture(scope="session")
def spline_model(pam_measurement) -> recopt.SplineModel:
    """The spline model of the virtual muscle pair (nonlinear in pressure)."""
    return recopt.fit(pam_measurement.torque_map, pressure_model="spline")


@pytest.fixture(scope="session")
def model_for(model, spline_model):
    """The test model a method allocates: the sREC's linear one, or the muscle pair's
    spline one for the methods of nonlinear models."""
    from recopt.allocation import METHODS

    return lambda method: model if "linear" in METHODS[method].families else spline_model


@pytest.fixture(scope="session")
def corpus_models() -> dict[str, recopt.SplineModel]:
    """The spline model fitted to every member of the actuator corpus, by name, in the
    corpus' order (measured and fitted once per session: tests/corpus.py)."""
    from corpus import fitted_corpus

    return {f.member.name: f.model for f in fitted_corpus()}
