"""The exported C against the Python exact method: compiled with the system C compiler.

Agreement: 1e-12 relative (plus 1e-12 absolute for values near zero) on pressures, torque
and stiffness; statuses equal. The C and Python paths compute the same closed form in the
same order; E and r come from CasADi's code of the same expressions vs Horner on their
extracted coefficients, which differ by round-off only.
"""

from __future__ import annotations

import ctypes
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

import recopt.codegen
from recopt import Allocator, ConfigurationError, Status
from recopt.codegen import compile_library, export_c, find_c_compiler
from recopt.codegen._build import STRICT_FLAGS

CC = find_c_compiler()
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc, gcc, clang) on PATH")
N = 12_000


def _demands(model, n, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = model.theta_range
    th = rng.uniform(lo - 0.1, hi + 0.1, n)  # some out of range
    p = rng.uniform(0.4, 6.0, (n, 2))
    p[::5, 0] = 6.0  # bounds active
    E, r = model.matrices(np.clip(th, lo, hi))
    y = np.einsum("nij,nj->ni", E, p) + r
    far = rng.random(n) < 0.5
    y[far] += rng.normal(0, 30, (int(far.sum()), 2))  # unreachable
    tau, k = y[:, 0].copy(), y[:, 1].copy()
    tau[::97] = np.nan  # bad input
    k[::101] = np.inf
    th[::103] = -np.inf
    return th, tau, k


@needs_cc
@pytest.mark.parametrize("priority", [None, "torque", "stiffness"])
def test_generated_code_compiles_cleanly_under_strict_flags(model, tmp_path, priority):
    paths = export_c(Allocator(model, priority=priority), tmp_path, prefix="rec")
    r = subprocess.run([CC, *STRICT_FLAGS, "-c", str(paths["source"]), "-o",
                        str(tmp_path / "rec.o")], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    header = paths["header"].read_text()
    assert "int  rec_allocate" in header.replace("int rec_allocate", "int  rec_allocate")
    assert "typedef struct { double p1, p2, torque, stiffness; int status; } rec_allocation;" \
        in header
    for st in Status:
        assert f"#define REC_STATUS_{st.name} {int(st)}" in header
    assert "Bounds: p_min = 0.4 bar, p_max = 6.0 bar" in header
    source = paths["source"].read_text()
    assert "malloc" not in source and "#include <stdio.h>" not in source
    assert {line.strip() for line in source.splitlines() if line.startswith("#include")} == \
        {'#include "rec.h"', "#include <math.h>"}


@needs_cc
@pytest.mark.parametrize("priority", [None, "torque", "stiffness"])
def test_c_allocator_matches_python_exact(model, tmp_path, priority):
    alloc = Allocator(model, priority=priority)
    lib = compile_library(alloc, prefix="rec", cache_dir=tmp_path)
    th, tau, k = _demands(model, N, seed=1 if priority else 0)
    ref = alloc.allocate_batch(th, tau, k)
    got = lib.allocate_batch(th, tau, k)
    np.testing.assert_array_equal(got["status"], ref.status)
    for key in ("p1", "p2", "torque", "stiffness"):
        a, b = got[key], getattr(ref, key)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12, equal_nan=True)
    assert set(np.unique(ref.status)) >= {0, 1, 3, 4}
    # the scalar entry point, and its return value: 0 on success, else the status
    for i in range(0, N, 500):
        p1, _, _, _, st = lib.allocate(th[i], tau[i], k[i])
        assert st == ref.status[i] and p1 == pytest.approx(ref.p1[i], rel=1e-12)
    ret, status = lib.return_value(0.3, 0.0, 10.0)
    assert ret == status


@needs_cc
def test_c_model_functions_match_python(model, tmp_path):
    lib = compile_library(Allocator(model), prefix="rec", cache_dir=tmp_path)
    rng = np.random.default_rng(2)
    n = 10_000
    th = rng.uniform(*model.theta_range, n)
    p1, p2 = rng.uniform(0.4, 6.0, (2, n))
    tau = np.array([lib.torque(*a) for a in zip(th, p1, p2)])
    k = np.array([lib.stiffness(*a) for a in zip(th, p1, p2)])
    np.testing.assert_allclose(tau, model.torque(th, p1, p2), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(k, model.stiffness(th, p1, p2), rtol=1e-12, atol=1e-12)
    Ep, rp = model.matrices(th)
    for i in range(n):
        E, r = lib.matrices(th[i])
        np.testing.assert_allclose(E, Ep[i], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(r, rp[i], rtol=1e-12, atol=1e-12)


@needs_cc
def test_bad_input_gives_the_floor_in_c(model, tmp_path):
    lib = compile_library(Allocator(model), prefix="rec", cache_dir=tmp_path)
    for args in ((math.nan, 0.0, 10.0), (0.3, math.inf, 10.0), (0.3, 0.0, -math.inf),
                 (0.3, 1e12, 10.0)):
        p1, p2, _, _, st = lib.allocate(*args)
        assert (p1, p2, st) == (0.4, 0.4, int(Status.INVALID))


@needs_cc
def test_compiled_method_is_the_c_code_behind_the_allocator_api(model, tmp_path):
    c = Allocator(model, method="compiled", options={"cache_dir": str(tmp_path)})
    e = Allocator(model)
    th, tau, k = _demands(model, 3000, seed=3)
    bc, be = c.allocate_batch(th, tau, k), e.allocate_batch(th, tau, k)
    np.testing.assert_allclose(bc.p1, be.p1, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(bc.status, be.status)
    np.testing.assert_array_equal(bc.bound1[be.status != 4], be.bound1[be.status != 4])
    for i in range(0, 3000, 150):
        a, b = c.allocate(th[i], tau[i], k[i]), e.allocate(th[i], tau[i], k[i])
        assert a.status is b.status and a.p2 == pytest.approx(b.p2, rel=1e-12, abs=1e-12)
        assert a.theta == pytest.approx(b.theta, nan_ok=True) and a.method == "compiled"
    # the library is cached by the hash of its code
    again = Allocator(model, method="compiled", options={"cache_dir": str(tmp_path)})
    assert again.backend.path == c.backend.path


def _same(a, b) -> bool:
    return all(x == y or (x != x and y != y) for x, y in zip(a[:9], b[:9]))


@needs_cc
@pytest.mark.parametrize("priority", [None, "torque", "stiffness"])
def test_rate_limits_and_hold_agree_in_c_and_python(model, tmp_path, priority):
    """State, rate limit and hold: the same answers from the C and from Python, call by
    call (the Allocators remember their last allocation) and in batches with p_prev."""
    kw = {"rate_limit": 0.05, "on_invalid": "hold", "priority": priority}
    c = Allocator(model, method="compiled", options={"cache_dir": str(tmp_path)}, **kw)
    e = Allocator(model, **kw)
    th, tau, k = _demands(model, 4000, seed=5)
    for i in range(th.size):
        a, b = c.allocate(th[i], tau[i], k[i]), e.allocate(th[i], tau[i], k[i])
        assert _same(a, b), (i, a, b)
    assert c.last == e.last
    rng = np.random.default_rng(6)
    prev = rng.uniform(-0.5, 7.0, (th.size, 2))
    prev[::97] = np.nan
    bc = c.allocate_batch(th, tau, k, p_prev=prev)
    be = e.allocate_batch(th, tau, k, p_prev=prev)
    for field in ("p1", "p2", "torque", "stiffness", "theta", "status", "bound1", "bound2"):
        np.testing.assert_array_equal(getattr(bc, field), getattr(be, field), err_msg=field)
    assert np.sum(be.bound1 >= 3) > 100  # rate bounds were active


def test_export_refuses_what_c_cannot_do(model, tmp_path):
    with pytest.raises(ConfigurationError, match="exports the 'exact' method; this "
                       "allocator uses 'osqp'"):
        export_c(Allocator(model, method="osqp"), tmp_path)
    with pytest.raises(ConfigurationError, match="prefix must be a C identifier"):
        export_c(Allocator(model), tmp_path, prefix="9lives")


_STATE_DRIVER = r"""
#include <stdio.h>
#include "rec.h"
int main(void) {
    rec_state s1, s2;
    rec_allocation a;
    int i, bad = 0;
    double prev1 = 0.0;
    rec_init(&s1);
    rec_init(&s2);
    rec_reset(&s2, 1.0, 1.0);
    for (i = 0; i < 1000; ++i) {
        double th = 0.05 + 0.0007 * i, tq = (i % 7) * 4.0 - 12.0, kk = 10.0 + (i % 5) * 9.0;
        rec_allocate_rate(&s1, th, tq, kk, &a);
        if (i > 0 && (a.p1 - prev1 > 0.05 + 1e-12 || prev1 - a.p1 > 0.05 + 1e-12)) bad = 1;
        prev1 = a.p1;
        printf("%.17g %.17g %d ", a.p1, a.p2, a.status);
        rec_allocate_rate(&s2, th, -tq, kk, &a);
        printf("%.17g %.17g %d\n", a.p1, a.p2, a.status);
    }
    /* defined results for bad pointers: no write, INVALID; no state: stateless */
    if (rec_allocate(0.3, 1.0, 10.0, 0) != REC_STATUS_INVALID) bad = 1;
    if (rec_allocate_rate(0, 0.3, 1.0, 10.0, &a) != rec_allocate(0.3, 1.0, 10.0, &a)) bad = 1;
    /* an invalid reset: the fallback (the floor), never forgotten (issue 22 item 4) */
    if (rec_reset(&s1, 0.0 / 0.0 * 0.0, 1.0) != REC_STATUS_INVALID || !s1.has_prev ||
        s1.p1 != REC_P_MIN || s1.p2 != REC_P_MIN) bad = 1;
    rec_init(0);
    rec_reset(0, 1.0, 1.0);
    return bad;
}
"""


@needs_cc
def test_the_c_state_api_runs_several_actuators_like_python(model, tmp_path):
    """recopt_state: two actuators in one C program, each step within the rate limit,
    every allocation identical to a Python Allocator with the same rate limit."""
    alloc = Allocator(model, rate_limit=0.05)
    export_c(model, alloc.settings, tmp_path, prefix="rec")
    (tmp_path / "main.c").write_text(_STATE_DRIVER)
    exe = tmp_path / "main"
    cc = find_c_compiler()
    subprocess.run([cc, *STRICT_FLAGS, "-Wno-div-by-zero", "-o", str(exe),
                    str(tmp_path / "main.c"), str(tmp_path / "rec.c"), "-lm"], check=True)
    run = subprocess.run([str(exe)], capture_output=True, text=True, check=False)
    assert run.returncode == 0
    rows = [line.split() for line in run.stdout.splitlines()]
    one, two = Allocator(model, rate_limit=0.05), Allocator(model, rate_limit=0.05)
    two.reset((1.0, 1.0))
    for i, row in enumerate(rows):
        th, tq, kk = 0.05 + 0.0007 * i, (i % 7) * 4.0 - 12.0, 10.0 + (i % 5) * 9.0
        a, b = one.allocate(th, tq, kk), two.allocate(th, -tq, kk)
        assert (float(row[0]), float(row[1]), int(row[2])) == (a.p1, a.p2, int(a.status))
        assert (float(row[3]), float(row[4]), int(row[5])) == (b.p1, b.p2, int(b.status))


@needs_cc
def test_a_c_program_links_against_the_header(model, tmp_path):
    """A controller's own main() using only the documented API."""
    export_c(Allocator(model), tmp_path, prefix="recopt")
    (tmp_path / "main.c").write_text("""
#include <stdio.h>
#include "recopt.h"
int main(void) {
    recopt_allocation a;
    double E[4], r[2];
    int st = recopt_allocate(0.6108652381980153, -15.0, 22.918311805232928, &a);
    recopt_matrices(0.6108652381980153, E, r);
    printf("%d %.15g %.15g %.15g\\n", st, a.p1, a.p2, recopt_torque(0.6, a.p1, a.p2));
    return st;
}
""")
    exe = tmp_path / "demo"
    r = subprocess.run([CC, *STRICT_FLAGS, "-O2", "-o", str(exe), str(tmp_path / "main.c"),
                        str(tmp_path / "recopt.c"), "-lm"], capture_output=True, text=True,
                       check=False)
    assert r.returncode == 0, r.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=False)
    st, p1, p2, _ = out.stdout.split()
    ref = Allocator(model).allocate(0.6108652381980153, -15.0, 22.918311805232928)
    assert int(st) == 0 == out.returncode
    assert float(p1) == pytest.approx(ref.p1, rel=1e-12)
    assert float(p2) == pytest.approx(ref.p2, rel=1e-12)
    _ = ctypes  # the ctypes route is tested above


@needs_cc
@pytest.mark.parametrize("weights", [None, (1e-100, 1.0)])
def test_c_and_python_agree_bit_for_bit_on_200000_demands(model, tmp_path, weights):
    """Same tables, same operation order, no contraction: identical statuses and
    identical pressures, on both models and all priorities, unreachable demands, NaN,
    out-of-range angles and absurd values included (and SINGULAR ones with a zero
    weight)."""
    from recopt.bench import demand_set, turning_point_model

    kw = {} if weights is None else {"weights": weights}
    singular = 0
    for mdl in (model, turning_point_model(model)):
        for priority in ((None, "torque", "stiffness") if weights is None else (None,)):
            th, tq, kk, _ = demand_set(mdl, 200_000 // 6 if weights is None else 100_000,
                                       seed=9)
            tq[::500] = np.nan
            th[7::700] = 3.0
            kk[3::900] = 1e12
            py = Allocator(mdl, priority=priority, **kw).allocate_batch(th, tq, kk)
            c = Allocator(mdl, method="compiled", priority=priority, **kw,
                          options={"cache_dir": tmp_path}).allocate_batch(th, tq, kk)
            np.testing.assert_array_equal(c.status, py.status)
            np.testing.assert_array_equal(c.p1, py.p1)
            np.testing.assert_array_equal(c.p2, py.p2)
            np.testing.assert_array_equal(c.torque, py.torque)
            singular += int(np.sum(py.status == Status.SINGULAR))
    assert weights is None or singular > 100_000  # measured: 120,378 of 200,000


def test_every_shared_constant_is_generated_from_its_python_definition(model):
    """The C's tolerances and codes are the Python values, and the template copies none."""
    import re

    from recopt.allocation import shared_constants
    from recopt.codegen import generate_c

    _, source = generate_c(model, Allocator(model).settings, prefix="rec")
    defined = dict(re.findall(r"#define REC_(\w+) \(([^)]*)\)", source))
    for name, value in shared_constants().items():
        assert name in defined, name
        assert type(value)(defined[name]) == value, name
    template = (Path(recopt.codegen.__file__).parent / "allocator_template.c").read_text()
    assert not re.search(r"\d+e-\d+|\b1e9\b", template)  # no tolerance written by hand
    for status in Status:
        assert f"#define REC_STATUS_{status.name} {int(status)}" in generate_c(
            model, Allocator(model).settings, prefix="rec")[0]
