"""The recopt command: demo, fit, help, and one-line errors with exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from recopt.cli import main


def test_demo_writes_files_and_prints_the_summary(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "532 steady-state captures" in text
    assert "passive" in text and "once" in text and "paper" in text
    for name in ("torque_map.csv", "model.json", "torque_map.png", "fit.png", "residuals.png",
                 "stiffness.png", "hysteresis.png", "validation.png"):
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
                   "value 'x' is not a number")
    assert main(["fit", str(tmp_path / "none.csv"), "-o", "m.json"]) == 2
    assert "No such file" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        ([], "recopt: error: the following arguments are required: COMMAND"),
        (["fly"], "recopt: error: argument COMMAND: invalid choice: 'fly'"),
        (["fit", "x.csv"], "recopt fit: error: the following arguments are required: -o/--output"),
        (["demo", "--seed", "abc"], "recopt demo: error: argument --seed: invalid int value"),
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
