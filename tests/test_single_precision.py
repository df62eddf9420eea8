"""The single-precision C export: float throughout, clean under -Wdouble-promotion and
-Wconversion, and within its stated agreement with the double build (which is Python's
hot path bit for bit, see test_codegen.py).

Stated agreement (recopt.codegen._precision): on every demand that is not borderline,
the same status, and |Δp| ≤ 8·κ·ε_f·(box + ‖x‖∞) with κ the conditioning of the 2×2
problem; every status difference is on a borderline demand, whose status float rounding
decides; the objective within a relative gap of 1e-4 (measured worst 1.1e-5 on 1.2M
demands).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from recopt import Allocator, ConfigurationError, Status
from recopt.bench import demand_set, turning_point_model
from recopt.codegen import compare_precisions, compile_library, find_c_compiler, generate_c
from recopt.codegen._export import _COMMENT

needs_cc = pytest.mark.skipif(find_c_compiler() is None, reason="no C compiler on PATH")
#: The objective of the float build is within this relative gap of the double one's (the
#: gap is relative to f + the objective of a 1 N·m and 1 N·m/rad error; measured ≤ 1.1e-5).
OBJECTIVE_GAP = 1e-4


def _generic_demands(model, n, seed):
    """Demands drawn without placing any exactly on a bound: pressures uniform inside the
    box (half of the demands then pushed far out of reach)."""
    rng = np.random.default_rng(seed)
    lo, hi = model.theta_range
    th = rng.uniform(lo, hi, n)
    p = rng.uniform(0.4, 6.0, (n, 2))
    E, r = model.matrices(th)
    y = np.einsum("nij,nj->ni", E, p) + r
    far = rng.random(n) < 0.5
    angle = rng.uniform(0, 2 * np.pi, n)
    y[far] += np.stack([25 * np.cos(angle), 40 * np.sin(angle)], -1)[far]
    return th, y[:, 0], y[:, 1]


def test_the_single_source_is_float_throughout(model):
    header, source = generate_c(model, Allocator(model).settings, precision="single")
    for text in (header, source):
        code = "".join(_COMMENT.split(text)[::2])  # without the comments
        assert not re.search(r"\bdouble\b|\bhypot\b|\bfabs\(|\bsqrt\(|\bHUGE_VAL\b", code)
        # every floating literal carries the f suffix
        bare = re.findall(r"(?<![\w.])\d+\.\d*(?:[eE][-+]?\d+)?(?![\w.])|"
                          r"(?<![\w.])\d+[eE][-+]?\d+(?![\w.])", code)
        assert not bare, bare[:5]
    assert "sqrtf(" in source and "fabsf(" in source and "HUGE_VALF" in source
    assert "typedef struct { float p1, p2, torque, stiffness; int status; }" in header
    assert "Precision: single" in header
    # the double build is what it was: no float anywhere
    _, double = generate_c(model, Allocator(model).settings)
    assert not re.search(r"\bfloat\b|sqrtf|fabsf", "".join(_COMMENT.split(double)[::2]))


def test_precision_is_checked(model):
    with pytest.raises(ConfigurationError, match="precision must be 'double' or 'single', "
                       "got 'half'"):
        generate_c(model, Allocator(model).settings, precision="half")
    # a setting beyond float's range is refused, not written as inf
    huge = Allocator(model, weights=(1e40, 1e39)).settings
    generate_c(model, huge)  # fine in double
    with pytest.raises(ConfigurationError, match=r"1e\+40 does not fit in a C float "
                       r"\(largest 3.402823e\+38\): export this model or these settings in "
                       "double precision"):
        generate_c(model, huge, precision="single")


@needs_cc
@pytest.mark.parametrize("which", ["sREC", "turning point"])
@pytest.mark.parametrize("priority", [None, "torque", "stiffness"])
def test_single_agrees_with_double_within_the_stated_tolerance(model, tmp_path, which,
                                                               priority):
    """40,000 demands a case: the benchmark set (a tenth exactly on the box boundary) and
    generic ones. Compiling at all checks -Wdouble-promotion -Wconversion -Wfloat-equal."""
    mdl = model if which == "sREC" else turning_point_model(model)
    settings = Allocator(mdl, priority=priority).settings
    for demands, generic in ((demand_set(mdl, 20_000, seed=11)[:3], False),
                             (_generic_demands(mdl, 20_000, 12), True)):
        c = compare_precisions(mdl, settings, *demands, cache_dir=tmp_path)
        s = c.summary()
        assert s["status_differs_not_borderline"] == 0, s
        assert s["pressure_error_over_bound_max"] <= 1.0, s
        assert s["objective_gap_max"] <= OBJECTIVE_GAP, s
        if generic:  # few borderline demands where none is placed on a bound on purpose
            assert s["status_differs"] <= 0.001 * s["demands"], s
        else:  # the benchmark set's edge demands are borderline, and some do flip
            assert s["borderline"] >= 0.09 * s["demands"], s
        ok = ~c.borderline & np.isfinite(c.pressure_error)
        assert np.all(c.pressure_error[ok] <= c.bound[ok])
        if which == "sREC":  # well conditioned: of the order of 1e-5 of the box outright
            assert s["pressure_error_max"] <= 2e-5, s  # measured ≤ 1.6e-5 on 600,000


@needs_cc
def test_the_comparison_sees_a_real_difference(model, tmp_path):
    """Not a test that cannot fail: results from another allocator (other bounds) are
    status and pressure differences that are not borderline."""
    th, tq, kk, _ = demand_set(model, 2000, seed=13)
    other = compile_library(model, Allocator(model, p_max=5.0).settings, cache_dir=tmp_path,
                            precision="single").allocate_batch(th, tq, kk)
    s = compare_precisions(model, Allocator(model).settings, th, tq, kk, cache_dir=tmp_path,
                           single=other).summary()
    assert s["status_differs_not_borderline"] > 100
    assert s["pressure_error_over_bound_max"] > 1e3


@needs_cc
def test_bad_input_in_single_precision(model, tmp_path):
    """NaN, inf and values beyond ABSURD (finite in float) give both chambers at p_min,
    INVALID; hold keeps the previous (float) pressures."""
    lib = compile_library(Allocator(model), cache_dir=tmp_path, precision="single")
    for args in ((math.nan, 0.0, 10.0), (0.3, math.inf, 10.0), (0.3, 0.0, -math.inf),
                 (0.3, 1e12, 10.0), (1e30, 0.0, 10.0)):
        p1, p2, _, _, st = lib.allocate(*args)
        assert (p1, p2, st) == (pytest.approx(0.4, rel=1e-7), pytest.approx(0.4, rel=1e-7),
                                int(Status.INVALID))
        assert lib.return_value(*args) == (int(Status.INVALID), int(Status.INVALID))
    assert lib._allocate(0.3, 1.0, 10.0, None) == int(Status.INVALID)  # out == NULL
    hold = compile_library(model, Allocator(model, on_invalid="hold").settings,
                           cache_dir=tmp_path, precision="single")
    p1, p2, _, _, st = hold.allocate_prev(0.3, math.nan, 10.0, True, 2.5, 3.25)
    assert (p1, p2, st) == (2.5, 3.25, int(Status.INVALID))


@needs_cc
@pytest.mark.parametrize("priority", [None, "stiffness"])
def test_a_rate_limited_float_loop_like_double(model, tmp_path, priority):
    """A 1 kHz loop through the compiled float allocator without p_prev: every step within
    the limit (float rounding of prev ± rate: 1e-6 bar), and call by call the same
    statuses as the double allocator except borderline ones, pressures within 1e-5 bar."""
    kw = {"rate_limit": 50.0, "dt": 1e-3, "on_invalid": "hold", "priority": priority}
    single = Allocator(model, method="compiled", options={"cache_dir": str(tmp_path),
                                                          "precision": "single"}, **kw)
    double = Allocator(model, **kw)
    t = np.arange(3000) * 1e-3
    lo, hi = model.theta_range
    th = lo + (hi - lo) * (0.5 + 0.45 * np.sin(2 * np.pi * 0.5 * t))
    tq = 12.0 * np.sign(np.sin(2 * np.pi * 2.0 * t))  # steps the limit must slow down
    kk = np.full_like(t, 30.0)
    tq[1500] = np.nan  # one bad sample: hold
    prev, differ = None, 0
    for i in range(t.size):
        a, b = single.allocate(th[i], tq[i], kk[i]), double.allocate(th[i], tq[i], kk[i])
        if prev is not None:
            assert abs(a.p1 - prev[0]) <= 0.05 + 1e-6 and abs(a.p2 - prev[1]) <= 0.05 + 1e-6
        prev = (a.p1, a.p2)
        differ += a.status is not b.status
        assert abs(a.p1 - b.p1) <= 1e-5 and abs(a.p2 - b.p2) <= 1e-5, (i, a, b)
    assert differ <= 3  # measured 0
    assert single.allocate(0.3, math.nan, 1.0).status is Status.INVALID
    single.reset((1.0, 1.0))
    assert abs(single.allocate(0.3, 5.0, 30.0).p1 - 1.0) <= 0.05 + 1e-6


@needs_cc
@pytest.mark.parametrize("weights", [(1e-100, 1.0), (1.0, 0.0)])
def test_singular_cases_agree_in_single(model, tmp_path, weights):
    """A zero weight leaves a line of optima: SINGULAR with the least-norm point, in float
    as in double (statuses equal but on borderline demands; pressures within the bound)."""
    mdl = turning_point_model(model)
    settings = Allocator(mdl, weights=weights).settings
    th, tq, kk = _generic_demands(mdl, 20_000, 14)
    c = compare_precisions(mdl, settings, th, tq, kk, cache_dir=tmp_path)
    s = c.summary()
    assert np.sum(c.double["status"] == Status.SINGULAR) > 5000
    assert s["status_differs_not_borderline"] == 0, s
    assert s["status_differs"] <= 0.001 * s["demands"], s
    assert s["pressure_error_over_bound_max"] <= 1.0, s


@needs_cc
def test_a_spline_model_in_single_precision(spline_model, tmp_path):
    """The float export of a spline model (bounded local search, no certificate) against
    the double's certified search on 5,000 benchmark demands, weighted: no status differs
    through rounding off the borderline demands; every difference is a search miss (a
    worse local end, or the trial budget spent: ITERATION_LIMIT), measured 1.1 % of 10⁵;
    torque and stiffness within their stated bound where the search agrees."""
    settings = Allocator(spline_model).settings
    th, tq, kk, _ = demand_set(spline_model, 5000, seed=5)
    c = compare_precisions(spline_model, settings, th, tq, kk, cache_dir=tmp_path)
    s = c.summary()
    assert s["status_differs_rounding"] == 0, s
    assert s["status_differs"] == s["status_differs_search_miss"] + s[
        "status_differs_borderline"], s
    assert 0 < s["search_miss"] <= 0.02 * s["demands"], s
    assert s["output_error_over_bound_max"] <= 1.0, s
    met = c.double["status"] == Status.FEASIBLE
    assert np.mean(c.single["status"][met] == Status.FEASIBLE) >= 0.97


def test_a_spline_single_source_is_float_throughout(spline_model):
    _, source = generate_c(spline_model, Allocator(spline_model).settings,
                           precision="single")
    code = "".join(_COMMENT.split(source)[::2])
    assert not re.search(r"\bdouble\b|\bfabs\(|\bsqrt\(|\bcopysign\(|\bHUGE_VAL\b", code)
    assert "#define RECOPT_CERTIFY 0" in code and "#define RECOPT_NL_EVALS 16" in code
