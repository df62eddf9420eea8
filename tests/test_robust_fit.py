"""Issue 22, item 22: a few spikes in a rig's CSV no longer bend the fitted model.

3 of the virtual rig's 532 torque readings raised by 40 N·m made the plain least-squares
model's error against the plant grow 8x (issue: 0.111 -> 0.863 N·m RMS). The robust fit
(the default, ``robust=True``) must stay within 1.2x of the clean fit, for both families,
judged against the plant as docs/model.md validates: random (θ, p1, p2) over the measured
angle range and the 0.4-6 bar box.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import recopt
from recopt import TorqueMap

SPIKE_NM = 40.0


def _spiked(tm: TorqueMap, seed: int) -> tuple[TorqueMap, np.ndarray]:
    rng = np.random.default_rng(seed)
    rows = rng.choice(len(tm), 3, replace=False)
    torque = tm.torque.copy()
    torque[rows] += SPIKE_NM
    return TorqueMap(tm.chamber, tm.theta, tm.pressure, torque, tm.sweep,
                     source="spiked.csv"), rows


def _plant_rms(model, plant, n: int = 20_000) -> float:
    """Torque RMS error (N·m) of the model against the plant at random in-range points."""
    rng = np.random.default_rng(0)
    lo, hi = model.theta_range
    th = rng.uniform(lo, hi, n)
    p1, p2 = rng.uniform(0.4, 6.0, n), rng.uniform(0.4, 6.0, n)
    return float(np.sqrt(np.mean((model.torque(th, p1, p2) - plant.joint_torque(th, p1, p2))**2)))


def _fit(tm: TorqueMap, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", recopt.FitWarning)  # the spikes are warned about
        return recopt.fit(tm, **kwargs)


def _spiked_points(tm: TorqueMap, rows: np.ndarray, report) -> None:
    """The down-weighted points of the report are exactly the spiked captures' points."""
    spiked = {(int(tm.chamber[i]), float(tm.theta[i]), float(tm.pressure[i])) for i in rows}
    down = {(ch.chamber, float(ch.theta[k]), float(ch.pressure[k]))
            for ch in report.chambers for k in ch.downweighted}
    assert down == spiked
    for ch in report.chambers:
        assert ch.weights.shape == ch.residual.shape
        assert np.all((ch.weights > 0) & (ch.weights <= 1))
        # a spike of 40 N·m (20 after sweep averaging) lies far out: weight well below 0.1
        assert np.all(ch.weights[ch.downweighted] < 0.1)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_spikes_do_not_bend_the_linear_fit(plant, torque_map, model, seed):
    clean = _plant_rms(model, plant)  # measured 0.090 N·m
    tm, rows = _spiked(torque_map, seed)
    robust = _fit(tm)
    plain = _fit(tm, robust=False)
    assert _plant_rms(robust, plant) <= 1.2 * clean  # measured 1.00-1.10x
    assert _plant_rms(plain, plant) > 3 * clean  # measured 7.8-8.8x: the failure
    _spiked_points(tm, rows, robust.fit_report)
    assert all(ch.downweighted.size == 0 for ch in plain.fit_report.chambers)


def test_a_clean_map_is_fitted_exactly_as_by_plain_least_squares(torque_map, model):
    """The default changed from plain to robust; on a clean map nothing moves, bit for bit
    (no residual lies beyond 8 robust standard deviations: at most 2.7)."""
    plain = recopt.fit(torque_map, robust=False)
    for a, b in zip((*model.alpha, *model.beta), (*plain.alpha, *plain.beta)):
        np.testing.assert_array_equal(a, b)
    assert model.metadata["fit"] == plain.metadata["fit"]
    for ch in model.fit_report.chambers:
        np.testing.assert_array_equal(ch.weights, np.ones(ch.n_points))


def test_spikes_do_not_bend_the_spline_fit(pam, pam_measurement, spline_model):
    """The muscle pair's spline family, judged the same way (clean: 0.195 N·m)."""
    tm = pam_measurement.torque_map
    clean = _plant_rms(spline_model, pam)
    assert all(ch.downweighted.size == 0 for ch in spline_model.fit_report.chambers)
    spiked, rows = _spiked(tm, 0)
    robust = _fit(spiked, pressure_model="spline")
    assert _plant_rms(robust, pam) <= 1.2 * clean  # measured 1.05x (plain: 3.3x)
    _spiked_points(spiked, rows, robust.fit_report)


def test_robust_must_be_a_bool(torque_map):
    with pytest.raises(recopt.ModelError, match="robust must be True or False, got 'yes'"):
        recopt.fit(torque_map, robust="yes")
