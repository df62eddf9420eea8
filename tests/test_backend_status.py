"""The QP backends' status describes their own answer, and their answer does not depend on
the scale of the weights or of the model (issue 24, item 3).

Every reference here is independent of the backend under test: the ``exact`` method on
the *unscaled* problem (a uniform scaling of the weights, or of the model together with
its demand, does not move the minimiser), and the torque and stiffness errors recomputed
from the returned pressures with the model's own ``torque`` and ``stiffness``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from recopt import Allocator, Bound, RECModel, Status
from recopt.allocation import qp_backends
from recopt.allocation.kernels import box_qp
from recopt.allocation.kernels.codes import (
    CODE_ITERATION_CAP,
    CODE_MET,
    CODE_NOT_UNIQUE,
    CODE_SATURATED,
    PRIORITY_NONE,
)
from recopt.allocation.methods._qp_backend import (
    BACKEND_TOL,
    QPBackend,
    answer_code,
    normalisation,
)

BACKENDS = qp_backends()


def scaled(model: RECModel, s: float) -> RECModel:
    """The model with every coefficient (torque, stiffness, E and r) times ``s``."""
    return RECModel(*(a * s for a in model.alpha), *(b * s for b in model.beta),
                    model.theta_range, center=model.center, scale=model.scale,
                    passive=model.passive)


def demands(model: RECModel, n: int, seed: int) -> tuple[np.ndarray, ...]:
    """n demands on the fitted model: the first half reachable (the model at random
    pressures in the box), the second half random, mostly out of reach."""
    rng = np.random.default_rng(seed)
    lo, hi = model.theta_range
    th = rng.uniform(lo, hi, n)
    p1, p2 = rng.uniform(0.4, 6.0, (2, n))
    tq = np.asarray(model.torque(th, p1, p2), float)
    kk = np.asarray(model.stiffness(th, p1, p2), float)
    m = n // 2
    tq[m:] = rng.uniform(-30, 30, n - m)
    kk[m:] = rng.uniform(-10, 80, n - m)
    return th, tq, kk


def tolerance(method: str, model: RECModel) -> float:
    return Allocator(model, method=method).backend.tolerance


def met(model: RECModel, th, tq, kk, p1, p2, tol: float) -> np.ndarray:
    """Whether pressures meet the demands to ``tol`` bar per chamber, from the model."""
    E, _ = model.matrices(th)
    et = np.asarray(model.torque(th, p1, p2)) - tq
    ek = np.asarray(model.stiffness(th, p1, p2)) - kk
    return ((np.abs(et) <= tol * np.abs(E[..., 0, :]).sum(-1) * (1 + 1e-9) + 1e-12 * abs(tq))
            & (np.abs(ek) <= tol * np.abs(E[..., 1, :]).sum(-1) * (1 + 1e-9)
               + 1e-12 * abs(kk)))


# -- the examples of the issue: each FEASIBLE with a wrong answer on main ---------------------
@pytest.mark.parametrize("method, weights", [("osqp", (1e-20, 1e-20)),
                                             ("cvxpy", (1e-20, 1e-20)),
                                             ("casadi", (1e200, 1e200))])
def test_the_issues_examples_meet_the_demand_and_say_so(model, method, weights):
    """On main: osqp (0.64, 0.64), cvxpy (3.2, 3.2), casadi (0.4, 0.4), all FEASIBLE with
    torque errors near −5 N·m."""
    ref = Allocator(model).allocate(0.4, 5, 20)
    assert ref.status is Status.FEASIBLE  # reachable: (3.04, 4.16) bar meets it
    got = Allocator(model, method=method, weights=weights).allocate(0.4, 5, 20)
    tol = tolerance(method, model)
    assert got.status is Status.FEASIBLE
    assert abs(got.p1 - ref.p1) <= tol and abs(got.p2 - ref.p2) <= tol
    E, _ = model.matrices(0.4)
    assert abs(got.torque_error) <= tol * np.abs(E[0]).sum()
    assert abs(got.stiffness_error) <= tol * np.abs(E[1]).sum()


@pytest.mark.parametrize("method", BACKENDS)
@pytest.mark.parametrize("s", [1e-6, 1e6])
def test_a_scaled_model_gets_the_same_allocation(model, method, s):
    """On main, on the model scaled by 1e-6, cvxpy said FEASIBLE on 150/150 reachable
    demands with > 0.1 % error (up to 5.3 bar off), osqp on 214/400, casadi 169/400."""
    n = 12 if method == "cvxpy" else 60
    th, tq, kk = demands(model, n, seed=1)
    ref = Allocator(model).allocate_batch(th, tq, kk)
    got = Allocator(scaled(model, s), method=method).allocate_batch(th, s * tq, s * kk)
    tol = tolerance(method, model)
    np.testing.assert_allclose(got.p1, ref.p1, rtol=0, atol=tol)
    np.testing.assert_allclose(got.p2, ref.p2, rtol=0, atol=tol)
    np.testing.assert_array_equal(got.status, ref.status)
    reachable = np.arange(n) < n // 2
    assert np.all(got.status[reachable] == Status.FEASIBLE)


@pytest.mark.parametrize("method", BACKENDS)
def test_uniformly_scaled_weights_and_models_give_the_same_allocation(model, method):
    """Weights times 1e-20 … 1e20 and models times 1e-6 … 1e6 (and both at once): the
    exact method's answer on the unscaled problem, to the backend's tolerance."""
    n = 4 if method == "cvxpy" else 16
    th, tq, kk = demands(model, n, seed=2)
    w = Allocator(model).settings.weights
    ref = Allocator(model).allocate_batch(th, tq, kk)
    tol = tolerance(method, model)
    rng = np.random.default_rng(3)
    cases = [(1.0, c) for c in (1e-20, 1e20)] + [(s, 1.0) for s in (1e-6, 1e6)]
    cases += [(10 ** rng.uniform(-6, 6), 10 ** rng.uniform(-20, 20)) for _ in range(4)]
    for s, c in cases:
        m = scaled(model, s) if s != 1.0 else model
        got = Allocator(m, method=method, weights=(c * w[0], c * w[1])).allocate_batch(
            th, s * tq, s * kk)
        assert np.max(np.abs(got.p1 - ref.p1)) <= tol, (s, c)
        assert np.max(np.abs(got.p2 - ref.p2)) <= tol, (s, c)
        np.testing.assert_array_equal(got.status, ref.status, err_msg=f"{(s, c)}")


def test_the_normalisation_is_by_powers_of_two():
    """So that it rounds nothing: the normalised numbers are the given ones times 2^k."""
    for wt, wk, e in [(1e-20, 3e-21, (1e-5, -2e-6, 3e-6, 4e-6)), (1e200, 0.0, (8.0, 1, 2, 3)),
                      (1.0, 0.0076, (-5.0, 6.0, 2.0, -1.5))]:
        ot, ok, sigma = normalisation(wt, wk, *e)
        for x in (ot / wt, sigma):
            assert math.frexp(x)[0] == 0.5
        assert 0.5 <= max(ot, ok) < 1.0 and ok / ot == wk / wt
        a = max(math.sqrt(ot) * max(abs(e[0]), abs(e[1])),
                math.sqrt(ok) * max(abs(e[2]), abs(e[3]))) * sigma
        assert 0.5 <= a < 1.0


# -- the status is computed from the answer ---------------------------------------------------
def _perturbed(model, shift: tuple[float, float]):
    """An osqp Allocator whose solver returns the exact optimum of the problem it is handed
    moved by ``shift`` bar (a stand-in for a solver that stops short)."""
    a = Allocator(model, method="osqp")

    def pressures(params, e11, e12, e21, e22, d1, d2, lo1, hi1, lo2, hi2):
        p1, p2, _ = box_qp.solve(e11, e12, e21, e22, d1, d2, params[0], params[1],
                                 PRIORITY_NONE, lo1, hi1, lo2, hi2)
        return p1 + shift[0], p2 + shift[1]

    a.backend.pressures = pressures
    return a


def test_an_answer_that_misses_a_reachable_demand_is_not_feasible(model):
    th, tq, kk = demands(model, 200, seed=4)
    ref = Allocator(model).allocate_batch(th, tq, kk)
    for shift in [(1e-3, 0.0), (0.0, -2e-5), (3e-6, 3e-6)]:
        got = _perturbed(model, shift).allocate_batch(th, tq, kk)
        # where the pressures moved (inside the box), the demand is missed: never FEASIBLE
        moved = (np.abs(got.p1 - ref.p1) > 2e-6) | (np.abs(got.p2 - ref.p2) > 2e-6)
        reachable = ref.status == Status.FEASIBLE
        assert np.sum(moved & reachable) > 20
        assert np.all(got.status[moved & reachable] == Status.ITERATION_LIMIT)
        # the pressures are the solver's own, and the errors say how far off they are
        inside = moved & reachable
        np.testing.assert_allclose(got.p1[inside], np.clip(ref.p1 + shift[0], 0.4, 6)[inside])
        assert np.all(~met(model, th, tq, kk, got.p1, got.p2, BACKEND_TOL)[inside])


def test_status_and_bound_flags_agree_with_an_independent_check(model):
    """For answers off the optimum by 0 … 1e-3 bar: FEASIBLE exactly when the model says the
    pressures meet the demand to the tolerance; SATURATED only for the best compromise,
    with a chamber at a bound; the flags name the bounds the pressures sit at."""
    th, tq, kk = demands(model, 120, seed=5)
    w = Allocator(model).settings.weights
    ref = Allocator(model).allocate_batch(th, tq, kk)

    def objective(p1, p2):
        return (w[0] * (np.asarray(model.torque(th, p1, p2)) - tq) ** 2
                + w[1] * (np.asarray(model.stiffness(th, p1, p2)) - kk) ** 2)

    seen = set()
    for size in (0.0, 1e-9, 3e-7, 1e-5, 1e-3):
        for sign in ((1, 1), (-1, 1), (1, -1), (-1, -1)):
            got = _perturbed(model, (sign[0] * size, sign[1] * size)).allocate_batch(th, tq,
                                                                                     kk)
            seen.update(int(s) for s in got.status)
            ok = met(model, th, tq, kk, got.p1, got.p2, BACKEND_TOL)
            np.testing.assert_array_equal(got.status == Status.FEASIBLE, ok)
            sat = got.status == Status.SATURATED
            assert np.all(ref.status[sat] == Status.SATURATED)
            gap = objective(got.p1, got.p2) - objective(ref.p1, ref.p2)
            assert np.all(gap[sat] <= 1e-4 * (1 + objective(ref.p1, ref.p2)[sat]))
            assert np.all((got.bound1[sat] != Bound.FREE) | (got.bound2[sat] != Bound.FREE))
            for p, b in ((got.p1, got.bound1), (got.p2, got.bound2)):
                at = np.where(p <= 0.4 + 1e-9, Bound.LOWER,
                              np.where(p >= 6 - 1e-9, Bound.UPPER, Bound.FREE))
                np.testing.assert_array_equal(b, at)
            if size >= 1e-5:  # far off: nothing is met or the best compromise
                assert not np.any(got.status[ref.status == Status.FEASIBLE] == Status.FEASIBLE)
    assert {int(Status.FEASIBLE), int(Status.SATURATED), int(Status.ITERATION_LIMIT)} <= seen


def test_answer_code_by_case():
    """The four outcomes on one small problem, E = I, d = (1, 1), box [0, 2]², where the
    exact optimum is (1, 1), met; and d = (3, 1): (2, 1), saturated at hi1."""
    box = (0.0, 2.0, 0.0, 2.0)
    args = (1.0, 0.0, 0.0, 1.0)
    tol = 1e-6
    assert answer_code(1 + 1e-7, 1.0, 1.0, 1.0, CODE_MET, *args, 1.0, 1.0, 1.0, 1.0, *box,
                       tol)[2] == CODE_MET
    assert answer_code(1 + 1e-5, 1.0, 1.0, 1.0, CODE_MET, *args, 1.0, 1.0, 1.0, 1.0, *box,
                       tol)[2] == CODE_ITERATION_CAP
    # saturated: near the bound is put on it; off the bound is not the best compromise
    p1, p2, code = answer_code(2 - 5e-7, 1.0, 2.0, 1.0, CODE_SATURATED, *args, 3.0, 1.0, 1.0,
                               1.0, *box, tol)
    assert (p1, p2, code) == (2.0, 1.0, CODE_SATURATED)
    assert answer_code(2 - 1e-4, 1.0, 2.0, 1.0, CODE_SATURATED, *args, 3.0, 1.0, 1.0, 1.0,
                       *box, tol)[2] == CODE_ITERATION_CAP
    # outside the box: clipped first (as the pipeline's safety clip)
    assert answer_code(2 + 1.0, 1.0, 2.0, 1.0, CODE_SATURATED, *args, 3.0, 1.0, 1.0, 1.0,
                       *box, tol)[:2] == (2.0, 1.0)
    # not unique (a zero weight): any point of the optimal segment p1 = 1 is optimal
    assert answer_code(1.0, 0.3, 1.0, 0.0, CODE_NOT_UNIQUE, *args, 1.0, 5.0, 1.0, 0.0, *box,
                       tol)[2] == CODE_NOT_UNIQUE
    assert answer_code(1.1, 0.3, 1.0, 0.0, CODE_NOT_UNIQUE, *args, 1.0, 5.0, 1.0, 0.0, *box,
                       tol)[2] == CODE_ITERATION_CAP


def test_a_new_backend_gets_the_status_logic_by_subclassing():
    """The interface the other backends implement: ``pressures(params, E, d, box)``."""

    class Halfway(QPBackend):
        def pressures(self, params, e11, e12, e21, e22, d1, d2, lo1, hi1, lo2, hi2):
            return 0.5 * (lo1 + hi1), 0.5 * (lo2 + hi2)

    b = Halfway()
    params = np.array([1.0, 1.0, float(PRIORITY_NONE)])
    # demand met at the box centre (3.2, 3.2): FEASIBLE; elsewhere it misses: not
    e = (-5.0, 6.0, 2.0, 1.0)
    tau, k = e[0] * 3.2 + e[1] * 3.2, e[2] * 3.2 + e[3] * 3.2
    assert b.solve(params, 0.0, *e, 0.0, 0.0, tau, k, 0.4, 6.0, 0.4, 6.0)[2] == CODE_MET
    assert b.solve(params, 0.0, *e, 0.0, 0.0, tau + 1, k, 0.4, 6.0, 0.4, 6.0)[2] == \
        CODE_ITERATION_CAP
    assert b.solve(params, 0.0, *e, 0.0, 0.0, 1e3, k, 0.4, 6.0, 0.4, 6.0)[2] == \
        CODE_ITERATION_CAP  # far out of reach, but the centre is not the best compromise
