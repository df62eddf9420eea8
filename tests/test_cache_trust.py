"""The cache is used only if it is the user's own (issue 22, item 10): a library or a numba
index that another local user could have planted is never loaded, one CacheWarning says
why, and a private temporary cache takes its place. The tests run as root, so "another
user" is a file or folder chown-ed to a uid that is not ours."""

from __future__ import annotations

import json
import os
import pickle
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import recopt
from recopt import Allocator
from recopt.codegen import compile_library, find_c_compiler
from recopt.errors import CacheWarning

CC = find_c_compiler()
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc, gcc, clang) on PATH")
needs_chown = pytest.mark.skipif(os.geteuid() != 0, reason="planting another user's file "
                                 "needs root (chown)")
OTHER = os.geteuid() + 4242  # a uid that is not ours

EVIL_C = r"""
#include <stdio.h>
__attribute__((constructor)) static void planted(void) {
    FILE *f = fopen("@FLAG@", "w");
    if (f) { fputs("planted code ran", f); fclose(f); }
}
"""


def _mode(path: Path) -> int:
    return stat.S_IMODE(os.lstat(path).st_mode)


def _plant_library(path: Path, flag: Path, owner: int = OTHER, mode: int = 0o755) -> None:
    """A shared library at ``path`` whose constructor writes ``flag`` when it is loaded."""
    src = path.parent / "evil.c"
    src.write_text(EVIL_C.replace("@FLAG@", str(flag)))
    subprocess.run([CC, "-shared", "-fPIC", "-o", str(path), str(src)], check=True)
    src.unlink()
    os.chown(path, owner, owner)
    os.chmod(path, mode)


def _shared_folder(path: Path) -> Path:
    path.mkdir()
    path.chmod(0o1777)  # like /tmp: everybody may create files in it
    return path


def _same_answers(lib, model) -> None:
    th, tq, kk = np.linspace(0.05, 0.7, 9), np.linspace(-30, 30, 9), np.full(9, 20.0)
    got = lib.allocate_batch(th, tq, kk)
    ref = Allocator(model).allocate_batch(th, tq, kk)
    assert np.array_equal(got["p1"], ref.p1) and np.array_equal(got["p2"], ref.p2)


@needs_cc
@needs_chown
def test_a_library_planted_in_a_shared_cache_is_not_loaded(model, tmp_path):
    """The issue's reproduction: a library at the key's path in a mode-1777 folder ran its
    constructor in the process. The key is the one compile_library computes (it builds the
    same library into a cache of our own first)."""
    alloc = Allocator(model)
    name = compile_library(alloc, cache_dir=tmp_path / "own").path.name
    shared = _shared_folder(tmp_path / "shared")
    flag = tmp_path / "PLANTED_CODE_RAN"
    _plant_library(shared / name, flag)
    with pytest.warns(CacheWarning, match=rf"cache {shared}: it is writable by others "
                                          r"\(mode 1777\)\. Nothing is loaded from it"):
        lib = compile_library(alloc, cache_dir=shared)
    assert not flag.exists()
    assert lib.path.parent != shared and lib.path.name == name
    _same_answers(lib, model)


def _numba_index_pickle(flag: Path) -> bytes:
    """What numba's index loader unpickles first (the version): here a call that writes
    ``flag``, so the test sees whether the index was unpickled."""

    class Planted:
        def __reduce__(self):
            return (exec, (f"open({str(flag)!r}, 'w').write('planted index unpickled')",))

    return pickle.dumps(Planted())


_SCRIPT = """
import json, sys, warnings
import recopt
from recopt.allocation._jit import cache_dir
m = recopt.RECModel.load(sys.argv[1])
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    a = recopt.Allocator(m, method="exact")
    r = a.allocate(0.3, 5.0, 20.0)
print(json.dumps({"cache_dir": cache_dir(), "p": [r.p1, r.p2],
                  "warnings": [f"{w.category.__name__}: {w.message}" for w in caught]}))
"""


def test_a_numba_index_planted_in_a_shared_cache_is_not_unpickled(model, tmp_path):
    """numba's index files are pickles. The planted ones are copies of the real index
    names (from this session's cache), each a pickle that writes a flag when loaded."""
    Allocator(model).allocate(0.3, 5.0, 20.0)  # this session's cache holds the pipeline
    own = recopt._cache.cache_root() / "numba"
    indexes = list(own.rglob("*.nbi"))
    assert any("allocate_one" in p.name for p in indexes)
    shared = _shared_folder(tmp_path / "shared")
    flag = tmp_path / "PLANTED_INDEX_UNPICKLED"
    shutil.copytree(own, shared / "numba")
    for index in (shared / "numba").rglob("*.nbi"):
        index.write_bytes(_numba_index_pickle(flag))
    path = model.save(tmp_path / "m.json")
    r = subprocess.run([sys.executable, "-c", _SCRIPT, str(path)], capture_output=True,
                       text=True, timeout=600, check=False,
                       env={**os.environ, "RECOPT_CACHE_DIR": str(shared)})
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert not flag.exists()
    assert out["warnings"] == [
        f"CacheWarning: recopt does not use the cache {shared}: it is writable by others "
        f"(mode 1777). Nothing is loaded from it; this process uses a private temporary "
        f"cache ({Path(out['cache_dir']).parent}) and compiles again. Use a folder of your "
        f"own (chmod go-w, or set RECOPT_CACHE_DIR)."]
    assert not out["cache_dir"].startswith(str(shared))
    res = Allocator(model).allocate(0.3, 5.0, 20.0)
    assert out["p"] == [res.p1, res.p2]


# -- which folders and files are refused, and why -----------------------------------------
def _group_writable_root(tmp: Path) -> Path:
    root = tmp / "cache"
    root.mkdir(mode=0o700)
    root.chmod(0o770)
    return root


def _foreign_root(tmp: Path) -> Path:
    root = tmp / "cache"
    root.mkdir(mode=0o700)
    os.chown(root, OTHER, OTHER)
    return root


def _below_a_writable_folder(tmp: Path) -> Path:
    parent = tmp / "open"
    parent.mkdir()
    parent.chmod(0o777)  # no sticky bit: anyone may rename what is in it
    (parent / "cache").mkdir(mode=0o700)
    return parent / "cache"


def _below_a_foreign_folder(tmp: Path) -> Path:
    parent = tmp / "theirs"
    parent.mkdir(mode=0o755)
    (parent / "cache").mkdir(mode=0o700)
    os.chown(parent, OTHER, OTHER)
    return parent / "cache"


def _foreign_link(tmp: Path) -> Path:
    (tmp / "target").mkdir(mode=0o700)
    (tmp / "cache").symlink_to(tmp / "target")
    os.lchown(tmp / "cache", OTHER, OTHER)
    return tmp / "cache"


@needs_chown
@pytest.mark.parametrize(("make", "why"), [
    (_group_writable_root, r"it is writable by others \(mode 0770\)"),
    (_foreign_root, rf"it is owned by uid {OTHER}, not by you \(uid {os.geteuid()}\)"),
    (_below_a_writable_folder, r"the folder above it, \S+/open, is writable by others "
                               r"without the sticky bit \(mode 0777\), so they could "
                               r"replace the cache"),
    (_below_a_foreign_folder, rf"the folder above it, \S+/theirs, is owned by uid {OTHER}, "
                              r"who could replace the cache"),
    (_foreign_link, rf"it is a symbolic link owned by uid {OTHER}"),
])
def test_a_cache_root_that_is_not_the_users_own_is_refused(tmp_path, make, why):
    from recopt._cache import private_dir, trusted_root

    root = make(tmp_path)
    with pytest.warns(CacheWarning, match=rf"cache {root}: {why}\.") as caught:
        assert trusted_root(root) == private_dir()
        assert trusted_root(root) == private_dir()  # and says so once
    assert len(caught) == 1
    assert _mode(private_dir()) == 0o700 and not str(private_dir()).startswith(str(tmp_path))


def test_a_root_of_the_users_own_below_a_sticky_folder_is_used(tmp_path):
    """(Like ~/.cache, or a folder of one's own in /tmp; warnings are errors here.)"""
    from recopt._cache import trusted_root

    sticky = _shared_folder(tmp_path / "tmp")
    link = tmp_path / "link"
    link.symlink_to(sticky / "mine")
    assert trusted_root(link) == sticky / "mine"  # created, 0700, and the link resolved
    assert _mode(sticky / "mine") == 0o700


def _library_group_writable(path: Path, flag: Path) -> str:
    _plant_library(path, flag, owner=os.geteuid(), mode=0o664)
    return r"is writable by others \(mode 0664\)"


def _library_foreign(path: Path, flag: Path) -> str:
    _plant_library(path, flag, owner=OTHER, mode=0o600)
    return rf"is owned by uid {OTHER}, not by you \(uid {os.geteuid()}\)"


def _library_link(path: Path, flag: Path) -> str:
    real = path.parent.parent / "elsewhere.so"
    _plant_library(real, flag, owner=os.geteuid(), mode=0o600)
    path.symlink_to(real)
    return "is a symbolic link"


@needs_cc
@needs_chown
@pytest.mark.parametrize("planted", [_library_group_writable, _library_foreign,
                                     _library_link])
def test_a_library_that_is_not_the_users_own_is_not_loaded(model, tmp_path, planted):
    alloc = Allocator(model)
    # (another folder: the process has loaded that path, and dlopen would hand back the
    # loaded library for the same path without reading the file)
    name = compile_library(alloc, cache_dir=tmp_path / "own").path.name
    root = tmp_path / "cache"
    root.mkdir(mode=0o700)
    flag = tmp_path / "PLANTED_CODE_RAN"
    why = planted(root / name, flag)
    with pytest.warns(CacheWarning, match=rf"cache {root / name}: it {why}\."):
        lib = compile_library(alloc, cache_dir=root)
    assert not flag.exists() and lib.path.parent != root
    _same_answers(lib, model)


def _numba_file_foreign(numba: Path) -> str:
    index = numba / "allocation_0" / "x.nbi"
    os.chown(index, OTHER, OTHER)
    return rf"{index} is owned by uid {OTHER}, not by you \(uid {os.geteuid()}\)"


def _numba_folder_group_writable(numba: Path) -> str:
    (numba / "allocation_0").chmod(0o770)
    return rf"{numba / 'allocation_0'} is writable by others \(mode 0770\)"


def _numba_special_file(numba: Path) -> str:
    os.mkfifo(numba / "allocation_0" / "y.nbi", 0o600)
    return rf"{numba / 'allocation_0' / 'y.nbi'} is not a regular file"


@needs_chown
@pytest.mark.parametrize("spoil", [_numba_file_foreign, _numba_folder_group_writable,
                                   _numba_special_file])
def test_numba_is_pointed_at_a_private_folder_if_its_cache_is_not_the_users_own(
        tmp_path, monkeypatch, spoil):
    from recopt._cache import numba_dir, private_dir

    numba = tmp_path / "cache" / "numba"
    (numba / "allocation_0").mkdir(mode=0o700, parents=True)
    (numba / "allocation_0" / "x.nbi").write_bytes(_numba_index_pickle(tmp_path / "flag"))
    (numba / "allocation_0" / "x.nbi").chmod(0o600)
    monkeypatch.setenv("RECOPT_CACHE_DIR", str(tmp_path / "cache"))
    assert numba_dir() == numba  # all ours: used
    why = spoil(numba)
    with pytest.warns(CacheWarning, match=rf"cache {numba}: {why}\."):
        assert numba_dir() == private_dir() / "numba"
    assert not (tmp_path / "flag").exists()


# -- what recopt creates ------------------------------------------------------------------
@needs_cc
def test_recopt_creates_its_folders_0700_and_its_files_0600(model, tmp_path):
    from recopt.codegen._compile_library import input_name

    root = tmp_path / "a" / "b" / "cache"
    lib = compile_library(Allocator(model), cache_dir=root)
    assert [_mode(d) for d in (tmp_path / "a", tmp_path / "a" / "b", root)] == [0o700] * 3
    # the library and the index that finds it by its inputs (codegen._compile_library)
    index = input_name(Allocator(model), None, "recopt", ("-O2",), "double")
    assert sorted(os.listdir(root)) == sorted([lib.path.name, index])
    assert _mode(lib.path) == 0o600 and _mode(root / index) == 0o600
    # numba's cache in this session's root, written by this process or an earlier one
    Allocator(model).allocate(0.3, 5.0, 20.0)
    numba = recopt._cache.cache_root() / "numba"
    modes = {p: _mode(p) for p in [numba, *numba.rglob("*")]}
    assert any(p.suffix == ".nbi" for p in modes)
    assert {p: m for p, m in modes.items() if m != (0o700 if p.is_dir() else 0o600)} == {}


_COMPILED = """
import sys
import recopt
m = recopt.RECModel.load(sys.argv[1])
a = recopt.Allocator(m, method="compiled", options={"cache_dir": sys.argv[2]})
r = a.allocate(0.3, 5.0, 20.0)
print(r.p1, r.p2)
"""


@needs_cc
def test_a_cached_library_cut_short_is_built_again(model, tmp_path):
    """(An atomic write never leaves half a library; a crash of the machine between the
    write and its flush could, and the next process must not fail on it.)"""
    root = tmp_path / "cache"
    res = Allocator(model, method="compiled", options={"cache_dir": root}).allocate(
        0.3, 5.0, 20.0)
    [path] = root.glob("*.so")
    cut = tmp_path / "cut.so"
    cut.write_bytes(path.read_bytes()[:100])
    cut.chmod(0o600)
    os.replace(cut, path)
    model_path = model.save(tmp_path / "m.json")
    r = subprocess.run([sys.executable, "-c", _COMPILED, str(model_path), str(root)],
                       capture_output=True, text=True, timeout=600, check=False)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == [repr(res.p1), repr(res.p2)]
    assert root.glob("*.so") and path.stat().st_size > 100
