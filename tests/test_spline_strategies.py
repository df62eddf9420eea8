"""The random monotone spline models of spline_strategies.py: valid files, monotone in
each chamber's pressure, every evaluation finite and within the caps, and the features
the strategy promises (flat slack regions, kinks, very different chambers, knots close to
the format's floor) are really drawn."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, Phase, find, given, settings
from spline_strategies import (
    GAP_FLOOR,
    derivative_bound,
    derivative_coefficients,
    monotone_spline_models,
)

import recopt
from recopt.model._limits import MAX_TABLE_VALUE
from recopt.model._spline import MIN_KNOT_GAP

FAST = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _grid(model, n=41):
    th = np.linspace(*model.theta_range, n)
    p = np.linspace(*model.pressure_range, n)
    return np.meshgrid(th, p, indexing="ij")


@FAST
@given(model=monotone_spline_models())
def test_every_drawn_model_is_monotone_in_its_own_pressure(model):
    T, P = _grid(model)
    for c in (1, 2):
        tau = model.chamber_torque(c, T, P)
        scale = max(float(np.max(np.abs(tau))), 1e-300)
        assert np.all(np.diff(tau, axis=1) >= -1e-12 * scale)
        assert np.all(model.coefficients[c - 1][:, 1:] >= model.coefficients[c - 1][:, :-1])


@FAST
@given(model=monotone_spline_models())
def test_every_evaluation_is_finite_and_within_the_caps(model):
    """Evaluated at random points, independently of the strategy's bound: c, τ, K and the
    linearisation E, r stay finite and below MAX_TABLE_VALUE (τ sums three chamber values
    and r adds E·p, so they get the factor that sum can reach)."""
    rng = np.random.default_rng(0)
    th = rng.uniform(*model.theta_range, 200)
    p1, p2 = rng.uniform(*model.pressure_range, (2, 200))
    E, r = model.matrices(th, p1, p2)
    p_top = max(abs(v) for v in model.pressure_range)
    for values, factor in ((model.chamber_torque(1, th, p1), 1.0), (E, 2.0),
                           (model.stiffness(th, p1, p2), 3.0), (r, 3.0 + 4.0 * p_top)):
        assert np.all(np.isfinite(values))
        assert np.max(np.abs(values)) <= factor * MAX_TABLE_VALUE


@settings(max_examples=15, deadline=None)
@given(model=monotone_spline_models())
def test_a_drawn_model_survives_its_file(model, tmp_path_factory):
    path = model.save(tmp_path_factory.mktemp("spline") / "m.json")
    assert recopt.model.load(path) == model


def test_the_derivative_bound_bounds_the_derivative():
    """The B-spline derivative coefficients against finite differences of the spline."""
    model = find(monotone_spline_models(max_basis=8),
                 lambda m: np.ptp(m.coefficients[1]) > 0)
    bound = derivative_bound(model.coefficients[1], model.knots_theta, model.knots_pressure)
    T, P = _grid(model, 201)
    k = model.stiffness(T, 0.0, P)  # chamber 2's −∂c₂/∂θ plus the passive part
    base = model.stiffness(T, 0.0, 0.0)
    assert np.max(np.abs(k - base)) <= 2 * bound * (1 + 1e-9)
    d = derivative_coefficients(model.coefficients[1], model.knots_pressure, 1)
    assert d.shape == (model.coefficients.shape[1], model.coefficients.shape[2] - 1)
    assert np.all(d >= 0)  # non-decreasing coefficients: a non-negative derivative


def _flat_region(m):
    dp = derivative_coefficients(m.coefficients[0], m.knots_pressure, 1)
    return bool(np.any(dp == 0) and np.any(dp > 0))


def _kink(m):
    steps = np.diff(m.coefficients[0], axis=1)
    positive = steps[steps > 0]
    return bool(positive.size > 4 and positive.max() > 1e3 * np.median(positive))


def _different_chambers(m):
    a, b = (np.ptp(c) for c in m.coefficients)
    return bool(min(a, b) > 0 and max(a, b) > 1e4 * min(a, b))


def _tight_knots(m):
    inner = m.knots_theta[3:-3]
    gaps = np.diff(inner) / (inner[-1] - inner[0])
    return bool(gaps.size > 3 and gaps.min() < 10 * MIN_KNOT_GAP)


def _large(m):
    return max(m.coefficients.shape[1:]) > 48


PROMISES = (_flat_region, _kink, _different_chambers, _tight_knots, _large)


def test_the_strategy_draws_what_it_promises():
    """In 200 draws (generation only, no shrinking, derandomised): each feature at least
    once, and no knot gap below the format's floor."""
    seen: set[str] = set()

    @settings(max_examples=200, deadline=None, phases=[Phase.generate], derandomize=True,
              database=None, suppress_health_check=[HealthCheck.too_slow])
    @given(model=monotone_spline_models())
    def draw(model):
        seen.update(p.__name__ for p in PROMISES if p(model))
        for knots in (model.knots_theta, model.knots_pressure):
            inner = knots[3:-3]
            assert np.min(np.diff(inner)) >= MIN_KNOT_GAP * (inner[-1] - inner[0])

    draw()
    assert seen == {p.__name__ for p in PROMISES}
    assert GAP_FLOOR > MIN_KNOT_GAP
