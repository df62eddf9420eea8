"""The attainable torque–stiffness set at an angle: a parallelogram in the (τ, K) plane."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..allocation import DEFAULT_WEIGHTS, family_of
from ..errors import ConfigurationError
from ..model import ModelLike
from ._curved_region import NonlinearRegion

#: A result that is an array for array input and a Python scalar for scalar input.
Out = np.ndarray | float | bool

__all__ = ["CORNERS", "FeasibleRegion", "feasible_region", "feasible_regions", "linear_region"]

#: The box corners in p-space order (counter-clockwise in (p₁, p₂)): as (lower?, lower?).
CORNERS: tuple[str, ...] = ("p_min,p_min", "p_max,p_min", "p_max,p_max", "p_min,p_max")


@dataclass(frozen=True)
class FeasibleRegion:
    """Attainable set {E(θ)·p + r(θ) : p_min ≤ p₁, p₂ ≤ p_max} at one or many angles.

    The image of the pressure box under the affine model is a parallelogram in the
    (τ, K) plane — control allocation's "attainable moment set". All arrays have the
    leading shape of ``theta`` (``()`` for one angle).

    Distances use the allocator's weighted norm ``sqrt(w_τ Δτ² + w_K ΔK²)`` (N·m, with
    the default weights: N·m of torque, or the torque a stiffness error causes at 5°),
    since torque and stiffness have different units.

    Attributes
    ----------
    theta : ndarray
        Angles in rad.
    p_min, p_max : float
        Pressure box in bar.
    vertices : ndarray, shape (..., 4, 2)
        (τ [N·m], K [N·m/rad]) of the four corners, counter-clockwise.
    corners : ndarray, shape (..., 4, 2)
        The pressures (p₁, p₂) in bar of each vertex.
    E, r : ndarray
        The model's matrices at ``theta``.
    """

    theta: np.ndarray
    p_min: float
    p_max: float
    vertices: np.ndarray
    corners: np.ndarray
    E: np.ndarray
    r: np.ndarray

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of the angle array the regions were computed for."""
        return self.theta.shape

    @property
    def area(self) -> np.ndarray | float:
        """Area of the region in N·m · N·m/rad (``|det E| · (p_max − p_min)²``)."""
        det = self.E[..., 0, 0] * self.E[..., 1, 1] - self.E[..., 0, 1] * self.E[..., 1, 0]
        return _out(np.abs(det) * (self.p_max - self.p_min) ** 2)

    # -- membership, distance, projection (weighted metric) ---------------------------------
    def _scaled(self, weights: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
        s = np.sqrt(np.asarray(weights, float))
        return self.vertices * s, s

    def distance(self, torque: ArrayLike, stiffness: ArrayLike,
                 weights: tuple[float, float] = DEFAULT_WEIGHTS) -> np.ndarray | float:
        """Signed weighted distance of demands from the region's boundary (> 0 inside).

        Parameters
        ----------
        torque : array_like
            Demanded torque in N·m.
        stiffness : array_like
            Demanded stiffness in N·m/rad.
        weights : (float, float)
            ``(w_τ, w_K)`` in 1/(N·m)² and 1/(N·m/rad)²: the metric, as the allocator's.

        Returns
        -------
        ndarray or float
            Distance in N·m-equivalent (√(w_τ Δτ² + w_K ΔK²)); negative outside.
        """
        v, s = self._scaled(weights)
        y = self._points(torque, stiffness) * s
        d = _dist_to_polygon(v, y)
        inside = _inside(v, y)
        return _out(np.where(inside, d, -d))

    def contains(self, torque: ArrayLike, stiffness: ArrayLike,
                 tol: float = 1e-9) -> Out:
        """Whether demands are attainable.

        Parameters
        ----------
        torque : array_like
            Demanded torque in N·m.
        stiffness : array_like
            Demanded stiffness in N·m/rad.
        tol : float
            Slack in the default weighted metric, N·m-equivalent.

        Returns
        -------
        ndarray or bool
        """
        d = np.asarray(self.distance(torque, stiffness))
        return _out(d >= -tol)

    def project(self, torque: ArrayLike, stiffness: ArrayLike,
                weights: tuple[float, float] = DEFAULT_WEIGHTS
                ) -> tuple[Out, Out]:
        """The nearest attainable demand in the weighted norm: what the weighted exact
        allocator achieves for that demand.

        Parameters
        ----------
        torque : array_like
            Demanded torque in N·m.
        stiffness : array_like
            Demanded stiffness in N·m/rad.
        weights : (float, float)
            ``(w_τ, w_K)`` in 1/(N·m)² and 1/(N·m/rad)².

        Returns
        -------
        (τ, K)
            The projected torque (N·m) and stiffness (N·m/rad).
        """
        v, s = self._scaled(weights)
        y = self._points(torque, stiffness) * s
        inside = _inside(v, y)
        q = _nearest_on_polygon(v, y)
        q = np.where(inside[..., None], y, q) / s
        return _out(q[..., 0]), _out(q[..., 1])

    def _points(self, torque: ArrayLike, stiffness: ArrayLike) -> np.ndarray:
        t, k = np.broadcast_arrays(np.asarray(torque, float), np.asarray(stiffness, float))
        y = np.stack([t, k], -1)
        # broadcast demands against the angles: (..., 2) with the region's leading shape
        target = np.broadcast_shapes(y.shape[:-1], self.shape)
        return np.broadcast_to(y, (*target, 2))

    # -- ranges -----------------------------------------------------------------------------
    def torque_range(self, stiffness: ArrayLike) -> tuple[Out, Out]:
        """(min, max) attainable torque in N·m at stiffness K (N·m/rad); NaN where none."""
        return self._range(stiffness, along=0)

    def stiffness_range(self, torque: ArrayLike) -> tuple[Out, Out]:
        """(min, max) attainable stiffness in N·m/rad at torque τ (N·m); NaN where none."""
        return self._range(torque, along=1)

    def _range(self, value: ArrayLike, along: int) -> tuple[Out, Out]:
        fixed = 1 - along
        c = np.asarray(value, float)
        shape = np.broadcast_shapes(c.shape, self.shape)
        v = np.broadcast_to(self.vertices, (*shape, 4, 2))
        c = np.broadcast_to(c, shape)[..., None]
        a, b = v, np.roll(v, -1, axis=-2)
        fa, fb = a[..., fixed], b[..., fixed]
        lo_f, hi_f = np.minimum(fa, fb), np.maximum(fa, fb)
        hit = (c >= lo_f - 1e-12 * (1 + np.abs(c))) & (c <= hi_f + 1e-12 * (1 + np.abs(c)))
        span = fb - fa
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(np.abs(span) > 0, (c - fa) / span, 0.0)
        t = np.clip(t, 0.0, 1.0)
        val = a[..., along] + t * (b[..., along] - a[..., along])
        # an edge lying on the line contributes both ends
        flat = hit & (np.abs(span) <= 0)
        lo = np.where(hit, np.where(flat, np.minimum(a[..., along], b[..., along]), val), np.inf)
        hi = np.where(hit, np.where(flat, np.maximum(a[..., along], b[..., along]), val), -np.inf)
        lo, hi = lo.min(axis=-1), hi.max(axis=-1)
        empty = ~np.isfinite(lo)
        return _out(np.where(empty, np.nan, lo)), _out(np.where(empty, np.nan, hi))


def feasible_region(model: ModelLike, theta: ArrayLike, p_min: float = 0.4,
                    p_max: float = 6.0) -> FeasibleRegion | NonlinearRegion:
    """The attainable (τ, K) set at angle(s) ``theta`` (rad) for pressures in [p_min, p_max].

    Parameters
    ----------
    model : ModelLike
        The model (an RECModel, a SplineModel, or any ``recopt.model.ModelLike``).
    theta : float or array_like
        Angle(s) in rad; an array gives all regions at once (vectorised, for either
        family).
    p_min, p_max : float
        Pressure box in bar (0.4 bar floor, supply pressure).

    Returns
    -------
    FeasibleRegion or NonlinearRegion
        The parallelogram of a linear model; for a nonlinear one its sampled boundary
        (images of the box edges and of the critical set) with the same ``contains``,
        ``distance``, ``project``, ``torque_range``, ``stiffness_range`` and ``area``,
        batched over the angles.
    """
    return family_of(model).load("feasible_region")(model, theta, p_min, p_max)


def linear_region(model: ModelLike, theta: ArrayLike, p_min: float = 0.4,
                  p_max: float = 6.0) -> FeasibleRegion:
    """:func:`feasible_region` of a model linear in pressure: the parallelogram.

    Parameters
    ----------
    model : ModelLike
        A model linear in pressure (its family's ``linear_in_pressure``).
    theta : float or array_like
        Angle(s) in rad.
    p_min, p_max : float
        Pressure box in bar.
    """
    family = family_of(model)
    if not family.linear_in_pressure:
        raise ConfigurationError(
            f"this study needs a model linear in pressure (its region is a parallelogram); "
            f"this model is {family.name!r}: use feasible_region, which takes either family")
    if not (math.isfinite(p_min) and math.isfinite(p_max) and 0 <= p_min < p_max):
        raise ConfigurationError(f"need 0 <= p_min < p_max (bar), got {p_min!r}, {p_max!r}")
    th = np.asarray(theta, dtype=float)
    E, r = model.matrices(th)
    corners = np.array([[p_min, p_min], [p_max, p_min], [p_max, p_max], [p_min, p_max]])
    verts = np.einsum("...ij,cj->...ci", E, corners) + r[..., None, :]
    det = E[..., 0, 0] * E[..., 1, 1] - E[..., 0, 1] * E[..., 1, 0]
    # the affine map keeps the box's counter-clockwise order iff det E > 0
    flip = det < 0
    order = np.array([0, 3, 2, 1])
    verts = np.where(flip[..., None, None], verts[..., order, :], verts)
    corner_arr = np.where(flip[..., None, None], corners[order], corners)
    return FeasibleRegion(th, float(p_min), float(p_max), verts, corner_arr, E, r)


def feasible_regions(model: ModelLike, thetas: ArrayLike, p_min: float = 0.4,
                     p_max: float = 6.0) -> FeasibleRegion | NonlinearRegion:
    """All regions along an array of angles at once (:func:`feasible_region` of a 1-D
    array of angles), for either family.

    Parameters
    ----------
    model : ModelLike
        The model.
    thetas : array_like
        Angles in rad.
    p_min, p_max : float
        The pressure box in bar.
    """
    return feasible_region(model, np.atleast_1d(np.asarray(thetas, float)), p_min, p_max)


# -- polygon geometry (convex, counter-clockwise) ----------------------------------------------
def _edges(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return v, np.roll(v, -1, axis=-2)


def _inside(v: np.ndarray, y: np.ndarray) -> np.ndarray:
    a, b = _edges(np.broadcast_to(v, (*y.shape[:-1], 4, 2)))
    e = b - a
    w = y[..., None, :] - a
    cross = e[..., 0] * w[..., 1] - e[..., 1] * w[..., 0]
    scale = np.linalg.norm(e, axis=-1) * (1 + np.linalg.norm(w, axis=-1))
    return np.all(cross >= -1e-12 * scale, axis=-1) & (np.abs(_area2(v)) > 0)


def _area2(v: np.ndarray) -> np.ndarray:
    a, b = _edges(v)
    return np.sum(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0], axis=-1)


def _closest_on_edges(v: np.ndarray, y: np.ndarray) -> np.ndarray:
    a, b = _edges(np.broadcast_to(v, (*y.shape[:-1], 4, 2)))
    e = b - a
    ee = np.sum(e * e, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(ee > 0, np.sum((y[..., None, :] - a) * e, axis=-1) / ee, 0.0)
    t = np.clip(t, 0.0, 1.0)
    return a + t[..., None] * e  # (..., 4, 2)


def _dist_to_polygon(v: np.ndarray, y: np.ndarray) -> np.ndarray:
    q = _closest_on_edges(v, y)
    return np.min(np.linalg.norm(q - y[..., None, :], axis=-1), axis=-1)


def _nearest_on_polygon(v: np.ndarray, y: np.ndarray) -> np.ndarray:
    q = _closest_on_edges(v, y)
    k = np.argmin(np.linalg.norm(q - y[..., None, :], axis=-1), axis=-1)
    return np.take_along_axis(q, k[..., None, None], axis=-2)[..., 0, :]


def _out(x: np.ndarray) -> Out:
    x = np.asarray(x)
    if x.ndim == 0:
        return x.item()
    return x
