"""Models nonlinear in pressure: the virtual muscle pair, the spline model and its fit,
files, and the nonlinear allocation (against a dense grid and IPOPT)."""

from __future__ import annotations

import itertools
import json
import math
import re

import numpy as np
import pytest

import recopt
from recopt import Allocator, ConfigurationError, ModelError, Status, TorqueMapError
from recopt.allocation.reference import dense_grid_optimum
from recopt.bench import demand_set, plant_tracking
from recopt.codegen import find_c_compiler
from recopt.errors import ModelFileError
from recopt.model import SplineModel

# -- the plant ------------------------------------------------------------------------------


def test_the_muscle_pair_is_slack_below_its_threshold_and_stiffens_with_pressure(pam):
    th = np.linspace(*pam.theta_range, 7)
    # muscle 2 alone: no torque per bar below the knee (0.5-1.1 bar), about linear above
    low = pam.active_torque(2, th, 0.3)
    assert np.all(low < 0.05 * pam.active_torque(2, th, 6.0))
    slope = (pam.active_torque(2, th, 6.0) - pam.active_torque(2, th, 4.0)) / 2.0
    assert np.all(slope > 2.0)
    # the knee rises as the muscle shortens (θ up for muscle 2)
    assert pam.active_torque(2, th[-1], 1.0) < pam.active_torque(2, th[0], 1.0)
    k_low, k_high = pam.joint_stiffness(th, 1.0, 1.0), pam.joint_stiffness(th, 6.0, 6.0)
    assert np.all(k_high > 3 * k_low)


def test_the_muscle_pairs_stiffness_is_the_angle_derivative(pam):
    rng = np.random.default_rng(0)
    th = rng.uniform(*pam.theta_range, 200)
    p1, p2 = rng.uniform(0, 6, (2, 200))
    h = 1e-6
    fd = -(pam.joint_torque(th + h, p1, p2) - pam.joint_torque(th - h, p1, p2)) / (2 * h)
    np.testing.assert_allclose(pam.joint_stiffness(th, p1, p2), fd, rtol=1e-6, atol=1e-6)


def test_muscle_pair_parameters_are_checked():
    with pytest.raises(ConfigurationError, match="the muscles' contraction over the range is "
                       r"-0\.\d+\.\.0\.\d+; it must stay within 0\.\.0\.\d+"):
        recopt.virtual_muscle_pair(pulley_radius=0.08)
    with pytest.raises(ConfigurationError, match="unknown parameter"):
        recopt.virtual_muscle_pair(radius=1.0)


# -- the model ------------------------------------------------------------------------------


def test_the_spline_model_serves_the_muscle_pair_and_the_linear_does_not(pam, spline_model,
                                                                         pam_measurement):
    """The issue's figures, judged by the plant on demands from its own attainable set."""
    spline = plant_tracking(pam, spline_model, n=4000)
    linear = plant_tracking(pam, recopt.fit(pam_measurement.torque_map), n=4000)
    assert spline["torque_rms"] <= 0.3 and spline["torque_p95"] <= 0.6  # measured 0.12, 0.26
    assert spline["stiffness_rms_pct"] <= 5.0  # measured 1.1 %
    assert linear["torque_rms"] > 3 * spline["torque_rms"]  # measured 0.89 N·m


def test_on_the_srec_the_spline_is_at_least_as_good_and_linear_is_the_default(
        plant, torque_map, model):
    spline = recopt.fit(torque_map, pressure_model="spline")
    s, lin = plant_tracking(plant, spline, n=3000), plant_tracking(plant, model, n=3000)
    assert s["torque_rms"] <= lin["torque_rms"] and s["stiffness_rms"] <= lin["stiffness_rms"]
    assert recopt.fit(torque_map, pressure_model="linear") == model
    assert model.pressure_model == "linear" and spline.pressure_model == "spline"


def test_derivatives_against_finite_differences_and_casadi(spline_model):
    m = spline_model
    rng = np.random.default_rng(1)
    lo, hi = m.theta_range
    th = rng.uniform(lo + 0.01, hi - 0.01, 100)
    p1, p2 = rng.uniform(0.5, 5.5, (2, 100))
    h = 1e-6
    fd_k = -(m.torque(th + h, p1, p2) - m.torque(th - h, p1, p2)) / (2 * h)
    np.testing.assert_allclose(m.stiffness(th, p1, p2), fd_k, rtol=1e-6, atol=1e-5)
    E, r = m.matrices(th, p1, p2)
    for j, (dp1, dp2) in enumerate(((h, 0.0), (0.0, h))):
        d_tau = (m.torque(th, p1 + dp1, p2 + dp2) - m.torque(th, p1 - dp1, p2 - dp2)) / (2 * h)
        d_k = (m.stiffness(th, p1 + dp1, p2 + dp2)
               - m.stiffness(th, p1 - dp1, p2 - dp2)) / (2 * h)
        np.testing.assert_allclose(E[:, 0, j], d_tau, rtol=1e-6, atol=1e-5)
        np.testing.assert_allclose(E[:, 1, j], d_k, rtol=1e-6, atol=1e-4)
    y = np.einsum("nij,nj->ni", E, np.stack([p1, p2], -1)) + r
    np.testing.assert_allclose(y[:, 0], m.torque(th, p1, p2), atol=1e-12)
    f = m.functions
    for i in range(0, 100, 9):
        assert float(f["torque"](th[i], p1[i], p2[i])) == pytest.approx(
            m.torque(th[i], p1[i], p2[i]), abs=1e-10)
        assert float(f["stiffness"](th[i], p1[i], p2[i])) == pytest.approx(
            m.stiffness(th[i], p1[i], p2[i]), abs=1e-9)
        Ec, rc = f["matrices"](th[i], p1[i], p2[i])
        np.testing.assert_allclose(np.array(Ec), E[i], atol=1e-9)
        np.testing.assert_allclose(np.array(rc).ravel(), r[i], atol=1e-8)


def test_the_allocators_polynomial_cells_are_the_models_spline(spline_model):
    """The hot path's power form per knot cell (scipy's PPoly.from_spline along each axis)
    against the model's own B-spline evaluation, on random points, on every knot and at the
    box ends; and the fixed-pressure cubics against a chamber evaluation there. Tolerance
    1e-11: the two forms round differently (measured ≤ 3.3e-13 on values up to ~100)."""
    from recopt.allocation.families import spline_params, spline_tables
    from recopt.allocation.kernels import spline_eval as nl
    from recopt.allocation.kernels.gauss_newton import GRID

    m = spline_model
    alloc = Allocator(m)
    params = spline_params(alloc.settings, m)
    cl, tt, tp, fx, bcl, bfx = spline_tables(m, params)
    assert cl.shape == (2, tt.size - 7, tp.size - 7, 6, 4)
    # the ∂/∂θ cubic's rows: 3 f₃ and 2 f₂ of the value's, exactly
    np.testing.assert_array_equal(cl[..., 4, :], 3.0 * cl[..., 3, :])
    np.testing.assert_array_equal(cl[..., 5, :], 2.0 * cl[..., 2, :])
    rng = np.random.default_rng(7)
    lo, hi = m.theta_range
    th = np.concatenate([rng.uniform(lo, hi, 300), np.clip(tt, lo, hi)[:300]])
    p1 = np.concatenate([rng.uniform(0.4, 6.0, 300), np.resize(tp, th.size - 300)])
    p2 = np.concatenate([rng.uniform(0.4, 6.0, 300), np.resize(tp[::-1], th.size - 300)])
    p1[:2], p2[:2] = (0.4, 6.0), (6.0, 0.4)
    E, _ = m.matrices(th, p1, p2)
    tau, k = m.torque(th, p1, p2), m.stiffness(th, p1, p2)
    for i in range(th.size):
        t_i, k_i, e11, e12, e21, e22 = nl.linearisation(cl, tt, tp, fx, bcl, bfx, params,
                                                        th[i], 0.0, p1[i], p2[i])
        assert t_i == pytest.approx(tau[i], abs=1e-11)
        assert k_i == pytest.approx(k[i], abs=1e-11)
        np.testing.assert_allclose([[e11, e12], [e21, e22]], E[i], atol=1e-11)
    s = alloc.settings
    g = np.array(nl.fixed_pressures(s.p_min, s.p_max, GRID))
    out = np.empty((2, g.size))
    for t in th[:50]:
        _, it, v = nl.demand(cl, tt, t)
        for c in range(2):
            nl.chamber_grid(cl, tt, tp, fx, bcl, bfx, params, t, 0.0, c, g, out)
            np.testing.assert_allclose(
                [nl.fixed_value(fx, bfx, 0.0, it, v, c, a) for a in range(g.size)], out.T,
                rtol=0, atol=1e-11)


def test_the_fit_imposes_that_more_air_never_pulls_back(spline_model, pam_measurement):
    th = np.linspace(*spline_model.theta_range, 61)
    p = np.linspace(0, 6, 241)
    T, P = np.meshgrid(th, p, indexing="ij")
    for c in (1, 2):
        d = spline_model._eval(c, T, P, (0, 1))
        assert d.min() >= -1e-9
    free = recopt.fit(pam_measurement.torque_map, pressure_model="spline", monotone=False)
    assert free.fit_report.chambers[0].rmse <= spline_model.fit_report.chambers[0].rmse
    assert spline_model.fit_report.chambers[0].rmse < 0.25  # N·m, measured 0.08


def test_spline_files_round_trip_and_are_checked(spline_model, tmp_path):
    path = spline_model.save(tmp_path / "pam.json")
    back = recopt.model.load(path)
    assert isinstance(back, SplineModel) and back == spline_model
    assert SplineModel.load(path) == spline_model
    with pytest.raises(ModelFileError, match="is a SplineModel file \\(nonlinear in pressure\\); "
                       "read it with recopt.model.load"):
        recopt.RECModel.load(path)
    doc = json.loads(path.read_text())
    bad = dict(doc, degree=2)
    (tmp_path / "deg.json").write_text(json.dumps(bad))
    with pytest.raises(ModelFileError, match="field 'degree' is 2; recopt's spline models are "
                       "cubic"):
        recopt.model.load(tmp_path / "deg.json")
    rows = doc["chambers"]["1"]["coefficients"]
    doc["chambers"]["1"]["coefficients"] = rows[:-1]
    (tmp_path / "shape.json").write_text(json.dumps(doc))
    nb_t, nb_p = spline_model.coefficients.shape[1:]
    with pytest.raises(ModelFileError, match=rf"shape.json: coefficients1 has shape "
                       rf"\({nb_t - 1}, {nb_p}\); the knots need \({nb_t}, {nb_p}\)"):
        recopt.model.load(tmp_path / "shape.json")
    (tmp_path / "junk.json").write_text('{"format": "recopt.SplineModel", "version": 1,')
    with pytest.raises(ModelFileError, match="junk.json: not valid JSON"):
        recopt.model.load(tmp_path / "junk.json")


def _subset(tm, mask):
    return recopt.TorqueMap(tm.chamber[mask], tm.theta[mask], tm.pressure[mask],
                            tm.torque[mask], sweep=tm.sweep[mask], source="rig.csv")


def test_too_little_data_for_a_spline_is_refused(pam_measurement):
    tm = pam_measurement.torque_map
    one_level = _subset(tm, np.isin(tm.pressure, [0.0, 3.0, 6.0]))
    with pytest.raises(TorqueMapError, match="chamber 1 has 25 distinct angle\\(s\\) and 3 "
                       "distinct pressure\\(s\\); a cubic spline in angle and pressure needs "
                       "at least 4 of each"):
        recopt.fit(one_level, pressure_model="spline")
    few_angles = _subset(tm, np.isin(np.round(np.degrees(tm.theta), 6), [-30.0, 0.0, 30.0]))
    with pytest.raises(TorqueMapError, match="3 distinct angle"):
        recopt.fit(few_angles, pressure_model="spline")
    no_zero = _subset(tm, tm.pressure > 0.0)
    with pytest.raises(TorqueMapError, match="the lowest pressure measured is 0.5 bar; a "
                       "spline model needs captures at 0 bar"):
        recopt.fit(no_zero, pressure_model="spline")
    with pytest.raises(ModelError, match="pressure_model must be 'linear' or 'spline'"):
        recopt.fit(tm, pressure_model="cubic")


def test_a_spline_model_says_what_it_cannot_do(spline_model):
    with pytest.raises(ModelError, match="depend on the pressures: pass p1 and p2"):
        spline_model.matrices(0.1)
    with pytest.raises(recopt.OutOfRangeError, match="theta = 1.0 rad is outside"):
        spline_model.torque(1.0, 1.0, 1.0)
    with pytest.raises(ConfigurationError, match="method 'exact' allocates linear models; "
                       "this model is 'spline' \\(nonlinear in pressure\\): use method "
                       "'nonlinear'"):
        Allocator(spline_model, method="exact")
    with pytest.raises(ConfigurationError, match="the pressure box 0.4..7 bar leaves the "
                       "spline model's fitted range 0..6 bar"):
        Allocator(spline_model, p_max=7.0)


# -- the allocation ----------------------------------------------------------------------------


def _objective(alloc, res):
    wt, wk = alloc.settings.weights
    return wt * res.torque_error ** 2 + wk * res.stiffness_error ** 2


def test_nonlinear_allocation_reaches_the_global_optimum(spline_model):
    """Within 1e-9 relative (plus 1e-12 absolute, a 1e-6 N·m torque error) of a dense
    201 × 201 grid polished by L-BFGS-B, on 2,000 benchmark demands (the benchmark runs
    10,000: same result)."""
    alloc = Allocator(spline_model)
    th, tq, kk, _ = demand_set(spline_model, 2000, seed=3)
    res = alloc.allocate_batch(th, tq, kk)
    _, _, f_ref = dense_grid_optimum(alloc, th, tq, kk)
    f = _objective(alloc, res)
    assert np.all(f <= f_ref * (1 + 1e-9) + 1e-12), np.max((f - f_ref) / (f_ref + 1e-12))
    assert np.all((res.p1 >= 0.4) & (res.p1 <= 6.0) & (res.p2 >= 0.4) & (res.p2 <= 6.0))
    met = res.status == Status.FEASIBLE
    assert met.sum() > 800 and np.all(np.abs(res.torque_error[met]) < 1e-6)
    sat = res.status == Status.SATURATED
    assert np.all((res.bound1[sat] != 0) | (res.bound2[sat] != 0))
    assert np.sum(res.status == Status.ITERATION_LIMIT) <= 5  # measured 0-3 in 20,000


def test_finer_knots_a_slack_chamber_and_a_misleading_linearisation(pam_measurement):
    """With finer knots (14 × 12) the fit's slack region is exactly flat (a chamber at 0.4
    bar there has a zero column of E: Gauss–Newton cannot see that more air engages it)
    and E22 changes sign within 0.13 bar near 6 bar (the Gauss–Newton target is far off
    and no halving of the step lowers the objective). The restart from the slack chamber's
    next grid pressure and the Levenberg–Marquardt steps reach what the dense grid finds:
    on these 500 benchmark demands 27 ended worse than it before them, 3 now (two start in
    the wrong basin, one ends at the iteration cap 8e-4 short)."""
    # (the monotone fit with these knots, 2.2e5, is built in test_finer_knots_...; the
    # unconstrained one costs a sixth)
    fine = recopt.fit(pam_measurement.torque_map, pressure_model="spline", knots=(14, 12),
                      monotone=False)
    alloc = Allocator(fine)
    th, tq, kk, _ = demand_set(fine, 500, seed=4)
    res = alloc.allocate_batch(th, tq, kk)
    # demand 2: the grid's best start (6, 0.4) leaves chamber 2 slack; the optimum engages
    # it at 1.12 bar and meets the demand
    assert res.status[2] == Status.FEASIBLE and abs(res.torque_error[2]) < 1e-6
    assert res.p2[2] > 1.0
    _, _, f_ref = dense_grid_optimum(alloc, th, tq, kk)
    f = _objective(alloc, res)
    # demand 145: Gauss-Newton stopped 0.25 % short at (3.178, 5.918) without the damping
    assert f[145] <= f_ref[145] * (1 + 1e-9) + 1e-12
    assert np.sum(f > f_ref * (1 + 1e-9) + 1e-12) <= 6


def test_nonlinear_is_never_worse_than_ipopt(spline_model):
    alloc, ipopt = Allocator(spline_model), Allocator(spline_model, method="ipopt")
    th, tq, kk, _ = demand_set(spline_model, 60, seed=4)
    a, b = alloc.allocate_batch(th, tq, kk), ipopt.allocate_batch(th, tq, kk)
    ok = b.status != Status.FAILED
    assert ok.sum() >= 45
    fa, fb = _objective(alloc, a), _objective(ipopt, b)
    assert np.all(fa[ok] <= fb[ok] * (1 + 1e-9) + 1e-12)
    # consistent statuses: what IPOPT meets (to its tolerance), nonlinear meets exactly
    both = ok & (b.status == Status.FEASIBLE)
    assert both.sum() > 10 and np.all(a.status[both] == Status.FEASIBLE)


def test_nonlinear_scalar_batch_rate_limit_and_priority(spline_model):
    alloc = Allocator(spline_model, rate_limit=0.05)
    th, tq, kk, _ = demand_set(spline_model, 300, seed=5)
    steps, prev = [], None
    for i in range(th.size):
        r = alloc.allocate(th[i], tq[i], kk[i])
        if prev is not None:
            steps.append(max(abs(r.p1 - prev[0]), abs(r.p2 - prev[1])))
        prev = (r.p1, r.p2)
    assert max(steps) <= 0.05 + 1e-12
    free = Allocator(spline_model)
    batch = free.allocate_batch(th, tq, kk)
    for i in range(0, 300, 23):
        one = free.allocate(th[i], tq[i], kk[i])
        assert (one.p1, one.p2, one.status) == (batch.p1[i], batch.p2[i], batch.status[i])
    prio = Allocator(spline_model, priority="torque").allocate_batch(th, tq, kk)
    reach = np.abs(batch.torque_error) < 1e-6
    assert np.all(np.abs(prio.torque_error) <= np.abs(batch.torque_error) + 1e-9)
    assert np.sum(np.abs(prio.torque_error) < 1e-6) >= reach.sum()


def test_bad_input_on_the_nonlinear_path(spline_model):
    alloc = Allocator(spline_model, on_invalid="hold")
    for args in ((math.nan, 1.0, 10.0), (0.1, math.inf, 10.0), (0.1, 1.0, 1e12)):
        r = alloc.allocate(*args, p_prev=(2.0, 3.0))
        assert (r.p1, r.p2, r.status) == (2.0, 3.0, Status.INVALID)
    r = Allocator(spline_model).allocate(2.0, 5.0, 30.0)
    assert r.status is Status.OUT_OF_RANGE and math.isfinite(r.torque)


# -- the C export -----------------------------------------------------------------------------

needs_cc = pytest.mark.skipif(find_c_compiler() is None, reason="no C compiler on PATH")


@needs_cc
@pytest.mark.parametrize("priority", [None, "torque", "stiffness"])
def test_the_c_export_of_a_spline_model_is_the_python_allocator_bit_for_bit(
        spline_model, tmp_path, priority):
    """Same tables, same operation order: identical pressures, torques and statuses on
    10,000 demands a priority, unreachable, NaN and out-of-range ones included."""
    py = Allocator(spline_model, priority=priority)
    c = Allocator(spline_model, method="compiled", priority=priority,
                  options={"cache_dir": str(tmp_path)})
    th, tq, kk, _ = demand_set(spline_model, 10_000, seed=9)
    tq[::500] = np.nan
    th[7::700] = 3.0
    kk[3::900] = 1e12
    a, b = py.allocate_batch(th, tq, kk), c.allocate_batch(th, tq, kk)
    for name in ("p1", "p2", "torque", "stiffness", "status", "bound1", "bound2"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    r = Allocator(spline_model, method="compiled", rate_limit=0.05, on_invalid="hold",
                  options={"cache_dir": str(tmp_path)})
    s = Allocator(spline_model, rate_limit=0.05, on_invalid="hold")
    for i in range(400):
        x, y = r.allocate(th[i], tq[i], kk[i]), s.allocate(th[i], tq[i], kk[i])
        assert (x.p1, x.p2, x.status) == (y.p1, y.p2, y.status), i
    E, rr = c.backend.matrices(0.1, 2.0, 3.0)
    E2, r2 = spline_model.matrices(0.1, 2.0, 3.0)
    np.testing.assert_allclose(E, E2, atol=1e-12)
    np.testing.assert_allclose(rr, r2, atol=1e-11)


@needs_cc
@pytest.mark.parametrize("settings", [{"weights": (1.0, 1.0)}, {"weights": (1e-6, 1.0)},
                                      {"priority": "torque"}])
def test_the_c_export_is_bit_for_bit_where_the_branch_and_bound_works(
        spline_model, tmp_path, settings):
    """Unattainable demands over a box down to 0 bar (the slack region): the branch and
    bound moves the local end on some of these (measured on 300 of them: 4, 6 and 46 for
    these settings, 2026-12-20) and searches up to 100–170 boxes on others; the C port
    follows it there too, ITERATION_LIMIT included where it occurs."""
    py = Allocator(spline_model, p_min=0.0, **settings)
    c = Allocator(spline_model, p_min=0.0, method="compiled",
                  options={"cache_dir": str(tmp_path)}, **settings)
    th, tq, kk, _ = demand_set(spline_model, 2000, seed=11, p_min=0.0)
    rng = np.random.default_rng(12)
    tq = tq + rng.normal(0.0, 6.0, tq.size)
    kk = kk + rng.normal(0.0, 8.0, kk.size)
    a, b = py.allocate_batch(th, tq, kk), c.allocate_batch(th, tq, kk)
    for name in ("p1", "p2", "torque", "stiffness", "status", "bound1", "bound2"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert np.sum(a.status == Status.SATURATED) > 400  # demands the search must work on


def test_the_spline_header_in_both_precisions(spline_model):
    from recopt.codegen import generate_c

    header, source = generate_c(spline_model, Allocator(spline_model).settings)
    assert ("void recopt_matrices(double theta, double p1, double p2, double E[4], double "
            "r[2]);") in header
    assert "#define RECOPT_STATUS_ITERATION_LIMIT 6" in header
    assert "#define RECOPT_NONLINEAR 1" in source and "recopt_chamber(" in source
    assert "#define RECOPT_CERTIFY 1" in source  # double: the certified search
    header, source = generate_c(spline_model, Allocator(spline_model).settings,
                                precision="single")
    assert ("void recopt_matrices(float theta, float p1, float p2, float E[4], float "
            "r[2]);") in header
    assert "#define RECOPT_CERTIFY 0" in source  # single: the bounded local search


# -- feasibility ----------------------------------------------------------------------------


def test_the_attainable_set_of_a_nonlinear_model(spline_model):
    """Images of in-box pressures are inside; far demands outside at the allocator's
    distance; the ranges agree with a brute-force 801 × 801 grid."""
    theta = 0.2
    reg = recopt.feasible_region(spline_model, theta)
    assert len(reg.boundary) >= 4 and all(c.shape[1] == 2 for c in reg.boundary)
    rng = np.random.default_rng(7)
    p = rng.uniform(0.4, 6.0, (200, 2))
    tau = spline_model.torque(theta, p[:, 0], p[:, 1])
    k = spline_model.stiffness(theta, p[:, 0], p[:, 1])
    assert np.all(reg.contains(tau, k)) and np.all(reg.distance(tau, k) >= 0)
    far_t, far_k = tau[:20] + 40.0, k[:20] + 60.0
    d = reg.distance(far_t, far_k)
    alloc = Allocator(spline_model)
    res = alloc.allocate_batch(np.full(20, theta), far_t, far_k)
    wt, wk = alloc.settings.weights
    np.testing.assert_allclose(-d, np.sqrt(wt * res.torque_error ** 2
                                           + wk * res.stiffness_error ** 2), rtol=1e-12)
    pt, pk = reg.project(far_t, far_k)
    np.testing.assert_array_equal(pt, res.torque)
    np.testing.assert_array_equal(pk, res.stiffness)
    g = np.linspace(0.4, 6.0, 801)
    P1, P2 = np.meshgrid(g, g, indexing="ij")
    T, K = spline_model.torque(theta, P1, P2), spline_model.stiffness(theta, P1, P2)
    lo, hi = reg.torque_range(k[:5])
    for i in range(5):
        sel = np.abs(K - k[i]) < 0.05  # the grid's band around the level set
        assert lo[i] <= tau[i] <= hi[i]
        assert abs(lo[i] - T[sel].min()) < 0.2 and abs(hi[i] - T[sel].max()) < 0.2
    assert np.isnan(reg.stiffness_range(500.0)[0])  # no pressure gives 500 N·m


def test_envelopes_and_trajectory_checks_follow_for_a_nonlinear_model(spline_model):
    th = np.linspace(-0.4, 0.4, 5)
    env = recopt.envelopes(spline_model, th)
    reg = recopt.feasible_region(spline_model, float(th[2]))
    lo, hi = reg.torque_range(env.stiffness_levels)
    np.testing.assert_array_equal(env.torque_min[:, 2], lo)
    np.testing.assert_array_equal(env.torque_max[:, 2], hi)
    assert env.floor_torque[2] == pytest.approx(spline_model.torque(th[2], 0.4, 0.4))
    t = np.linspace(0.0, 1.0, 40)
    tq = np.linspace(-45.0, 45.0, 40)  # sweeps through and beyond the attainable torques
    chk = recopt.check_trajectory(spline_model, t, np.full(40, 0.2), tq, np.full(40, 25.0))
    assert 0.2 < chk.reachable_fraction < 0.95 and chk.first_violation == 0
    inside = chk.reachable
    assert np.all(chk.margin[inside] >= 0) and np.all(chk.margin[~inside] < 0)
    at = recopt.feasible_region(spline_model, 0.2)
    outside = at.distance(tq[~inside], np.full(int((~inside).sum()), 25.0))
    np.testing.assert_allclose(chk.margin[~inside], outside, rtol=1e-12)
    np.testing.assert_allclose(chk.margin[inside],
                               at.distance(tq[inside], np.full(int(inside.sum()), 25.0)))


def test_what_still_needs_a_parallelogram_says_so(spline_model):
    many = recopt.feasibility.feasible_regions(spline_model, [0.1, 0.2])
    assert many.shape == (2,)
    with pytest.raises(ConfigurationError, match="boundary curves are drawn one angle at a "
                       "time"):
        _ = many.boundary
    with pytest.raises(ConfigurationError, match="this study needs a model linear in "
                       "pressure .*use feasible_region, which takes either family"):
        recopt.feasibility.linear_region(spline_model, [0.1, 0.2])


# -- issue 24, item 4: the derivatives a spline model can reach, bounded at construction ------

def _dense(knots: np.ndarray, per_cell: int = 8) -> np.ndarray:
    """Points through every knot cell, its ends included (θ in rad or p in bar)."""
    u = np.unique(knots)
    return np.unique(np.concatenate([np.linspace(a, b, per_cell + 1)
                                     for a, b in itertools.pairwise(u)]))


def test_the_derivative_bounds_hold_and_are_close(spline_model):
    """derivative_bounds(...)[m, n] bounds |∂θᵐ∂pⁿ cᵢ| (m, n ≤ 3, the orders the allocator's
    tables hold) on the valid range: at least scipy's own evaluation of that derivative
    (NdBSpline, an independent code) at every point of a grid through each knot cell, and
    within 1.6× of it (measured ≤ 1.54×: the convex hull of the derivative's B-spline
    coefficients is tight for a fitted model). The derivative's coefficients along each
    axis are scipy's BSpline.derivative's."""
    from scipy.interpolate import BSpline, NdBSpline

    from recopt.model._spline_limits import derivative_bounds, derivative_coefficients

    m = spline_model
    tt, tp = m.knots_theta, m.knots_pressure
    T, P = np.meshgrid(_dense(tt), _dense(tp), indexing="ij")
    pts = np.stack([T.ravel(), P.ravel()], -1)
    for c in range(2):
        C = m.coefficients[c]
        bound = derivative_bounds(tt, tp, C)
        spline = NdBSpline((tt, tp), C, 3)
        sampled = np.array([[np.max(np.abs(spline(pts, nu=(a, b)))) for b in range(4)]
                            for a in range(4)])
        assert np.all(bound >= sampled * (1 - 1e-12))
        assert np.all(bound <= 1.6 * sampled)
        d_t, knots_t = derivative_coefficients(C, tt, 0)
        d_p, knots_p = derivative_coefficients(C, tp, 1)
        for k in range(C.shape[1]):  # along θ, one pressure basis function at a time
            ref = BSpline(tt, C[:, k], 3).derivative()
            np.testing.assert_allclose(d_t[:, k], ref.c[:d_t.shape[0]], rtol=1e-14,
                                       atol=1e-12)
        for j in range(C.shape[0]):
            ref = BSpline(tp, C[j], 3).derivative()
            np.testing.assert_allclose(d_p[j], ref.c[:d_p.shape[1]], rtol=1e-14, atol=1e-12)
        assert np.array_equal(knots_t, tt[1:-1]) and np.array_equal(knots_p, tp[1:-1])


def test_recopts_own_fits_are_far_inside_the_derivative_cap(spline_model, pam_measurement,
                                                            torque_map):
    """The bound must not refuse real models: the muscle pair's fit, one with finer knots
    and the sREC's spline fit reach at most 1e6 (measured 92 N·m/(rad²·bar³), 2.0e5
    N·m/(rad³·bar³) and 1.1e3 N·m/rad³ with the default knots), six orders of magnitude
    under MAX_TABLE_VALUE. They were built by the constructor that checks the bound, so
    that they exist already says they pass."""
    from recopt.model import MAX_TABLE_VALUE
    from recopt.model._spline_limits import derivative_bounds

    # (the monotone fit with these knots, 2.2e5, is built in test_finer_knots_...; the
    # unconstrained one costs a sixth)
    fine = recopt.fit(pam_measurement.torque_map, pressure_model="spline", knots=(14, 12),
                      monotone=False)
    srec = recopt.fit(torque_map, pressure_model="spline")
    for m in (spline_model, fine, srec):
        worst = max(np.max(derivative_bounds(m.knots_theta, m.knots_pressure, c))
                    for c in m.coefficients)
        assert worst <= 1e-6 * MAX_TABLE_VALUE


def _pam_knots_scaled(spline_model, gap: float) -> np.ndarray:
    """The fitted model's angle knots, scaled so that the closest two lie ``gap`` rad
    apart."""
    tt = spline_model.knots_theta
    return tt * (gap / np.min(np.diff(np.unique(tt))))


@pytest.mark.parametrize("gap", [1e-120, 3e-299])
def test_knots_too_close_for_the_derivatives_are_refused_at_construction(spline_model, gap):
    """Issue 24's example: angle knots 1e-120 apart passed the relative knot gap (the span
    is tiny too) and gave the allocator NaN torque and stiffness (SINGULAR); 3e-299 apart,
    stiffness of 1e299 was accepted. The reason names the argument, the knots' spacing and
    the bound, which is at least the derivative scipy evaluates on those knots."""
    from scipy.interpolate import NdBSpline

    tt = _pam_knots_scaled(spline_model, gap)
    with pytest.raises(ModelError) as info:
        SplineModel(tt, spline_model.knots_pressure, *spline_model.coefficients)
    msg = str(info.value)
    spread = np.ptp(spline_model.coefficients[0])
    match = re.fullmatch(
        rf"field 'coefficients1' \(coefficients spread over {spread:.3g} N·m\) on the knots "
        r"of field "
        rf"'knots_theta', {gap:.3g} rad apart at the closest: c₁'s ∂/∂θ \(its share of the "
        r"stiffness\) can reach (\S+) N·m/rad, beyond 1e\+12 \(MAX_TABLE_VALUE, the cap of "
        r"the linear family's E and r; the allocator's tables hold every derivative up to "
        r"the third in each direction\); space the knots farther apart or smooth the "
        r"coefficients", msg)
    assert match, msg
    theta = _dense(tt)
    pts = np.stack(np.broadcast_arrays(theta[:, None], _dense(spline_model.knots_pressure)),
                   -1).reshape(-1, 2)
    slope = np.max(np.abs(NdBSpline((tt, spline_model.knots_pressure),
                                    spline_model.coefficients[0], 3)(pts, nu=(1, 0))))
    assert slope <= float(match.group(1)) <= 1.6 * slope  # (1e120 and more: > the cap)


def test_the_cap_is_the_linear_familys_to_the_digit(pam_measurement):
    """Scaled so that its largest derivative bound sits just under MAX_TABLE_VALUE, the
    fitted model loads; just over, it is refused naming that derivative (the bound scales
    with the coefficients: an independent check of where the cap lies). Fitted with 8 × 6
    interior knots, where a derivative's bound is far above the joint torque's (with the
    default's knots the torque reaches the cap first)."""
    from recopt.model import MAX_TABLE_VALUE
    from recopt.model._spline_limits import derivative_bounds

    m = recopt.fit(pam_measurement.torque_map, pressure_model="spline", knots=(8, 6))
    bounds = np.array([derivative_bounds(m.knots_theta, m.knots_pressure, c)
                       for c in m.coefficients])
    c, a, b = np.unravel_index(np.argmax(bounds), bounds.shape)
    # a mixed derivative of second order or more in both is the tables' largest (then the
    # message names it by its orders, with both directions' knots)
    assert a >= 2 and b >= 2
    worst = bounds[c, a, b]
    SplineModel(m.knots_theta, m.knots_pressure,
                *(m.coefficients * (0.999 * MAX_TABLE_VALUE / worst)))
    sup = "⁰¹²³"
    gap_t, gap_p = (np.min(np.diff(np.unique(t))) for t in (m.knots_theta, m.knots_pressure))
    with pytest.raises(ModelError, match=rf"field 'coefficients{c + 1}' .*on the knots of "
                       rf"field 'knots_theta', {gap_t:.3g} rad apart at the closest and of "
                       rf"field 'knots_pressure', {gap_p:.3g} bar apart at the closest: "
                       rf"∂θ{sup[a]}∂p{sup[b]} c{'₁₂'[c]} can reach 1e\+12 "
                       rf"N·m/\(rad{sup[a]}·bar{sup[b]}\), beyond 1e\+12"):
        SplineModel(m.knots_theta, m.knots_pressure,
                    *(m.coefficients * (1.001 * MAX_TABLE_VALUE / worst)))


def test_the_joint_torque_bound_counts_both_chambers_and_the_passive_term(spline_model):
    """Flat chambers at ±6e11 N·m have no derivative at all, but the joint torque
    c₂ − c₁ − ½(c₂(0) − c₁(0)) is bounded only by 1.5 × 1.2e12 (with passive="paper",
    by 1.2e12): both beyond the cap."""
    m = spline_model
    flat = np.full(m.coefficients.shape[1:], 6e11)
    for passive, bound in (("once", "1.8e\\+12"), ("paper", "1.2e\\+12")):
        with pytest.raises(ModelError, match=rf"fields 'coefficients1' and 'coefficients2': "
                           rf"the joint torque τ can reach {bound} N·m \(each chamber's bound, "
                           r"6e\+11 and 6e\+11"):
            SplineModel(m.knots_theta, m.knots_pressure, flat, -flat, passive=passive)
    SplineModel(m.knots_theta, m.knots_pressure, flat / 2, -flat / 2)  # 9e11: within


def test_knots_beyond_the_allocators_inputs_are_refused(spline_model):
    """Angle knots scaled to ±5.2e159 rad: every derivative is tiny, but the allocator's
    cell offset v reached 4e158 rad and v² overflowed (its torque was NaN). Knots must lie
    within ±1e9 (MAX_KNOT: larger inputs are invalid for the allocator)."""
    with pytest.raises(ModelError, match=r"knots_theta spans -5.2e\+159\.\.5.2e\+159; "
                       r"knots must lie within ±1e\+09"):
        SplineModel(np.round(spline_model.knots_theta, 2) * 1e160, spline_model.knots_pressure,
                    *spline_model.coefficients)
