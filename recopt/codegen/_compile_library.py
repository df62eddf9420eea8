"""The exported allocator as a loaded shared library: :func:`generate_c`, then the
compiler and cache layer of :mod:`._build`.

A library is cached under a hash of its C text; generating that text takes a spline model
longer than everything else a fresh process does before its first allocation (the knot
cells by scipy, ≈ 0.7 s with scipy's import). So a built library is also found by a hash
of what the text is generated from (:func:`input_name`: the model's file document, the
settings, the prefix, precision and flags, the compiler and the source of the packages
that generate and define the C): an index file ``<prefix>_<that hash>.inputs`` beside the
library holds its name, and a later process with the same inputs loads the library
without generating anything. The index belongs to its library's cache entry (trusted,
marked as used and evicted with it, :mod:`recopt._cache`).
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from pathlib import Path
from typing import Any

from .. import _cache
from ..allocation import family_of
from ._build import CompiledLibrary, compiled_library
from ._export import generate_c

__all__ = ["compile_library", "input_name"]

#: The parts of the package whose source the generated C depends on (its fingerprint).
_GENERATING = ("codegen", "allocation", "model")


def compile_library(model: Any, settings: Any = None, prefix: str = "recopt",
                    cache_dir: str | os.PathLike[str] | None = None,
                    extra_flags: tuple[str, ...] = ("-O2",),
                    precision: str = "double") -> CompiledLibrary:
    """Export the exact allocator to C, compile it as a shared library (cached), load it.

    The cache key is a hash of the generated code, the driver, the flags and the compiler,
    so a model or a setting that changes gives a new library. Method ``compiled`` uses
    this with its settings (no numba compilation is needed for C). A library built once
    is found again without generating the code, by a hash of the inputs
    (:func:`input_name`).

    Parameters
    ----------
    model : ModelLike or Allocator
        The model (then ``settings`` is needed), or an ``exact`` Allocator carrying both.
    settings : AllocatorSettings, optional
        Bounds, weights and priority to bake in (no rate limit).
    prefix : str
        C identifier prefixing every public name.
    cache_dir : path, optional
        Where built libraries are kept (default: ``$RECOPT_CACHE_DIR`` or
        ``~/.cache/recopt``). Used only if it is the user's own (see
        :mod:`recopt._cache`), else a private temporary folder is, with a
        :class:`~recopt.errors.CacheWarning`; kept to ``$RECOPT_CACHE_MAX_BYTES``
        (default 256 MiB) by removing the least recently used entries.
    extra_flags : tuple of str
        Compiler flags beyond the strict ones.
    precision : {"double", "single"}
        The C type of the export (see :func:`recopt.codegen.generate_c`); a single
        library is also built with ``-Wdouble-promotion -Wconversion``, so no float
        operation is silently done in double.

    Raises
    ------
    BackendUnavailableError
        Without a C compiler.
    ConfigurationError
        If the compiler rejects the code (with its output), or
        ``$RECOPT_CACHE_MAX_BYTES`` is not a whole number.
    """
    model_ = getattr(model, "model", model)  # an Allocator carries its model
    nonlinear = not family_of(model_).linear_in_pressure
    index = input_name(model, settings, prefix, extra_flags, precision)
    if index is not None:
        found = _load_indexed(index, cache_dir, prefix, precision, nonlinear)
        if found is not None:
            return found
    header, source = generate_c(model, settings, prefix, precision=precision)
    library = compiled_library(header, source, prefix, cache_dir, extra_flags, precision,
                               nonlinear)
    if index is not None and not _cache.is_private(library.path.parent):
        _write_index(library.path, index)
    return library


def input_name(model: Any, settings: Any, prefix: str, extra_flags: tuple[str, ...],
               precision: str) -> str | None:
    """The name of the index file of the library these inputs generate (see the module),
    or None where they have no stable text: a model that is not one of recopt's classes,
    or no C compiler.

    Parameters
    ----------
    model : ModelLike or Allocator
        As for :func:`compile_library`.
    settings : AllocatorSettings or None
        As for :func:`compile_library`.
    prefix, extra_flags, precision
        As for :func:`compile_library`.

    Returns
    -------
    str or None
        ``<prefix>_<32 hex digits>.inputs``.
    """
    from ..model._schema import model_to_dict, spline_to_dict
    from ._compiler import SINGLE_FLAGS, STRICT_FLAGS, compiler_identity, find_c_compiler

    if settings is None and hasattr(model, "settings"):  # an Allocator
        settings = model.settings
    model = getattr(model, "model", model)
    cc = find_c_compiler()
    if cc is None or settings is None or not isinstance(prefix, str):
        return None
    from ..model import RECModel, SplineModel

    if type(model) is RECModel:
        doc = model_to_dict(model)
    elif type(model) is SplineModel:
        doc = spline_to_dict(model)
    else:
        return None
    try:
        text = json.dumps([doc, _settings_document(settings), prefix, list(extra_flags),
                           precision, list(STRICT_FLAGS), list(SINGLE_FLAGS),
                           compiler_identity(cc), _source_fingerprint()],
                          sort_keys=True, allow_nan=True, default=repr)
    except (TypeError, ValueError):
        return None
    key = hashlib.sha256(text.encode()).hexdigest()[:32]
    return f"{prefix}_{key}.inputs"


def _settings_document(settings: Any) -> Any:
    """The settings as plain data (every field, the options included)."""
    import dataclasses

    if dataclasses.is_dataclass(settings) and not isinstance(settings, type):
        return {f.name: getattr(settings, f.name) for f in dataclasses.fields(settings)}
    return repr(settings)


@functools.cache
def _source_fingerprint() -> str:
    """A hash of the source of the packages that generate the C and define what it
    computes (:data:`_GENERATING`) and of the version: a changed recopt never loads a
    library generated by another."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256((root / "_version.py").read_bytes())
    for part in _GENERATING:
        for path in sorted((root / part).rglob("*")):
            if path.suffix in (".py", ".c", ".h") and path.is_file():
                h.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    return h.hexdigest()


def _load_indexed(index: str, cache_dir: str | os.PathLike[str] | None, prefix: str,
                  precision: str, nonlinear: bool) -> CompiledLibrary | None:
    """The library the index file ``index`` names, loaded, or None (no index, no such
    library, either not the user's, or not loadable: the library is then generated and
    built as without an index)."""
    root = _cache.trusted_root(cache_dir)
    if root is None:
        return None
    path = root / index
    try:
        if _cache.check_file(path) is None:
            return None
        name = _cache.library_of_index(path)
        if name is None or _cache.check_file(root / name) is None:
            return None
    except _cache.UntrustedCacheError:
        return None  # the full path warns about it and builds in the private cache
    try:
        library = CompiledLibrary(root / name, prefix, precision, nonlinear)
    except (OSError, AttributeError):
        return None
    _cache.touch(root / name)
    _cache.touch(path)
    return library


def _write_index(library: Path, index: str) -> None:
    """Write the index file ``index`` beside ``library``, holding its name (mode 0600,
    atomically: a reader sees the old index or the new one); nothing where it cannot be
    written (the next process then generates the C again)."""
    target = library.parent / index
    temp = library.parent / f"{_cache.TEMP_PREFIX}{index}.{os.getpid()}"
    try:
        fd = os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w", encoding="ascii") as f:
            f.write(library.name + "\n")
        os.replace(temp, target)
    except OSError:
        try:
            os.unlink(temp)
        except OSError:
            pass
