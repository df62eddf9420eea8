"""Hysteresis for spline models: the band fit, the branch model against the plant and
against its own derivatives, the file, and the allocation on a branch (Python, IPOPT, C)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import recopt
from recopt import Allocator, ModelError, fit
from recopt.errors import ModelFileError
from recopt.model import SplineModel, load


@pytest.fixture(scope="module")
def band_model(pam_measurement) -> SplineModel:
    """The muscle pair's spline model with its hysteresis band (both sweeps measured)."""
    return fit(pam_measurement.torque_map, pressure_model="spline", hysteresis=True)


def _box_points(model: SplineModel, n: int, seed: int, p_lo: float = 0.4):
    rng = np.random.default_rng(seed)
    return (rng.uniform(*model.theta_range, n), rng.uniform(p_lo, 6.0, n),
            rng.uniform(p_lo, 6.0, n))


def test_the_band_fit_leaves_the_centre_model_unchanged_and_matches_the_plants_band(
        band_model, spline_model, pam):
    """The centre model is the fit without the band, bit for bit. The band against the
    plant's own half gap (its torque sliding down minus sliding up, halved) over the box:
    the friction L = F_c + F_p(p₁ + p₂) of the muscle pair, counted once."""
    np.testing.assert_array_equal(band_model.coefficients, spline_model.coefficients)
    report = band_model.fit_report
    assert report.band is not None and [b.chamber for b in report.band] == [1, 2]
    for b in report.band:  # measured 0.0013 of 0.48 N·m
        assert b.rmse < 0.01 * b.mean_half_gap
    th, p1, p2 = _box_points(band_model, 4000, 1)
    truth = 0.5 * (pam.joint_torque(th, p1, p2, theta_dot=-1.0)
                   - pam.joint_torque(th, p1, p2, theta_dot=1.0))
    err = band_model.band_torque(th, p1, p2) - truth
    assert np.sqrt(np.mean(err**2)) < 0.01 * np.mean(truth)  # measured 0.45 %
    summary = band_model.fit_report.summary()["chamber1"]
    assert summary["band_mean_half_gap_nm"] == pytest.approx(report.band[0].mean_half_gap)


def test_branch_zero_is_the_centre_model_bit_for_bit(band_model, spline_model):
    th, p1, p2 = _box_points(band_model, 300, 2)
    for name in ("torque", "stiffness"):
        np.testing.assert_array_equal(getattr(band_model, name)(th, p1, p2, branch=0.0),
                                      getattr(spline_model, name)(th, p1, p2))
    for a, b in zip(band_model.matrices(th, p1, p2, branch=0.0),
                    spline_model.matrices(th, p1, p2)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(spline_model.torque(th, p1, p2, branch=1.0),
                                  spline_model.torque(th, p1, p2))  # no band: the centre
    assert band_model.without_band() == spline_model
    # allocation at z = 0: the model without its band, pressure for pressure
    rng = np.random.default_rng(3)
    tq, kk = rng.uniform(-12, 12, 300), rng.uniform(5, 50, 300)
    a = Allocator(band_model).allocate_batch(th, tq, kk, branch=np.zeros(300))
    b = Allocator(spline_model).allocate_batch(th, tq, kk)
    np.testing.assert_array_equal(a.p1, b.p1)
    np.testing.assert_array_equal(a.p2, b.p2)


def test_the_branch_model_against_the_plant_in_steady_sliding(band_model, spline_model, pam):
    """The branch model's torque error against the plant sliding up (z = +1) and down
    (z = −1) is the centre model's own static error, nothing more (to 0.01 N·m RMS); on
    the muscles' engaged range (both ≥ 1 bar) it is below 0.25 × the band. Over the whole
    box it is 0.22 × (0.15 N·m): the static map's error at the slack knee (0.5–1.1 bar),
    which the rig's 0.5-bar steps do not resolve — the centre model has it too."""
    for p_lo, bound in ((0.4, None), (1.0, 0.25)):
        th, p1, p2 = _box_points(band_model, 20000, 4, p_lo)
        static = np.sqrt(np.mean((spline_model.torque(th, p1, p2)
                                  - pam.joint_torque(th, p1, p2)) ** 2))
        band = float(np.mean(band_model.band_torque(th, p1, p2)))
        for z, rate in ((1.0, 1.0), (-1.0, -1.0)):
            truth = pam.joint_torque(th, p1, p2, theta_dot=rate)
            branch = np.sqrt(np.mean((band_model.torque(th, p1, p2, branch=z) - truth) ** 2))
            centre = np.sqrt(np.mean((spline_model.torque(th, p1, p2) - truth) ** 2))
            assert branch <= static + 0.01
            assert branch < 0.5 * centre  # measured 0.21 ×
            if bound is not None:
                assert branch <= bound * band  # measured 0.11 ×


def test_a_branchs_stiffness_and_linearisation_are_its_derivatives(band_model):
    """K_z = −∂τ_z/∂θ and E_z = ∂[τ_z, K_z]/∂p by central differences (h = 1e-5 rad and
    bar: truncation ~h²·|f'''| ≈ 1e-8, rounding ~1e-16·|τ|/h ≈ 1e-10; tolerance 1e-6
    N·m/rad); and r_z = [τ_z, K_z] − E_z p."""
    th, p1, p2 = _box_points(band_model, 200, 5)
    th = np.clip(th, band_model.theta_range[0] + 1e-4, band_model.theta_range[1] - 1e-4)
    z = np.random.default_rng(6).uniform(-1, 1, th.size)
    h = 1e-5
    k_fd = -(band_model.torque(th + h, p1, p2, branch=z)
             - band_model.torque(th - h, p1, p2, branch=z)) / (2 * h)
    np.testing.assert_allclose(band_model.stiffness(th, p1, p2, branch=z), k_fd, atol=1e-6)
    E, r = band_model.matrices(th, p1, p2, branch=z)
    for j, (d1, d2) in enumerate(((h, 0.0), (0.0, h))):
        for i, f in enumerate((band_model.torque, band_model.stiffness)):
            fd = (f(th, p1 + d1, p2 + d2, branch=z) - f(th, p1 - d1, p2 - d2, branch=z)) / (2 * h)
            np.testing.assert_allclose(E[:, i, j], fd, atol=2e-5)
    y = np.stack([band_model.torque(th, p1, p2, branch=z),
                  band_model.stiffness(th, p1, p2, branch=z)], -1)
    np.testing.assert_allclose(r, y - np.einsum("nij,nj->ni", E, np.stack([p1, p2], -1)),
                               atol=1e-10)
    # the band is half the gap between the branches
    np.testing.assert_allclose(band_model.torque(th, p1, p2, branch=-1.0)
                               - band_model.torque(th, p1, p2, branch=1.0),
                               2 * band_model.band_torque(th, p1, p2), atol=1e-12)


def test_the_casadi_band_is_the_numpy_band(band_model):
    f = band_model.functions["band"]
    th, p1, p2 = _box_points(band_model, 20, 7)
    for i in range(th.size):
        band, slope = (float(v) for v in f(th[i], p1[i], p2[i]))
        assert band == pytest.approx(float(band_model.band_torque(th[i], p1[i], p2[i])),
                                     abs=1e-12)
        fd = (float(band_model.band_torque(th[i] + 1e-6, p1[i], p2[i]))
              - float(band_model.band_torque(th[i] - 1e-6, p1[i], p2[i]))) / 2e-6
        assert slope == pytest.approx(fd, abs=1e-6)


def test_allocation_on_a_branch_meets_the_branch_model_and_is_the_global_optimum(band_model):
    """On random branches: the delivered torque and stiffness are the branch model's at the
    returned pressures; FEASIBLE where the branch model meets the demand; the
    objective no worse than the dense grid's (1e-9 relative + 1e-12 absolute) nor than
    IPOPT's on the same branch."""
    from recopt.allocation.reference import dense_grid_optimum

    alloc = Allocator(band_model)
    rng = np.random.default_rng(8)
    n = 400
    th = rng.uniform(*band_model.theta_range, n)
    tq, kk = rng.uniform(-12, 12, n), rng.uniform(0, 50, n)
    z = rng.uniform(-1.3, 1.3, n)
    res = alloc.allocate_batch(th, tq, kk, branch=z)
    zc = np.clip(z, -1, 1)
    np.testing.assert_allclose(res.torque, band_model.torque(th, res.p1, res.p2, branch=zc),
                               atol=1e-11)
    np.testing.assert_allclose(res.stiffness,
                               band_model.stiffness(th, res.p1, res.p2, branch=zc), atol=1e-10)
    feasible = np.asarray(res.status) == int(recopt.Status.FEASIBLE)
    assert 0.2 < feasible.mean() < 0.9
    # FEASIBLE where the branch model meets the demand (the certificate's "met", 1e-9 of
    # the demand's scales, below 1e-6 here); a compromise misses by more than 1e-9
    miss = np.maximum(np.abs(res.torque - tq), np.abs(res.stiffness - kk))
    assert np.all(miss[feasible] <= 1e-6) and np.all(miss[~feasible] > 1e-9)
    w = alloc.settings.weights
    for branch in (1.0, -1.0):
        pick = np.flatnonzero(zc == branch)[:15]
        _, _, ref = dense_grid_optimum(alloc, th[pick], tq[pick], kk[pick], n=101,
                                       branch=branch)
        got = w[0] * (res.torque[pick] - tq[pick]) ** 2 + w[1] * (res.stiffness[pick]
                                                                    - kk[pick]) ** 2
        assert np.all(got <= ref * (1 + 1e-9) + 1e-12)
    ipopt = Allocator(band_model, method="ipopt")
    for i in np.flatnonzero(np.abs(zc) == 1.0)[:8]:
        r = ipopt.allocate(th[i], tq[i], kk[i], branch=z[i])
        f_ipopt = w[0] * (r.torque - tq[i]) ** 2 + w[1] * (r.stiffness - kk[i]) ** 2
        f_ours = w[0] * (res.torque[i] - tq[i]) ** 2 + w[1] * (res.stiffness[i] - kk[i]) ** 2
        assert f_ours <= f_ipopt * (1 + 1e-9) + 1e-12


def test_the_c_export_is_the_python_bit_for_bit_on_branches(band_model, tmp_path):
    """The compiled C (the nonlinear template with the band's tables) against the Python
    kernels on random branches, bad ones included (beyond ±1: clipped; NaN: invalid)."""
    rng = np.random.default_rng(9)
    n = 1500
    th = rng.uniform(*band_model.theta_range, n)
    tq, kk = rng.uniform(-15, 15, n), rng.uniform(0, 60, n)
    z = rng.uniform(-1.5, 1.5, n)
    z[::7], z[1::11], z[2::13] = 0.0, 1.0, np.nan
    py = Allocator(band_model).allocate_batch(th, tq, kk, branch=z)
    c = Allocator(band_model, method="compiled").allocate_batch(th, tq, kk, branch=z)
    for name in ("p1", "p2", "torque", "stiffness", "status", "bound1", "bound2"):
        np.testing.assert_array_equal(np.asarray(getattr(c, name)),
                                      np.asarray(getattr(py, name)), err_msg=name)
    from recopt.codegen import export_c

    export_c(Allocator(band_model), directory=tmp_path, prefix="rb")
    text = (tmp_path / "rb.c").read_text()
    assert "rb_band_cells" in text and "#define RB_BAND 1" in text


def test_a_band_model_file_round_trips_and_bad_bands_are_refused(band_model, spline_model,
                                                                 tmp_path):
    path = band_model.save(tmp_path / "band.json")
    doc = json.loads(path.read_text())
    assert doc["version"] == 2 and "band" in doc["chambers"]["1"]
    again = load(path)
    assert again == band_model and again.has_band
    np.testing.assert_array_equal(again.band, band_model.band)
    plain = json.loads(spline_model.save(tmp_path / "plain.json").read_text())
    assert plain["version"] == 1 and "band" not in plain["chambers"]["1"]

    def refused(edit, match):
        d = json.loads(path.read_text())
        edit(d)
        bad = tmp_path / "bad.json"
        bad.write_text(json.dumps(d))
        with pytest.raises(ModelFileError, match=match):
            load(bad)

    def big(d):
        d["chambers"]["2"]["band"][3][4] = 3e11

    refused(big, r"bad.json: on the hysteresis branch z = \+1 \(coefficients ± band\): "
                 r"field 'chambers.2.coefficients ∓ chambers.2.band'")

    def short(d):
        d["chambers"]["1"]["band"].pop()

    nb_t, nb_p = band_model.coefficients.shape[1:]
    refused(short, rf"bad.json: field 'chambers.1.band' must have the shape of "
                   rf"'chambers.1.coefficients' \({nb_t} rows of \[{nb_p}\] numbers\), got "
                   rf"{nb_t - 1} rows of \[{nb_p}\]")

    def ragged(d):
        d["chambers"]["2"]["band"][1].pop()

    refused(ragged, rf"bad.json: field 'chambers.2.band' must have the shape of "
                    rf"'chambers.2.coefficients' \({nb_t} rows of \[{nb_p}\] numbers\), got "
                    rf"{nb_t} rows of \[{nb_p - 1}, {nb_p}\]")

    def version1(d):
        d["version"] = 1

    refused(version1, r"bad.json: field 'units' has unknown field\(s\) \['band'\]")

    def missing(d):
        del d["chambers"]["2"]["band"]

    refused(missing, r"bad.json: .*chambers.2.band")

    def paper(d):
        d["passive"] = "paper"

    refused(paper, "a hysteresis band needs passive='once'")


def test_band_constructor_errors_name_the_argument(spline_model):
    m = spline_model
    args = (m.knots_theta, m.knots_pressure, *m.coefficients)
    with pytest.raises(ModelError, match="band must hold two coefficient tables"):
        SplineModel(*args, band=[m.coefficients[0]])
    with pytest.raises(ModelError, match=r"band\[1\] must be finite"):
        SplineModel(*args, band=[m.coefficients[0] * 0, m.coefficients[1] * np.nan])
    with pytest.raises(ModelError, match=r"band\[0\] has shape \(3, 3\)"):
        SplineModel(*args, band=[np.zeros((3, 3)), np.zeros((3, 3))])
    with pytest.raises(ModelError, match="a hysteresis band needs passive='once'"):
        SplineModel(*args, passive="paper", band=np.zeros_like(m.coefficients))
    with pytest.raises(ModelError, match=r"branch must lie in \[-1, 1\].*got 1.5"):
        m.torque(0.0, 1.0, 1.0, branch=1.5)
    with pytest.raises(ModelError, match=r"theta, p1, p2 and branch must broadcast to one "
                                         r"shape, got \(4,\), \(\), \(\) and \(3,\)"):
        m.torque(np.zeros(4), 1.0, 1.0, branch=np.zeros(3))


def test_a_branch_shapes_the_result_with_a_band_or_without(band_model, spline_model):
    """The result broadcasts the inputs with the branch, whether the model has a band or
    not (the same values: without a band every branch is the centre)."""
    for m in (band_model, spline_model):
        out = m.torque(0.1, 1.0, 1.0, branch=[0.1, -0.2, 0.3])
        assert np.shape(out) == (3,)
        assert np.shape(m.stiffness(0.1, 1.0, 1.0, branch=np.zeros(3))) == (3,)
        assert np.shape(m.matrices(0.1, 1.0, 1.0, branch=np.zeros(2))[0]) == (2, 2, 2)
    np.testing.assert_array_equal(band_model.torque(0.1, 1.0, 1.0, branch=np.zeros(3)),
                                  spline_model.torque(0.1, 1.0, 1.0, branch=np.zeros(3)))


def test_band_torque_warns_once_outside_the_range(band_model):
    import warnings

    m = band_model.without_band().with_passive("once")
    m = SplineModel(m.knots_theta, m.knots_pressure, *m.coefficients, band=band_model.band,
                    extrapolation="warn")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m.band_torque(m.theta_range[1] + 0.1, 1.0, 1.0)
    assert len(caught) == 1 and "outside the model's valid range" in str(caught[0].message)


def test_the_observer_fits_to_a_spline_models_band(band_model, pam):
    """HysteresisObserver, unchanged, on the spline family: the band it holds fixed is the
    model's, the presliding width it fits is of the order of the plant's elements."""
    from recopt import HysteresisObserver
    from recopt.plant import RigProtocol, VirtualRig

    rig = VirtualRig(pam, RigProtocol(theta_start=pam.theta_range[0],
                                      theta_stop=pam.theta_range[1]), seed=0)
    rev = rig.measure_reversal(-0.03, 2.0, 2.0)
    obs = HysteresisObserver.fit(band_model, rev, deadband=0.0)
    info = obs.fit_info
    assert info["band_nm"] == pytest.approx(
        float(np.mean(band_model.band_torque(rev.theta, 2.0, 2.0))), rel=1e-9)
    assert np.radians(0.3) < info["width_rad"] < np.radians(3.0)
    assert info["rmse_nm"] < 0.1 * info["band_nm"]


def test_pam_reversals_compensation_cuts_the_torque_error_without_chatter():
    """The closed loop on the muscle pair (first 40 % of ``pam-reversals``: the first long
    move, its rest and the first reversal): with the band and the observer the torque error
    falls below half the uncompensated one, the rest ripple within 1.5 ×. (Full run,
    docs/hysteresis.md: 0.40 × on the true torque, 0.43 × measured.)"""
    from recopt.sim import run_experiment

    m = run_experiment("pam-reversals", None, None, time_scale=0.4).metrics
    plain, comp = m["nonlinear/spline"], m["nonlinear/spline+hysteresis"]
    assert comp["max_true_torque_error_nm"] < 0.5 * plain["max_true_torque_error_nm"]
    assert comp["rms_true_torque_error_nm"] < 0.4 * plain["rms_true_torque_error_nm"]
    assert comp["rest_pressure_ripple_bar"] <= 1.5 * plain["rest_pressure_ripple_bar"]
    assert comp["saturated_fraction"] == plain["saturated_fraction"] == 0.0
