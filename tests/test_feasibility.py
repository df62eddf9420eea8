"""Attainable sets against brute force over the pressure box, and against the allocator."""

from __future__ import annotations

import math

import numpy as np
import pytest

import recopt
from recopt import Allocator, ConfigurationError, Status
from recopt.feasibility import (
    check_trajectory,
    envelopes,
    feasible_region,
    feasible_regions,
    floor_sensitivity,
    supply_sensitivity,
    sweep,
    vertex_covariance,
)

DEG = math.pi / 180


@pytest.fixture(scope="module")
def box_cloud(model):
    """(τ, K) of a dense pressure grid at a few angles: the region by brute force."""
    g = np.linspace(0.4, 6.0, 281)
    P1, P2 = (a.ravel() for a in np.meshgrid(g, g))
    out = {}
    for deg in (2.0, 20.0, 35.0, 44.0):
        th = deg * DEG
        out[deg] = (np.asarray(model.torque(th, P1, P2)), np.asarray(model.stiffness(th, P1, P2)))
    return out


def test_vertices_are_the_mapped_corners_counter_clockwise(model):
    reg = feasible_region(model, 35 * DEG)
    E, r = model.matrices(35 * DEG)
    np.testing.assert_allclose(reg.vertices, reg.corners @ E.T + r, rtol=1e-14)
    assert {tuple(c) for c in reg.corners} == {(0.4, 0.4), (6.0, 0.4), (6.0, 6.0), (0.4, 6.0)}
    v = reg.vertices
    signed_area = 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    assert signed_area > 0
    assert reg.area == pytest.approx(signed_area, rel=1e-12)


def _line_extremes(E, r, row, value, n=400001):
    """Min/max of the other output along {row·p + r = value} in the box, by dense sampling
    of p₁ (or p₂ where the line is steep): independent of the polygon code."""
    other = 1 - row
    a1, a2 = E[row]
    g = np.linspace(0.4, 6.0, n)
    if abs(a2) >= abs(a1):
        p1, p2 = g, (value - r[row] - a1 * g) / a2
    else:
        p2, p1 = g, (value - r[row] - a2 * g) / a1
    ok = (p1 >= 0.4) & (p1 <= 6.0) & (p2 >= 0.4) & (p2 <= 6.0)
    if not ok.any():
        return math.nan, math.nan
    y = E[other, 0] * p1[ok] + E[other, 1] * p2[ok] + r[other]
    return y.min(), y.max()


def test_ranges_match_brute_force(model, box_cloud):
    """Sampling step ≤ 1.4e-5 bar: the sampled extremes are within ~1e-3 of the true ones."""
    for deg, (tau, k) in box_cloud.items():
        reg = feasible_region(model, deg * DEG)
        E, r = model.matrices(deg * DEG)
        for kk in np.linspace(k.min() + 0.01, k.max() - 0.01, 9):
            lo, hi = reg.torque_range(kk)
            blo, bhi = _line_extremes(E, r, 1, kk)
            assert lo == pytest.approx(blo, abs=2e-3) and hi == pytest.approx(bhi, abs=2e-3)
        for tq in np.linspace(tau.min() + 0.01, tau.max() - 0.01, 9):
            lo, hi = reg.stiffness_range(tq)
            blo, bhi = _line_extremes(E, r, 0, tq)
            assert lo == pytest.approx(blo, abs=2e-3) and hi == pytest.approx(bhi, abs=2e-3)
        assert np.all(np.isnan(reg.torque_range(k.max() + 5.0)))
        assert np.all(np.isnan(reg.stiffness_range(tau.min() - 5.0)))
        # the brute-force cloud lies inside the region
        assert np.all(reg.contains(tau, k, tol=1e-9))


def test_contains_agrees_with_the_allocator_reaching_zero_error(model):
    rng = np.random.default_rng(4)
    alloc = Allocator(model)
    th = rng.uniform(0, 45 * DEG, 3000)
    tau = rng.uniform(-35, 35, 3000)
    k = rng.uniform(0, 70, 3000)
    reg = feasible_region(model, th)
    inside = reg.contains(tau, k)
    res = alloc.allocate_batch(th, tau, k)
    met = res.status == int(Status.FEASIBLE)
    margin = np.abs(np.asarray(reg.distance(tau, k)))
    clear = margin > 1e-6  # away from the boundary both must agree exactly
    np.testing.assert_array_equal(inside[clear], met[clear])
    assert 0.1 < inside.mean() < 0.9  # both cases well represented


def test_project_equals_what_the_allocator_achieves(model):
    rng = np.random.default_rng(8)
    th = rng.uniform(0, 45 * DEG, 2000)
    tau = rng.uniform(-40, 40, 2000)
    k = rng.uniform(-10, 80, 2000)
    for weights in (recopt.DEFAULT_WEIGHTS, (1.0, 1.0), (0.01, 1.0)):
        reg = feasible_region(model, th)
        pt, pk = reg.project(tau, k, weights)
        res = Allocator(model, weights=weights).allocate_batch(th, tau, k)
        np.testing.assert_allclose(pt, res.torque, atol=1e-8)
        np.testing.assert_allclose(pk, res.stiffness, atol=1e-8)


def test_distance_is_positive_inside_negative_outside(model):
    reg = feasible_region(model, 20 * DEG)
    centre = reg.vertices.mean(axis=0)
    assert reg.distance(*centre) > 0
    far = reg.distance(200.0, 0.0)
    # 200 N·m outside in torque: the distance is at least the gap to the largest torque
    assert far < -(200.0 - reg.vertices[:, 0].max()) + 1e-9
    assert reg.contains(*reg.vertices[0])


def test_vectorised_regions_equal_one_by_one(model):
    th = np.linspace(0, 45 * DEG, 10)
    many = feasible_regions(model, th)
    for i, t in enumerate(th):
        one = feasible_region(model, t)
        np.testing.assert_allclose(many.vertices[i], one.vertices, rtol=1e-14)
        assert many.torque_range(20.0)[0][i] == pytest.approx(one.torque_range(20.0)[0],
                                                              nan_ok=True)


def test_envelopes_bound_the_allocator(model):
    env = envelopes(model)
    assert env.torque_min.shape == (4, 181)
    alloc = Allocator(model)
    i = 90
    th = env.theta[i]
    for j, kk in enumerate(env.stiffness_levels):
        if np.isfinite(env.torque_max[j, i]):
            res = alloc.allocate(th, env.torque_max[j, i] - 1e-6, kk)
            assert res.status is Status.FEASIBLE
            res = alloc.allocate(th, env.torque_max[j, i] + 0.05, kk)
            assert res.status is Status.SATURATED
    # the passive floor is the stiffness of both chambers at p_min
    assert env.floor_stiffness[i] == pytest.approx(model.stiffness(th, 0.4, 0.4), rel=1e-12)
    # seed Fig. 11: the passive stiffness is high toward both ends
    assert env.floor_stiffness[0] > 2 * env.floor_stiffness[90] < env.floor_stiffness[-1]


def test_trajectory_check_finds_the_first_violation(model):
    t = np.linspace(0, 10, 1001)
    theta = 35 * DEG + 0 * t
    tau = -15.0 - 2.0 * t  # grows out of the region
    k = np.full_like(t, 0.4 / DEG)
    chk = check_trajectory(model, t, theta, tau, k)
    assert chk.reachable[0] and not chk.reachable[-1]
    i = chk.first_violation
    assert np.all(chk.reachable[:i]) and not chk.reachable[i]
    res = Allocator(model).allocate(theta[i], tau[i], k[i])
    assert res.status is Status.SATURATED
    assert Allocator(model).allocate(theta[i - 1], tau[i - 1], k[i - 1]).status is \
        Status.FEASIBLE
    assert chk.first_violation_time == t[i] and 0 < chk.first_violation_size < 0.1
    assert chk.worst_violation > chk.first_violation_size
    ok = check_trajectory(model, t, theta, -15.0, k)
    assert ok.first_violation is None and ok.reachable_fraction == 1.0


def test_supply_sensitivity_grows_the_region(model):
    s = supply_sensitivity(model, 20 * DEG, [3.0, 4.0, 5.0, 6.0, 8.0])
    assert np.all(np.diff(s["area"]) > 0) and np.all(np.diff(s["torque_max"]) > 0)
    with pytest.raises(ConfigurationError, match="must exceed p_min"):
        supply_sensitivity(model, 0.3, [0.2])


def test_a_higher_floor_costs_compliance_and_torque_range(model):
    f = floor_sensitivity(model, 20 * DEG, [0.0, 0.4, 1.0, 2.0])
    assert np.all(np.diff(f["stiffness_min"]) > 0) and np.all(np.diff(f["area"]) < 0)
    assert np.all(np.diff(f["torque_max"] - f["torque_min"]) < 0)
    with pytest.raises(ConfigurationError, match=r"every floor must lie in \[0, p_max"):
        floor_sensitivity(model, 0.3, [6.0])


def test_vertex_covariance_matches_monte_carlo(model):
    th = np.array([10 * DEG, 30 * DEG])
    cov = vertex_covariance(model, th)
    rng = np.random.default_rng(0)
    rep = model.fit_report
    n = 4000
    samples = []
    for _ in range(n):
        c = [rng.multivariate_normal(np.concatenate([model.alpha[i], model.beta[i]]),
                                     rep.chambers[i].covariance) for i in range(2)]
        na = [a.size for a in model.alpha]
        m = recopt.RECModel(c[0][: na[0]], c[1][: na[1]], c[0][na[0]:], c[1][na[1]:],
                            model.theta_range, center=model.center, scale=model.scale)
        E, r = m.matrices(th)
        samples.append(feasible_region(model, th).corners @ np.swapaxes(E, -1, -2)
                       + r[:, None, :])
        if len(samples) >= 400:
            break
    samples = np.array(samples)  # (draws, n, 4, 2)
    mc = np.einsum("dnvi,dnvj->nvij", samples - samples.mean(0), samples - samples.mean(0))
    mc /= samples.shape[0] - 1
    # 400 draws: the sample variance is within ~±15 % (3σ) of the true one
    np.testing.assert_allclose(np.diagonal(mc, axis1=-2, axis2=-1),
                               np.diagonal(cov, axis1=-2, axis2=-1), rtol=0.25)


def test_sweep_chunked_equals_unchunked(model):
    th = np.linspace(0, 45 * DEG, 37)
    tau = np.linspace(-30, 30, 13)
    k = np.full(13, 20.0)
    a = sweep(model, th, tau, k, supply=[5.0, 6.0], chunk_size=10 ** 9)
    b = sweep(model, th, tau, k, supply=[5.0, 6.0], chunk_size=20, progress=False)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (1, 2, 37, 13)
    direct = feasible_region(model, th[5], 0.4, 5.0).distance(tau, k)
    np.testing.assert_allclose(a[0, 0, 5], direct, rtol=1e-14)


def test_sweep_on_a_local_dask_cluster_gives_the_same_margins(model):
    distributed = pytest.importorskip("distributed", reason="dask.distributed not installed")
    th = np.linspace(0, 45 * DEG, 19)
    tau = np.linspace(-30, 30, 7)
    k = np.full(7, 20.0)
    local = sweep([model, model.with_passive("paper")], th, tau, k, chunk_size=30)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = sweep([model, model.with_passive("paper")], th, tau, k, chunk_size=30,
                       client=client)
    np.testing.assert_array_equal(local, remote)


def test_bad_box_is_refused(model):
    with pytest.raises(ConfigurationError, match=r"need 0 <= p_min < p_max \(bar\), got 6.0"):
        feasible_region(model, 0.3, 6.0, 6.0)
