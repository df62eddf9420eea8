"""Studies on the attainable sets: envelopes over angle, trajectory checks, sensitivity,
fit uncertainty, and large sweeps (chunked, optionally on dask)."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..allocation import DEFAULT_WEIGHTS, family_of
from ..errors import ConfigurationError
from ..model import ModelLike
from ._curved_region import boundary_samples, margins, region_areas
from ._region import linear_region as feasible_region

__all__ = ["Envelopes", "SweepSummary", "TrajectoryCheck", "check_trajectory",
           "envelope_levels", "envelopes", "floor_sensitivity", "supply_sensitivity", "sweep",
           "sweep_summary", "vertex_covariance"]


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
    nonlinear allocator's (exact, one batch for all samples); the margin inside is the
    distance to the sampled boundary of :func:`~recopt.feasibility.nonlinear_region` at
    each distinct angle (all sampled at once).

    Parameters
    ----------
    model : ModelLike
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


def vertex_covariance(model: ModelLike, theta: ArrayLike, p_min: float = 0.4,
                      p_max: float = 6.0) -> np.ndarray:
    """Covariance (N·m, N·m/rad)² of each region vertex from the fit's coefficient covariance.

    The vertices are the images of the box's four corners, counter-clockwise (box order,
    reversed where the corners' images turn clockwise: det E < 0 for a linear model). Both
    families are linear in their coefficients, so the propagation is exact: each vertex is
    J·c for the stacked coefficients c of both chambers and Cov = J Σ Jᵀ with Σ the
    block-diagonal covariance of the two independent chamber fits. A linear model's Σ is
    its fit report's; a spline model's is its penalised monotone fit's, linearised about
    the fit's active set (see :mod:`recopt.feasibility._fit_uncertainty` for why, and for
    the formula). All angles at once.

    Parameters
    ----------
    model : ModelLike
        A model fitted by recopt.fit (it needs its ``fit_report``), of either family.
    theta : array_like
        Angles in rad.
    p_min, p_max : float
        The pressure box in bar.

    Returns
    -------
    ndarray, shape (n_theta, 4, 2, 2)
    """
    if getattr(model, "fit_report", None) is None:
        raise ConfigurationError("vertex_covariance needs a model fitted by recopt.fit "
                                 "(it carries the coefficient covariance)")
    if not (np.isfinite(p_min) and np.isfinite(p_max) and 0 <= p_min < p_max):
        raise ConfigurationError(f"need 0 <= p_min < p_max (bar), got {p_min!r}, {p_max!r}")
    th = np.atleast_1d(np.asarray(theta, float)).ravel()
    corners = np.array([[p_min, p_min], [p_max, p_min], [p_max, p_max], [p_min, p_max]])
    if family_of(model).linear_in_pressure:
        J, cov = _linear_vertex_jacobian(model, th, corners)
    else:
        from ._fit_uncertainty import chamber_fit_covariance, spline_value_jacobian

        n = th.size
        jac = spline_value_jacobian(model, np.repeat(th, 4), np.tile(corners[:, 0], n),
                                    np.tile(corners[:, 1], n))
        J = jac.reshape(n, 4, 2, -1)
        blocks = [chamber_fit_covariance(model, c)[0] for c in (1, 2)]
        k = blocks[0].shape[0]
        cov = np.zeros((2 * k, 2 * k))
        cov[:k, :k], cov[k:, k:] = blocks
    # the region lists vertices counter-clockwise: box order, reversed where the corners'
    # images turn clockwise
    v = np.stack([np.asarray(model.torque(th[:, None], corners[:, 0], corners[:, 1])),
                  np.asarray(model.stiffness(th[:, None], corners[:, 0], corners[:, 1]))], -1)
    area2 = np.sum(v[..., 0] * np.roll(v[..., 1], -1, axis=1)
                   - np.roll(v[..., 0], -1, axis=1) * v[..., 1], axis=1)
    J = np.where((area2 < 0)[:, None, None, None], J[:, [0, 3, 2, 1]], J)
    return np.einsum("nvik,kl,nvjl->nvij", J, cov, J)


def _linear_vertex_jacobian(model: Any, th: np.ndarray, corners: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray]:
    """∂vertex/∂coefficients (n, 4, 2, n_coef) of a linear model, in box-corner order, by
    the same model structure at unit coefficient vectors; and the coefficient covariance."""
    from ..model import RECModel

    report = model.fit_report
    na = [a.size for a in model.alpha]
    nb = [b.size for b in model.beta]
    sizes = [na[0] + nb[0], na[1] + nb[1]]
    ncoef = sum(sizes)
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
    cov = np.zeros((ncoef, ncoef))
    cov[: sizes[0], : sizes[0]] = report.chambers[0].covariance
    cov[sizes[0]:, sizes[0]:] = report.chambers[1].covariance
    return np.stack(cols, -1), cov


#: Working memory of one margin while a chunk is evaluated, bytes: above the peak that
#: tests/test_studies.py measures (tracemalloc; 20 angles × 500 demands, measured 657 for
#: the sREC's linear model and 1,100 for the muscle pair's spline model).
WORK_BYTES_PER_MARGIN = 4096


def _available_memory() -> int:
    """Memory available to this process now, bytes (psutil's estimate where installed)."""
    try:
        import psutil
    except ImportError:
        import os

        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    return int(psutil.virtual_memory().available)


def _size_text(n: float) -> str:
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.0f} bytes" if unit == "bytes" else f"{n:.3g} {unit}"
        n /= 1024
    raise AssertionError  # unreachable


@dataclass(frozen=True)
class _Grid:
    """A sweep's grid, checked: models, supplies (bar), angles (rad), demands."""

    models: list[Any]
    supplies: np.ndarray
    theta: np.ndarray
    torque: np.ndarray
    stiffness: np.ndarray
    step: int  # angles per chunk

    @property
    def shape(self) -> tuple[int, int, int, int]:
        return (len(self.models), self.supplies.size, self.theta.size, self.torque.size)

    def tasks(self) -> Iterator[tuple[int, int, slice]]:
        for mi, si in itertools.product(range(len(self.models)), range(self.supplies.size)):
            for a in range(0, self.theta.size, self.step):
                yield mi, si, slice(a, min(a + self.step, self.theta.size))

    @property
    def n_tasks(self) -> int:
        return len(self.models) * self.supplies.size * -(-self.theta.size // self.step)


def _grid(model: Any, theta: ArrayLike, torque: ArrayLike, stiffness: ArrayLike,
          supply: ArrayLike, p_min: float, chunk_size: int, what: str, result_bytes: Any,
          memory_limit: int | None) -> _Grid:
    """Check a sweep's request before any work: the boxes, and that its result and one
    chunk fit in ``memory_limit`` bytes (default: the memory available now)."""
    models = list(model) if isinstance(model, (list, tuple)) else [model]
    th = np.asarray(theta, float).ravel()
    tq, kk = (a.ravel() for a in np.broadcast_arrays(np.asarray(torque, float),
                                                     np.asarray(stiffness, float)))
    supplies = np.asarray(supply, float).ravel()
    if not (np.isfinite(p_min) and p_min >= 0 and supplies.size
            and np.all(np.isfinite(supplies)) and np.all(supplies > p_min)):
        raise ConfigurationError(f"{what}: need 0 <= p_min < every supply (bar), got p_min "
                                 f"= {p_min!r}, supply = {supplies.tolist()!r}")
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) \
            or chunk_size < 1:
        raise ConfigurationError(f"{what}: chunk_size must be a positive integer, got "
                                 f"{chunk_size!r}")
    step = max(1, int(chunk_size) // max(tq.size, 1))
    grid = _Grid(models, supplies, th, tq, kk, step)
    limit = _available_memory() if memory_limit is None else int(memory_limit)
    m, s, t, d = grid.shape
    need = result_bytes(m, s, t, d)
    size = f"{m} model(s) × {s} supply pressure(s) × {t:,} angles × {d:,} demands"
    if need > limit:
        hint = ("; sweep_summary gives the reachable fraction and margin quantiles per "
                "model, supply and angle instead, reduced chunk by chunk (on a dask "
                "cluster with client=)" if what == "sweep" else "")
        raise ConfigurationError(f"{what}: the result for {size} needs {_size_text(need)} "
                                 f"({need:,} bytes), more than the {_size_text(limit)} "
                                 f"available{hint}")
    work = min(step, t) * d * WORK_BYTES_PER_MARGIN
    if work > limit:
        raise ConfigurationError(f"{what}: one chunk ({min(step, t):,} angle(s) × {d:,} "
                                 f"demands) needs about {_size_text(work)} of working "
                                 f"memory, more than the {_size_text(limit)} available; "
                                 "split the demands")
    return grid


def _run(grid: _Grid, fn: Callable[..., Any], args: tuple[Any, ...], client: Any,
         progress: bool | None, desc: str) -> Iterable[tuple[tuple[int, int, slice], Any]]:
    """Each task's (mi, si, slice) and ``fn(model, theta[slice], *args, p_min, supply)``
    here or on a dask cluster (at most a few tasks per worker in flight: memory on the
    driver stays that of the result)."""
    from tqdm import tqdm

    show = grid.n_tasks > 20 if progress is None else progress
    bar = tqdm(total=grid.n_tasks, disable=not show, desc=desc)
    try:
        if client is None:
            for mi, si, sl in grid.tasks():
                yield (mi, si, sl), fn(grid.models[mi], grid.theta[sl], *args,
                                       float(grid.supplies[si]))
                bar.update()
            return
        from distributed import as_completed

        models = client.scatter(grid.models, broadcast=True, hash=False)
        shared = client.scatter(list(args), broadcast=True, hash=False)
        tasks = grid.tasks()
        window = max(4, 4 * len(client.nthreads()))
        pending: dict[Any, tuple[int, int, slice]] = {}
        done = as_completed()

        def submit(task: tuple[int, int, slice]) -> None:
            mi, si, sl = task
            fut = client.submit(fn, models[mi], grid.theta[sl], *shared,
                                float(grid.supplies[si]), pure=False)
            pending[fut] = task
            done.add(fut)

        for task in itertools.islice(tasks, window):
            submit(task)
        for fut in done:
            task = pending.pop(fut)
            result = fut.result()
            fut.release()
            yield task, result
            bar.update()
            nxt = next(tasks, None)
            if nxt is not None:
                submit(nxt)
    finally:
        bar.close()


def sweep(model: ModelLike | Sequence[ModelLike], theta: ArrayLike, torque: ArrayLike,
          stiffness: ArrayLike, supply: ArrayLike = (6.0,), p_min: float = 0.4,
          weights: tuple[float, float] = DEFAULT_WEIGHTS, chunk_size: int = 200_000,
          progress: bool | None = None, client: Any = None,
          memory_limit: int | None = None) -> np.ndarray:
    """Margins over a grid of models × supply pressures × angles × demands, either family.

    The demands (``torque`` and ``stiffness``, broadcast to one shape) are checked at every
    angle. The work is split into chunks of about ``chunk_size`` margins (whole angles),
    each evaluated at once — a linear model's parallelograms vectorised, a spline model's
    demands in one batch of the nonlinear allocator with the boundaries of all the chunk's
    angles sampled together (:func:`~recopt.feasibility.nonlinear_region`) — with a tqdm
    progress bar when there are many chunks (``progress=None``: when more than 20); with a
    dask ``client`` the chunks run on its cluster, with the same results.

    The result is one array on this machine. A request whose result does not fit in
    ``memory_limit`` is refused before any work; for grids beyond one machine's memory,
    :func:`sweep_summary` reduces each chunk where it is computed (on the cluster) to the
    reachable fraction and margin quantiles per model, supply and angle.

    Parameters
    ----------
    model : ModelLike or sequence of ModelLike
        One or several models (either family, mixed).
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
    memory_limit : int, optional
        Bytes the result (8 per margin) and one chunk's work may take (default: the memory
        available now).

    Returns
    -------
    ndarray, shape (n_models, n_supply, n_theta, n_demands)
        Signed weighted margins (> 0: reachable), N·m-equivalent.

    Raises
    ------
    ConfigurationError
        Before any work: for a box with p_min ≥ a supply, and for a result or chunk that
        does not fit in ``memory_limit`` (the message gives its size).
    """
    grid = _grid(model, theta, torque, stiffness, supply, p_min, chunk_size, "sweep",
                 lambda m, s, t, d: 8 * m * s * t * d, memory_limit)
    out = np.empty(grid.shape)
    for (mi, si, sl), res in _run(grid, _margins, (grid.torque, grid.stiffness, weights,
                                                   p_min), client, progress,
                                  "feasibility sweep"):
        out[mi, si, sl] = res
    return out


@dataclass(frozen=True)
class SweepSummary:
    """A sweep reduced per model, supply and angle (:func:`sweep_summary`).

    Attributes
    ----------
    theta : ndarray
        Angles in rad.
    supply : ndarray
        Supply pressures in bar.
    quantiles : ndarray
        The probabilities of ``margin_quantiles``, in [0, 1].
    reachable_fraction : ndarray, shape (n_models, n_supply, n_theta)
        Fraction of the demands whose margin is at least −tol.
    margin_quantiles : ndarray, shape (n_models, n_supply, n_theta, n_quantiles)
        Quantiles of the margins over the demands, N·m-equivalent (numpy's linear rule).
    """

    theta: np.ndarray
    supply: np.ndarray
    quantiles: np.ndarray
    reachable_fraction: np.ndarray
    margin_quantiles: np.ndarray


def sweep_summary(model: ModelLike | Sequence[ModelLike], theta: ArrayLike,
                  torque: ArrayLike, stiffness: ArrayLike, supply: ArrayLike = (6.0,),
                  p_min: float = 0.4, weights: tuple[float, float] = DEFAULT_WEIGHTS,
                  quantiles: ArrayLike = (0.05, 0.5, 0.95), tol: float = 1e-9,
                  chunk_size: int = 200_000, progress: bool | None = None,
                  client: Any = None, memory_limit: int | None = None) -> SweepSummary:
    """:func:`sweep`'s grid reduced where it is computed: per model, supply and angle the
    reachable fraction and margin quantiles over the demands.

    For grids beyond one machine's memory (400,000 angles × 400,000 demands are 1.16 TiB
    of margins): each chunk (whole angles, all demands) is reduced by the process that
    computes it — a dask worker with ``client`` — and only n_models × n_supply × n_theta ×
    (1 + n_quantiles) numbers reach this machine; the margins are never gathered. The same
    numbers as reducing :func:`sweep`'s array (tested).

    Parameters
    ----------
    model : ModelLike or sequence of ModelLike
        One or several models (either family, mixed).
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
    quantiles : array_like
        Probabilities in [0, 1] of the margin quantiles.
    tol : float
        A demand counts as reachable when its margin is at least −tol (N·m-equivalent).
    chunk_size : int
        About this many margins per chunk (whole angles).
    progress : bool, optional
        A tqdm progress bar (None: when there are more than 20 chunks).
    client : dask.distributed.Client, optional
        Compute and reduce the chunks on its cluster.
    memory_limit : int, optional
        Bytes the summary and one chunk's work may take (default: the memory available).

    Returns
    -------
    SweepSummary

    Raises
    ------
    ConfigurationError
        Before any work, as :func:`sweep`, and for quantiles outside [0, 1].
    """
    q = np.asarray(quantiles, float).ravel()
    if not (q.size and np.all((q >= 0) & (q <= 1))):
        raise ConfigurationError(f"sweep_summary: quantiles must lie in [0, 1], got "
                                 f"{q.tolist()!r}")
    grid = _grid(model, theta, torque, stiffness, supply, p_min, chunk_size, "sweep_summary",
                 lambda m, s, t, d: 8 * m * s * t * (1 + q.size), memory_limit)
    m, s, t, _ = grid.shape
    frac, quant = np.empty((m, s, t)), np.empty((m, s, t, q.size))
    for (mi, si, sl), (f, qs) in _run(grid, _summary, (grid.torque, grid.stiffness, weights,
                                                       q, float(tol), p_min),
                                      client, progress, "feasibility sweep"):
        frac[mi, si, sl], quant[mi, si, sl] = f, qs
    return SweepSummary(grid.theta, grid.supplies, q, frac, quant)


def _margins(model: ModelLike, th: np.ndarray, tq: np.ndarray, kk: np.ndarray,
             weights: tuple[float, float], p_min: float, p_max: float) -> np.ndarray:
    """Margins (len(th), len(tq)) of every demand at every angle of a chunk."""
    if not family_of(model).linear_in_pressure:
        n, d = th.size, tq.size
        return margins(model, np.repeat(th, d), np.tile(tq, n), np.tile(kk, n), p_min,
                       p_max, weights).reshape(n, d)
    reg = feasible_region(model, th[:, None] * np.ones((1, tq.size)), p_min, p_max)
    return np.asarray(reg.distance(tq[None, :], kk[None, :], weights))


def _summary(model: ModelLike, th: np.ndarray, tq: np.ndarray, kk: np.ndarray,
             weights: tuple[float, float], q: np.ndarray, tol: float, p_min: float,
             p_max: float) -> tuple[np.ndarray, np.ndarray]:
    """A chunk's reachable fraction (n,) and margin quantiles (n, n_q)."""
    mar = _margins(model, th, tq, kk, weights, p_min, p_max)
    return np.mean(mar >= -tol, axis=1), np.quantile(mar, q, axis=1).T


def supply_sensitivity(model: ModelLike, theta: float, supplies: ArrayLike,
                       p_min: float = 0.4) -> dict[str, np.ndarray]:
    """Area and torque/stiffness extents of the region at ``theta`` for several supplies

    (bar), with the floor at ``p_min``; either family, all boxes at once for a spline
    model (:func:`~recopt.feasibility.region_areas` and the sampled boundaries).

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

    Returns
    -------
    dict
        ``supply`` (bar), ``area`` (N·m · N·m/rad), ``torque_min``, ``torque_max`` (N·m),
        ``stiffness_min``, ``stiffness_max`` (N·m/rad) and ``folded`` (whether a spline
        model's map folds there, its area then an upper bound; False for a linear one).
    """
    s = np.asarray(supplies, float).ravel()
    if np.any(s <= p_min):
        raise ConfigurationError(f"every supply pressure must exceed p_min = {p_min} bar")
    return {"supply": s, **_extents(model, theta, np.full(s.size, float(p_min)), s)}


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

    Returns
    -------
    dict
        ``floor`` (bar) and the keys of :func:`supply_sensitivity`.
    """
    f = np.asarray(floors, float).ravel()
    if np.any((f < 0) | (f >= p_max)):
        raise ConfigurationError(f"every floor must lie in [0, p_max = {p_max}) bar")
    return {"floor": f, **_extents(model, theta, f, np.full(f.size, float(p_max)))}


def _extents(model: ModelLike, theta: float, lo: np.ndarray, hi: np.ndarray
             ) -> dict[str, np.ndarray]:
    """Area, extents and folding of the region at ``theta`` for each box [lo, hi]."""
    if not family_of(model).linear_in_pressure:
        th = np.full(lo.size, float(theta))
        area, folded = region_areas(model, th, lo, hi)
        return {"area": area, **boundary_samples(model, th, lo, hi).extents(),
                "folded": folded}
    regs = [feasible_region(model, theta, float(a), float(b)) for a, b in zip(lo, hi)]
    return {
        "area": np.array([r.area for r in regs]),
        "torque_min": np.array([r.vertices[:, 0].min() for r in regs]),
        "torque_max": np.array([r.vertices[:, 0].max() for r in regs]),
        "stiffness_min": np.array([r.vertices[:, 1].min() for r in regs]),
        "stiffness_max": np.array([r.vertices[:, 1].max() for r in regs]),
        "folded": np.zeros(lo.size, bool),
    }
