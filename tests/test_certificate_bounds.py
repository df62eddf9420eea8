"""The certificate's lower bounds, each checked against the objective itself: on random
boxes of every corpus model, at random angles, demands and incumbents, no sampled point of
a box is below its bound (a bound above the sampled least would prune the optimum), and
the exact ranges are attained (a range far below the samples would certify nothing).

The kernels run as plain Python here (the same source numba compiles). Tolerances: a bound
may exceed the sampled least by rounding only, 1e-9 of the objective's scale (the terms
summed are ≤ 1e3 N·m, so their rounding is ≤ 1e-13 N·m; 1e-9 is the certificate's own
relative tolerance, far above it); an exact range's least may sit below a 401-point
sample's by what the sample misses of a cubic between its points, ≤ 1e-3 of its spread.
"""

from __future__ import annotations

import math
import types

import numpy as np
import pytest

from recopt.allocation.families import spline_params, spline_tables
from recopt.allocation.kernels import branch_and_bound as bb
from recopt.allocation.kernels import spline_eval as se
from recopt.allocation.kernels.codes import PRIORITY_NONE, PRIORITY_STIFFNESS, PRIORITY_TORQUE

P_MIN, P_MAX = 0.4, 6.0
SAMPLES = 61


def _setup(model, weights, priority=None, seed=0):
    settings = types.SimpleNamespace(weights=weights, priority=priority, p_min=P_MIN,
                                     p_max=P_MAX)
    params = spline_params(settings, model)
    cl, tt, tp, fx, _, bfx = spline_tables(model, params)
    return params, (cl, tt, tp, fx, bfx), np.random.default_rng(seed)


def _state(model, tables, params, rng):
    cl, tt, _, fx, bfx = tables
    lo, hi = model.theta_range
    theta = rng.uniform(lo, hi)
    cache, it, v = se.demand(cl, tt, theta)
    base_t, base_k = se.passive(fx, bfx, 0.0, it, v, params)
    return cache, it, v, base_t, base_k


def _box(rng):
    """A random sub-box of the allocation box: either side may be a face (zero width)."""
    out = []
    for _ in range(2):
        a, b = np.sort(rng.uniform(P_MIN, P_MAX, 2))
        kind = rng.integers(5)
        if kind == 0:
            b = a  # a face
        elif kind == 1:
            a, b = P_MIN, b  # touching the allocation box
        elif kind == 2:
            a, b = a, a + (b - a) * 1e-3  # a small box
        out += [float(a), float(b)]
    return out


def _errors(cl, tp, cache, it, v, base_t, base_k, tau_d, k_d, p1, p2):
    """e_τ and e_K on a grid of p1 × p2 values (arrays of shape (n1, n2))."""
    c1 = np.array([se.chamber(cl, tp, cache, it, v, 0, x) for x in p1])
    c2 = np.array([se.chamber(cl, tp, cache, it, v, 1, x) for x in p2])
    et = c2[None, :, 0] - c1[:, None, 0] - base_t - tau_d
    ek = -(c2[None, :, 2] - c1[:, None, 2] - base_k) - k_d
    return et, ek


def _incumbent(cl, tp, cache, it, v, base_t, base_k, params, tau_d, k_d, rng):
    p1, p2 = rng.uniform(P_MIN, P_MAX, 2)
    if rng.integers(2):
        p2 = P_MIN  # on a bound, as most saturated optima are
    tau, k = se.model(cl, tp, cache, it, v, base_t, base_k, p1, p2)[:2]
    f0, f1 = bb.merit(params, tau, k, tau_d, k_d)
    return bb._end_at(cl, tp, cache, it, v, base_t, base_k, p1, p2, f0, f1)


def _demand(model, rng, theta_state, tables, params):
    cl, _, tp, _, _ = tables
    cache, it, v, base_t, base_k = theta_state
    q1, q2 = rng.uniform(P_MIN, P_MAX, 2)
    tau, k = se.model(cl, tp, cache, it, v, base_t, base_k, q1, q2)[:2]
    return tau + rng.normal(0.0, 6.0), k + rng.normal(0.0, 8.0)


def _cases(corpus_models, weights, priority, seed, per_model):
    """Random cases on every corpus model: (params, kernel state, demand, incumbent, box,
    and the errors sampled on the box's SAMPLES × SAMPLES grid)."""
    for j, model in enumerate(corpus_models.values()):
        params, tables, rng = _setup(model, weights, priority, seed=seed + j)
        cl, _, tp, _, _ = tables
        for _ in range(per_model):
            state = _state(model, tables, params, rng)
            cache, it, v, base_t, base_k = state
            tau_d, k_d = _demand(model, rng, state, tables, params)
            end = _incumbent(cl, tp, cache, it, v, base_t, base_k, params, tau_d, k_d, rng)
            box = _box(rng)
            p1 = np.linspace(box[0], box[1], SAMPLES)
            p2 = np.linspace(box[2], box[3], SAMPLES)
            et, ek = _errors(cl, tp, cache, it, v, base_t, base_k, tau_d, k_d, p1, p2)
            yield params, (cl, tp, cache, it, v, base_t, base_k), (tau_d, k_d), end, box, (
                et, ek)


@pytest.mark.parametrize("weights", [(1.0, 0.01), (1.0, 1.0), (1e-6, 1.0)])
def test_the_weighted_bounds_are_below_every_point_of_the_box(corpus_models, weights):
    checked = 0
    for params, kernel, demand, end, box, errors in _cases(corpus_models, weights, None, 0, 12):
        cl, tp, cache, it, v, base_t, base_k = kernel
        (tau_d, k_d), (a1, b1, a2, b2), (et, ek) = demand, box, errors
        f = weights[0] * et * et + weights[1] * ek * ek
        scale = float(f.max()) + end[2]
        dual = bb._dual(cl, tp, cache, it, v, base_t, base_k, params, tau_d, k_d, 0.0,
                        P_MIN, P_MAX, P_MIN, P_MAX, end, a1, b1, a2, b2)
        assert dual <= f.min() + 1e-9 * scale, (dual, f.min())
        lb = bb._bound(cl, tp, cache, it, v, base_t, base_k, params, tau_d, k_d, 0.0,
                       P_MIN, P_MAX, P_MIN, P_MAX, a1, b1, a2, b2)[0]
        if math.isfinite(lb):  # inf: the least is on a face inside the allocation box
            assert lb <= f.min() + 1e-9 * scale
        # the Taylor bound on the hull of the box and the incumbent
        u1, w1 = min(a1, end[0]), max(b1, end[0])
        u2, w2 = min(a2, end[1]), max(b2, end[1])
        t = bb._box_terms(cl, tp, cache, it, v, base_t, base_k, tau_d, k_d, True, u1, w1,
                          u2, w2)
        taylor = bb._taylor(params, end, tau_d, k_d, t, u1, w1, u2, w2)
        h1 = np.linspace(u1, w1, SAMPLES)
        h2 = np.linspace(u2, w2, SAMPLES)
        et, ek = _errors(cl, tp, cache, it, v, base_t, base_k, tau_d, k_d, h1, h2)
        fh = weights[0] * et * et + weights[1] * ek * ek
        assert taylor <= fh.min() + 1e-9 * (float(fh.max()) + end[2])
        assert taylor <= end[2] * (1.0 + 1e-12) + 1e-12  # the incumbent is in the hull
        checked += 1
    assert checked == 12 * len(corpus_models)


@pytest.mark.parametrize("priority", ["torque", "stiffness"])
def test_the_priority_bounds_are_below_every_point_of_the_band(corpus_models, priority):
    code = PRIORITY_TORQUE if priority == "torque" else PRIORITY_STIFFNESS
    inside = 0
    for params, kernel, demand, end, box, errors in _cases(corpus_models, (1.0, 0.01),
                                                           priority, 10, 12):
        assert params[2] == code
        cl, tp, cache, it, v, base_t, base_k = kernel
        (tau_d, k_d), (a1, b1, a2, b2), (et, ek) = demand, box, errors
        ep, eo, wo = (et, ek, 0.01) if priority == "torque" else (ek, et, 1.0)
        band = float(np.quantile(np.abs(ep), 0.2))  # a band some samples are in
        dual = bb._dual(cl, tp, cache, it, v, base_t, base_k, params, tau_d, k_d, band,
                        P_MIN, P_MAX, P_MIN, P_MAX, end, a1, b1, a2, b2)
        anchored = bb._anchored(cl, tp, cache, it, v, base_t, base_k, params, band,
                                end, tau_d, k_d, a1, b1, a2, b2)
        mask = np.abs(ep) <= band
        inside += int(mask.any())
        if mask.any():
            least = float((wo * eo[mask] ** 2).min())
            tol = 1e-9 * (least + wo * float((eo ** 2).max()))
            assert dual <= least + tol
            assert anchored <= least + tol
        else:
            assert anchored >= 0.0
    assert inside >= 6 * len(corpus_models)


def test_the_least_combination_is_the_least_over_the_box_exactly(corpus_models):
    for j, model in enumerate(corpus_models.values()):
        params, tables, rng = _setup(model, (1.0, 1.0), seed=20 + j)
        cl, _, tp, _, _ = tables
        for _ in range(10):
            state = _state(model, tables, params, rng)
            cache, it, v, base_t, base_k = state
            tau_d, k_d = _demand(model, rng, state, tables, params)
            nt, nk = rng.normal(size=2)
            a1, b1, a2, b2 = _box(rng)
            least = bb._least_combination(cl, tp, cache, it, v, base_t, base_k, tau_d, k_d,
                                          nt, nk, a1, b1, a2, b2)
            p1 = np.linspace(a1, b1, 401)
            p2 = np.linspace(a2, b2, 401)
            et, ek = _errors(cl, tp, cache, it, v, base_t, base_k, tau_d, k_d, p1, p2)
            g = nt * et + nk * ek
            spread = float(g.max() - g.min()) + 1e-12
            assert least <= g.min() + 1e-9 * (abs(g).max() + 1.0)
            assert least >= g.min() - 1e-3 * spread


def test_the_quadratic_least_is_the_least_over_the_rectangle():
    rng = np.random.default_rng(3)
    for _ in range(300):
        g1, g2, d1, d2, o = rng.normal(size=5)
        if rng.integers(3) == 0:
            d1, d2, o = abs(d1) + 1.0, abs(d2) + 1.0, 0.3 * o  # positive definite
        l1, u1 = np.sort(rng.normal(size=2))
        l2, u2 = np.sort(rng.normal(size=2))
        if rng.integers(4) == 0:
            u2 = l2  # a segment
        least = bb._quadratic_least(g1, g2, d1, d2, o, l1, u1, l2, u2)
        x, y = np.meshgrid(np.linspace(l1, u1, 301), np.linspace(l2, u2, 301))
        q = g1 * x + g2 * y + d1 * x * x + 2 * o * x * y + d2 * y * y
        assert least <= q.min() + 1e-12 * (1.0 + abs(q).max())
        assert least >= q.min() - 1e-3 * (q.max() - q.min() + 1e-12)


def test_the_dual_bound_certifies_an_optimum_beyond_which_the_box_curves_away(
        corpus_models):
    """Where the attainable errors lie beyond the objective's tangent at the optimum, the
    dual bound over the whole box is the optimum's value (to the certificate's
    tolerance): the certificate then costs two range passes and no box. Found on real
    optima of the corpus (the branch and bound's certified ends), not constructed."""
    model = corpus_models["chou-hannaford"]
    params, tables, rng = _setup(model, (1.0, 0.01), seed=5)
    cl, _, tp, fx, bfx = tables
    from recopt.allocation.kernels.gauss_newton import local_solve

    tight = 0
    for _ in range(40):
        state = _state(model, tables, params, rng)
        cache, it, v, base_t, base_k = state
        tau_d, k_d = _demand(model, rng, state, tables, params)
        end = local_solve(cl, tp, fx, bfx, 0.0, cache, it, v, base_t, base_k, params, tau_d,
                          k_d, P_MIN, P_MAX, P_MIN, P_MAX)
        certified, _, end = bb.certify(cl, tp, cache, it, v, base_t, base_k, params, tau_d,
                                       k_d, P_MIN, P_MAX, P_MIN, P_MAX, end)
        assert certified
        dual = bb._dual(cl, tp, cache, it, v, base_t, base_k, params, tau_d, k_d, 0.0,
                        P_MIN, P_MAX, P_MIN, P_MAX, end, P_MIN, P_MAX, P_MIN, P_MAX)
        assert dual <= end[2] * (1.0 + 1e-12) + 1e-15
        tight += dual >= end[2] * (1.0 - bb.CERT_REL)
    assert PRIORITY_NONE == params[2]
    assert 5 <= tight < 40  # some optima are certified outright, not all


@pytest.mark.parametrize("priority", ["torque", "stiffness"])
def test_along_the_band_the_least_is_on_a_side_the_monotonicity_test_leaves_open(
        corpus_models, priority):
    """The sides the test says the band's level curves can leave the box by — found by
    making one side at a time an edge of the allocation box (answer: that side, or −1
    if the curves cannot reach it) — hold the least of |e_o| over the band's part of the
    box: their samples reach the interior samples' least. The argument holds for any band,
    so a wide one (a quantile of the box's |e_p|) makes it testable by sampling."""
    decided = 0
    for j, model in enumerate(corpus_models.values()):
        params, tables, rng = _setup(model, (1.0, 0.01), priority, seed=30 + j)
        cl, _, tp, _, _ = tables
        for _ in range(40):
            state = _state(model, tables, params, rng)
            cache, it, v, base_t, base_k = state
            tau_d, k_d = _demand(model, rng, state, tables, params)
            a1, b1, a2, b2 = _box(rng)
            if not (a1 < b1 and a2 < b2):
                continue
            t = bb._box_terms(cl, tp, cache, it, v, base_t, base_k, tau_d, k_d, False, a1,
                              b1, a2, b2)
            open_sides = []
            for k in range(4):  # only side k on the allocation box's edge
                edge = [a1 - 1.0, b1 + 1.0, a2 - 1.0, b2 + 1.0]
                edge[k] = (a1, b1, a2, b2)[k]
                r = bb._band_monotone(cl, tp, cache, it, v, params, t, *edge, a1, b1, a2,
                                      b2)
                assert r in (k, -1, 4)
                if r == 4:
                    break
                if r == k:
                    open_sides.append(k)
            else:
                decided += 1
                assert open_sides  # a level curve leaves the box somewhere
                p1 = np.linspace(a1, b1, 201)
                p2 = np.linspace(a2, b2, 201)
                et, ek = _errors(cl, tp, cache, it, v, base_t, base_k, tau_d, k_d, p1, p2)
                ep, eo = (et, ek) if priority == "torque" else (ek, et)
                band = float(np.quantile(np.abs(ep), 0.3))
                inside = np.abs(ep) <= band
                sides = {0: (0, slice(None)), 1: (-1, slice(None)), 2: (slice(None), 0),
                         3: (slice(None), -1)}
                on = [np.abs(eo[sides[k]][inside[sides[k]]]) for k in open_sides]
                least_sides = min((float(x.min()) for x in on if x.size), default=np.inf)
                least_all = float(np.abs(eo[inside]).min())
                # a side's samples miss at most one grid step of a curve's end there
                step = float(np.abs(np.diff(eo, axis=0)).max()
                             + np.abs(np.diff(eo, axis=1)).max())
                assert least_sides <= least_all + step, (open_sides, least_sides, least_all)
    assert decided >= 20
