"""Issue 22's command-line items: bad arguments are refused up front in one line, never
with a traceback (items 6, 7, 15–19 and "an output that is one of the inputs")."""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import recopt
from recopt.cli import build_parser, main
from recopt.errors import ConfigurationError

HAS_PROC = Path("/proc/self").is_dir()
needs_proc = pytest.mark.skipif(not HAS_PROC, reason="needs /proc")


def _run(argv, capsys) -> tuple[int, str, str]:
    """``main(argv)`` in-process: (status, stdout, stderr), argparse's exits included."""
    try:
        status = main(argv)
    except SystemExit as e:
        status = int(e.code) if e.code is not None else 0
    out, err = capsys.readouterr()
    return status, out, err


def _one_error(status: int, err: str, expected: str, code: int = 2) -> None:
    assert status == code, err
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert expected in lines[0], lines[0]


@pytest.fixture
def files(tmp_path, model, torque_map):
    """A model file and its rig CSV in tmp_path."""
    return {"model": str(model.save(tmp_path / "m.json")),
            "csv": str(torque_map.to_csv(tmp_path / "rig.csv"))}


def _no_work(monkeypatch, read_csv: bool = False) -> None:
    """Make every long step of the commands fail loudly: a refusal must come first (and
    with ``read_csv=False`` even reading the rig's CSV counts as work)."""
    def work(*_a, **_k):
        raise AssertionError("the command started its work before refusing an output")

    import recopt.bench
    import recopt.demo
    import recopt.model
    import recopt.sim
    from recopt.data import TorqueMap

    monkeypatch.setattr(recopt.demo, "run_demo", work)
    monkeypatch.setattr(recopt.demo, "run_pam_demo", work)
    monkeypatch.setattr(recopt.model, "fit", work)
    monkeypatch.setattr(recopt.sim, "run_experiment", work)
    monkeypatch.setattr(recopt.bench, "run_benchmark", work)
    monkeypatch.setattr(recopt.bench, "run_nonlinear_benchmark", work)
    if not read_csv:
        monkeypatch.setattr(TorqueMap, "from_csv", work)


# -- item 6: the C prefix -----------------------------------------------------------------
@pytest.mark.parametrize("prefix", ["ab\n", "my-actuator", "1x", "", "a b", "é"])
def test_item6_a_bad_prefix_is_refused_before_the_folder_exists(tmp_path, capsys, model,
                                                                 files, prefix):
    from recopt.codegen import export_c

    out = tmp_path / "c3"
    with pytest.raises(ConfigurationError, match="prefix must be a C identifier"):
        export_c(recopt.Allocator(model), directory=out, prefix=prefix)
    assert not out.exists()  # nothing created, not even the folder
    status, _, err = _run(["export-c", files["model"], "--out", str(out), "--prefix", prefix],
                          capsys)
    _one_error(status, err, f"recopt export-c: error: prefix must be a C identifier "
               f"(ASCII letters, digits and _, not starting with a digit), got {prefix!r}")
    assert not out.exists()
    assert sorted(os.listdir(tmp_path)) == ["m.json", "rig.csv"]


def test_item6_a_good_prefix_still_exports(tmp_path, model):
    from recopt.codegen import export_c
    from recopt.codegen._export import check_prefix

    assert check_prefix("_joint2") == "_joint2"
    paths = export_c(recopt.Allocator(model), directory=tmp_path / "c", prefix="_joint2")
    assert sorted(p.name for p in (tmp_path / "c").iterdir()) == ["_joint2.c", "_joint2.h"]
    assert paths["header"].read_text().count("_joint2_allocate(") >= 1


# -- item 7: every output checked before any work ------------------------------------------
@needs_proc
def test_item7_unwritable_outputs_are_refused_before_any_work(tmp_path, capsys, files,
                                                              monkeypatch):
    _no_work(monkeypatch)
    m, rig = files["model"], files["csv"]
    cases = [
        (["demo", "--out", "/proc/demo"],
         "recopt demo: error: cannot write into '/proc/demo': no folder can be created in "
         "'/proc'"),
        (["demo", "--plant", "pam", "--out", "/proc/demo", "--no-figures"],
         "cannot write into '/proc/demo'"),
        (["fit", rig, "-o", str(tmp_path / "new.json"), "--report", "/proc/self", "--force"],
         "recopt fit: error: cannot write into '/proc/self': a file cannot be created there"),
        (["fit", rig, "-o", "/proc/self/m.json"], "cannot write into '/proc/self'"),
        (["feasibility", m, "--plot", "/proc/env.png"], "cannot write into '/proc'"),
        (["export-c", m, "--out", "/proc/c"], "cannot write into '/proc/c'"),
        (["experiment", "saturation", "--out", "/proc/e"], "cannot write into '/proc/e'"),
        (["bench", "--quick", "--out", "/proc/b"], "cannot write into '/proc/b'"),
    ]
    for argv, expected in cases:
        status, _, err = _run(argv, capsys)
        _one_error(status, err, expected)
    assert not (tmp_path / "new.json").exists()  # fit wrote no model before refusing


def test_item7_a_folder_where_a_file_goes_is_refused_before_any_work(tmp_path, capsys,
                                                                     files, monkeypatch):
    _no_work(monkeypatch)
    (tmp_path / "d" / "model.json").mkdir(parents=True)
    status, _, err = _run(["demo", "--out", str(tmp_path / "d"), "--no-figures"], capsys)
    _one_error(status, err, f"recopt demo: error: '{tmp_path / 'd' / 'model.json'}' is a "
               "folder, expected a file name")
    (tmp_path / "r" / "stiffness.png").mkdir(parents=True)
    status, _, err = _run(["fit", files["csv"], "-o", str(tmp_path / "n.json"), "--report",
                           str(tmp_path / "r"), "--force"], capsys)
    _one_error(status, err, f"'{tmp_path / 'r' / 'stiffness.png'}' is a folder")
    (tmp_path / "c" / "recopt.h").mkdir(parents=True)
    status, _, err = _run(["export-c", files["model"], "--out", str(tmp_path / "c"),
                           "--force"], capsys)
    _one_error(status, err, "recopt.h' is a folder, expected a file name")
    assert not (tmp_path / "n.json").exists()


# -- an output that is one of the inputs ---------------------------------------------------
def test_an_output_that_is_an_input_is_refused_even_with_force(tmp_path, capsys, files):
    rig = Path(files["csv"])
    measured = rig.read_bytes()
    os.link(rig, tmp_path / "hard.csv")
    (tmp_path / "soft.csv").symlink_to(rig)
    for argv in (["fit", str(rig), "-o", str(rig), "--force"],
                 ["fit", str(rig), "-o", str(tmp_path / "." / "rig.csv")],
                 ["fit", str(rig), "-o", str(tmp_path / "hard.csv"), "--force"],
                 ["fit", str(tmp_path / "soft.csv"), "-o", str(rig), "--force"]):
        status, _, err = _run(argv, capsys)
        _one_error(status, err, "recopt fit: error: the output ")
        assert "is the input" in err and "refusing to overwrite it (with --force too)" in err
    assert rig.read_bytes() == measured  # the measurement survives
    # a model file that the C export would overwrite, and a plot over the model
    c = tmp_path / "c"
    c.mkdir()
    (c / "recopt.h").write_bytes(Path(files["model"]).read_bytes())
    status, _, err = _run(["export-c", str(c / "recopt.h"), "--out", str(c), "--force"],
                          capsys)
    _one_error(status, err, f"the output {c / 'recopt.h'} is the input {c / 'recopt.h'}")
    png = tmp_path / "model.png"
    png.write_bytes(Path(files["model"]).read_bytes())
    status, _, err = _run(["feasibility", str(png), "--plot", str(png), "--force"], capsys)
    _one_error(status, err, "is the input")
    assert json.loads(png.read_text())["format"] == "recopt.RECModel"
    # two outputs of one command on the same file
    rep = tmp_path / "rep"
    rep.mkdir()
    status, _, err = _run(["fit", str(rig), "-o", str(rep / "fit.png"), "--report", str(rep)],
                          capsys)
    _one_error(status, err, "are the same file")


# -- item 15: an angle outside the valid range ---------------------------------------------
def test_item15_out_of_range_angles_behave_alike_in_allocate_and_feasibility(capsys, files,
                                                                             model):
    hi = math.degrees(model.theta_range[1])
    demand = ["--torque", "-5", "--stiffness-nm-per-deg", "0.3"]
    where = f"θ = 60° is outside the model's valid range 0–{hi:g}°"
    status, out, err = _run(["feasibility", files["model"], "--theta-deg", "60"], capsys)
    assert status == 0, err
    assert err.strip() == (f"recopt feasibility: warning: {where}: the set shown is the one "
                           f"at {hi:g}° (--extrapolation raise makes this an error)")
    assert f"attainable set at θ = {hi:g}°" in out
    # the same set as asked for at the range's end
    status, at_end, _ = _run(["feasibility", files["model"], "--theta-deg", f"{hi:g}"], capsys)
    assert status == 0 and at_end == out
    status, out, err = _run(["allocate", files["model"], "--theta-deg", "60", *demand], capsys)
    assert status == 0, err
    assert err.strip() == (f"recopt allocate: warning: {where}: allocated at {hi:g}° "
                           "(--extrapolation raise makes this an error)")
    assert json.loads(out)["status"] == "out_of_range"
    for command in (["feasibility", files["model"]], ["allocate", files["model"], *demand]):
        status, _, err = _run([*command, "--theta-deg", "60", "--extrapolation", "raise"],
                              capsys)
        _one_error(status, err, f"error: {where}; pass --extrapolation clamp to work at its "
                   f"nearest end ({hi:g}°)")
        assert "extrapolation='" not in err  # no Python wording
    status, _, err = _run(["feasibility", files["model"], "--theta-deg", "inf"], capsys)
    _one_error(status, err, "argument --theta-deg: expected a finite number, got 'inf'")


# -- item 16: allocate --method lookup -----------------------------------------------------
def test_item16_lookup_reads_the_torque_map(capsys, files, model, torque_map):
    argv = ["allocate", files["model"], "--theta-deg", "20", "--torque", "-10",
            "--stiffness-nm-per-deg", "0.3", "--method", "lookup"]
    status, _, err = _run(argv, capsys)
    _one_error(status, err, "recopt allocate: error: --method lookup inverts the rig's "
               "measured maps: pass their CSV with --torque-map FILE")
    status, out, err = _run([*argv, "--torque-map", files["csv"]], capsys)
    assert status == 0, err
    got = json.loads(out)
    ref = recopt.Allocator(model, method="lookup", options={"torque_map": torque_map})
    res = ref.allocate(math.radians(20), -10.0, math.degrees(0.3))
    assert got["method"] == "lookup" and got["status"] == res.status.name.lower()
    assert (got["p1_bar"], got["p2_bar"]) == (res.p1, res.p2)
    status, _, err = _run([*argv[:-2], "--torque-map", files["csv"]], capsys)
    _one_error(status, err, "--torque-map is read by --method lookup only")
    status, _, err = _run([*argv, "--torque-map", files["model"]], capsys)
    _one_error(status, err, "recopt allocate: error: ")  # a JSON file is not a torque map
    assert "missing required column" in err


# -- item 17: a misspelt option ------------------------------------------------------------
def test_item17_a_typo_names_the_subcommand_and_the_nearest_option(capsys, files):
    status, _, err = _run(["fit", files["csv"], "-o", "m.json", "--alpha-degre", "3"], capsys)
    _one_error(status, err, "recopt fit: error: unrecognized arguments: --alpha-degre 3; did "
               "you mean --alpha-degree? (see 'recopt fit --help')")
    status, _, err = _run(["allocate", files["model"], "--theta-deg", "1", "--torque", "1",
                           "--stiffness-nm-per-deg", "0.3", "--prioirty", "torque"], capsys)
    _one_error(status, err, "recopt allocate: error: unrecognized arguments: --prioirty torque; "
               "did you mean --priority?")
    status, _, err = _run(["fit", files["csv"], "-o", "m.json", "--alpha-degre", "3",
                           "--beta-degre=4"], capsys)
    _one_error(status, err, "did you mean --alpha-degree for --alpha-degre, --beta-degree for "
               "--beta-degre?")
    status, _, err = _run(["demo", "--zzz"], capsys)  # nothing near: no guess
    _one_error(status, err, "recopt demo: error: unrecognized arguments: --zzz (see")
    assert "did you mean" not in err
    # prefixes stay refused (allow_abbrev=False): a 57x unit error once
    status, _, err = _run(["allocate", files["model"], "--theta-deg", "1", "--torque", "1",
                           "--stiffness", "0.3"], capsys)
    assert status == 2 and "--stiffness-nm-per-deg" in err


# -- item 18: envelope levels that suit the model ------------------------------------------
@pytest.fixture(scope="module")
def small_actuator(tmp_path_factory, torque_map):
    """A made-up actuator a tenth the sREC's size: the seed's stiffness levels (5.7–34 N·m/rad)
    lie mostly above what it attains."""
    folder = tmp_path_factory.mktemp("small")
    src = torque_map.to_csv(folder / "sREC.csv")
    with open(src, newline="") as fh:
        rows = list(csv.DictReader(fh))
    with open(folder / "small.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({**r, "torque_nm": f"{0.1 * float(r['torque_nm']):.6g}"})
    small = recopt.fit(recopt.TorqueMap.from_csv(folder / "small.csv"))
    return small, str(small.save(folder / "small.json"))


def _envelope_rows(out: str) -> list[list[str]]:
    """The envelope table's rows, split into cells at the header's column starts."""
    lines = out.splitlines()
    h = next(i for i, line in enumerate(lines) if line.strip().startswith("θ [deg]"))
    head = lines[h]  # cells are 2 or more spaces apart, words within a cell 1
    starts = [i for i in range(2, len(head)) if head[i] != " " and head[i - 2:i] == "  "]
    bounds = [*starts, None]
    return [[line[a:b] for a, b in itertools.pairwise(bounds)] for line in lines[h + 2:h + 12]]


def test_item18_envelope_levels_adapt_to_the_model(tmp_path, capsys, small_actuator, files):
    small, path = small_actuator
    for p in (path, files["model"]):
        status, out, err = _run(["feasibility", p, "--plot", str(tmp_path / "env.png"),
                                 "--force"], capsys)
        assert status == 0, err
        assert max(len(line) for line in out.splitlines()) <= 100, out
        rows = _envelope_rows(out)
        assert len(rows) == 10
        # each level is attainable at >= half of 61 angles (envelope_levels' construction);
        # in the table's 10 angles "—" stays a minority, in each column and overall
        dashes = np.array([[c.strip() == "—" for c in r[1:-1]] for r in rows])
        assert dashes.mean(axis=0).max() <= 0.5 and dashes.mean() <= 1 / 3, out
        assert "K levels spread over what this model attains" in " ".join(out.split())
    from recopt.feasibility import envelope_levels, envelopes

    for m in (small, recopt.RECModel.load(files["model"])):
        ks, ts = envelope_levels(m)
        assert ks.size == 4 and ts.size == 3
        env = envelopes(m, stiffness_levels=ks, torque_levels=ts)
        assert np.all(np.mean(np.isfinite(env.torque_min), axis=1) >= 0.5), ks
        assert np.all(np.mean(np.isfinite(env.stiffness_min), axis=1) >= 0.5), ts
    # the seed's levels, which this actuator mostly cannot reach, when asked for
    seed = ["5.73", "11.46", "22.92", "34.38"]
    status, out, err = _run(["feasibility", path, "--stiffness-levels", *seed], capsys)
    assert status == 0, err
    assert "K=5.73 (0.1)" in out and "K levels as given" in " ".join(out.split())
    assert max(len(line) for line in out.splitlines()) <= 100
    from recopt.cli import MAX_LEVELS

    status, out, _ = _run(["feasibility", path, "--stiffness-levels", *seed, "1000"], capsys)
    assert status == 0 and len(seed) + 1 == MAX_LEVELS
    assert max(len(line) for line in out.splitlines()) <= 100, out
    status, _, err = _run(["feasibility", path, "--stiffness-levels",
                           *map(str, range(1, MAX_LEVELS + 2))], capsys)
    _one_error(status, err, f"--stiffness-levels takes at most {MAX_LEVELS} values, got "
               f"{MAX_LEVELS + 1}")


def test_item18_every_envelope_legend_entry_has_a_curve(small_actuator):
    from recopt import plotting

    small, _ = small_actuator
    fig = plotting.plot_envelopes(small)
    for ax in fig.axes[:2]:
        for line in ax.get_lines():
            if not line.get_label().startswith("_"):
                y = np.asarray(line.get_ydata(), float)
                assert np.isfinite(y).mean() >= 0.5, line.get_label()


# -- item 19: the stiffness legend and the truncated experiment's title --------------------
def _points_under_legend(fig) -> dict[str, int]:
    """Per labelled line, how many of its data points the legend box covers (display
    coordinates, after a real draw); also checks the legend lies inside the figure."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    fig.canvas.draw()
    ax = fig.axes[0]
    box = ax.get_legend().get_window_extent(fig.canvas.get_renderer())
    assert fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1  # not cut off
    assert fig.bbox.y0 <= box.y0 and box.y1 <= fig.bbox.y1
    covered = {}
    for line in ax.get_lines():
        xy = line.get_transform().transform(np.column_stack([line.get_xdata(),
                                                             line.get_ydata()]))
        inside = ((xy[:, 0] >= box.x0) & (xy[:, 0] <= box.x1) & (xy[:, 1] >= box.y0)
                  & (xy[:, 1] <= box.y1))
        covered[line.get_label()] = int(inside.sum())
    return covered


def test_item19_the_stiffness_legend_covers_no_curve(model, pam_measurement):
    from recopt import plotting

    # the muscle pair's linear model puts its 6/6 bar curve where the legend sat
    for m in (model, recopt.fit(pam_measurement.torque_map)):
        covered = _points_under_legend(plotting.plot_stiffness(m))
        assert covered["p₁=6, p₂=6 bar"] == 0, covered
        assert not any(covered.values()), covered


def test_item19_a_shortened_saturation_run_is_titled_by_what_ran(model, plant):
    from recopt import plotting
    from recopt.allocation import Status
    from recopt.sim import run_experiment

    res = run_experiment("saturation", model, plant, time_scale=0.2)
    first = next(iter(res.traces.values()))
    end = -10.0 - 25.0 * min(1.0, float(first.t[-1]) / 8.0)  # the spec's ramp at the end
    assert first.tau_d[-1] == pytest.approx(end)
    assert not np.any(res.traces["exact/once"].status == int(Status.SATURATED))
    title = " ".join(plotting.plot_experiment(res).get_suptitle().split())
    expected = (f"τ_d ramped from −10 to {end:.3g}".replace("-", "−") + " N·m: the demand "
                "stays inside the passive-once model's attainable set (exact/once never "
                "saturates) (the first 2 s of 10 s)")
    assert expected in title, title
    assert "−35" not in title and "leaves the attainable set" not in title
    assert res.description in title.replace("saturation: ", "", 1)


# -- no CLI path prints a traceback --------------------------------------------------------
def _bad_cases(tmp_path: Path, m: str, rig: str) -> list[tuple[list[str], str]]:
    adir = tmp_path / "adir"
    adir.mkdir()
    garbage = tmp_path / "garbage.json"
    garbage.write_bytes(b"\xff\xfe{not json")
    locked = tmp_path / "locked.json"
    locked.write_text("{}")
    locked.chmod(0)  # unreadable for a user; root reads it and finds no model
    binary = tmp_path / "binary.csv"
    binary.write_bytes(bytes(range(256)) * 4)
    none = str(tmp_path / "none")
    demand = ["--theta-deg", "10", "--torque", "1", "--stiffness-nm-per-deg", "0.3"]
    out = str(tmp_path / "out")
    long = str(tmp_path / ("b" * 300))  # a file name beyond NAME_MAX (255 bytes)
    cases = [
        (["demo", "--out", m], "recopt demo: error: argument --out: cannot write into"),
        (["demo", "--seed", "x"], "recopt demo: error: argument --seed"),
        (["demo", "--plant", "pamm"], "recopt demo: error: argument --plant: invalid choice"),
        (["fit", none, "-o", out], "recopt fit: error: No such file or directory"),
        (["fit", str(adir), "-o", out], "recopt fit: error: Is a directory"),
        (["fit", str(binary), "-o", out], "recopt fit: error: "),
        (["fit", m, "-o", out], "recopt fit: error: "),
        (["fit", rig, "-o", str(adir)], "adir' is a folder, expected a file name"),
        (["fit", rig, "-o", rig, "--force"], "is the input"),
        (["fit", rig, "-o", out, "--alpha-degre", "3"], "did you mean --alpha-degree?"),
        (["fit", rig, "-o", out, "--alpha-degree", "x"], "argument --alpha-degree"),
        (["allocate", none, *demand], "recopt allocate: error: "),
        (["allocate", str(adir), *demand], "recopt allocate: error: "),
        (["allocate", str(garbage), *demand], "recopt allocate: error: "),
        (["allocate", str(locked), *demand], "recopt allocate: error: "),
        (["allocate", m, *demand, "--method", "lookup"], "--torque-map FILE"),
        (["allocate", m, *demand, "--method", "lookup", "--torque-map", none], "No such file"),
        (["allocate", m, *demand, "--method", "magic"], "argument --method: invalid choice"),
        (["allocate", m, *demand, "--p-max", "0.1"], "p_min must be below p_max"),
        (["allocate", m, *demand[:-2], "--stiffness", "0.3"],
         "unrecognized arguments: --stiffness 0.3; did you mean --stiffness-nm-per-deg?"),
        (["allocate", m, *demand[2:], "--theta-deg", "60", "--extrapolation", "raise"],
         "outside the model's valid range"),
        (["feasibility", none], "recopt feasibility: error: "),
        (["feasibility", str(adir)], "recopt feasibility: error: "),
        (["feasibility", str(garbage)], "recopt feasibility: error: "),
        (["feasibility", m, "--theta-deg", "60", "--extrapolation", "raise"],
         "pass --extrapolation clamp"),
        (["feasibility", m, "--theta-deg", "nan"], "expected a finite number"),
        (["feasibility", m, "--p-max", "0.3"], "--p-max (0.3 bar) must exceed --p-min"),
        (["feasibility", m, "--theta-deg", "10", "--p-max", "1e300"],
         "a number is too large to compute with"),
        (["feasibility", m, "--plot", str(adir)], "argument --plot"),
        (["feasibility", m, "--plot", m], "argument --plot"),
        (["feasibility", m, "--levels", "3"], "unrecognized arguments: --levels 3; did you "
         "mean --"),
        (["export-c", none, "--out", out], "recopt export-c: error: "),
        (["export-c", str(garbage), "--out", out], "recopt export-c: error: "),
        (["export-c", m, "--out", m], "argument --out: cannot write into"),
        (["export-c", m, "--out", out, "--prefix", "ab\n"], "prefix must be a C identifier"),
        (["export-c", m, "--out", out, "--prefix", "my-actuator"], "prefix must be a C"),
        (["export-c", m, "--out", out, "--rate-limit", "-1"], "rate_limit"),
        (["export-c", m, "--out", out, "--p-max", "nan"], "p_min and p_max must be finite"),
        (["experiment", "nope"], "recopt experiment: error: unknown experiment 'nope'"),
        (["experiment", "saturation", "--time-scale", "0"], "argument --time-scale: expected "
         "a fraction in (0, 1], got '0'"),
        (["experiment", "saturation", "--time-scale", "nan"], "argument --time-scale"),
        (["experiment", "saturation", "--out", m], "argument --out: cannot write into"),
        (["bench", "--out", m], "recopt bench: error: argument --out: cannot write into"),
        (["bench", "--methods"], "argument --methods: expected at least one argument"),
        (["bench", "--quick", "--plant", "x"], "argument --plant: invalid choice"),
        # found by an independent tester: names beyond NAME_MAX, a very long prefix,
        # `--option=--` (argparse reads it as an empty list), levels beyond the cap
        (["fit", rig, "-o", long + ".json"], "argument -o/--output: cannot use the path"),
        (["fit", rig, "-o", out, "--report", long], "argument --report: cannot use the path"),
        (["fit", rig, "-o=--"], "argument -o/--output: expected one value"),
        (["fit", long + ".csv", "-o", out], "recopt fit: error: File name too long"),
        (["demo", "--out", long], "argument --out: cannot use the path"),
        (["allocate", m, "--theta-deg=--", *demand[2:]], "--theta-deg: expected one value"),
        (["allocate", m, *demand[:2], "--torque=--", *demand[4:]], "--torque: expected one"),
        (["feasibility", m, "--theta-deg", "30", "--plot", long + ".png"],
         "argument --plot: cannot use the path"),
        (["feasibility", m, "--torque-levels", *"12345678"], "at most 5 values, got 8"),
        (["feasibility", m, "--theta-deg", "20", "--torque-levels", "1"],
         "with --theta-deg the whole set at that angle is shown"),
        (["export-c", m, "--out", long, "--prefix", "p"], "argument --out: cannot use the path"),
        (["export-c", m, "--out", out, "--prefix", "a" * 5000], "at most 64 characters"),
        (["experiment", "saturation", "--out", long], "argument --out: cannot use the path"),
        (["bench", "--out", long], "argument --out: cannot use the path"),
    ]
    if HAS_PROC:
        cases += [
            (["demo", "--out", "/proc/demo"], "cannot write into '/proc/demo'"),
            (["fit", rig, "-o", out, "--report", "/proc/self", "--force"],
             "cannot write into '/proc/self'"),
            (["feasibility", m, "--plot", "/proc/self/x.png"], "cannot write into"),
            (["export-c", m, "--out", "/proc/c3"], "cannot write into '/proc/c3'"),
            (["experiment", "saturation", "--out", "/proc/e"], "cannot write into '/proc/e'"),
            (["bench", "--out", "/proc/b"], "cannot write into '/proc/b'"),
        ]
    return cases


def _subcommands() -> set[str]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return set(sub.choices)


def test_no_cli_path_prints_a_traceback(tmp_path, capsys, files, monkeypatch):
    _no_work(monkeypatch, read_csv=True)  # every case is refused before the work
    cases = _bad_cases(tmp_path, files["model"], files["csv"])
    assert {argv[0] for argv, _ in cases} == _subcommands()  # every subcommand is covered
    for argv, expected in cases:
        status, _, err = _run(argv, capsys)
        _one_error(status, err, expected)
        assert err.startswith(f"recopt {argv[0]}: error: "), err
    assert not (tmp_path / "out").exists()


def test_an_unexpected_exception_is_one_line_with_status_1(capsys, files, monkeypatch):
    import recopt.feasibility

    def boom(*_a, **_k):
        raise RuntimeError("boom\nsecond line")

    monkeypatch.setattr(recopt.feasibility, "linear_region", boom)
    status, _, err = _run(["feasibility", files["model"], "--theta-deg", "10"], capsys)
    _one_error(status, err, "recopt feasibility: internal error: RuntimeError: boom | second "
               "line (a bug in recopt; please report it with the command line)", code=1)


def test_real_processes_print_no_traceback(tmp_path, files):
    """A few of the cases above as a user runs them: their own process, their own exit."""
    rig = Path(files["csv"])
    measured = rig.read_bytes()
    runs = [
        (["fit", str(rig), "-o", str(rig), "--force"], "recopt fit: error: the output"),
        (["export-c", files["model"], "--out", str(tmp_path / "c3"), "--prefix", "ab\n"],
         "recopt export-c: error: prefix must be a C identifier"),
        (["feasibility", files["model"], "--theta-deg", "60", "--extrapolation", "raise"],
         "recopt feasibility: error: θ = 60° is outside"),
        (["allocate", files["model"], "--theta-deg", "1", "--torque", "1",
          "--stiffness-nm-per-deg", "0.3", "--alpha-degre", "3"],
         "recopt allocate: error: unrecognized arguments: --alpha-degre 3"),
    ]
    if HAS_PROC:
        runs.append((["demo", "--out", "/proc/demo"], "recopt demo: error: cannot write into"))
    for argv, expected in runs:
        proc = subprocess.run([sys.executable, "-m", "recopt.cli", *argv], capture_output=True,
                              text=True, check=False, timeout=120)
        _one_error(proc.returncode, proc.stderr, expected)
    assert rig.read_bytes() == measured
    assert not (tmp_path / "c3").exists()


@pytest.mark.parametrize("argv, expected", [
    (["fitt", "x.csv"], "recopt: error: argument COMMAND: invalid choice: 'fitt' (choose "
     "from 'demo', 'fit'"),
    (["exprt-c", "m.json"], "did you mean export-c?"),
    (["allocate", "m.json", "--thetadeg", "30", "--torque", "5",
      "--stiffness-nm-per-deg", "0.3"],
     "recopt allocate: error: unrecognized arguments: --thetadeg 30; did you mean "
     "--theta-deg?"),
])
def test_a_mistyped_command_or_a_misspelt_required_option_gets_the_nearest(argv, expected,
                                                                          capsys):
    """Found by an independent tester: a mistyped command got no suggestion, and a misspelt
    required option was reported as missing (argparse checks required options first)."""
    status, _, err = _run(argv, capsys)
    _one_error(status, err, expected)
