"""Model families: what each family of models brings to allocation, its studies and its C
export — the one place that knows the list of families.

A model says which family it belongs to by its ``pressure_model`` (a third-party
:class:`~recopt.model.ModelLike` without one is linear in pressure), and
:func:`family_of` is the only code that reads it. A :class:`Family` names its default
method, builds the tables its kernels read, and names — as ``"module:attribute"``, imported
when first used, so that this layer imports none of the layers above it — its
feasible-region function and its part of the C export.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ConfigurationError
from .kernels import gauss_newton, spline_eval
from .kernels.codes import Priority

__all__ = ["FAMILIES", "Family", "family_of", "linear_tables", "spline_params",
           "spline_tables"]


@dataclass(frozen=True)
class Family:
    """One family of models.

    Attributes
    ----------
    name : str
        The models' ``pressure_model``.
    description : str
        What its models are, for messages.
    linear_in_pressure : bool
        Whether E and r depend on the angle only (torque and stiffness affine in the
        pressures at each angle).
    default_method : str
        The allocation method an Allocator uses when none is given.
    tables : callable
        ``tables(model, params, compiled)``: what the family's kernels read of a model
        (see :mod:`recopt.allocation.kernels.linear_model` and
        :mod:`~recopt.allocation.kernels.gauss_newton`); ``compiled`` False gives the
        form the Python pipeline reads fastest.
    feasible_region : str
        ``"module:function"`` of its feasible region at an angle
        (``function(model, theta, p_min, p_max)``).
    c_model : str
        ``"module:function"`` of its part of the C export (the model's tables and hooks).
    members : tuple of str
        What its models provide besides :class:`~recopt.model.ModelLike`'s members: the
        tables ``tables`` reads.
    """

    name: str
    description: str
    linear_in_pressure: bool
    default_method: str
    tables: Callable[[Any, np.ndarray, bool], Any]
    feasible_region: str
    c_model: str
    members: tuple[str, ...] = ()

    def load(self, what: str) -> Any:
        """The object named by attribute ``what`` (``"feasible_region"`` or ``"c_model"``),
        imported on first use.

        Raises
        ------
        ConfigurationError
            For any other ``what``.
        """
        if what not in _LOADABLE:
            raise ConfigurationError(f"Family.load takes one of {', '.join(_LOADABLE)}, got "
                                     f"{what!r}")
        module, _, name = getattr(self, what).partition(":")
        return getattr(importlib.import_module(module), name)

    def methods(self) -> list[str]:
        """The allocation methods for this family's models, in the registry's order."""
        from ._registry import methods_for

        return methods_for(self.name)


#: The attributes of a Family that name an object in a layer above (``Family.load``).
_LOADABLE = ("feasible_region", "c_model")


def linear_tables(model: Any, params: np.ndarray, compiled: bool = True) -> Any:
    """(13, n) (see :mod:`~recopt.allocation.kernels.linear_model`): the E/r coefficient
    rows of the centre model and of its hysteresis band (zeros for a model without a band,
    or a third-party linear model without ``branch_coefficients``), then the angle scaling
    (centre, scale) in rad; for the Python pipeline as tuples of floats."""
    if hasattr(model, "branch_coefficients"):
        coef = np.asarray(model.branch_coefficients(), dtype=float)
    else:
        c = np.asarray(model.matrix_coefficients, dtype=float)
        coef = np.vstack([c, np.zeros_like(c)])
    if coef.shape[1] < 2:  # room for the scaling; a zero x¹ term adds exactly nothing
        coef = np.hstack([coef, np.zeros((coef.shape[0], 2 - coef.shape[1]))])
    scaling = np.zeros((1, coef.shape[1]))
    scaling[0, :2] = float(model.center), float(model.scale)
    table = np.ascontiguousarray(np.vstack([coef, scaling]))
    return table if compiled else tuple(tuple(float(v) for v in row) for row in table)


def spline_tables(model: Any, params: np.ndarray, compiled: bool = True
                  ) -> tuple[np.ndarray, ...]:
    """(cells, tt, tp, fixed, band cells, band fixed): what
    :mod:`~recopt.allocation.kernels.gauss_newton` reads of a spline model — its polynomial
    cells (:func:`~.spline_eval.cells`), its two knot vectors, the cells at the fixed
    pressures of the box and grid in ``params`` (:func:`~.spline_eval.fixed`), and the same
    two of its hysteresis band (chamber 1's h₁, chamber 2's −h₂: the branch's chamber maps
    are c₁ + z·h₁ and c₂ − z·h₂; empty arrays without a band). The same arrays either
    way."""
    tt = np.ascontiguousarray(model.knots_theta, dtype=float)
    tp = np.ascontiguousarray(model.knots_pressure, dtype=float)
    p_min, p_max, grid = float(params[6]), float(params[7]), int(params[4])
    cl = spline_eval.cells(np.asarray(model.coefficients, dtype=float), tt, tp)
    fx = spline_eval.fixed(cl, tt, tp, p_min, p_max, grid)
    band = getattr(model, "band", None)
    if band is None:
        return cl, tt, tp, fx, np.zeros((0, *cl.shape[1:])), np.zeros((0, *fx.shape[1:]))
    h = np.asarray(band, dtype=float)
    bcl = spline_eval.cells(np.stack([h[0], -h[1]]), tt, tp)
    return cl, tt, tp, fx, bcl, spline_eval.fixed(bcl, tt, tp, p_min, p_max, grid)


def spline_params(settings: Any, model: Any, grid: int = gauss_newton.GRID,
                  max_iter: int = gauss_newton.MAX_ITER) -> np.ndarray:
    """The Gauss–Newton kernels' ``params`` (:func:`~.gauss_newton.solve`): w_τ, w_K,
    priority code, passive counted once (1) or not (0), grid points, iteration cap, the
    box p_min, p_max (bar)."""
    return np.array([settings.weights[0], settings.weights[1],
                     float(Priority.of(settings.priority)),
                     1.0 if model.passive == "once" else 0.0, float(grid), float(max_iter),
                     float(settings.p_min), float(settings.p_max)])


FAMILIES: dict[str, Family] = {
    "linear": Family("linear", "linear in pressure", True, "exact", linear_tables,
                     "recopt.feasibility._region:linear_region",
                     "recopt.codegen._export:linear_model_c", ("matrix_coefficients",)),
    "spline": Family("spline", "nonlinear in pressure", False, "nonlinear",
                     spline_tables, "recopt.feasibility._curved_region:nonlinear_region",
                     "recopt.codegen._export:spline_model_c",
                     ("knots_theta", "knots_pressure", "coefficients", "passive",
                      "pressure_range")),
}


def family_of(model: Any) -> Family:
    """The family of ``model``: by its ``pressure_model`` ("linear" if it has none).

    Raises
    ------
    ConfigurationError
        For a ``pressure_model`` no family has; the message lists the families.
    """
    name = getattr(model, "pressure_model", "linear")
    family = FAMILIES.get(name) if isinstance(name, str) else None
    if family is None:
        known = ", ".join(f"{f.name!r} ({f.description})" for f in FAMILIES.values())
        raise ConfigurationError(f"{type(model).__name__} has pressure_model={name!r}, which "
                                 f"no model family has; families: {known}")
    return family
