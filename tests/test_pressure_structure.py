"""The linear fit's pressure-structure test: it fires on maps nonlinear in pressure (every
muscle map of the actuator corpus, the virtual muscle pair) and not on the virtual sREC
measured with noise; its numbers agree with an independent refit of the extended model
(calibration: benchmarks/calibrate_pressure_structure.py)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import recopt
from recopt.errors import FitWarning
from recopt.model._linear_fit import (
    PRESSURE_STRUCTURE_WARN,
    PRESSURE_TERMS_ANGLE_DEGREE,
    PRESSURE_TERMS_POWERS,
    design_matrix,
)


def _linear_fit(tm: recopt.TorqueMap) -> recopt.RECModel:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FitWarning)  # a muscle's linear fit is poor: expected
        return recopt.fit(tm)


def test_it_fires_on_every_map_nonlinear_in_pressure(pam_measurement):
    from corpus import fitted_corpus

    maps = {f.member.name: f.torque_map for f in fitted_corpus()}
    maps["virtual muscle pair"] = pam_measurement.torque_map
    for name, tm in maps.items():
        report = _linear_fit(tm).fit_report
        for c in report.chambers:
            assert c.shows_pressure_structure, (name, c.chamber, c.pressure_structure)
            assert c.pressure_structure >= PRESSURE_STRUCTURE_WARN
        hint = report.pressure_structure_hint
        assert hint is not None and "--pressure-model spline" in hint, name
        # the number that shows it, as the report prints it
        assert f"{100 * report.chambers[0].pressure_structure:.1f} %" in hint


@pytest.mark.parametrize(("seed", "noise"), [(0, 0.03), (1, 0.03), (2, 0.3)])
def test_it_does_not_fire_on_the_srec_measured_with_noise(seed, noise):
    protocol = recopt.RigProtocol(torque_noise=noise, torque_tolerance=max(0.15, 5 * noise))
    tm = recopt.VirtualRig(recopt.virtual_srec(), protocol, seed=seed).measure().torque_map
    report = recopt.fit(tm).fit_report
    assert report.pressure_structure_hint is None
    for c in report.chambers:
        assert not c.shows_pressure_structure
        assert 0.0 <= c.pressure_structure < PRESSURE_STRUCTURE_WARN
        assert 0.0 <= c.pressure_structure_share <= 1.0


def test_the_statistic_equals_a_refit_of_the_extended_model(model, torque_map):
    """Independently: fit the torque (not the residuals) with the extended design matrix by
    numpy's lstsq; the fall of the residual sum of squares gives the same statistic."""
    avg = torque_map.averaged()
    for c in model.fit_report.chambers:
        idx = avg.rows(c.chamber)
        theta, p, y = avg.theta[idx], avg.pressure[idx], avg.torque[idx]
        x = (theta - model.center) / model.scale
        A = design_matrix(x, p, 4, 5)
        u = p / p.max()
        extra = [x[:, None] ** np.arange(PRESSURE_TERMS_ANGLE_DEGREE + 1) * (u**m)[:, None]
                 for m in PRESSURE_TERMS_POWERS]
        X = np.hstack([A, *extra])
        rss0 = float(np.sum((y - A @ np.linalg.lstsq(A, y, rcond=None)[0]) ** 2))
        rss1 = float(np.sum((y - X @ np.linalg.lstsq(X, y, rcond=None)[0]) ** 2))
        tss = float(np.sum((y - y.mean()) ** 2))
        assert c.pressure_structure == pytest.approx(math.sqrt((rss0 - rss1) / tss), rel=1e-6)
        assert c.pressure_structure_share == pytest.approx((rss0 - rss1) / rss0, rel=1e-6)


def _synthetic_map(curvature: float, levels: int = 7) -> recopt.TorqueMap:
    """Both chambers τ = (2 + x)·p + 3x + curvature·p², on a grid, with 0.01 N·m noise."""
    rng = np.random.default_rng(0)
    th = np.radians(np.linspace(0, 45, 19))
    p = np.linspace(0, 6, levels)
    T, P = np.meshgrid(th, p, indexing="ij")
    x = (T - T.mean()) / (np.ptp(th) / 2)
    tau = (2 + x) * P + 3 * x + curvature * P**2
    rows = T.size
    return recopt.TorqueMap(np.repeat([1, 2], rows), np.tile(T.ravel(), 2),
                            np.tile(P.ravel(), 2),
                            np.tile(tau.ravel(), 2) + 0.01 * rng.standard_normal(2 * rows))


def test_it_fires_on_curvature_in_pressure_and_not_without():
    assert recopt.fit(_synthetic_map(0.0)).fit_report.pressure_structure_hint is None
    bent = recopt.fit(_synthetic_map(0.3)).fit_report
    assert bent.pressure_structure_hint is not None
    assert all(c.pressure_structure_share > 0.99 for c in bent.chambers)


def test_two_pressure_levels_cannot_tell():
    report = recopt.fit(_synthetic_map(0.3, levels=2)).fit_report
    for c in report.chambers:
        assert math.isnan(c.pressure_structure) and not c.shows_pressure_structure
    assert report.pressure_structure_hint is None


def test_the_calibration_script_runs_and_separates_the_groups():
    """benchmarks/calibrate_pressure_structure.py on its smallest size (no sREC seed: the
    maps nonlinear in pressure only), so that it cannot rot."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[1] / "benchmarks" / "calibrate_pressure_structure.py"
    spec = importlib.util.spec_from_file_location("calibrate_pressure_structure", path)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    text = script.report(0)
    rows = [line for line in text.splitlines() if line.startswith("| ") and "| yes |" in line]
    assert len(rows) == 2 * (len(recopt.plant.actuator_corpus()) + 1)
    assert all(row.endswith("| fires |") for row in rows)
