"""No writer can lose a file the user already has (issue 22, item 2 and "every write of a
file the user already has is atomic").

Each writer is made to fail in the middle of writing, the way a full disk fails it: the
file object accepts a few hundred bytes and then raises ENOSPC (in process), or the kernel
refuses to grow a file past RLIMIT_FSIZE (in a subprocess running the CLI). The file that
was there before must be byte for byte what it was, and no temporary file may be left.
On the code before this work every such test failed: the target was opened, emptied and
left holding the first bytes of the new content.
"""

from __future__ import annotations

import builtins
import errno
import importlib.util
import io
import json
import os
import resource
import signal
import stat
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import recopt
from recopt import ModelFileError, RECModel, TorqueMap
from recopt.cli import main
from recopt.codegen import export_c, find_c_compiler

OLD = b"the user's old file, which no failed write may touch\n"
#: The ``recopt`` command, run by this interpreter on the recopt it imports.
CLI = [sys.executable, "-c", "import sys; from recopt.cli import main; sys.exit(main())"]


class _FullDisk:
    """A writable file object with ``room`` bytes (characters, in text mode) left: the
    write that would exceed it writes what fits and raises ENOSPC, as a full disk does."""

    def __init__(self, fh: io.IOBase, room: int) -> None:
        self._fh, self._room = fh, room

    def write(self, data):  # type: ignore[no-untyped-def]
        if len(data) <= self._room:
            self._room -= len(data)
            return self._fh.write(data)
        self._fh.write(data[: self._room])
        self._fh.flush()  # the partial content reaches the file, as it would
        self._room = 0
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    def __getattr__(self, name: str):  # type: ignore[no-untyped-def]
        return getattr(self._fh, name)

    def __enter__(self) -> _FullDisk:
        return self

    def __exit__(self, *exc: object) -> None:
        self._fh.close()


@pytest.fixture
def disk_fills_up(monkeypatch):
    """``disk_fills_up(folder, name, room)``: from now on, every file opened for writing in
    ``folder`` whose name is ``name`` (or a temporary file named after it, ``.name.*``)
    fails after ``room`` bytes. Returns the list of the names it made fail, so a test can
    check that the writer really got as far as writing."""
    real_open = io.open
    hit: list[str] = []
    rules: list[tuple[Path, str, int]] = []

    def fake_open(file, mode="r", *args, **kwargs):  # type: ignore[no-untyped-def]
        fh = real_open(file, mode, *args, **kwargs)
        if not set(mode) & set("wxa+"):
            return fh
        where = Path(os.readlink(f"/proc/self/fd/{fh.fileno()}"))
        for folder, name, room in rules:
            if where.parent == folder and (where.name == name
                                           or where.name.startswith(f".{name}.")):
                hit.append(name)
                return _FullDisk(fh, room)
        return fh

    monkeypatch.setattr(io, "open", fake_open)
    monkeypatch.setattr(builtins, "open", fake_open)

    def install(folder: Path, name: str, room: int = 200) -> list[str]:
        rules.append((Path(os.path.realpath(folder)), name, room))
        return hit

    return install


def _old_files(folder: Path, *names: str) -> dict[str, bytes]:
    """Put an old file under each name (a different content each) and return them all."""
    folder.mkdir(parents=True, exist_ok=True)
    for i, name in enumerate(names):
        (folder / name).write_bytes(OLD * (i + 1))
    return _files(folder)


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _assert_untouched(folder: Path, before: dict[str, bytes], name: str) -> None:
    """``name`` as it was and nothing new in ``folder`` (no temporary file)."""
    after = _files(folder)
    assert after[name] == before[name], f"{name} changed: {after[name][:80]!r}"
    assert set(after) == set(before), f"left behind: {sorted(set(after) - set(before))}"


# -- model files ------------------------------------------------------------------------------
def test_a_model_save_that_fails_mid_write_keeps_the_old_file(model, tmp_path, disk_fills_up):
    before = _old_files(tmp_path, "model.json")
    hit = disk_fills_up(tmp_path, "model.json", room=300)
    with pytest.raises(ModelFileError, match=r"model\.json: cannot write the model file: No "
                                             "space left on device"):
        model.save(tmp_path / "model.json")
    assert hit == ["model.json"]
    _assert_untouched(tmp_path, before, "model.json")


def test_a_model_with_an_unpaired_surrogate_is_refused_on_load_and_its_file_kept(model,
                                                                                 tmp_path):
    """Item 2: this file loaded, and saving it in place emptied it before raising
    UnicodeEncodeError."""
    doc = json.loads(model.save(tmp_path / "m.json").read_text(encoding="utf-8"))
    doc["metadata"]["source"] = "\ud800"
    path = tmp_path / "same.json"
    path.write_text(json.dumps(doc), encoding="ascii")  # JSON's escape: "\ud800"
    assert b'"\\ud800"' in path.read_bytes()
    before = path.read_bytes()
    with pytest.raises(ModelFileError, match=r"same\.json: field 'metadata\.source' is a "
                       r"string with an unpaired UTF-16 surrogate \('\\ud800' at character "
                       r"0\); a model file's text must be valid Unicode"):
        RECModel.load(path)
    assert path.read_bytes() == before


def test_saving_a_model_that_could_not_be_read_back_keeps_the_old_file(model, tmp_path):
    """A model made in Python with an unencodable string: refused before anything is
    written (it used to raise UnicodeEncodeError with the old file emptied)."""
    m = model.with_passive("once")
    m.metadata = {**model.metadata, "operator": "caf\udce9"}
    before = _old_files(tmp_path, "model.json")
    with pytest.raises(ModelFileError, match=r"model\.json: cannot save the model: field "
                       r"'metadata\.operator' is a string with an unpaired UTF-16 surrogate "
                       r"\('\\udce9' at character 3\)"):
        m.save(tmp_path / "model.json")
    _assert_untouched(tmp_path, before, "model.json")
    m.metadata["operator"] = "x" * 5000
    with pytest.raises(ModelFileError, match=r"cannot save the model: field "
                       r"'metadata\.operator' is a string of 5000 characters; at most 4096"):
        m.save(tmp_path / "model.json")
    _assert_untouched(tmp_path, before, "model.json")


@pytest.mark.parametrize("value, problem", [
    (2**127, r"integer of 39 digits"),  # a UUID as an int: json writes it, the reader refuses
    ({(1, 2): 3}, r"not plain JSON text"),
    (float("nan"), r"not plain JSON text"),
    (np.int64(3), r"not plain JSON text"),
    ({"deep": [[[[[[[[[[[[1]]]]]]]]]]]]}, r"nested deeper than 12 levels"),
])
def test_metadata_the_reader_would_refuse_is_refused_by_save(model, tmp_path, value, problem):
    """save runs the reader's own checks on the bytes it would write (found by an
    independent tester: a 39-digit integer was saved, then refused on load, and other
    values raised AttributeError or TypeError instead of ModelFileError)."""
    m = model.with_passive("once")
    m.metadata = {**model.metadata, "serial": value}
    before = _old_files(tmp_path, "model.json")
    with pytest.raises(ModelFileError, match=r"model\.json: cannot save the model: .*" + problem):
        m.save(tmp_path / "model.json")
    _assert_untouched(tmp_path, before, "model.json")


def _undecodable_csv(torque_map: TorqueMap, folder: Path) -> Path:
    """The rig's CSV under a name with a byte that is not UTF-8 (``bad\\xff.csv``)."""
    path = folder / os.fsdecode(b"bad\xff.csv")
    torque_map.to_csv(path)
    assert os.fsencode(path).endswith(b"bad\xff.csv")
    return path


def test_fit_keeps_an_undecodable_file_name_saveable(torque_map, pam_measurement, tmp_path):
    """Item 2: the file name's surrogate escape went into the metadata, so save() failed."""
    linear = recopt.fit(TorqueMap.from_csv(_undecodable_csv(torque_map, tmp_path)))
    spline = recopt.fit(pam_measurement.torque_map, pressure_model="spline",
                        source_name=os.fsdecode(b"pam\xfe.csv"))
    for m, want in ((linear, "bad\\xff.csv"), (spline, "pam\\xfe.csv")):
        assert m.metadata["source"].endswith(want)
        again = recopt.model.load(m.save(tmp_path / "again.json"))
        assert again.metadata["source"] == m.metadata["source"]


def test_the_cli_fits_a_csv_with_an_undecodable_name(torque_map, tmp_path):
    """Item 2's CLI form: ``recopt fit $'bad\\xff.csv' -o model.json --force`` printed a
    traceback and left model.json empty."""
    csv_path = _undecodable_csv(torque_map, tmp_path)
    out = tmp_path / "model.json"
    out.write_bytes(OLD)
    run = subprocess.run([*CLI, "fit", os.fsencode(csv_path), "-o", str(out), "--force"],
                         capture_output=True, cwd=tmp_path, timeout=300)
    assert run.returncode == 0, run.stderr.decode(errors="replace")
    assert b"Traceback" not in run.stderr
    assert RECModel.load(out).metadata["source"].endswith("bad\\xff.csv")


# -- torque maps, C export, figures, experiments, benchmarks ------------------------------------
def test_a_torque_map_write_that_fails_mid_write_keeps_the_old_csv(torque_map, tmp_path,
                                                                  disk_fills_up):
    before = _old_files(tmp_path, "rig.csv")
    hit = disk_fills_up(tmp_path, "rig.csv", room=1000)
    with pytest.raises(OSError, match="No space left on device"):
        torque_map.to_csv(tmp_path / "rig.csv")
    assert hit == ["rig.csv"]
    _assert_untouched(tmp_path, before, "rig.csv")
    torque_map.to_csv(tmp_path / "ok.csv")  # the same writer, without the fault, still works
    assert len(TorqueMap.from_csv(tmp_path / "ok.csv")) == len(torque_map)


@pytest.mark.parametrize("failing", ["act.h", "act.c"])
def test_a_c_export_that_fails_mid_write_keeps_both_old_files(model, tmp_path, disk_fills_up,
                                                             failing):
    """The header and the source belong together: either file failing leaves both old."""
    before = _old_files(tmp_path, "act.h", "act.c")
    hit = disk_fills_up(tmp_path, failing, room=500)
    with pytest.raises(OSError, match="No space left on device"):
        export_c(recopt.Allocator(model), tmp_path, prefix="act")
    assert hit == [failing]
    for name in ("act.h", "act.c"):
        _assert_untouched(tmp_path, before, name)


@pytest.mark.parametrize("failing", ["act.h", "act.c"])
def test_a_c_export_whose_file_fails_at_its_last_sync_keeps_both_old_files(model, tmp_path,
                                                                          monkeypatch, failing):
    """A small header sits in the write buffer until it is flushed at the end: a full disk
    then fails its flush or sync, after the source might already be in place (found by an
    independent tester on a full tmpfs: the new act.c beside the old act.h). Every file of
    an export is complete on disk before any replaces its old one."""
    before = _old_files(tmp_path, "act.h", "act.c")
    real_fsync = os.fsync

    def fsync(fd: int) -> None:
        if os.path.basename(os.readlink(f"/proc/self/fd/{fd}")).startswith(f".{failing}."):
            raise OSError(errno.ENOSPC, "No space left on device")
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    with pytest.raises(OSError, match="No space left on device"):
        export_c(recopt.Allocator(model), tmp_path, prefix="act")
    for name in ("act.h", "act.c"):
        _assert_untouched(tmp_path, before, name)


def test_a_cli_figure_that_fails_mid_write_keeps_the_old_figure(model, tmp_path,
                                                               disk_fills_up, capsys):
    model_path = model.save(tmp_path / "m.json")
    figs = tmp_path / "figs"
    before = _old_files(figs, "region.png")
    hit = disk_fills_up(figs, "region.png", room=2000)
    rc = main(["feasibility", str(model_path), "--theta-deg", "20", "--plot",
               str(figs / "region.png"), "--force"])
    assert rc == 2 and hit == ["region.png"]
    _assert_untouched(figs, before, "region.png")
    assert f"No space left on device: {figs / 'region.png'}" in capsys.readouterr().err


@pytest.mark.parametrize("failing", ["traces.csv", "metrics.json", "fixed-torque-sine.png"])
def test_experiment_outputs_that_fail_mid_write_keep_the_old_files(model, plant, tmp_path,
                                                                  disk_fills_up, failing):
    from recopt.sim import run_experiment

    out = tmp_path / "exp"
    before = _old_files(out, "traces.csv", "metrics.json", "fixed-torque-sine.png")
    hit = disk_fills_up(out, failing, room=300)
    with pytest.raises(OSError, match="No space left on device"):
        run_experiment("fixed-torque-sine", model, plant, out_dir=out, time_scale=0.05)
    assert hit == [failing]
    _assert_untouched(out, before, failing)


@pytest.fixture(scope="module")
def tiny_benchmark(model, torque_map):
    from recopt.bench import run_benchmark

    return run_benchmark(model, torque_map, methods=["exact"], n_calls=100, n_slow=10,
                         batch_size=1000)


@pytest.mark.parametrize("failing", ["allocation.md", "allocation.json", "allocation.png"])
def test_benchmark_results_that_fail_mid_write_keep_the_old_files(tiny_benchmark, tmp_path,
                                                                 disk_fills_up, monkeypatch,
                                                                 capsys, failing):
    import recopt.bench

    monkeypatch.setattr(recopt.bench, "run_benchmark", lambda *a, **k: tiny_benchmark)
    out = tmp_path / "results"
    before = _old_files(out, "allocation.md", "allocation.json", "allocation.png")
    hit = disk_fills_up(out, failing, room=100)
    rc = main(["bench", "--quick", "--methods", "exact", "--out", str(out), "--force"])
    assert rc == 2 and hit == [failing]
    _assert_untouched(out, before, failing)
    assert f"No space left on device: {out / failing}" in capsys.readouterr().err


def test_a_benchmark_script_report_that_fails_mid_write_keeps_the_old_report(tmp_path,
                                                                            disk_fills_up,
                                                                            monkeypatch):
    spec = importlib.util.spec_from_file_location(
        "bench_nonlinear", Path(__file__).parents[1] / "benchmarks" / "bench_nonlinear.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    monkeypatch.setattr(script, "run_nonlinear_benchmark",
                        lambda *a, **k: "# a report\n" + "| row |\n" * 200)
    before = _old_files(tmp_path, "nonlinear.md")
    hit = disk_fills_up(tmp_path, "nonlinear.md", room=100)
    with pytest.raises(OSError, match="No space left on device"):
        script.main(["--quick", "--out", str(tmp_path)])
    assert hit == ["nonlinear.md"]
    _assert_untouched(tmp_path, before, "nonlinear.md")


# -- the CLI's fit --report, against the kernel's own file-size limit -----------------------
def _limit_file_size(limit: int) -> Callable[[], None]:
    def preexec() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of a core dump
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return preexec


def _fit_with_report(tmp_path: Path, limit: int) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*CLI, "fit", "rig.csv", "-o", "model.json", "--report", "report", "--force"],
        capture_output=True, text=True, cwd=tmp_path, timeout=300,
        preexec_fn=_limit_file_size(limit))


@pytest.mark.parametrize(("limit", "failing"), [(1000, "model.json"),
                                                (20_000, "torque_map.png")])
def test_fit_report_past_the_file_size_limit_keeps_the_old_files(torque_map, tmp_path, limit,
                                                                 failing):
    """The kernel refuses to grow any file past ``limit`` bytes (RLIMIT_FSIZE): the model
    (≈ 2 KB) fails at 1 KB, the first report figure (≈ 60 KB) at 20 KB."""
    torque_map.to_csv(tmp_path / "rig.csv")
    names = ["torque_map.png", "fit.png", "residuals.png", "stiffness.png", "hysteresis.png"]
    before_model = _old_files(tmp_path, "model.json")
    before = _old_files(tmp_path / "report", *names)
    run = _fit_with_report(tmp_path, limit)
    assert run.returncode != 0 and "Traceback" not in run.stderr, run.stderr
    folder, old = ((tmp_path, before_model) if failing == "model.json"
                   else (tmp_path / "report", before))
    _assert_untouched(folder, old, failing)
    assert "File too large" in run.stderr and failing in run.stderr
    if failing == "model.json":
        _assert_untouched(tmp_path / "report", before, "fit.png")
    else:  # the model fitted in the same run was written, whole
        assert RECModel.load(tmp_path / "model.json").metadata["source"] == "rig.csv"


# -- the atomic writer itself -------------------------------------------------------------------
def test_an_interrupted_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    from recopt._atomic import atomic_open

    before = _old_files(tmp_path, "a.txt")
    with pytest.raises(KeyboardInterrupt):
        with atomic_open(tmp_path / "a.txt") as fh:
            fh.write("new")
            raise KeyboardInterrupt
    _assert_untouched(tmp_path, before, "a.txt")


def test_replacing_keeps_the_permission_bits_and_a_new_file_follows_the_umask(tmp_path):
    from recopt._atomic import write_bytes, write_text

    old = tmp_path / "old.json"
    old.write_bytes(OLD)
    old.chmod(0o640)
    write_text(old, "new")
    assert stat.S_IMODE(old.stat().st_mode) == 0o640 and old.read_text() == "new"
    mask = os.umask(0o027)
    try:
        write_bytes(tmp_path / "new.bin", b"\x00")
    finally:
        os.umask(mask)
    assert stat.S_IMODE((tmp_path / "new.bin").stat().st_mode) == 0o640  # 0666 & ~027


def test_a_symlink_stays_a_link_and_a_device_is_written_in_place(tmp_path):
    from recopt._atomic import write_text

    real = tmp_path / "real.csv"
    real.write_bytes(OLD)
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"
    write_text(os.devnull, "discarded")
    assert Path(os.devnull).is_char_device()
    with pytest.raises(IsADirectoryError):
        write_text(tmp_path, "x")


def test_a_figure_gets_the_format_of_its_suffix(tmp_path):
    import matplotlib.pyplot as plt

    from recopt._atomic import save_figure

    fig = plt.figure()
    try:
        assert save_figure(fig, tmp_path / "f.pdf").read_bytes().startswith(b"%PDF")
        assert save_figure(fig, tmp_path / "f.SVG").read_bytes().lstrip().startswith(b"<?xml")
        path = save_figure(fig, tmp_path / "f", dpi=20)
        assert path == tmp_path / "f.png" and path.read_bytes().startswith(b"\x89PNG")
        with pytest.raises(ValueError, match="Format 'bogus' is not supported"):
            save_figure(fig, tmp_path / "f.bogus")
    finally:
        plt.close(fig)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.SVG", "f.pdf", "f.png"]


needs_cc = pytest.mark.skipif(find_c_compiler() is None, reason="no C compiler on PATH")


@needs_cc
def test_an_export_replaced_in_place_still_compiles(model, tmp_path):
    """The header and the source replaced over an older export are the new ones, whole."""
    (tmp_path / "act.h").write_bytes(OLD)
    (tmp_path / "act.c").write_bytes(OLD)
    paths = export_c(recopt.Allocator(model), tmp_path, prefix="act")
    obj = tmp_path / "act.o"
    subprocess.run([find_c_compiler(), "-c", str(paths["source"]), "-o", str(obj)],
                   check=True, capture_output=True, timeout=120)
    assert obj.stat().st_size > 0
    assert "act_allocate" in paths["header"].read_text(encoding="utf-8")
