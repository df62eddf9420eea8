"""The file readers under fuzzing, on a small budget (``benchmarks/fuzz_inputs.py`` runs
20,000 files per reader): a valid object or the reader's own error, never anything else;
no CSV row lost; an accepted model evaluates and allocates safely."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

_spec = importlib.util.spec_from_file_location(
    "fuzz_inputs", Path(__file__).parents[1] / "benchmarks" / "fuzz_inputs.py")
fuzz = importlib.util.module_from_spec(_spec)
sys.modules["fuzz_inputs"] = fuzz
_spec.loader.exec_module(fuzz)


def test_the_csv_and_model_fuzzers_find_nothing():
    counts = fuzz.run_fuzzers(examples=150)
    for name in ("csv", "model"):
        assert sum(counts[name].values()) == 150
        assert set(counts[name]) <= {"accepted", "refused"}
        assert counts[name]["refused"] > 0 and counts[name]["accepted"] > 0, counts


def test_model_files_at_the_caps_load_and_past_them_are_refused():
    outcomes = {label: fuzz.load_cost(data, repeat=1)[2]
                for label, data in fuzz.cap_cases().items()}
    first, *rest = outcomes.values()
    assert first == "loaded"
    assert all(o.startswith("ModelFileError") for o in rest), outcomes


def test_the_fuzzers_own_checks_catch_a_lost_row(tmp_path):
    """The no-loss property can fail: a reader that drops a row would be caught."""
    text = "\n".join(fuzz.valid_csv_lines()) + "\n"
    assert fuzz.check_csv(text.encode()) == "accepted"
    original = fuzz.TorqueMap.from_csv
    try:
        fuzz.TorqueMap.from_csv = classmethod(  # a reader that silently drops a row
            lambda cls, p: fuzz.TorqueMap(*_drop_last(original(p))))
        try:
            fuzz.check_csv(text.encode())
        except AssertionError:
            return
        raise AssertionError("a lost row went unnoticed")
    finally:
        fuzz.TorqueMap.from_csv = original


def _drop_last(tm):
    return (tm.chamber[:-1], tm.theta[:-1], tm.pressure[:-1], tm.torque[:-1])
