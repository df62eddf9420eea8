"""Issue 22, item 1 (time): the torque-map CSV reader's C scanner for large files gives
what the numpy path and the csv module give, value for value and error for error; it is
built once and only for large files, and trusted only from the user's own cache."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from recopt import TorqueMap, TorqueMapError
from recopt.codegen import find_c_compiler
from recopt.data import _csv_scan, _torque_map

if "fuzz_inputs" in sys.modules:  # loaded once per session (test_fuzz.py loads it too)
    fuzz = sys.modules["fuzz_inputs"]
else:
    _spec = importlib.util.spec_from_file_location(
        "fuzz_inputs", Path(__file__).parents[1] / "benchmarks" / "fuzz_inputs.py")
    fuzz = importlib.util.module_from_spec(_spec)
    sys.modules["fuzz_inputs"] = fuzz
    _spec.loader.exec_module(fuzz)
_bounds_spec = importlib.util.spec_from_file_location(
    "csv_bounds", Path(__file__).parent / "test_csv_bounds.py")
bounds = importlib.util.module_from_spec(_bounds_spec)
_bounds_spec.loader.exec_module(bounds)

needs_cc = pytest.mark.skipif(find_c_compiler() is None, reason="needs a C compiler")
H = "chamber,theta_deg,pressure_bar,torque_nm"


def _outcome(path: Path, fast: bool) -> tuple:
    """What from_csv gives for ``path``: the arrays (floats as bits) or the error text."""
    saved = _torque_map._FAST_BYTES
    _torque_map._FAST_BYTES = 0 if fast else 1 << 62
    try:
        tm = TorqueMap.from_csv(path)
    except TorqueMapError as e:
        return ("error", str(e))
    finally:
        _torque_map._FAST_BYTES = saved
    return ("map", tm.chamber.tolist(), *(a.view(np.int64).tolist() for a in
                                          (tm.theta, tm.pressure, tm.torque)),
            None if tm.sweep is None else tm.sweep.tolist(),
            {k: v.tolist() for k, v in tm.extra.items()},
            [type(v).__name__ for v in tm.extra.values()])


class _Counting:
    """Wraps _parse_fast, counting the files the scanner accepted whole."""

    def __init__(self) -> None:
        self.accepted = 0
        self.original = _torque_map._parse_fast

    def __call__(self, *args):
        out = self.original(*args)
        self.accepted += out is not None
        return out


@pytest.fixture()
def counting(monkeypatch) -> _Counting:
    c = _Counting()
    monkeypatch.setattr(_torque_map, "_parse_fast", c)
    return c


def _same(path: Path) -> tuple:
    fast, reference = _outcome(path, True), _outcome(path, False)
    assert fast == reference, path.read_bytes()[:400]
    return fast


# cells and rows the scanner must read as the reference does, or hand back to it
TRICKY = {
    "crlf": f"{H}\r\n1,0,0,0\r\n2,1,1,1\r\n",
    "cr only": f"{H}\r1,0,0,0\r2,1,1,1",
    "bom, blank lines, no final newline": f"\ufeff{H}\n\n1,0,0,0\n\n\n2,1,1,1",
    "blanks around cells": f"{H}\n 1 ,\t0\t, 0 ,0  \n2,1,1,1\n",
    "a line of blanks": f"{H}\n1,0,0,0\n   \n2,1,1,1\n",
    "every field empty": f"{H}\n1,0,0,0\n , ,\t, \n2,1,1,1\n",
    "too many fields": f"{H}\n1,0,0,0\n2,1,1,1,\n",
    "too few fields": f"{H}\n1,0,0,0\n2,1,1\n",
    "17 digits and exponents": f"{H}\n1,0.1,1,0.30000000000000004\n2,1e-5,1E+2,1e23\n"
                               f"1,2,3,123456789012345678901234567890\n2,3,4,-0\n1,5,6,"
                               f"0.{'0' * 40}1\n2,6,7,.5e-300\n",
    "not finite": f"{H}\n1,0,0,0\n2,1,1,1e400\n",
    "not a number": f"{H}\n1,0,0,0\n2,1,1,1_000\n1,3,3,0x1f\n",
    "empty numeric cell": f"{H}\n1,0,0,0\n2,1,,1\n",
    "header only": f"{H}\n",
    "missing column": "chamber,theta_deg,torque_nm\n1,0,0\n",
    "long cells": f"{H},note\n1,0,0,0,{'x' * 4096}\n2,1,1,1,{'é' * 4096}\n",
    "too long a cell": f"{H},note\n1,0,0,0,{'é' * 4097}\n2,1,1,1,y\n",
    "too long a header cell": f"{H},{'n' * 4097}\n1,0,0,0,x\n2,1,1,1,y\n",
    "short text cells": f"{H},a,b\n1,0,0,0,é,€\n2,1,1,1,,😀\n1,2,2,2,abc,abcd\n2,3,3,3,é,€\n",
    "sweeps": f"{H},sweep\n1,0,0,0,up\n2,1,1,1, Down\n1,0,0,0,down\n",
    "a bad sweep": f"{H},sweep\n1,0,0,0,up\n2,1,1,1,up\x1f\n",
    "a conflicting repeat": f"{H}\n1,0,0,0\n2,1,1,1\n1,0,0,5\n",
    "chamber 3": f"{H}\n1,0,0,0\n3,1,1,1\n",
    "quoted cells": f'{H},note\n"1","0"," 2 ",0,"a, b"\n2,1,1,1,"say ""hi"""\n'
                    f'1,2,2,2,""\n2,3,3,3,ab"c\n',
    "a quoted header": '"chamber","theta_deg",pressure_bar,"torque_nm"\n1,0,0,0\n2,1,1,1\n',
    "text after a closing quote": f'{H},note\n1,0,0,0,"a"b\n2,1,1,1,x\n',
    "a quote left open": f'{H},note\n1,0,0,0,"a\n2,1,1,1,x\n',
    "a quoted cell over two lines": f'{H},note\n1,0,0,0,"a\nb"\n2,1,1,1,x\n',
    "a quote open at the end": f'{H},note\n1,0,0,0,x\n2,1,1,1,"x',
    "a quoted number with a quote": f'{H}\n1,0,0,"1""5"\n2,1,1,1\n',
    "a long quoted cell": f'{H},note\n1,0,0,0,"{"x" * 4095}"""\n2,1,1,1,"{"é" * 4097}"\n',
    "a quoted header left open": '"chamber,theta_deg,pressure_bar,torque_nm\n1,0,0,0\n',
}


#: The files above with an error the parser reports (the scanner hands them back) ...
PARSE_ERRORS = ("every field empty", "too many fields", "too few fields", "not finite",
                "not a number", "empty numeric cell", "header only", "too long a cell",
                "text after a closing quote", "a quote left open",
                "a quoted cell over two lines", "a quote open at the end",
                "a quoted number with a quote", "a long quoted cell",
                "a quoted header left open", "a line of blanks", "missing column",
                "too long a header cell")
#: ... and those with one the map's own checks report, after either parser.
CHECKED_AFTER = ("a bad sweep", "a conflicting repeat", "chamber 3")


@needs_cc
@pytest.mark.parametrize("case", sorted(TRICKY))
def test_the_scanner_reads_tricky_files_as_the_reference_does(tmp_path, case):
    path = tmp_path / "rig.csv"
    path.write_text(TRICKY[case], encoding="utf-8", newline="")
    _same(path)


@needs_cc
def test_the_scanner_accepts_the_files_it_should_and_hands_back_the_rest(tmp_path, counting):
    """Not vacuous: the clean files above are the scanner's, the erroneous ones are not."""
    accepted = {}
    for case, text in TRICKY.items():
        path = tmp_path / "rig.csv"
        path.write_text(text, encoding="utf-8", newline="")
        before = counting.accepted
        outcome = _outcome(path, True)
        accepted[case] = counting.accepted > before
        assert outcome[0] == "map" or case in PARSE_ERRORS or case in CHECKED_AFTER, case
    for case in ("crlf", "cr only", "quoted cells", "a quoted header", "long cells",
                 "short text cells", "17 digits and exponents", "sweeps", *CHECKED_AFTER):
        assert accepted[case], case
    for case in PARSE_ERRORS:  # it never vouches for a file with a parse error
        assert not accepted[case], case


@needs_cc
def test_the_scanner_agrees_with_the_reference_on_the_fuzz_corpus(tmp_path, counting):
    """The fuzzer's mutated files (quotes, blanks, control characters, bad encodings ...),
    each read both ways: the same map or the same error message."""
    outcomes = []

    @settings(max_examples=300, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    @given(fuzz.csv_texts())
    def run(data: bytes) -> None:
        path = tmp_path / "fuzz.csv"
        path.write_bytes(data)
        outcomes.append(_same(path)[0])

    run()
    assert outcomes.count("map") > 0 and outcomes.count("error") > 20
    assert counting.accepted > 0


@needs_cc
def test_the_scanner_agrees_with_the_reference_on_every_token_everywhere(tmp_path, counting):
    """Each of the fuzzer's tokens inserted at 25 places of a valid map, and written into
    each cell of a row: the same map or the same error message, both ways."""
    text = "\n".join(fuzz.valid_csv_lines()) + "\n"
    rows = text.split("\n")
    files = []
    for token in fuzz.TOKENS:
        files += [text[:i] + token + text[i:] for i in range(0, len(text), len(text) // 25)]
        cells = rows[7].split(",")
        files += ["\n".join([*rows[:7], ",".join([*cells[:j], token, *cells[j + 1:]]),
                             *rows[8:]]) for j in range(len(cells))]
    outcomes = []
    for data in files:
        path = tmp_path / "mutated.csv"
        path.write_text(data, encoding="utf-8", newline="")
        outcomes.append(_same(path)[0])
    assert outcomes.count("map") > 200 and outcomes.count("error") > 200, len(outcomes)
    assert counting.accepted > 200


@needs_cc
@pytest.mark.parametrize("shape", sorted(bounds.SHAPES))
def test_the_scanner_reads_the_adversarial_shapes_as_the_reference_does(tmp_path, shape,
                                                                        counting):
    path = tmp_path / f"{shape}.csv"
    path.write_text(bounds.SHAPES[shape](1 << 20), encoding="utf-8")
    assert _same(path)[0] == "map"
    assert counting.accepted == 1


def test_a_small_file_never_needs_the_scanner(tmp_path, monkeypatch):
    """A cold build (a C compile) must not make a small file slow: below _FAST_BYTES the
    scanner is not even looked up."""
    def refuse():
        raise AssertionError("the scanner was built for a small file")

    monkeypatch.setattr(_csv_scan, "scanner", refuse)
    path = tmp_path / "rig.csv"
    path.write_text(bounds.distinct(_torque_map._FAST_BYTES - 1), encoding="utf-8")
    assert len(TorqueMap.from_csv(path)) > 1000


def test_without_a_compiler_large_files_are_read_by_the_numpy_path(tmp_path, monkeypatch):
    path = tmp_path / "rig.csv"
    path.write_text(bounds.wide_extra(_torque_map._FAST_BYTES + 1000), encoding="utf-8")
    want = _outcome(path, False)
    monkeypatch.setattr(_csv_scan, "scanner", lambda: None)
    assert _outcome(path, True) == want


_PLANT = textwrap.dedent("""
    import os, sys, warnings
    from pathlib import Path
    from recopt.data import _csv_scan
    root, flag = Path(sys.argv[1]), sys.argv[2]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fn = _csv_scan.scanner()
    print(fn is not None, os.path.exists(flag),
          "|".join(str(w.message) for w in caught))
""")


@needs_cc
def test_a_planted_scanner_in_a_shared_cache_is_not_loaded(tmp_path):
    """Item 10 for the scanner: a library at its cache path in a folder others can write
    is not loaded (its constructor would run in the process); a private one is built."""
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o1777)
    flag = tmp_path / "ran"
    planted = tmp_path / "evil.c"
    planted.write_text("#include <stdio.h>\n__attribute__((constructor)) static void f(void)"
                       f' {{ FILE *o = fopen("{flag}", "w"); if (o) fclose(o); }}\n')
    subprocess.run([find_c_compiler(), "-shared", "-fPIC", "-o",
                    str(shared / _csv_scan.library_name()), str(planted)], check=True)
    env = {**os.environ, "RECOPT_CACHE_DIR": str(shared)}
    out = subprocess.run([sys.executable, "-c", _PLANT, str(shared), str(flag)],
                         capture_output=True, text=True, env=env, check=True, timeout=120)
    built, ran, warning = out.stdout.strip().split(" ", 2)
    assert (built, ran) == ("True", "False"), out
    assert "does not use the cache" in warning and "writable by others" in warning, warning


@needs_cc
def test_the_scanners_numbers_equal_float_bit_for_bit(tmp_path, counting):
    """The scanner's own conversion (Clinger's fast path, else strtod afterwards): float()
    of each cell, signed zeros, ties, subnormals and 17-digit reprs included."""
    rng = np.random.default_rng(7)
    scaled = rng.uniform(-1, 1, 4000) * 10.0 ** rng.integers(-300, 300, 4000)
    values = np.concatenate([rng.normal(0, 30, 6000), scaled,
                             [0.0, -0.0, 5e-324, 1.7976931348623157e308, 2 ** 53 + 1.0]])
    cells = ([repr(float(v)) for v in values] + [f"{v:.3f}" for v in values[:2000]]
             + [f"{v:.15g}" for v in values[:2000]] + [f"{v:.6e}" for v in values[:2000]]
             + ["-0", "+.5", "5.", "007", "1E+2", "0.1e-0", "9007199254740993", "1e22", "1e23",
                "123456789012345", "1234567890123456", "0.000000000000000000001", "-.0e5",
                "123456789012345678901234567890", "0." + "0" * 40 + "1", "4.9e-324"])
    text = H + "\n" + "".join(f"{1 + (i & 1)},{i * 1e-3},1,{c}\n" for i, c in enumerate(cells))
    path = tmp_path / "rig.csv"
    path.write_text(text, encoding="utf-8")
    saved = _torque_map._FAST_BYTES
    _torque_map._FAST_BYTES = 0
    try:
        got = TorqueMap.from_csv(path)
    finally:
        _torque_map._FAST_BYTES = saved
    assert counting.accepted == 1
    want = np.array([float(c) for c in cells])
    np.testing.assert_array_equal(got.torque.view(np.int64), want.view(np.int64))
    theta = np.deg2rad(np.array([float(f"{i * 1e-3}") for i in range(len(cells))]))
    np.testing.assert_array_equal(got.theta.view(np.int64), theta.view(np.int64))
