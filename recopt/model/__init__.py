"""The fitted models — the seed's RECModel (affine in pressure) and the SplineModel
(nonlinear in pressure) — their fits, CasADi expressions and JSON files."""

from __future__ import annotations

import os
from pathlib import Path

from ._fit import BandFit, ChamberFit, FitReport, check_map_semantics, fit
from ._model import (
    EXTRAPOLATION_MODES,
    MAX_COEFFICIENTS,
    MAX_TABLE_VALUE,
    PASSIVE_MODES,
    RECModel,
)
from ._protocol import ModelLike
from ._schema import MAX_FILE_BYTES
from ._spline import SplineChamberFit, SplineFitReport, SplineModel, fit_spline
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

    Raises
    ------
    ModelFileError
        If the file is missing, not JSON, of another format or version, or has missing or
        malformed fields; the message names the file and the field.
    """
    from ._schema import load_model

    return load_model(Path(path))
