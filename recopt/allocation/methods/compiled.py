"""Method ``compiled``: the exported C allocator, built into a shared library and called
through ctypes — a second route to the batch throughput, and the very code an embedded
controller runs. Needs a C compiler; the library is cached by a hash of the code.

Options: ``prefix`` (C prefix, default "recopt"), ``cache_dir`` (default
``$RECOPT_CACHE_DIR`` or ``~/.cache/recopt``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ...errors import ConfigurationError
from .. import _pipeline
from .._method import Kind, MethodImpl

if TYPE_CHECKING:
    from ...model import ModelLike
    from .._settings import AllocatorSettings

OPTIONS: tuple[str, ...] = ("prefix", "cache_dir")


class NativeAllocator:
    """Adapts the C library to the pipeline's call signatures and result tuple."""

    def __init__(self, library: Any, theta_range: tuple[float, float], p_min: float,
                 p_max: float) -> None:
        self.library = library
        self.lo, self.hi = theta_range
        self.p_min, self.p_max = p_min, p_max

    def one(self, coef: Any, params: Any, center: float, scale: float, theta_lo: float,
            theta_hi: float, theta: float, tau_d: float, k_d: float, has_prev: bool,
            prev1: float, prev2: float, p_min: float, p_max: float, rate: float,
            hold: bool) -> tuple:
        if has_prev and not (_pipeline._valid(prev1) and _pipeline._valid(prev2)):
            tau_d = math.nan  # invalid p_prev is invalid input, as in the pipeline
        p1, p2, tau, k, status = self.library.allocate(theta, tau_d, k_d)
        if _pipeline._valid(theta):
            th = min(max(theta, theta_lo), theta_hi)
        else:
            th = math.nan
        b1 = _pipeline._bound(p1, p_min, p_max, False, False)
        b2 = _pipeline._bound(p2, p_min, p_max, False, False)
        return p1, p2, tau, k, th, status, b1, b2, 0.0

    def batch(self, coef: Any, params: Any, center: float, scale: float, theta_lo: float,
              theta_hi: float, theta: np.ndarray, tau_d: np.ndarray, k_d: np.ndarray,
              has_prev: bool, prev1: np.ndarray, prev2: np.ndarray, p_min: float,
              p_max: float, rate: float, hold: bool, out_f: np.ndarray,
              out_i: np.ndarray) -> None:
        tau_call = tau_d
        if has_prev:
            with np.errstate(invalid="ignore"):
                bad = ~((np.abs(prev1) <= _pipeline.ABSURD) & (np.abs(prev2) <= _pipeline.ABSURD))
            if bad.any():  # invalid p_prev is invalid input, as in the pipeline
                tau_call = np.where(bad, math.nan, tau_d)
        r = self.library.allocate_batch(theta, tau_call, k_d)
        P = _pipeline
        for name in ("p1", "p2", "torque", "stiffness"):
            out_f[P.FLOAT_ROWS.index(name)] = r[name]
        with np.errstate(invalid="ignore"):
            valid = np.abs(theta) <= P.ABSURD
        out_f[P.ROW_THETA] = np.where(valid, np.clip(theta, theta_lo, theta_hi), np.nan)
        out_f[P.ROW_VIOLATION] = 0.0
        out_f[P.ROW_TORQUE_ERROR] = r["torque"] - tau_d
        out_f[P.ROW_STIFFNESS_ERROR] = r["stiffness"] - k_d
        out_i[P.ROW_STATUS] = r["status"]
        for row, p in ((P.ROW_BOUND1, r["p1"]), (P.ROW_BOUND2, r["p2"])):
            out_i[row] = np.where(p <= p_min + P.BOUND_TOL, P.LOWER,
                                  np.where(p >= p_max - P.BOUND_TOL, P.UPPER, P.FREE))


def build(settings: AllocatorSettings, model: ModelLike) -> MethodImpl:
    """The exported C allocator, compiled (cached) and loaded."""
    options = settings.options
    from ...codegen import compile_library

    if math.isfinite(settings.rate_limit):
        raise ConfigurationError("method 'compiled' has no rate limit (the C API takes no "
                                 "previous pressure)")
    if settings.on_invalid == "hold":
        raise ConfigurationError("method 'compiled' falls back to the floor on invalid input "
                                 "(as the C code does); on_invalid='hold' is not available")
    lib = compile_library(model, settings, prefix=options.get("prefix", "recopt"),
                          cache_dir=options.get("cache_dir"))
    native = NativeAllocator(lib, model.theta_range, settings.p_min, settings.p_max)
    return MethodImpl(Kind.NATIVE, native.one, np.zeros(1), backend=lib, native=native)
