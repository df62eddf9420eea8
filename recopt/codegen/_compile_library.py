"""The exported allocator as a loaded shared library: :func:`generate_c`, then the
compiler and cache layer of :mod:`._build`."""

from __future__ import annotations

import os
from typing import Any

from ..allocation import family_of
from ._build import CompiledLibrary, compiled_library
from ._export import generate_c

__all__ = ["compile_library"]


def compile_library(model: Any, settings: Any = None, prefix: str = "recopt",
                    cache_dir: str | os.PathLike[str] | None = None,
                    extra_flags: tuple[str, ...] = ("-O2",),
                    precision: str = "double") -> CompiledLibrary:
    """Export the exact allocator to C, compile it as a shared library (cached), load it.

    The cache key is a hash of the generated code, the driver, the flags and the compiler,
    so a model or a setting that changes gives a new library. Method ``compiled`` uses
    this with its settings (no numba compilation is needed for C).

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
    header, source = generate_c(model, settings, prefix, precision=precision)
    model_ = getattr(model, "model", model)  # an Allocator carries its model
    nonlinear = not family_of(model_).linear_in_pressure
    return compiled_library(header, source, prefix, cache_dir, extra_flags, precision,
                            nonlinear)
