"""Fuzzing the file readers, and the cost of loading a model file at and past its caps.

    python benchmarks/fuzz_inputs.py                 # 20,000 CSV and 20,000 model files
    python benchmarks/fuzz_inputs.py --examples 200  # what the test suite runs, seconds

Two property-based fuzzers (hypothesis) mutate valid files: torque-map CSVs (stray and
unbalanced quotes, extra and missing delimiters, tricky number spellings, control and
non-ASCII characters, blank and empty rows, other line endings, NUL bytes, truncation)
and model files (any field replaced by any JSON value, fields removed or added, raw bytes
changed). The properties: a reader returns a valid object or raises its own error
(``TorqueMapError``, ``ModelFileError``), never anything else; a CSV it accepts lost no
row; a model it accepts evaluates to finite numbers on its whole valid range and gives
in-box pressures. The full run writes ``benchmarks/results/fuzz.md`` with the counts and
the load costs at the caps (time and peak Python memory, tracemalloc).
"""

from __future__ import annotations

import argparse
import collections
import json
import re
import sys
import tempfile
import time
import tracemalloc
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import recopt
from recopt import ModelFileError, RECModel, TorqueMap, TorqueMapError
from recopt._atomic import write_text

T = TypeVar("T")
HEADER = "chamber,theta_deg,pressure_bar,torque_nm,sweep,note"
_TMP = Path(tempfile.mkdtemp(prefix="recopt-fuzz-"))


# -- torque-map CSVs ----------------------------------------------------------------------------
def valid_csv_lines() -> list[str]:
    """A small valid map: 2 chambers × 7 angles × 3 pressures."""
    lines = [HEADER]
    for c in (1, 2):
        for th in range(0, 31, 5):
            for p in (0, 3, 6):
                lines.append(f"{c},{th},{p},{0.8 * p + 0.05 * th + 0.1 * c:.3f},up,rig A")
    return lines


TOKENS = ['"', '""', ",", ",,", "\n", "\r", "\r\n", "\t", " ", "\x00", "\x1f", "\ufeff",
          "1_000", "１", "٣", "inf", "-inf", "nan", "NaN", "1e999", "-1e-999", "0x1f", "+",
          "-", ".", "1.", ".5", "1e5", "1E-3", "--1", "1..2", "é", "Ω", "\u2028", "\x85",
          "up", "down", "UP", "sideways", "3", "0", "-0", "2", "1", "  2  "]


@st.composite
def csv_texts(draw: st.DrawFn) -> bytes:
    """A valid CSV with a few mutations applied, as bytes (sometimes not UTF-8)."""
    lines = valid_csv_lines()
    text = "\n".join(lines) + "\n"
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["insert", "replace_cell", "delete", "line", "truncate"]))
        if kind == "insert":
            i = draw(st.integers(0, len(text)))
            text = text[:i] + draw(st.sampled_from(TOKENS)) + text[i:]
        elif kind == "replace_cell":
            rows = text.split("\n")
            r = draw(st.integers(0, len(rows) - 1))
            cells = rows[r].split(",")
            j = draw(st.integers(0, max(0, len(cells) - 1)))
            cells[j] = draw(st.one_of(st.sampled_from(TOKENS), st.text(max_size=6)))
            rows[r] = ",".join(cells)
            text = "\n".join(rows)
        elif kind == "delete":
            i = draw(st.integers(0, max(0, len(text) - 1)))
            text = text[:i] + text[i + draw(st.integers(1, 3)):]
        elif kind == "line":
            rows = text.split("\n")
            r = draw(st.integers(1, len(rows)))
            rows.insert(r, draw(st.sampled_from(["", ",,,,,", " ", "1,5,3,2.0,down,x,y",
                                                 '"', "1,5"])))
            text = "\n".join(rows)
        else:
            text = text[: draw(st.integers(0, len(text)))]
    encoding = draw(st.sampled_from(["utf-8", "utf-8", "utf-8", "utf-8-sig", "latin-1",
                                     "utf-16"]))
    return text.encode(encoding, errors="replace")


def _read(data: bytes, name: str, reader: Callable[[Path], T],
          error: type[Exception]) -> T | None:
    """``reader`` on a file holding ``data``; None if it refused it with ``error``."""
    path = _TMP / name
    path.write_bytes(data)
    try:
        return reader(path)
    except error as e:
        assert str(path) in str(e), e  # every error names the file
        return None


def check_csv(data: bytes) -> str:
    """Load ``data`` as a CSV; 'accepted' or 'refused', or raise what breaks a property."""
    tm = _read(data, "fuzz.csv", TorqueMap.from_csv, TorqueMapError)
    if tm is None:
        return "refused"
    text = data.decode("utf-8-sig")
    lines = re.split(r"\r\n|\r|\n", text)
    if lines and lines[-1] == "":
        lines.pop()
    records = [line for line in lines[1:] if line != ""]
    assert len(tm) == len(records), (len(tm), len(records))  # no row lost, none invented
    for col in (tm.theta, tm.pressure, tm.torque):
        assert np.all(np.isfinite(col))
    return "accepted"


# -- model files --------------------------------------------------------------------------------
def valid_model_doc() -> dict:
    from recopt.model._schema import model_to_dict

    tm = recopt.TorqueMap.from_csv(_write_csv())
    return json.loads(json.dumps(model_to_dict(recopt.fit(tm))))


def _write_csv() -> Path:
    path = _TMP / "valid.csv"
    path.write_text("\n".join(valid_csv_lines()) + "\n", encoding="utf-8")
    return path


_DOC = None


def _base_doc() -> dict:
    global _DOC
    if _DOC is None:
        _DOC = valid_model_doc()
    return json.loads(json.dumps(_DOC))


JSON_VALUES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30),
              st.floats(allow_nan=False, allow_infinity=False),
              st.sampled_from([1e-300, 1e300, -1e300, 0.0, -0.0, 1e12, 5e-324]),
              st.text(max_size=20),
              st.sampled_from(["*/", "#include", "rad", "deg", "once", "paper", "clamp",
                               "recopt.RECModel", "x" * 5000])),
    lambda inner: st.one_of(st.lists(inner, max_size=30),
                            st.dictionaries(st.text(max_size=8), inner, max_size=5)),
    max_leaves=40)


def _paths(doc: object, prefix: tuple = ()) -> list[tuple]:
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:8]):
            out += _paths(v, (*prefix, i))
    return out


@st.composite
def model_files(draw: st.DrawFn) -> bytes:
    """A valid model file with structural or byte-level mutations."""
    doc = _base_doc()
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(doc) if p]
        path = draw(st.sampled_from(paths))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        action = draw(st.sampled_from(["set", "set", "delete", "add"]))
        if action == "set":
            parent[path[-1]] = draw(JSON_VALUES)
        elif action == "delete" and isinstance(parent, dict):
            parent.pop(path[-1], None)
        elif isinstance(parent, dict):
            parent[draw(st.text(max_size=8))] = draw(JSON_VALUES)
    data = bytearray(json.dumps(doc).encode("utf-8"))
    if draw(st.booleans()):
        for _ in range(draw(st.integers(1, 3))):
            i = draw(st.integers(0, len(data) - 1))
            data[i] = draw(st.integers(0, 255))
    return bytes(data)


def check_model(data: bytes) -> str:
    """Load ``data`` as a model file; 'accepted' or 'refused', or break a property."""
    model = _read(data, "fuzz.json", RECModel.load, ModelFileError)
    if model is None:
        return "refused"
    lo, hi = model.theta_range
    th = np.linspace(lo, hi, 33)
    E, r = model.matrices(th)
    assert np.all(np.isfinite(E)) and np.all(np.isfinite(r))
    assert np.max(np.abs(E)) <= 1e12 and np.max(np.abs(r)) <= 1e12
    with warnings.catch_warnings():  # a box beyond the file's fitted pressures warns
        warnings.simplefilter("ignore", recopt.RecoptWarning)
        alloc = _allocator(model)
    res = alloc.allocate(0.5 * (lo + hi), 1.0, 10.0)
    assert 0.4 <= res.p1 <= 6.0 and 0.4 <= res.p2 <= 6.0
    return "accepted"


def _allocator(model: RECModel) -> recopt.Allocator:
    return recopt.Allocator(model, method="inverse_clip")  # no JIT: cheap to build per file


def run_fuzzers(examples: int, seed: int = 0) -> dict[str, collections.Counter[str]]:
    """Run both fuzzers for ``examples`` files each; outcome counts per reader."""
    out: dict[str, collections.Counter[str]] = {}
    common = settings(max_examples=examples, deadline=None, derandomize=True,
                      database=None, suppress_health_check=list(HealthCheck))
    for name, strategy, check in (("csv", csv_texts(), check_csv),
                                  ("model", model_files(), check_model)):
        out[name] = _fuzz(common, strategy, check)
    return out


def _fuzz(common: settings, strategy: st.SearchStrategy[bytes],
          check: object) -> collections.Counter[str]:
    counts: collections.Counter[str] = collections.Counter()

    @common
    @given(strategy)
    def run(data: bytes) -> None:
        counts[check(data)] += 1  # type: ignore[operator]

    run()
    return counts


# -- load cost at and past the caps -------------------------------------------------------------
def file_at_the_caps() -> bytes:
    """A model file as large as the reader accepts: every cap reached at once."""
    from recopt.model import MAX_COEFFICIENTS, MAX_FILE_BYTES
    from recopt.model._schema import MAX_DEPTH, MAX_LIST_ITEMS, MAX_STRING_CHARS

    doc = _base_doc()
    rng = np.random.default_rng(1)
    for c in ("1", "2"):
        doc["chambers"][c]["alpha"] = list(1.0 + 0.01 * rng.standard_normal(MAX_COEFFICIENTS))
        doc["chambers"][c]["beta"] = list(0.01 * rng.standard_normal(MAX_COEFFICIENTS))
    deep: object = 1.0
    for _ in range(MAX_DEPTH - 2):
        deep = [deep]
    doc["metadata"] = {"deep": deep, "numbers": [float(v) for v in rng.random(MAX_LIST_ITEMS)]}
    i = 0
    while len(json.dumps(doc)) < MAX_FILE_BYTES - 2 * MAX_STRING_CHARS:
        doc["metadata"][f"s{i}"] = "x" * MAX_STRING_CHARS
        i += 1
    data = json.dumps(doc).encode("utf-8")
    assert len(data) <= MAX_FILE_BYTES
    return data


def load_cost(data: bytes, repeat: int = 5) -> tuple[float, float, str]:
    """(median seconds, peak MiB of Python allocations, outcome) of RECModel.load."""
    path = _TMP / "cost.json"
    path.write_bytes(data)
    times, outcome = [], "loaded"
    for _ in range(repeat):
        t0 = time.perf_counter()
        try:
            RECModel.load(path)
        except ModelFileError as e:
            outcome = f"ModelFileError ({str(e).split(': ', 1)[1][:60]}...)"
        times.append(time.perf_counter() - t0)
    tracemalloc.start()
    try:
        RECModel.load(path)
    except ModelFileError:
        pass
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    return float(np.median(times)), peak, outcome


def cap_cases() -> dict[str, bytes]:
    at_caps = file_at_the_caps()
    doc = _base_doc()
    doc["chambers"]["1"]["beta"] = [0.0] * 5000
    return {
        "at every cap (1 MiB, degree 20, depth 12, 4096-char strings)": at_caps,
        "2 MiB file": at_caps + b" " * (1 << 20),
        "5000 coefficients (degree 4999)": json.dumps(doc).encode(),
        "nested 100,000 deep": b'{"a": ' + b"[" * 100_000 + b"]" * 100_000 + b"}",
        "a 1,000,000-digit integer": b'{"version": ' + b"9" * 1_000_000 + b"}",
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--examples", type=int, default=20_000,
                        help="files per fuzzer (default: %(default)s)")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    counts = run_fuzzers(args.examples)
    fuzz_s = time.perf_counter() - t0
    lines = ["| reader | files | accepted | refused with its own error | anything else |",
             "|---|---:|---:|---:|---:|"]
    for name, c in counts.items():
        lines.append(f"| {'TorqueMap.from_csv' if name == 'csv' else 'RECModel.load'} | "
                     f"{sum(c.values())} | {c['accepted']} | {c['refused']} | 0 |")
    lines += ["", f"Fuzzing took {fuzz_s:.0f} s.", "",
              "| model file | load time (median of 5) | peak Python memory | outcome |",
              "|---|---:|---:|---|"]
    for label, data in cap_cases().items():
        secs, peak, outcome = load_cost(data)
        lines.append(f"| {label} | {secs * 1e3:.1f} ms | {peak:.1f} MiB | {outcome} |")
    from recopt.bench import machine_info

    m = machine_info()
    lines += ["", f"Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}; "
              f"{m['date']}."]
    text = "\n".join(lines)
    print(text)
    if args.examples >= 10_000:
        args.out.mkdir(parents=True, exist_ok=True)
        write_text(args.out / "fuzz.md", "# Fuzzing the file readers\n\n" + text + "\n",
                   encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
