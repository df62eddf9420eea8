"""The settings a model of either family may take and the bounds it must stay within.

The model classes, the file reader and the fits all read these, so they sit in a module
that imports nothing of the package (but ``recopt.errors``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ModelError

__all__ = ["DEGREE", "EXTRAPOLATION_MODES", "MAX_BASIS", "MAX_COEFFICIENTS", "MAX_KNOT",
           "MAX_TABLE_VALUE", "PASSIVE_MODES", "checked_branch"]

#: How the passive material torque enters the joint torque (see :class:`RECModel`).
PASSIVE_MODES: tuple[str, ...] = ("once", "paper")
#: What evaluation outside the valid angle range does.
EXTRAPOLATION_MODES: tuple[str, ...] = ("raise", "warn", "clamp")
#: Most coefficients a polynomial αᵢ or βᵢ may have (degree 20). The seed uses 5 and 6;
#: beyond ≈ 12 a least-squares polynomial in one variable is ill-conditioned even in the
#: scaled angle, so the cap only refuses what cannot be a sensible fit (and bounds the work
#: and the size of generated code a model file can cause).
MAX_COEFFICIENTS = 21
#: Largest magnitude an entry of E(θ) or r(θ) may reach on the valid range (N·m/bar, N·m,
#: N·m/(rad·bar), N·m/rad). Real actuators are below 1e4; a model beyond this bound
#: overflows or loses every digit in the allocator, so it is refused when it is built. A
#: spline model's derivatives up to the third in angle and in pressure (every number its
#: allocation tables hold), and its joint torque and stiffness, obey the same cap
#: (``recopt.model._spline_limits``; recopt's fits reach 6.3e3 to 2.5e5, a fit with
#: 40 × 30 knots over 1.5 bar of a noisy map 9e8).
MAX_TABLE_VALUE = 1e12
#: Largest magnitude of a spline model's knots (rad, bar): the allocator takes no angle
#: or pressure beyond 1e9 (its inputs past that are invalid), and within it the powers of
#: a cell offset that an evaluation forms, at most (2e9)³, times a table entry (at most
#: MAX_TABLE_VALUE) stay far inside the float range (angle knots at ±5e159 rad made the
#: allocator's v² overflow, and its torque NaN).
MAX_KNOT = 1e9
#: Degree of the spline family's B-splines in angle and in pressure (cubic: C² torque, C¹
#: stiffness); the only degree a spline model file may hold.
DEGREE = 3
#: Most basis functions per direction of a spline model (a fitted model has ≤ 16; the cap
#: bounds what a model file can make a load or an allocation cost).
MAX_BASIS = 64


def checked_branch(branch: ArrayLike) -> np.ndarray:
    """The hysteresis branch z as an array, checked: a number in [−1, 1] (−1 the
    decreasing-angle branch, +1 the increasing one, 0 the centre).

    Raises
    ------
    ModelError
        For anything else, with the first offending value.
    """
    try:
        z = np.asarray(branch, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"branch must be a number in [-1, 1], got {branch!r}") from None
    if not np.all((z >= -1.0) & (z <= 1.0)):
        bad = z[~((z >= -1.0) & (z <= 1.0))].flat[0] if z.ndim else float(z)
        raise ModelError(f"branch must lie in [-1, 1] (-1 decreasing angle, +1 increasing, "
                         f"0 the centre), got {float(bad)!r}")
    return z
