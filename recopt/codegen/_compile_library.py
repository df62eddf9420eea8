"""The exported allocator as a loaded shared library: :func:`generate_c`, then the
compiler and cache layer of :mod:`._build`.

A library is cached under a hash of its C text; generating that text takes a spline model
longer than everything else a fresh process does before its first allocation (the knot
cells by scipy, ≈ 0.7 s with scipy's import). So a built library is also linked under a
second name, a hash of what the text is generated from (:func:`input_name`: the model's
file document, the settings, the prefix, precision and flags, the compiler and the source
of the packages that generate and define the C); a later process with the same inputs
loads that file without generating anything.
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
    alias = input_name(model, settings, prefix, extra_flags, precision)
    if alias is not None:
        found = _load_alias(alias, cache_dir, prefix, precision, nonlinear)
        if found is not None:
            return found
    header, source = generate_c(model, settings, prefix, precision=precision)
    library = compiled_library(header, source, prefix, cache_dir, extra_flags, precision,
                               nonlinear)
    if alias is not None:
        _link_alias(library.path, alias)
    return library


def input_name(model: Any, settings: Any, prefix: str, extra_flags: tuple[str, ...],
               precision: str) -> str | None:
    """The second cache name of the library these inputs generate (see the module), or
    None where they have no stable text: a model that is not one of recopt's classes, or
    no C compiler.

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
        ``<prefix>_<32 hex digits>.so``.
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
    return f"{prefix}_{key}.so"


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


def _load_alias(alias: str, cache_dir: str | os.PathLike[str] | None, prefix: str,
                precision: str, nonlinear: bool) -> CompiledLibrary | None:
    """The library cached under ``alias``, loaded, or None (not there, not the user's,
    or not loadable: it is then generated and built as without it)."""
    root = _cache.trusted_root(cache_dir)
    if root is None:
        return None
    path = root / alias
    try:
        if _cache.check_file(path) is None:
            return None
    except _cache.UntrustedCacheError:
        return None  # the full path warns about it and builds in the private cache
    try:
        library = CompiledLibrary(path, prefix, precision, nonlinear)
    except (OSError, AttributeError):
        return None
    _cache.touch(path)
    return library


def _link_alias(library: Path, alias: str) -> None:
    """Link ``library`` under the name ``alias`` beside it (replacing an older link); no
    link where the file system refuses one (the next process then generates again)."""
    target = library.parent / alias
    if target == library:
        return
    temp = library.parent / f"{_cache.TEMP_PREFIX}{alias}.{os.getpid()}"
    try:
        os.link(library, temp)
        os.replace(temp, target)  # atomic: another process sees the old link or the new
    except OSError:
        try:
            os.unlink(temp)
        except OSError:
            pass
