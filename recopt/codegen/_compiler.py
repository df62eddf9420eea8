"""The C compiler and recopt's cache of what it builds: which compiler, with which
flags, and a shared library built once into the cache and moved into place atomically.
Used by the C export's compiled allocator, the Cortex-M4F harness and the CSV scanner;
it takes C text and knows nothing of where the text comes from."""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from .. import _cache
from ..errors import ConfigurationError

__all__ = ["SINGLE_FLAGS", "STRICT_FLAGS", "build_library", "cached_library",
           "compiler_identity", "find_c_compiler"]

#: Flags the generated code must compile cleanly with (and is tested with).
STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror")
#: And a single-precision export with these: no float is silently promoted to double.
SINGLE_FLAGS = ("-Wdouble-promotion", "-Wconversion", "-Wfloat-equal")

def find_c_compiler() -> str | None:
    """The C compiler to use: ``$CC``, else the first of cc, gcc, clang on PATH."""
    cc = os.environ.get("CC")
    if cc and shutil.which(cc):
        return shutil.which(cc)
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


@functools.cache
def compiler_identity(cc: str) -> str:
    """The compiler's path and version banner: part of the cache key, since another
    compiler behind the same name builds another library."""
    try:
        r = subprocess.run([cc, "--version"], capture_output=True, text=True, check=False,
                           timeout=30)
        banner = r.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        banner = ""
    return f"{os.path.realpath(cc)}\n{banner}"


def cached_library(name: str, cache_dir: str | os.PathLike[str] | None = None
                   ) -> tuple[Path, Path, bool]:
    """Where the library file ``name`` is, or is to be built: ``(root, path, found)``.

    ``root`` is the trusted cache (``cache_dir``, else recopt's), or the private one if
    the cache is not the user's own; a file at ``path`` that is not the user's own is not
    used (one warning) and the private cache takes its place. ``found``: a checked file
    is there, now marked as used (for the eviction's order)."""
    root = _cache.trusted_root(cache_dir) or _cache.private_dir()
    path = root / name
    try:
        found = _cache.check_file(path)
    except _cache.UntrustedCacheError as e:  # not loaded: built in the private cache
        root = _cache.private_dir()
        _cache.warn_once(path, str(e), root)
        path = root / name
        found = _cache.check_file(path)
    if found is not None:
        _cache.touch(path)
    return root, path, found is not None


def build_library(cc: str, flags: tuple[str, ...], header: str, source: str, driver: str,
                  prefix: str, root: Path, lib_path: Path) -> None:
    """Compile into a private temporary folder inside ``root`` and move the library into
    place atomically (mode 0600, flushed first), so no process ever loads half a file."""
    with tempfile.TemporaryDirectory(dir=root, prefix=_cache.TEMP_PREFIX) as tmp:
        t = Path(tmp)
        for name, text in ((f"{prefix}.h", header), (f"{prefix}.c", source),
                           ("driver.c", driver)):
            fd = os.open(t / name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
        built = t / "lib.so"
        cmd = [cc, *flags, "-o", str(built), str(t / f"{prefix}.c"), str(t / "driver.c"),
               "-lm"]
        r = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if r.returncode != 0:
            raise ConfigurationError(f"the C compiler rejected the generated code "
                                     f"({' '.join(cmd)}):\n{r.stderr.strip()}")
        fd = os.open(built, os.O_RDONLY)
        try:
            os.fchmod(fd, 0o600)
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(built, lib_path)  # atomic: concurrent builds do not clash
