"""Settings that silently mean something else (issue 22 items 13 and 14) and the C header's
caller-facing macros and layout (item 20)."""

from __future__ import annotations

import itertools
import json
import pickle
import re
import subprocess
import warnings

import pytest

from recopt import Allocator, RecoptWarning
from recopt.codegen import export_c, find_c_compiler, generate_c
from recopt.codegen._build import STRICT_FLAGS
from recopt.model import load

CC = find_c_compiler()
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc, gcc, clang) on PATH")


def _run(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(["recopt", *argv], capture_output=True, text=True, check=False,
                          timeout=300)


def _quiet(model, **kw) -> Allocator:
    """An Allocator built with every warning an error: settings that must not warn."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return Allocator(model, **kw)


# -- item 13: the rate limit's unit ----------------------------------------------------------


def test_a_rate_limit_wider_than_the_box_warns_and_names_its_unit(model):
    with pytest.warns(RecoptWarning, match=r"rate_limit=50 bar per call \(no dt given\) is "
                      r"at least the whole pressure box \(0.4..6 bar, 5.6 bar wide\): it "
                      r"never limits a step. Without dt the rate limit is in bar per call; "
                      r"for a rate in bar/s pass dt"):
        a = Allocator(model, rate_limit=50)
    assert a.settings.rate_limit == 50.0  # still what was asked, only flagged
    with pytest.warns(RecoptWarning, match=r"rate_limit=5000 bar/s with dt=0.01 s, 50 bar "
                      r"per call, is at least the whole pressure box"):
        Allocator(model, rate_limit=5000, dt=0.01)
    with pytest.warns(RecoptWarning, match=r"rate_limit=3 bar per call .*\(1..4 bar, 3 bar "
                      r"wide\)"):
        Allocator(model, rate_limit=3, p_min=1.0, p_max=4.0)  # exactly the width: no limit
    # the documented use (50 bar/s at 1 kHz: 0.05 bar per call) and narrow steps: silent
    assert _quiet(model, rate_limit=50, dt=1e-3).settings.rate_limit == pytest.approx(0.05)
    _quiet(model, rate_limit=5.5)
    # unpickling rebuilds the Allocator without warning again
    with pytest.warns(RecoptWarning):
        wide = Allocator(model, rate_limit=50)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert pickle.loads(pickle.dumps(wide)).settings == wide.settings


def test_export_c_says_bar_per_call_and_warns_about_a_limit_that_never_binds(model,
                                                                             tmp_path):
    path = model.save(tmp_path / "m.json")
    helptext = _run("export-c", "--help").stdout
    assert "PER CALL, not bar/s" in " ".join(helptext.split())
    proc = _run("export-c", str(path), "--out", str(tmp_path / "c"), "--rate-limit", "50")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        "recopt export-c: warning: rate_limit=50.0 bar per call (no dt given) is at least "
        "the whole pressure box"), proc.stderr
    assert "#define RECOPT_RATE (50.0)" in (tmp_path / "c" / "recopt.h").read_text()


# -- item 14: a box beyond the model's fitted pressures --------------------------------------


def test_a_box_beyond_the_fitted_pressures_warns(model, torque_map, tmp_path):
    assert model.metadata["pressure_range_bar"] == [float(torque_map.pressure.min()),
                                                    float(torque_map.pressure.max())] \
        == [0.0, 6.0]
    with pytest.warns(RecoptWarning, match=r"the pressure box p_min=0.4..p_max=12 bar leaves "
                      r"the model's fitted pressure range 0..6 bar"):
        Allocator(model, p_max=12.0)
    _quiet(model, p_min=0.0, p_max=6.0)  # the fitted range itself: silent
    # the range survives the model file; a file without it (recopt before) does not warn
    loaded = load(model.save(tmp_path / "m.json"))
    with pytest.warns(RecoptWarning, match="fitted pressure range 0..6 bar"):
        Allocator(loaded, p_max=12.0)
    doc = json.loads((tmp_path / "m.json").read_text())
    del doc["metadata"]["pressure_range_bar"]
    (tmp_path / "old.json").write_text(json.dumps(doc))
    _quiet(load(tmp_path / "old.json"), p_max=12.0)


def test_cli_allocate_warns_when_p_max_leaves_the_fitted_range(model, tmp_path):
    path = model.save(tmp_path / "m.json")
    proc = _run("allocate", str(path), "--theta-deg", "20", "--torque", "5",
                "--stiffness-nm-per-deg", "0.4", "--p-max", "12")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        "recopt allocate: warning: the pressure box p_min=0.4..p_max=12 bar leaves the "
        "model's fitted pressure range 0..6 bar"), proc.stderr


# -- item 20: the header gives the caller what it names, aligned -----------------------------


def _undefined_names(header: str, pu: str) -> set[str]:
    """``PU_*`` names the header mentions but does not #define (the include guard and the
    caller's own NO_OBSERVER switch aside)."""
    mentioned = set(re.findall(rf"\b{pu}_[A-Z0-9_]+\b", header))
    defined = set(re.findall(rf"#define ({pu}_[A-Z0-9_]+)", header))
    return mentioned - defined - {f"{pu}_H", f"{pu}_NO_OBSERVER"}


def _misaligned(code: str) -> list[str]:
    """Continuation lines of a wrapped parameter/argument list that do not start under the
    column after their opening parenthesis."""
    bad = []
    lines = code.splitlines()
    for first, nxt in itertools.pairwise(lines):
        if first.lstrip().startswith(("/*", "*", "#")) or not first.rstrip().endswith(","):
            continue
        opens = []
        for i, ch in enumerate(first):
            if ch == "(":
                opens.append(i)
            elif ch == ")" and opens:
                opens.pop()
        if not opens:
            continue
        col = opens[-1] + 1
        indent = len(nxt) - len(nxt.lstrip())
        if nxt.strip() and indent != col:
            bad.append(f"{first!r} / {nxt!r}")
    return bad


@pytest.mark.parametrize("prefix", ["act1", "recopt", "a_much_longer_prefix"])
@pytest.mark.parametrize("precision", ["double", "single"])
def test_the_header_defines_what_it_mentions_and_aligns_wrapped_lines(model, prefix,
                                                                      precision):
    alloc = _quiet(model, rate_limit=50, dt=1e-3)
    header, source = generate_c(alloc, prefix=prefix, precision=precision)
    pu = prefix.upper()
    assert _undefined_names(header, pu) == set()
    for name in ("P_MIN", "P_MAX", "RATE", "THETA_MIN", "THETA_MAX"):
        assert re.search(rf"^#define {pu}_{name} \(", header, re.M), name
    assert re.search(r"bar PER CALL", header)
    assert _misaligned(header) == [] and _misaligned(source) == []


@needs_cc
def test_a_caller_reads_the_settings_from_the_header_alone(model, tmp_path):
    alloc = _quiet(model, rate_limit=50, dt=1e-3, p_min=0.5, p_max=5.5)
    export_c(alloc, directory=tmp_path, prefix="act1")
    (tmp_path / "main.c").write_text(r"""
#include <stdio.h>
#include "act1.h"
int main(void) {
    printf("%.17g %.17g %.17g %.17g %.17g\n", ACT1_P_MIN, ACT1_P_MAX, ACT1_RATE,
           ACT1_THETA_MIN, ACT1_THETA_MAX);
    return 0;
}
""")
    exe = tmp_path / "main"
    subprocess.run([CC, *STRICT_FLAGS, "-o", str(exe), str(tmp_path / "main.c")], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    s, (lo, hi) = alloc.settings, model.theta_range
    assert [float(v) for v in out.split()] == [s.p_min, s.p_max, s.rate_limit, lo, hi]
