"""Random allocation problems for cross-checks: reachable, unreachable, corners, singular."""

from __future__ import annotations

import numpy as np


def random_problems(n: int, seed: int = 0,
                    singular_fraction: float = 0.1) -> dict[str, np.ndarray]:
    """Problems on random E matrices shaped like an REC actuator's, in the 0.4–6 bar box.

    Half the demands are reachable (E·p + r for p in the box, a quarter of those on an edge
    or a corner), half are not (far outside the attainable set). A fraction has E of rank
    one or nearly so. Returns arrays e11, e12, e21, e22, r1, r2, tau_d, k_d, lo1, hi1, lo2,
    hi2 and a boolean ``singular``.
    """
    rng = np.random.default_rng(seed)
    # torque row (−α₁, α₂) and stiffness row (α₁', −α₂') with realistic magnitudes
    e11 = -rng.uniform(2.0, 8.0, n)
    e12 = rng.uniform(2.0, 8.0, n)
    e21 = rng.uniform(-1.0, 8.0, n)
    e22 = rng.uniform(-1.0, 8.0, n)
    singular = rng.random(n) < singular_fraction
    k = rng.uniform(-2.0, 2.0, n)
    eps = np.where(rng.random(n) < 0.5, 0.0, rng.uniform(-1e-13, 1e-13, n))
    e21 = np.where(singular, k * e11 * (1 + eps), e21)
    e22 = np.where(singular, k * e12, e22)
    r1 = rng.uniform(-3, 3, n)
    r2 = rng.uniform(2, 25, n)
    lo1 = np.full(n, 0.4)
    hi1 = np.full(n, 6.0)
    lo2 = np.full(n, 0.4)
    hi2 = np.full(n, 6.0)
    p1 = rng.uniform(0.4, 6.0, n)
    p2 = rng.uniform(0.4, 6.0, n)
    edge = rng.random(n) < 0.25
    p1 = np.where(edge & (rng.random(n) < 0.5), rng.choice([0.4, 6.0], n), p1)
    p2 = np.where(edge & (rng.random(n) < 0.7), rng.choice([0.4, 6.0], n), p2)
    tau = e11 * p1 + e12 * p2 + r1
    kk = e21 * p1 + e22 * p2 + r2
    unreachable = rng.random(n) < 0.5
    tau = np.where(unreachable, rng.uniform(-60, 60, n), tau)
    kk = np.where(unreachable, rng.uniform(-20, 90, n), kk)
    return dict(e11=e11, e12=e12, e21=e21, e22=e22, r1=r1, r2=r2, tau_d=tau, k_d=kk,
                lo1=lo1, hi1=hi1, lo2=lo2, hi2=hi2, singular=singular,
                unreachable=unreachable)


def objective(c: dict, i, p1, p2, wt: float, wk: float):
    """Weighted squared error of pressures p1, p2 for problem(s) i."""
    t = c["e11"][i] * p1 + c["e12"][i] * p2 + c["r1"][i] - c["tau_d"][i]
    k = c["e21"][i] * p1 + c["e22"][i] * p2 + c["r2"][i] - c["k_d"][i]
    return wt * t * t + wk * k * k


def args(c: dict, i: int) -> tuple:
    """The pipeline-solve arguments of problem i (theta is irrelevant here: 0)."""
    return (0.0, c["e11"][i], c["e12"][i], c["e21"][i], c["e22"][i], c["r1"][i], c["r2"][i],
            c["tau_d"][i], c["k_d"][i], c["lo1"][i], c["hi1"][i], c["lo2"][i], c["hi2"][i])


def problem(c: dict, i: int) -> tuple:
    """The arguments of ``Allocator.raw_solve`` for problem i (theta 0: irrelevant here)."""
    return (c["e11"][i], c["e12"][i], c["e21"][i], c["e22"][i], c["r1"][i], c["r2"][i],
            c["tau_d"][i], c["k_d"][i], c["lo1"][i], c["hi1"][i], c["lo2"][i], c["hi2"][i])
