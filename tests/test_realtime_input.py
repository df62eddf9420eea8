"""Numeric input to the real-time path (issue 22, items 3 and 4): anything that is not a
real number is INVALID input, never an exception, in allocate, allocate_batch, reset and
HysteresisObserver.update; reset's rule is the same in Python and in the C export."""

from __future__ import annotations

import math
import subprocess
from decimal import Decimal
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import recopt
from recopt import (
    Allocator,
    ArgumentTypeError,
    BackendUnavailableError,
    ConfigurationError,
    HysteresisObserver,
    InvalidDemandError,
    Status,
)
from recopt.allocation import METHODS
from recopt.codegen import export_c, find_c_compiler
from recopt.codegen._build import STRICT_FLAGS

CC = find_c_compiler()
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc, gcc, clang) on PATH")
HUGE = 10**400  # beyond the float range: float() raises OverflowError
THETA = 0.3
NOT_NUMBERS = ["0.3", b"0.3", 1 + 2j, None, {}, {0: 1.0}, [0.3], (0.3,), True,
               np.bool_(True), np.array([0.3]), np.array("0.3"), object()]


# -- item 3: huge numbers, text, complex, mappings -------------------------------------------


@pytest.mark.parametrize("where", ["theta", "tau_d", "K_d", "p_prev", "branch"])
@pytest.mark.parametrize("value", [HUGE, -HUGE, Fraction(HUGE), Fraction(-HUGE, 3)],
                         ids=["int", "-int", "Fraction", "-Fraction"])
def test_a_number_beyond_the_float_range_is_invalid_not_an_overflow(model, where, value):
    args = {"theta": THETA, "tau_d": 1.0, "K_d": 20.0, "p_prev": None, "branch": 0.0}
    args[where] = (value, 1.0) if where == "p_prev" else value
    r = Allocator(model).allocate(**args)
    assert r.status is Status.INVALID and (r.p1, r.p2) == (0.4, 0.4)
    name = r"p_prev\[0\]" if where == "p_prev" else where
    with pytest.raises(InvalidDemandError, match=f"{name} is too large for a float"):
        Allocator(model, on_invalid="raise").allocate(**args)


@pytest.mark.parametrize("value", NOT_NUMBERS, ids=repr)
def test_what_is_not_a_real_number_is_invalid_in_every_argument(model, value):
    a = Allocator(model)
    strict = Allocator(model, on_invalid="raise")
    for where in ("theta", "tau_d", "K_d", "branch"):
        args = {"theta": THETA, "tau_d": 1.0, "K_d": 20.0, where: value}
        r = a.allocate(**args)
        assert r.status is Status.INVALID and (r.p1, r.p2) == (0.4, 0.4), where
        with pytest.raises(InvalidDemandError, match=f"{where} is a {type(value).__name__}, "
                           "not a real number"):
            strict.allocate(**args)
    # as an element of p_prev, and as p_prev itself (a mapping is not a pair)
    for prev in [(value, 1.0), (1.0, value), *([value] if value is not None else [])]:
        r = a.allocate(THETA, 1.0, 20.0, p_prev=prev)
        assert r.status is Status.INVALID and (r.p1, r.p2) == (0.4, 0.4), prev
    with pytest.raises(InvalidDemandError, match=r"p_prev\[1\] is a "
                       f"{type(value).__name__}, not a real number"):
        strict.allocate(THETA, 1.0, 20.0, p_prev=(1.0, value))
    with pytest.raises(InvalidDemandError, match="p_prev is a dict, not a pair of numbers"):
        strict.allocate(THETA, 1.0, 20.0, p_prev={0: 1.0, 1: 1.0})


@pytest.mark.parametrize("value", [0.25, 0, np.float32(0.25), np.float64(0.25), np.int64(0),
                                   Fraction(1, 4), Decimal("0.25"), np.array(0.25),
                                   np.float16(0.25)], ids=repr)
def test_real_numbers_of_every_kind_are_accepted_as_the_float(model, value):
    a = Allocator(model)
    ref = a.allocate(float(value), float(value) + 1.0, 20.0)
    got = a.allocate(value, value + 1, 20)
    assert got.status is ref.status is not Status.INVALID
    assert (got.p1, got.p2, got.torque) == (ref.p1, ref.p2, ref.torque)


def test_a_batch_marks_each_element_that_is_not_a_number_invalid(model):
    a = Allocator(model)
    bad = [1 + 2j, "0.3", HUGE, None, True, {}, Fraction(HUGE)]
    b = a.allocate_batch([THETA, *bad], 1.0, 20.0)
    assert b.status[0] == Status.SATURATED or b.status[0] == Status.FEASIBLE
    assert list(b.status[1:]) == [Status.INVALID] * len(bad)
    assert np.all(b.p1[1:] == 0.4) and np.all(b.p2[1:] == 0.4)
    # arrays whose dtype holds no real numbers: every element invalid
    for arr in (np.array([0.3, 0.4], dtype=complex), np.array(["0.3", "0.4"]),
                np.array([True, False])):
        assert list(a.allocate_batch(THETA, arr, 20.0).status) == [Status.INVALID] * 2
    # in p_prev too, and with branch
    b = a.allocate_batch([THETA, THETA], 1.0, 20.0, p_prev=[[1.0, 1.0], ["x", 1.0]],
                         branch=[0.0, 1 + 1j])
    assert b.status[1] == Status.INVALID and b.status[0] != Status.INVALID
    with pytest.raises(InvalidDemandError, match=r"invalid allocation input at index 2: "
                       r"theta=nan.*an element that is not a real number reads as nan"):
        Allocator(model, on_invalid="raise").allocate_batch([THETA, THETA, "0.3"], 1.0, 20.0)


def test_a_masked_element_is_invalid_and_an_object_array_of_a_number_is_the_number(model):
    """Found by an independent tester: a numpy mask was ignored (the masked element was
    allocated as if measured), and a 0-d object array holding 0.3 was INVALID."""
    a = Allocator(model)
    b = a.allocate_batch(np.ma.array([THETA, 0.3], mask=[False, True]), 1.0, 20.0)
    assert b.status[0] != Status.INVALID and b.status[1] == Status.INVALID
    assert b.p1[1] == 0.4 and b.p2[1] == 0.4
    for masked in (np.ma.masked, np.ma.array(THETA, mask=True)):
        assert a.allocate(masked, 1.0, 20.0).status == Status.INVALID
    plain = a.allocate(THETA, 1.0, 20.0)
    for same in (np.array(THETA, dtype=object), np.ma.array(THETA)):
        r = a.allocate(same, 1.0, 20.0)
        assert (r.p1, r.p2, r.status) == (plain.p1, plain.p2, plain.status)


def test_a_batch_refuses_an_out_that_is_not_a_batch_and_shapes_that_do_not_broadcast(model):
    a = Allocator(model)
    for out in ("x", np.zeros((8, 2)), 3):
        with pytest.raises(ArgumentTypeError, match="allocate_batch: out must be an "
                           f"AllocationBatch .* got {type(out).__name__}"):
            a.allocate_batch([THETA, THETA], 1.0, 20.0, out=out)  # type: ignore[arg-type]
    assert issubclass(ArgumentTypeError, TypeError)
    with pytest.raises(ConfigurationError, match=r"the demands do not broadcast to one "
                       r"shape: theta \(2,\), tau_d \(3,\), K_d \(\)"):
        a.allocate_batch([THETA, THETA], [1.0, 2.0, 3.0], 20.0)
    # ragged lists: the elements that are lists are not numbers (INVALID) ...
    b = a.allocate_batch([[THETA], [THETA, [THETA]]], 1.0, 20.0)
    assert list(b.status) == [Status.INVALID] * 2
    # ... and what numpy cannot even hold as an array of objects is the call's structure
    with pytest.raises(ConfigurationError, match="tau_d must be a number or an array of "
                       "numbers, got nested sequences of unequal lengths"):
        a.allocate_batch(THETA, [np.zeros((2, 2)), np.zeros((2, 3))], 20.0)


@pytest.mark.parametrize("value", [HUGE, "0.3", 1 + 2j, None, {}, [0.3], True, b"1"],
                         ids=repr)
def test_the_observer_ignores_what_is_not_a_number(value):
    obs = HysteresisObserver(width=0.01, deadband=0.001)
    obs.update(0.1)
    z, y = obs.update(0.2), obs.play_output
    assert obs.update(value) == z and obs.play_output == y  # ignored, no exception
    assert obs.update(0.3) != z  # and it keeps working
    # reset is setup, not the real-time path: a clear error, not an OverflowError
    if value is not None:  # (None: centre on the first angle update sees)
        with pytest.raises(ConfigurationError, match="HysteresisObserver: theta must be "
                           "finite"):
            obs.reset(theta=value)  # type: ignore[arg-type]


# -- item 4: reset with absurd values, the same rule in Python and C -------------------------


def test_reset_to_absurd_pressures_gives_the_floor_state_not_an_invalid_next_call(model):
    a = Allocator(model, rate_limit=0.05)
    assert a.reset((2e9, 1.0)) is Status.INVALID
    assert a.last == (0.4, 0.4)
    r = a.allocate(THETA, 10.0, 60.0)  # rate-limited up from the floor, not INVALID
    assert r.status is not Status.INVALID
    assert 0.4 <= r.p1 <= 0.45 + 1e-12 and 0.4 <= r.p2 <= 0.45 + 1e-12
    for bad in [(math.nan, 1.0), (1.0, -math.inf), (HUGE, 1.0), ("1.0", 1.0), {0: 1, 1: 1},
                (1 + 0j, 1.0), 5.0]:
        a.reset((3.0, 3.0))
        assert a.reset(bad) is Status.INVALID and a.last == (0.4, 0.4), bad
    assert a.reset((7.0, -0.5)) is Status.FEASIBLE and a.last == (7.0, -0.5)  # valid: kept
    hold = Allocator(model, rate_limit=0.05, on_invalid="hold")
    hold.reset((3.0, 2.0))
    assert hold.reset((2e9, 1.0)) is Status.INVALID and hold.last == (3.0, 2.0)
    strict = Allocator(model, rate_limit=0.05, on_invalid="raise")
    with pytest.raises(InvalidDemandError, match=r"reset: p=\(2000000000.0, 1.0\) is not two "
                       r"pressures in bar \(p\[0\] is beyond \+-1e\+09 \(absurd\)\); the "
                       r"previous allocation is now the floor \(0.4, 0.4\) bar"):
        strict.reset((2e9, 1.0))
    assert strict.last == (0.4, 0.4)


_RESETS = [(1.0, 1.0), (2e9, 1.0), (math.nan, 1.0), (1.0, -math.inf), (7.5, 0.1),
           (-1e9, 3.0), (3.0, 3.0), (1e9 * 1.0000001, 2.0)]

_RESET_DRIVER = r"""
#include <math.h>
#include <stdio.h>
#include "rst.h"
int main(void) {
    static const double resets[][2] = {RESETS};
    rst_state s;
    rst_allocation a;
    int i, j;
    rst_init(&s);
    rst_allocate_rate(&s, 0.3, 5.0, 40.0, &a);
    for (i = 0; i < (int)(sizeof resets / sizeof resets[0]); ++i) {
        printf("%d", rst_reset(&s, resets[i][0], resets[i][1]));
        for (j = 0; j < 3; ++j) {
            rst_allocate_rate(&s, 0.3 + 0.05 * j, 5.0 - 3.0 * j, 40.0, &a);
            printf(" %.17g %.17g %d", a.p1, a.p2, a.status);
        }
        printf("\n");
    }
    return 0;
}
"""


def _c_double(v: float) -> str:
    return "NAN" if v != v else ("HUGE_VAL" if v == math.inf else "-HUGE_VAL" if
                                  v == -math.inf else repr(v))


@needs_cc
@pytest.mark.parametrize("on_invalid", ["floor", "hold"])
def test_reset_with_absurd_values_is_the_same_in_c_and_python(model, tmp_path, on_invalid):
    """The C's recopt_reset and Allocator.reset, driven with the same absurd resets, give
    the same statuses and the same next allocations bit for bit (the C forgot the state
    on 2e9, so its next step jumped)."""
    alloc = Allocator(model, rate_limit=0.05, on_invalid=on_invalid)
    export_c(alloc, directory=tmp_path, prefix="rst")
    rows = ", ".join("{" + _c_double(a) + ", " + _c_double(b) + "}" for a, b in _RESETS)
    (tmp_path / "main.c").write_text(_RESET_DRIVER.replace("RESETS", rows))
    exe = tmp_path / "main"
    subprocess.run([CC, *STRICT_FLAGS, "-o", str(exe), str(tmp_path / "main.c"),
                    str(tmp_path / "rst.c"), "-lm"], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    py = Allocator(model, rate_limit=0.05, on_invalid=on_invalid)
    py.allocate(0.3, 5.0, 40.0)
    lines = out.splitlines()
    assert len(lines) == len(_RESETS)
    for line, p in zip(lines, _RESETS):
        fields = line.split()
        code = int(py.reset(p))
        assert int(fields[0]) == code, (p, line)
        for j in range(3):
            r = py.allocate(0.3 + 0.05 * j, 5.0 - 3.0 * j, 40.0)
            c1, c2, cs = fields[1 + 3 * j: 4 + 3 * j]
            assert (float(c1), float(c2), int(cs)) == (r.p1, r.p2, int(r.status)), (p, j)
    if on_invalid == "floor":  # an invalid reset: the next step rises from the floor
        for (a, b), line in zip(_RESETS, lines):
            if not all(math.isfinite(v) and abs(v) <= 1e9 for v in (a, b)):
                p1, p2 = (float(v) for v in line.split()[1:3])
                assert 0.4 <= p1 <= 0.45 + 1e-12 and 0.4 <= p2 <= 0.45 + 1e-12, (a, b)


# -- the rule, on every argument of every method ---------------------------------------------


def _is_valid_number(x: object) -> bool:
    """The test's own statement of the rule (independent of recopt's code)."""
    if isinstance(x, (bool, np.bool_)):
        return False
    if isinstance(x, np.ndarray):
        if x.ndim != 0 or x.dtype.kind not in "iuf":
            return False
        x = x[()]
    if not isinstance(x, (int, float, Fraction, Decimal, np.integer, np.floating)):
        return False
    try:
        v = float(x)
    except (OverflowError, ValueError):
        return False
    return math.isfinite(v) and abs(v) <= 1e9


def _valid_pair(p: object) -> bool:
    if isinstance(p, dict) or isinstance(p, (str, bytes)):
        return False
    if isinstance(p, np.ndarray):
        return p.shape == (2,) and all(_is_valid_number(v) for v in p)
    return isinstance(p, (tuple, list)) and len(p) == 2 and all(_is_valid_number(v)
                                                                 for v in p)


_HOSTILE = st.one_of(
    st.floats(-0.5, 1.5), st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-10, 10), st.integers(min_value=10**300, max_value=10**400),
    st.integers(min_value=-10**400, max_value=-10**300), st.text(max_size=4),
    st.complex_numbers(), st.fractions(max_denominator=100),
    st.builds(Fraction, st.integers(min_value=10**300, max_value=10**400)),
    st.decimals(), st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
    st.none(), st.booleans(), st.binary(max_size=3), st.lists(st.floats(), max_size=3),
    st.sampled_from([np.float32(0.2), np.int64(3), np.array(0.4), np.array([1.0, 2.0]),
                     np.array("x"), np.array(1 + 1j), np.bool_(False), object(),
                     np.longdouble(10) ** 400]),
    st.from_type(object),
)
_PAIRS = st.one_of(st.none(), _HOSTILE, st.tuples(_HOSTILE, _HOSTILE),
                   st.tuples(st.floats(0, 7), st.floats(0, 7)), st.lists(_HOSTILE, max_size=3))

#: examples per method: the QP backends and IPOPT take milliseconds per call
_EXAMPLES = {"cvxpy": 25, "ipopt": 25, "casadi": 40, "osqp": 60}


def _allocator(name, model, spline_model, torque_map, tmp_path_factory):
    family = METHODS[name].families
    m = model if "linear" in family else spline_model
    options = ({"torque_map": torque_map} if name == "lookup" else
               {"cache_dir": str(tmp_path_factory.mktemp("c"))} if name == "compiled" else None)
    if name == "compiled" and CC is None:
        pytest.skip("no C compiler")
    try:
        return Allocator(m, method=name, rate_limit=0.5, options=options)
    except BackendUnavailableError:
        pytest.skip(f"{name}'s backend is not installed")


@pytest.mark.parametrize("name", list(METHODS))
def test_no_object_in_any_argument_makes_any_method_raise(name, model, spline_model,
                                                          torque_map, tmp_path_factory):
    a = _allocator(name, model, spline_model, torque_map, tmp_path_factory)
    lo, hi = a.settings.p_min, a.settings.p_max

    @settings(max_examples=_EXAMPLES.get(name, 120), deadline=None,
              suppress_health_check=list(HealthCheck))
    @given(theta=_HOSTILE, tau=_HOSTILE, k=_HOSTILE, prev=_PAIRS, z=_HOSTILE)
    def check(theta, tau, k, prev, z):
        r = a.allocate(theta, tau, k, p_prev=prev, branch=z)
        assert not (math.isnan(r.p1) or math.isnan(r.p2))
        if name != "inverse":  # the unclipped baseline: flagged in violation instead
            assert lo <= r.p1 <= hi and lo <= r.p2 <= hi
        valid = (all(_is_valid_number(v) for v in (theta, tau, k, z))
                 and (prev is None or _valid_pair(prev)))
        assert (r.status is Status.INVALID) is not valid, (theta, tau, k, prev, z, r.status)

    check()


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(theta=_HOSTILE)
def test_no_object_makes_the_observer_raise(theta):
    obs = HysteresisObserver(width=0.01, deadband=0.001)
    obs.update(0.0)
    z = obs.update(theta)
    assert -1.0 <= z <= 1.0
    if not _is_valid_number(theta):
        assert z == 0.0 and obs.play_output == 0.0
    _ = recopt  # the public namespace exports ArgumentTypeError (imported above)
