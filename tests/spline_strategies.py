"""Hypothesis strategies for random spline models that a muscle could give: each
chamber's torque non-decreasing in its own pressure, over the whole span the file format
allows.

What a drawn model may have (each independently):

- 4 … ``MAX_BASIS`` basis functions per direction, the interior knots spaced over up to
  six decades down to (just above) ``MIN_KNOT_GAP`` of the span;
- any angle range within ±π and pressure spans from 0.5 to 12 bar that start at or a
  little below 0 bar (the vented chamber must be inside);
- flat (slack) regions: below a threshold coefficient that moves with the angle, a
  chamber's torque does not change with its pressure at all;
- kinks: one pressure step of a row is up to 10⁴ times its neighbours (a steep knee);
- very different chambers: each chamber's scale is drawn on its own over 10⁻³ … 10⁴ N·m,
  and the increments within a chamber over four decades;
- the passive (zero-pressure) row of any sign and shape.

Coefficients stay within ``MAX_TABLE_VALUE``, and so does every derivative the allocator
evaluates (c, ∂c/∂θ, ∂c/∂p, ∂²c/∂θ∂p, bounded by the B-spline coefficients of the
derivative, which bound the derivative by the convex-hull property): a chamber whose bound
exceeds the cap is scaled down to it. Monotonicity in p follows from non-decreasing
coefficients along p (sufficient for a B-spline).

The structure (counts, exponents, feature switches) is drawn by hypothesis, the bulk
numbers from a numpy generator seeded by it, so examples stay cheap and reproducible.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st

from recopt import SplineModel
from recopt.model._limits import DEGREE, MAX_BASIS, MAX_TABLE_VALUE, PASSIVE_MODES
from recopt.model._spline import MIN_KNOT_GAP
from recopt.model._spline_limits import derivative_bounds

#: The smallest interior knot gap drawn, relative to the span: a little above the
#: format's floor, so that rounding the knot positions cannot fall below it.
GAP_FLOOR = 1.01 * MIN_KNOT_GAP


def knot_vector(rng: np.random.Generator, lo: float, hi: float, n_basis: int,
                decades: float) -> np.ndarray:
    """A full cubic knot vector over [lo, hi] with ``n_basis`` basis functions, interior
    gaps log-uniform over ``decades`` decades and none below :data:`GAP_FLOOR` of the
    span."""
    n_gaps = n_basis - DEGREE
    weights = 10.0 ** rng.uniform(-decades, 0.0, n_gaps)
    free = 1.0 - n_gaps * GAP_FLOOR
    gaps = GAP_FLOOR + free * weights / weights.sum()
    inner = lo + (hi - lo) * np.cumsum(gaps)[:-1]
    return np.concatenate([np.full(DEGREE + 1, lo), inner, np.full(DEGREE + 1, hi)])


def derivative_coefficients(coefs: np.ndarray, knots: np.ndarray, axis: int) -> np.ndarray:
    """B-spline coefficients of the derivative along ``axis`` (degree 3 → 2):
    ``3 (C[j+1] − C[j]) / (t[j+4] − t[j+1])``, per unit of that axis."""
    c = np.moveaxis(coefs, axis, 0)
    span = (knots[DEGREE + 1:-1] - knots[1:-DEGREE - 1]).reshape((-1,) + (1,) * (c.ndim - 1))
    d = DEGREE * np.diff(c, axis=0) / span
    return np.moveaxis(d, 0, axis)


def derivative_bound(coefs: np.ndarray, knots_theta: np.ndarray,
                     knots_pressure: np.ndarray) -> float:
    """An upper bound of |c|, |∂c/∂θ|, |∂c/∂p| and |∂²c/∂θ∂p| over the spline's box
    (N·m, N·m/rad, N·m/bar, N·m/(rad·bar)): the largest derivative coefficient."""
    dt = derivative_coefficients(coefs, knots_theta, 0)
    dp = derivative_coefficients(coefs, knots_pressure, 1)
    dtp = derivative_coefficients(dt, knots_pressure, 1)
    return float(max(np.max(np.abs(a)) for a in (coefs, dt, dp, dtp)))


def chamber_coefficients(rng: np.random.Generator, n_t: int, n_p: int, scale: float,
                         flat: bool, kink: bool, rising: bool) -> np.ndarray:
    """One chamber's coefficients, non-decreasing along p (axis 1)."""
    passive = scale * rng.normal(0.0, 1.0) * np.cumsum(rng.normal(0.0, 0.3, n_t))
    steps = scale * 10.0 ** rng.uniform(-4.0, 0.0, (n_t, n_p - 1))
    if flat:  # slack below a threshold index that moves with the angle
        start = rng.integers(0, n_p - 1, 2)
        edge = np.linspace(start[0], start[1], n_t) if rising else np.full(n_t, start[0])
        steps[np.arange(n_p - 1)[None, :] < np.round(edge)[:, None]] = 0.0
    if kink:
        j, k = rng.integers(0, n_t), rng.integers(0, n_p - 1)
        steps[j, k] *= 10.0 ** rng.uniform(1.0, 4.0)
    return passive[:, None] + np.concatenate([np.zeros((n_t, 1)), np.cumsum(steps, 1)], 1)


@st.composite
def monotone_spline_models(draw: st.DrawFn, max_basis: int = MAX_BASIS) -> SplineModel:
    """A random :class:`recopt.SplineModel`, each chamber non-decreasing in its pressure,
    within the file format's limits (see the module docstring).

    Parameters
    ----------
    max_basis : int
        Most basis functions per direction (≤ ``MAX_BASIS``; smaller draws are cheaper).
    """
    n_t = draw(st.integers(DEGREE + 1, max_basis))
    n_p = draw(st.integers(DEGREE + 1, max_basis))
    center = draw(st.floats(-1.5, 1.5))
    half = draw(st.floats(0.02, min(1.6, math.pi - abs(center))))
    p_lo = draw(st.sampled_from([0.0, 0.0, -0.05, -0.5]))
    p_hi = draw(st.floats(0.5, 12.0))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    kt = knot_vector(rng, center - half, center + half, n_t, draw(st.floats(0.0, 6.0)))
    kp = knot_vector(rng, p_lo, p_hi, n_p, draw(st.floats(0.0, 6.0)))
    coefs = []
    for _ in range(2):  # each chamber on its own: very different chambers
        scale = 10.0 ** draw(st.floats(-3.0, 4.0))
        c = chamber_coefficients(rng, n_t, n_p, scale, draw(st.booleans()), draw(st.booleans()),
                                 draw(st.booleans()))
        # the loader's own bounds (every derivative order the allocator's tables hold;
        # a third of the cap each, so that the joint torque's bound, 1.5 × the sum of the
        # chambers', stays within it too)
        bound = max(derivative_bound(c, kt, kp), 3.0 * float(np.max(derivative_bounds(kt, kp, c))))
        if bound > MAX_TABLE_VALUE:
            c = c * (MAX_TABLE_VALUE / bound) * (1.0 - 1e-9)
        coefs.append(c)
    return SplineModel(kt, kp, coefs[0], coefs[1], passive=draw(st.sampled_from(PASSIVE_MODES)),
                       extrapolation="clamp")
