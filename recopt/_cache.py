"""Where recopt keeps what it builds once per machine (compiled C libraries, numba's
compiled pipeline), whether it may use it, and how large it may grow.

**Trust.** A compiled library is loaded into the process and numba unpickles its index
and data files, so whoever can write the cache can run code in every process that uses
it. The cache is therefore used only if it is the user's own, as ssh and ccache require
of their directories:

- the root (``$RECOPT_CACHE_DIR``, else ``$XDG_CACHE_HOME/recopt``, else
  ``~/.cache/recopt``) and every folder and file below it that recopt loads are owned by
  the current user and writable by nobody else (no group or other write bit); no
  symbolic link or special file below the root is followed;
- a root that is a symbolic link must itself be the user's; the link is resolved once and
  the real path is used from then on;
- every folder above the real root is owned by the user or by root, and is not writable
  by others unless it has the sticky bit (``/tmp``): otherwise another user could rename
  the root away and put their own in its place.

These together mean that nobody but the user (and root) can change what a checked path
names, so a file checked through its own descriptor can then be loaded by its path.
Anything else is not loaded: one :class:`~recopt.errors.CacheWarning` says why, and a
private temporary cache (``tempfile.mkdtemp``, mode 0700, removed when the process ends)
is used instead. A root that cannot be created or written is not an attack: then there
is no cache (numba compiles in every process; libraries are built in the private
folder), silently. recopt creates its folders with mode 0700 and its files 0600.

**Size.** The root is capped at :func:`max_bytes` (``$RECOPT_CACHE_MAX_BYTES``, default
256 MiB) of the entries recopt knows — ``<prefix>_<key>.so`` libraries (each with the
``<prefix>_<key>.inputs`` files that find it by the inputs of its C) and numba's
``numba/*/<name>.nbi`` index with its ``.nbc`` data files, one entry — and the least
recently used entries are removed first (:func:`evict`). "Used" is the file's
modification time, which recopt sets when it loads an entry (access times are often not
kept: ``noatime``, ``relatime``).
"""

from __future__ import annotations

import atexit
import math
import os
import re
import shutil
import stat
import tempfile
import threading
import time
import warnings
from pathlib import Path

from .errors import CacheWarning, ConfigurationError

__all__ = ["UntrustedCacheError", "cache_root", "check_file", "check_tree", "evict",
           "is_private", "library_of_index", "max_bytes", "numba_dir", "private_dir", "touch",
           "trusted_root", "warn_once"]

#: Default cap of the cache root, bytes (``$RECOPT_CACHE_MAX_BYTES`` overrides it).
DEFAULT_MAX_BYTES = 256 * 2**20
#: Temporaries older than this (s) are left over from a killed process and removed.
STALE_SECONDS = 3600.0

_LIBRARY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*_[0-9a-f]{32}\.so$")
#: An index of a library by the inputs its C is generated from (``<prefix>_<key>.inputs``,
#: holding the library's file name; :mod:`recopt.codegen._compile_library`): part of that
#: library's entry, removed with it; an index whose library is gone is stale.
_INPUTS = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*_[0-9a-f]{32}\.inputs$")
_NUMBA_INDEX = re.compile(r"^(?P<base>.+)\.nbi$")
_NUMBA_DATA = re.compile(r"^(?P<base>.+)\.\d+\.nbc$")
_NUMBA_TEMP = re.compile(r"\.nb[ic]\.tmp\.[0-9a-f]+$")
#: The prefix of recopt's own temporaries in the root (library builds, atomic writes).
TEMP_PREFIX = ".recopt-tmp-"

_lock = threading.Lock()
_private: Path | None = None
_warned: set[str] = set()


class UntrustedCacheError(Exception):
    """A cache folder or file is not the user's own (the message says why)."""


def cache_root() -> Path:
    """``$RECOPT_CACHE_DIR``, else ``$XDG_CACHE_HOME/recopt``, else ``~/.cache/recopt``."""
    base = os.environ.get("RECOPT_CACHE_DIR")
    if base:
        return Path(base)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return Path(xdg) / "recopt" if xdg else Path.home() / ".cache" / "recopt"


def max_bytes() -> int:
    """The size cap of the cache root in bytes: ``$RECOPT_CACHE_MAX_BYTES`` (a whole
    number, 0 keeps only the entry just used), else :data:`DEFAULT_MAX_BYTES`.

    Raises
    ------
    ConfigurationError
        If the variable is set to anything but a whole number of bytes.
    """
    text = os.environ.get("RECOPT_CACHE_MAX_BYTES", "").strip()
    if not text:
        return DEFAULT_MAX_BYTES
    if not re.fullmatch(r"[0-9]{1,19}", text):
        raise ConfigurationError(f"RECOPT_CACHE_MAX_BYTES must be a whole number of bytes "
                                 f"(e.g. 268435456), not {text!r}")
    return int(text)


def _owner_problem(st: os.stat_result) -> str | None:
    """Why an entry with this status is not the user's own, or None."""
    uid = os.geteuid()
    if st.st_uid != uid:
        return f"is owned by uid {st.st_uid}, not by you (uid {uid})"
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return f"is writable by others (mode {stat.S_IMODE(st.st_mode):04o})"
    return None


def _check_ancestors(real: Path) -> None:
    """Raise UntrustedCacheError if a folder above ``real`` lets another user swap it."""
    uid = os.geteuid()
    for parent in real.parents:
        st = os.stat(parent)
        if st.st_uid not in (uid, 0):
            raise UntrustedCacheError(f"the folder above it, {parent}, is owned by uid "
                                      f"{st.st_uid}, who could replace the cache")
        if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH) and not st.st_mode & stat.S_ISVTX:
            raise UntrustedCacheError(f"the folder above it, {parent}, is writable by others "
                                      f"without the sticky bit (mode "
                                      f"{stat.S_IMODE(st.st_mode):04o}), so they could "
                                      f"replace the cache")


def _check_root(root: Path) -> Path:
    """The real path of the root, created (0700) if missing.

    Raises
    ------
    UntrustedCacheError
        If it is not the user's own (see the module docstring).
    OSError
        If it cannot be created, is not a folder or cannot be written.
    """
    if os.path.islink(root):
        owner = os.lstat(root).st_uid
        if owner != os.geteuid():
            raise UntrustedCacheError(f"it is a symbolic link owned by uid {owner}")
    real = Path(os.path.realpath(root))
    if not os.path.lexists(real):
        _make_dirs(real)
    st = os.stat(real)
    if not stat.S_ISDIR(st.st_mode):
        raise NotADirectoryError(f"{real} is not a folder")
    problem = _owner_problem(st)
    if problem:
        raise UntrustedCacheError(f"it {problem}")
    _check_ancestors(real)
    if not os.access(real, os.W_OK | os.X_OK):
        raise PermissionError(f"{real} cannot be written")
    return real


def _make_dirs(path: Path) -> None:
    """Create ``path`` and its missing parents with mode 0700 (``os.makedirs`` gives the
    parents the umask's default)."""
    missing = []
    p = path
    while not os.path.lexists(p):
        missing.append(p)
        if p.parent == p:
            break
        p = p.parent
    for d in reversed(missing):
        try:
            os.mkdir(d, 0o700)
        except FileExistsError:
            pass


def warn_once(where: Path | str, reason: str, private: Path) -> None:
    """The one CacheWarning of this process about ``where``."""
    key = str(where)
    with _lock:
        if key in _warned:
            return
        _warned.add(key)
    warnings.warn(f"recopt does not use the cache {where}: {reason}. Nothing is loaded from "
                  f"it; this process uses a private temporary cache ({private}) and compiles "
                  f"again. Use a folder of your own (chmod go-w, or set RECOPT_CACHE_DIR).",
                  CacheWarning, stacklevel=4)


def is_private(path: Path) -> bool:
    """Whether ``path`` is this process's private temporary cache."""
    return _private is not None and path == _private


def private_dir() -> Path:
    """This process's private temporary cache (mode 0700, removed at exit)."""
    global _private
    with _lock:
        if _private is None:
            _private = Path(tempfile.mkdtemp(prefix="recopt-private-cache-"))
            atexit.register(shutil.rmtree, _private, ignore_errors=True)
        return _private


def trusted_root(cache_dir: str | os.PathLike[str] | None = None) -> Path | None:
    """The cache root to use: ``cache_dir`` (default :func:`cache_root`), checked.

    Returns
    -------
    Path or None
        Its real path if it is the user's own (created, mode 0700, if missing);
        :func:`private_dir` if it is not (with one :class:`~recopt.errors.CacheWarning`
        saying why); None if it cannot be created or written.

    Raises
    ------
    ConfigurationError
        If ``$RECOPT_CACHE_MAX_BYTES`` is not a whole number (see :func:`max_bytes`).
    """
    max_bytes()  # a bad cap is reported whether or not this call writes
    root = Path(cache_dir) if cache_dir is not None else cache_root()
    try:
        return _check_root(root)
    except UntrustedCacheError as e:
        private = private_dir()
        warn_once(root, str(e), private)
        return private
    except OSError:
        return None


def check_file(path: Path) -> os.stat_result | None:
    """The status of the regular file ``path`` if it is the user's own (checked on a
    descriptor opened without following a link, so it is that very file), else raise;
    None if there is none.

    Raises
    ------
    UntrustedCacheError
        A link, a special file, or a file not the user's or writable by others.
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK
                     | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        return None
    except OSError as e:
        if os.path.islink(path):
            raise UntrustedCacheError("it is a symbolic link") from e
        raise UntrustedCacheError(f"it cannot be opened ({e.strerror})") from e
    try:
        st = os.fstat(fd)
    finally:
        os.close(fd)
    if not stat.S_ISREG(st.st_mode):
        raise UntrustedCacheError("it is not a regular file")
    problem = _owner_problem(st)
    if problem:
        raise UntrustedCacheError(f"it {problem}")
    return st


def check_tree(top: Path) -> None:
    """Check ``top`` and every folder and file below it (see the module docstring).

    Raises
    ------
    UntrustedCacheError
        Naming the first entry that is not the user's own.
    """
    if not os.path.lexists(top):
        return
    stack = [top]
    while stack:
        d = stack.pop()
        st = os.lstat(d)
        if not stat.S_ISDIR(st.st_mode):
            raise UntrustedCacheError(f"{d} is not a folder")
        problem = _owner_problem(st)
        if problem:
            raise UntrustedCacheError(f"{d} {problem}")
        with os.scandir(d) as entries:
            for entry in entries:
                est = entry.stat(follow_symlinks=False)
                if stat.S_ISDIR(est.st_mode):
                    stack.append(Path(entry.path))
                    continue
                if not stat.S_ISREG(est.st_mode):
                    raise UntrustedCacheError(f"{entry.path} is not a regular file")
                problem = _owner_problem(est)
                if problem:
                    raise UntrustedCacheError(f"{entry.path} {problem}")


def numba_dir() -> Path | None:
    """The folder numba caches recopt's compiled pipeline in: ``<root>/numba`` if the root
    and everything below that folder are the user's own (then the root is also evicted to
    its cap, once per call), else the private cache's (one warning); None without a
    usable root."""
    root = trusted_root()
    if root is None:
        return None
    path = root / "numba"
    if not is_private(root):
        try:
            check_tree(path)
        except UntrustedCacheError as e:
            private = private_dir()
            warn_once(path, str(e), private)
            path = private / "numba"
        else:
            evict(root)
    try:
        _make_dirs(path)
    except OSError:
        return None
    return path


def touch(path: Path | int) -> None:
    """Mark a cache entry as used now (for :func:`evict`)."""
    try:
        os.utime(path)
    except OSError:  # gone already, or a read-only cache: no use to record
        pass


def _entries(root: Path) -> tuple[dict[str, list[tuple[str, os.stat_result]]], list[str],
                                  dict[str, list[str]]]:
    """recopt's cache entries under ``root`` (key → files), stale temporaries and inputs
    indexes whose library is gone, and the inputs indexes of each library (library →
    index files: removed with it, their few bytes not counted; plain strings: a cache at
    its cap holds thousands of files, and pathlib would triple the time of a scan)."""
    now = time.time()
    entries: dict[str, list[tuple[str, os.stat_result]]] = {}
    stale: list[str] = []
    uid = os.geteuid()

    def scan(d: str, numba_sub: bool) -> None:
        try:
            it = list(os.scandir(d))
        except OSError:
            return
        for e in it:
            try:
                st = e.stat(follow_symlinks=False)
            except OSError:
                continue
            if st.st_uid != uid:
                continue  # never remove what is not the user's
            name = e.name
            if name.startswith(TEMP_PREFIX) or (numba_sub and _NUMBA_TEMP.search(name)):
                if now - st.st_mtime > STALE_SECONDS:
                    stale.append(e.path)
                continue
            if not stat.S_ISREG(st.st_mode):
                continue
            if not numba_sub:
                if _LIBRARY.match(name):
                    entries.setdefault(e.path, []).append((e.path, st))
                elif _INPUTS.match(name):
                    target = library_of_index(Path(e.path))
                    if target is None or not os.path.isfile(os.path.join(d, target)):
                        stale.append(e.path)
                    else:
                        indexes.setdefault(os.path.join(d, target), []).append(e.path)
                continue
            m = _NUMBA_INDEX.match(name) or _NUMBA_DATA.match(name)
            if m:
                entries.setdefault(os.path.join(d, m.group("base")), []).append((e.path, st))

    indexes: dict[str, list[str]] = {}
    scan(str(root), False)
    try:
        subs = [e.path for e in os.scandir(root / "numba") if e.is_dir(follow_symlinks=False)]
    except OSError:
        subs = []
    for sub in subs:
        scan(sub, True)
    return entries, stale, indexes


def library_of_index(path: Path) -> str | None:
    """The library file name an inputs index (``<prefix>_<key>.inputs``) holds, or None
    if it holds no library name (cut short, or not recopt's)."""
    try:
        with open(path, encoding="ascii") as f:
            name = f.read(300).strip()
    except (OSError, UnicodeDecodeError):
        return None
    return name if _LIBRARY.match(name) else None


def evict(root: Path, limit: int | None = None, keep: Path | None = None) -> list[Path]:
    """Remove the least recently used entries of the cache ``root`` until its entries
    total at most ``limit`` bytes (default :func:`max_bytes`), and stale temporaries.

    An entry is a library (its inputs indexes are removed with it), or a numba index with
    its data files; its last use is the
    latest modification time of its files (see :func:`touch`). ``keep`` (the entry just
    written) is never removed, nor any entry used after it (another process's newer use:
    with two evicting at once, each would otherwise remove the other's). Removing a
    library another process has loaded does not disturb it (the mapping stays), and numba
    treats a missing index or data file as not cached.

    Parameters
    ----------
    root : Path
        A trusted cache root.
    limit : int, optional
        Cap in bytes.
    keep : Path, optional
        A library path (or numba entry key) not to remove.

    Returns
    -------
    list of Path
        The files removed, oldest entry first.
    """
    limit = max_bytes() if limit is None else limit
    entries, stale, indexes = _entries(root)
    for path in stale:
        if os.path.isdir(path) and not os.path.islink(path):
            shutil.rmtree(path, ignore_errors=True)
        else:
            try:
                os.unlink(path)
            except OSError:
                pass
    total = sum(st.st_size for files in entries.values() for _, st in files)
    order = sorted(entries, key=lambda k: max(st.st_mtime for _, st in entries[k]))
    removed: list[Path] = []
    keep_key = None if keep is None else str(keep)
    # an entry used after the one kept belongs to another process's newer use: removing it
    # could leave none (two processes evicting at once, each keeping its own)
    newest = (max(st.st_mtime for _, st in entries[keep_key]) if keep_key in entries
              else math.inf)
    for key in order:
        if total <= limit:
            break
        if key == keep_key:
            continue
        if max(st.st_mtime for _, st in entries[key]) > newest:
            break
        for path, st in entries[key]:
            try:
                os.unlink(path)
            except OSError:
                continue
            total -= st.st_size
            removed.append(Path(path))
        for path in indexes.get(key, ()):  # what found the library by its inputs
            try:
                os.unlink(path)
            except OSError:
                continue
            removed.append(Path(path))
    return removed
