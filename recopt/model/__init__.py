"""The fitted model: polynomial fit, RECModel, CasADi expressions, JSON files."""

from ._fit import ChamberFit, FitReport, fit
from ._model import (
    EXTRAPOLATION_MODES,
    MAX_COEFFICIENTS,
    MAX_TABLE_VALUE,
    PASSIVE_MODES,
    RECModel,
)
from ._protocol import ModelLike
from ._schema import MAX_FILE_BYTES
from ._validate import Validation, validate

__all__ = ["EXTRAPOLATION_MODES", "MAX_COEFFICIENTS", "MAX_FILE_BYTES", "MAX_TABLE_VALUE",
           "PASSIVE_MODES", "ChamberFit", "FitReport", "ModelLike", "RECModel", "Validation",
           "fit", "validate"]
