"""The attainable torque–stiffness set of a model nonlinear in pressure, at one angle.

The image of the pressure box under a nonlinear model is no parallelogram: its boundary
lies in the image of the box's four edges plus the image of the *critical set*, the
pressures inside the box where the model's E is singular (a pneumatic muscle's slack
region is one). Membership, distance and projection are answered exactly by the
nonlinear allocator, which minimises the weighted distance to the attainable set
(tested against a dense grid): a demand is attainable iff its optimum meets it, its
distance outside is the square root of the optimum, its projection what the allocator
achieves. The ranges are the prioritised allocator's answers at the extremes. Only the
signed distance *inside* (to the boundary) uses the sampled boundary curves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..allocation import DEFAULT_WEIGHTS, Allocator, Status
from ..errors import ConfigurationError

__all__ = ["NonlinearRegion", "extremes", "margins", "nonlinear_region"]

#: Samples per box edge and grid points per axis for the critical set.
EDGE_SAMPLES = 400
CRITICAL_GRID = 161
#: A demand counts as met when its weighted distance is below this (N·m-equivalent).
MET_TOL = 1e-9
#: Torque or stiffness demanded to push the prioritised allocator to an extreme: far
#: beyond any actuator, well inside the pipeline's input bound (1e9).
_FAR = 1e6

Out = np.ndarray | float | bool


@dataclass
class NonlinearRegion:
    """Attainable set {(τ(p), K(p)) : p_min ≤ p₁, p₂ ≤ p_max} of a nonlinear model at θ.

    Attributes
    ----------
    model : ModelLike
        A model nonlinear in pressure.
    theta : float
        The angle in rad.
    p_min, p_max : float
        The pressure box in bar.
    boundary : list of ndarray
        Curves (n, 2) of (τ N·m, K N·m/rad) that contain the region's boundary: the
        images of the box's four edges, then the images of the critical curves (det E = 0
        inside the box), each densely sampled.
    """

    model: Any
    theta: float
    p_min: float
    p_max: float
    boundary: list[np.ndarray]
    _allocators: dict[Any, Allocator] = field(default_factory=dict, repr=False)

    def _alloc(self, weights: tuple[float, float] = DEFAULT_WEIGHTS,
               priority: str | None = None) -> Allocator:
        w = (float(weights[0]), float(weights[1]))
        key = (w, priority)
        if key not in self._allocators:
            self._allocators[key] = Allocator(self.model, p_min=self.p_min, p_max=self.p_max,
                                              weights=w, priority=priority)
        return self._allocators[key]

    def _solve(self, torque: ArrayLike, stiffness: ArrayLike,
               weights: tuple[float, float]) -> tuple[Any, np.ndarray, tuple[int, ...]]:
        t, k = np.broadcast_arrays(np.asarray(torque, float), np.asarray(stiffness, float))
        res = self._alloc(weights).allocate_batch(np.full(t.size, self.theta), t.ravel(),
                                                  k.ravel())
        wt, wk = weights
        dist = np.sqrt(wt * res.torque_error ** 2 + wk * res.stiffness_error ** 2)
        return res, dist, t.shape

    def distance(self, torque: ArrayLike, stiffness: ArrayLike,
                 weights: tuple[float, float] = DEFAULT_WEIGHTS) -> np.ndarray | float:
        """Signed weighted distance of demands from the region (> 0 inside, < 0 outside).

        Parameters
        ----------
        torque : array_like
            Demanded torque in N·m.
        stiffness : array_like
            Demanded stiffness in N·m/rad.
        weights : (float, float)
            ``(w_τ, w_K)`` in 1/(N·m)² and 1/(N·m/rad)²: the allocator's metric.

        Returns
        -------
        ndarray or float
            N·m-equivalent (√(w_τ Δτ² + w_K ΔK²)). Outside: exact (the allocator's
            optimum); inside: the distance to the sampled boundary curves.
        """
        t, k = np.broadcast_arrays(np.asarray(torque, float), np.asarray(stiffness, float))
        out = _margins(self._alloc(weights), np.full(t.size, self.theta), t.ravel(),
                       k.ravel(), weights, {self.theta: self.boundary}).reshape(t.shape)
        return float(out) if out.ndim == 0 else out

    def contains(self, torque: ArrayLike, stiffness: ArrayLike, tol: float = 1e-9) -> Out:
        """Whether demands are attainable (the allocator meets them to ``tol``).

        Parameters
        ----------
        torque : array_like
            Demanded torque in N·m.
        stiffness : array_like
            Demanded stiffness in N·m/rad.
        tol : float
            Slack in the default weighted metric, N·m-equivalent.
        """
        res, dist, shape = self._solve(torque, stiffness, DEFAULT_WEIGHTS)
        ok = ((res.status == Status.FEASIBLE) | (dist <= tol)).reshape(shape)
        return bool(ok) if ok.ndim == 0 else ok

    def project(self, torque: ArrayLike, stiffness: ArrayLike,
                weights: tuple[float, float] = DEFAULT_WEIGHTS) -> tuple[Out, Out]:
        """The nearest attainable demand in the weighted norm (what the allocator achieves).

        Parameters
        ----------
        torque : array_like
            Demanded torque in N·m.
        stiffness : array_like
            Demanded stiffness in N·m/rad.
        weights : (float, float)
            ``(w_τ, w_K)`` in 1/(N·m)² and 1/(N·m/rad)².
        """
        res, _, shape = self._solve(torque, stiffness, weights)
        t, k = res.torque.reshape(shape), res.stiffness.reshape(shape)
        return (float(t), float(k)) if t.ndim == 0 else (t, k)

    def _extreme(self, value: ArrayLike, along: int) -> tuple[Out, Out]:
        c = np.atleast_1d(np.asarray(value, float)).ravel()
        alloc = self._alloc(priority="stiffness" if along == 0 else "torque")
        lo, hi = extremes(self.model, np.array([self.theta]), c, along, self.p_min, self.p_max,
                          alloc)
        shape = np.shape(value)
        lo, hi = lo.reshape(shape), hi.reshape(shape)
        return (float(lo), float(hi)) if lo.ndim == 0 else (lo, hi)

    def torque_range(self, stiffness: ArrayLike) -> tuple[Out, Out]:
        """(min, max) attainable torque in N·m at stiffness K (N·m/rad); NaN where none.

        Parameters
        ----------
        stiffness : array_like
            Stiffness in N·m/rad.
        """
        return self._extreme(stiffness, along=0)

    def stiffness_range(self, torque: ArrayLike) -> tuple[Out, Out]:
        """(min, max) attainable stiffness in N·m/rad at torque τ (N·m); NaN where none.

        Parameters
        ----------
        torque : array_like
            Torque in N·m.
        """
        return self._extreme(torque, along=1)


def nonlinear_region(model: Any, theta: float, p_min: float = 0.4,
                     p_max: float = 6.0) -> NonlinearRegion:
    """The attainable set of a nonlinear model at one angle (see :class:`NonlinearRegion`).

    Parameters
    ----------
    model : ModelLike
        A model nonlinear in pressure (``SplineModel``).
    theta : float
        Angle in rad (one: the boundary curves differ from angle to angle).
    p_min, p_max : float
        Pressure box in bar.
    """
    import contourpy

    th = np.asarray(theta, dtype=float)
    if th.ndim != 0:
        raise ConfigurationError("for a model nonlinear in pressure, feasible_region takes "
                                 "one angle at a time (its boundary is no parallelogram)")
    if not (math.isfinite(p_min) and math.isfinite(p_max) and 0 <= p_min < p_max):
        raise ConfigurationError(f"need 0 <= p_min < p_max (bar), got {p_min!r}, {p_max!r}")
    th_f = float(th)
    g = np.linspace(p_min, p_max, EDGE_SAMPLES)
    lo, hi = np.full_like(g, p_min), np.full_like(g, p_max)
    curves = []
    for p1, p2 in ((g, lo), (hi, g), (g[::-1], hi), (lo, g[::-1])):  # counter-clockwise
        curves.append(np.stack([model.torque(th_f, p1, p2), model.stiffness(th_f, p1, p2)],
                               -1))
    # the critical set: det E = 0 inside the box, by marching squares on a grid
    c = np.linspace(p_min, p_max, CRITICAL_GRID)
    P1, P2 = np.meshgrid(c, c, indexing="ij")
    E, _ = model.matrices(th_f, P1, P2)
    det = E[..., 0, 0] * E[..., 1, 1] - E[..., 0, 1] * E[..., 1, 0]
    gen = contourpy.contour_generator(P2, P1, det)
    for line in gen.lines(0.0):
        pts = np.asarray(line)
        q1, q2 = pts[:, 1], pts[:, 0]
        if q1.size >= 2:
            curves.append(np.stack([model.torque(th_f, q1, q2),
                                    model.stiffness(th_f, q1, q2)], -1))
    return NonlinearRegion(model, th_f, float(p_min), float(p_max), curves)


def extremes(model: Any, theta: np.ndarray, levels: np.ndarray, along: int, p_min: float,
             p_max: float, allocator: Allocator | None = None
             ) -> tuple[np.ndarray, np.ndarray]:
    """Attainable (min, max) of torque (``along=0``, at stiffness ``levels``) or of
    stiffness (``along=1``, at torque ``levels``) at each angle, shape (n_levels, n_theta);
    NaN where the level is not attainable. The prioritised nonlinear allocator, pushed to
    ±1e6 in the free quantity, gives them (as :meth:`NonlinearRegion.torque_range`).

    Parameters
    ----------
    model : ModelLike
        A model nonlinear in pressure.
    theta : ndarray
        Angles in rad.
    levels : ndarray
        Stiffness (N·m/rad) or torque (N·m) levels.
    along : {0, 1}
        0: torque limits at fixed stiffness; 1: stiffness limits at fixed torque.
    p_min, p_max : float
        The pressure box in bar.
    allocator : Allocator, optional
        The prioritised allocator to use (built from the arguments if not given).
    """
    alloc = allocator or Allocator(model, p_min=p_min, p_max=p_max,
                                   priority="stiffness" if along == 0 else "torque")
    th = np.broadcast_to(theta[None, :], (levels.size, theta.size)).ravel()
    c = np.broadcast_to(levels[:, None], (levels.size, theta.size)).ravel()
    ends = []
    for sign in (-1.0, 1.0):
        far = np.full(c.size, sign * _FAR)
        res = alloc.allocate_batch(th, far, c) if along == 0 else alloc.allocate_batch(th, c, far)
        got = res.stiffness if along == 0 else res.torque
        val = res.torque if along == 0 else res.stiffness
        met = np.abs(got - c) <= 1e-7 * (1.0 + np.abs(c))
        ends.append(np.where(met, val, np.nan).reshape(levels.size, theta.size))
    return ends[0], ends[1]


def margins(model: Any, theta: np.ndarray, torque: np.ndarray, stiffness: np.ndarray,
            p_min: float, p_max: float,
            weights: tuple[float, float] = DEFAULT_WEIGHTS) -> np.ndarray:
    """Signed weighted distance of each demand (θᵢ, τᵢ, Kᵢ) from its angle's attainable
    set (> 0 inside), N·m-equivalent: exact outside (the nonlinear allocator's optimum),
    inside the distance to the boundary curves of each distinct angle's region.

    Parameters
    ----------
    model : ModelLike
        A model nonlinear in pressure.
    theta : ndarray
        Angles in rad (within the model's range).
    torque : ndarray
        Demanded torques in N·m.
    stiffness : ndarray
        Demanded stiffnesses in N·m/rad.
    p_min, p_max : float
        The pressure box in bar.
    weights : (float, float)
        The metric, as the allocator's weights.
    """
    alloc = Allocator(model, p_min=p_min, p_max=p_max,
                      weights=(float(weights[0]), float(weights[1])))
    return _margins(alloc, theta, torque, stiffness, weights, {})


def _margins(alloc: Allocator, theta: np.ndarray, torque: np.ndarray, stiffness: np.ndarray,
             weights: tuple[float, float], boundaries: dict[float, list[np.ndarray]]
             ) -> np.ndarray:
    """:func:`margins` with an allocator and the boundary curves known so far (by angle)."""
    res = alloc.allocate_batch(theta, torque, stiffness)
    wt, wk = alloc.settings.weights
    dist = np.sqrt(wt * res.torque_error ** 2 + wk * res.stiffness_error ** 2)
    inside = (res.status == Status.FEASIBLE) | (dist <= MET_TOL)
    out = -dist
    s = np.sqrt(np.asarray(weights, float))
    s_ = alloc.settings
    for angle in np.unique(theta[inside]):
        key = float(angle)
        if key not in boundaries:
            boundaries[key] = nonlinear_region(alloc.model, key, s_.p_min, s_.p_max).boundary
        curves = np.concatenate(boundaries[key]) * s
        for i in np.flatnonzero(inside & (theta == angle)):
            out[i] = float(np.min(np.hypot(curves[:, 0] - torque[i] * s[0],
                                           curves[:, 1] - stiffness[i] * s[1])))
    return out
