"""Result types of allocation: Allocation and AllocationBatch (Status and Bound are defined
with the other codes, in :mod:`recopt.allocation.kernels.codes`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .kernels import pipeline
from .kernels.codes import Bound, Status

__all__ = ["Allocation", "AllocationBatch", "Bound", "Status"]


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
        ``pipeline.FLOAT_ROWS`` and ``INT_ROWS``)."""
        rows = {name: out_f[i] for i, name in enumerate(pipeline.FLOAT_ROWS)}
        rows.update({name: out_i[i] for i, name in enumerate(pipeline.INT_ROWS)})
        return cls(**rows, method=method, solve_time=solve_time, buffers=(out_f, out_i))

    @staticmethod
    def empty_buffers(n: int) -> tuple[np.ndarray, np.ndarray]:
        """Fresh float and int8 buffers for ``n`` allocations."""
        return (np.empty((len(pipeline.FLOAT_ROWS), n)),
                np.empty((len(pipeline.INT_ROWS), n), dtype=pipeline.INT_DTYPE))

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
