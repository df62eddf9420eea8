"""Evaluation of a spline model at one angle, the form the hot path reads: each chamber's
tensor-product B-spline as one polynomial per knot cell (:func:`cells`), its values at the
start grid's fixed pressures as cubics in the angle (:func:`fixed`), and the evaluation of
a chamber — a knot span (a count of knots, no search), a cubic in the pressure and, once
per cell and demand, cubics in the angle for that cell's coefficients (:func:`chamber`).
Also what the global search bounds with, each over a pressure interval at the demand's
angle: the exact range of a chamber's value, its ∂/∂θ or any combination of the two
(:func:`combination_range`), of their ∂/∂p (:func:`slope_range`), and of what a
linearisation leaves of them with their curvature (:func:`leftovers`). Plain floats
(numba compiles this source; the C export ports it line by line).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["NO_MEMO", "branch_demand", "cell", "cells", "chamber", "chamber_grid",
           "combination_range", "demand", "evaluate", "fixed",
           "fixed_pressures", "fixed_slopes", "fixed_value", "grid_pressure",
           "leftovers", "linearisation", "model", "objective", "on_branch", "pair", "passive",
           "slope_range", "span", "value_range"]


def cells(coef, tt, tp) -> np.ndarray:
    """Each chamber's spline as one polynomial per knot cell, the form the hot path
    evaluates: ``out[c, i, j, m, n]`` (m < 4) is the coefficient of v^m·u^n on the cell of
    angle span i + 3 and pressure span j + 3 (see :func:`span`), v = θ − tt[i + 3] (rad),
    u = p − tp[j + 3] (bar); rows m = 4, 5 are those of the ∂/∂θ cubic (:func:`_slope_rows`).
    The same tensor-product B-spline in the power basis, by scipy's ``PPoly.from_spline``
    along each axis in turn; built once per model, in Python.

    ``coef`` (2, n_θ, n_p): the chambers' B-spline coefficients (N·m); ``tt``, ``tp``: the
    knot vectors."""
    from scipy.interpolate import PPoly

    n_t, n_p = coef.shape[1], coef.shape[2]
    out = np.empty((2, n_t - 3, n_p - 3, 4, 4))
    for c in range(2):
        # along p, each angle coefficient's spline: [i, 3 − n, j] is u^n on interval j
        along_p = np.array([PPoly.from_spline((tp, coef[c, i], 3)).c for i in range(n_t)])
        for j in range(3, n_p):
            for n in range(4):  # along θ, each of those coefficients' spline
                along_t = PPoly.from_spline((tt, along_p[:, 3 - n, j], 3)).c
                out[c, :, j - 3, :, n] = along_t[::-1, 3:n_t].T
    return _slope_rows(out, -2)


def _slope_rows(cubic: np.ndarray, axis: int) -> np.ndarray:
    """``cubic`` with two rows appended along ``axis``, which holds a cubic's coefficients
    f₀…f₃: 3·f₃ and 2·f₂, so that its derivative is (3f₃·x + 2f₂)·x + f₁ without the two
    products per evaluation (the same numbers: each product rounds once either way)."""
    f = np.moveaxis(cubic, axis, 0)
    return np.moveaxis(np.concatenate([f, [3.0 * f[3], 2.0 * f[2]]]), 0, axis)


def fixed(cl, tt, tp, p_min: float, p_max: float, grid: int) -> np.ndarray:
    """Each chamber and its ∂/∂p at the pressures every demand of the full box
    [p_min, p_max] evaluates at (:func:`fixed_pressures`: the start grid's and, last, 0 bar
    for the passive terms) as cubics in the angle: ``out[i, c, m, a]`` multiplies v^m
    (rad^m) on span i + 3, in the chamber's value (N·m) for m < 4 and in its ∂/∂p
    (N·m/bar) at v^(m − 6) for 6 ≤ m < 10; rows 4, 5 and 10, 11 are those of the cubics'
    ∂/∂θ (:func:`_slope_rows`). From :func:`cells`, Horner in u; a demand reads one row i.
    Built once per allocator, in Python."""
    n_p = tp.shape[0] - 4
    out = np.empty((cl.shape[1], 2, 8, grid + 1))
    for a, p in enumerate(fixed_pressures(p_min, p_max, grid)):
        ip = span(tp, n_p, p)
        u = p - tp[ip]
        w = cl[:, :, ip - 3, :4]  # (2, angle spans, m, n)
        out[:, :, :4, a] = (((w[..., 3] * u + w[..., 2]) * u + w[..., 1]) * u
                            + w[..., 0]).transpose(1, 0, 2)
        out[:, :, 4:, a] = ((3.0 * w[..., 3] * u + 2.0 * w[..., 2]) * u
                            + w[..., 1]).transpose(1, 0, 2)
    return np.concatenate([_slope_rows(out[:, :, :4], 2), _slope_rows(out[:, :, 4:], 2)],
                          axis=2)


def fixed_pressures(p_min: float, p_max: float, grid: int) -> list[float]:
    """The pressures (bar) :func:`fixed` tabulates: the start grid's over the full box
    (:func:`grid_pressure`) and, last, 0 bar (the passive terms)."""
    return [grid_pressure(p_min, p_max, a, grid) for a in range(grid)] + [0.0]


def span(t, n_basis: int, x: float) -> int:
    """Index i (3 ≤ i < n_basis) of the knot interval t[i] ≤ x < t[i+1]; the end
    intervals take what lies beyond them. Counts the interior knots at or below x: the
    same comparisons whatever x is, no search (a NaN x gets span 3)."""
    i = 3
    for m in range(4, n_basis):
        if x >= t[m]:
            i += 1
    return i


def demand(cl, tt, theta: float) -> tuple:
    """A demand's evaluation state: an empty cell cache (see :func:`chamber`) and the
    angle's span and offset into it (rad)."""
    it = span(tt, tt.shape[0] - 4, theta)
    return np.zeros((2, cl.shape[2], 13)), it, theta - tt[it]


def branch_demand(cl, bcl, tt, theta: float, z: float) -> tuple:
    """:func:`demand` on hysteresis branch z (z ≠ 0, ``bcl`` the band's :func:`cells`,
    chamber 1's h₁ and chamber 2's −h₂): every cell of the angle's span filled at once,
    each cubic's coefficients the model's plus z times the band's — the cells of the
    branch's chamber maps c₁ + z·h₁ and c₂ − z·h₂ (see :class:`recopt.model.SplineModel`).
    Nothing else reads the cells, so the rest of the evaluation is the centre model's."""
    cache, it, v = demand(cl, tt, theta)
    v2 = v * v
    for c in range(2):
        for j in range(cl.shape[2]):
            w = cell(cl, cache, it, v, c, j)
            a = bcl[c, it - 3, j]
            for n in range(4):
                w[n] = w[n] + z * ((a[3, n] * v + a[2, n]) * v2 + (a[1, n] * v + a[0, n]))
                w[4 + n] = w[4 + n] + z * (a[4, n] * v2 + (a[5, n] * v + a[1, n]))
            w[8] = 3.0 * w[3]
            w[9] = 2.0 * w[2]
            w[10] = 3.0 * w[7]
            w[11] = 2.0 * w[6]
    return cache, it, v


def fixed_value(fx, bfx, z: float, it: int, v: float, c: int, a: int) -> tuple[float, float]:
    """Chamber c's value and ∂/∂θ at the a-th of the :func:`fixed` pressures and the
    demand's angle (span ``it``, offset v): Horner in v; on branch z ≠ 0 plus z times the
    band's (``bfx``, the band's :func:`fixed`)."""
    f = fx[it - 3, c]
    val = ((f[3, a] * v + f[2, a]) * v + f[1, a]) * v + f[0, a]
    dt = (f[4, a] * v + f[5, a]) * v + f[1, a]
    if z != 0.0:
        b = bfx[it - 3, c]
        val = val + z * (((b[3, a] * v + b[2, a]) * v + b[1, a]) * v + b[0, a])
        dt = dt + z * ((b[4, a] * v + b[5, a]) * v + b[1, a])
    return val, dt


def fixed_slopes(fx, bfx, z: float, it: int, v: float, c: int, a: int
                 ) -> tuple[float, float]:
    """:func:`fixed_value` for chamber c's ∂/∂p: its ∂/∂p and ∂²/∂θ∂p there."""
    f = fx[it - 3, c]
    dp = ((f[9, a] * v + f[8, a]) * v + f[7, a]) * v + f[6, a]
    dtp = (f[10, a] * v + f[11, a]) * v + f[7, a]
    if z != 0.0:
        b = bfx[it - 3, c]
        dp = dp + z * (((b[9, a] * v + b[8, a]) * v + b[7, a]) * v + b[6, a])
        dtp = dtp + z * ((b[10, a] * v + b[11, a]) * v + b[7, a])
    return dp, dtp


def passive(fx, bfx, z: float, it: int, v: float, params) -> tuple[float, float]:
    """The passive terms counted once: half of c₂ − c₁ and of their ∂/∂θ at 0 bar (the
    last :func:`fixed` pressure; zero with ``passive="paper"``), of branch z."""
    if params[3] > 0.5:
        a = fx.shape[3] - 1
        w1, d1 = fixed_value(fx, bfx, z, it, v, 0, a)
        w2, d2 = fixed_value(fx, bfx, z, it, v, 1, a)
        return 0.5 * (w2 - w1), 0.5 * (d2 - d1)
    return 0.0, 0.0


def cell(cl, cache, it: int, v: float, c: int, j: int):
    """Chamber c's cubics in u on pressure span j + 3 at the demand's angle (span ``it``,
    offset v): ``w[0:4]`` the value's coefficients, ``w[4:8]`` its ∂/∂θ's, then each one's
    :func:`_slope_rows` (``w[8]`` = 3w₃, ``w[9]`` = 2w₂, ``w[10]`` = 3w₇, ``w[11]`` = 2w₆).
    Computed on the cell's first use in the demand and kept in ``cache[c, j]`` (its last
    entry 1 once filled); the cubics in v in Estrin's form (see :func:`chamber`)."""
    w = cache[c, j]
    if w[12] == 0.0:
        a = cl[c, it - 3, j]
        v2 = v * v
        for n in range(4):
            w[n] = (a[3, n] * v + a[2, n]) * v2 + (a[1, n] * v + a[0, n])
            w[4 + n] = a[4, n] * v2 + (a[5, n] * v + a[1, n])
        w[8] = 3.0 * w[3]
        w[9] = 2.0 * w[2]
        w[10] = 3.0 * w[7]
        w[11] = 2.0 * w[6]
        w[12] = 1.0
    return w


def chamber(cl, tp, cache, it: int, v: float, c: int, p: float) -> tuple:
    """Chamber c's value, ∂/∂p, ∂/∂θ and ∂²/∂θ∂p at p and the demand's angle (span
    ``it``, offset v), from the pressure span's :func:`cell`. Both polynomials are
    evaluated in Estrin's form, (f₃x + f₂)x² + (f₁x + f₀): the hot path waits on them in
    every step, and this form's two halves run side by side (two multiply-adds deep
    instead of Horner's three)."""
    ip = span(tp, tp.shape[0] - 4, p)
    w = cell(cl, cache, it, v, c, ip - 3)
    u = p - tp[ip]
    u2 = u * u
    val = (w[3] * u + w[2]) * u2 + (w[1] * u + w[0])
    dp = w[8] * u2 + (w[9] * u + w[1])
    dt = (w[7] * u + w[6]) * u2 + (w[5] * u + w[4])
    dtp = w[10] * u2 + (w[11] * u + w[5])
    return val, dp, dt, dtp


def _piece(tp, n_basis: int, j: int, lo: float, hi: float) -> tuple[float, float]:
    """The part of [lo, hi] that pressure span j + 3 evaluates, as offsets u from its
    knot: the span's own interval, the end spans extended past the knots (as
    :func:`span`), empty (u0 > u1) where the two do not meet."""
    i = j + 3
    a = lo if i == 3 else max(lo, tp[i])
    b = hi if i == n_basis - 1 else min(hi, tp[i + 1])
    return a - tp[i], b - tp[i]


def _cubic_range(f0: float, f1: float, f2: float, f3: float, u0: float, u1: float,
                 least: float, most: float) -> tuple[float, float]:
    """(least, most) widened by the range of f₀ + f₁u + f₂u² + f₃u³ over [u0, u1]: the
    cubic at the ends and where its derivative, a quadratic, vanishes inside (its roots
    found once: the one of larger magnitude first, no cancellation, the other from the
    roots' product)."""
    v0 = ((f3 * u0 + f2) * u0 + f1) * u0 + f0
    v1 = ((f3 * u1 + f2) * u1 + f1) * u1 + f0
    least = min(least, v0, v1)
    most = max(most, v0, v1)
    a2, a1, a0 = 3.0 * f3, 2.0 * f2, f1
    r1 = math.nan
    r2 = math.nan
    if a2 == 0.0:
        if a1 != 0.0:
            r1 = -a0 / a1
    else:
        disc = a1 * a1 - 4.0 * a2 * a0
        if disc >= 0.0:
            q = -0.5 * (a1 + math.copysign(math.sqrt(disc), a1))
            r1 = q / a2
            if q != 0.0:
                r2 = a0 / q
    if u0 < r1 < u1:
        val = ((f3 * r1 + f2) * r1 + f1) * r1 + f0
        least = min(least, val)
        most = max(most, val)
    if u0 < r2 < u1:
        val = ((f3 * r2 + f2) * r2 + f1) * r2 + f0
        least = min(least, val)
        most = max(most, val)
    return least, most


def value_range(cl, tp, cache, it: int, v: float, c: int, row: int, lo: float,
                hi: float) -> tuple[float, float]:
    """The least and the greatest of chamber c's value (``row`` 0, N·m) or of its ∂/∂θ
    (``row`` 4, N·m/rad) over pressures [lo, hi] at the demand's angle, exactly (to
    rounding): :func:`combination_range` with weights (1, 0) or (0, 1)."""
    if row == 0:
        return combination_range(cl, tp, cache, it, v, c, 1.0, 0.0, lo, hi)
    return combination_range(cl, tp, cache, it, v, c, 0.0, 1.0, lo, hi)


def combination_range(cl, tp, cache, it: int, v: float, c: int, a: float, b: float,
                      lo: float, hi: float) -> tuple[float, float]:
    """The least and the greatest of a·(chamber c's value) + b·(its ∂/∂θ) over pressures
    [lo, hi] at the demand's angle (N·m times a's unit), exactly (to rounding): on each
    span the combination is a cubic, its range by :func:`_cubic_range`."""
    n_basis = tp.shape[0] - 4
    least = math.inf
    most = -math.inf
    for i in range(span(tp, n_basis, lo), span(tp, n_basis, hi) + 1):
        u0, u1 = _piece(tp, n_basis, i - 3, lo, hi)
        if u0 > u1:
            continue
        w = cell(cl, cache, it, v, c, i - 3)
        least, most = _cubic_range(a * w[0] + b * w[4], a * w[1] + b * w[5],
                                   a * w[2] + b * w[6], a * w[3] + b * w[7], u0, u1,
                                   least, most)
    return least, most


def slope_range(cl, tp, cache, it: int, v: float, c: int, row: int, lo: float,
                hi: float) -> tuple[float, float]:
    """The least and the greatest of ∂/∂p of chamber c's value (``row`` 0, N·m/bar) or of
    its ∂/∂θ (``row`` 4, N·m/(rad·bar)) over pressures [lo, hi] at the demand's angle,
    exactly (to rounding): on each span a quadratic (:func:`_cubic_range` of the
    derivative's coefficients, :func:`cell`'s ``w[8:12]``)."""
    n_basis = tp.shape[0] - 4
    least = math.inf
    most = -math.inf
    k = 8 if row == 0 else 10
    for i in range(span(tp, n_basis, lo), span(tp, n_basis, hi) + 1):
        u0, u1 = _piece(tp, n_basis, i - 3, lo, hi)
        if u0 > u1:
            continue
        w = cell(cl, cache, it, v, c, i - 3)
        least, most = _cubic_range(w[row + 1], w[k + 1], w[k], 0.0, u0, u1, least, most)
    return least, most


def leftovers(cl, tp, cache, it: int, v: float, c: int, lo: float, hi: float, m: float,
              fm: float, dm: float, gm: float, qm: float, curved: bool) -> tuple:
    """What the linearisation at m leaves of chamber c over pressures [lo, hi] at the
    demand's angle, in one pass over the spans: the range of f(p) − fm − dm·(p − m) of its
    value (fm, dm: value and ∂/∂p at m) and of its ∂/∂θ (gm, qm), exactly (to rounding: on
    each span a cubic, :func:`_cubic_range`) — tighter than any curvature bound, and zero
    where the map is affine in p (a slack muscle's flat stretch leaves only its own
    ripple); and where ``curved``, bounds on the magnitude of ∂²/∂p² of both (N·m/bar²,
    N·m/(rad·bar²)): on each span linear in u, largest at one of the piece's ends, exact.
    Returns (value lo, hi, ∂/∂θ lo, hi, curvature of the value, of the ∂/∂θ)."""
    n_basis = tp.shape[0] - 4
    v_lo = math.inf
    v_hi = -math.inf
    k_lo = math.inf
    k_hi = -math.inf
    m_val = 0.0
    m_dt = 0.0
    for i in range(span(tp, n_basis, lo), span(tp, n_basis, hi) + 1):
        u0, u1 = _piece(tp, n_basis, i - 3, lo, hi)
        if u0 > u1:
            continue
        w = cell(cl, cache, it, v, c, i - 3)
        if curved:
            m_val = max(m_val, abs(w[9] + 2.0 * w[8] * u0), abs(w[9] + 2.0 * w[8] * u1))
            m_dt = max(m_dt, abs(w[11] + 2.0 * w[10] * u0), abs(w[11] + 2.0 * w[10] * u1))
        du = tp[i] - m
        v_lo, v_hi = _cubic_range(w[0] - fm - dm * du, w[1] - dm, w[2], w[3], u0, u1, v_lo,
                                  v_hi)
        k_lo, k_hi = _cubic_range(w[4] - gm - qm * du, w[5] - qm, w[6], w[7], u0, u1, k_lo,
                                  k_hi)
    return v_lo, v_hi, k_lo, k_hi, m_val, m_dt


def model(cl, tp, cache, it: int, v: float, base_t: float, base_k: float, p1: float,
           p2: float) -> tuple:
    """τ, K and E at (p1, p2): τ = c₂ − c₁ − base_t, K = −(∂c₂/∂θ − ∂c₁/∂θ − base_k)."""
    v1, dp1, dt1, dtp1 = chamber(cl, tp, cache, it, v, 0, p1)
    v2, dp2, dt2, dtp2 = chamber(cl, tp, cache, it, v, 1, p2)
    tau = v2 - v1 - base_t
    k = -(dt2 - dt1 - base_k)
    return tau, k, -dp1, dp2, dtp1, -dtp2


def pair(cl, tp, cache, it: int, v: float, base_t: float, base_k: float, p1: float,
          p2: float, m1: tuple, m2: tuple) -> tuple:
    """:func:`model` with each chamber's last evaluation remembered (``m1``, ``m2``: its
    pressure, value, ∂/∂p, ∂/∂θ, ∂²/∂θ∂p): on a box edge one pressure stays put, and its
    chamber is not evaluated again. Returns (τ, K, E₁₁, E₁₂, E₂₁, E₂₂, m1, m2), the same
    numbers as :func:`model`."""
    if p1 != m1[0]:
        a, dp, dt, dtp = chamber(cl, tp, cache, it, v, 0, p1)
        m1 = (p1, a, dp, dt, dtp)
    if p2 != m2[0]:
        a, dp, dt, dtp = chamber(cl, tp, cache, it, v, 1, p2)
        m2 = (p2, a, dp, dt, dtp)
    tau = m2[1] - m1[1] - base_t
    k = -(m2[3] - m1[3] - base_k)
    return tau, k, -m1[2], m2[2], m1[4], -m2[4], m1, m2


#: A chamber memo of :func:`pair` that matches no pressure.
NO_MEMO = (math.nan, 0.0, 0.0, 0.0, 0.0)


def grid_pressure(lo: float, hi: float, a: int, grid: int) -> float:
    """The a-th of the start grid's ``grid`` pressures from lo to hi, both included (bar);
    :func:`fixed` tabulates the chambers at these for the full box."""
    return lo + (hi - lo) * (a / (grid - 1))


def on_branch(cl, tt, fx, bcl, bfx, params, theta: float, z: float) -> tuple:
    """The evaluation state of a demand at angle ``theta`` on hysteresis branch z (0: the
    centre; z is read only if the model has a band, ``bcl`` not empty): (cache, it, v,
    z used, the passive terms base_t, base_k)."""
    if bcl.shape[0] == 0:
        z = 0.0
    if z != 0.0:
        cache, it, v = branch_demand(cl, bcl, tt, theta, z)
    else:
        cache, it, v = demand(cl, tt, theta)
    base_t, base_k = passive(fx, bfx, z, it, v, params)
    return cache, it, v, z, base_t, base_k


def linearisation(cl, tt, tp, fx, bcl, bfx, params, theta: float, z: float, p1: float,
                  p2: float) -> tuple:
    """(τ, K, E₁₁, E₁₂, E₂₁, E₂₂) of the tables at one point (θ in the valid range) of
    branch z."""
    cache, it, v, _, base_t, base_k = on_branch(cl, tt, fx, bcl, bfx, params, theta, z)
    return model(cl, tp, cache, it, v, base_t, base_k, p1, p2)


def evaluate(cl, tt, tp, fx, bcl, bfx, params, theta: float, z: float, p1: float,
             p2: float) -> tuple:
    """(τ, K) of the tables at one point (θ in the valid range) of branch z."""
    m = linearisation(cl, tt, tp, fx, bcl, bfx, params, theta, z, p1, p2)
    return m[0], m[1]


def objective(cl, tt, tp, fx, bcl, bfx, params, theta: float, z: float, tau_d: float,
              k_d: float, p1: float, p2: float) -> tuple:
    """The weighted objective w_τ(τ − τ_d)² + w_K(K − K_d)² at (p1, p2) of branch z and
    its gradient (for references and cross-checks; not on the hot path)."""
    tau, k, e11, e12, e21, e22 = linearisation(cl, tt, tp, fx, bcl, bfx, params, theta, z,
                                               p1, p2)
    et = params[0] * (tau - tau_d)
    ek = params[1] * (k - k_d)
    f = et * (tau - tau_d) + ek * (k - k_d)
    return f, 2.0 * (et * e11 + ek * e21), 2.0 * (et * e12 + ek * e22)


def chamber_grid(cl, tt, tp, fx, bcl, bfx, params, theta: float, z: float, which: int,
                 pressures, out) -> None:
    """Chamber ``which`` (0 or 1) at ``theta`` and each of ``pressures`` on branch z: value
    into ``out[0]``, ∂/∂θ into ``out[1]`` (for the dense-grid reference)."""
    cache, it, v, _, _, _ = on_branch(cl, tt, fx, bcl, bfx, params, theta, z)
    for i in range(pressures.shape[0]):
        a, _, dt, _ = chamber(cl, tp, cache, it, v, which, pressures[i])
        out[0, i] = a
        out[1, i] = dt
