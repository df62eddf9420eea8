"""The benchmark's demands and its second model: demands half reachable, half not, for
either family, and the fitted model's variant with a turning point in α (E singular
mid-range)."""

from __future__ import annotations

import numpy as np

from ..allocation import family_of
from ..model import ModelLike, RECModel

__all__ = ["demand_set", "turning_point_model"]


def turning_point_model(model: RECModel) -> RECModel:
    """``model`` with α₁, α₂ replaced by parabolas in the scaled angle (minimum at x = 0).

    Both α′ vanish mid-range, so the stiffness row of E is zero there: E is singular at
    the middle angle and nearly singular around it — the case of a fitted α with a turning
    point inside the range.
    """
    a1 = float(np.polynomial.polynomial.polyval(0.0, model.alpha[0]))
    a2 = float(np.polynomial.polynomial.polyval(0.0, model.alpha[1]))
    return RECModel([a1, 0.0, 0.15 * a1], [a2, 0.0, 0.12 * a2], *model.beta, model.theta_range,
                    center=model.center, scale=model.scale, passive=model.passive,
                    extrapolation=model.extrapolation, metadata={"variant": "turning point"})


def demand_set(model: ModelLike, n: int, seed: int = 0, p_min: float = 0.4,
               p_max: float = 6.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Angles (rad), torques (N·m), stiffnesses (N·m/rad) and a reachable mask.

    Half reachable (the model's τ and K at pressures in the box, a fifth of them at
    corners or edges), half unreachable (beyond the attainable set in torque, stiffness
    or both). Either model family.
    """
    rng = np.random.default_rng(seed)
    lo, hi = model.theta_range
    theta = rng.uniform(lo, hi, n)
    p = rng.uniform(p_min, p_max, (n, 2))
    edge = rng.random(n) < 0.2
    p[edge, 0] = rng.choice([p_min, p_max], int(edge.sum()))
    if family_of(model).linear_in_pressure:
        E, r = model.matrices(theta)
        y = np.einsum("nij,nj->ni", E, p) + r
    else:  # E and r depend on p: the model's own torque and stiffness
        y = np.stack([model.torque(theta, p[:, 0], p[:, 1]),
                      model.stiffness(theta, p[:, 0], p[:, 1])], -1)
    reachable = rng.random(n) < 0.5
    # unreachable: push the demand far out along a random direction
    angle = rng.uniform(0, 2 * np.pi, n)
    far = y + np.stack([25.0 * np.cos(angle), 40.0 * np.sin(angle)], -1)
    y = np.where(reachable[:, None], y, far)
    return theta, y[:, 0], y[:, 1], reachable
