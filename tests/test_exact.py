"""The exact box QP against independent oracles: KKT, scipy's lsq_linear, brute force."""

from __future__ import annotations

import math

import numpy as np
import pytest
from allocation_cases import args, objective, random_problems
from scipy.optimize import lsq_linear

from recopt.allocation._jit import compiled_namespace
from recopt.allocation.kernels import box_qp as exact
from recopt.allocation.kernels import codes

W = (1.0, 0.0076)  # the default weights, rounded
N = 12_000


@pytest.fixture(scope="module")
def cases():
    return random_problems(N, seed=11)


@pytest.fixture(scope="module")
def compiled_solve():
    return compiled_namespace(exact)["pipeline_solve"]


def _solve_all(c, solve, params):
    out = np.array([solve(params, *args(c, i)) for i in range(N)])
    return out[:, 0], out[:, 1], out[:, 2].astype(int)


@pytest.fixture(scope="module")
def solved(cases, compiled_solve):
    return _solve_all(cases, compiled_solve, np.array([W[0], W[1], 0.0]))


def test_compiled_and_plain_python_agree(cases, compiled_solve, solved):
    params = (W[0], W[1], 0.0)
    for i in range(0, N, 7):
        py = exact.pipeline_solve(params, *args(cases, i))
        # numba contracts a*b+c into FMAs: a few ulps apart, amplified up to ~1e-11 bar on
        # the nearly singular cases (condition ~1e10); 1e-9 bar still catches any real error
        assert py[0] == pytest.approx(solved[0][i], abs=1e-9)
        assert py[1] == pytest.approx(solved[1][i], abs=1e-9)
        on_edge = min(abs(v - b) for v in py[:2] for b in (0.4, 6.0)) < 1e-9
        if not (on_edge or cases["singular"][i]):  # elsewhere no rounding can flip the code
            assert py[2] == solved[2][i]


def test_pressures_stay_in_the_box(solved):
    p1, p2, _ = solved
    assert np.all((p1 >= 0.4) & (p1 <= 6.0) & (p2 >= 0.4) & (p2 <= 6.0))


def test_kkt_conditions_hold(cases, solved):
    """First-order optimality of a convex box QP: the projected gradient vanishes.

    Tolerance: the gradient 2(Qp − b) has entries up to ~1e4 here; 1e-8 relative to its
    scale is far above round-off (~1e-12) and far below any real error.
    """
    p1, p2, code = solved
    c = cases
    wt, wk = W
    r_t = c["e11"] * p1 + c["e12"] * p2 + c["r1"] - c["tau_d"]
    r_k = c["e21"] * p1 + c["e22"] * p2 + c["r2"] - c["k_d"]
    g1 = 2 * (wt * c["e11"] * r_t + wk * c["e21"] * r_k)
    g2 = 2 * (wt * c["e12"] * r_t + wk * c["e22"] * r_k)
    scale = 2 * (np.abs(wt * c["e11"] * (np.abs(c["e11"]) * 6 + np.abs(c["r1"] - c["tau_d"])))
                 + np.abs(wk * c["e21"] * (np.abs(c["e21"]) * 6 + np.abs(c["r2"] - c["k_d"])))
                 + 1.0)
    tol = 1e-8 * scale
    for p, g in ((p1, g1), (p2, g2)):
        at_lo, at_hi = p <= 0.4 + 1e-12, p >= 6.0 - 1e-12
        free = ~at_lo & ~at_hi
        assert np.all(np.abs(g[free]) <= tol[free])
        assert np.all(g[at_lo] >= -tol[at_lo])
        assert np.all(g[at_hi] <= tol[at_hi])
    # reachable nonsingular demands are met exactly: the seed's E⁻¹ answer
    met = code == codes.CODE_MET
    assert np.all(np.abs(r_t[met]) < 1e-9) and np.all(np.abs(r_k[met]) < 1e-9)
    reachable = ~c["unreachable"] & ~c["singular"]
    assert np.mean(met[reachable]) > 0.99


def test_matches_scipy_lsq_linear(cases, solved):
    """scipy's bounded least squares (BVLS, an exact active-set method) on nonsingular cases.

    Tolerance 1e-7 bar: both are exact up to round-off on conditioning ≲ 1e4.
    """
    p1, p2, _ = solved
    sw = np.sqrt(W)
    idx = np.flatnonzero(~cases["singular"])[:3000]
    for i in idx:
        A = np.array([[cases["e11"][i], cases["e12"][i]], [cases["e21"][i], cases["e22"][i]]])
        d = np.array([cases["tau_d"][i] - cases["r1"][i], cases["k_d"][i] - cases["r2"][i]])
        res = lsq_linear(sw[:, None] * A, sw * d, bounds=([0.4, 0.4], [6.0, 6.0]),
                         method="bvls", tol=1e-14)
        assert res.x == pytest.approx([p1[i], p2[i]], abs=1e-7)


def _grid_min(c, i, wt, wk, n=801):
    g = np.linspace(0.4, 6.0, n)
    P1, P2 = np.meshgrid(g, g, indexing="ij")
    f = objective(c, i, P1, P2, wt, wk)
    return float(f.min()), f, P1, P2


def test_against_brute_force_grid(cases, solved):
    """Exact is never worse than the best of a 801×801 grid, and at most a grid step better.

    On a grid of step h = 0.007 bar the grid minimum exceeds the true minimum by at most
    ½·λ_max·h²·2 (the Hessian's largest eigenvalue ~2·(8² + 8²)); we allow that.
    """
    p1, p2, _ = solved
    for i in range(0, 400):
        f_exact = objective(cases, i, p1[i], p2[i], *W)
        f_grid, *_ = _grid_min(cases, i, *W)
        lam = 2 * (W[0] * (cases["e11"][i] ** 2 + cases["e12"][i] ** 2)
                   + W[1] * (cases["e21"][i] ** 2 + cases["e22"][i] ** 2))
        h = 5.6 / 800
        assert f_exact <= f_grid + 1e-9 * (1 + f_grid)
        assert f_exact >= f_grid - lam * h * h - 1e-9


def test_singular_cases_return_the_least_norm_optimum(cases, solved):
    """For rank-one E the optimal set is a segment; exact returns its least-norm point."""
    p1, p2, code = solved
    idx = np.flatnonzero(cases["singular"])[:150]
    # a segment of optima (NOT_UNIQUE), or a single optimal corner of the box (SATURATED)
    assert set(code[idx]) <= {codes.CODE_NOT_UNIQUE, codes.CODE_SATURATED}
    assert np.mean(code[idx] == codes.CODE_NOT_UNIQUE) > 0.3
    for i in idx:
        f_exact = objective(cases, i, p1[i], p2[i], *W)
        f_grid, f, P1, P2 = _grid_min(cases, i, *W, n=561)
        assert f_exact <= f_grid + 1e-7 * (1 + f_grid)
        # among the (near-)optimal grid points, none has a clearly smaller norm
        near = f <= f_exact + 1e-6 * (1 + f_exact)
        if np.any(near):
            assert math.hypot(p1[i], p2[i]) <= np.min(np.hypot(P1[near], P2[near])) + 0.02


def _segment_min(a, s_star, g, dg, n=200001):
    """Least (g·p − dg)² over the segment {a·p = s*} ∩ box, by dense sampling."""
    if abs(a[1]) >= abs(a[0]):
        q1 = np.linspace(0.4, 6.0, n)
        q2 = (s_star - a[0] * q1) / a[1]
    else:
        q2 = np.linspace(0.4, 6.0, n)
        q1 = (s_star - a[1] * q2) / a[0]
    ok = (q1 >= 0.4 - 1e-9) & (q1 <= 6.0 + 1e-9) & (q2 >= 0.4 - 1e-9) & (q2 <= 6.0 + 1e-9)
    return float(np.min((g[0] * q1[ok] + g[1] * q2[ok] - dg) ** 2))


def test_lexicographic_against_lsq_linear_and_the_optimal_segment(cases):
    """Stage 1 against scipy's bounded least squares on the prioritised row alone; stage 2
    against dense sampling of the segment of stage-1 optima (2·10⁵ points, ~3e-5 bar apart:
    the sampled minimum is within ~1e-6 of the true one)."""
    for priority in (codes.PRIORITY_TORQUE, codes.PRIORITY_STIFFNESS):
        for i in np.flatnonzero(~cases["singular"])[:200]:
            p1, p2, _ = exact.pipeline_solve((1.0, 1.0, float(priority)), *args(cases, i))
            rows = (np.array([cases["e11"][i], cases["e12"][i]]),
                    np.array([cases["e21"][i], cases["e22"][i]]))
            ds = (cases["tau_d"][i] - cases["r1"][i], cases["k_d"][i] - cases["r2"][i])
            k = 0 if priority == codes.PRIORITY_TORQUE else 1
            a, da, g, dg = rows[k], ds[k], rows[1 - k], ds[1 - k]
            ref = lsq_linear(a[None, :], [da], bounds=([0.4, 0.4], [6.0, 6.0]),
                             method="bvls", tol=1e-14)
            s_star = float(a @ ref.x)
            assert a @ [p1, p2] == pytest.approx(s_star, abs=1e-9 * (1 + abs(s_star)))
            f2 = float((g @ [p1, p2] - dg) ** 2)
            assert f2 <= _segment_min(a, s_star, g, dg) + 1e-6 * (1 + f2)


def test_lexicographic_is_exact_not_a_big_weight():
    """Reachable torque with priority: the torque error is zero to round-off, even when a
    huge weight ratio would leave a residual."""
    e = (-5.0, 4.0, 3.0, 1.0)
    # torque −10 N·m is reachable; stiffness 200 N·m/rad is not
    p1, p2, code = exact.solve_lexicographic(*e, -10.0, 200.0, True, 0.4, 6.0, 0.4, 6.0)
    assert abs(-5.0 * p1 + 4.0 * p2 + 10.0) < 1e-12
    assert code == codes.CODE_SATURATED
    # and the stiffness is as high as it can be along that torque line inside the box
    t = np.linspace(0, 1, 200001)
    q1 = 0.4 + 5.6 * t
    q2 = (-10.0 + 5.0 * q1) / 4.0
    ok = (q2 >= 0.4) & (q2 <= 6.0)
    assert 3.0 * p1 + p2 >= np.max(3.0 * q1[ok] + q2[ok]) - 1e-9


def test_rate_limited_box_against_lsq_linear(cases):
    """A smaller box (a rate limit around p_prev) is solved as exactly as the full one."""
    rng = np.random.default_rng(5)
    sw = np.sqrt(W)
    for i in np.flatnonzero(~cases["singular"])[:500]:
        prev = rng.uniform(0.4, 6.0, 2)
        lo = np.maximum(0.4, prev - 0.3)
        hi = np.minimum(6.0, prev + 0.3)
        a = list(args(cases, i))
        a[9:13] = lo[0], hi[0], lo[1], hi[1]
        p1, p2, _ = exact.pipeline_solve((W[0], W[1], 0.0), *a)
        A = np.array([[cases["e11"][i], cases["e12"][i]], [cases["e21"][i], cases["e22"][i]]])
        d = np.array([cases["tau_d"][i] - cases["r1"][i], cases["k_d"][i] - cases["r2"][i]])
        res = lsq_linear(sw[:, None] * A, sw * d, bounds=(lo, hi), method="bvls", tol=1e-14)
        assert res.x == pytest.approx([p1, p2], abs=1e-7)


def test_degenerate_inputs_give_in_box_answers():
    box = (0.4, 6.0, 0.4, 6.0)
    # E = 0: nothing moves the joint; the least-air point
    assert exact.solve_weighted(0, 0, 0, 0, 1.0, 2.0, 1.0, 1.0, *box) == (0.4, 0.4, 2)
    # one weight zero: stiffness ignored, torque met, least norm along the torque line
    p1, p2, code = exact.solve_weighted(-5, 4, 3, 1, -10.0, 50.0, 1.0, 0.0, *box)
    assert code == codes.CODE_NOT_UNIQUE and abs(-5 * p1 + 4 * p2 + 10) < 1e-12
    # a box collapsed to a point
    assert exact.solve_weighted(-5, 4, 3, 1, 0, 0, 1, 1, 2.0, 2.0, 3.0, 3.0)[:2] == (2.0, 3.0)
