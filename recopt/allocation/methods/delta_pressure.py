"""Method ``delta_pressure``: the seed's delta-pressure principle (Eq. 2) as a baseline.

    p₁ = p₀ + Δp,   p₂ = p₀ − Δp,   clipped to the box.

Δp comes from the torque demand through a constant gain, Δp = −τ_d / g (chamber 2 drives
θ up, so a positive torque needs p₂ > p₁). The offset p₀ is a fixed pressure, or — by
default — set from the stiffness demand with the model's stiffness law at one reference
angle, p₀ = (K_d − r_K(θ_ref)) / (E₂₁ + E₂₂)(θ_ref). The gain defaults to the model's torque
per bar of pressure difference at θ_ref, g = (E₁₂ − E₁₁)(θ_ref) = α₁ + α₂. Neither uses the
current angle: that is the principle's limitation the seed describes (§3.1) — the
nominal stiffness and torque hold only near the reference angle.

Options: ``offset_pressure`` (bar; None: from K_d), ``gain`` (N·m/bar; None: from the
model), ``reference_angle`` (rad; None: the middle of the model's range).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ...errors import ConfigurationError
from .._method import Kind, MethodImpl
from ..kernels.seed_baselines import delta_pressure_solve

if TYPE_CHECKING:
    from ...model import ModelLike
    from .._settings import AllocatorSettings

OPTIONS: tuple[str, ...] = ("offset_pressure", "gain", "reference_angle")


def build(settings: AllocatorSettings, model: ModelLike) -> MethodImpl:
    """Eq. 2 with p₀ and the gain read off the model at the reference angle."""
    options = settings.options
    lo, hi = model.theta_range
    ref = options.get("reference_angle")
    ref = 0.5 * (lo + hi) if ref is None else float(ref)
    if not lo <= ref <= hi:
        raise ConfigurationError(f"delta_pressure: reference_angle {ref!r} rad is outside the "
                                 f"model's range {lo:g}..{hi:g} rad")
    E, r = model.matrices(ref)
    gain = options.get("gain")
    gain = float(E[0, 1] - E[0, 0]) if gain is None else float(gain)
    if not (math.isfinite(gain) and gain > 0):
        raise ConfigurationError(f"delta_pressure: gain must be a positive torque per bar "
                                 f"(N·m/bar), got {gain!r}")
    slope = float(E[1, 0] + E[1, 1])
    p0 = options.get("offset_pressure")
    if p0 is None:
        if not slope > 0:
            raise ConfigurationError("delta_pressure: the model's stiffness does not rise "
                                     "with pressure at the reference angle; give "
                                     "offset_pressure")
        p0 = math.nan
    else:
        p0 = float(p0)
        if not math.isfinite(p0):
            raise ConfigurationError(f"delta_pressure: offset_pressure must be finite, got "
                                     f"{p0!r}")
    params = np.array([p0, gain, float(r[1]), slope])
    return MethodImpl(Kind.NUMBA, params, solve=delta_pressure_solve)
