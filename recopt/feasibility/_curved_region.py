"""The attainable torque–stiffness set of a model nonlinear in pressure, at one or many angles.

The image of the pressure box under a nonlinear model is no parallelogram: its boundary
lies in the image of the box's four edges plus the image of the *critical set*, the
pressures inside the box where the model's E is singular (a pneumatic muscle's slack
region is one). Membership, distance and projection are answered exactly by the
nonlinear allocator, which minimises the weighted distance to the attainable set
(tested against a dense grid): a demand is attainable iff its optimum meets it, its
distance outside is the square root of the optimum, its projection what the allocator
achieves. The ranges are the prioritised allocator's answers at the extremes. Only the
signed distance *inside* (to the boundary) uses the sampled boundary points.

Everything is batched over angles (and boxes): one allocator batch for all demands, and
the boundary samples of all angles from a few vectorised model evaluations. They rest on
the spline family's structure — each chamber's torque depends on its own pressure only, so
column j of E(θ, p) depends on (θ, p_j) alone — which makes det E on an n × n pressure grid
an outer product of four functions evaluated at n pressures. The critical set is found by
marching squares on that grid, vectorised (the crossings of det E = 0 on the grid's edges,
linearly interpolated: the vertices ``contourpy`` gives, tested).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..allocation import DEFAULT_WEIGHTS, Allocator, Status
from ..errors import ConfigurationError

__all__ = ["BoundarySamples", "NonlinearRegion", "boundary_samples", "extremes", "margins",
           "nonlinear_region", "region_areas"]

#: Samples per box edge and grid points per axis for the critical set.
EDGE_SAMPLES = 400
CRITICAL_GRID = 161
#: Midpoints per axis of the quadrature of the area, ∫|det E| dp.
AREA_GRID = 400
#: A demand counts as met when its weighted distance is below this (N·m-equivalent).
MET_TOL = 1e-9
#: Torque or stiffness demanded to push the prioritised allocator to an extreme: far
#: beyond any actuator, well inside the pipeline's input bound (1e9).
_FAR = 1e6
#: Grid values evaluated at once when sampling boundaries (bounds the working memory).
_CHUNK_VALUES = 2 ** 21

Out = np.ndarray | float | bool


def _check_box(p_min: ArrayLike, p_max: ArrayLike) -> None:
    lo, hi = np.asarray(p_min, float), np.asarray(p_max, float)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(0 <= lo)
            and np.all(lo < hi)):
        raise ConfigurationError(f"need 0 <= p_min < p_max (bar), got {p_min!r}, {p_max!r}")


def _box_grid(lo: np.ndarray, hi: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Pressures lo + (hi − lo)·u (bar), (n, u.size), for each box."""
    return lo[:, None] + (hi - lo)[:, None] * u[None, :]


def _columns(model: Any, theta: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, ...]:
    """E's entries along the diagonal p₁ = p₂ = g: (E₁₁, E₂₁) are functions of p₁ only,
    (E₁₂, E₂₂) of p₂ only (each chamber's own pressure)."""
    E, _ = model.matrices(theta[:, None], g, g)
    E = np.broadcast_to(E, (*g.shape, 2, 2))  # a linear model's E is one per angle
    return E[..., 0, 0], E[..., 1, 0], E[..., 0, 1], E[..., 1, 1]


def _det_grid(model: Any, theta: np.ndarray, g: np.ndarray) -> np.ndarray:
    """det E at every (p₁ = g[i], p₂ = g[j]) of each angle's grid, (n, m, m): the outer
    product of the columns (the same products as E₁₁E₂₂ − E₁₂E₂₁ on the full grid)."""
    a1, b1, a2, b2 = _columns(model, theta, g)
    return a1[:, :, None] * b2[:, None, :] - a2[:, None, :] * b1[:, :, None]


def _crossings(det: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, ...]:
    """Marching squares' vertices of det = 0: (region index, p₁, p₂) of every grid edge
    whose ends lie on either side (> 0 counts as above, as contourpy), interpolated."""
    above = det > 0
    out = []
    for axis in (2, 1):  # along p₂, then along p₁
        a = [slice(None)] * 3
        b = [slice(None)] * 3
        a[axis], b[axis] = slice(None, -1), slice(1, None)
        n, i, j = np.nonzero(above[tuple(a)] != above[tuple(b)])
        step = (0, 1) if axis == 2 else (1, 0)
        d0, d1 = det[n, i, j], det[n, i + step[0], j + step[1]]
        t = d0 / (d0 - d1)
        if axis == 2:
            q1, q2 = g[n, i], g[n, j] + t * (g[n, j + 1] - g[n, j])
        else:
            q1, q2 = g[n, i] + t * (g[n, i + 1] - g[n, i]), g[n, j]
        out.append((n, q1, q2))
    return tuple(np.concatenate(parts) for parts in zip(*out))


@dataclass(frozen=True)
class BoundarySamples:
    """Sampled boundary candidates of many attainable sets (one per angle and box).

    Attributes
    ----------
    edges : ndarray, shape (n, 4 · EDGE_SAMPLES, 2)
        (τ N·m, K N·m/rad) along the images of the box's edges, counter-clockwise in p.
    critical_index : ndarray of int, shape (m,)
        The region each critical sample belongs to.
    critical : ndarray, shape (m, 2)
        (τ, K) of the critical set's samples (det E = 0 inside the box).
    """

    edges: np.ndarray
    critical_index: np.ndarray
    critical: np.ndarray

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """All samples as (region index (k,), (τ, K) (k, 2))."""
        n, s = self.edges.shape[:2]
        idx = np.concatenate([np.repeat(np.arange(n), s), self.critical_index])
        return idx, np.concatenate([self.edges.reshape(-1, 2), self.critical])

    def extents(self) -> dict[str, np.ndarray]:
        """Per region the sampled extremes: ``torque_min``, ``torque_max`` (N·m),
        ``stiffness_min``, ``stiffness_max`` (N·m/rad)."""
        idx, pts = self.points()
        n = self.edges.shape[0]
        out = {}
        for name, col in (("torque", 0), ("stiffness", 1)):
            lo, hi = np.full(n, np.inf), np.full(n, -np.inf)
            np.minimum.at(lo, idx, pts[:, col])
            np.maximum.at(hi, idx, pts[:, col])
            out[f"{name}_min"], out[f"{name}_max"] = lo, hi
        return out


def _regions(theta: ArrayLike, p_min: ArrayLike, p_max: ArrayLike
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Angles (rad) and boxes (bar) broadcast to one 1-D array of regions, the box checked."""
    _check_box(p_min, p_max)
    th, lo, hi = (np.ravel(a).astype(float) for a in np.broadcast_arrays(
        np.asarray(theta, float), np.asarray(p_min, float), np.asarray(p_max, float)))
    return th, lo, hi


def boundary_samples(model: Any, theta: ArrayLike, p_min: ArrayLike,
                     p_max: ArrayLike) -> BoundarySamples:
    """Boundary candidates of the attainable sets at angles ``theta`` (rad) for boxes
    [p_min, p_max] (bar), all broadcast to one 1-D array of regions; vectorised, in chunks
    of bounded memory.

    Parameters
    ----------
    model : ModelLike
        A model whose chambers each depend on their own pressure only (both families).
    theta : array_like
        Angles in rad.
    p_min, p_max : array_like
        The boxes in bar.
    """
    th, lo, hi = _regions(theta, p_min, p_max)
    step = max(1, _CHUNK_VALUES // (CRITICAL_GRID ** 2 + 8 * EDGE_SAMPLES))
    parts = [_sample_chunk(model, th[a:a + step], lo[a:a + step], hi[a:a + step], a)
             for a in range(0, th.size, step)]
    if not parts:
        return BoundarySamples(np.zeros((0, 4 * EDGE_SAMPLES, 2)), np.zeros(0, int),
                               np.zeros((0, 2)))
    return BoundarySamples(*(np.concatenate(x) for x in zip(*parts)))


def region_areas(model: Any, theta: ArrayLike, p_min: ArrayLike,
                 p_max: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Area and folding of the attainable sets at angles ``theta`` (rad) for boxes
    [p_min, p_max] (bar), broadcast to one 1-D array of regions, vectorised.

    Parameters
    ----------
    model : ModelLike
        A model whose chambers each depend on their own pressure only (both families).
    theta : array_like
        Angles in rad.
    p_min, p_max : array_like
        The boxes in bar.

    Returns
    -------
    area : ndarray
        ∫ abs(det E) dp over the box by the midpoint rule on AREA_GRID² cells,
        N·m · N·m/rad: the region's area where the map does not fold over itself; where
        it folds (``folded``), each sheet counts (an upper bound).
    folded : ndarray of bool
        Whether det E takes both signs in the box (beyond 1e-9 of its largest magnitude).
    """
    th, lo, hi = _regions(theta, p_min, p_max)
    area, folded = np.zeros(th.size), np.zeros(th.size, bool)
    step = max(1, _CHUNK_VALUES // AREA_GRID ** 2)
    for a in range(0, th.size, step):
        sl = slice(a, a + step)
        mid = _box_grid(lo[sl], hi[sl], (np.arange(AREA_GRID) + 0.5) / AREA_GRID)
        det = _det_grid(model, th[sl], mid).reshape(mid.shape[0], -1)
        area[sl] = np.abs(det).sum(axis=1) * ((hi[sl] - lo[sl]) / AREA_GRID) ** 2
        tol = 1e-9 * np.max(np.abs(det), axis=1)
        folded[sl] = (det.max(axis=1) > tol) & (det.min(axis=1) < -tol)
    return area, folded


def _sample_chunk(model: Any, th: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                  offset: int) -> tuple[np.ndarray, ...]:
    g = _box_grid(lo, hi, np.linspace(0.0, 1.0, EDGE_SAMPLES))
    low, high = np.broadcast_to(lo[:, None], g.shape), np.broadcast_to(hi[:, None], g.shape)
    rev = g[:, ::-1]
    # counter-clockwise in (p₁, p₂): bottom, right, top, left
    p1 = np.concatenate([g, high, rev, low], axis=1)
    p2 = np.concatenate([low, g, high, rev], axis=1)
    t = th[:, None]
    edges = np.stack([np.asarray(model.torque(t, p1, p2), float),
                      np.asarray(model.stiffness(t, p1, p2), float)], -1)
    c = _box_grid(lo, hi, np.linspace(0.0, 1.0, CRITICAL_GRID))
    det = _det_grid(model, th, c)
    n, q1, q2 = _crossings(det, c)
    crit = np.stack([np.asarray(model.torque(th[n], q1, q2), float).reshape(-1),
                     np.asarray(model.stiffness(th[n], q1, q2), float).reshape(-1)], -1)
    return edges, n + offset, crit.reshape(-1, 2)


def _nearest_distance(pt_index: np.ndarray, points: np.ndarray, q_index: np.ndarray,
                      queries: np.ndarray) -> np.ndarray:
    """Distance of each query to the nearest point of the same index (points (k, 2),
    queries (m, 2), already in the metric's scale), all at once: one k-d tree in three
    dimensions, the index lifted by a power of two that no in-plane distance reaches."""
    from scipy.spatial import cKDTree

    if queries.shape[0] == 0:
        return np.zeros(0)
    reach = max(float(np.max(np.abs(points))), float(np.max(np.abs(queries))), 1.0)
    lift = 2.0 ** math.ceil(math.log2(8.0 * reach))
    tree = cKDTree(np.column_stack([points, pt_index * lift]))
    d, _ = tree.query(np.column_stack([queries, q_index * lift]))
    return np.asarray(d)


@dataclass
class NonlinearRegion:
    """Attainable sets {(τ(p), K(p)) : p_min ≤ p₁, p₂ ≤ p_max} of a nonlinear model at the
    angle(s) ``theta``.

    Demands broadcast against the angles' shape, as :class:`FeasibleRegion`'s do
    (``region.torque_range(levels[:, None])`` gives (n_levels, n_theta)); every query is
    one batch of the allocator over all angles.

    Attributes
    ----------
    model : ModelLike
        A model nonlinear in pressure.
    theta : ndarray
        The angle(s) in rad (shape ``()`` for one).
    p_min, p_max : float
        The pressure box in bar.
    samples : BoundarySamples
        The sampled boundary candidates, areas and folding of every angle's region.
    """

    model: Any
    theta: np.ndarray
    p_min: float
    p_max: float
    samples: BoundarySamples
    _allocators: dict[Any, Allocator] = field(default_factory=dict, repr=False)

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of the angle array the regions were computed for."""
        return self.theta.shape

    @cached_property
    def boundary(self) -> list[np.ndarray]:
        """Curves (n, 2) of (τ N·m, K N·m/rad) that contain the region's boundary (one
        angle): the images of the box's four edges, then the images of the critical
        curves (det E = 0 inside the box, by ``contourpy``), each densely sampled."""
        import contourpy

        if self.theta.ndim != 0:
            raise ConfigurationError("boundary curves are drawn one angle at a time: "
                                     "nonlinear_region(model, theta[i])")
        th = float(self.theta)
        curves = list(self.samples.edges[0].reshape(4, EDGE_SAMPLES, 2))
        c = _box_grid(np.array([self.p_min]), np.array([self.p_max]),
                      np.linspace(0.0, 1.0, CRITICAL_GRID))
        det = _det_grid(self.model, np.array([th]), c)[0]
        P1, P2 = np.meshgrid(c[0], c[0], indexing="ij")
        for line in contourpy.contour_generator(P2, P1, det).lines(0.0):
            pts = np.asarray(line)
            q1, q2 = pts[:, 1], pts[:, 0]
            if q1.size >= 2:
                curves.append(np.stack([self.model.torque(th, q1, q2),
                                        self.model.stiffness(th, q1, q2)], -1))
        return curves

    @cached_property
    def _areas(self) -> tuple[np.ndarray, np.ndarray]:
        return region_areas(self.model, self.theta.reshape(-1), self.p_min, self.p_max)

    @property
    def area(self) -> np.ndarray | float:
        """∫ abs(det E) dp over the box (N·m · N·m/rad, :func:`region_areas`): the area of each
        region where its map does not fold (``folded`` False); where it folds, an upper
        bound."""
        return _shaped(self._areas[0], self.shape)

    @property
    def folded(self) -> np.ndarray | bool:
        """Whether the map folds over itself at each angle (det E takes both signs)."""
        return _shaped(self._areas[1], self.shape)

    def extents(self) -> dict[str, np.ndarray | float]:
        """Torque (N·m) and stiffness (N·m/rad) extremes of each region from its sampled
        boundary: ``torque_min``, ``torque_max``, ``stiffness_min``, ``stiffness_max``."""
        return {k: _shaped(v, self.shape) for k, v in self.samples.extents().items()}

    def at(self, i: int) -> NonlinearRegion:
        """The region at the angle of flat index ``i`` (its own ``boundary`` curves)."""
        th = self.theta.reshape(-1)
        s = self.samples
        keep = s.critical_index == i
        one = BoundarySamples(s.edges[i:i + 1], np.zeros(int(keep.sum()), int),
                              s.critical[keep])
        return NonlinearRegion(self.model, np.asarray(th[i]), self.p_min, self.p_max, one)

    def _alloc(self, weights: tuple[float, float] = DEFAULT_WEIGHTS,
               priority: str | None = None) -> Allocator:
        w = (float(weights[0]), float(weights[1]))
        key = (w, priority)
        if key not in self._allocators:
            self._allocators[key] = Allocator(self.model, p_min=self.p_min, p_max=self.p_max,
                                              weights=w, priority=priority)
        return self._allocators[key]

    def _demands(self, torque: ArrayLike, stiffness: ArrayLike
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, ...]]:
        """(flat angle index, τ, K, shape): demands broadcast against the angles."""
        t, k = np.broadcast_arrays(np.asarray(torque, float), np.asarray(stiffness, float))
        shape = np.broadcast_shapes(t.shape, self.shape)
        idx = np.broadcast_to(np.arange(self.theta.size).reshape(self.shape), shape)
        return (idx.ravel(), np.broadcast_to(t, shape).ravel(),
                np.broadcast_to(k, shape).ravel(), shape)

    def _solve(self, torque: ArrayLike, stiffness: ArrayLike, weights: tuple[float, float]
               ) -> tuple[Any, np.ndarray, np.ndarray, tuple[int, ...]]:
        idx, t, k, shape = self._demands(torque, stiffness)
        res = self._alloc(weights).allocate_batch(self.theta.reshape(-1)[idx], t, k)
        wt, wk = weights
        dist = np.sqrt(wt * res.torque_error ** 2 + wk * res.stiffness_error ** 2)
        return res, dist, idx, shape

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
            optimum); inside: the distance to the sampled boundary.
        """
        idx, t, k, shape = self._demands(torque, stiffness)
        alloc = self._alloc(weights)
        res = alloc.allocate_batch(self.theta.reshape(-1)[idx], t, k)
        out = _signed(res, alloc.settings.weights, idx, t, k, weights, self.samples)
        return _shaped(out, shape)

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
        res, dist, _, shape = self._solve(torque, stiffness, DEFAULT_WEIGHTS)
        return _shaped((res.status == Status.FEASIBLE) | (dist <= tol), shape)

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
        res, _, _, shape = self._solve(torque, stiffness, weights)
        return _shaped(res.torque, shape), _shaped(res.stiffness, shape)

    def _extreme(self, value: ArrayLike, along: int) -> tuple[Out, Out]:
        c = np.asarray(value, float)
        shape = np.broadcast_shapes(c.shape, self.shape)
        th = np.broadcast_to(self.theta, shape).ravel()
        alloc = self._alloc(priority="stiffness" if along == 0 else "torque")
        lo, hi = _extremes_at(alloc, th, np.broadcast_to(c, shape).ravel(), along)
        return _shaped(lo, shape), _shaped(hi, shape)

    def torque_range(self, stiffness: ArrayLike) -> tuple[Out, Out]:
        """(min, max) attainable torque in N·m at stiffness K (N·m/rad); NaN where none.

        Parameters
        ----------
        stiffness : array_like
            Stiffness in N·m/rad (broadcast against the angles).
        """
        return self._extreme(stiffness, along=0)

    def stiffness_range(self, torque: ArrayLike) -> tuple[Out, Out]:
        """(min, max) attainable stiffness in N·m/rad at torque τ (N·m); NaN where none.

        Parameters
        ----------
        torque : array_like
            Torque in N·m (broadcast against the angles).
        """
        return self._extreme(torque, along=1)


def nonlinear_region(model: Any, theta: ArrayLike, p_min: float = 0.4,
                     p_max: float = 6.0) -> NonlinearRegion:
    """The attainable sets of a nonlinear model at angle(s) ``theta`` (see
    :class:`NonlinearRegion`), all angles at once.

    Parameters
    ----------
    model : ModelLike
        A model nonlinear in pressure (``SplineModel``).
    theta : float or array_like
        Angle(s) in rad.
    p_min, p_max : float
        Pressure box in bar.
    """
    _check_box(p_min, p_max)
    if np.ndim(p_min) or np.ndim(p_max):
        raise ConfigurationError("p_min and p_max are one box (floats, bar)")
    th = np.asarray(theta, dtype=float)
    return NonlinearRegion(model, th, float(p_min), float(p_max),
                           boundary_samples(model, th.reshape(-1), p_min, p_max))


def _extremes_at(alloc: Allocator, theta: np.ndarray, c: np.ndarray, along: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) of the free quantity at each (θᵢ, level cᵢ), flat; NaN where the level
    is not attainable: the prioritised allocator pushed to ±1e6 in the free quantity."""
    ends = []
    for sign in (-1.0, 1.0):
        far = np.full(c.size, sign * _FAR)
        res = (alloc.allocate_batch(theta, far, c) if along == 0
               else alloc.allocate_batch(theta, c, far))
        got = res.stiffness if along == 0 else res.torque
        val = res.torque if along == 0 else res.stiffness
        met = np.abs(got - c) <= 1e-7 * (1.0 + np.abs(c))
        ends.append(np.where(met, val, np.nan))
    return ends[0], ends[1]


def extremes(model: Any, theta: np.ndarray, levels: np.ndarray, along: int, p_min: float,
             p_max: float, allocator: Allocator | None = None
             ) -> tuple[np.ndarray, np.ndarray]:
    """Attainable (min, max) of torque (``along=0``, at stiffness ``levels``) or of
    stiffness (``along=1``, at torque ``levels``) at each angle, shape (n_levels, n_theta);
    NaN where the level is not attainable. The prioritised nonlinear allocator, pushed to
    ±1e6 in the free quantity, gives them (as :meth:`NonlinearRegion.torque_range`), all
    in one batch.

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
    lo, hi = _extremes_at(alloc, th, c, along)
    return lo.reshape(levels.size, theta.size), hi.reshape(levels.size, theta.size)


def margins(model: Any, theta: np.ndarray, torque: np.ndarray, stiffness: np.ndarray,
            p_min: float, p_max: float,
            weights: tuple[float, float] = DEFAULT_WEIGHTS) -> np.ndarray:
    """Signed weighted distance of each demand (θᵢ, τᵢ, Kᵢ) from its angle's attainable
    set (> 0 inside), N·m-equivalent: exact outside (the nonlinear allocator's optimum),
    inside the distance to the sampled boundary of its angle's region. One allocator batch
    for all demands; the boundaries of all distinct angles of the demands inside sampled
    at once.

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
    _check_box(p_min, p_max)
    th, tq, kk = (np.ravel(a).astype(float) for a in np.broadcast_arrays(
        np.asarray(theta, float), np.asarray(torque, float), np.asarray(stiffness, float)))
    w = (float(weights[0]), float(weights[1]))
    alloc = Allocator(model, p_min=p_min, p_max=p_max, weights=w)
    res = alloc.allocate_batch(th, tq, kk)
    inside = _met(res, alloc.settings.weights)
    angles, idx = np.unique(th[inside], return_inverse=True)
    samples = boundary_samples(model, angles, p_min, p_max)
    full_idx = np.zeros(th.size, int)
    full_idx[inside] = idx
    return _signed(res, alloc.settings.weights, full_idx, tq, kk, w, samples)


def _met(res: Any, weights: tuple[float, float]) -> np.ndarray:
    wt, wk = weights
    dist = np.sqrt(wt * res.torque_error ** 2 + wk * res.stiffness_error ** 2)
    return np.asarray((res.status == Status.FEASIBLE) | (dist <= MET_TOL))


def _signed(res: Any, alloc_weights: tuple[float, float], idx: np.ndarray, torque: np.ndarray,
            stiffness: np.ndarray, weights: tuple[float, float],
            samples: BoundarySamples) -> np.ndarray:
    """Signed distances from one allocator batch: −(its optimum's distance) outside, the
    distance to the sampled boundary of region ``idx[i]`` inside."""
    wt, wk = alloc_weights
    out = -np.sqrt(wt * res.torque_error ** 2 + wk * res.stiffness_error ** 2)
    inside = _met(res, alloc_weights)
    if np.any(inside):
        s = np.sqrt(np.asarray(weights, float))
        pt_idx, pts = samples.points()
        q = np.stack([torque[inside], stiffness[inside]], -1) * s
        out[inside] = _nearest_distance(pt_idx, pts * s, idx[inside], q)
    return out


def _shaped(x: np.ndarray, shape: tuple[int, ...]) -> Any:
    a = np.asarray(x).reshape(shape)
    return a.item() if a.ndim == 0 else a
