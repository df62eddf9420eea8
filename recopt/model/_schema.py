"""Versioned JSON files of both model families (RECModel, SplineModel). Never pickle,
never eval.

A model file is untrusted input. The reader bounds what a file can cost before it parses
it and checks every field's type and range after: at most :data:`MAX_FILE_BYTES` bytes of
UTF-8, JSON nesting at most :data:`MAX_DEPTH` deep, integers of at most
:data:`MAX_INT_DIGITS` digits, only finite numbers, strings (keys too) of at most
:data:`MAX_STRING_CHARS` characters and of valid Unicode (no unpaired ``\\ud800``-style
surrogate escapes), no key twice in one object, metadata lists of at most
:data:`MAX_LIST_ITEMS` items, polynomials of at most ``MAX_COEFFICIENTS`` coefficients, no
unknown fields (in ``units`` neither), and a model that evaluates to finite, bounded numbers
on its whole valid range (for a spline model, every derivative its allocation tables hold,
bounded from the file's own knots and coefficients: ``recopt.model._spline_limits``). The
size, depth and string limits hold everywhere in the document. A model is saved only if
it would load again, and atomically (see :mod:`recopt._atomic`): a failed save leaves the
old file.

The model classes' ``save`` and ``load`` call this module, so it does not import them: each
class's module registers the class its format is read into (:func:`register_model_class`).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._atomic import write_bytes
from ..errors import ModelError, ModelFileError
from ._limits import DEGREE, MAX_BASIS, MAX_COEFFICIENTS
from ._spline_limits import (
    SplineFields,
    band_bound_problem,
    checked_knot_vector,
    spline_bound_problem,
)

if TYPE_CHECKING:
    from ._model import RECModel
    from ._spline import SplineModel

__all__ = [
    "FORMAT",
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_INT_DIGITS",
    "MAX_LIST_ITEMS",
    "MAX_STRING_CHARS",
    "SPLINE_FORMAT",
    "VERSION",
    "dump_model",
    "load_model",
    "register_model_class",
]

FORMAT = "recopt.RECModel"
#: Version written for a model with a hysteresis band (chambers gain ``band_alpha`` and
#: ``band_beta``); a model without one is written as version 1, which every recopt reads.
VERSION = 2
#: The versions this recopt reads.
VERSIONS = (1, 2)
#: The spline family's files (see :class:`recopt.model.SplineModel`).
SPLINE_FORMAT = "recopt.SplineModel"
#: A spline model with a hysteresis band is written as version 2 (``chambers.N.band``);
#: one without as version 1, which every recopt reads.
SPLINE_VERSION = 2
#: The spline versions this recopt reads.
SPLINE_VERSIONS = (1, 2)
_SPLINE_FIELDS = ("format", "version", "units", "degree", "knots_theta_rad",
                  "knots_pressure_bar", "passive", "extrapolation", "chambers", "metadata")
#: What messages about a spline file's numbers call them: its fields.
_SPLINE_FILE_FIELDS = SplineFields("knots_theta_rad", "knots_pressure_bar",
                                   ("chambers.1.coefficients", "chambers.2.coefficients"))
#: The same for a branch's numbers (coefficients ± band).
_BAND_FILE_FIELDS = SplineFields("knots_theta_rad", "knots_pressure_bar",
                                 ("chambers.1.coefficients ± chambers.1.band",
                                  "chambers.2.coefficients ∓ chambers.2.band"))
_SPLINE_UNITS = {
    "theta": "rad",
    "pressure": "bar (gauge)",
    "torque": "N·m",
    "stiffness": "N·m/rad",
    "coefficients": "N·m, [angle basis][pressure basis] of cubic B-splines on the knots",
}
#: A version-2 spline file's units: also the band's.
_SPLINE_BAND_UNITS = {**_SPLINE_UNITS, "band": "N·m, half the gap between the down and up "
                      "sweeps, on the coefficients' basis"}
#: Largest model file read, bytes (a fitted model is ≈ 3 KiB).
MAX_FILE_BYTES = 1 << 20
#: Deepest nesting of JSON objects and lists (a fitted model's is 4).
MAX_DEPTH = 12
#: Longest integer literal, digits (Python would otherwise parse 10⁶-digit integers).
MAX_INT_DIGITS = 20
#: Longest string anywhere in the file, characters.
MAX_STRING_CHARS = 4096
#: Longest list in the metadata, items.
MAX_LIST_ITEMS = 1024
_TOP_FIELDS = ("format", "version", "units", "theta_range_rad", "angle_scaling", "passive",
               "extrapolation", "chambers", "metadata")
#: The units a version-1 file is written in; the physical ones are checked on load.
_PHYSICAL_UNITS = ("theta", "pressure", "torque", "stiffness")
_UNITS = {
    "theta": "rad",
    "pressure": "bar (gauge)",
    "torque": "N·m",
    "stiffness": "N·m/rad",
    "alpha": "N·m/bar, ascending powers of x = (theta - center_rad) / scale_rad",
    "beta": "N·m, ascending powers of x = (theta - center_rad) / scale_rad",
}
_BAND_UNITS = {
    "band_alpha": "N·m/bar, half gap between the down and up sweeps, ascending powers of x",
    "band_beta": "N·m, half gap between the down and up sweeps, ascending powers of x",
}

#: The class each format's files are read into, by format (see register_model_class).
_MODEL_CLASSES: dict[str, type] = {}


def register_model_class(file_format: str, cls: type) -> None:
    """Read files of ``file_format`` into ``cls`` (called once, by the module defining it).

    Parameters
    ----------
    file_format : str
        The ``format`` field of the family's files (:data:`FORMAT`, :data:`SPLINE_FORMAT`).
    cls : type
        The model class; :func:`load_model` calls it with the fields read from the file,
        :func:`dump_model` writes an instance of it in that format.
    """
    _MODEL_CLASSES[file_format] = cls


def model_to_dict(model: RECModel) -> dict[str, Any]:
    """The JSON document of a model (plain Python types): version 2 with a band, else 1."""
    chambers: dict[str, dict[str, list[float]]] = {
        str(i + 1): {"alpha": model.alpha[i].tolist(), "beta": model.beta[i].tolist()}
        for i in range(2)}
    if model.band is not None:
        for i in range(2):
            chambers[str(i + 1)].update(band_alpha=model.band[i][0].tolist(),
                                        band_beta=model.band[i][1].tolist())
    return {
        "format": FORMAT,
        "version": VERSION if model.band is not None else 1,
        # copies: a caller editing the document must not change what the reader accepts
        "units": {**_UNITS, **_BAND_UNITS} if model.band is not None else dict(_UNITS),
        "theta_range_rad": list(model.theta_range),
        "angle_scaling": {"center_rad": model.center, "scale_rad": model.scale},
        "passive": model.passive,
        "extrapolation": model.extrapolation,
        "chambers": chambers,
        "metadata": model.metadata,
    }


def spline_to_dict(model: SplineModel) -> dict[str, Any]:
    """The JSON document of a spline model (plain Python types)."""
    band = model.band
    return {
        "format": SPLINE_FORMAT,
        "version": SPLINE_VERSION if band is not None else 1,
        "units": dict(_SPLINE_BAND_UNITS if band is not None else _SPLINE_UNITS),
        "degree": DEGREE,
        "knots_theta_rad": model.knots_theta.tolist(),
        "knots_pressure_bar": model.knots_pressure.tolist(),
        "passive": model.passive,
        "extrapolation": model.extrapolation,
        "chambers": {str(i + 1): {"coefficients": model.coefficients[i].tolist(),
                                  **({"band": band[i].tolist()} if band is not None else {})}
                     for i in range(2)},
        "metadata": model.metadata,
    }


def dump_model(model: RECModel | SplineModel, path: Path) -> Path:
    """Write ``model`` to ``path`` as JSON; floats are written with full precision."""
    spline = isinstance(model, _MODEL_CLASSES[SPLINE_FORMAT])
    doc = spline_to_dict(model) if spline else model_to_dict(model)  # type: ignore[arg-type]
    where = f"{path}: cannot save the model"
    try:
        _check_tree(where, doc, "", 1)  # names the field of a string the reader refuses
        text = json.dumps(doc, indent=2, ensure_ascii=False, allow_nan=False)
        data = (text + "\n").encode("utf-8")
    except (TypeError, AttributeError, ValueError, RecursionError) as e:
        if isinstance(e, ModelFileError):
            raise
        raise ModelFileError(f"{where}: its metadata is not plain JSON text ({e})") from None
    # the reader's own checks on exactly these bytes, before anything is written: a file
    # recopt writes loads (the fields are the model's own; metadata is what can fail)
    _parse_bytes(data, where)
    try:
        write_bytes(path, data)
    except OSError as e:
        raise ModelFileError(f"{path}: cannot write the model file: {e.strerror or e}") from e
    return path


def load_model(path: Path) -> RECModel | SplineModel:
    """Read a model file of either family, checking its size, format, version and every
    field."""
    name = str(path)
    doc = _parse(path, name)
    if not isinstance(doc, dict):
        raise ModelFileError(f"{name}: expected a JSON object at the top level")
    if doc.get("format") == SPLINE_FORMAT:
        return _load_spline(doc, name)
    if doc.get("format") != FORMAT:
        raise ModelFileError(
            f"{name}: field 'format' is {_show(doc.get('format'))}, expected {FORMAT!r} or "
            f"{SPLINE_FORMAT!r}; this is not a recopt model file"
        )
    version = doc.get("version")
    if isinstance(version, bool) or not isinstance(version, int) or version not in VERSIONS:
        raise ModelFileError(
            f"{name}: model file version {_show(version)} is not supported by this recopt "
            f"(it reads versions {', '.join(map(str, VERSIONS))})"
        )
    unknown = sorted(set(doc) - set(_TOP_FIELDS))
    if unknown:
        raise ModelFileError(f"{name}: unknown field(s) {[k[:40] for k in unknown]}; a "
                             f"version-{version} model file has {list(_TOP_FIELDS)}")
    f = _Fields(name, doc)
    units = _units(name, f, {**_UNITS, **_BAND_UNITS} if version == 2 else _UNITS)
    for key in _PHYSICAL_UNITS:
        if units.get(key) != _UNITS[key]:
            raise ModelFileError(
                f"{name}: field 'units.{key}' is {_show(units.get(key))}, expected "
                f"{_UNITS[key]!r}: recopt model files are written in SI units (bar for "
                "pressure); convert the coefficients instead of relabelling them")
    lo, hi = f.numbers("theta_range_rad", length=2)
    scaling = _Fields(name, f.object("angle_scaling"), "angle_scaling.")
    scaling.only(("center_rad", "scale_rad"))
    center = scaling.number("center_rad")
    scale = scaling.number("scale_rad")
    passive = f.string("passive")
    extrapolation = f.string("extrapolation")
    chambers = _Fields(name, f.object("chambers"), "chambers.")
    chambers.only(("1", "2"))
    coef = {}
    band = {}
    for c in ("1", "2"):
        if c not in chambers.obj:
            raise ModelFileError(f"{name}: field 'chambers' has no chamber {c!r}")
        ch = _Fields(name, chambers.object(c), f"chambers.{c}.")
        if version == 1:
            ch.only(("alpha", "beta"))
        else:
            ch.only(("alpha", "beta", "band_alpha", "band_beta"))
            band[c] = (ch.numbers("band_alpha"), ch.numbers("band_beta"))
        coef[c] = (ch.numbers("alpha"), ch.numbers("beta"))
    metadata = _metadata(doc, name)
    model_class = _MODEL_CLASSES[FORMAT]
    try:
        return model_class(coef["1"][0], coef["2"][0], coef["1"][1], coef["2"][1], (lo, hi),
                           center=center, scale=scale, passive=passive,
                           extrapolation=extrapolation, metadata=metadata,
                           band=(band["1"][0], band["2"][0], band["1"][1], band["2"][1])
                           if band else None)
    except ModelError as e:
        raise ModelFileError(f"{name}: {e}") from e


def _load_spline(doc: dict[str, Any], name: str) -> SplineModel:
    version = doc.get("version")
    if (isinstance(version, bool) or not isinstance(version, int)
            or version not in SPLINE_VERSIONS):
        raise ModelFileError(
            f"{name}: spline model file version {_show(version)} is not supported by this "
            f"recopt (it reads versions {', '.join(map(str, SPLINE_VERSIONS))})")
    unknown = sorted(set(doc) - set(_SPLINE_FIELDS))
    if unknown:
        raise ModelFileError(f"{name}: unknown field(s) {[k[:40] for k in unknown]}; a "
                             f"spline model file has {list(_SPLINE_FIELDS)}")
    f = _Fields(name, doc)
    units = _units(name, f, _SPLINE_BAND_UNITS if version == 2 else _SPLINE_UNITS)
    for key in _PHYSICAL_UNITS:
        if units.get(key) != _SPLINE_UNITS[key]:
            raise ModelFileError(
                f"{name}: field 'units.{key}' is {_show(units.get(key))}, expected "
                f"{_SPLINE_UNITS[key]!r}: recopt model files are written in SI units (bar for "
                "pressure)")
    degree = f._get("degree")
    if degree != DEGREE or isinstance(degree, bool):
        raise ModelFileError(f"{name}: field 'degree' is {_show(degree)}; recopt's spline "
                             f"models are cubic (degree {DEGREE})")
    most = MAX_BASIS + DEGREE + 1
    tt = f.numbers("knots_theta_rad", most=most)
    tp = f.numbers("knots_pressure_bar", most=most)
    chambers = _Fields(name, f.object("chambers"), "chambers.")
    chambers.only(("1", "2"))
    coef: list[list[list[float]]] = []
    band: list[list[list[float]]] = []
    tables = ("coefficients", "band") if version == 2 else ("coefficients",)
    for c in ("1", "2"):
        if c not in chambers.obj:
            raise ModelFileError(f"{name}: field 'chambers' has no chamber {c!r}")
        ch = _Fields(name, chambers.object(c), f"chambers.{c}.")
        ch.only(tables)
        for table, out in zip(tables, (coef, band)):
            rows = ch._get(table)
            where = f"chambers.{c}.{table}"
            if not isinstance(rows, list) or not 0 < len(rows) <= MAX_BASIS:
                raise ModelFileError(f"{name}: field {where!r} must be a list of 1 to "
                                     f"{MAX_BASIS} rows")
            out.append([_Fields(name, {f"[{i}]": r}, where).numbers(f"[{i}]", most=MAX_BASIS)
                        for i, r in enumerate(rows)])
        if len(tables) == 2:  # the band on the coefficients' basis, named by its field
            shape = (len(coef[-1]), [len(r) for r in coef[-1]])
            if (len(band[-1]), [len(r) for r in band[-1]]) != shape:
                raise ModelFileError(
                    f"{name}: field 'chambers.{c}.band' must have the shape of "
                    f"'chambers.{c}.coefficients' ({len(coef[-1])} rows of "
                    f"{sorted(set(shape[1]))} numbers), got {len(band[-1])} rows of "
                    f"{sorted(set(len(r) for r in band[-1]))}")
    metadata = _metadata(doc, name)
    passive = f.string("passive")
    # the model refuses the same numbers; here its reasons name the file's fields
    try:
        checked_knot_vector(tt, f"field {_SPLINE_FILE_FIELDS.knots_theta!r}")
        checked_knot_vector(tp, f"field {_SPLINE_FILE_FIELDS.knots_pressure!r}")
    except ModelError as e:
        raise ModelFileError(f"{name}: {e}") from e
    problem = spline_bound_problem(tt, tp, coef, passive, _SPLINE_FILE_FIELDS)
    if problem is None and band:
        problem = band_bound_problem(tt, tp, coef, band, passive, _BAND_FILE_FIELDS)
    if problem is not None:
        raise ModelFileError(f"{name}: {problem}")
    model_class = _MODEL_CLASSES[SPLINE_FORMAT]
    try:
        return model_class(tt, tp, coef[0], coef[1], passive=passive,
                           extrapolation=f.string("extrapolation"), metadata=metadata,
                           band=band or None)
    except (ModelError, ValueError) as e:
        raise ModelFileError(f"{name}: {e}") from e


def _parse(path: Path, name: str) -> Any:
    """The JSON document of a model file, within the size, depth and number limits."""
    try:
        with path.open("rb") as fh:
            data = fh.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise ModelFileError(f"{name}: no such model file") from None
    except OSError as e:
        raise ModelFileError(f"{name}: cannot read the model file: {e}") from e
    return _parse_bytes(data, name)


def _parse_bytes(data: bytes, name: str) -> Any:
    """The JSON document in ``data``, within the size, depth, string and number limits."""
    if len(data) > MAX_FILE_BYTES:
        raise ModelFileError(f"{name}: larger than {MAX_FILE_BYTES} bytes; a model file is "
                             "a few KiB (is this a model file?)")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ModelFileError(f"{name}: not UTF-8 text (byte {data[e.start]:#04x} at offset "
                             f"{e.start}); model files are UTF-8 JSON") from None
    try:
        doc = json.loads(text, parse_constant=_reject_constant, parse_float=_finite_float,
                         parse_int=_bounded_int, object_pairs_hook=_unique_keys)
    except json.JSONDecodeError as e:
        raise ModelFileError(f"{name}: not valid JSON (line {e.lineno}, column {e.colno}: "
                             f"{e.msg})") from None
    except RecursionError:
        raise ModelFileError(f"{name}: JSON nested too deeply (the limit is {MAX_DEPTH} "
                             "levels)") from None
    except ValueError as e:
        raise ModelFileError(f"{name}: {e}") from None
    _check_tree(name, doc, "", 1)
    return doc


#: A UTF-16 surrogate left in a str: JSON's ``\ud800`` escape without its partner. Such a
#: string has no UTF-8 form, so a model holding one could never be saved.
_SURROGATE = re.compile(r"[\ud800-\udfff]")


def _check_tree(name: str, value: Any, where: str, depth: int) -> None:
    """The limits every part of a document obeys, wherever it sits: objects and lists
    nested at most MAX_DEPTH deep (the top level is 1), strings and keys of at most
    MAX_STRING_CHARS characters of valid Unicode, and lists of at most MAX_LIST_ITEMS
    items. The fields' own checks come after this one.

    A longer list outside the metadata is left to its field's check, which allows far
    fewer items (and names the field's own limit). A list of plain numbers or short ASCII
    strings is passed over in C (``map``); elsewhere a number costs one type test."""
    if isinstance(value, str):
        _check_string(name, value, where, "is a string")
        return
    if not isinstance(value, (dict, list)):
        return
    if depth > MAX_DEPTH:
        raise ModelFileError(f"{name}: field {where!r} is nested deeper than {MAX_DEPTH} "
                             "levels")
    if isinstance(value, list):
        if len(value) > MAX_LIST_ITEMS:
            if where == "metadata" or where.startswith(("metadata.", "metadata[")):
                raise ModelFileError(f"{name}: field {where!r} is a list of {len(value)} "
                                     f"items; at most {MAX_LIST_ITEMS} are allowed")
            return
        kinds = set(map(type, value))
        if kinds <= _NUMBERS or (kinds == {str} and _plain_strings(value)):
            return
        for i, v in enumerate(value):
            t = type(v)
            if t is dict or t is list or (t is str and not _plain_string(v)):
                _check_tree(name, v, f"{where}[{i}]", depth + 1)
        return
    for k, v in value.items():
        if not _plain_string(k):
            _check_string(name, k, where or "(top level)", "has a key")
        t = type(v)
        if t is dict or t is list or (t is str and not _plain_string(v)):
            _check_tree(name, v, f"{where}.{k}" if where else k, depth + 1)


#: JSON's scalars other than strings: nothing for the tree check to look at.
_NUMBERS = frozenset({int, float, bool, type(None)})


def _plain_string(text: str) -> bool:
    """Short enough and ASCII (so no surrogate): the common case, two O(1) tests."""
    return len(text) <= MAX_STRING_CHARS and text.isascii()


def _plain_strings(strings: Any) -> bool:
    """Every string short enough and ASCII (so without surrogates), checked in C."""
    return max(map(len, strings), default=0) <= MAX_STRING_CHARS and all(
        map(str.isascii, strings))


def _check_string(name: str, text: str, where: str, what: str) -> None:
    if len(text) > MAX_STRING_CHARS:
        raise ModelFileError(f"{name}: field {where!r} {what} of {len(text)} characters; at "
                             f"most {MAX_STRING_CHARS} are allowed")
    bad = None if text.isascii() else _SURROGATE.search(text)  # isascii: a flag, O(1)
    if bad:
        raise ModelFileError(
            f"{name}: field {where!r} {what} with an unpaired UTF-16 surrogate "
            f"({bad.group()!r} at character {bad.start()}); a model file's text must be "
            "valid Unicode (it could not be saved back as UTF-8)")


def saveable_text(text: str) -> str:
    """``text`` as a string a model file can hold: bytes a file name could not decode
    (``os.fsdecode``'s surrogate escapes, as in ``bad\\xff.csv``) written as ``\\xff``,
    any other unpaired surrogate as ``\\ud800``, and cut to MAX_STRING_CHARS characters.

    Parameters
    ----------
    text : str
        For example a torque map's source path.

    Returns
    -------
    str
        Valid Unicode of at most :data:`MAX_STRING_CHARS` characters.
    """
    try:
        text = text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
    except UnicodeEncodeError:  # a surrogate outside surrogateescape's U+DC80..U+DCFF
        text = text.encode("utf-8", "backslashreplace").decode("utf-8")
    return text if len(text) <= MAX_STRING_CHARS else text[:MAX_STRING_CHARS - 1] + "…"


def _units(name: str, f: _Fields, known: dict[str, str]) -> dict[str, Any]:
    """The ``units`` object: only the keys this format writes, each a string."""
    units = _Fields(name, f.object("units"), "units.")
    units.only(tuple(known))
    for key in units.obj:
        units.string(key)
    return units.obj


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object as a dict, refusing a key given twice (Python's json keeps the last
    copy, other readers the first: the file would mean different models to them)."""
    obj = dict(pairs)
    if len(obj) != len(pairs):
        seen = set()
        for key, _ in pairs:
            if key in seen:
                raise ValueError(f"key {_show(key)} appears twice in one JSON object; the "
                                 "keys of a model file must be unique")
            seen.add(key)
    return obj


#: The highest pressure a model file may say it was fitted to (bar): the fit's own limit.
PRESSURE_RANGE_LIMIT = 1000.0


def _metadata(doc: dict[str, Any], name: str) -> dict[str, Any]:
    """The free-form ``metadata`` object, with the one key recopt reads back checked:
    ``pressure_range_bar``, the pressures the model was fitted to (the allocator warns
    about a box beyond them), must be two numbers 0 ≤ lo ≤ hi ≤ 1,000 bar."""
    metadata = doc.get("metadata", {})
    if not isinstance(metadata, dict):
        raise ModelFileError(f"{name}: field 'metadata' must be an object")
    if "pressure_range_bar" in metadata:
        value = metadata["pressure_range_bar"]
        ok = (isinstance(value, list) and len(value) == 2
              and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
              and 0.0 <= value[0] <= value[1] <= PRESSURE_RANGE_LIMIT)
        if not ok:
            raise ModelFileError(
                f"{name}: field 'metadata.pressure_range_bar' is {_show(value)}; it must be "
                f"the fitted pressures [lowest, highest] in bar, 0 to {PRESSURE_RANGE_LIMIT:g}")
    return metadata


def _show(value: Any) -> str:
    """A value for an error message, shortened: a file may hold megabytes in one field."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


class _Fields:
    def __init__(self, file: str, obj: Any, prefix: str = "") -> None:
        if not isinstance(obj, dict):
            raise ModelFileError(f"{file}: field {prefix.rstrip('.')!r} must be an object")
        self.file, self.obj, self.prefix = file, obj, prefix

    def _get(self, key: str) -> Any:
        if key not in self.obj:
            raise ModelFileError(f"{self.file}: missing field {self.prefix + key!r}")
        return self.obj[key]

    def only(self, keys: tuple[str, ...]) -> None:
        """Reject fields other than ``keys``."""
        unknown = sorted(set(self.obj) - set(keys))
        if unknown:
            raise ModelFileError(
                f"{self.file}: field {self.prefix.rstrip('.')!r} has unknown field(s) "
                f"{[k[:40] for k in unknown]}; expected {list(keys)}")

    def number(self, key: str) -> float:
        v = self._get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ModelFileError(
                f"{self.file}: field {self.prefix + key!r} must be a finite number, got "
                f"{_show(v)}")
        return float(v)

    def numbers(self, key: str, length: int | None = None,
                most: int | None = None) -> list[float]:
        v = self._get(key)
        most = length or most or MAX_COEFFICIENTS
        ok = isinstance(v, list) and 0 < len(v) <= most and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
            for x in v)
        if not ok or (length is not None and len(v) != length):
            want = (f"{length} finite numbers" if length
                    else f"a list of 1 to {most} finite numbers")
            got = f"a list of {len(v)}" if isinstance(v, list) and len(v) > most else _show(v)
            raise ModelFileError(
                f"{self.file}: field {self.prefix + key!r} must be {want}, got {got}")
        return [float(x) for x in v]

    def string(self, key: str) -> str:
        v = self._get(key)
        if not isinstance(v, str):
            raise ModelFileError(f"{self.file}: field {self.prefix + key!r} must be a string, "
                                 f"got {_show(v)}")
        return v

    def object(self, key: str) -> dict[str, Any]:
        v = self._get(key)
        if not isinstance(v, dict):
            raise ModelFileError(f"{self.file}: field {self.prefix + key!r} must be an object")
        return v


def _reject_constant(token: str) -> float:
    raise ValueError(f"non-finite number {token} in the model file")


def _finite_float(token: str) -> float:
    v = float(token)
    if not math.isfinite(v):
        raise ValueError(f"number {_show(token)} overflows a float (only finite numbers are "
                         "allowed in a model file)")
    return v


def _bounded_int(token: str) -> int:
    if len(token.lstrip("-")) > MAX_INT_DIGITS:
        raise ValueError(f"integer of {len(token.lstrip('-'))} digits (at most "
                         f"{MAX_INT_DIGITS} are allowed in a model file)")
    return int(token)
