"""Reference optima for the nonlinear allocation: a dense grid over the box, polished by
scipy's L-BFGS-B — exhaustive where the fast method starts from a coarse grid, and a
general-purpose local optimiser where it takes exact-QP steps. For tests and benchmarks.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["dense_grid_optimum"]


def dense_grid_optimum(allocator: Any, theta: np.ndarray, tau_d: np.ndarray,
                       k_d: np.ndarray, n: int = 201, branch: float = 0.0
                       ) -> tuple[np.ndarray, ...]:
    """The global optimum of a (weighted) nonlinear allocation, by brute force.

    For each demand: the objective on an n × n grid over the box (both ends included),
    then L-BFGS-B (bounds = the box, analytic gradient) from the best grid point. With
    n = 201 the grid's cells are 28 mbar wide on 0.4–6 bar, finer than any local minimum
    of a fitted map's objective is narrow, so the polished point is the global optimum.

    Parameters
    ----------
    allocator : Allocator
        A ``nonlinear`` Allocator (weighted, no rate limit): its model and settings.
    theta : ndarray
        Joint angles in rad, inside the model's valid range.
    tau_d : ndarray
        Desired torques in N·m.
    k_d : ndarray
        Desired stiffnesses in N·m/rad.
    n : int
        Grid points per axis.
    branch : float
        Hysteresis branch z in [−1, 1] of every demand (a model with a band; 0 the centre).

    Returns
    -------
    (p1, p2, objective) : tuple of ndarray
        Optimal pressures (bar) and the objective there (w_τ·(N·m)² + w_K·(N·m/rad)²).
    """
    from scipy.optimize import minimize

    from ._jit import compiled
    from .families import spline_tables
    from .kernels import spline_eval

    if allocator.method != "nonlinear" or allocator.settings.priority is not None:
        raise ValueError("dense_grid_optimum needs a weighted 'nonlinear' Allocator")
    objective = compiled(spline_eval.objective)
    grid_values = compiled(spline_eval.chamber_grid)
    params = allocator.params
    tables = spline_tables(allocator.model, params)
    s = allocator.settings
    wt, wk = s.weights
    g = np.linspace(s.p_min, s.p_max, n)
    once = params[3] > 0.5
    z = float(branch)
    zero = np.zeros(1)
    out = np.empty((2, n))
    base = np.empty((2, 1))
    p1, p2, f = (np.empty(theta.size) for _ in range(3))
    for i in range(theta.size):
        th = float(theta[i])
        grid_values(*tables, params, th, z, 0, g, out)
        c1, d1 = out[0].copy(), out[1].copy()
        grid_values(*tables, params, th, z, 1, g, out)
        c2, d2 = out[0], out[1]
        bt = bk = 0.0
        if once:
            grid_values(*tables, params, th, z, 0, zero, base)
            a0, a1 = base[0, 0], base[1, 0]
            grid_values(*tables, params, th, z, 1, zero, base)
            bt, bk = 0.5 * (base[0, 0] - a0), 0.5 * (base[1, 0] - a1)
        tau = c2[None, :] - c1[:, None] - bt
        k = -(d2[None, :] - d1[:, None] - bk)
        obj = wt * (tau - tau_d[i]) ** 2 + wk * (k - k_d[i]) ** 2
        a, b = np.unravel_index(int(np.argmin(obj)), obj.shape)

        def fun(x: np.ndarray, th: float = th, i: int = i) -> tuple[float, np.ndarray]:
            v, g1, g2 = objective(*tables, params, th, z, tau_d[i], k_d[i], x[0], x[1])
            return v, np.array([g1, g2])

        res = minimize(fun, np.array([g[a], g[b]]), jac=True, method="L-BFGS-B",
                       bounds=[(s.p_min, s.p_max)] * 2,
                       options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 200})
        best = float(obj[a, b])
        if res.fun <= best:
            p1[i], p2[i], f[i] = res.x[0], res.x[1], res.fun
        else:
            p1[i], p2[i], f[i] = g[a], g[b], best
    return p1, p2, f
