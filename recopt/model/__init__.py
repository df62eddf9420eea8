"""The fitted models — the seed's RECModel (affine in pressure) and the SplineModel
(nonlinear in pressure) — their fits, CasADi expressions and JSON files.

Layers, bottom up; a module imports only from the layers below it (and from
``recopt.errors``, ``recopt._atomic``, ``recopt._version``, ``recopt.data``), never from
the package root ``recopt``, which imports this package:

1. ``_limits`` (the modes and bounds every model obeys), ``_protocol`` (:class:`ModelLike`),
   ``_robust`` (the robust least squares both fits share), ``_map_checks`` (what a torque
   map must pass before either fit), ``_band`` (what both families' hysteresis bands
   share) — none imports another module of the package;
   ``_spline_limits`` (a spline model's knot vectors and the bounds on its derivatives)
   imports only ``_limits``; ``_spline_basis`` (the spline family's basis: knots at
   quantiles, design matrix, smoothness penalty) only those two; ``_knot_choice`` (the
   spline fit's knot counts by cross-validation, and a fitted model's validation error)
   only those and ``_robust``.
2. ``_schema``: the model files of both families. The classes' ``save`` and ``load`` call
   it, so it does not import them; each class's module registers the class its format is
   read into (``register_model_class``).
3. ``_model`` (:class:`RECModel`) and ``_spline`` (:class:`SplineModel`), side by side:
   neither imports the other.
4. ``_validate`` (model against measurements), ``_linear_fit`` and ``_spline_fit`` (each
   family's fit and fit report).
5. ``_fit``: :func:`fit`, which checks the arguments both families share and hands over to
   the family's fit.
"""

from __future__ import annotations

import os
from pathlib import Path

from ._band import BandFit
from ._fit import fit
from ._limits import EXTRAPOLATION_MODES, MAX_COEFFICIENTS, MAX_TABLE_VALUE, PASSIVE_MODES
from ._linear_fit import ChamberFit, FitReport
from ._map_checks import check_map_semantics
from ._model import RECModel
from ._protocol import ModelLike
from ._schema import MAX_FILE_BYTES, load_model
from ._spline import SplineModel
from ._spline_fit import SplineChamberFit, SplineFitReport, fit_spline
from ._validate import Validation, validate

__all__ = ["EXTRAPOLATION_MODES", "MAX_COEFFICIENTS", "MAX_FILE_BYTES", "MAX_TABLE_VALUE",
           "PASSIVE_MODES", "BandFit", "ChamberFit", "FitReport", "ModelLike", "RECModel",
           "SplineChamberFit", "SplineFitReport", "SplineModel", "Validation",
           "check_map_semantics", "fit", "fit_spline", "load", "validate"]


def load(path: str | os.PathLike[str]) -> RECModel | SplineModel:
    """Read a model file of either family (the file's ``format`` field says which).

    Parameters
    ----------
    path : path
        A file written by ``RECModel.save`` or ``SplineModel.save``.

    Returns
    -------
    RECModel or SplineModel
        The model the file holds.

    Raises
    ------
    ModelFileError
        If the file is missing, not JSON, of another format or version, or has missing or
        malformed fields; the message names the file and the field.
    """
    return load_model(Path(path))
