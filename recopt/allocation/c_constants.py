"""The constants the allocation shares with its C export, read off their one definition.

The C export (:mod:`recopt.codegen`) generates its ``#define``\\ s from this table, so the
C code can never disagree with Python about a tolerance or a code.
"""

from __future__ import annotations

from ..errors import ConfigurationError
from .kernels import box_qp, branch_and_bound, gauss_newton, merit, pipeline
from .kernels.codes import Code, Priority

__all__ = ["SINGLE_PRECISION_SEARCH", "SINGLE_PRECISION_TOLERANCES", "shared_constants"]

#: The tolerances of a single-precision (``float``) C export, in place of the double ones.
#: Each is a small multiple of what float rounding can produce (ε_f = 2⁻²³ ≈ 1.19e-7, the
#: spacing of floats at 1; at the largest pressure we expect, 16 bar, floats are 9.5e-7 bar
#: apart). The double tolerances are 1e3–1e6 ε_d and are kept for the double build.
#:
#: - ``RANK_TOL`` 1e-5 (≈ 84 ε_f): det E carries ≈ 2 ε_f of its own rounding on top of the
#:   few ε_f of E's Horner evaluation; E counts as singular for cond(E) ≳ 1e5, where a float
#:   solve keeps fewer than two digits (double: 1e-10, cond ≳ 1e10).
#: - ``ZERO_TOL`` 1e-6 (≈ 8 ε_f): zero tests of unit-vector components and of residuals
#:   relative to their scale, each a few roundings away from its exact value.
#: - ``BOX_SLACK`` 4e-6 bar (≈ 4 float spacings at 16 bar): an optimum this close outside
#:   the box counts as inside.
#: - ``SEGMENT_TOL`` 1e-5 bar (≈ 10 spacings at 16 bar): the end points of the optimal
#:   segment are each a few roundings off, so a shorter segment is one point.
#: - ``BOUND_TOL`` 1e-5 bar: the same spacing argument for "sits at a bound".
#: - ``RANGE_SLACK`` 1e-6 rad (≈ 8 float spacings at 1 rad, 6e-5°).
#: ``ABSURD`` (1e9, exact in float) and the codes are the same in both precisions.
SINGLE_PRECISION_TOLERANCES: dict[str, float] = {
    "RANK_TOL": 1e-5,
    "ZERO_TOL": 1e-6,
    "BOX_SLACK": 4e-6,
    "SEGMENT_TOL": 1e-5,
    "BOUND_TOL": 1e-5,
    "RANGE_SLACK": 1e-6,
    # the spline family's local search
    "NL_STEP_TOL": 1e-6,
    "NL_MERIT_TOL": 1e-6,
    "NL_MERIT_FLOOR": 1e-30,
    "NL_CERT_ABS": 1e-5,
}

#: The spline family's search in a single-precision export, sized for a Cortex-M4F's
#: budget (docs/c-export.md): the start grid's points per axis and the most Gauss–Newton
#: iterations (``options`` ``grid`` and ``max_iter`` of the allocator override them), the
#: most halvings and damped steps per iteration, the cells each chamber keeps; no
#: certificate.
SINGLE_PRECISION_SEARCH: dict[str, int] = {"grid": 5, "max_iter": 50, "halvings": 4,
                                           "dampings": 2, "cell_slots": 1, "evals": 16,
                                           "evals_priority": 10}


def shared_constants(precision: str = "double") -> dict[str, int | float]:
    """Name → value of every constant the C export shares with Python.

    The result and priority codes (:mod:`recopt.allocation.kernels.codes`), the tolerances
    of :mod:`~recopt.allocation.kernels.box_qp`,
    :mod:`~recopt.allocation.kernels.gauss_newton` and
    :mod:`~recopt.allocation.kernels.branch_and_bound` (its tolerances and loop bounds),
    the pipeline's input bound
    (``ABSURD``), range slack and bound tolerance. The status and bound codes are the
    values of :class:`~recopt.Status` and :class:`~recopt.Bound`.

    Parameters
    ----------
    precision : {"double", "single"}
        ``"double"``: the tolerances of the Python hot path itself. ``"single"``: the
        same codes with :data:`SINGLE_PRECISION_TOLERANCES` (scaled to float rounding).

    Returns
    -------
    dict
        Integer codes and float tolerances (tolerances in bar, rad or relative, as each
        definition documents).
    """
    if precision not in ("double", "single"):
        raise ConfigurationError(f"precision must be 'double' or 'single', got {precision!r}")
    constants: dict[str, int | float] = {
        **{f"CODE_{c.name}": int(c) for c in Code if c is not Code.ITERATION_CAP},
        **{f"PRIORITY_{p.name}": int(p) for p in Priority},
        "RANK_TOL": box_qp.RANK_TOL,
        "ZERO_TOL": box_qp.ZERO_TOL,
        "BOX_SLACK": box_qp.BOX_SLACK,
        "SEGMENT_TOL": box_qp.SEGMENT_TOL,
        "ABSURD": pipeline.ABSURD,
        "RANGE_SLACK": pipeline.RANGE_SLACK,
        "BOUND_TOL": pipeline.BOUND_TOL,
        # the nonlinear allocation (recopt.allocation.kernels.gauss_newton)
        "CODE_ITERATION_CAP": int(Code.ITERATION_CAP),
        "NL_HALVINGS": gauss_newton.HALVINGS,
        "NL_STEP_TOL": gauss_newton.STEP_TOL,
        "NL_MERIT_TOL": merit.MERIT_TOL,
        "NL_MERIT_FLOOR": merit.MERIT_FLOOR,
        "NL_DAMPINGS": gauss_newton.DAMPINGS,
        "NL_DAMPING_START": gauss_newton.DAMPING_START,
        "NL_DAMPING_GROWTH": gauss_newton.DAMPING_GROWTH,
        # its certificate (recopt.allocation.kernels.branch_and_bound)
        "NL_CERT_REL": branch_and_bound.CERT_REL,
        "NL_CERT_ABS": branch_and_bound.CERT_ABS,
        "NL_BAND_REL": branch_and_bound.BAND_REL,
        "NL_BAND_ABS": branch_and_bound.BAND_ABS,
        "NL_NODES": branch_and_bound.NODES,
        "NL_LIVE": branch_and_bound.LIVE,
        "NL_POLISH": branch_and_bound.POLISH,
        "NL_EXCLUSION": branch_and_bound.EXCLUSION,
        "NL_ONTO_BAND": branch_and_bound.ONTO_BAND,
        "NL_TRIAL_NEAR": branch_and_bound.TRIAL_NEAR,
    }
    if precision == "single":
        constants.update(SINGLE_PRECISION_TOLERANCES)
        constants["NL_HALVINGS"] = SINGLE_PRECISION_SEARCH["halvings"]
        constants["NL_DAMPINGS"] = SINGLE_PRECISION_SEARCH["dampings"]
    return constants
