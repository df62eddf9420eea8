"""The fitted model: polynomial fit, RECModel, CasADi expressions, JSON files."""

from ._fit import ChamberFit, FitReport, fit
from ._model import EXTRAPOLATION_MODES, PASSIVE_MODES, RECModel
from ._validate import Validation, validate

__all__ = ["EXTRAPOLATION_MODES", "PASSIVE_MODES", "ChamberFit", "FitReport", "RECModel",
           "Validation", "fit", "validate"]
