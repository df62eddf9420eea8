"""The one table of codes of the allocation: what a solve reports, what an allocation's
status and bound flags mean, and the priority codes — in Python, numba and C alike.

Each set is an :class:`~enum.IntEnum` defined here only. The kernels read the plain ``int``
constants below, generated from the enums (a compiler folds a module's ``int`` globals into
the code it compiles), and the C export's ``#define``\\ s are generated from the same enums
(:func:`recopt.allocation.shared_constants`). A name has one meaning: a solve's
``Code.SATURATED`` ("a bound is active and the demand is not met") is not the allocation's
``Status.SATURATED``, which the pipeline derives from it together with the angle and the
failure checks (see :mod:`recopt.allocation.kernels.pipeline`).
The one-line messages, as scipy's ``TERMINATION_MESSAGES``, are :data:`MESSAGES`.
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ["BOUND_FREE", "BOUND_LOWER", "BOUND_RATE_LOWER", "BOUND_RATE_UPPER",
           "BOUND_UPPER", "CODE_FAILED", "CODE_ITERATION_CAP", "CODE_MET", "CODE_NOT_UNIQUE",
           "CODE_SATURATED", "MESSAGES", "PRIORITY_NONE", "PRIORITY_STIFFNESS",
           "PRIORITY_TORQUE", "STATUS_FAILED", "STATUS_FEASIBLE", "STATUS_INVALID",
           "STATUS_ITERATION_LIMIT", "STATUS_OUT_OF_RANGE",
           "STATUS_SATURATED", "STATUS_SINGULAR", "Bound", "Code", "Priority", "Status"]


class Code(IntEnum):
    """What a method's solve reports about its own answer to one box problem."""

    #: The demand is met: the pressures give the desired torque and stiffness.
    MET = 0
    #: A bound is active and the demand is not met: the best compromise in the box.
    SATURATED = 1
    #: The optimum is not unique; the least-pressure optimal point is returned.
    NOT_UNIQUE = 2
    #: The solver failed (an exception, a non-finite answer, a status other than solved).
    FAILED = 3
    #: The solve could not certify its point as the optimum within its budget (the
    #: nonlinear allocation's branch and bound, :mod:`.branch_and_bound`).
    ITERATION_CAP = 4


class Status(IntEnum):
    """Outcome of one allocation (the numeric values are also those of the C export).

    Precedence when several apply: INVALID > FAILED > OUT_OF_RANGE > SINGULAR >
    ITERATION_LIMIT > SATURATED > FEASIBLE.
    """

    #: The demand is met: the pressures give the desired torque and stiffness.
    FEASIBLE = 0
    #: The demand is not reachable in the (rate-limited) box; the best compromise by the
    #: weights or the priority is returned, with at least one chamber at a bound (for a
    #: model nonlinear in pressure the compromise can also lie inside the box, where the
    #: model's E is singular).
    SATURATED = 1
    #: The optimum is not unique (E singular or nearly so, or a zero weight, see
    #: ``AllocatorSettings.weights``); ``exact`` and ``compiled`` return the least-pressure
    #: (least-norm, least-air) optimal point, the QP backends one of the optimal points.
    SINGULAR = 2
    #: The angle was outside the model's valid range and was clamped to it.
    OUT_OF_RANGE = 3
    #: Non-finite or absurd input (``|x| > 1e9`` in SI units); the configured fallback
    #: (``on_invalid``) was returned.
    INVALID = 4
    #: The solver failed (an exception, a non-finite answer, or a solver status other than
    #: solved); the fallback of ``on_invalid`` ("hold": the previous pressures, otherwise
    #: both chambers at p_min), within the rate-limited box, was returned.
    FAILED = 5
    #: Only for models nonlinear in pressure (method ``nonlinear``): the branch and bound
    #: that certifies the global optimum spent its budget of boxes before it could prove
    #: that no point of the box is better by more than its tolerance. The pressures are the
    #: best found (in the box, never worse than the local search's end), but not certified
    #: optimal.
    ITERATION_LIMIT = 6

    @property
    def message(self) -> str:
        """The one-line description of this status (:data:`MESSAGES`)."""
        return MESSAGES[self]


class Bound(IntEnum):
    """Which bound a chamber's pressure sits at (within 1e-9 bar)."""

    #: Strictly inside its bounds.
    FREE = 0
    #: At the position limit p_min (the passive floor).
    LOWER = 1
    #: At the position limit p_max (the supply pressure).
    UPPER = 2
    #: At p_prev − rate_limit, the rate limit's lower edge.
    RATE_LOWER = 3
    #: At p_prev + rate_limit, the rate limit's upper edge.
    RATE_UPPER = 4


class Priority(IntEnum):
    """Which error a lexicographic allocation minimises first (the settings' ``priority``)."""

    #: None: the weighted sum of both squared errors.
    NONE = 0
    #: The torque error first, then the stiffness error among those minimisers.
    TORQUE = 1
    #: The stiffness error first, then the torque error.
    STIFFNESS = 2

    @classmethod
    def of(cls, priority: str | None) -> Priority:
        """The code of a settings' ``priority`` (None, "torque" or "stiffness")."""
        return cls.NONE if priority is None else cls[priority.upper()]


#: One line per status: what the returned pressures are.
MESSAGES: dict[Status, str] = {
    Status.FEASIBLE: "the demand is met",
    Status.SATURATED: "the demand is out of reach; the best compromise in the box",
    Status.SINGULAR: "the optimum is not unique; the least-pressure optimum",
    Status.OUT_OF_RANGE: "the angle was outside the model's range and was clamped to it",
    Status.INVALID: "invalid input; the on_invalid fallback pressures",
    Status.FAILED: "the solver failed; the on_invalid fallback pressures",
    Status.ITERATION_LIMIT: "the search could not certify its point as the optimum; the "
                            "best point found",
}

# plain ints for the kernels, from the enums above
CODE_MET, CODE_SATURATED, CODE_NOT_UNIQUE, CODE_FAILED, CODE_ITERATION_CAP = map(int, Code)
(STATUS_FEASIBLE, STATUS_SATURATED, STATUS_SINGULAR, STATUS_OUT_OF_RANGE, STATUS_INVALID,
 STATUS_FAILED, STATUS_ITERATION_LIMIT) = map(int, Status)
BOUND_FREE, BOUND_LOWER, BOUND_UPPER, BOUND_RATE_LOWER, BOUND_RATE_UPPER = map(int, Bound)
PRIORITY_NONE, PRIORITY_TORQUE, PRIORITY_STIFFNESS = map(int, Priority)
