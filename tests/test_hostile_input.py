"""Untrusted files and degenerate settings: the adversarial findings, one regression each.

Each test here failed on the code before the security and reliability work: a model file
that ran code, a stray quote that dropped rows, model files that exhausted memory, raw
exceptions, fits that should have warned, degenerate weights, silent solver failures.
"""

from __future__ import annotations

import copy
import json
import math
import os
import pickle
import subprocess
import time
import warnings

import numpy as np
import pytest

import recopt
from recopt import (
    Allocator,
    FitWarning,
    ModelError,
    ModelFileError,
    RECModel,
    Status,
    TorqueMap,
    TorqueMapError,
)
from recopt.allocation import METHODS, qp_backends
from recopt.bench import demand_set, turning_point_model
from recopt.codegen import find_c_compiler
from recopt.model import MAX_COEFFICIENTS

needs_cc = pytest.mark.skipif(find_c_compiler() is None, reason="no C compiler on PATH")
HEADER = "chamber,theta_deg,pressure_bar,torque_nm,sweep,note\n"


def _doc(model: RECModel) -> dict:
    from recopt.model._schema import model_to_dict

    return json.loads(json.dumps(model_to_dict(model)))


def _write_model(tmp_path, doc, name="m.json"):
    path = tmp_path / name
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


# -- 1. a model file cannot run code ------------------------------------------------------------
HOSTILE = [
    '*/ __attribute__((constructor)) static void pwn(void) { system("touch PWNED"); } /*',
    "x\n#include <stdlib.h>\n#define recopt_allocate exit",
    "nul\x00byte */",
    "non-ASCII: Ω ≤ é ??/ \\ trigraph and splice",
    "A" * 1_000_000,
]


@pytest.mark.parametrize("text", HOSTILE, ids=["constructor", "preprocessor", "nul",
                                               "non-ascii", "1MB"])
def test_hostile_metadata_never_reaches_the_generated_code(model, text):
    from recopt.codegen import generate_c

    hostile = model.with_passive(model.passive)
    hostile.metadata = {**model.metadata, "source": text, "fit_date": text}
    header, source = generate_c(Allocator(hostile), prefix="rec")
    benign_header, benign_source = generate_c(Allocator(model), prefix="rec")
    for out, ref in ((header, benign_header), (source, benign_source)):
        # outside its comments the code is the benign code, to the character
        assert _code_only(out) == _code_only(ref)
        assert out.count("*/") == ref.count("*/") and out.count("\n") == ref.count("\n")
        assert out.isascii() and "\x00" not in out
        assert len(out) < len(ref) + 400  # the 1 MB string is cut to 100 characters


def _code_only(c_source: str) -> str:
    import re

    return re.sub(r"/\*.*?\*/", "", c_source, flags=re.DOTALL)


@needs_cc
def test_a_hostile_model_file_builds_without_running_anything(model, tmp_path, monkeypatch):
    """The exploit end to end: the file, loaded, built as ``compiled`` and exported."""
    doc = _doc(model)
    doc["metadata"]["source"] = HOSTILE[0]
    path = _write_model(tmp_path, doc)
    monkeypatch.chdir(tmp_path)
    loaded = RECModel.load(path)
    alloc = Allocator(loaded, method="compiled", options={"cache_dir": tmp_path / "cache"})
    assert alloc.allocate(0.3, 1.0, 20.0).status == Status.FEASIBLE
    assert subprocess.run(["recopt", "export-c", str(path), "--out", str(tmp_path / "c")],
                          capture_output=True, check=False).returncode == 0
    assert not (tmp_path / "PWNED").exists()
    assert "system(" not in (tmp_path / "c" / "recopt.c").read_text()


@needs_cc
def test_the_compiled_library_cache_key_is_stable_and_covers_the_settings(model, tmp_path):
    from recopt.codegen import compile_library

    a = compile_library(Allocator(model), cache_dir=tmp_path)
    b = compile_library(Allocator(model), cache_dir=tmp_path)
    c = compile_library(Allocator(model, p_max=5.0), cache_dir=tmp_path)
    assert a.path == b.path != c.path


# -- 2. bounded model files -------------------------------------------------------------------
@pytest.mark.parametrize("n", [15, 20, MAX_COEFFICIENTS])
def test_model_files_up_to_the_degree_cap_load_and_allocate(model, tmp_path, n):
    doc = _doc(model)
    rng = np.random.default_rng(n)
    for c in ("1", "2"):
        doc["chambers"][c]["alpha"] = list(rng.uniform(-0.1, 0.1, n) + np.eye(n)[0])
        doc["chambers"][c]["beta"] = list(rng.uniform(-0.1, 0.1, n))
    loaded = RECModel.load(_write_model(tmp_path, doc))
    assert loaded.alpha_degree == n - 1
    res = Allocator(loaded).allocate(0.3, 0.0, 10.0)
    assert 0.4 <= res.p1 <= 6.0 and 0.4 <= res.p2 <= 6.0


@pytest.mark.parametrize("n", [MAX_COEFFICIENTS + 1, 50, 5000])
def test_model_files_beyond_the_degree_cap_are_refused_quickly(model, tmp_path, n):
    doc = _doc(model)
    doc["chambers"]["1"]["beta"] = [0.0] * n
    path = _write_model(tmp_path, doc)
    t0 = time.perf_counter()
    with pytest.raises(ModelFileError, match=rf"field 'chambers.1.beta' must be a list of 1 to "
                       rf"{MAX_COEFFICIENTS} finite numbers, got a list of {n}"):
        RECModel.load(path)
    assert time.perf_counter() - t0 < 5.0  # generous; the benchmark measures ≈ 1 ms


def test_the_tables_agree_with_casadis_expressions_at_the_cap():
    """The O(degree) tables equal CasADi's symbolic E and r (evaluated, not expanded)."""
    rng = np.random.default_rng(4)
    n = MAX_COEFFICIENTS
    for passive in ("once", "paper"):
        m = RECModel(*(rng.uniform(-1, 1, n) for _ in range(4)), (0.0, 0.8), center=0.4,
                     scale=0.4, passive=passive)
        th = np.linspace(0.0, 0.8, 41)
        E, r = m.matrices(th)
        for i, t in enumerate(th):
            Ec, rc = (np.asarray(v, float) for v in m.functions["matrices"](t))
            np.testing.assert_allclose(E[i], Ec, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(r[i], rc.ravel(), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(
    ("mutate", "expected"),
    [
        (lambda d: d["angle_scaling"].update(scale_rad=1e-300),
         "does not evaluate on its own valid range: E11 (dtau/dp1) can reach inf"),
        (lambda d: d["chambers"]["2"].update(beta=[1e300, 1e300]),
         "r1 (torque at 0 bar) can reach 1e+300"),
        (lambda d: d["units"].update(theta="deg"), "field 'units.theta' is 'deg', expected "
         "'rad'"),
        (lambda d: d["units"].update(pressure="kPa"), "field 'units.pressure' is 'kPa'"),
        (lambda d: d.update(version=True), "model file version True is not supported"),
        (lambda d: d.update(version=1.0), "model file version 1.0 is not supported"),
        (lambda d: d.update(extra=1), "unknown field(s) ['extra']"),
        (lambda d: d["chambers"]["1"].update(gamma=[1.0]), "field 'chambers.1' has unknown "
         "field(s) ['gamma']"),
        (lambda d: d["metadata"].update(note="x" * 5000), "field 'metadata.note' is a string "
         "of 5000 characters; at most 4096"),
        (lambda d: d["metadata"].update(items=list(range(2000))), "field 'metadata.items' is a "
         "list of 2000 items"),
    ],
)
def test_the_model_validator_refuses_models_that_cannot_be_evaluated(model, tmp_path, mutate,
                                                                    expected):
    doc = _doc(model)
    mutate(doc)
    with pytest.raises(ModelFileError) as e:
        RECModel.load(_write_model(tmp_path, doc))
    assert expected in str(e.value)


@pytest.mark.parametrize(
    ("raw", "expected"),
    [
        (lambda t: t.replace('"version": 1', '"version": ' + "9" * 400),
         "integer of 400 digits (at most 20"),
        (lambda t: t.replace('"metadata": {', '"metadata": {"big": 1e400, '),
         "number '1e400' overflows a float"),
        (lambda t: t[:-2] + ', "deep": ' + "[" * 10_000 + "]" * 10_000 + "}",
         "JSON nested too deeply"),
        (lambda t: t.replace('"metadata": {', '"metadata": {"deep": ' + "[" * 20 + "]" * 20
                             + ", "), "is nested deeper than 12 levels"),
        (lambda t: t + " " * (1 << 20), "larger than 1048576 bytes"),
    ],
)
def test_hostile_json_gives_model_file_errors(model, tmp_path, raw, expected):
    text = json.dumps(_doc(model))
    path = tmp_path / "m.json"
    path.write_text(raw(text), encoding="utf-8")
    with pytest.raises(ModelFileError) as e:
        RECModel.load(path)
    assert expected in str(e.value)


@pytest.mark.parametrize("encoding", ["latin-1", "cp1252", "utf-16"])
def test_model_files_in_other_encodings_give_model_file_errors(model, tmp_path, encoding):
    doc = _doc(model)
    doc["metadata"]["source"] = "Prüfstand"
    path = tmp_path / "m.json"
    path.write_bytes(json.dumps(doc, ensure_ascii=False).encode(encoding))
    with pytest.raises(ModelFileError, match="not UTF-8 text"):
        RECModel.load(path)


def test_a_metadata_value_that_loads_can_be_saved(model, tmp_path):
    doc = _doc(model)
    doc["metadata"]["nested"] = {"a": [1, 2.5, "x", None, True]}
    loaded = RECModel.load(_write_model(tmp_path, doc))
    again = RECModel.load(loaded.save(tmp_path / "again.json"))
    assert again == loaded and again.metadata["nested"] == doc["metadata"]["nested"]


# -- 3. CSV: no silent loss ---------------------------------------------------------------------
def _map_rows(n_angles: int = 19) -> list[str]:
    rows = []
    for c in (1, 2):
        for j, th in enumerate(np.linspace(0, 45, n_angles)):
            for p in range(7):
                for sweep in ("up", "down"):
                    rows.append(f"{c},{th:g},{p},{1.5 * p + 0.1 * j + 0.01 * c},{sweep},ok")
    return rows


def _csv(tmp_path, text, name="rig.csv", encoding="utf-8"):
    path = tmp_path / name
    path.write_bytes(text.encode(encoding) if isinstance(text, str) else text)
    return path


def test_a_stray_quote_is_an_error_naming_its_line(tmp_path):
    rows = _map_rows()
    assert len(rows) == 532
    rows[399] = rows[399].replace(",ok", ',"ok')
    with pytest.raises(TorqueMapError) as e:
        TorqueMap.from_csv(_csv(tmp_path, HEADER + "\n".join(rows) + "\n"))
    assert "rig.csv, line 401: malformed CSV (unexpected end of data)" in str(e.value)
    # closed again further down: the glued cell spans lines
    rows[449] = rows[449].replace(",ok", ',ok"')
    with pytest.raises(TorqueMapError) as e:
        TorqueMap.from_csv(_csv(tmp_path, HEADER + "\n".join(rows) + "\n"))
    assert "rig.csv, lines 401-451, field 6: a quoted cell spans 51 lines" in str(e.value)


def test_every_row_of_a_valid_file_is_loaded(tmp_path):
    rows = _map_rows()
    rows[10] = rows[10].replace(",ok", ',"quoted, with a comma"')
    tm = TorqueMap.from_csv(_csv(tmp_path, HEADER + "\n".join(rows) + "\n\n"))
    assert len(tm) == 532 and tm.extra["note"][10] == "quoted, with a comma"


@pytest.mark.parametrize(
    ("cell", "expected"),
    [
        ("1_000", "value '1_000' is not a number"),
        ("1_0.5", "value '1_0.5' is not a number"),
        ("\uff11.5", "value '１.5' is not a number"),
        ("\x1f1.17", "value '\\x1f1.17' is not a number"),
        ("0x10", "value '0x10' is not a number"),
        ("Infinity", "value 'Infinity' is not a number"),
        ("1e999", "value '1e999' is not finite"),
    ],
)
def test_csv_numbers_follow_a_strict_grammar(tmp_path, cell, expected):
    rows = _map_rows()
    parts = rows[2].split(",")
    parts[3] = cell
    rows[2] = ",".join(parts)
    with pytest.raises(TorqueMapError) as e:
        TorqueMap.from_csv(_csv(tmp_path, HEADER + "\n".join(rows) + "\n"))
    assert f"rig.csv, line 4 (data row 3), column 'torque_nm': {expected}" in str(e.value)


@pytest.mark.parametrize(
    ("make", "expected"),
    [
        (lambda t: t.encode("latin-1"), "rig.csv, line 2, byte 17 of the line: byte 0xfc is "
         "not valid UTF-8 (the file is probably Latin-1 or Windows-1252)"),
        (lambda t: t.encode("cp1252"), "byte 0xfc is not valid UTF-8"),
        (lambda t: t.encode("utf-16"), "the file is UTF-16"),
        (lambda t: t.encode("utf-16-le"), "the file contains NUL bytes"),
        (lambda t: b"\xef\xbb\xbf" + t.encode("utf-8"), None),  # UTF-8 with a BOM is fine
    ],
)
def test_csv_encodings(tmp_path, make, expected):
    rows = _map_rows()
    rows[0] = rows[0].replace(",ok", ",Prüfstand")
    path = _csv(tmp_path, make(HEADER + "\n".join(rows) + "\n"))
    if expected is None:
        assert len(TorqueMap.from_csv(path)) == 532
        return
    with pytest.raises(TorqueMapError) as e:
        TorqueMap.from_csv(path)
    assert expected in str(e.value)


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (lambda rows: rows.insert(5, ",,,,,"), "rig.csv, line 7 (data row 6): every field is "
         "empty"),
        (lambda rows: rows.__setitem__(3, rows[3].replace(",ok", "," + "x" * 200_000)),
         "rig.csv, line 5: a cell of more than 4096 characters"),
        (lambda rows: rows.__setitem__(3, rows[3].replace(",ok", "," + "x" * 5000)),
         "rig.csv, line 5, field 6: a cell of 5000 characters; at most 4096"),
        (lambda rows: rows.__setitem__(3, rows[3].replace(",ok", ',"a"b')),
         "rig.csv, line 5: malformed CSV (',' expected after '\"')"),
    ],
)
def test_csv_anomalies_name_file_and_line(tmp_path, edit, expected):
    rows = _map_rows()
    edit(rows)
    with pytest.raises(TorqueMapError) as e:
        TorqueMap.from_csv(_csv(tmp_path, HEADER + "\n".join(rows) + "\n"))
    assert expected in str(e.value)


def test_a_csv_over_the_size_limit_is_refused_before_parsing(tmp_path, monkeypatch):
    from recopt.data import _torque_map

    monkeypatch.setattr(_torque_map, "MAX_CSV_BYTES", 1000)
    with pytest.raises(TorqueMapError, match="larger than 1000 bytes, the limit"):
        TorqueMap.from_csv(_csv(tmp_path, HEADER + "\n".join(_map_rows()) + "\n"))


# -- 4. fits that should warn, and fits that must refuse ---------------------------------------
def _grid_map(torque, theta_deg=None, pressure=None) -> TorqueMap:
    th = np.deg2rad(np.arange(0, 45.01, 2.5)) if theta_deg is None else np.deg2rad(theta_deg)
    p = np.arange(7.0) if pressure is None else pressure
    T, P = (a.ravel() for a in np.meshgrid(th, p, indexing="ij"))
    chamber = np.repeat([1, 2], T.size)
    tt, pp = np.tile(T, 2), np.tile(P, 2)
    return TorqueMap(chamber, tt, pp, torque(chamber, tt, pp), source="rig.csv")


def _good(c, t, p):
    return (2.0 + 0.5 * t) * p + 1.0 - t + 0.1 * c


def test_a_good_map_fits_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        recopt.fit(_grid_map(_good))


def test_a_constant_map_is_refused():
    with pytest.raises(TorqueMapError, match=r"rig.csv: every torque of chamber 1 is 3.0 N·m; "
                       r"a constant cannot be a torque map"):
        recopt.fit(_grid_map(lambda c, t, p: np.full(t.shape, 3.0)))


def _fit_warnings(tm: TorqueMap, **kwargs) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        recopt.fit(tm, **kwargs)
    assert all(issubclass(w.category, FitWarning) for w in caught)
    return [str(w.message) for w in caught]


def test_a_low_r2_warns():
    rng = np.random.default_rng(0)
    messages = _fit_warnings(_grid_map(lambda c, t, p: rng.normal(0, 1, t.shape)))
    for c in (1, 2):
        assert any(f"rig.csv: chamber {c} fits poorly, R² = 0.0" in m for m in messages)


def test_an_absurd_value_is_refused_and_an_outlier_warns():
    def spike(size):
        def torque(c, t, p):
            y = _good(c, t, p)
            y[17] += size
            return y
        return torque

    with pytest.raises(TorqueMapError, match=r"data row 18 has a torque of 1.3e\+16 N·m, beyond "
                       r"100000 N·m; this cannot be a torque map"):
        recopt.fit(_grid_map(spike(1.3e16)))
    messages = _fit_warnings(_grid_map(spike(5.0)), alpha_degree=1, beta_degree=1)
    assert len(messages) == 1
    # the spike is 5.0 N·m: the plain fit absorbed 0.1 N·m of it (residual 4.9), the robust
    # fit (the default) is not bent by it and reports it whole
    assert messages[0].startswith("rig.csv: chamber 1 has 1 outlier(s) beyond 8 robust "
                                  "standard deviations; the worst at 5 deg, 3 bar, residual 5 N·m")
    assert "the robust fit down-weighted it" in messages[0]
    plain = _fit_warnings(_grid_map(spike(5.0)), alpha_degree=1, beta_degree=1, robust=False)
    assert plain[0].startswith("rig.csv: chamber 1 has 1 outlier(s) beyond 8 robust "
                               "standard deviations; the worst at 5 deg, 3 bar, residual 4.9")


def test_suspected_unit_mistakes_are_refused_with_the_fix_unless_overridden():
    radians = _grid_map(_good, theta_deg=np.linspace(0, 0.785, 19))
    with pytest.raises(TorqueMapError, match=r"rig.csv: the angles span only 0.785 deg, under "
                       r"6.28 deg: that looks like radians written into the theta_deg column "
                       r"\(0.785 rad would be 45 deg\). Write theta_deg in degrees"):
        recopt.fit(radians)
    kpa = _grid_map(lambda c, t, p: _good(c, t, p / 100), pressure=np.arange(7) * 100.0)
    with pytest.raises(TorqueMapError, match=r"rig.csv: pressures reach 600 bar \(data row "
                       r"\d+\), beyond the 16 bar of any pneumatic actuator: in kPa that would "
                       r"be 6 bar, in psi 41.4 bar. Write pressure_bar in bar \(kPa ÷ 100"):
        recopt.fit(kpa)
    wide = _grid_map(_good, theta_deg=np.linspace(-100, 100, 19))
    with pytest.raises(TorqueMapError, match=r"the angles span 200 deg, over 180 deg, more than "
                       r"an antagonistic joint's range: were degrees given where radians"):
        recopt.fit(wide)
    for tm in (radians, kpa, wide):  # the rare real case: the override fits it
        assert recopt.fit(tm, check_semantics=False).fit_report is not None
    with pytest.raises(TorqueMapError, match=r"the angles span 2578.31 deg, more than a full "
                       r"turn"):  # no override for what no actuator can be
        recopt.fit(_grid_map(_good, theta_deg=np.rad2deg(np.arange(0, 45.01, 2.5))),
                   check_semantics=False)


def test_ill_conditioning_warns():
    # angles crowded at one end: a degree-14 polynomial in x is then nearly degenerate
    th = 45.0 * np.linspace(0, 1, 30) ** 6  # condition number ≈ 4.6e10
    messages = _fit_warnings(_grid_map(_good, theta_deg=th), alpha_degree=14, beta_degree=14)
    assert any("chamber 1: the design matrix is ill-conditioned (condition number" in m
               for m in messages)


def test_disjoint_chamber_ranges_are_named():
    tm = TorqueMap(np.repeat([1, 2], 14), np.deg2rad(np.r_[np.repeat([0, 5], 7),
                                                            np.repeat([20, 25], 7)]),
                   np.tile(np.arange(7.0), 4), np.arange(28.0), source="rig.csv")
    with pytest.raises(TorqueMapError, match=r"rig.csv: chamber 1 covers 0..5 deg and chamber 2 "
                       r"20..25 deg; a model needs an angle range both chambers"):
        recopt.fit(tm)


def test_fit_reports_are_nan_free(model):
    for ch in model.fit_report.chambers:
        values = [ch.rmse, ch.max_error, ch.r2, ch.condition_scaled, *ch.alpha_stderr,
                  *ch.beta_stderr]
        assert all(math.isfinite(v) for v in values)
    with pytest.raises(TorqueMapError, match=r"chamber 1 has 8 averaged captures for 8 "
                       r"coefficients; a fit with an error estimate needs more captures"):
        recopt.fit(_grid_map(_good, pressure=np.array([0.0, 6.0]),
                             theta_deg=np.array([0.0, 15.0, 30.0, 45.0])),
                   alpha_degree=3, beta_degree=3)


# -- 5. degenerate weights: one definition everywhere -------------------------------------------
@pytest.mark.parametrize("weights", [(1e-100, 1.0), (1.0, 1e-100), (1e-10, 1.0), (0.0, 1.0)])
def test_negligible_weights_count_as_zero(model, weights):
    a = Allocator(model, weights=weights)
    assert a.settings.weights == tuple(0.0 if w < 1e-9 * max(weights) else w for w in weights)


@needs_cc
@pytest.mark.parametrize("weights", [(1e-100, 1.0), (1.0, 1e-100)])
def test_degenerate_weights_agree_in_python_numba_and_c(model, tmp_path, weights):
    th, tq, kk, _ = demand_set(turning_point_model(model), 10_000, seed=5)
    py = Allocator(model, weights=weights).allocate_batch(th, tq, kk)
    c = Allocator(model, method="compiled", weights=weights,
                  options={"cache_dir": tmp_path}).allocate_batch(th, tq, kk)
    np.testing.assert_array_equal(py.status, c.status)
    np.testing.assert_allclose(py.p1, c.p1, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(py.p2, c.p2, rtol=1e-12, atol=1e-12)
    assert np.mean(py.status == Status.SINGULAR) > 0.1  # the optimum is not unique there


@pytest.mark.parametrize("method", ["exact", "osqp"])
def test_saturated_always_names_an_active_bound(model, method):
    """SATURATED means a bound stops the demand: never with both chambers FREE."""
    th, tq, kk, _ = demand_set(model, 600, seed=6)
    a = Allocator(model, method=method, weights=(1e-12, 1.0))
    for i in range(th.size):
        r = a.allocate(th[i], tq[i], kk[i])
        if r.status == Status.SATURATED:
            assert (r.bound1, r.bound2) != (recopt.Bound.FREE, recopt.Bound.FREE), i


# -- 6. solver failures are FAILED, never raised, never SATURATED ------------------------------
@pytest.mark.parametrize("method", qp_backends())
def test_a_throwing_backend_gives_failed_and_the_fallback(model, method, monkeypatch):
    a = Allocator(model, method=method, on_invalid="hold")

    def boom(*args):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(a.backend, "pressures", boom)
    r = a.allocate(0.3, 1.0, 20.0)
    assert r.status == Status.FAILED and (r.p1, r.p2) == (0.4, 0.4)
    r = a.allocate(0.3, 1.0, 20.0, p_prev=(2.0, 3.0))
    assert r.status == Status.FAILED and (r.p1, r.p2) == (2.0, 3.0)
    b = a.allocate_batch([0.3, 0.4], 1.0, 20.0)
    assert list(b.status) == [Status.FAILED] * 2


def test_lookup_never_raises_on_the_real_time_path():
    """A map whose torque falls with pressure at 45° cannot be inverted there."""
    def torque(c, t, p):
        y = _good(c, t, p)
        return np.where((c == 2) & (t > math.radians(44)) & (p > 5), y - 20.0, y)

    tm = _grid_map(torque)
    a = Allocator(recopt.fit(_grid_map(_good)), method="lookup", options={"torque_map": tm})
    r = a.allocate(math.radians(45), 5.0, 10.0)
    assert r.status == Status.FAILED and (r.p1, r.p2) == (0.4, 0.4)
    assert a.allocate(math.radians(20), 5.0, 10.0).status != Status.FAILED


@needs_cc
def test_compiled_validates_p_prev_like_exact(model, tmp_path):
    e = Allocator(model)
    c = Allocator(model, method="compiled", options={"cache_dir": tmp_path})
    for prev in [(math.nan, 1.0), (1.0, math.inf), (2e9, 1.0)]:
        re, rc = e.allocate(0.3, 1.0, 20.0, p_prev=prev), c.allocate(0.3, 1.0, 20.0, p_prev=prev)
        assert re.status == rc.status == Status.INVALID
        assert re[:6] == pytest.approx(rc[:6], rel=1e-12)
    be = e.allocate_batch([0.3, 0.3], 1.0, 20.0, p_prev=[[1.0, 1.0], [math.nan, 1.0]])
    bc = c.allocate_batch([0.3, 0.3], 1.0, 20.0, p_prev=[[1.0, 1.0], [math.nan, 1.0]])
    np.testing.assert_array_equal(be.status, bc.status)
    np.testing.assert_allclose(be.torque_error, bc.torque_error, rtol=1e-12)


def test_osqp_batch_and_scalar_are_identical(model):
    th, tq, kk, _ = demand_set(model, 300, seed=8)
    a = Allocator(model, method="osqp")
    batch = a.allocate_batch(th, tq, kk)
    for i in range(th.size):
        r = a.allocate(th[i], tq[i], kk[i])
        assert (r.p1, r.p2, int(r.status)) == (batch.p1[i], batch.p2[i], batch.status[i])


def test_osqp_prints_nothing_even_on_overflowing_problems(model, capfd):
    a = Allocator(model, method="osqp")
    for demand in [(0.3, 1e9, -1e9), (0.3, -1e9, 1e9), (0.3, 1.0, 20.0), (0.0, 0.0, 0.0)]:
        r = a.allocate(*demand)
        assert 0.4 <= r.p1 <= 6.0 and 0.4 <= r.p2 <= 6.0
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_the_quiet_helpers_leave_no_file_open():
    from recopt.allocation.methods._quiet import c_stdout_silenced, python_stdout_muted

    def open_fds() -> int:
        return len(os.listdir("/proc/self/fd")) if os.path.isdir("/proc/self/fd") else 0

    before = open_fds()
    for _ in range(50):
        with c_stdout_silenced(), python_stdout_muted():
            print("swallowed")
    assert open_fds() == before


@pytest.mark.parametrize("method", ["exact", "osqp", "inverse_clip"])
def test_an_allocator_pickles_and_gives_the_same_answers(model, method):
    a = Allocator(model, method=method, p_max=5.5, weights=(1.0, 0.01), rate_limit=0.5)
    b = pickle.loads(pickle.dumps(a))
    assert b.settings == a.settings
    for demand in [(0.3, 1.0, 20.0), (0.5, -10.0, 5.0)]:
        assert b.allocate(*demand, p_prev=(1.0, 1.0))[:9] == a.allocate(*demand,
                                                                        p_prev=(1.0, 1.0))[:9]


def test_model_construction_caps_and_bounds():
    with pytest.raises(ModelError, match=rf"alpha1 has 22 coefficients \(degree 21\); at most "
                       rf"{MAX_COEFFICIENTS}"):
        RECModel(np.ones(22), [1.0], [0.0], [0.0], (0, 1))
    with pytest.raises(ModelError, match=r"r1 \(torque at 0 bar\) can reach 5e\+15 at scaled "
                       r"angles up to \|x\| = 100"):
        RECModel([1.0], [1.0], [0.0], [0.0, 1e14], (0, 1), scale=0.01)


# -- issue 24, item 4: hygiene on the nonlinear path -------------------------------------------
@pytest.mark.parametrize("method", list(METHODS))
def test_a_branch_that_is_not_a_number_is_invalid_on_every_method(method, model, spline_model,
                                                                  torque_map):
    """Issue 24: a NaN branch was FEASIBLE for ``nonlinear`` and ``ipopt`` (INVALID for
    ``compiled``). Every method of the registry, on every family it allocates (``compiled``:
    the C export of both), one demand and batch, NaN and ±inf: INVALID at the fallback
    pressures, whose torque is the model's own there."""
    info = METHODS[method]
    if method == "compiled" and find_c_compiler() is None:
        pytest.skip("no C compiler")
    if info.backend:
        pytest.importorskip(info.backend)
    options = {"torque_map": torque_map} if "torque_map" in info.needs else None
    for m in [model, spline_model][("linear" not in info.families):
                                   1 + ("spline" in info.families)]:
        a = Allocator(m, method=method, options=options)
        th = m.center
        normal = a.allocate(th, 1.0, 15.0)
        for z in (math.nan, math.inf, -math.inf):
            r = a.allocate(th, 1.0, 15.0, branch=z)
            assert r.status is Status.INVALID and (r.p1, r.p2) == (0.4, 0.4), (m, z)
            assert r.torque == pytest.approx(float(m.torque(th, 0.4, 0.4)), rel=1e-9, abs=1e-9)
            b = a.allocate_batch([th, th], [1.0, 1.0], [15.0, 15.0], branch=[z, 0.0])
            assert list(b.status) == [Status.INVALID, normal.status], (m, z)
            assert (b.p1[0], b.p2[0]) == (0.4, 0.4) and b.p1[1] == normal.p1


def test_the_c_export_never_writes_a_non_finite_number(model, spline_model):
    """Issue 24: ``export-c`` wrote bare ``nan`` tokens (480 of them for one NaN spline
    coefficient), and an infinite table entry as ``HUGE_VAL``. Every number of the
    generated code passes one formatter, which now refuses NaN and ±inf (a rate limit's
    "none", HUGE_VAL, excepted), naming the table and index. The models are spoiled after
    construction, past their own checks."""
    from recopt.codegen import generate_c
    from recopt.errors import ConfigurationError

    spoiled = copy.deepcopy(spline_model)
    j, k = (min(i, n - 1) for i, n in zip((5, 4), spline_model.coefficients.shape[1:]))
    spoiled.coefficients[1, j, k] = math.nan
    # B-spline (j, k) is non-zero on angle spans j..j+3 and pressure spans k..k+3 of the
    # full knot vectors, i.e. from the cells [j - 3][k - 3] on (cell a is span a + 3; the
    # first cell where j < 3): the first one written holding the NaN is chamber 2's, from
    # its first entry on
    first = rf"\[{max(j - 3, 0)}\]\[{max(k - 3, 0)}\]"
    with pytest.raises(ConfigurationError, match=rf"cannot export recopt_cells\[1\]{first}"
                       r"\[0\]\[0\] = nan: the C code holds finite numbers only"):
        generate_c(Allocator(spoiled))
    table = np.array(model.matrix_coefficients)
    table[4, 2] = math.inf  # r₁'s x² coefficient
    linear = copy.copy(model)
    linear.__dict__["matrix_coefficients"] = table
    for precision in ("double", "single"):
        with pytest.raises(ConfigurationError, match=r"cannot export recopt_table\[4\]\[2\] = "
                           r"inf: the C code holds finite numbers only"):
            generate_c(Allocator(linear), precision=precision)
    header, _ = generate_c(Allocator(model))
    assert "#define RECOPT_RATE (HUGE_VAL)" in header  # no rate limit: the one infinity
