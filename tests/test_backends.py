"""Every allocation method against the exact solution on the same 10,000 random problems.

Tolerances, and why:

* ``osqp`` — 1e-6 bar: eps_abs = eps_rel = 1e-12 plus polishing (an exact KKT solve on the
  detected active set); measured ≲ 1e-9 bar.
* ``casadi`` — 1e-6 bar: qpOASES is an active-set method, exact up to its 1e-12 termination
  tolerance; measured ≲ 1e-9 bar.
* ``cvxpy`` — 5e-4 bar: Clarabel is an interior-point method. Where the unconstrained optimum
  lies exactly on a bound (degenerate complementarity: an active bound with zero
  multiplier, a quarter of these demands by construction) interior-point iterates approach
  it only like the square root of the tolerance: at its former 1e-10 tolerances 1,034 of
  the 4,905 reachable demands ended more than 1e-6 bar off, at today's (gap 1e-16, see
  ``recopt/allocation/methods/cvxpy.py``) 11 do, and say so (ITERATION_LIMIT).
* Status codes describe each backend's own answer (see ``test_backend_status.py``): met to
  1e-6 bar per chamber, else the best compromise, else ITERATION_LIMIT.
* ``daqp``, ``quadprog`` — 1e-6 bar: active-set methods, exact to round-off on the
  active set they find (the bounds of that set returned exactly); measured ≲ 5e-11 bar.
* ``proxsuite`` — 1e-6 bar: ProxQP at eps_abs = 1e-12 with its duality-gap check (without
  it, iterates stop up to 3e-7 bar inside an active bound); measured ≲ 2e-8 bar.
* Pressures are compared where the weighted problem is well posed, cond(W^½E) ≤ 300 (the
  virtual sREC's fitted model has 18–22 over its whole range, with the default weights).
  In a nearly flat valley (ill-conditioned or singular E) the objective barely changes
  along the valley, any solver with a finite tolerance stops
  somewhere along it, and the pressures are not determined to 1e-6 bar by any tolerance on
  the objective; there the objective values are compared: within 1e-8 (N·m)² plus 1e-8
  relative (≈ 1e-4 N·m of torque error at worst).
* Baselines solve other laws; the exact QP's objective is a lower bound for any of their
  in-box answers, and where the demand is reachable ``inverse`` and ``inverse_clip`` equal it.
"""

from __future__ import annotations

import numpy as np
import pytest
from allocation_cases import args, objective, problem, random_problems

from recopt import Allocator
from recopt.allocation import qp_backends
from recopt.allocation.kernels.codes import (
    CODE_FAILED,
    CODE_ITERATION_CAP,
    CODE_MET,
    CODE_SATURATED,
)
from recopt.allocation.methods._qp_backend import SolverFailed

N = 10_000
TOL = {"osqp": 1e-6, "casadi": 1e-6, "cvxpy": 5e-4, "daqp": 1e-6, "quadprog": 1e-6,
       "proxsuite": 1e-6}


@pytest.fixture(scope="module")
def cases():
    return random_problems(N, seed=23)


@pytest.fixture(scope="module")
def reference(cases, model):
    a = Allocator(model)
    out = np.array([a.raw_solve(*problem(cases, i)) for i in range(N)])
    return a.settings.weights, out


def _weighted_condition(cases, weights):
    sw = np.sqrt(weights)
    M = np.stack([np.stack([cases["e11"], cases["e12"]], -1) * sw[0],
                  np.stack([cases["e21"], cases["e22"]], -1) * sw[1]], -2)
    return np.linalg.cond(M)


@pytest.mark.parametrize("method", qp_backends())
def test_qp_backends_match_exact(method, model, cases, reference):
    weights, ref = reference
    alloc = Allocator(model, method=method)
    n = N  # cvxpy: ~1.4 ms a call, ~15 s for all of them
    got = np.array([alloc.raw_solve(*problem(cases, i)) for i in range(n)])
    well_posed = _weighted_condition(cases, weights)[:n] <= 300
    assert np.mean(well_posed) > 0.7
    # a solver that does not report convergence says so (FAILED), never on a well-posed
    # problem; OSQP reaches its iteration cap on ≈ 1 in 10⁴ nearly singular ones
    failed = got[:, 2] == CODE_FAILED
    assert np.sum(failed) <= 1e-3 * n and not np.any(failed & well_posed)
    ok = ~failed
    dp = np.abs(got[:, :2] - ref[:n, :2]).max(axis=1)
    worst = np.max(dp[well_posed])
    assert worst < TOL[method], f"worst |Δp| {worst:.3g} bar on well-posed problems"
    f_ref = objective(cases, np.arange(n), ref[:n, 0], ref[:n, 1], *weights)[ok]
    f_got = objective(cases, np.arange(n), got[:, 0], got[:, 1], *weights)[ok]
    # exact is optimal (never beaten beyond round-off) and the backends reach its optimum
    # wherever they do not say they stopped short of it (ITERATION_LIMIT)
    assert np.all(f_ref <= f_got + 1e-10 * (1 + f_got))
    reached = (got[ok, 2] != CODE_ITERATION_CAP)
    assert np.all((f_got <= f_ref + 1e-8 + 1e-8 * f_ref)[reached])
    # the codes describe each backend's own answer (recopt.allocation.methods._qp_backend):
    # met to 1e-6 bar per chamber, recomputed here from the returned pressures
    i = np.arange(n)
    et = np.abs(cases["e11"] * got[:, 0] + cases["e12"] * got[:, 1] + cases["r1"]
                - cases["tau_d"])
    ek = np.abs(cases["e21"] * got[:, 0] + cases["e22"] * got[:, 1] + cases["r2"]
                - cases["k_d"])
    met = ((et <= 1e-6 * (np.abs(cases["e11"]) + np.abs(cases["e12"])) + 1e-11)
           & (ek <= 1e-6 * (np.abs(cases["e21"]) + np.abs(cases["e22"])) + 1e-11))
    code, ref_code = got[:, 2], ref[:n, 2]
    assert np.all(met[code == CODE_MET])
    assert not np.any(met[(code == CODE_ITERATION_CAP) & (ref_code == CODE_MET)])
    # it differs from the exact analysis's only where the answer misses the optimum (rare:
    # OSQP and qpOASES on ill-conditioned problems, Clarabel where the demand is met on a
    # bound), or where the answer meets a demand the exact analysis calls saturated (a
    # singular E whose attainable line passes exactly through a corner: its own point
    # meets it too)
    differ = ok & (code != ref_code)
    missed = code == CODE_ITERATION_CAP
    assert np.sum(missed) <= 2e-3 * n, np.sum(missed)
    if method != "cvxpy":
        assert not np.any(missed & well_posed)
    corner = differ & ~missed
    assert np.all((code[corner] == CODE_MET) & (ref_code[corner] == CODE_SATURATED))
    assert np.all(objective(cases, i[corner], ref[:n][corner, 0], ref[:n][corner, 1],
                            1.0, 1.0) < 1e-20)


def test_osqp_raw_answers_respect_the_bounds(model, cases):
    """OSQP's own iterate (before recopt's safety clip) stays within 1e-6 bar of the box;
    with OSQP's default tolerances it would leave it by ~1e-3 bar."""
    alloc = Allocator(model, method="osqp")
    backend, params = alloc.backend, alloc.params
    worst, failed = 0.0, 0
    for i in range(2000):
        a = args(cases, i)
        try:
            x = backend.pressures(params, *a[1:5], a[7] - a[5], a[8] - a[6], *a[9:13])
        except SolverFailed:  # no iterate to judge (counted: ≈ 1 in 10⁴)
            failed += 1
            continue
        worst = max(worst, 0.4 - min(x), max(x) - 6.0)
    assert worst < 1e-6 and failed <= 2


def test_inverse_equals_exact_where_the_demand_is_reachable(model, cases, reference):
    _, ref = reference
    met = ref[:, 2] == CODE_MET
    for method in ("inverse", "inverse_clip"):
        alloc = Allocator(model, method=method)
        got = np.array([alloc.raw_solve(*problem(cases, i)) for i in range(N)])
        np.testing.assert_allclose(got[met, :2], ref[met, :2], atol=1e-9)
        # and where it is not, the unclipped inverse leaves the box
        out = ~met & ~cases["singular"]
        inside = ((got[out, 0] >= 0.4) & (got[out, 0] <= 6) & (got[out, 1] >= 0.4)
                  & (got[out, 1] <= 6))
        assert not np.any(inside)


@pytest.mark.parametrize("method", ["inverse_clip", "delta_pressure"])
def test_the_qp_is_never_worse_than_a_baseline(method, model, cases, reference):
    weights, ref = reference
    alloc = Allocator(model, method=method)
    got = np.array([alloc.raw_solve(*problem(cases, i)) for i in range(N)])
    p = np.clip(got[:, :2], 0.4, 6.0)  # what the pipeline returns
    idx = np.arange(N)
    f_ref = objective(cases, idx, ref[:, 0], ref[:, 1], *weights)
    f_base = objective(cases, idx, p[:, 0], p[:, 1], *weights)
    assert np.all(f_ref <= f_base + 1e-9 * (1 + f_base))
    # and on unreachable demands it is strictly better most of the time
    unreach = cases["unreachable"]
    assert np.mean(f_ref[unreach] < f_base[unreach] * (1 - 1e-6)) > 0.5
