"""The studies for both model families, batched over angles: against an 801 × 801
brute-force pressure grid, against the per-angle path, against contourpy and Green's
theorem, and the sweep's refusals (issue 26, item 3)."""

from __future__ import annotations

import importlib.util
import math
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

import recopt
from recopt import ConfigurationError
from recopt.feasibility import (
    boundary_samples,
    feasible_region,
    feasible_regions,
    floor_sensitivity,
    region_areas,
    supply_sensitivity,
    sweep,
    sweep_summary,
    vertex_covariance,
)

DEG = math.pi / 180
FAMILIES = ("linear", "spline")


@pytest.fixture(params=FAMILIES)
def family_model(request, model, spline_model):
    return model if request.param == "linear" else spline_model


def _angles(m) -> np.ndarray:
    lo, hi = m.theta_range
    return np.linspace(lo, hi, 5)[1:4]


def _brute_ranges(m, theta: float, levels: np.ndarray, along: int, n: int = 801
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Min/max of the free quantity on {fixed quantity = level} over an n × n pressure
    grid: the level set's crossings of every grid edge, linearly interpolated."""
    g = np.linspace(0.4, 6.0, n)
    P1, P2 = np.meshgrid(g, g, indexing="ij")
    T = np.asarray(m.torque(theta, P1, P2))
    K = np.asarray(m.stiffness(theta, P1, P2))
    fixed, free = (K, T) if along == 0 else (T, K)
    lo, hi = [], []
    for c in levels:
        vals = [free[fixed == c]]
        for ax in (0, 1):
            f0, f1 = np.moveaxis(fixed, ax, 0)[:-1], np.moveaxis(fixed, ax, 0)[1:]
            v0, v1 = np.moveaxis(free, ax, 0)[:-1], np.moveaxis(free, ax, 0)[1:]
            hit = (f0 - c) * (f1 - c) < 0
            t = (c - f0[hit]) / (f1[hit] - f0[hit])
            vals.append(v0[hit] + t * (v1[hit] - v0[hit]))
        v = np.concatenate(vals)
        lo.append(v.min() if v.size else np.nan)
        hi.append(v.max() if v.size else np.nan)
    return np.array(lo), np.array(hi)


#: Tolerances of the ranges against the 801 × 801 grid (grid step h = 0.007 bar). The
#: brute force samples each level set at spacing ≤ h√2 with linear interpolation, so it
#: misses an extreme by O(h²) × the free quantity's curvature along the set; a linear
#: model's ranges are exact (its extremes at box edges, grid lines) up to rounding.
RANGE_TOL = {"linear": (1e-9, 1e-9), "spline": (2e-3, 2e-2)}  # (N·m, N·m/rad)


@pytest.mark.parametrize("family", FAMILIES)
def test_ranges_agree_with_an_801_by_801_brute_force_grid(family, model, spline_model):
    m = model if family == "linear" else spline_model
    th = _angles(m)
    regs = feasible_regions(m, th)
    env = recopt.envelopes(m, th)
    ext = boundary_samples(m, th, 0.4, 6.0).extents()
    tol_t, tol_k = RANGE_TOL[family]
    for i, theta in enumerate(th):
        ks = np.linspace(ext["stiffness_min"][i], ext["stiffness_max"][i], 9)[1:-1]
        ts = np.linspace(ext["torque_min"][i], ext["torque_max"][i], 9)[1:-1]
        lo, hi = regs.torque_range(ks[:, None])
        blo, bhi = _brute_ranges(m, theta, ks, 0)
        np.testing.assert_allclose(lo[:, i], blo, atol=tol_t, rtol=0)
        np.testing.assert_allclose(hi[:, i], bhi, atol=tol_t, rtol=0)
        lo, hi = regs.stiffness_range(ts[:, None])
        blo, bhi = _brute_ranges(m, theta, ts, 1)
        np.testing.assert_allclose(lo[:, i], blo, atol=tol_k, rtol=0)
        np.testing.assert_allclose(hi[:, i], bhi, atol=tol_k, rtol=0)
    # the envelopes are the same ranges
    lo, _ = regs.torque_range(env.stiffness_levels[:, None])
    np.testing.assert_array_equal(env.torque_min, lo)


@pytest.fixture(scope="module")
def folding_model():
    """A corpus member whose map folds over itself toward the ends of its range (det E
    takes both signs there)."""
    member = recopt.plant.corpus_member("festo-dmsp20")
    tm = recopt.VirtualRig(member.plant, member.protocol, seed=0).measure().torque_map
    return recopt.fit(tm, pressure_model="spline")


def test_the_critical_set_is_contourpys_vertices(folding_model):
    """Marching squares, vectorised, finds contourpy's vertices of det E = 0; the grid's
    det E from the separable columns is the full grid's (to rounding)."""
    import contourpy

    from recopt.feasibility._curved_region import CRITICAL_GRID, _crossings, _det_grid

    m = folding_model
    lo, hi = m.theta_range
    th = np.array([lo, 0.9 * lo + 0.1 * hi, 0.5 * (lo + hi), hi])
    top = m.pressure_range[1]
    s = boundary_samples(m, th, 0.0, top)
    assert np.unique(s.critical_index).size >= 2
    assert region_areas(m, th, 0.0, top)[1][[0, -1]].all()  # folded at the ends
    g = np.linspace(0.0, top, CRITICAL_GRID)
    P1, P2 = np.meshgrid(g, g, indexing="ij")
    det = _det_grid(m, th, np.tile(g, (th.size, 1)))
    n, q1, q2 = _crossings(det, np.tile(g, (th.size, 1)))
    for i, theta in enumerate(th):
        E, _ = m.matrices(theta, P1, P2)
        full = E[..., 0, 0] * E[..., 1, 1] - E[..., 0, 1] * E[..., 1, 0]
        np.testing.assert_allclose(det[i], full, rtol=0, atol=1e-12 * np.abs(full).max())
        lines = contourpy.contour_generator(P2, P1, det[i]).lines(0.0)
        mine = np.stack([q1[n == i], q2[n == i]], -1)
        if not lines:
            assert mine.size == 0
            continue
        ref = np.concatenate([np.asarray(line)[:, ::-1] for line in lines])
        d = np.abs(mine[:, None, :] - ref[None, :, :]).max(-1)
        assert d.min(axis=1).max() < 1e-9 and d.min(axis=0).max() < 1e-9


def test_areas_and_extents_against_independent_paths(model, spline_model):
    """A linear model's area is |det E|·Δp² and its extents its vertices'; a spline
    model's area (∫|det E| dp, unfolded here) the signed area its edges enclose (Green)."""
    th = _angles(model)
    area, folded = region_areas(model, th, 0.4, 6.0)
    reg = feasible_regions(model, th)
    np.testing.assert_allclose(area, reg.area, rtol=1e-12)
    assert not folded.any()
    ext = boundary_samples(model, th, 0.4, 6.0).extents()
    np.testing.assert_allclose(ext["torque_max"], reg.vertices[..., 0].max(-1), rtol=1e-12)
    np.testing.assert_allclose(ext["stiffness_min"], reg.vertices[..., 1].min(-1),
                               rtol=1e-12)
    th = _angles(spline_model)
    area, folded = region_areas(spline_model, th, 0.4, 6.0)
    assert not folded.any()
    e = boundary_samples(spline_model, th, 0.4, 6.0).edges
    green = 0.5 * np.abs(np.sum(e[..., 0] * np.roll(e[..., 1], -1, axis=1)
                                - np.roll(e[..., 0], -1, axis=1) * e[..., 1], axis=1))
    np.testing.assert_allclose(area, green, rtol=1e-4)


def test_sensitivities_for_a_spline_model(spline_model):
    s = supply_sensitivity(spline_model, 0.1, [3.0, 4.0, 5.0, 6.0])
    assert np.all(np.diff(s["area"]) > 0) and np.all(np.diff(s["torque_max"]) > 0)
    f = floor_sensitivity(spline_model, 0.1, [0.4, 1.0, 2.0])
    assert np.all(np.diff(f["stiffness_min"]) > 0) and np.all(np.diff(f["area"]) < 0)
    # each supply's numbers are that box's region's
    one = feasible_region(spline_model, 0.1, 0.4, 5.0)
    assert s["area"][2] == pytest.approx(one.area, rel=1e-12)
    assert s["torque_min"][2] == pytest.approx(one.extents()["torque_min"], rel=1e-12)
    # and the extents are a dense grid's
    g = np.linspace(0.4, 5.0, 801)
    T = spline_model.torque(0.1, g[:, None], g[None, :])
    assert s["torque_min"][2] == pytest.approx(T.min(), abs=1e-9)
    assert s["torque_max"][2] == pytest.approx(T.max(), abs=1e-9)


def test_batched_margins_equal_the_per_angle_path(family_model):
    th = np.linspace(*family_model.theta_range, 7)
    tau = np.linspace(-40, 40, 9)
    k = np.linspace(5.0, 60.0, 9)
    batched = sweep(family_model, th, tau, k, chunk_size=20, progress=False)[0, 0]
    for i, theta in enumerate(th):
        np.testing.assert_allclose(batched[i], feasible_region(family_model, theta)
                                   .distance(tau, k), rtol=1e-12, atol=1e-12)
    assert 0 < (batched > 0).mean() < 1


def test_the_summary_is_the_sweep_reduced(model, spline_model):
    th = np.linspace(0.05, 0.45, 6)  # inside both models' ranges
    tau = np.linspace(-30, 30, 11)
    k = np.full(11, 20.0)
    models = [model.with_passive("paper"), spline_model]
    full = sweep(models, th, tau, k, supply=[5.0, 6.0], chunk_size=25)
    q = (0.1, 0.5, 0.9)
    summ = sweep_summary(models, th, tau, k, supply=[5.0, 6.0], quantiles=q, chunk_size=25)
    np.testing.assert_array_equal(summ.reachable_fraction, np.mean(full >= -1e-9, axis=-1))
    np.testing.assert_allclose(summ.margin_quantiles,
                               np.moveaxis(np.quantile(full, q, axis=-1), 0, -1), rtol=1e-14)
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = sweep_summary(models, th, tau, k, supply=[5.0, 6.0], quantiles=q,
                               chunk_size=25, client=client)
        remote_full = sweep([spline_model], th, tau, k, chunk_size=25, client=client)
    np.testing.assert_array_equal(remote.margin_quantiles, summ.margin_quantiles)
    np.testing.assert_array_equal(remote_full[0, 0], full[1, 1])


def test_a_sweep_that_cannot_fit_is_refused_before_any_work(model, monkeypatch):
    import recopt.feasibility._studies as studies

    def no_work(*args, **kwargs):
        raise AssertionError("work started")

    monkeypatch.setattr(studies, "_margins", no_work)
    big = np.zeros(400_000)
    with pytest.raises(ConfigurationError, match=r"sweep: the result for 1 model\(s\) × 1 "
                       r"supply pressure\(s\) × 400,000 angles × 400,000 demands needs 1.16 "
                       r"TiB \(1,280,000,000,000 bytes\), more than the 931 GiB available; "
                       r"sweep_summary gives"):
        sweep(model, big, big, 0.0, memory_limit=10 ** 12)
    with pytest.raises(ConfigurationError, match=r"sweep: the result .* needs 1.16 TiB"):
        sweep(model, big, big, 0.0)  # this machine's memory
    with pytest.raises(ConfigurationError, match=r"sweep_summary: one chunk \(1 angle\(s\) × "
                       r"400,000 demands\) needs about 1.53 GiB of working memory, more than "
                       r"the 95.4 MiB available; split the demands"):
        sweep_summary(model, big, big, 0.0, memory_limit=10 ** 8)
    with pytest.raises(ConfigurationError, match=r"sweep: need 0 <= p_min < every supply "
                       r"\(bar\), got p_min = 0.4, supply = \[6.0, 0.3\]"):
        sweep(model, [0.1], [0.0], [0.0], supply=[6.0, 0.3])
    with pytest.raises(ConfigurationError, match="sweep: chunk_size must be a positive "
                       "integer, got 0"):
        sweep(model, [0.1], [0.0], [0.0], chunk_size=0)
    with pytest.raises(ConfigurationError, match=r"sweep_summary: quantiles must lie in "
                       r"\[0, 1\], got \[1.5\]"):
        sweep_summary(model, [0.1], [0.0], [0.0], quantiles=[1.5])


def test_the_working_memory_bound_holds(model, spline_model):
    """WORK_BYTES_PER_MARGIN bounds what one chunk allocates at its peak, either family."""
    from recopt.feasibility._studies import WORK_BYTES_PER_MARGIN, _margins

    th = np.linspace(0.05, 0.45, 20)  # inside both models' ranges
    tq = np.linspace(-30, 30, 500)
    kk = np.full(500, 20.0)
    for m in (model, spline_model):
        _margins(m, th[:2], tq, kk, recopt.DEFAULT_WEIGHTS, 0.4, 6.0)  # warm caches
        tracemalloc.start()
        _margins(m, th, tq, kk, recopt.DEFAULT_WEIGHTS, 0.4, 6.0)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert peak < WORK_BYTES_PER_MARGIN * th.size * tq.size


def test_the_vertex_covariance_of_a_spline_model(spline_model, tmp_path):
    from recopt.feasibility._fit_uncertainty import chamber_fit_covariance, spline_value_jacobian

    # the linearisation is the fit's: it gives the model's coefficients from the captures
    for c in (1, 2):
        cov, coef = chamber_fit_covariance(spline_model, c)
        np.testing.assert_allclose(coef, spline_model.coefficients[c - 1].ravel(),
                                   atol=1e-9)
        assert np.all(np.linalg.eigvalsh(cov) > -1e-12)
    # the Jacobian is the model: τ and K are linear in the coefficients
    rng = np.random.default_rng(3)
    th, p1, p2 = rng.uniform(-0.5, 0.5, 50), rng.uniform(0, 6, 50), rng.uniform(0, 6, 50)
    J = spline_value_jacobian(spline_model, th, p1, p2)
    y = J @ spline_model.coefficients.reshape(-1)
    np.testing.assert_allclose(y[:, 0], spline_model.torque(th, p1, p2), atol=1e-9)
    np.testing.assert_allclose(y[:, 1], spline_model.stiffness(th, p1, p2), atol=1e-9)
    vc = vertex_covariance(spline_model, _angles(spline_model))
    assert vc.shape == (3, 4, 2, 2)
    np.testing.assert_allclose(vc, np.swapaxes(vc, -1, -2))
    assert np.all(np.diagonal(vc, axis1=-2, axis2=-1) > 0)
    loaded = recopt.model.load(spline_model.save(tmp_path / "m.json"))
    with pytest.raises(ConfigurationError, match="vertex_covariance needs a model fitted by "
                       "recopt.fit"):
        vertex_covariance(loaded, [0.1])


def test_the_benchmark_runs_on_a_small_grid(tmp_path):
    spec = importlib.util.spec_from_file_location(
        "bench_studies", Path(__file__).parents[1] / "benchmarks" / "bench_studies.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    assert script.main(["--quick", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "studies.md").read_text(encoding="utf-8")
    assert "| linear |" in text and "| spline |" in text
