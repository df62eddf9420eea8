"""The constants the allocation shares with its C export, read off their one definition.

The C export (:mod:`recopt.codegen`) generates its ``#define``\\ s from this table, so the
C code can never disagree with Python about a tolerance or a code.
"""

from __future__ import annotations

from . import _pipeline, exact

__all__ = ["shared_constants"]


def shared_constants() -> dict[str, int | float]:
    """Name → value of every constant the C export shares with Python.

    Result codes and tolerances of :mod:`recopt.allocation.exact`, the priority codes,
    the pipeline's input bound (``ABSURD``), range slack and bound tolerance. The status
    and bound codes are the values of :class:`~recopt.Status` and :class:`~recopt.Bound`.

    Returns
    -------
    dict
        Integer codes and float tolerances (tolerances in bar, rad or relative, as each
        definition documents).
    """
    return {
        "CODE_MET": exact.MET,
        "CODE_SATURATED": exact.SATURATED,
        "CODE_NOT_UNIQUE": exact.NOT_UNIQUE,
        "CODE_FAILED": _pipeline.CODE_FAILED,
        "PRIORITY_NONE": exact.PRIORITY_NONE,
        "PRIORITY_TORQUE": exact.PRIORITY_TORQUE,
        "PRIORITY_STIFFNESS": exact.PRIORITY_STIFFNESS,
        "RANK_TOL": exact.RANK_TOL,
        "ZERO_TOL": exact.ZERO_TOL,
        "BOX_SLACK": exact.BOX_SLACK,
        "SEGMENT_TOL": exact.SEGMENT_TOL,
        "ABSURD": _pipeline.ABSURD,
        "RANGE_SLACK": _pipeline.RANGE_SLACK,
        "BOUND_TOL": _pipeline.BOUND_TOL,
    }
