"""The spline fit's default knots, chosen by leave-one-angle-out cross-validation: the
validation error against refits done the slow way, the report of a chosen and a given
choice, and the choice judged by the plants of the actuator corpus (the benchmark
``benchmarks/bench_knots.py`` runs the whole corpus over the whole grid of counts)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from corpus import fitted_corpus
from scipy.interpolate import BSpline

import recopt
from recopt.bench._knots import check_knots, refitted_validation_error, truth_errors, truth_grid
from recopt.model import fit_spline
from recopt.model._knot_choice import KNOT_GAIN, MAX_FITTED_BASIS
from recopt.model._spline_basis import SMOOTHING

DEGREE = 3


def _refit_error(tm: recopt.TorqueMap, model: recopt.SplineModel) -> float:
    """Leave-one-angle-out RMS torque error of the plain penalised least squares with the
    model's knots, the slow way: for each chamber and each interior angle, the captures
    there removed, the coefficients refitted by ``numpy.linalg.lstsq`` on the stacked data
    and smoothness rows, the removed captures predicted."""
    avg = tm.averaged()
    tt, tp = model.knots_theta, model.knots_pressure
    nb_t, nb_p = tt.size - DEGREE - 1, tp.size - DEGREE - 1
    lo, hi = tt[0], tt[-1]
    sq, n = 0.0, 0
    for c in (1, 2):
        rows = avg.rows(c)
        th, p, y = avg.theta[rows], avg.pressure[rows], avg.torque[rows]
        bt = BSpline(tt, np.eye(nb_t), DEGREE)(th)
        bp = BSpline(tp, np.eye(nb_p), DEGREE)(p)
        A = np.einsum("ij,ik->ijk", bt, bp).reshape(th.size, -1)
        d_t = np.diff(np.eye(nb_t), 2, axis=0)
        d_p = np.diff(np.eye(nb_p), 2, axis=0)
        pen = math.sqrt(SMOOTHING * th.size) * np.vstack(
            [np.kron(d_t, np.eye(nb_p)), np.kron(np.eye(nb_t), d_p)])
        for a in np.unique(th):
            if not lo < a < hi:
                continue
            out = th == a
            stacked = np.vstack([A[~out], pen])
            rhs = np.r_[y[~out], np.zeros(pen.shape[0])]
            coef = np.linalg.lstsq(stacked, rhs, rcond=None)[0]
            e = y[out] - A[out] @ coef
            sq, n = sq + float(e @ e), n + int(out.sum())
    return math.sqrt(sq / n)


def _knots_of(tm: recopt.TorqueMap, counts: tuple[int, int]) -> recopt.SplineModel:
    """The plain penalised fit (not monotone, not robust) with these counts: its knots
    are the default fit's for the same counts, and its own validation error is the plain
    fit's."""
    return recopt.fit(tm, pressure_model="spline", knots=counts, monotone=False,
                      robust=False)


@pytest.mark.parametrize("knots", [(3, 4), (0, 9)])
def test_the_plain_fits_validation_error_is_what_refitting_without_each_staircase_gives(
        pam_measurement, knots):
    tm = pam_measurement.torque_map
    model = _knots_of(tm, knots)
    choice = model.fit_report.knot_choice
    assert choice.source == "given counts" and choice.interior_knots == knots
    assert choice.candidates == ()
    assert choice.validation_rmse == pytest.approx(_refit_error(tm, model), rel=1e-9)


def test_the_candidates_scores_are_the_plain_fits_validation_errors(spline_model,
                                                                    pam_measurement):
    """What the cross-validation compares (its candidates' scores, the Gram of a complete
    grid formed as a Kronecker product) is the plain penalised fit's error, refitted."""
    tm = pam_measurement.torque_map
    scores = {c.interior_knots: c.validation_rmse
              for c in spline_model.fit_report.knot_choice.candidates}
    for counts in [(8, 4), (0, 9)]:
        assert scores[counts] == pytest.approx(_refit_error(tm, _knots_of(tm, counts)),
                                               rel=1e-9)


def test_an_incomplete_map_is_validated_without_the_grids_shortcut(pam_measurement):
    """Captures missing from one chamber (not every angle × pressure): the Gram is formed
    from the captures, and the scores still agree with the refits."""
    tm = pam_measurement.torque_map
    keep = ~((tm.chamber == 2) & (tm.pressure == 2.0) & (tm.theta > 0.1))
    sub = recopt.TorqueMap(tm.chamber[keep], tm.theta[keep], tm.pressure[keep],
                           tm.torque[keep], None if tm.sweep is None else tm.sweep[keep])
    model = recopt.fit(sub, pressure_model="spline", robust=False)
    choice = model.fit_report.knot_choice
    scores = {c.interior_knots: c.validation_rmse for c in choice.candidates}
    assert scores[choice.interior_knots] == pytest.approx(
        _refit_error(sub, _knots_of(sub, choice.interior_knots)), rel=1e-9)


def test_the_monotone_models_validation_error_is_close_to_refitting_it(pam_measurement):
    """The model's own error holds the steps along p its monotone fit keeps at 0; refitting
    without each staircase may hold others. Measured 0.4 % apart on this map (3.2 % or less
    on the corpus, benchmarks/results/knots.md)."""
    tm = pam_measurement.torque_map
    model = recopt.fit(tm, pressure_model="spline", knots=(3, 6), robust=False)
    refit = refitted_validation_error(tm, model, robust=False)
    assert model.fit_report.knot_choice.validation_rmse == pytest.approx(refit, rel=0.03)


def test_the_default_reports_its_choice_and_the_candidates_it_tried(spline_model,
                                                                   pam_measurement):
    choice = spline_model.fit_report.knot_choice
    assert choice.source == "cross-validated"
    assert choice.interior_knots == spline_model.fit_report.interior_knots
    tried = {c.interior_knots: c.validation_rmse for c in choice.candidates}
    # no count tried beats the choice by more than the gain a knot must bring
    assert tried[choice.interior_knots] <= min(tried.values()) * (1 + KNOT_GAIN)
    # within the bounds: at most as many basis functions per direction as distinct values
    avg = pam_measurement.torque_map.averaged()
    n_th, n_p = (min(avg.distinct(c)[i].size for c in (1, 2)) for i in (0, 1))
    for k_t, k_p in tried:
        assert k_t + DEGREE + 1 <= min(n_th, MAX_FITTED_BASIS)
        assert k_p + DEGREE + 1 <= min(n_p, MAX_FITTED_BASIS)
    # the same counts given: the same model, reported as given, with the same own error
    given = recopt.fit(pam_measurement.torque_map, pressure_model="spline",
                       knots=choice.interior_knots)
    assert np.array_equal(given.coefficients, spline_model.coefficients)
    assert given.fit_report.knot_choice.source == "given counts"
    assert given.fit_report.knot_choice.validation_rmse == choice.validation_rmse


def test_given_knot_vectors_are_reported_as_given(pam_measurement):
    tm = pam_measurement.torque_map
    lo, hi = tm.theta_range
    model = fit_spline(tm, knot_vectors=(np.linspace(lo, hi, 5)[1:-1], [0.5, 1.0, 3.0]))
    choice = model.fit_report.knot_choice
    assert choice.source == "given vectors" and choice.interior_knots == (3, 3)
    assert choice.candidates == () and choice.validation_rmse > 0
    assert choice.folds == 2 * (np.unique(tm.theta).size - 2)


# -- judged by the plants -----------------------------------------------------------------
#: Members whose check runs here (the benchmark runs all seven over all counts): two
#: muscle pairs where the choice has no interior angle knot and one where it has several.
CHECKED = ("recopt-pam", "unequal-pair", "festo-dmsp20")


@pytest.mark.parametrize("name", CHECKED)
def test_the_default_is_within_10_percent_of_the_best_fixed_count(name):
    """Against the plant's torque on a dense grid, the cross-validated default is within
    10 % of the best of the fixed counts along both lines through it and the former
    default; and better than the former default (torque)."""
    fitted = next(f for f in fitted_corpus() if f.member.name == name)
    chosen = fitted.model.fit_report.knot_choice.interior_knots
    avg = fitted.torque_map.averaged()
    n_th, n_p = (min(avg.distinct(c)[i].size for c in (1, 2)) for i in (0, 1))
    top = (min(n_th, MAX_FITTED_BASIS) - 4, min(n_p, MAX_FITTED_BASIS) - 4)
    former = (min(8, n_th // 3), min(6, n_p // 2))
    counts = {former} | {(chosen[0], j) for j in range(top[1] + 1)} | {
        (j, chosen[1]) for j in range(0, top[0] + 1, 2)}
    check = check_knots(fitted.member, fitted.torque_map, counts)
    assert check.chosen == chosen
    assert check.ratio(0) <= 1.10
    assert check.default_errors[0] < check.fixed[former][0]


def test_every_corpus_default_beats_the_former_default_on_torque():
    for fitted in fitted_corpus():
        avg = fitted.torque_map.averaged()
        n_th, n_p = (min(avg.distinct(c)[i].size for c in (1, 2)) for i in (0, 1))
        former = recopt.fit(fitted.torque_map, pressure_model="spline",
                            knots=(min(8, n_th // 3), min(6, n_p // 2)))
        grid = truth_grid(fitted.member)
        assert truth_errors(fitted.model, grid)[0] < truth_errors(former, grid)[0], \
            fitted.member.name
