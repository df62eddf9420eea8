"""Versioned JSON files of RECModel. Never pickle, never eval."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import ModelError, ModelFileError

if TYPE_CHECKING:
    from ._model import RECModel

__all__ = ["FORMAT", "VERSION", "dump_model", "load_model"]

FORMAT = "recopt.RECModel"
VERSION = 1
_UNITS = {
    "theta": "rad",
    "pressure": "bar (gauge)",
    "torque": "N·m",
    "stiffness": "N·m/rad",
    "alpha": "N·m/bar, ascending powers of x = (theta - center_rad) / scale_rad",
    "beta": "N·m, ascending powers of x = (theta - center_rad) / scale_rad",
}


def model_to_dict(model: RECModel) -> dict[str, Any]:
    """The JSON document of a model (plain Python types)."""
    return {
        "format": FORMAT,
        "version": VERSION,
        "units": _UNITS,
        "theta_range_rad": list(model.theta_range),
        "angle_scaling": {"center_rad": model.center, "scale_rad": model.scale},
        "passive": model.passive,
        "extrapolation": model.extrapolation,
        "chambers": {
            str(i + 1): {"alpha": model.alpha[i].tolist(), "beta": model.beta[i].tolist()}
            for i in range(2)
        },
        "metadata": model.metadata,
    }


def dump_model(model: RECModel, path: Path) -> Path:
    """Write ``model`` to ``path`` as JSON; floats are written with full precision."""
    text = json.dumps(model_to_dict(model), indent=2, ensure_ascii=False, allow_nan=False)
    path.write_text(text + "\n", encoding="utf-8")
    return path


def load_model(path: Path) -> RECModel:
    """Read a model file, checking format, version and every field."""
    from ._model import RECModel

    name = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ModelFileError(f"{name}: no such model file") from None
    except OSError as e:
        raise ModelFileError(f"{name}: cannot read the model file: {e}") from e
    try:
        doc = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as e:
        raise ModelFileError(f"{name}: not valid JSON (line {e.lineno}, column {e.colno}: "
                             f"{e.msg})") from None
    except ValueError as e:
        raise ModelFileError(f"{name}: {e}") from None
    if not isinstance(doc, dict):
        raise ModelFileError(f"{name}: expected a JSON object at the top level")
    if doc.get("format") != FORMAT:
        raise ModelFileError(
            f"{name}: field 'format' is {doc.get('format')!r}, expected {FORMAT!r}; "
            "this is not a recopt model file"
        )
    version = doc.get("version")
    if version != VERSION:
        raise ModelFileError(
            f"{name}: model file version {version!r} is not supported by this recopt "
            f"(it reads version {VERSION})"
        )
    f = _Fields(name, doc)
    lo, hi = f.numbers("theta_range_rad", length=2)
    scaling = f.object("angle_scaling")
    center = _Fields(name, scaling, "angle_scaling.").number("center_rad")
    scale = _Fields(name, scaling, "angle_scaling.").number("scale_rad")
    passive = f.string("passive")
    extrapolation = f.string("extrapolation")
    chambers = f.object("chambers")
    coef = {}
    for c in ("1", "2"):
        if c not in chambers:
            raise ModelFileError(f"{name}: field 'chambers' has no chamber {c!r}")
        ch = _Fields(name, chambers[c], f"chambers.{c}.")
        coef[c] = (ch.numbers("alpha"), ch.numbers("beta"))
    metadata = doc.get("metadata", {})
    if not isinstance(metadata, dict):
        raise ModelFileError(f"{name}: field 'metadata' must be an object")
    try:
        return RECModel(coef["1"][0], coef["2"][0], coef["1"][1], coef["2"][1], (lo, hi),
                        center=center, scale=scale, passive=passive,
                        extrapolation=extrapolation, metadata=metadata)
    except ModelError as e:
        raise ModelFileError(f"{name}: {e}") from e


class _Fields:
    def __init__(self, file: str, obj: Any, prefix: str = "") -> None:
        if not isinstance(obj, dict):
            raise ModelFileError(f"{file}: field {prefix.rstrip('.')!r} must be an object")
        self.file, self.obj, self.prefix = file, obj, prefix

    def _get(self, key: str) -> Any:
        if key not in self.obj:
            raise ModelFileError(f"{self.file}: missing field {self.prefix + key!r}")
        return self.obj[key]

    def number(self, key: str) -> float:
        v = self._get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ModelFileError(
                f"{self.file}: field {self.prefix + key!r} must be a finite number, got {v!r}")
        return float(v)

    def numbers(self, key: str, length: int | None = None) -> list[float]:
        v = self._get(key)
        ok = isinstance(v, list) and len(v) > 0 and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
            for x in v)
        if not ok or (length is not None and len(v) != length):
            want = f"{length} finite numbers" if length else "a non-empty list of finite numbers"
            raise ModelFileError(
                f"{self.file}: field {self.prefix + key!r} must be {want}, got {v!r}")
        return [float(x) for x in v]

    def string(self, key: str) -> str:
        v = self._get(key)
        if not isinstance(v, str):
            raise ModelFileError(f"{self.file}: field {self.prefix + key!r} must be a string, "
                                 f"got {v!r}")
        return v

    def object(self, key: str) -> dict[str, Any]:
        v = self._get(key)
        if not isinstance(v, dict):
            raise ModelFileError(f"{self.file}: field {self.prefix + key!r} must be an object")
        return v


def _reject_constant(token: str) -> float:
    raise ValueError(f"non-finite number {token} in the model file")
