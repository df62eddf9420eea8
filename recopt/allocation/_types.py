"""Result types of allocation: Status, Bound, Allocation, AllocationBatch."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from . import _pipeline

__all__ = ["Allocation", "AllocationBatch", "Bound", "Status"]


class Status(IntEnum):
    """Outcome of one allocation (the numeric values are also those of the C export).

    Precedence when several apply: INVALID > FAILED > OUT_OF_RANGE > SINGULAR >
    ITERATION_LIMIT > SATURATED > FEASIBLE.
    """

    #: The demand is met: the pressures give the desired torque and stiffness.
    FEASIBLE = _pipeline.FEASIBLE
    #: The demand is not reachable in the (rate-limited) box; the best compromise by the
    #: weights or the priority is returned, with at least one chamber at a bound (for a
    #: model nonlinear in pressure the compromise can also lie inside the box, where the
    #: model's E is singular).
    SATURATED = _pipeline.SATURATED
    #: The optimum is not unique (E singular or nearly so, or a zero weight, see
    #: ``AllocatorSettings.weights``); ``exact`` and ``compiled`` return the least-pressure
    #: (least-norm, least-air) optimal point, the QP backends one of the optimal points.
    SINGULAR = _pipeline.SINGULAR
    #: The angle was outside the model's valid range and was clamped to it.
    OUT_OF_RANGE = _pipeline.OUT_OF_RANGE
    #: Non-finite or absurd input (``|x| > 1e9`` in SI units); the configured fallback
    #: (``on_invalid``) was returned.
    INVALID = _pipeline.INVALID
    #: The solver failed (an exception, a non-finite answer, or a solver status other than
    #: solved); the fallback of ``on_invalid`` ("hold": the previous pressures, otherwise
    #: both chambers at p_min), within the rate-limited box, was returned.
    FAILED = _pipeline.FAILED
    #: Only for models nonlinear in pressure (method ``nonlinear``): the Gauss–Newton
    #: iteration ended — by its cap, or with no step lowering the objective — before it
    #: could certify the result. The pressures are the best found (in the box, never
    #: worse than the start search), but not certified optimal.
    ITERATION_LIMIT = _pipeline.ITERATION_LIMIT


class Bound(IntEnum):
    """Which bound a chamber's pressure sits at (within 1e-9 bar)."""

    #: Strictly inside its bounds.
    FREE = _pipeline.FREE
    #: At the position limit p_min (the passive floor).
    LOWER = _pipeline.LOWER
    #: At the position limit p_max (the supply pressure).
    UPPER = _pipeline.UPPER
    #: At p_prev − rate_limit, the rate limit's lower edge.
    RATE_LOWER = _pipeline.RATE_LOWER
    #: At p_prev + rate_limit, the rate limit's upper edge.
    RATE_UPPER = _pipeline.RATE_UPPER


class Allocation(NamedTuple):
    """One allocation: the chamber pressures and what they achieve.

    Attributes
    ----------
    p1, p2 : float
        Chamber pressures in bar.
    torque : float
        Torque the model predicts at those pressures, N·m (NaN only if θ was not finite).
    stiffness : float
        Stiffness the model predicts, N·m/rad (NaN only if θ was not finite).
    torque_error : float
        ``torque − τ_d`` in N·m.
    stiffness_error : float
        ``stiffness − K_d`` in N·m/rad.
    status : Status
        Outcome; see :class:`Status`.
    bound1, bound2 : Bound
        Which bound each chamber sits at (position limit vs rate limit).
    violation : float
        How far the pressures lie outside the box, bar; 0 for every method but ``inverse``.
    theta : float
        The angle the model was evaluated at (after clamping), rad.
    method : str
        The method that produced it.
    solve_time : float
        Wall-clock time of the call, s.
    """

    p1: float
    p2: float
    torque: float
    stiffness: float
    torque_error: float
    stiffness_error: float
    status: Status
    bound1: Bound
    bound2: Bound
    violation: float
    theta: float
    method: str
    solve_time: float


@dataclass(frozen=True)
class AllocationBatch:
    """Many allocations as arrays; the fields of :class:`Allocation`, each of shape (n,).

    ``status``, ``bound1`` and ``bound2`` hold the integer values of :class:`Status` and
    :class:`Bound` as int8; ``solve_time`` is the time of the whole batch in s. The arrays
    are rows of two buffers; pass a batch back as ``out=`` to
    :meth:`Allocator.allocate_batch` to reuse them.
    """

    p1: np.ndarray
    p2: np.ndarray
    torque: np.ndarray
    stiffness: np.ndarray
    torque_error: np.ndarray
    stiffness_error: np.ndarray
    status: np.ndarray
    bound1: np.ndarray
    bound2: np.ndarray
    violation: np.ndarray
    theta: np.ndarray
    method: str
    solve_time: float
    buffers: tuple[np.ndarray, np.ndarray] = field(repr=False, compare=False,
                                                   default=(np.empty((0, 0)), np.empty((0, 0))))

    @classmethod
    def from_buffers(cls, out_f: np.ndarray, out_i: np.ndarray, method: str,
                     solve_time: float) -> AllocationBatch:
        """A batch whose fields are the rows of the pipeline's buffers (layout:
        ``_pipeline.FLOAT_ROWS`` and ``INT_ROWS``)."""
        rows = {name: out_f[i] for i, name in enumerate(_pipeline.FLOAT_ROWS)}
        rows.update({name: out_i[i] for i, name in enumerate(_pipeline.INT_ROWS)})
        return cls(**rows, method=method, solve_time=solve_time, buffers=(out_f, out_i))

    @staticmethod
    def empty_buffers(n: int) -> tuple[np.ndarray, np.ndarray]:
        """Fresh float and int8 buffers for ``n`` allocations."""
        return (np.empty((len(_pipeline.FLOAT_ROWS), n)),
                np.empty((len(_pipeline.INT_ROWS), n), dtype=_pipeline.INT_DTYPE))

    def __len__(self) -> int:
        return int(self.p1.size)

    def __getitem__(self, i: int) -> Allocation:
        """The i-th allocation as an :class:`Allocation` (``solve_time`` is the batch's)."""
        return Allocation(
            float(self.p1[i]), float(self.p2[i]), float(self.torque[i]),
            float(self.stiffness[i]), float(self.torque_error[i]),
            float(self.stiffness_error[i]), Status(int(self.status[i])),
            Bound(int(self.bound1[i])), Bound(int(self.bound2[i])), float(self.violation[i]),
            float(self.theta[i]), self.method, self.solve_time)
