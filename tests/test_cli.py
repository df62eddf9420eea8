"""The recopt command: demo, fit, help, and one-line errors with exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import recopt
from recopt.allocation import methods_for
from recopt.cli import main
from recopt.codegen import find_c_compiler


def test_demo_writes_files_and_prints_the_summary(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "532 steady-state captures" in text
    assert "passive" in text and "once" in text and "paper" in text
    assert "seed Fig. 12 demands" in text and "15 N·m, 0.2 N·m/deg" in text
    for name in ("torque_map.csv", "model.json", "torque_map.png", "fit.png", "residuals.png",
                 "stiffness.png", "hysteresis.png", "validation.png", "required_pressures.png"):
        assert (out / name).stat().st_size > 0, name
    assert (out / "fit.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((out / "model.json").read_text())["format"] == "recopt.RECModel"


def test_fit_command_on_the_demo_csv(tmp_path, capsys, torque_map):
    csv = torque_map.to_csv(tmp_path / "rig.csv")
    model = tmp_path / "m.json"
    assert main(["fit", str(csv), "-o", str(model), "--report", str(tmp_path / "rep"),
                 "--passive", "paper"]) == 0
    text = capsys.readouterr().out
    assert "valid 0..45 deg" in text and "passive='paper'" in text
    assert json.loads(model.read_text())["passive"] == "paper"
    assert (tmp_path / "rep" / "hysteresis.png").exists()


def test_fit_error_is_one_line_with_status_2(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("chamber,theta_deg,pressure_bar,torque_nm\n1,0,x,1\n")
    assert main(["fit", str(bad), "-o", str(tmp_path / "m.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert err == (f"recopt fit: error: {bad}, line 2 (data row 1), column 'pressure_bar': "
                   "value 'x' is not a number (plain decimal or scientific notation such as "
                   "1.5, -2 or 3e-4)")
    assert main(["fit", str(tmp_path / "none.csv"), "-o", "m.json"]) == 2
    assert "No such file" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        ([], "recopt: error: the following arguments are required: COMMAND"),
        (["fly"], "recopt: error: argument COMMAND: invalid choice: 'fly'"),
        (["fit", "x.csv"], "recopt fit: error: the following arguments are required: -o/--output"),
        (["demo", "--seed", "abc"], "recopt demo: error: argument --seed: expected a whole "
         "number >= 0, got 'abc'"),
    ],
)
def test_wrong_arguments_give_one_line_and_status_2(argv, expected, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(expected)
    assert "--help" in err


def test_help_everywhere():
    for argv in (["--help"], ["demo", "--help"], ["fit", "--help"]):
        r = subprocess.run([sys.executable, "-m", "recopt.cli", *argv], capture_output=True,
                           text=True, check=False)
        assert r.returncode == 0 and "usage: recopt" in r.stdout


def test_allocate_prints_the_allocation_as_json(tmp_path, capsys, model):
    path = model.save(tmp_path / "m.json")
    argv = ["allocate", str(path), "--theta-deg", "35", "--torque", "-15",
            "--stiffness-nm-per-deg", "0.4"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    from recopt.codegen import find_c_compiler

    # the default: the exact QP's C port where a C compiler is found (a fast start)
    assert out["status"] == "feasible"
    assert out["method"] == ("compiled" if find_c_compiler() else "exact")
    assert out["p1_bar"] > out["p2_bar"]
    assert main([*argv, "--method", "exact"]) == 0  # the same answer from numba's path
    exact = json.loads(capsys.readouterr().out)
    assert exact["method"] == "exact"
    # the allocation benchmark measures ≤ 3e-15 bar between them; 1e-12 leaves room for
    # another compiler's rounding of the same operations
    assert abs(exact["p1_bar"] - out["p1_bar"]) <= 1e-12
    assert abs(exact["p2_bar"] - out["p2_bar"]) <= 1e-12
    assert abs(out["torque_nm"] + 15) < 1e-9
    assert abs(out["stiffness_nm_per_deg"] - 0.4) < 1e-9
    # a compiler that cannot build the library: the numba path, silently the same answer
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("CC", "/bin/false")
        assert main(argv) == 0
    fallback = json.loads(capsys.readouterr().out)
    assert fallback["method"] == "exact" and fallback["p1_bar"] == exact["p1_bar"]
    assert main([*argv, "--method", "osqp", "--p-max", "4"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "osqp" and out["p1_bar"] <= 4.0
    assert main([*argv[:-1], "9", "--priority", "torque"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "saturated" and abs(out["torque_error_nm"]) < 1e-9


def test_allocate_errors_are_one_line(tmp_path, capsys, model):
    path = model.save(tmp_path / "m.json")
    assert main(["allocate", str(tmp_path / "none.json"), "--theta-deg", "35", "--torque",
                 "0", "--stiffness-nm-per-deg", "0.3"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"recopt allocate: error: {tmp_path / 'none.json'}: no such model file"
    with pytest.raises(SystemExit) as exit_:  # an argument error: argparse's exit, status 2
        main(["allocate", str(path), "--theta-deg", "35", "--torque", "0",
              "--stiffness-nm-per-deg", "0.3", "--method", "magic"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "argument --method: invalid choice: 'magic'" in err


def test_bench_quick_writes_table_json_and_chart(tmp_path, capsys):
    """The benchmark runs end to end on small sizes, so it cannot rot."""
    import importlib.util
    from pathlib import Path

    assert main(["bench", "--quick", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "| `exact` |" in text and "| `cvxpy` |" in text and "Machine:" in text
    data = json.loads((tmp_path / "allocation.json").read_text())
    methods = {r["method"] for r in data["results"]}
    assert methods == set(methods_for("linear"))
    by = {r["method"]: r for r in data["results"]}
    assert data["settings"]["c_driver_ns_per_call"] > 0
    assert by["compiled"]["max_dp_bar"] < 1e-11
    assert by["exact"]["max_dp_bar"] == 0.0
    assert by["osqp"]["max_dp_bar"] < 1e-5
    assert by["inverse"]["max_violation_bar"] > 0.0  # it leaves the box, as designed
    assert by["exact"]["max_violation_bar"] == 0.0
    assert (tmp_path / "allocation.png").read_bytes()[:4] == b"\x89PNG"
    script = Path(__file__).parents[1] / "benchmarks" / "bench_allocation.py"
    spec = importlib.util.spec_from_file_location("bench_allocation", script)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    lines = mod.check_targets(tmp_path / "allocation.json")
    assert len(lines) == 4 and all(("met" in x) or ("MISSED" in x) for x in lines)
    assert main(["bench", "--quick", "--methods", "exact", "nope"]) == 2


def test_feasibility_at_an_angle_and_over_the_range(tmp_path, capsys, model):
    path = model.save(tmp_path / "m.json")
    assert main(["feasibility", str(path), "--theta-deg", "35", "--plot",
                 str(tmp_path / "region.png")]) == 0
    text = capsys.readouterr().out
    assert "attainable set at θ = 35°" in text and "(6, 0.4)" in text
    assert (tmp_path / "region.png").stat().st_size > 0
    assert main(["feasibility", str(path), "--p-max", "5", "--plot",
                 str(tmp_path / "env.png")]) == 0
    text = capsys.readouterr().out
    assert "envelopes over 0–45°" in text and "floor K" in text
    assert main(["feasibility", str(path), "--p-max", "0.3"]) == 2
    assert "--p-max (0.3 bar) must exceed --p-min" in capsys.readouterr().err


def test_export_c_writes_header_and_source(tmp_path, capsys, model):
    path = model.save(tmp_path / "m.json")
    assert main(["export-c", str(path), "--out", str(tmp_path / "c"), "--prefix", "joint",
                 "--p-max", "5", "--priority", "torque"]) == 0
    assert "wrote" in capsys.readouterr().out
    header = (tmp_path / "c" / "joint.h").read_text()
    assert "int joint_allocate(double theta" in header
    assert "p_max = 5.0 bar" in header and "Priority: torque" in header
    assert str(path) in header
    assert main(["export-c", str(path), "--out", str(tmp_path / "c"), "--prefix", "1x"]) == 2
    assert "prefix must be a C identifier" in capsys.readouterr().err
    assert main(["export-c", str(path), "--out", str(tmp_path / "f"), "--precision", "single",
                 "--rate-limit", "0.05", "--on-invalid", "hold"]) == 0
    assert "(single precision)" in capsys.readouterr().out
    header = (tmp_path / "f" / "recopt.h").read_text()
    assert "int recopt_allocate(float theta" in header and "Precision: single" in header
    assert "Rate limit: 0.05 bar per call; on invalid input: hold" in header
    assert main(["export-c", str(path), "--out", str(tmp_path / "g"), "--rate-limit",
                 "-1"]) == 2
    assert "rate_limit" in capsys.readouterr().err


# -- every error path: one line on stderr, exit status 2 (driven as a user would) -----------
def _run(*argv: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run(["recopt", *argv], capture_output=True, text=True, cwd=cwd,
                          check=False, timeout=300)


def _one_error_line(proc: subprocess.CompletedProcess, expected: str) -> None:
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert expected in lines[0], lines[0]


def test_cli_output_paths_are_checked_before_the_work(tmp_path, torque_map):
    csv = str(torque_map.to_csv(tmp_path / "rig.csv"))
    afile = tmp_path / "afile"
    afile.write_text("x")
    _one_error_line(_run("fit", csv, "-o", str(afile / "m.json")),
                    f"recopt fit: error: argument -o/--output: cannot write '{afile}/m.json': "
                    f"'{afile}' is not an existing folder")
    _one_error_line(_run("fit", csv, "-o", str(tmp_path / "m.json"), "--report", str(afile)),
                    f"argument --report: cannot write into '{afile}': '{afile}' exists and is "
                    "not a folder")
    _one_error_line(_run("demo", "--out", "/dev/null"),
                    "recopt demo: error: argument --out: cannot write into '/dev/null'")
    _one_error_line(_run("feasibility", "m.json", "--plot", "x.unknownext"),
                    "argument --plot: cannot write a figure as 'x.unknownext': the extension "
                    "must be one of")
    _one_error_line(_run("demo", "--seed", "-1"),
                    "recopt demo: error: argument --seed: expected a whole number >= 0, got -1")


@pytest.mark.skipif(not __import__("os").path.exists("/dev/full"), reason="no /dev/full")
def test_cli_a_full_disk_is_one_line(tmp_path, torque_map):
    csv = str(torque_map.to_csv(tmp_path / "rig.csv"))
    _one_error_line(_run("fit", csv, "-o", "/dev/full"),
                    "recopt fit: error: /dev/full: cannot write the model file: No space left on "
                    "device")


def test_cli_unreadable_inputs_are_one_line(tmp_path, model):
    latin = tmp_path / "latin.csv"
    latin.write_bytes("chamber,theta_deg,pressure_bar,torque_nm,note\n1,0,1,1,Prüf\n"
                      .encode("latin-1"))
    _one_error_line(_run("fit", str(latin), "-o", str(tmp_path / "m.json")),
                    "line 2, byte 11 of the line: byte 0xfc is not valid UTF-8")
    text = (tmp_path / "m.json")
    model.save(text)
    big = tmp_path / "big.json"
    big.write_text(text.read_text().replace('"version": 1', '"version": ' + "9" * 400))
    _one_error_line(_run("allocate", str(big), "--theta-deg", "10", "--torque", "1",
                         "--stiffness-nm-per-deg", "0.3"), "integer of 400 digits")


def test_cli_allocate_prints_valid_json_for_invalid_input(tmp_path, model):
    path = model.save(tmp_path / "m.json")
    proc = _run("allocate", str(path), "--theta-deg", "nan", "--torque", "1",
                "--stiffness-nm-per-deg", "0.3")
    assert proc.returncode == 0, proc.stderr

    def no_nan(token):
        raise AssertionError(f"{token} is not JSON")

    out = json.loads(proc.stdout, parse_constant=no_nan)
    assert out["status"] == "invalid" and out["p1_bar"] == 0.4
    assert out["torque_nm"] is None and out["demand"]["theta_deg"] is None


def test_cli_fit_warnings_are_one_line_each(tmp_path):
    import numpy as np

    rng = np.random.default_rng(0)
    rows = ["chamber,theta_deg,pressure_bar,torque_nm"]
    for c in (1, 2):
        for th in range(0, 46, 5):
            for p in range(7):
                rows.append(f"{c},{th},{p},{rng.normal():.4f}")
    csv = tmp_path / "noise.csv"
    csv.write_text("\n".join(rows) + "\n")
    proc = _run("fit", str(csv), "-o", str(tmp_path / "m.json"))
    assert proc.returncode == 0
    warnings = [line for line in proc.stderr.splitlines() if line]
    assert len(warnings) == 2 and all(w.startswith("recopt fit: warning: ") and
                                      "fits poorly" in w for w in warnings), proc.stderr


def test_demo_on_the_muscle_pair_shows_linear_beside_spline(tmp_path, capsys):
    assert main(["demo", "--plant", "pam", "--out", str(tmp_path / "pam"),
                 "--no-figures"]) == 0
    captured = capsys.readouterr()
    out = captured.out
    assert "virtual pneumatic-muscle pair" in out
    assert captured.err.splitlines() == [  # its steps on stderr, as the sREC demo's
        "recopt demo: measuring the virtual muscle pair on the rig …",
        "recopt demo: fitting the linear and the spline model …",
        "recopt demo: allocating 10,000 demands with each model and judging them on the "
        "plant …"]
    rows = {line.split()[0]: line.split() for line in out.splitlines()
            if line.strip().startswith(("linear ", "spline "))}
    assert float(rows["spline"][2]) < 0.3 < float(rows["linear"][2])  # torque RMS, N·m
    assert recopt.model.load(tmp_path / "pam" / "model_spline.json").pressure_model == "spline"


def test_bench_on_the_muscle_pair_runs_end_to_end(tmp_path, capsys):
    assert main(["bench", "--plant", "pam", "--quick", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "worse than 1e-9 relative + 1e-12 absolute on **0** of 500 demands" in out
    assert "| nonlinear (spline model) |" in out and "| ipopt (spline model) |" in out
    assert (tmp_path / "nonlinear.md").read_text().startswith("# Models nonlinear")
    # the corpus section: every member × setting, never worse than the dense grid or IPOPT
    rows = [line.split("|")[1:-1] for line in out.splitlines()
            if line.startswith("| ") and line.count("|") == 12 and "setting" not in line]
    members = [m.name for m in recopt.plant.actuator_corpus()]
    assert sorted({r[0].strip() for r in rows}) == sorted(members) and len(rows) == 8 * 7
    assert "settings): worse than 1e-09 relative + 1e-12·max(w_τ, w_K) absolute on **0** " \
        "of 700" in out
    assert "): worse on **0**" in out  # than IPOPT
    assert all(float(r[7]) <= float(r[9]) for r in rows)  # median ≤ slowest, µs
    assert (tmp_path / "nonlinear_corpus.png").stat().st_size > 10_000


def test_bench_corpus_demands_must_be_positive(capsys):
    with pytest.raises(SystemExit):
        main(["bench", "--plant", "pam", "--corpus-demands", "0"])
    assert "argument --corpus-demands: expected a whole number >= 1, got 0" in \
        capsys.readouterr().err


def test_options_are_never_abbreviated(tmp_path, model):
    """`--stiffness 20` once meant --stiffness-nm-per-deg 20, a 57× unit error."""
    path = model.save(tmp_path / "m.json")
    proc = _run("allocate", str(path), "--theta-deg", "20", "--torque", "5", "--stiffness",
                "20")
    _one_error_line(proc, "recopt allocate: error: unrecognized arguments: --stiffness 20; "
                    "did you mean --stiffness-nm-per-deg?")


def test_strict_allocation_exit_code(tmp_path, model):
    path = model.save(tmp_path / "m.json")
    base = ("allocate", str(path), "--theta-deg", "20", "--stiffness-nm-per-deg", "0.3")
    ok = _run(*base, "--torque", "2", "--strict")
    assert ok.returncode == 0 and json.loads(ok.stdout)["status"] == "feasible"
    far = _run(*base, "--torque", "500", "--strict")
    assert far.returncode == 3 and json.loads(far.stdout)["status"] == "saturated"
    assert _run(*base, "--torque", "500").returncode == 0  # without --strict: 0


def test_a_closed_pipe_ends_quietly():
    proc = subprocess.Popen(["recopt", "experiment", "list"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # the reader is gone before the command writes
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 0 and err == ""


def test_one_name_per_concept_and_both_model_families(tmp_path, capsys, torque_map):
    """--p-max everywhere (feasibility's --supply is gone); allocate and export-c read a
    spline model file as well; fit stores --extrapolation in the model."""
    from recopt import fit
    from recopt.model import load
    from recopt.plant import VirtualRig, pam_rig_protocol, virtual_muscle_pair

    csv = torque_map.to_csv(tmp_path / "rig.csv")
    path = tmp_path / "m.json"
    assert main(["fit", str(csv), "-o", str(path), "--extrapolation", "clamp"]) == 0
    assert load(path).extrapolation == "clamp"
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_:
        main(["feasibility", str(path), "--supply", "5"])
    assert exit_.value.code == 2
    assert "unrecognized arguments: --supply" in capsys.readouterr().err
    tm = VirtualRig(virtual_muscle_pair(), pam_rig_protocol(), seed=0).measure().torque_map
    spath = fit(tm, pressure_model="spline").save(tmp_path / "s.json")
    assert main(["allocate", str(spath), "--theta-deg", "5", "--torque", "3",
                 "--stiffness-nm-per-deg", "0.4"]) == 0
    # the nonlinear method's C port where a C compiler builds it (tests/test_cli_spline.py)
    assert json.loads(capsys.readouterr().out)["method"] == ("compiled" if find_c_compiler()
                                                             else "nonlinear")
    if find_c_compiler() is not None:
        assert main(["export-c", str(spath), "--out", str(tmp_path / "c")]) == 0
        assert (tmp_path / "c" / "recopt.c").exists()


def test_existing_outputs_are_refused_before_the_work_unless_force(tmp_path, torque_map):
    csv = str(torque_map.to_csv(tmp_path / "rig.csv"))
    out = tmp_path / "m.json"
    assert _run("fit", csv, "-o", str(out)).returncode == 0
    first = out.read_text()
    _one_error_line(_run("fit", csv, "-o", str(out)),
                    f"recopt fit: error: {out} exists; pass --force to overwrite")
    assert out.read_text() == first  # untouched
    assert _run("fit", csv, "-o", str(out), "--force").returncode == 0
    rep = tmp_path / "rep"
    rep.mkdir()
    (rep / "notes.txt").write_text("mine")
    _one_error_line(_run("fit", csv, "-o", str(tmp_path / "n.json"), "--report", str(rep)),
                    f"recopt fit: error: {rep}/ already holds files; pass --force to overwrite")
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "recopt.h").write_text("/* mine */")
    _one_error_line(_run("export-c", str(out), "--out", str(tmp_path / "c")),
                    f"recopt export-c: error: {tmp_path / 'c' / 'recopt.h'} exists; pass --force")


def test_long_commands_report_progress_on_stderr_unless_quiet(tmp_path, capsys):
    args = ["experiment", "fixed-torque-sine", "--time-scale", "0.05", "--out",
            str(tmp_path / "e")]
    assert main(args) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0] == ("recopt experiment: measuring the virtual sREC on the rig and fitting "
                      "its model …")
    from recopt.sim import CONFIGS

    assert (f"recopt experiment: simulating exact/once (1/{len(CONFIGS)}, 0.5 s at 1 kHz) …"
            in err)
    assert main([*args, "--force", "-q"]) == 0
    assert capsys.readouterr().err == ""


def test_fit_with_a_report_reports_its_figures_step_unless_quiet(tmp_path, capsys,
                                                                  torque_map):
    csv_path = torque_map.to_csv(tmp_path / "rig.csv")
    args = ["fit", str(csv_path), "-o", str(tmp_path / "m.json"), "--report",
            str(tmp_path / "report")]
    assert main(args) == 0
    assert capsys.readouterr().err.splitlines() == [
        "recopt fit: drawing the report figures …"]
    assert main([*args, "--force", "-q"]) == 0
    assert capsys.readouterr().err == ""


def test_experiment_prints_the_metrics_an_experiment_has(tmp_path, capsys):
    """fig8-delta-pressure measures torque-angle curves, not a closed loop: the table shows
    its equilibria and end torques (it once printed a row of dashes)."""
    import json

    out = tmp_path / "f8"
    assert main(["experiment", "fig8-delta-pressure", "--time-scale", "0.2", "-q", "--out",
                 str(out)]) == 0
    text = capsys.readouterr().out
    assert "natural equilibrium [deg]" in text and "τ at low end [N·m]" in text
    metrics = json.loads((out / "metrics.json").read_text())["metrics"]
    low = metrics["model/once"]["torque_at_low_end_nm"]
    row = next(line for line in text.splitlines() if line.strip().startswith("model/once"))
    assert f"{low:.3g}" in row
