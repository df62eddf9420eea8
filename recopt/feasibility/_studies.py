"""Studies on the attainable sets: envelopes over angle, trajectory checks, sensitivity,
fit uncertainty, and large sweeps (chunked, optionally on dask)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..allocation import DEFAULT_WEIGHTS, family_of
from ..errors import ConfigurationError
from ..model import ModelLike, RECModel
from ._region import linear_region as feasible_region

__all__ = ["Envelopes", "TrajectoryCheck", "check_trajectory", "envelope_levels", "envelopes",
           "floor_sensitivity", "supply_sensitivity", "sweep", "vertex_covariance"]


@dataclass(frozen=True)
class Envelopes:
    """What the actuator can do over its working range.

    Attributes
    ----------
    theta : ndarray
        Angles in rad.
    stiffness_levels : ndarray
        The stiffnesses (N·m/rad) at which torque limits are given.
    torque_min, torque_max : ndarray, shape (n_levels, n_theta)
        Attainable torque range (N·m) at each stiffness level; NaN where it is empty.
    torque_levels : ndarray
        The torques (N·m) at which stiffness limits are given.
    stiffness_min, stiffness_max : ndarray, shape (n_levels, n_theta)
        Attainable stiffness range (N·m/rad) at each torque level; NaN where empty.
    floor_stiffness : ndarray
        Stiffness with both chambers at p_min (the passive floor's own), N·m/rad.
    floor_torque : ndarray
        Torque with both chambers at p_min, N·m.
    """

    theta: np.ndarray
    stiffness_levels: np.ndarray
    torque_min: np.ndarray
    torque_max: np.ndarray
    torque_levels: np.ndarray
    stiffness_min: np.ndarray
    stiffness_max: np.ndarray
    floor_stiffness: np.ndarray
    floor_torque: np.ndarray


def envelopes(model: ModelLike, theta: ArrayLike | None = None,
              stiffness_levels: ArrayLike = (5.73, 11.46, 22.92, 34.38),
              torque_levels: ArrayLike = (-15.0, 0.0, 15.0), p_min: float = 0.4,
              p_max: float = 6.0) -> Envelopes:
    """Torque limits at fixed stiffness and stiffness limits at fixed torque over angle.

    Defaults: 181 angles over the model's range; stiffness levels 0.1, 0.2, 0.4 and
    0.6 N·m/deg (in N·m/rad); torque levels −15, 0, 15 N·m.

    Parameters
    ----------
    model : ModelLike
        The model.
    theta : array_like, optional
        Angles in rad (default: 181 over the model's range).
    stiffness_levels : array_like
        Stiffnesses in N·m/rad at which the torque limits are taken.
    torque_levels : array_like
        Torques in N·m at which the stiffness limits are taken.
    p_min, p_max : float
        The pressure box in bar.
    """
    th = (np.linspace(*model.theta_range, 181) if theta is None
          else np.asarray(theta, float).ravel())
    ks = np.asarray(stiffness_levels, float).ravel()
    ts = np.asarray(torque_levels, float).ravel()
    if not family_of(model).linear_in_pressure:  # the prioritised allocator's extremes
        from ._curved_region import extremes

        tmin, tmax = extremes(model, th, ks, 0, p_min, p_max)
        kmin, kmax = extremes(model, th, ts, 1, p_min, p_max)
        floor_t = np.asarray(model.torque(th, p_min, p_min), float)
        floor_k = np.asarray(model.stiffness(th, p_min, p_min), float)
        return Envelopes(th, ks, tmin, tmax, ts, kmin, kmax, floor_k, floor_t)
    reg = feasible_region(model, th, p_min, p_max)
    t_lo, t_hi = reg.torque_range(ks[:, None])
    k_lo, k_hi = reg.stiffness_range(ts[:, None])
    floor_t = reg.E[:, 0, 0] * p_min + reg.E[:, 0, 1] * p_min + reg.r[:, 0]
    floor_k = reg.E[:, 1, 0] * p_min + reg.E[:, 1, 1] * p_min + reg.r[:, 1]
    return Envelopes(th, ks, np.asarray(t_lo), np.asarray(t_hi), ts, np.asarray(k_lo),
                     np.asarray(k_hi), floor_k, floor_t)


def envelope_levels(model: ModelLike, theta: ArrayLike | None = None, p_min: float = 0.4,
                    p_max: float = 6.0, n_stiffness: int = 4,
                    n_torque: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and torque levels for :func:`envelopes` that suit this model and box.

    :func:`envelopes`' defaults are the seed actuator's; on another actuator most of them
    may lie outside what it can do, leaving empty envelopes. Here the levels come from the
    model's own attainable stiffness (and torque) interval at each angle: they are spread
    over the values attainable at at least half as many angles as the best value is, so
    every level has an envelope over a good part of the range. Each is rounded to a 1, 2 or
    5 step of at most 1/20 of the attainable span where the rounded value is attainable at
    that many angles too.

    Parameters
    ----------
    model : ModelLike
        The model (either family).
    theta : array_like, optional
        Angles in rad (default: 61 over the model's range).
    p_min, p_max : float
        The pressure box in bar.
    n_stiffness, n_torque : int
        How many levels of each (>= 1).

    Returns
    -------
    stiffness_levels : ndarray
        Stiffnesses in N·m/rad, increasing.
    torque_levels : ndarray
        Torques in N·m, increasing.
    """
    if not (np.isfinite(p_min) and np.isfinite(p_max) and 0 <= p_min < p_max):
        raise ConfigurationError(f"need 0 <= p_min < p_max (bar), got {p_min!r}, {p_max!r}")
    if min(n_stiffness, n_torque) < 1:
        raise ConfigurationError(f"need at least one level of each, got {n_stiffness}, "
                                 f"{n_torque}")
    th = (np.linspace(*model.theta_range, 61) if theta is None
          else np.asarray(theta, float).ravel())
    # a pressure grid with the box's corners: exact extremes for a model linear in
    # pressure, close ones for a spline model
    p = np.linspace(p_min, p_max, 9)
    t3, p1, p2 = th[:, None, None], p[None, :, None], p[None, None, :]
    tau = np.asarray(model.torque(t3, p1, p2), float).reshape(th.size, -1)
    k = np.asarray(model.stiffness(t3, p1, p2), float).reshape(th.size, -1)
    return (_spread_levels(k.min(axis=1), k.max(axis=1), n_stiffness),
            _spread_levels(tau.min(axis=1), tau.max(axis=1), n_torque))


def _spread_levels(lo: np.ndarray, hi: np.ndarray, n: int) -> np.ndarray:
    """``n`` values spread over those inside [lo(θ), hi(θ)] at the most angles."""
    grid = np.linspace(float(np.min(lo)), float(np.max(hi)), 1001)
    span = float(grid[-1] - grid[0])
    if not span > 0:
        return np.full(1, grid[0])

    def coverage(v: np.ndarray) -> np.ndarray:
        return np.mean((lo[:, None] <= v) & (v <= hi[:, None]), axis=0)

    cover = coverage(grid)
    if cover.max() == 0:  # every interval a point between grid nodes
        return np.full(1, float(np.median(0.5 * (lo + hi))))
    floor = 0.5 * cover.max()
    weight = np.where(cover >= floor, cover, 0.0)
    cdf = np.cumsum(weight) / np.sum(weight)
    levels = grid[np.searchsorted(cdf, (np.arange(n) + 0.5) / n)]
    # the largest 1-2-5 step within 1/20 of the span: round numbers, levels still distinct
    exp = np.floor(np.log10(span / 20))
    mantissa = span / 20 / 10.0**exp
    step = (5.0 if mantissa >= 5 else 2.0 if mantissa >= 2 else 1.0) * 10.0**exp
    rounded = np.round(levels / step) * step
    keep = coverage(rounded) >= floor
    return np.unique(np.where(keep, rounded, levels))


@dataclass(frozen=True)
class TrajectoryCheck:
    """Reachability of a demand trajectory, sample by sample.

    Attributes
    ----------
    time : ndarray
        Sample times in s.
    reachable : ndarray of bool
        Whether each demand lies in the attainable set at its angle.
    margin : ndarray
        Signed weighted distance to the boundary (> 0 inside), N·m-equivalent.
    first_violation : int or None
        Index of the first unreachable sample.
    first_violation_time : float or None
        Its time in s.
    first_violation_size : float
        How far out it is (≥ 0), N·m-equivalent (0 if none).
    worst_violation : float
        The largest distance outside over the trajectory (≥ 0).
    """

    time: np.ndarray
    reachable: np.ndarray
    margin: np.ndarray
    first_violation: int | None
    first_violation_time: float | None
    first_violation_size: float
    worst_violation: float

    @property
    def reachable_fraction(self) -> float:
        """Fraction of the trajectory's points whose demand is attainable."""
        return float(np.mean(self.reachable))


def check_trajectory(model: ModelLike, time: ArrayLike, theta: ArrayLike, torque: ArrayLike,
                     stiffness: ArrayLike, p_min: float = 0.4, p_max: float = 6.0,
                     weights: tuple[float, float] = DEFAULT_WEIGHTS,
                     tol: float = 1e-9) -> TrajectoryCheck:
    """Check a demand trajectory θ(t), τ_d(t), K_d(t) against the attainable sets.

    Tells what will saturate before it does: per-sample reachability and margin, the first
    violation and its size. Angles outside the model's range are clamped, as the allocator
    does. For a model nonlinear in pressure reachability and the distance outside are the
    nonlinear allocator's (exact); the margin inside is the distance to the boundary
    curves of :func:`~recopt.feasibility.nonlinear_region` at each distinct angle.

    Parameters
    ----------
    model : RECModel
    time : array_like
        Sample times in s.
    theta, torque, stiffness : array_like
        Angle (rad), desired torque (N·m) and stiffness (N·m/rad) per sample.
    p_min, p_max : float
        Pressure box in bar.
    weights : (float, float)
        Metric of the margin (as the allocator's weights).
    tol : float
        Margin below which a sample counts as unreachable.
    """
    t, th, tq, kk = (np.asarray(a, float).ravel() for a in np.broadcast_arrays(
        np.asarray(time, float), np.asarray(theta, float), np.asarray(torque, float),
        np.asarray(stiffness, float)))
    lo, hi = model.theta_range
    if not family_of(model).linear_in_pressure:
        from ._curved_region import margins

        margin = margins(model, np.clip(th, lo, hi), tq, kk, p_min, p_max, weights)
    else:
        reg = feasible_region(model, np.clip(th, lo, hi), p_min, p_max)
        margin = np.asarray(reg.distance(tq, kk, weights))
    ok = margin >= -tol
    bad = np.flatnonzero(~ok)
    first = int(bad[0]) if bad.size else None
    return TrajectoryCheck(
        time=t, reachable=ok, margin=margin, first_violation=first,
        first_violation_time=None if first is None else float(t[first]),
        first_violation_size=0.0 if first is None else float(-margin[first]),
        worst_violation=float(max(0.0, -margin.min())) if margin.size else 0.0)


def vertex_covariance(model: RECModel, theta: ArrayLike, p_min: float = 0.4,
                      p_max: float = 6.0) -> np.ndarray:
    """Covariance (N·m, N·m/rad)² of each region vertex from the fit's coefficient covariance.

    The model is linear in its coefficients, so the propagation is exact: each vertex is
    J·c for the stacked coefficients c of both chambers, with J obtained by evaluating the
    same model structure at unit coefficient vectors, and Cov = J Σ Jᵀ with Σ the
    block-diagonal covariance of the two independent chamber fits.

    Parameters
    ----------
    model : RECModel
        A fitted model (it needs its ``fit_report``).
    theta : array_like
        Angles in rad.
    p_min, p_max : float
        The pressure box in bar.

    Returns
    -------
    ndarray, shape (n_theta, 4, 2, 2)
    """
    from ..model import RECModel

    report = getattr(model, "fit_report", None)
    if report is None:
        raise ConfigurationError("vertex_covariance needs a model fitted by recopt.fit "
                                 "(it carries the coefficient covariance)")
    th = np.atleast_1d(np.asarray(theta, float))
    na = [a.size for a in model.alpha]
    nb = [b.size for b in model.beta]
    sizes = [na[0] + nb[0], na[1] + nb[1]]
    ncoef = sum(sizes)
    corners = np.array([[p_min, p_min], [p_max, p_min], [p_max, p_max], [p_min, p_max]])
    cols = []
    for k in range(ncoef):
        unit = np.zeros(ncoef)
        unit[k] = 1.0
        c1, c2 = unit[: sizes[0]], unit[sizes[0]:]
        m = RECModel(c1[: na[0]], c2[: na[1]], c1[na[0]:], c2[na[1]:], model.theta_range,
                     center=model.center, scale=model.scale, passive=model.passive,
                     extrapolation="clamp")
        E, r = m.matrices(th)
        cols.append(np.einsum("nij,cj->nci", E, corners) + r[:, None, :])
    J = np.stack(cols, -1)  # (n, 4, 2, ncoef), box-corner order
    # the region lists vertices counter-clockwise: box order, reversed when det E < 0
    E, _ = model.matrices(th)
    flip = (E[:, 0, 0] * E[:, 1, 1] - E[:, 0, 1] * E[:, 1, 0]) < 0
    J = np.where(flip[:, None, None, None], J[:, [0, 3, 2, 1]], J)
    cov = np.zeros((ncoef, ncoef))
    cov[: sizes[0], : sizes[0]] = report.chambers[0].covariance
    cov[sizes[0]:, sizes[0]:] = report.chambers[1].covariance
    return np.einsum("nvik,kl,nvjl->nvij", J, cov, J)


def sweep(model: ModelLike | Sequence[ModelLike], theta: ArrayLike, torque: ArrayLike,
          stiffness: ArrayLike, supply: ArrayLike = (6.0,), p_min: float = 0.4,
          weights: tuple[float, float] = DEFAULT_WEIGHTS, chunk_size: int = 200_000,
          progress: bool | None = None, client: Any = None) -> np.ndarray:
    """Margins over a grid of models × supply pressures × angles × demands.

    The demands (``torque`` and ``stiffness``, broadcast to one shape) are checked at every
    angle. The work is split into chunks of about ``chunk_size`` margins, evaluated
    vectorised, with a tqdm progress bar when there are many chunks (``progress=None``:
    when more than 20); with a dask ``client`` the chunks run on its cluster, with the same
    results.

    Parameters
    ----------
    model : ModelLike or sequence of ModelLike
        One or several models.
    theta : array_like
        Angles in rad.
    torque : array_like
        Demanded torques in N·m (broadcast with ``stiffness``).
    stiffness : array_like
        Demanded stiffnesses in N·m/rad.
    supply : array_like
        Supply pressures in bar.
    p_min : float
        The floor in bar.
    weights : (float, float)
        ``(w_τ, w_K)`` in 1/(N·m)² and 1/(N·m/rad)², the metric of the margins.
    chunk_size : int
        About this many margins per chunk.
    progress : bool, optional
        A tqdm progress bar (None: when there are more than 20 chunks).
    client : dask.distributed.Client, optional
        Run the chunks on its cluster.

    Returns
    -------
    ndarray, shape (n_models, n_supply, n_theta, n_demands)
        Signed weighted margins (> 0: reachable), N·m-equivalent.
    """
    models: list[ModelLike] = list(model) if isinstance(model, (list, tuple)) else [model]  # type: ignore[list-item]
    th = np.asarray(theta, float).ravel()
    tq, kk = (a.ravel() for a in np.broadcast_arrays(np.asarray(torque, float),
                                                     np.asarray(stiffness, float)))
    supplies = np.asarray(supply, float).ravel()
    per_theta = tq.size
    step = max(1, chunk_size // max(per_theta, 1))
    tasks = [(mi, si, slice(a, min(a + step, th.size)))
             for mi in range(len(models)) for si in range(supplies.size)
             for a in range(0, th.size, step)]
    out = np.empty((len(models), supplies.size, th.size, per_theta))

    def run(mi: int, si: int, sl: slice) -> np.ndarray:
        return _margins(models[mi], th[sl], tq, kk, p_min, float(supplies[si]), weights)

    if client is not None:
        futures = [client.submit(_margins, models[mi], th[sl], tq, kk, p_min,
                                 float(supplies[si]), weights, pure=False)
                   for mi, si, sl in tasks]
        results = client.gather(futures)
    else:
        from tqdm import tqdm

        show = len(tasks) > 20 if progress is None else progress
        results = [run(mi, si, sl) for mi, si, sl in tqdm(tasks, disable=not show,
                                                           desc="feasibility sweep")]
    for (mi, si, sl), res in zip(tasks, results):
        out[mi, si, sl] = res
    return out


def _margins(model: ModelLike, th: np.ndarray, tq: np.ndarray, kk: np.ndarray, p_min: float,
             p_max: float, weights: tuple[float, float]) -> np.ndarray:
    reg = feasible_region(model, th[:, None] * np.ones((1, tq.size)), p_min, p_max)
    return np.asarray(reg.distance(tq[None, :], kk[None, :], weights))


def supply_sensitivity(model: ModelLike, theta: float, supplies: ArrayLike,
                       p_min: float = 0.4) -> dict[str, np.ndarray]:
    """Area and torque/stiffness extents of the region at ``theta`` for several supplies

    (bar), with the floor at ``p_min``.

    Parameters
    ----------
    model : ModelLike
        The model.
    theta : float
        Joint angle in rad.
    supplies : array_like
        Supply pressures in bar, each above ``p_min``.
    p_min : float
        The floor in bar.
    """
    s = np.asarray(supplies, float).ravel()
    if np.any(s <= p_min):
        raise ConfigurationError(f"every supply pressure must exceed p_min = {p_min} bar")
    return {"supply": s, **_extents([feasible_region(model, theta, p_min, float(v))
                                     for v in s])}


def floor_sensitivity(model: ModelLike, theta: float, floors: ArrayLike,
                      p_max: float = 6.0) -> dict[str, np.ndarray]:
    """The same for several pressure floors (bar) at supply ``p_max``: a higher floor

    (to overcome the passive stiffness, seed §3.5) costs compliance and torque range.

    Parameters
    ----------
    model : ModelLike
        The model.
    theta : float
        Joint angle in rad.
    floors : array_like
        Pressure floors in bar, in [0, p_max).
    p_max : float
        The supply in bar.
    """
    f = np.asarray(floors, float).ravel()
    if np.any((f < 0) | (f >= p_max)):
        raise ConfigurationError(f"every floor must lie in [0, p_max = {p_max}) bar")
    return {"floor": f, **_extents([feasible_region(model, theta, float(v), p_max)
                                    for v in f])}


def _extents(regs: list) -> dict[str, np.ndarray]:
    return {
        "area": np.array([r.area for r in regs]),
        "torque_min": np.array([r.vertices[:, 0].min() for r in regs]),
        "torque_max": np.array([r.vertices[:, 0].max() for r in regs]),
        "stiffness_min": np.array([r.vertices[:, 1].min() for r in regs]),
        "stiffness_max": np.array([r.vertices[:, 1].max() for r in regs]),
    }
