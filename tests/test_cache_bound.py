"""The cache is bounded (issue 22, item 9): ``$RECOPT_CACHE_MAX_BYTES`` (default 256 MiB)
caps the libraries and numba's entries under the root, the least recently used go first,
and the test suite runs on a temporary cache of its own."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

import recopt
from recopt import Allocator, ConfigurationError
from recopt.codegen import compile_library, find_c_compiler

needs_cc = pytest.mark.skipif(find_c_compiler() is None, reason="no C compiler on PATH")


def _age(path: Path, seconds: float) -> None:
    t = time.time() - seconds
    os.utime(path, (t, t))


def _numba_entry(root: Path, name: str, size: int) -> list[Path]:
    sub = root / "numba" / "allocation_0"
    sub.mkdir(parents=True, exist_ok=True, mode=0o700)
    files = [sub / f"{name}.nbi", sub / f"{name}.1.nbc", sub / f"{name}.2.nbc"]
    for f in files:
        f.write_bytes(b"\0" * size)
    return files


@needs_cc
def test_the_cache_is_capped_and_the_least_recently_used_go_first(model, tmp_path,
                                                                  monkeypatch):
    from recopt.codegen._compile_library import input_name

    root = tmp_path / "cache"
    a, b, c = (Allocator(model, p_max=p) for p in (6.0, 5.0, 4.5))
    lib_a = compile_library(a, cache_dir=root)
    lib_b = compile_library(b, cache_dir=root)
    old_numba = _numba_entry(root, "old", 1000)
    notes = root / "notes.txt"  # not recopt's: never removed
    notes.write_bytes(b"x" * 100_000)
    stale = root / ".recopt-tmp-killed"  # a build a killed process left behind
    stale.mkdir()
    for path, age in [(lib_a.path, 300), (lib_b.path, 200), (notes, 10**6), (stale, 7200),
                      *((f, 400) for f in old_numba)]:
        _age(path, age)
    assert compile_library(a, cache_dir=root).path == lib_a.path  # used again: now newest
    size = lib_a.path.stat().st_size
    # room for three libraries and nothing else: the numba entry (all its files, the
    # oldest) and library b (older than a's use) go when c is written
    monkeypatch.setenv("RECOPT_CACHE_MAX_BYTES", str(3 * size - size // 2))
    lib_c = compile_library(c, cache_dir=root)
    # each library with the index that finds it by its inputs (codegen._compile_library):
    # b's went with it
    indexes = [input_name(x, None, "recopt", ("-O2",), "double") for x in (a, c)]
    assert sorted(p.name for p in root.iterdir() if p.is_file()) == sorted(
        [lib_a.path.name, lib_c.path.name, "notes.txt", *indexes])
    assert not any(f.exists() for f in old_numba) and not stale.exists()
    assert not (root / input_name(b, None, "recopt", ("-O2",), "double")).exists()
    # the evicted library is still loaded and works (the mapping outlives the file): the
    # C agrees with the Python allocator bit for bit
    res = b.allocate(0.3, 5.0, 20.0)
    assert lib_b.allocate(0.3, 5.0, 20.0)[:2] == (res.p1, res.p2)


def test_numba_entries_are_capped_when_numba_is_pointed_at_the_cache(tmp_path,
                                                                      monkeypatch):
    from recopt._cache import numba_dir

    root = tmp_path / "cache"
    entries = {name: _numba_entry(root, name, 10_000) for name in ("a", "b", "c")}
    for age, name in enumerate("bac"):  # b was used last, c first ...
        for f in entries[name]:
            _age(f, 100 * (age + 1))
    _age(entries["c"][0], 10)  # ... but c's index was marked as used since: a is the oldest
    monkeypatch.setenv("RECOPT_CACHE_DIR", str(root))
    monkeypatch.setenv("RECOPT_CACHE_MAX_BYTES", "60000")
    assert numba_dir() == root / "numba"
    assert {n: [f.exists() for f in fs] for n, fs in entries.items()} == {
        "a": [False] * 3, "b": [True] * 3, "c": [True] * 3}


def test_the_default_cap_and_a_cap_that_is_not_a_number(monkeypatch, model):
    from recopt._cache import max_bytes

    monkeypatch.delenv("RECOPT_CACHE_MAX_BYTES", raising=False)
    assert max_bytes() == 256 * 2**20
    monkeypatch.setenv("RECOPT_CACHE_MAX_BYTES", "12MB")
    with pytest.raises(ConfigurationError, match=r"RECOPT_CACHE_MAX_BYTES must be a whole "
                                                 r"number of bytes \(e\.g\. 268435456\), "
                                                 r"not '12MB'"):
        compile_library(Allocator(model))


def test_loading_a_library_marks_it_as_used(model, tmp_path):
    if find_c_compiler() is None:
        pytest.skip("no C compiler on PATH")
    lib = compile_library(Allocator(model), cache_dir=tmp_path)
    _age(lib.path, 3600)
    before = time.time()
    compile_library(Allocator(model), cache_dir=tmp_path)
    assert lib.path.stat().st_mtime >= before - 1


def test_the_suite_uses_its_own_temporary_cache(model):
    """conftest.py points RECOPT_CACHE_DIR at a folder of this session before recopt is
    imported; subprocesses inherit it."""
    root = recopt._cache.cache_root()
    assert root.name.startswith("recopt-test-cache-")
    assert root.parent == Path(tempfile.gettempdir())
    assert root != Path.home() / ".cache" / "recopt"
    r = subprocess.run([sys.executable, "-c", "import recopt._cache as c; "
                        "print(c.cache_root())"], capture_output=True, text=True, check=True,
                       timeout=120)
    assert r.stdout.strip() == str(root)
    Allocator(model).allocate(0.3, 5.0, 20.0)
    from recopt.allocation._jit import cache_dir

    assert cache_dir() == str(root / "numba") and any((root / "numba").rglob("*.nbi"))


_BUILD_TWO = """
import sys
import recopt
from recopt.codegen import compile_library
m = recopt.RECModel.load(sys.argv[1])
for p_max in map(float, sys.argv[3:]):
    a = recopt.Allocator(m, p_max=p_max, method="compiled", options={"cache_dir": sys.argv[2]})
    r = a.allocate(0.3, 5.0, 20.0)
    print(p_max, r.p1, r.p2)
"""


@needs_cc
def test_processes_evicting_each_others_libraries_all_load_theirs(model, tmp_path):
    """A cap of 0 keeps only the newest library: every process's eviction removes the
    others' files, before or after they are loaded, and none of them fails."""
    path = model.save(tmp_path / "m.json")
    root = tmp_path / "cache"
    env = {**os.environ, "RECOPT_CACHE_MAX_BYTES": "0"}
    runs = [("5.0", "4.0"), ("4.5", "5.0"), ("4.0", "4.5")]
    procs = [subprocess.Popen([sys.executable, "-c", _BUILD_TWO, str(path), str(root), *ps],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=env) for ps in runs]
    outs = [p.communicate(timeout=600) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], [err for _, err in outs]
    for (out, _), ps in zip(outs, runs):
        got = [line.split() for line in out.splitlines()]
        want = []
        for p_max in ps:
            r = Allocator(model, p_max=float(p_max)).allocate(0.3, 5.0, 20.0)
            want.append([str(float(p_max)), repr(r.p1), repr(r.p2)])
        assert got == want
    assert len(list(root.glob("*.so"))) >= 1
