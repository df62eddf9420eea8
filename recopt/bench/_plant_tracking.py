"""How well a fitted model's allocations serve the plant it was fitted to, judged by the
plant."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..allocation import Allocator, Status
from ..model import ModelLike

__all__ = ["plant_tracking"]


def plant_tracking(plant: Any, model: ModelLike, n: int = 10_000, seed: int = 0,
                   p_min: float = 0.4, p_max: float = 6.0,
                   errors: dict[str, np.ndarray] | None = None) -> dict[str, float]:
    """How well allocating with ``model`` serves the real plant, judged by the plant.

    Demands are drawn from the plant's own attainable set: random in-box pressures and
    angles give the plant's true (static, friction-free) τ and K; the model's default
    allocator (``exact`` for a linear model, ``nonlinear`` for a spline one) allocates
    them, and the plant's torque and stiffness at the allocated pressures are compared
    with the demand.

    Parameters
    ----------
    plant : Plant
        The ground truth (``joint_torque``, ``joint_stiffness``).
    model : ModelLike
        The fitted model.
    n : int
        Number of demands.
    seed : int
        Seed of the demands.
    p_min, p_max : float
        The box, bar.
    errors : dict, optional
        Filled with the arrays ``torque_error`` (N·m) and ``stiffness_error`` (N·m/rad).

    Returns
    -------
    dict
        ``torque_rms``, ``torque_p95``, ``torque_max`` (N·m); ``stiffness_rms``,
        ``stiffness_p95`` (N·m/rad); ``stiffness_range`` (N·m/rad, of the demands) and
        ``stiffness_rms_pct`` (RMS in % of that range); ``feasible`` (fraction the model
        calls FEASIBLE).
    """
    rng = np.random.default_rng(seed)
    lo, hi = model.theta_range
    th = rng.uniform(lo, hi, n)
    p = rng.uniform(p_min, p_max, (n, 2))
    tau = np.asarray(plant.joint_torque(th, p[:, 0], p[:, 1]))
    k = np.asarray(plant.joint_stiffness(th, p[:, 0], p[:, 1]))
    res = Allocator(model, p_min=p_min, p_max=p_max).allocate_batch(th, tau, k)
    et = np.asarray(plant.joint_torque(th, res.p1, res.p2)) - tau
    ek = np.asarray(plant.joint_stiffness(th, res.p1, res.p2)) - k
    k_range = float(np.ptp(k))
    rms_k = float(np.sqrt(np.mean(ek ** 2)))
    if errors is not None:
        errors["torque_error"], errors["stiffness_error"] = et, ek
    return {"torque_rms": float(np.sqrt(np.mean(et ** 2))),
            "torque_p95": float(np.percentile(np.abs(et), 95)),
            "torque_max": float(np.max(np.abs(et))),
            "stiffness_rms": rms_k, "stiffness_p95": float(np.percentile(np.abs(ek), 95)),
            "stiffness_range": k_range, "stiffness_rms_pct": 100.0 * rms_k / k_range,
            "feasible": float(np.mean(res.status == Status.FEASIBLE))}
