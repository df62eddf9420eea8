"""The nonlinear allocation is the global optimum, certified: checked against references
that share none of its code — a dense grid polished by scipy (weighted), and the
prioritised error's level curve traced by root finding (with a priority) — and against
IPOPT, on the examples that recopt's earlier local search got wrong."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq, minimize_scalar
from spline_strategies import monotone_spline_models

from recopt import Allocator, Status
from recopt.allocation.kernels.branch_and_bound import CERT_REL
from recopt.allocation.reference import dense_grid_optimum


def _demands(model, n, seed, noise=(6.0, 8.0)):
    """Attainable demands plus noise (N·m, N·m/rad): many out of reach, some not."""
    rng = np.random.default_rng(seed)
    lo, hi = model.theta_range
    th = rng.uniform(lo, hi, n)
    p1, p2 = rng.uniform(0.4, 6.0, n), rng.uniform(0.4, 6.0, n)
    tau = np.asarray(model.torque(th, p1, p2)) + rng.normal(0, noise[0], n)
    k = np.asarray(model.stiffness(th, p1, p2)) + rng.normal(0, noise[1], n)
    return th, tau, k


def _objective(model, weights, th, tau, k, p1, p2):
    et = np.asarray(model.torque(th, p1, p2)) - tau
    ek = np.asarray(model.stiffness(th, p1, p2)) - k
    return weights[0] * et**2 + weights[1] * ek**2


def test_a_demand_the_local_search_left_singular_with_p_min_0_is_met(spline_model):
    """The issue's example: (0.948, 0.0) bar SINGULAR with a stiffness error of 8 N·m/rad,
    where IPOPT meets the demand. The certified search meets it too."""
    a = Allocator(spline_model, method="nonlinear", p_min=0.0)
    r = a.allocate(-0.23463, -0.55547, 10.3505)
    assert r.status is Status.FEASIBLE
    assert abs(r.torque_error) < 1e-7 and abs(r.stiffness_error) < 1e-7
    # independently: the model's own evaluation at the returned pressures
    assert spline_model.stiffness(-0.23463, r.p1, r.p2) == pytest.approx(10.3505, abs=1e-7)


def test_a_compromise_the_local_search_got_2_percent_wrong_is_no_worse_than_ipopt(
        spline_model):
    """The issue's example: (0.4, 0.4) bar SATURATED, 2.3 % worse than IPOPT."""
    w = (1.0, 1.0)
    args = (0.042267, 24.7487, -14.5421)
    ours = Allocator(spline_model, method="nonlinear", weights=w).allocate(*args)
    ipopt = Allocator(spline_model, method="ipopt", weights=w).allocate(*args)
    f_ours = _objective(spline_model, w, args[0], args[1], args[2], ours.p1, ours.p2)
    f_ipopt = _objective(spline_model, w, args[0], args[1], args[2], ipopt.p1, ipopt.p2)
    assert ours.status is Status.SATURATED
    assert f_ours <= f_ipopt * (1 + CERT_REL) + 1e-9


@pytest.mark.parametrize("weights", [(1.0, 0.01), (1.0, 1.0)])
def test_the_weighted_optimum_is_the_dense_grid_optimum(spline_model, weights):
    """Against a 201 × 201 grid polished by L-BFGS-B (``dense_grid_optimum``): never worse
    than it by more than the certificate's tolerance (1e-9 relative; the reference's own
    absolute slack, 1e-9, covers its polish's stopping rule), and every result certified
    (no ITERATION_LIMIT) on these 150 demands."""
    th, tau, k = _demands(spline_model, 150, seed=11)
    a = Allocator(spline_model, method="nonlinear", weights=weights)
    b = a.allocate_batch(th, tau, k)
    _, _, f_ref = dense_grid_optimum(a, th, tau, k)
    f = _objective(spline_model, weights, th, tau, k, np.asarray(b.p1), np.asarray(b.p2))
    assert np.all(f <= f_ref * (1 + CERT_REL) + 1e-9), np.max(f - f_ref)
    assert not np.any(np.asarray(b.status) == Status.ITERATION_LIMIT)


def _least_on_level_curve(model, th, tau_d, k_d, lo, hi, n=160):
    """With torque priority and an attainable torque: the least |stiffness error| over the
    points of the box where the torque is τ_d, by tracing that curve: for each p₁ of a
    grid the p₂ that meet τ_d (brentq between sign changes on a p₂ grid), then the best
    of those polished along the curve (minimize_scalar in p₁)."""
    g = np.linspace(lo, hi, n)

    def on_curve(p1):
        e = np.asarray(model.torque(th, p1, g)) - tau_d
        out = []
        for j in np.nonzero(np.sign(e[:-1]) * np.sign(e[1:]) <= 0)[0]:
            f = lambda p2: float(model.torque(th, p1, p2)) - tau_d  # noqa: E731
            p2 = g[j] if f(g[j]) == 0 else brentq(f, g[j], g[j + 1], xtol=1e-14)
            out.append(abs(float(model.stiffness(th, p1, p2)) - k_d))
        return min(out) if out else 1e300

    vals = np.array([on_curve(p) for p in g])
    i = int(np.argmin(vals))
    if vals[i] >= 1e300:
        return np.inf
    a, b = g[max(i - 1, 0)], g[min(i + 1, n - 1)]
    res = minimize_scalar(on_curve, bounds=(a, b), method="bounded",
                          options={"xatol": 1e-12})
    return min(vals[i], float(res.fun))


def test_with_torque_priority_the_stiffness_error_is_the_least_on_the_torque_curve(
        spline_model):
    """Torque priority, attainable torques, stiffness often out of reach: the torque is
    met to the certificate's band and the stiffness error is no larger than the least on
    the traced level curve (plus 1e-6 N·m/rad: the trace's grid and polish)."""
    th, tau, k = _demands(spline_model, 30, seed=5, noise=(0.5, 12.0))
    a = Allocator(spline_model, method="nonlinear", priority="torque")
    b = a.allocate_batch(th, tau, k)
    checked = 0
    for i in range(th.size):
        ref = _least_on_level_curve(spline_model, th[i], tau[i], k[i], 0.4, 6.0)
        if not np.isfinite(ref):
            continue  # the torque is out of reach: nothing to trace
        checked += 1
        assert b.status[i] != Status.ITERATION_LIMIT
        assert abs(b.torque_error[i]) <= 1e-6
        assert abs(b.stiffness_error[i]) <= ref + 1e-6, (i, b.stiffness_error[i], ref)
    assert checked >= 20


def test_feasible_is_said_exactly_of_an_answer_that_meets_the_demand(spline_model):
    """The status describes the returned pressures: FEASIBLE only where both errors, from
    the model's own evaluation there, are within the certificate's "met" (1e-9 of the
    demand's scales, below 1e-6 here); a compromise (SATURATED, SINGULAR) misses by
    more, on 300 demands, p_min 0 and 0.4."""
    for p_min in (0.0, 0.4):
        th, tau, k = _demands(spline_model, 150, seed=3)
        b = Allocator(spline_model, method="nonlinear", p_min=p_min).allocate_batch(th, tau, k)
        p1, p2 = np.asarray(b.p1), np.asarray(b.p2)
        miss = np.maximum(np.abs(np.asarray(spline_model.torque(th, p1, p2)) - tau),
                          np.abs(np.asarray(spline_model.stiffness(th, p1, p2)) - k))
        st = np.asarray(b.status)
        assert np.all(miss[st == Status.FEASIBLE] <= 1e-6)
        assert np.all(miss[(st == Status.SATURATED) | (st == Status.SINGULAR)] > 1e-9)
        assert np.sum(st == Status.FEASIBLE) > 30


# -- the whole actuator corpus (recopt.plant.actuator_corpus), and random spline models --

CORPUS = ["recopt-pam", "chou-hannaford", "tondu-lopez-late", "festo-dmsp20", "unequal-pair",
          "cam-pair", "stiffening-rec"]


def test_the_corpus_list_here_is_the_corpus():
    from recopt.plant import actuator_corpus

    assert CORPUS == [m.name for m in actuator_corpus()]


@pytest.mark.parametrize("name", CORPUS)
@pytest.mark.parametrize("weights", [(1.0, 1.0), (1e-6, 1.0)])
def test_on_every_actuator_the_weighted_optimum_is_the_dense_grid_optimum(
        corpus_models, name, weights):
    """Every member of the corpus, an even and an extreme weighting: never worse than the
    polished dense grid by more than 1e-9 relative (+ 1e-9 absolute, the reference's own
    stopping slack), and certified, on 30 demands each (``recopt bench --plant pam`` runs
    all four weightings of the issue, both priorities, p_min 0 and a rate limit on 2,000
    demands per member and setting: benchmarks/results/nonlinear.md)."""
    m = corpus_models[name]
    th, tau, k = _demands(m, 30, seed=21)
    a = Allocator(m, method="nonlinear", weights=weights)
    b = a.allocate_batch(th, tau, k)
    _, _, f_ref = dense_grid_optimum(a, th, tau, k)
    f = _objective(m, weights, th, tau, k, np.asarray(b.p1), np.asarray(b.p2))
    assert np.all(f <= f_ref * (1 + CERT_REL) + 1e-9), (np.argmax(f - f_ref), np.max(f - f_ref))
    assert not np.any(np.asarray(b.status) == Status.ITERATION_LIMIT)


@pytest.mark.parametrize("name", CORPUS)
def test_on_every_actuator_the_torque_priority_is_the_least_on_the_level_curve(
        corpus_models, name):
    """Torque priority, p_min 0 (the slack region included), against the traced level
    curve (as above) on 8 demands each."""
    m = corpus_models[name]
    th, tau, k = _demands(m, 8, seed=23, noise=(0.5, 12.0))
    b = Allocator(m, method="nonlinear", priority="torque", p_min=0.0).allocate_batch(
        th, tau, k)
    for i in range(th.size):
        ref = _least_on_level_curve(m, th[i], tau[i], k[i], 0.0, 6.0, n=120)
        if not np.isfinite(ref):
            continue
        assert b.status[i] != Status.ITERATION_LIMIT
        assert abs(b.torque_error[i]) <= 1e-6
        assert abs(b.stiffness_error[i]) <= ref + 1e-6, (i, b.stiffness_error[i], ref)


@given(model=monotone_spline_models(max_basis=12), seed=st.integers(0, 2**16))
@settings(max_examples=12, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
def test_on_random_monotone_spline_models_the_optimum_is_the_dense_grid_optimum(model, seed):
    """Random models of the file format (flat regions, kinks, chambers decades apart,
    knots near the format's floor): in the box, finite, never worse than the polished
    dense grid (1e-9 relative + 1e-9 of the objective's scale), on 12 demands each."""
    lo, hi = model.pressure_range
    p_min, p_max = max(lo, 0.0) + 0.05 * (hi - max(lo, 0.0)), hi
    a = Allocator(model, method="nonlinear", p_min=p_min, p_max=p_max, weights=(1.0, 1.0))
    rng = np.random.default_rng(seed)
    th = rng.uniform(*model.theta_range, 12)
    q1, q2 = rng.uniform(p_min, p_max, 12), rng.uniform(p_min, p_max, 12)
    tau = np.asarray(model.torque(th, q1, q2))
    k = np.asarray(model.stiffness(th, q1, q2))
    scale = np.abs(tau) + np.abs(k) + 1e-30
    tau = tau + rng.normal(0, 1, 12) * 0.3 * scale
    k = k + rng.normal(0, 1, 12) * 0.3 * scale
    b = a.allocate_batch(th, tau, k)
    p1, p2 = np.asarray(b.p1), np.asarray(b.p2)
    assert np.all(np.isfinite(p1) & np.isfinite(p2))
    assert np.all((p1 >= p_min) & (p1 <= p_max) & (p2 >= p_min) & (p2 <= p_max))
    _, _, f_ref = dense_grid_optimum(a, th, tau, k, n=101)
    f = _objective(model, (1.0, 1.0), th, tau, k, p1, p2)
    assert np.all(f <= f_ref * (1 + 1e-9) + 1e-9 * (scale**2)), np.max(f - f_ref)
