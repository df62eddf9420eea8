"""The recopt command on spline model files, each path in a fresh process: fit
(--pressure-model, --knots, the linear fit's hint), feasibility (table, envelopes, --plot),
allocate (the compiled C by default, one demand and a trajectory file), and every error
message of those paths."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

import recopt
from recopt.allocation import Bound, Status
from recopt.cli import main
from recopt.codegen import find_c_compiler

HAVE_CC = find_c_compiler() is not None


def _run(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "recopt.cli", *argv], capture_output=True,
                          text=True, check=False, timeout=300)


def _error(proc: subprocess.CompletedProcess, expected: str, code: int = 2) -> None:
    assert proc.returncode == code, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert expected in lines[0], lines[0]


@pytest.fixture(scope="module")
def files(tmp_path_factory, pam_measurement, spline_model, model):
    """The muscle pair's rig CSV and spline model file, the sREC's linear model file."""
    d = tmp_path_factory.mktemp("cli-spline")
    return {"csv": str(pam_measurement.torque_map.to_csv(d / "pam.csv")),
            "spline": str(spline_model.save(d / "spline.json")),
            "linear": str(model.save(d / "linear.json"))}


# -- fit -----------------------------------------------------------------------------------
def test_fit_a_spline_model_with_knots_and_its_report(files, tmp_path):
    out = tmp_path / "s.json"
    proc = _run("fit", files["csv"], "-o", str(out), "--pressure-model", "spline",
                "--knots", "6,4", "--report", str(tmp_path / "rep"), "-q")
    assert proc.returncode == 0, proc.stderr
    model = recopt.model.load(out)
    assert model.pressure_model == "spline"
    assert (model.knots_theta.size - 8, model.knots_pressure.size - 8) == (6, 4)
    text = proc.stdout
    assert "pressure model spline" in text and "coefficients" in text
    summary = model.metadata["fit"]
    for c in (1, 2):  # the table's rows are the report's numbers
        row = next(line.split() for line in text.splitlines()
                   if line.strip().startswith(f"{c} "))
        assert row[2] == str(summary[f"chamber{c}"]["n_coefficients"]) == str(10 * 8)
        assert row[3] == f"{summary[f'chamber{c}']['rmse_nm']:.3f}"
    assert "interior knots: 6 in angle, 4 in pressure" in text
    assert "given counts: held-out torque RMSE" in text
    for name in ("torque_map.png", "fit.png", "residuals.png", "stiffness.png"):
        assert (tmp_path / "rep" / name).read_bytes()[:4] == b"\x89PNG"


def test_fit_a_spline_model_with_its_hysteresis_band(files, tmp_path):
    out = tmp_path / "s.json"
    proc = _run("fit", files["csv"], "-o", str(out), "--pressure-model", "spline",
                "--hysteresis")
    assert proc.returncode == 0, proc.stderr
    model = recopt.model.load(out)
    assert model.pressure_model == "spline" and model.has_band
    summary = model.metadata["fit"]
    for c in (1, 2):  # the band's lines are the report's numbers
        assert (f"hysteresis band, chamber {c}: mean half gap "
                f"{summary[f'chamber{c}']['band_mean_half_gap_nm']:.3g} N·m, RMSE "
                f"{summary[f'chamber{c}']['band_rmse_nm']:.3g} N·m") in proc.stdout


def test_fit_spline_default_knots_are_the_fits_own(files, tmp_path, spline_model):
    proc = _run("fit", files["csv"], "-o", str(tmp_path / "s.json"), "--pressure-model",
                "spline")
    assert proc.returncode == 0, proc.stderr
    report = spline_model.fit_report  # recopt.fit with knots=None
    knots = report.interior_knots
    assert f"interior knots: {knots[0]} in angle, {knots[1]} in pressure" in proc.stdout
    text = " ".join(proc.stdout.split())
    assert ("chosen by cross-validation ("
            f"{len(report.knot_choice.candidates)} counts tried") in text
    assert f"held-out torque RMSE {report.knot_choice.validation_rmse:.3g} N·m" in text


def test_a_linear_fit_of_a_muscle_map_suggests_the_spline_family(files, tmp_path,
                                                                  pam_measurement):
    proc = _run("fit", files["csv"], "-o", str(tmp_path / "l.json"))
    assert proc.returncode == 0, proc.stderr
    text = " ".join(proc.stdout.split())
    assert "structure in pressure" in text and "--pressure-model spline" in text
    report = recopt.fit(pam_measurement.torque_map).fit_report
    assert f"{100 * report.chambers[0].pressure_structure:.1f} %" in text


def test_a_linear_fit_of_the_srec_makes_no_suggestion(tmp_path, torque_map):
    csv_path = torque_map.to_csv(tmp_path / "rig.csv")
    proc = _run("fit", str(csv_path), "-o", str(tmp_path / "m.json"))
    assert proc.returncode == 0, proc.stderr
    assert "structure in pressure" not in proc.stdout and "spline" not in proc.stdout.split(
        "pressure model linear")[1]


@pytest.mark.parametrize(("extra", "expected"), [
    (["--knots", "3,3"], "--knots sets a spline model's resolution; add --pressure-model "
     "spline"),
    (["--pressure-model", "spline", "--alpha-degree", "3"], "--alpha-degree sets the linear "
     "model's polynomials; a spline model's resolution is set by --knots NT,NP"),
    (["--pressure-model", "spline", "--alpha-degree", "3", "--beta-degree", "4"],
     "--alpha-degree and --beta-degree set the linear model's polynomials"),
])
def test_fit_refuses_the_other_familys_options(files, tmp_path, extra, expected):
    out = tmp_path / "x.json"
    _error(_run("fit", files["csv"], "-o", str(out), *extra), f"recopt fit: error: {expected}")
    assert not out.exists()


@pytest.mark.parametrize(("value", "expected"), [
    ("3", "argument --knots: expected two whole numbers NT,NP (interior knots in angle and "
     "in pressure, e.g. 8,6), got '3'"),
    ("3,-1", "argument --knots: expected a whole number >= 0, got -1 in '3,-1'"),
    ("a,2", "argument --knots: expected a whole number >= 0, got 'a' in 'a,2'"),
    ("1,2,3", "got '1,2,3'"),
])
def test_fit_knots_must_be_two_counts(files, tmp_path, value, expected, capsys):
    with pytest.raises(SystemExit) as e:
        main(["fit", files["csv"], "-o", str(tmp_path / "x.json"), "--pressure-model",
              "spline", f"--knots={value}"])
    assert e.value.code == 2
    assert expected in capsys.readouterr().err


def test_fit_a_spline_map_too_small_is_one_line(tmp_path):
    small = tmp_path / "small.csv"
    rows = ["chamber,theta_deg,pressure_bar,torque_nm"]
    rows += [f"{c},{t},{p},{p * (1 + t / 100)}" for c in (1, 2) for t in (0, 10, 20, 30)
             for p in (0, 1, 2)]
    small.write_text("\n".join(rows) + "\n")
    _error(_run("fit", str(small), "-o", str(tmp_path / "s.json"), "--pressure-model",
                "spline", "--no-semantic-checks"),
           "3 distinct pressure(s); a cubic spline in angle and pressure needs at least 4")


# -- feasibility ---------------------------------------------------------------------------
def test_feasibility_of_a_spline_model_at_an_angle(files, tmp_path, spline_model):
    png = tmp_path / "set.png"
    proc = _run("feasibility", files["spline"], "--theta-deg", "10", "--p-max", "5",
                "--plot", str(png))
    assert proc.returncode == 0, proc.stderr
    assert png.read_bytes()[:4] == b"\x89PNG"
    th = math.radians(10)
    lines = proc.stdout.splitlines()
    assert "nonlinear in pressure: a curved set" in lines[0]
    for c1, c2 in ((0.4, 0.4), (5, 0.4), (5, 5), (0.4, 5)):  # the corners' images
        row = next(line.split() for line in lines if line.strip().startswith(f"({c1:g}, {c2:g})"))
        assert float(row[2]) == pytest.approx(float(spline_model.torque(th, c1, c2)), abs=1e-3)
        assert float(row[3]) == pytest.approx(float(spline_model.stiffness(th, c1, c2)),
                                              abs=1e-3)
    # the ranges against a dense grid over the box (an independent path)
    g = np.linspace(0.4, 5.0, 401)
    P1, P2 = np.meshgrid(g, g, indexing="ij")
    tau, k = spline_model.torque(th, P1, P2), spline_model.stiffness(th, P1, P2)
    summary = next(line for line in lines if line.strip().startswith("torque "))
    numbers = [float(v) for v in summary.replace("…", " ").replace(";", " ").split()
               if v.lstrip("-").replace(".", "").isdigit()]
    assert numbers[0] == pytest.approx(tau.min(), abs=0.01)
    assert numbers[1] == pytest.approx(tau.max(), abs=0.01)
    assert numbers[2] == pytest.approx(k.min(), abs=0.01)
    assert numbers[3] == pytest.approx(k.max(), abs=0.01)


def test_feasibility_envelopes_of_a_spline_model(files, tmp_path, spline_model):
    png = tmp_path / "env.png"
    proc = _run("feasibility", files["spline"], "--stiffness-levels", "18", "--plot", str(png))
    assert proc.returncode == 0, proc.stderr
    assert png.read_bytes()[:4] == b"\x89PNG"
    lo, hi = spline_model.theta_range
    assert f"envelopes over {math.degrees(lo):g}–{math.degrees(hi):g}°" in proc.stdout
    env = recopt.feasibility.envelopes(spline_model, theta=np.linspace(lo, hi, 10),
                                       stiffness_levels=np.array([18.0]),
                                       torque_levels=np.array([0.0]))
    first = next(line.split() for line in proc.stdout.splitlines()
                 if line.strip().startswith(f"{math.degrees(lo):.1f}"))
    assert first[1] == f"{env.torque_min[0, 0]:.1f}" and first[3] == f"{env.torque_max[0, 0]:.1f}"


def test_feasibility_errors_on_a_spline_model(files):
    _error(_run("feasibility", files["spline"], "--theta-deg", "50", "--extrapolation",
                "raise"), "θ = 50° is outside the model's valid range -30–30°")
    _error(_run("feasibility", files["spline"], "--theta-deg", "5", "--p-max", "0.3"),
           "--p-max (0.3 bar) must exceed --p-min (0.4 bar)")


def test_plot_region_of_a_curved_set_refuses_demands(spline_model):
    import recopt.plotting

    with pytest.raises(recopt.errors.ConfigurationError, match="linear in pressure only"):
        recopt.plotting.plot_region(spline_model, 0.1, demands=[(1.0, 10.0)])


# -- allocate: one demand ------------------------------------------------------------------
def test_allocate_on_a_spline_file_runs_the_compiled_c_with_the_nonlinear_answer(files):
    argv = ("allocate", files["spline"], "--theta-deg", "5", "--torque", "3",
            "--stiffness-nm-per-deg", "0.4")
    default, nonlinear = _run(*argv), _run(*argv, "--method", "nonlinear")
    assert default.returncode == 0 and nonlinear.returncode == 0, default.stderr
    a, b = json.loads(default.stdout), json.loads(nonlinear.stdout)
    assert a["method"] == ("compiled" if HAVE_CC else "nonlinear")
    assert b["method"] == "nonlinear"
    # the C port computes what the Python pipeline computes, operation for operation
    for key in ("p1_bar", "p2_bar", "torque_nm", "stiffness_nm_per_rad", "status", "bound1",
                "bound2"):
        assert a[key] == b[key], key
    assert a["status"] == "feasible" and a["torque_nm"] == pytest.approx(3.0, abs=1e-6)


@pytest.mark.skipif(not HAVE_CC, reason="the compiled method needs a C compiler")
def test_a_compiled_library_is_found_again_without_generating_the_c(spline_model,
                                                                    monkeypatch):
    from recopt.codegen import _compile_library

    first = recopt.Allocator(spline_model, method="compiled")
    calls = []
    monkeypatch.setattr(_compile_library, "generate_c",
                        lambda *a, **k: calls.append(a) or (_ for _ in ()).throw(
                            AssertionError("generated again")))
    again = recopt.Allocator(spline_model, method="compiled")
    assert calls == []
    a, b = again.allocate(0.1, 3.0, 20.0), first.allocate(0.1, 3.0, 20.0)
    assert (a.p1, a.p2, a.status, a.bound1, a.bound2) == (b.p1, b.p2, b.status, b.bound1,
                                                          b.bound2)
    # another setting is another library: generated (here refused by the stub)
    with pytest.raises(AssertionError, match="generated again"):
        recopt.Allocator(spline_model, method="compiled", p_max=5.5)


# -- allocate: a trajectory ----------------------------------------------------------------
def _trajectory(path, rows, header="theta_deg,torque_nm,stiffness_nm_per_deg"):
    path.write_text(header + "\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n")
    return str(path)


def _demands(n: int, lo_deg: float, hi_deg: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(lo_deg, hi_deg, n), rng.uniform(-20, 20, n),
                            rng.uniform(0.05, 0.6, n)])


@pytest.mark.parametrize("family", ["spline", "linear"])
def test_allocate_a_trajectory_file_for_either_family(files, tmp_path, family, spline_model,
                                                      model):
    m = spline_model if family == "spline" else model
    lo, hi = (math.degrees(v) for v in m.theta_range)
    d = _demands(400, lo, hi)
    src = _trajectory(tmp_path / "traj.csv", [[repr(v) for v in r] for r in d.tolist()])
    out = tmp_path / "p.csv"
    proc = _run("allocate", files[family], "--demands", src, "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert f"400 demands from {src} allocated by" in proc.stdout
    with out.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == list(recopt.cli.allocate_command.OUTPUT_COLUMNS)
    assert len(rows) == 400
    # an independent path: the Python allocator of the family's own method, one by one
    alloc = recopt.Allocator(m)
    for r, (t, tau, k) in zip(rows, d.tolist()):
        res = alloc.allocate(math.radians(t), tau, math.degrees(k))
        assert float(r["p1_bar"]) == pytest.approx(res.p1, abs=1e-9)
        assert float(r["p2_bar"]) == pytest.approx(res.p2, abs=1e-9)
        assert float(r["torque_nm"]) == pytest.approx(res.torque, abs=1e-9)
        assert float(r["stiffness_nm_per_rad"]) == pytest.approx(res.stiffness, abs=1e-9)
        assert r["status"] == res.status.name.lower()
        assert r["bound1"] == res.bound1.name.lower() and r["bound2"] == res.bound2.name.lower()
    statuses = {r["status"] for r in rows}
    assert "feasible" in statuses and "saturated" in statuses  # both kinds were exercised
    assert {r["bound1"] for r in rows} <= {b.name.lower() for b in Bound}


def test_a_trajectory_in_rad_and_per_rad_is_the_same(files, tmp_path):
    d = _demands(50, -25, 25, seed=1)
    deg = _trajectory(tmp_path / "deg.csv", d.tolist())
    # in rad and N·m/rad, the columns in another order: read by name, not position
    rad = _trajectory(tmp_path / "rad.csv",
                      [[tau, math.radians(t), math.degrees(k)] for t, tau, k in d.tolist()],
                      header="torque_nm,theta_rad,stiffness_nm_per_rad")
    outs = []
    for name, src in (("a", deg), ("b", rad)):
        out = tmp_path / f"{name}.csv"
        assert main(["allocate", files["spline"], "--demands", src, "--out", str(out)]) == 0
        outs.append(list(csv.DictReader(out.open(newline=""))))
    for a, b in zip(*outs):
        assert float(a["p1_bar"]) == pytest.approx(float(b["p1_bar"]), abs=1e-9)
        assert a["status"] == b["status"]


def test_a_trajectory_outside_the_range_is_clamped_with_a_warning_or_refused(files, tmp_path):
    src = _trajectory(tmp_path / "t.csv", [[0, 1, 0.3], [45, 1, 0.3]])
    out = tmp_path / "o.csv"
    proc = _run("allocate", files["spline"], "--demands", src, "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.strip() == (
        f"recopt allocate: warning: 1 demand(s) outside the model's valid range are "
        f"allocated at its nearest end, status out_of_range; the first: {src}, line 3 (data "
        "row 2), column 'theta_deg': value 45.0 is outside the model's valid range -30–30°")
    rows = list(csv.DictReader(out.open(newline="")))
    assert [r["status"] for r in rows][1] == "out_of_range"
    assert float(rows[1]["theta_rad"]) == pytest.approx(math.radians(30))
    out.unlink()
    _error(_run("allocate", files["spline"], "--demands", src, "--out", str(out),
                "--extrapolation", "raise"),
           f"recopt allocate: error: {src}, line 3 (data row 2), column 'theta_deg': value "
           "45.0 is outside the model's valid range -30–30° (1 demand(s) are); pass "
           "--extrapolation clamp")
    assert not out.exists()


def test_strict_trajectory_exit_status(files, tmp_path):
    out = tmp_path / "o.csv"
    src = _trajectory(tmp_path / "t.csv", [[0, 1, 0.3], [0, 500, 0.3]])
    proc = _run("allocate", files["linear"], "--demands", src, "--out", str(out), "--strict")
    assert proc.returncode == 3 and "saturated 1" in proc.stdout
    assert [r["status"] for r in csv.DictReader(out.open(newline=""))] == ["feasible",
                                                                          "saturated"]


def test_a_failed_run_leaves_an_existing_output_as_it_was(files, tmp_path):
    out = tmp_path / "o.csv"
    out.write_text("old\n")
    bad = _trajectory(tmp_path / "bad.csv", [[0, 1, "x"]])
    _error(_run("allocate", files["spline"], "--demands", bad, "--out", str(out)),
           "recopt allocate: error: " + f"{out} exists; pass --force to overwrite")
    _error(_run("allocate", files["spline"], "--demands", bad, "--out", str(out), "--force"),
           "column 'stiffness_nm_per_deg': value 'x' is not a number")
    assert out.read_text() == "old\n"


@pytest.mark.parametrize(("content", "expected"), [
    ("", "{f}: the file is empty; expected a header line with the columns theta_deg or "
     "theta_rad, torque_nm, stiffness_nm_per_rad or stiffness_nm_per_deg"),
    ("theta_deg,torque_nm,stiffness_nm_per_deg\n", "{f}: the file has a header but no data "
     "rows"),
    ("theta_deg,torque_nm,stifness_nm_per_deg\n1,2,3\n", "{f}, line 1 (header): unknown "
     "column 'stifness_nm_per_deg' (did you mean 'stiffness_nm_per_deg'?)"),
    ("theta_deg,torque_nm,stiffness_nm_per_deg,sweep\n1,2,3,up\n", "{f}, line 1 (header): "
     "unknown column 'sweep'; a demand file has the columns"),
    ("theta_deg,stiffness_nm_per_deg\n1,3\n", "{f}, line 1 (header): no torque column (one of "
     "'torque_nm'); found ['theta_deg', 'stiffness_nm_per_deg']"),
    ("theta_deg,theta_rad,torque_nm,stiffness_nm_per_deg\n1,0,2,3\n", "{f}, line 1 (header): "
     "the angle is given twice, as 'theta_deg' and 'theta_rad'; keep one"),
    ("theta_deg,torque_nm,torque_nm,stiffness_nm_per_deg\n1,2,2,3\n", "{f}, line 1 "
     "(header): duplicate column(s) ['torque_nm']"),
    ("theta_deg,torque_nm,stiffness_nm_per_deg\n1,2,3\n4,inf,3\n", "{f}, line 3 (data row "
     "2), column 'torque_nm': value 'inf' is not a number"),
    ("theta_deg,torque_nm,stiffness_nm_per_deg\n1,2,nan\n", "{f}, line 2 (data row 1), "
     "column 'stiffness_nm_per_deg': value 'nan' is not a number"),
    ("theta_deg,torque_nm,stiffness_nm_per_deg\n1,2,1e999\n", "{f}, line 2 (data row 1), "
     "column 'stiffness_nm_per_deg': value '1e999' is not finite"),
    ("theta_deg,torque_nm,stiffness_nm_per_deg\n1,2,1e308\n", "{f}, line 2 (data row 1), "
     "column 'stiffness_nm_per_deg': value 1e+308 is too large to convert to N·m/rad"),
    ("theta_deg,torque_nm,stiffness_nm_per_deg\n1,2\n", "{f}, line 2 (data row 1): has 2 "
     "fields, the header has 3"),
    ("theta_deg,torque_nm,stiffness_nm_per_deg\n1,2,\"3\n", "{f}, line 2: malformed CSV"),
    ("theta_deg,torque_nm,stiffness_nm_per_deg\n1,2,3\n\xff\n", "is not valid UTF-8"),
])
def test_every_bad_demand_file_is_one_line_naming_where(files, tmp_path, capsys, content,
                                                        expected):
    f = tmp_path / "d.csv"
    f.write_bytes(content.encode("utf-8").replace(b"\xc3\xbf", b"\xff"))
    status = main(["allocate", files["spline"], "--demands", str(f), "--out",
                   str(tmp_path / "o.csv")])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1, err
    assert expected.format(f=f) in err, err
    assert not (tmp_path / "o.csv").exists()


def test_a_demand_file_beyond_the_size_bounds_is_refused(files, tmp_path, capsys,
                                                         monkeypatch):
    from recopt.data import MAX_CSV_BYTES, _demands

    f = _trajectory(tmp_path / "d.csv", [[0, 1, 0.3]] * 4)
    monkeypatch.setattr(_demands, "MAX_DEMANDS", 3)
    assert main(["allocate", files["spline"], "--demands", f, "--out",
                 str(tmp_path / "o.csv")]) == 2
    assert f"{f}: 4 demands; at most 3 are allowed in one file" in capsys.readouterr().err
    big = tmp_path / "big.csv"
    with big.open("wb") as fh:
        fh.write(b"theta_deg,torque_nm,stiffness_nm_per_deg\n")
        fh.truncate(MAX_CSV_BYTES + 1)
    assert main(["allocate", files["spline"], "--demands", str(big), "--out",
                 str(tmp_path / "o.csv")]) == 2
    assert (f"{big}: larger than {MAX_CSV_BYTES} bytes, the limit for a demand CSV"
            in capsys.readouterr().err)


@pytest.mark.parametrize(("extra", "expected"), [
    (["--demands", "D", "--theta-deg", "3"], "--theta-deg give one demand; --demands reads "
     "them from a file: use one or the other"),
    (["--demands", "D"], "--demands writes the allocations to a CSV file: name it with "
     "--out FILE"),
    (["--theta-deg", "3", "--torque", "1", "--stiffness-nm-per-deg", "0.3", "--out", "O"],
     "--out writes the allocations of --demands FILE; for one demand the allocation is "
     "printed as JSON"),
    (["--theta-deg", "3"], "one demand needs --torque, --stiffness-nm-per-deg (or pass a "
     "file of demands with --demands FILE --out FILE)"),
    (["--demands", "D", "--out", "O", "--method", "lookup", "--torque-map", "M"],
     "--method lookup allocates one demand at a time; --demands needs a method with a "
     "batch path"),
])
def test_demand_options_that_do_not_go_together(files, tmp_path, capsys, extra, expected):
    src = _trajectory(tmp_path / "d.csv", [[0, 1, 0.3]])
    subs = {"D": src, "O": str(tmp_path / "o.csv"), "M": files["csv"]}
    argv = ["allocate", files["spline"], *(subs.get(a, a) for a in extra)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err == f"recopt allocate: error: {expected}\n"


def test_the_trajectory_csv_schema_is_documented():
    from pathlib import Path

    from recopt.cli.allocate_command import OUTPUT_COLUMNS
    from recopt.data import DEMAND_COLUMNS

    docs = Path(__file__).parents[1] / "docs"
    text = (docs / "csv-format.md").read_text(encoding="utf-8")
    for column in [*OUTPUT_COLUMNS, *(c for names in DEMAND_COLUMNS.values() for c in names)]:
        assert f"`{column}`" in text, column
    for s in Status:
        assert f"`{s.name.lower()}`" in text
    assert "--demands" in (docs / "cli.md").read_text(encoding="utf-8")
