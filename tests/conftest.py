"""Shared fixtures: the virtual sREC, one rig measurement and the model fitted to it."""

from __future__ import annotations

import math

import numpy as np
import pytest

import recopt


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
