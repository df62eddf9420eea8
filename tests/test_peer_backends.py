"""The peers added to the benchmark (DAQP, quadprog, ProxQP) as QP backends: the exact
method's answer to their stated tolerances on rate-limited boxes (zero-width ones
included) and unreachable demands, on uniformly scaled weights and models, every call
from the same state, solver failures FAILED with the solver's reason, and a missing
package named with its pip extra.

Tolerances (see each module's docstring): DAQP and quadprog are active-set methods,
exact to round-off on the active set they find (measured ≲ 5e-11 bar on the 10,000
problems of test_backends.py); ProxQP is a proximal method, at eps_abs = 1e-12 with its
duality-gap check measured ≲ 2e-8 bar there. 1e-6 bar for all three.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest
from allocation_cases import problem, random_problems

from recopt import Allocator, BackendUnavailableError, Status
from recopt.allocation import METHODS
from recopt.allocation.methods._qp_backend import SolverFailed
from recopt.bench import demand_set

PEERS = ("daqp", "quadprog", "proxsuite")
TOL = 1e-6


@pytest.fixture(scope="module")
def demands(model):
    th, tq, kk, reach = demand_set(model, 200, seed=31)
    rng = np.random.default_rng(5)
    # previous pressures in and out of the box: out of it by more than a step, the box
    # has zero width at the nearest bound
    prev = rng.uniform(0.0, 7.0, (th.size, 2))
    return th, tq, kk, reach, prev


@pytest.mark.parametrize("method", PEERS)
@pytest.mark.parametrize("rate", [0.05, 0.5])
def test_rate_limited_boxes_give_the_exact_answer(model, demands, method, rate):
    th, tq, kk, reach, prev = demands
    ref = Allocator(model, rate_limit=rate)
    alloc = Allocator(model, method=method, rate_limit=rate)
    rate_bound = zero_width = 0
    for i in range(th.size):
        r = ref.allocate(th[i], tq[i], kk[i], p_prev=tuple(prev[i]))
        g = alloc.allocate(th[i], tq[i], kk[i], p_prev=tuple(prev[i]))
        assert g.status is not Status.FAILED, i
        assert abs(g.p1 - r.p1) < TOL and abs(g.p2 - r.p2) < TOL, (i, g, r)
        assert g.status == r.status, i
        if method != "proxsuite":  # active-set solvers: the same active set
            assert (g.bound1, g.bound2) == (r.bound1, r.bound2), i
        rate_bound += "RATE" in r.bound1.name or "RATE" in r.bound2.name
        zero_width += bool(np.any((prev[i] < 0.4 - rate) | (prev[i] > 6.0 + rate)))
    # the cases this test is for occur (unreachable demands: half of demand_set's)
    assert rate_bound > th.size // 4 and zero_width > th.size // 10 and np.mean(~reach) > 0.3


@pytest.mark.parametrize("method", PEERS)
@pytest.mark.parametrize("factor", [1e-20, 1e20])
def test_uniformly_scaled_weights_give_the_same_allocation(model, demands, method, factor):
    """The issue's example (weights (1e-20, 1e-20) at θ = 0.4, τ = 5, K = 20 left OSQP
    5 N·m short) and more: the backends normalise the QP's data."""
    th, tq, kk, _, _ = demands
    ref = Allocator(model, weights=(1.0, 1.0))
    alloc = Allocator(model, method=method, weights=(factor, factor))
    for theta, tau, k in [(0.4, 5.0, 20.0), *zip(th[:60], tq[:60], kk[:60])]:
        r, g = ref.allocate(theta, tau, k), alloc.allocate(theta, tau, k)
        assert abs(g.p1 - r.p1) < TOL and abs(g.p2 - r.p2) < TOL, (theta, tau, k)


@pytest.mark.parametrize("method", PEERS)
@pytest.mark.parametrize("scale", [1e-6, 1e6])
def test_a_scaled_model_gives_the_same_pressures(model, method, scale):
    """E, r and the demand scaled alike (a model in other units): the same minimiser."""
    c = random_problems(300, seed=41, singular_fraction=0.0)
    ref, alloc = Allocator(model), Allocator(model, method=method)
    for i in range(300):
        p = problem(c, i)
        r = ref.raw_solve(*p)
        g = alloc.raw_solve(*[v * scale for v in p[:8]], *p[8:])
        assert abs(g[0] - r[0]) < TOL and abs(g[1] - r[1]) < TOL, i


@pytest.mark.parametrize("method", PEERS)
def test_every_call_starts_from_the_same_state(model, method):
    """The same problem after different calls gives the same bits (no warm start)."""
    c = random_problems(80, seed=43)
    fresh = [Allocator(model, method=method).raw_solve(*problem(c, i))[:2] for i in range(3)]
    a = Allocator(model, method=method)
    forward = [a.raw_solve(*problem(c, i))[:2] for i in range(80)]
    backward = [a.raw_solve(*problem(c, i))[:2] for i in reversed(range(80))][::-1]
    assert forward == backward
    assert forward[:3] == fresh


@pytest.mark.parametrize("method, options, reason", [
    ("daqp", {"iter_limit": 1}, r"DAQP exit flag -4"),
    ("proxsuite", {"max_iter": 1}, r"PROXQP_MAX_ITER_REACHED"),
])
def test_a_solver_that_stops_short_fails_with_its_reason(model, method, options, reason):
    a = Allocator(model, method=method, options=options)
    with pytest.raises(SolverFailed, match=reason):
        a.backend.pressures(a.params, -4.0, 6.0, 3.0, 5.0, 30.0, -10.0, 0.4, 6.0, 0.4, 6.0)
    assert a.allocate(0.4, 30.0, 5.0).status is Status.FAILED
    # set up anew after the failure: the next call of a default backend is a fresh one's
    b, fresh = Allocator(model, method=method), Allocator(model, method=method)
    with pytest.raises(SolverFailed):  # an empty box: infeasible
        b.backend.pressures(b.params, -4.0, 6.0, 3.0, 5.0, 3.0, 10.0, 3.0, 2.0, 0.4, 6.0)
    args = (-4.0, 6.0, 3.0, 5.0, 3.0, 10.0, 0.4, 6.0, 0.4, 6.0)
    assert b.backend.pressures(b.params, *args) == fresh.backend.pressures(fresh.params, *args)


def test_quadprog_inconsistent_constraints_fail_with_its_reason(model):
    a = Allocator(model, method="quadprog")
    with pytest.raises(SolverFailed, match="constraints are inconsistent"):
        a.backend.pressures(a.params, -4.0, 6.0, 3.0, 5.0, 3.0, 10.0, 3.0, 2.0, 0.4, 6.0)


def test_quadprog_solves_a_rank_one_problem_on_its_valley(model):
    """E of rank one: G is singular and quadprog needs it positive definite; the ridge
    puts the answer on the valley of optimal points (objective zero: the demand lies on
    the line E·p = d inside the box), checked against the valley's equation."""
    a = Allocator(model, method="quadprog")
    e11, e12 = -4.0, 6.0
    p_true = (2.0, 3.0)
    d1 = e11 * p_true[0] + e12 * p_true[1]
    p1, p2 = a.backend.pressures(a.params, e11, e12, 0.5 * e11, 0.5 * e12, d1, 0.5 * d1,
                                 0.4, 6.0, 0.4, 6.0)
    assert abs(e11 * p1 + e12 * p2 - d1) < 1e-9 and 0.4 <= p1 <= 6 and 0.4 <= p2 <= 6


@pytest.mark.parametrize("method", PEERS)
def test_a_missing_package_names_its_pip_extra(model, method, monkeypatch):
    monkeypatch.setitem(sys.modules, METHODS[method].backend, None)  # import fails
    with pytest.raises(BackendUnavailableError,
                       match=rf"allocation method '{method}' needs the '{method}' package, "
                       rf"which is not installed .*install it with: pip install "
                       rf"'recopt\[{method}\]'\. Methods that need nothing more: exact"):
        Allocator(model, method=method)
