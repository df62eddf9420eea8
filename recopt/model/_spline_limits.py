"""What a spline model's numbers must obey: its knot vectors, and rigorous bounds on its
partial derivatives from its own knots and coefficients.

A chamber's map cᵢ(θ, p) = Σⱼ Σₖ Cᵢ[j, k] Bⱼ(θ) Nₖ(p) is a tensor-product B-spline, and so
is each of its partial derivatives ∂θᵐ ∂pⁿ cᵢ: its coefficients are the coefficients'
divided differences, along θ m times and along p n times (a cubic's derivative along one
axis has coefficients 3·(C[j + 1] − C[j]) / (t[j + 4] − t[j + 1]), a quadratic's
2·(…) / (t[j + 3] − t[j + 1]), a line's (…) / (t[j + 2] − t[j + 1])). B-splines are
non-negative and sum to one on the valid range, so the largest |coefficient| bounds the
derivative there (the convex-hull property): a bound without sampling (rigorous up to the
rounding of the differences, ~1e-15 relative), within 1.6× of the true maximum on recopt's
fits, and costing O(basis size) per order (5 ms for both chambers at 64 × 64).

The allocator's tables (``recopt.allocation.kernels.gauss_newton.cells`` and the C export's
copies) hold every order up to the degree in each direction, m, n ≤ 3 — each entry is
∂θᵐ ∂pⁿ cᵢ at a cell corner divided by m!·n! (or by (m − 1)!·n! in the rows of the
θ-derivative), and the evaluation forms ∂²cᵢ/∂p², ∂³cᵢ/∂p³ and their θ-derivatives on the
way to the value, ∂/∂p, ∂/∂θ and ∂²/∂θ∂p it returns. A model is accepted only if every one
of these bounds, and those of the joint torque and stiffness they add up to, is at most
:data:`~recopt.model.MAX_TABLE_VALUE` — the cap the linear family's E and r obey — so that
no evaluation or table entry can overflow, whatever the knot spacing (knots 1e-120 rad
apart give derivatives of 1e120 and more, refused here; the relative knot gap alone cannot
see that).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ModelError
from ._limits import DEGREE, MAX_BASIS, MAX_KNOT, MAX_TABLE_VALUE

__all__ = ["CONSTRUCTOR_FIELDS", "MIN_KNOT_GAP", "SplineFields", "band_bound_problem",
           "checked_knot_vector",
           "derivative_bounds", "derivative_coefficients", "spline_bound_problem"]

#: Shortest knot interval relative to the span (the derivatives themselves are bounded
#: from the knots and coefficients, :func:`spline_bound_problem`: a tiny span passes this
#: test).
MIN_KNOT_GAP = 1e-6


class SplineFields(NamedTuple):
    """The names that messages give a spline model's numbers: the constructor's
    arguments, or a model file's fields."""

    knots_theta: str
    knots_pressure: str
    coefficients: tuple[str, str]


#: The names of :class:`recopt.SplineModel`'s arguments.
CONSTRUCTOR_FIELDS = SplineFields("knots_theta", "knots_pressure",
                                  ("coefficients1", "coefficients2"))

#: What ∂θᵐ ∂pⁿ of a chamber is, by (m, n), for messages; the rest are "∂θᵐ∂pⁿ cᵢ".
_NAMES = {(0, 0): "torque", (1, 0): "∂/∂θ (its share of the stiffness)",
          (0, 1): "∂/∂p (an entry of E's torque row)",
          (1, 1): "∂²/∂θ∂p (an entry of E's stiffness row)"}
_SUPERSCRIPT = str.maketrans("0123", "⁰¹²³")


def checked_knot_vector(values: ArrayLike, name: str) -> np.ndarray:
    """``values`` as a full cubic knot vector, refused unless it is one.

    Parameters
    ----------
    values : array_like
        Knots in rad (angle) or bar (pressure), ``DEGREE + 1`` repeated end knots each side.
    name : str
        The vector's name in messages (``"knots_theta"``, ``"knots_pressure"``).

    Returns
    -------
    ndarray
        The knots as floats, non-decreasing and no closer than :data:`MIN_KNOT_GAP` of the
        span.

    Raises
    ------
    ModelError
        If the knots are not numbers, too few or too many, not finite and non-decreasing,
        beyond ±:data:`~recopt.model.MAX_KNOT`, without repeated end knots, or too close.
    """
    try:
        t = np.array(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be numbers") from None
    n_basis = t.size - DEGREE - 1
    if n_basis < DEGREE + 1 or n_basis > MAX_BASIS:
        raise ModelError(f"{name} gives {n_basis} basis functions; a cubic spline needs "
                         f"{DEGREE + 1}..{MAX_BASIS} ({DEGREE + 1} repeated end knots each "
                         "side)")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise ModelError(f"{name} must be finite and non-decreasing")
    if max(-t[0], t[-1]) > MAX_KNOT:
        raise ModelError(f"{name} spans {float(t[0])!r}..{float(t[-1])!r}; knots must lie within "
                         f"±{MAX_KNOT:g} (beyond it the allocator takes no input, and its "
                         "evaluation would overflow)")
    if not (np.all(t[: DEGREE + 1] == t[0]) and np.all(t[-DEGREE - 1:] == t[-1])):
        raise ModelError(f"{name} must repeat each end knot {DEGREE + 1} times")
    inner = t[DEGREE:-DEGREE]
    span = t[-1] - t[0]
    if not span > 0 or np.min(np.diff(inner)) < MIN_KNOT_GAP * span:
        raise ModelError(f"{name}: knots closer than {MIN_KNOT_GAP:g} of the span "
                         f"({span!r}) make the derivatives unbounded")
    return t


def derivative_coefficients(coefficients: ArrayLike, knots: ArrayLike, axis: int,
                            degree: int = DEGREE) -> tuple[np.ndarray, np.ndarray]:
    """The B-spline coefficients and knots of a spline's derivative along one axis.

    Parameters
    ----------
    coefficients : array_like
        The coefficients; ``axis`` runs over the basis functions on ``knots``.
    knots : array_like
        The full knot vector along ``axis`` (len = coefficients along axis + degree + 1).
    axis : int
        The axis to differentiate along.
    degree : int
        The spline's degree along ``axis`` (≥ 1).

    Returns
    -------
    (ndarray, ndarray)
        The derivative's coefficients (one fewer along ``axis``; units of the
        coefficients per unit of the knots) and its knots (``knots[1:-1]``), degree
        ``degree - 1``. A basis function with no support (a zero knot span) gets 0.
        Arithmetic past the float range gives inf (not NaN: a difference of infinite
        coefficients counts as inf), so a bound from them is never silently small.
    """
    c = np.moveaxis(np.asarray(coefficients, dtype=float), axis, 0)
    t = np.asarray(knots, dtype=float)
    n = c.shape[0]
    span = t[degree + 1:degree + n] - t[1:n]
    shape = (n - 1,) + (1,) * (c.ndim - 1)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        d = degree * (c[1:] - c[:-1]) / np.where(span > 0, span, np.inf).reshape(shape)
    d = np.where(np.isnan(d), np.inf, d)
    return np.moveaxis(d, 0, axis), t[1:-1]


def derivative_bounds(knots_theta: ArrayLike, knots_pressure: ArrayLike,
                      coefficients: ArrayLike) -> np.ndarray:
    """Bounds on one chamber's partial derivatives over the model's valid range.

    Parameters
    ----------
    knots_theta, knots_pressure : array_like
        The full cubic knot vectors in θ (rad) and p (bar).
    coefficients : array_like
        The chamber's coefficients C[j, k] (N·m), shape (len(knots_theta) − 4,
        len(knots_pressure) − 4).

    Returns
    -------
    ndarray
        ``B[m, n]`` (m, n = 0 … 3): max |∂θᵐ ∂pⁿ c| on the valid range is at most it
        (N·m/(radᵐ·barⁿ)); inf where the arithmetic overflows.
    """
    out = np.empty((DEGREE + 1, DEGREE + 1))
    along_t, t = np.asarray(coefficients, dtype=float), np.asarray(knots_theta, dtype=float)
    for m in range(DEGREE + 1):
        d, tp = along_t, np.asarray(knots_pressure, dtype=float)
        for n in range(DEGREE + 1):
            out[m, n] = np.max(np.abs(d))
            if n < DEGREE:
                d, tp = derivative_coefficients(d, tp, 1, DEGREE - n)
        if m < DEGREE:
            along_t, t = derivative_coefficients(along_t, t, 0, DEGREE - m)
    return out


def spline_bound_problem(knots_theta: ArrayLike, knots_pressure: ArrayLike,
                         coefficients: ArrayLike, passive: str,
                         fields: SplineFields = CONSTRUCTOR_FIELDS) -> str | None:
    """Why a spline model's numbers can exceed :data:`MAX_TABLE_VALUE`, or None.

    Checks the bounds of :func:`derivative_bounds` of each chamber: first the orders the
    allocator returns (value, ∂/∂p, ∂/∂θ, ∂²/∂θ∂p), then the joint torque
    |τ| ≤ (1 + ½)(B₁ + B₂) (½ only with ``passive="once"``) and stiffness |K| likewise from
    the ∂/∂θ bounds, then every other order m, n ≤ 3; the first past the cap is the
    reason.

    Parameters
    ----------
    knots_theta, knots_pressure : array_like
        Full cubic knot vectors in θ (rad) and p (bar).
    coefficients : array_like
        Both chambers' coefficients, shape (2, len(knots_theta) − 4,
        len(knots_pressure) − 4), N·m.
    passive : str
        ``"once"`` or ``"paper"`` (how often the passive torque enters τ).
    fields : SplineFields
        What the message calls the numbers (the constructor's arguments by default).

    Returns
    -------
    str or None
        The reason, naming the field, its closest knots and the bound; None if every
        bound is within the cap, or if the numbers do not form a spline model at all
        (wrong shapes, decreasing knots: the model's own checks say why).
    """
    try:
        tt = np.asarray(knots_theta, dtype=float).ravel()
        tp = np.asarray(knots_pressure, dtype=float).ravel()
        coef = np.asarray(coefficients, dtype=float)
    except (TypeError, ValueError):
        return None
    n_t, n_p = tt.size - DEGREE - 1, tp.size - DEGREE - 1
    if (n_t < 1 or n_p < 1 or coef.shape != (2, n_t, n_p)
            or np.any(np.diff(tt) < 0) or np.any(np.diff(tp) < 0)):
        return None
    bounds = [derivative_bounds(tt, tp, coef[i]) for i in range(2)]
    # what the allocator returns first (value, ∂/∂p, ∂/∂θ, ∂²/∂θ∂p; then the joint torque
    # and stiffness), then the higher orders its tables hold
    for m, n in _EVALUATED:
        for i, b in enumerate(bounds):
            if not b[m, n] <= MAX_TABLE_VALUE:  # inf and NaN too
                return _message(fields, tt, tp, coef[i], i, m, n, b[m, n])
    share = 1.5 if passive == "once" else 1.0
    for m, what, unit in ((0, "the joint torque τ", "N·m"),
                          (1, "the joint stiffness K", "N·m/rad")):
        joint = share * (bounds[0][m, 0] + bounds[1][m, 0])
        if not joint <= MAX_TABLE_VALUE:
            return (f"fields {fields.coefficients[0]!r} and {fields.coefficients[1]!r}: "
                    f"{what} can reach {joint:.3g} {unit} (each chamber's bound, "
                    f"{bounds[0][m, 0]:.3g} and {bounds[1][m, 0]:.3g}, with the passive "
                    f"torque {'counted once' if share > 1 else 'dropped'}), beyond "
                    f"{MAX_TABLE_VALUE:g}, the cap of the linear family's E and r; scale "
                    "the coefficients down")
    for m in range(DEGREE + 1):
        for n in range(DEGREE + 1):
            for i, b in enumerate(bounds):
                if not b[m, n] <= MAX_TABLE_VALUE:
                    return _message(fields, tt, tp, coef[i], i, m, n, b[m, n])
    return None


def band_bound_problem(knots_theta: ArrayLike, knots_pressure: ArrayLike,
                       coefficients: ArrayLike, band: ArrayLike, passive: str,
                       fields: SplineFields = CONSTRUCTOR_FIELDS) -> str | None:
    """Why a spline model with a hysteresis band can exceed :data:`MAX_TABLE_VALUE` on a
    branch, or None: :func:`spline_bound_problem` of the extreme branches z = ±1, whose
    chamber maps are C₁ ± H₁ and C₂ ∓ H₂ (every branch between is a convex combination of
    the two, its bounds within theirs). A band needs ``passive="once"``: then a branch is
    exactly the spline model of those coefficients (see :class:`recopt.model.SplineModel`).

    Parameters
    ----------
    knots_theta, knots_pressure : array_like
        Full cubic knot vectors in θ (rad) and p (bar).
    coefficients, band : array_like
        Both chambers' coefficients and band coefficients, each shape (2, n_θ, n_p), N·m.
    passive : str
        ``"once"`` or ``"paper"``.
    fields : SplineFields
        What the message calls the numbers.

    Returns
    -------
    str or None
        The reason, or None.
    """
    if passive != "once":
        return (f"a hysteresis band needs passive='once' (the unpressurised friction counted "
                f"once, as the passive torque), got passive={passive!r}")
    try:
        coef = np.asarray(coefficients, dtype=float)
        h = np.asarray(band, dtype=float)
    except (TypeError, ValueError):
        return None
    if coef.ndim != 3 or h.shape != coef.shape:
        return None  # the model's own checks say why
    for z in (1.0, -1.0):
        branch = np.stack([coef[0] + z * h[0], coef[1] - z * h[1]])
        problem = spline_bound_problem(knots_theta, knots_pressure, branch, passive, fields)
        if problem is not None:
            return f"on the hysteresis branch z = {z:+g} (coefficients ± band): {problem}"
    return None


#: The orders (m in θ, n in p) whose values the allocator returns: τ, ∂/∂p (E's torque
#: row), ∂/∂θ (K), ∂²/∂θ∂p (E's stiffness row).
_EVALUATED = ((0, 0), (0, 1), (1, 0), (1, 1))


def _partial(var: str, k: int) -> str:
    """∂ along ``var`` k times, as written: "", "∂θ", "∂θ²", "∂θ³"."""
    return "" if k == 0 else f"∂{var}{str(k).translate(_SUPERSCRIPT) if k > 1 else ''}"


def _unit(m: int, n: int) -> str:
    """The unit of ∂θᵐ ∂pⁿ of a torque: N·m/(radᵐ·barⁿ)."""
    parts = [f"{u}{str(k).translate(_SUPERSCRIPT) if k > 1 else ''}"
             for u, k in (("rad", m), ("bar", n)) if k]
    if not parts:
        return "N·m"
    return "N·m/" + (parts[0] if len(parts) == 1 else f"({'·'.join(parts)})")


def _closest(t: np.ndarray) -> float:
    """The shortest non-zero knot span of a full knot vector."""
    gaps = np.diff(t)
    gaps = gaps[gaps > 0]
    return float(gaps.min()) if gaps.size else 0.0


def _message(fields: SplineFields, tt: np.ndarray, tp: np.ndarray, coef: np.ndarray,
             chamber: int, m: int, n: int, bound: float) -> str:
    """The reason for chamber ``chamber``'s order (m, n) exceeding the cap."""
    c = f"c{'₁₂'[chamber]}"
    name = _NAMES.get((m, n))
    order = (f"{_partial('θ', m)}{_partial('p', n)} {c}" if name is None
             else f"{c}'s {name}")
    unit = _unit(m, n)
    spread = float(np.max(coef) - np.min(coef))
    on = []
    if m:
        on.append(f"of field {fields.knots_theta!r}, {_closest(tt):.3g} rad apart at the "
                  "closest")
    if n:
        on.append(f"of field {fields.knots_pressure!r}, {_closest(tp):.3g} bar apart at the "
                  "closest")
    knots = f" on the knots {' and '.join(on)}" if on else ""
    value = "can overflow" if not np.isfinite(bound) else f"can reach {bound:.3g} {unit}"
    return (f"field {fields.coefficients[chamber]!r} (coefficients spread over {spread:.3g} "
            f"N·m){knots}: {order} {value}, beyond {MAX_TABLE_VALUE:g} (MAX_TABLE_VALUE, the "
            "cap of the linear family's E and r; the allocator's tables hold every "
            "derivative up to the third in each direction); space the knots farther apart "
            "or smooth the coefficients")
