"""AllocatorSettings: the validated, immutable settings of an Allocator, and the weights."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigurationError
from ._registry import METHODS

__all__ = ["DEFAULT_DEFLECTION", "DEFAULT_WEIGHTS", "WEIGHT_RATIO_MIN", "AllocatorSettings",
           "validate_settings", "weights_for_deflection"]

#: Deflection (rad) at which a stiffness error is weighed as the torque error it causes.
DEFAULT_DEFLECTION = math.radians(5.0)


def weights_for_deflection(deflection: float) -> tuple[float, float]:
    """Weights that price a stiffness error as the torque error it causes at a deflection.

    A stiffness error ΔK (N·m/rad) is felt as a torque error ΔK·δ when the joint is
    deflected by δ (rad) from its set point. Weighing the squared torque error by 1/(N·m)²
    and the squared stiffness error by δ² gives both the same currency: N·m at δ.

    Parameters
    ----------
    deflection : float
        δ in rad, > 0.

    Returns
    -------
    (w_tau, w_K) : tuple of float
        In 1/(N·m)² and 1/(N·m/rad)².
    """
    if not (math.isfinite(deflection) and deflection > 0):
        raise ConfigurationError(f"deflection must be a positive angle in rad, got {deflection!r}")
    return (1.0, deflection * deflection)


#: Default weights: a stiffness error is worth the torque error it causes at a 5° deflection,
#: a typical excursion of a rehabilitation joint from its reference under a person's push:
#: 1 N·m/rad of stiffness error counts like 0.087 N·m of torque error.
DEFAULT_WEIGHTS: tuple[float, float] = weights_for_deflection(DEFAULT_DEFLECTION)

#: A weight smaller than this fraction of the other one counts as zero. Below it the
#: weighted problem is numerically the lexicographic one: the small term changes the
#: objective by less than the round-off of the large one on realistic demands, so which
#: of the (nearly) tied optima wins would depend on the order of floating-point operations
#: (Python, numba and C gave answers up to 5.6 bar apart at 1e-100). As zero, the optimum
#: is honestly not unique: status SINGULAR and the least-norm point, the same everywhere.
WEIGHT_RATIO_MIN = 1e-9

_ON_INVALID = ("floor", "hold", "raise")
_PRIORITIES = (None, "torque", "stiffness")


@dataclass(frozen=True)
class AllocatorSettings:
    """The validated settings of an :class:`Allocator`.

    Attributes
    ----------
    method : str
        Allocation method (see ``recopt.allocation.METHODS``).
    p_min : float
        Lower pressure bound, bar (the passive floor, seed §3.5: 0.4 bar).
    p_max : float
        Upper pressure bound, bar (the supply pressure).
    weights : (float, float)
        ``(w_τ, w_K)`` in 1/(N·m)² and 1/(N·m/rad)²; ≥ 0, not both zero. A weight below
        :data:`WEIGHT_RATIO_MIN` times the other is stored as 0.0 (see there).
    priority : {None, "torque", "stiffness"}
        Lexicographic priority, or None for the weighted QP.
    rate_limit : float
        Largest pressure change per call, bar (``inf`` for none).
    on_invalid : {"floor", "hold", "raise"}
        Fallback for invalid input.
    options : dict
        Method-specific options.
    """

    method: str
    p_min: float
    p_max: float
    weights: tuple[float, float]
    priority: str | None
    rate_limit: float
    on_invalid: str
    options: Mapping[str, Any]


def validate_settings(method: str, p_min: float, p_max: float, weights: Any, priority: Any,
              rate_limit: float | None, dt: float | None, on_invalid: str,
              options: Mapping[str, Any] | None) -> AllocatorSettings:
    if not isinstance(method, str):
        raise ConfigurationError(f"method must be a string, got {method!r}")
    try:
        lo, hi = float(p_min), float(p_max)
    except (TypeError, ValueError):
        raise ConfigurationError(f"p_min and p_max must be numbers in bar, got {p_min!r}, "
                                 f"{p_max!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ConfigurationError(f"p_min and p_max must be finite, got {lo!r}, {hi!r}")
    if lo < 0:
        raise ConfigurationError(f"p_min must be >= 0 bar (gauge), got {lo!r}")
    if not lo < hi:
        raise ConfigurationError(f"p_min must be below p_max, got p_min={lo!r} >= "
                                 f"p_max={hi!r} bar")
    try:
        wt, wk = (float(w) for w in weights)
    except (TypeError, ValueError):
        raise ConfigurationError(f"weights must be two numbers (w_tau, w_K), got "
                                 f"{weights!r}") from None
    if not (math.isfinite(wt) and math.isfinite(wk)) or wt < 0 or wk < 0:
        raise ConfigurationError(f"weights must be finite and >= 0, got ({wt!r}, {wk!r})")
    if wt == 0 and wk == 0:
        raise ConfigurationError("weights must not both be zero")
    if wt < WEIGHT_RATIO_MIN * wk:
        wt = 0.0
    elif wk < WEIGHT_RATIO_MIN * wt:
        wk = 0.0
    if priority not in _PRIORITIES:
        raise ConfigurationError(f"priority must be None, 'torque' or 'stiffness', got "
                                 f"{priority!r}")
    info = METHODS.get(method)
    if info is not None and priority not in info.priorities:
        able = [f"{name!r}" for name, i in METHODS.items() if priority in i.priorities]
        raise ConfigurationError(f"priority={priority!r} is solved by methods "
                                 f"{', '.join(able[:-1])} and {able[-1]} only; {method!r} "
                                 "solves the weighted QP")
    if rate_limit is None:
        if dt is not None:
            raise ConfigurationError("dt only makes sense with a rate_limit")
        rate = math.inf
    else:
        rate = float(rate_limit)
        if not (math.isfinite(rate) and rate > 0):
            raise ConfigurationError(f"rate_limit must be a positive number, got {rate_limit!r}")
        if dt is not None:
            step = float(dt)
            if not (math.isfinite(step) and step > 0):
                raise ConfigurationError(f"dt must be a positive time in s, got {dt!r}")
            rate *= step
    if on_invalid not in _ON_INVALID:
        raise ConfigurationError(f"on_invalid must be one of {_ON_INVALID}, got {on_invalid!r}")
    return AllocatorSettings(method, lo, hi, (wt, wk), priority, rate, on_invalid,
                             dict(options or {}))
