"""The linear family's model in the hot path, and its two pipeline hooks.

A model linear in pressure is, at an angle, ``[τ, K] = E(θ)·p + r(θ)``: six polynomials in
the scaled angle x = (θ − centre)/scale (``RECModel.matrix_coefficients``, evaluated by
Horner), plus the branch z ∈ [−1, 1] times the hysteresis band's six
(``RECModel.branch_coefficients``). Its tables are one (13, n) array ``coef`` (one array:
a compiled function reads an array argument's type faster than a tuple's, on every
call): rows 0–5 the centre model's E₁₁, E₁₂, E₂₁, E₂₂, r₁, r₂ and rows 6–11 the band's,
``coef[i][k]`` the x^k coefficient, and row 12 the angle scaling, ``(centre, scale, 0, …)``
(rad).

The hooks the pipeline (:mod:`.pipeline`) calls, as the C export's ``model_at`` and
``solve_at``:

- :func:`model_at` — torque and stiffness at given pressures;
- :func:`solve_at` — E and r at the angle, then the method's ``solve`` (a box QP or a seed
  baseline, see :class:`recopt.allocation.MethodImpl`) on them.

Both are templates: :func:`hooks` binds a method's ``solve`` and whether the model has a
band (without one the compiler drops the band code, so such a model runs as fast as
before the band existed).
"""

from __future__ import annotations

import types
from collections.abc import Callable

__all__ = ["hooks", "horner6", "horner6_band", "matrices_at", "model_at", "solve_at"]


def _no_solve(*args: object) -> tuple[float, float, int]:
    """Placeholder of ``_SOLVE`` in this module's own globals: the hooks run only as
    :func:`hooks` made them, with a method's solve in its place."""
    raise TypeError("the linear family's hooks run only as hooks(...) with a solve")


#: A hook variant's constants (set per variant by :func:`hooks`).
_SOLVE: Callable[..., tuple[float, float, int]] = _no_solve
_BRANCHES = False


def hooks(namespace: dict, solve: Callable, branches: bool,
          wrap: Callable[[Callable, str], Callable] | None = None
          ) -> tuple[Callable, Callable]:
    """(:func:`model_at`, :func:`solve_at`) with the method's ``solve`` and ``branches``
    as globals — theirs and :func:`matrices_at`'s, which both call — over ``namespace``
    (this module's globals or their compiled versions). ``wrap(function, name)``, if
    given, turns each variant into what runs (the compiler). Globals, not a closure: a
    compiler treats them as constants of the function (and prunes the branch they decide),
    and the function's code alone identifies it in numba's on-disk cache."""
    ns = dict(namespace)
    ns.update(_SOLVE=solve, _BRANCHES=branches)
    made = []
    for func in (matrices_at, model_at, solve_at):
        variant = types.FunctionType(func.__code__, ns, func.__name__)
        made.append(variant if wrap is None else wrap(variant, func.__name__))
        ns[func.__name__] = made[-1]
    return made[1], made[2]


def matrices_at(tables, th: float, z: float) -> tuple[float, float, float, float, float,
                                                      float]:
    """E₁₁, E₁₂, E₂₁, E₂₂, r₁, r₂ at angle ``th`` (rad) on branch z (the centre model
    without a band)."""
    x = (th - tables[12][0]) / tables[12][1]
    coef = tables
    if _BRANCHES:
        return _branch_model(coef, x, z)
    return horner6(coef, x)


def model_at(tables, params, th: float, z: float, p1: float, p2: float) -> tuple[float,
                                                                                 float]:
    """Torque (N·m) and stiffness (N·m/rad) at pressures (p1, p2) bar, angle ``th``,
    branch z."""
    e = matrices_at(tables, th, z)
    return e[0] * p1 + e[1] * p2 + e[4], e[2] * p1 + e[3] * p2 + e[5]


def solve_at(tables, params, th: float, z: float, tau_d: float, k_d: float, lo1: float,
             hi1: float, lo2: float, hi2: float) -> tuple:
    """The method's solve on the model at ``th`` and branch z. Returns (p1, p2, code, E₁₁,
    E₁₂, E₂₁, E₂₂, r₁, r₂)."""
    e = matrices_at(tables, th, z)
    p1, p2, code = _SOLVE(params, th, e[0], e[1], e[2], e[3], e[4], e[5], tau_d, k_d,
                          lo1, hi1, lo2, hi2)
    return p1, p2, code, e[0], e[1], e[2], e[3], e[4], e[5]


def _branch_model(c, x: float, branch: float) -> tuple[float, float, float, float, float,
                                                       float]:
    """E₁₁ … r₂ of branch z = ``branch`` clipped to [−1, 1] at scaled angle x: rows 0–5 of
    ``c`` plus z times rows 6–11. z = 0 evaluates the centre rows only, so the centre
    model's numbers are those of a model without a band."""
    e = horner6(c, x)
    if branch != 0.0:
        e = _off_centre(e, c, x, min(max(branch, -1.0), 1.0))
    return e


def _off_centre(e: tuple, c, x: float, z: float) -> tuple[float, float, float, float, float,
                                                            float]:
    """The centre model's ``e`` plus z times the band's rows (z ≠ 0, clipped)."""
    b = horner6_band(c, x)
    return (e[0] + z * b[0], e[1] + z * b[1], e[2] + z * b[2], e[3] + z * b[3],
            e[4] + z * b[4], e[5] + z * b[5])


def _make_horner6(o: int) -> Callable:
    """Horner on rows o … o+5 of a coefficient table (the offset is a constant of the
    returned function: the compiler unrolls the six rows as with literal indices)."""

    def horner6(c, x: float) -> tuple[float, float, float, float, float, float]:
        n = len(c[0])
        a0 = c[o][n - 1]
        a1 = c[o + 1][n - 1]
        a2 = c[o + 2][n - 1]
        a3 = c[o + 3][n - 1]
        a4 = c[o + 4][n - 1]
        a5 = c[o + 5][n - 1]
        for k in range(n - 2, -1, -1):
            a0 = a0 * x + c[o][k]
            a1 = a1 * x + c[o + 1][k]
            a2 = a2 * x + c[o + 2][k]
            a3 = a3 * x + c[o + 3][k]
            a4 = a4 * x + c[o + 4][k]
            a5 = a5 * x + c[o + 5][k]
        return a0, a1, a2, a3, a4, a5

    return horner6


#: E₁₁, E₁₂, E₂₁, E₂₂, r₁, r₂ of the centre model at scaled angle x (rows 0–5), and
#: their band terms (rows 6–11).
horner6 = _make_horner6(0)
horner6_band = _make_horner6(6)
