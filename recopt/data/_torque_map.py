"""TorqueMap: the tidy table of single-chamber torque captures from a test rig."""

from __future__ import annotations

import csv
import io
import math
import os
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..errors import TorqueMapError

__all__ = ["MAX_COLUMNS", "MAX_CSV_BYTES", "MAX_FIELD_CHARS", "REQUIRED_COLUMNS", "SWEEPS",
           "HysteresisEstimate", "TorqueMap"]

#: Columns every torque-map CSV must have, in the order :meth:`TorqueMap.to_csv` writes them.
REQUIRED_COLUMNS: tuple[str, ...] = ("chamber", "theta_deg", "pressure_bar", "torque_nm")
#: Allowed values of the optional ``sweep`` column ("" means: no sweep given).
SWEEPS: tuple[str, ...] = ("up", "down")
_OPTIONAL = ("sweep",)
_NUMERIC = ("theta_deg", "pressure_bar", "torque_nm")
#: Largest torque-map CSV read, bytes (a rig's map is tens of KiB; 32 MiB is ≈ 800,000
#: captures). Reading one costs ≈ 1 s and ≈ 20 bytes of memory per byte of file at most.
MAX_CSV_BYTES = 32 << 20
#: A measured gauge pressure down to this (bar) is a vented chamber read with sensor noise
#: and counts as 0 bar; below it a pressure is refused as negative.
PRESSURE_NOISE_FLOOR = -0.05
#: Longest cell, characters.
MAX_FIELD_CHARS = 4096
#: Most columns in the header.
MAX_COLUMNS = 256
#: The number grammar of a CSV cell: plain decimal or scientific notation, ASCII only.
#: What Python's float() accepts beyond it ("1_000", "inf", "nan", full-width digits,
#: surrounding control characters) is refused with the value shown.
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\Z")
#: What a cell is stripped of: spaces and tabs only (str.strip would also eat control
#: characters and turn "\x1f1.17" into 1.17).
_BLANKS = " \t"


@dataclass(frozen=True)
class HysteresisEstimate:
    """Friction hysteresis estimated from the difference of down and up sweeps.

    ``half_width`` is half the gap between the two sweeps, expressed as joint torque
    (N·m): for chamber 2 ``(down − up)/2`` of its reading, for chamber 1 the same with the
    reading's sign undone. For a Coulomb-like friction it estimates the friction torque.

    Attributes
    ----------
    chamber : ndarray of int
        Chamber of each estimate (1 or 2).
    theta : ndarray
        Joint angle in rad.
    pressure : ndarray
        Chamber pressure in bar.
    half_width : ndarray
        Hysteresis half-width in N·m.
    """

    chamber: np.ndarray
    theta: np.ndarray
    pressure: np.ndarray
    half_width: np.ndarray

    def by_angle(self, chamber: int) -> tuple[np.ndarray, np.ndarray]:
        """Mean half-width over pressure for each angle of one chamber.

        Returns
        -------
        theta : ndarray
            Distinct angles in rad, ascending.
        half_width : ndarray
            Mean hysteresis half-width at each angle in N·m.
        """
        sel = self.chamber == chamber
        thetas, inverse = np.unique(self.theta[sel], return_inverse=True)
        sums = np.bincount(inverse, weights=self.half_width[sel], minlength=thetas.size)
        counts = np.bincount(inverse, minlength=thetas.size)
        return thetas, sums / counts


class TorqueMap:
    """Single-chamber torque captures of an REC actuator, one row per capture.

    Each row is the joint torque the rig measured with only ``chamber`` pressurised and the
    other chamber vented, in that chamber's working direction (chamber 2 drives θ up and
    reads the joint torque; chamber 1 reads the negated joint torque). Every chamber's
    map therefore also holds the passive torque of the whole actuator's material.

    Parameters
    ----------
    chamber : array_like of int
        Chamber number of each row, 1 or 2.
    theta : array_like
        Joint angle in rad.
    pressure : array_like
        Chamber pressure in bar (gauge), ≥ 0.
    torque : array_like
        Measured torque in N·m, in the chamber's working direction.
    sweep : array_like of str, optional
        ``"up"`` (increasing angle), ``"down"`` or ``""`` per row; None for no sweeps.
    extra : mapping of str to array_like, optional
        Further columns, kept as strings and written back by :meth:`to_csv`.
    source : str, optional
        Where the data came from (a file name); used in error messages.

    Raises
    ------
    TorqueMapError
        For any malformed row; the message names the row (1-based data row), the column and
        the value.
    """

    chamber: np.ndarray
    theta: np.ndarray
    pressure: np.ndarray
    torque: np.ndarray
    sweep: np.ndarray | None
    extra: Mapping[str, np.ndarray]
    source: str | None

    def __init__(
        self,
        chamber: ArrayLike,
        theta: ArrayLike,
        pressure: ArrayLike,
        torque: ArrayLike,
        sweep: ArrayLike | None = None,
        extra: Mapping[str, ArrayLike] | None = None,
        source: str | None = None,
    ) -> None:
        self._init(chamber, theta, pressure, torque, sweep, extra, _Where(source))

    def _init(
        self,
        chamber: ArrayLike,
        theta: ArrayLike,
        pressure: ArrayLike,
        torque: ArrayLike,
        sweep: ArrayLike | None,
        extra: Mapping[str, ArrayLike] | None,
        where: _Where,
    ) -> None:
        cols = {
            "chamber": _as_1d(chamber, "chamber", where, dtype=float),
            "theta": _as_1d(theta, "theta", where, dtype=float),
            "pressure": _as_1d(pressure, "pressure", where, dtype=float),
            "torque": _as_1d(torque, "torque", where, dtype=float),
        }
        n = cols["chamber"].size
        if n == 0:
            raise TorqueMapError(f"{where.name}: the torque map has no rows")
        sw = None if sweep is None else _as_1d(sweep, "sweep", where, dtype=object)
        ex = {k: _as_1d(v, k, where, dtype=object).astype(str) for k, v in (extra or {}).items()}
        for name, arr in [*cols.items(), ("sweep", sw), *ex.items()]:
            if arr is not None and arr.size != n:
                raise TorqueMapError(
                    f"{where.name}: column {name!r} has {arr.size} rows, 'chamber' has {n}"
                )
        for name in ("chamber", "theta", "pressure", "torque"):
            bad = np.flatnonzero(~np.isfinite(cols[name]))
            if bad.size:
                raise TorqueMapError(where.cell(bad[0], name, cols[name][bad[0]], "is not finite"))
        bad = np.flatnonzero((cols["chamber"] != 1) & (cols["chamber"] != 2))
        if bad.size:
            raise TorqueMapError(
                where.cell(bad[0], "chamber", cols["chamber"][bad[0]], "must be 1 or 2")
            )
        bad = np.flatnonzero(cols["pressure"] < PRESSURE_NOISE_FLOOR)
        if bad.size:
            raise TorqueMapError(
                where.cell(bad[0], "pressure", cols["pressure"][bad[0]],
                           f"is negative (bar gauge; a measured vented chamber may read down to "
                           f"{PRESSURE_NOISE_FLOOR:g} bar)"))
        # a vented chamber's measured pressure, read with sensor noise: 0 bar
        cols["pressure"] = np.maximum(cols["pressure"], 0.0)
        if sw is not None:
            sw = np.array(["" if s is None else str(s).strip().lower() for s in sw], dtype=object)
            bad = np.flatnonzero(~np.isin(sw, ("", *SWEEPS)))
            if bad.size:
                raise TorqueMapError(
                    where.cell(bad[0], "sweep", sw[bad[0]], "must be 'up', 'down' or empty")
                )
        chamber_int = cols["chamber"].astype(np.int64)
        for c in (1, 2):
            if not np.any(chamber_int == c):
                raise TorqueMapError(
                    f"{where.name}: chamber {c} has no rows; a torque map needs both chambers"
                )
        _check_duplicates(chamber_int, cols["theta"], cols["pressure"], cols["torque"], sw, where)
        for name, arr in (
            ("chamber", chamber_int),
            ("theta", cols["theta"]),
            ("pressure", cols["pressure"]),
            ("torque", cols["torque"]),
        ):
            arr.setflags(write=False)
            setattr(self, name, arr)
        self.sweep = sw
        self.extra = ex
        self.source = where.source

    # -- size and parts ------------------------------------------------------------------
    def __len__(self) -> int:
        return int(self.chamber.size)

    def __repr__(self) -> str:
        sweeps = "none" if self.sweep is None else "/".join(sorted(set(self.sweep) - {""}))
        return (
            f"TorqueMap({len(self)} rows, chambers 1: {int(np.sum(self.chamber == 1))}, "
            f"2: {int(np.sum(self.chamber == 2))}, sweeps: {sweeps or 'none'}, "
            f"source={self.source!r})"
        )

    @property
    def has_sweeps(self) -> bool:
        """True if both up and down sweeps are present."""
        return self.sweep is not None and {"up", "down"} <= set(self.sweep)

    @property
    def theta_range(self) -> tuple[float, float]:
        """Smallest and largest measured angle in rad (both chambers)."""
        lo = max(float(self.theta[self.chamber == c].min()) for c in (1, 2))
        hi = min(float(self.theta[self.chamber == c].max()) for c in (1, 2))
        return (lo, hi)

    def rows(self, chamber: int) -> np.ndarray:
        """Indices of the rows of one chamber."""
        if chamber not in (1, 2):
            raise TorqueMapError(f"chamber must be 1 or 2, got {chamber!r}")
        return np.flatnonzero(self.chamber == chamber)

    def distinct(self, chamber: int) -> tuple[np.ndarray, np.ndarray]:
        """Distinct angles (rad) and pressures (bar) measured for one chamber, ascending."""
        idx = self.rows(chamber)
        return np.unique(self.theta[idx]), np.unique(self.pressure[idx])

    # -- sweep averaging and hysteresis --------------------------------------------------
    def averaged(self) -> TorqueMap:
        """Average all captures of the same (chamber, θ, p) over sweeps (seed §2.1).

        Averaging an up and a down sweep cancels a direction-dependent friction torque.
        Points measured in one sweep only keep that value. The result has no sweep column
        and drops the extra columns (they describe single captures).
        """
        keys = np.stack([self.chamber.astype(float), self.theta, self.pressure], axis=1)
        uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
        inverse = inverse.ravel()
        sums = np.bincount(inverse, weights=self.torque, minlength=len(uniq))
        counts = np.bincount(inverse, minlength=len(uniq))
        return TorqueMap(uniq[:, 0], uniq[:, 1], uniq[:, 2], sums / counts, source=self.source)

    def hysteresis(self) -> HysteresisEstimate:
        """Half the gap between down and up sweeps at each point measured in both.

        Raises
        ------
        TorqueMapError
            If the map does not have both an up and a down sweep.
        """
        if not self.has_sweeps:
            raise TorqueMapError(
                f"{_Where(self.source).name}: a hysteresis estimate needs both 'up' and 'down' "
                "sweeps in the 'sweep' column"
            )
        parts = {}
        for s in SWEEPS:
            sel = np.asarray(self.sweep) == s
            sub = TorqueMap(
                self.chamber[sel], self.theta[sel], self.pressure[sel], self.torque[sel]
            ).averaged()
            parts[s] = {
                (int(c), t, p): q
                for c, t, p, q in zip(sub.chamber, sub.theta, sub.pressure, sub.torque)
            }
        common = sorted(set(parts["up"]) & set(parts["down"]))
        c = np.array([k[0] for k in common], dtype=np.int64)
        sign = np.where(c == 2, 1.0, -1.0)
        gap = np.array([parts["down"][k] - parts["up"][k] for k in common])
        return HysteresisEstimate(
            chamber=c,
            theta=np.array([k[1] for k in common]),
            pressure=np.array([k[2] for k in common]),
            half_width=0.5 * sign * gap,
        )

    # -- CSV -----------------------------------------------------------------------------
    @classmethod
    def from_csv(cls, path: str | os.PathLike[str]) -> TorqueMap:
        """Read a torque map from a CSV file of the recopt schema.

        Columns ``chamber`` (1 or 2), ``theta_deg``, ``pressure_bar``, ``torque_nm``
        (N·m, in the chamber's working direction) and optionally ``sweep`` (``up`` or
        ``down``). Other columns are kept. Errors name the file, the file line (the header
        is line 1) with the 1-based data row, the column and the value.

        Raises
        ------
        TorqueMapError
            If the file is empty, has only a header, lacks a required column or has a
            malformed row.
        FileNotFoundError
            If there is no such file.
        """
        path = Path(path)
        name = str(path)
        text = _read_text(path, name)
        if not text.strip(_BLANKS + "\r\n"):
            raise TorqueMapError(f"{name}: the file is empty; expected a header line with "
                                 f"columns {', '.join(REQUIRED_COLUMNS)}")
        reader = csv.reader(io.StringIO(text, newline=""), strict=True)
        rows = _records(reader, name)
        header_line, header = next(rows)
        header = [h.strip(_BLANKS) for h in header]
        if len(header) > MAX_COLUMNS:
            raise TorqueMapError(f"{name}, line {header_line} (header): {len(header)} "
                                 f"columns; at most {MAX_COLUMNS} are allowed")
        missing = [c for c in REQUIRED_COLUMNS if c not in header]
        if missing:
            raise TorqueMapError(
                f"{name}, line {header_line} (header): missing required column(s) "
                f"{', '.join(repr(m) for m in missing)}; found {header}"
            )
        dupes = sorted({h for h in header if header.count(h) > 1})
        if dupes:
            raise TorqueMapError(f"{name}, line {header_line} (header): duplicate column(s) "
                                 f"{dupes}")
        records: list[list[str]] = []
        lines: list[int] = []
        for line_no, row in rows:
            if not row:
                continue  # a blank line carries no data
            if len(row) != len(header):
                raise TorqueMapError(
                    f"{name}, line {line_no} (data row {len(records) + 1}): has {len(row)} "
                    f"fields, the header has {len(header)}"
                )
            cells = [cell.strip(_BLANKS) for cell in row]
            if not any(cells):
                raise TorqueMapError(
                    f"{name}, line {line_no} (data row {len(records) + 1}): every field is "
                    "empty; delete the row or fill it in")
            records.append(cells)
            lines.append(line_no)
        if not records:
            raise TorqueMapError(f"{name}: the file has a header but no data rows")
        where = _Where(name, lines)
        columns = {h: [r[j] for r in records] for j, h in enumerate(header)}
        numeric = {}
        for col in ("chamber", *_NUMERIC):
            values = np.empty(len(records))
            for i, cell in enumerate(columns[col]):
                if not _NUMBER.match(cell):
                    raise TorqueMapError(where.cell(
                        i, col, cell, "is not a number (plain decimal or scientific "
                        "notation such as 1.5, -2 or 3e-4)"))
                values[i] = float(cell)
                if not math.isfinite(values[i]):
                    raise TorqueMapError(where.cell(i, col, cell, "is not finite"))
            numeric[col] = values
        extra = {h: np.array(v, dtype=object) for h, v in columns.items()
                 if h not in REQUIRED_COLUMNS and h not in _OPTIONAL}
        sweep = np.array(columns["sweep"], dtype=object) if "sweep" in columns else None
        tm = cls.__new__(cls)
        tm._init(
            numeric["chamber"],
            np.deg2rad(numeric["theta_deg"]),
            numeric["pressure_bar"],
            numeric["torque_nm"],
            sweep,
            extra,
            where,
        )
        return tm

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write the map as CSV (``theta_deg`` in degrees, full float precision).

        Returns
        -------
        pathlib.Path
            The path written.
        """
        path = Path(path)
        header = list(REQUIRED_COLUMNS)
        if self.sweep is not None:
            header.append("sweep")
        header.extend(self.extra)
        theta_deg = np.rad2deg(self.theta)
        from .._atomic import atomic_open  # a failed write leaves an existing file as it was

        with atomic_open(path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for i in range(len(self)):
                row = [str(int(self.chamber[i])), repr(float(theta_deg[i])),
                       repr(float(self.pressure[i])), repr(float(self.torque[i]))]
                if self.sweep is not None:
                    row.append(str(self.sweep[i]))
                row.extend(str(v[i]) for v in self.extra.values())
                w.writerow(row)
        return path


def _read_text(path: Path, name: str) -> str:
    """The file's text: UTF-8 (a byte-order mark is allowed), at most MAX_CSV_BYTES."""
    with path.open("rb") as fh:
        data = fh.read(MAX_CSV_BYTES + 1)
    if len(data) > MAX_CSV_BYTES:
        raise TorqueMapError(f"{name}: larger than {MAX_CSV_BYTES} bytes, the limit for a "
                             "torque-map CSV")
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise TorqueMapError(f"{name}: the file is UTF-16 (it starts with a UTF-16 byte-order "
                             "mark); save it as UTF-8")
    nul = data.find(b"\x00")
    if nul >= 0:
        line = data.count(b"\n", 0, nul) + 1
        raise TorqueMapError(f"{name}, line {line}: the file contains NUL bytes (UTF-16 "
                             "without a byte-order mark, or not a text file); a torque map "
                             "is UTF-8 text")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        column = e.start - (data.rfind(b"\n", 0, e.start) + 1) + 1
        raise TorqueMapError(
            f"{name}, line {line}, byte {column} of the line: byte {data[e.start]:#04x} is "
            "not valid UTF-8 (the file is probably Latin-1 or Windows-1252); save it as "
            "UTF-8") from None


def _records(reader: Any, name: str) -> Iterator[tuple[int, list[str]]]:
    """(first line, cells) of each CSV record; quoting anomalies are errors naming lines."""
    last = 0  # the physical line the previous record ended on
    while True:
        try:
            row = next(reader)
        except StopIteration:
            return
        except csv.Error as e:
            if "field limit" in str(e):
                raise TorqueMapError(f"{name}, line {last + 1}: a cell of more than "
                                     f"{MAX_FIELD_CHARS} characters (the limit)") from None
            raise TorqueMapError(
                f"{name}, line {last + 1}: malformed CSV ({e}); a quote opened on this line "
                f"is not closed where it should be (a stray '\"' in a cell?)") from None
        first, last = last + 1, reader.line_num
        for j, cell in enumerate(row):
            if "\n" in cell or "\r" in cell:
                raise TorqueMapError(
                    f"{name}, lines {first}-{last}, field {j + 1}: a quoted cell spans "
                    f"{last - first + 1} lines; torque-map cells must be on one line (a "
                    "stray '\"' opens a quote that swallows the following rows)")
            if len(cell) > MAX_FIELD_CHARS:
                raise TorqueMapError(f"{name}, line {first}, field {j + 1}: a cell of "
                                     f"{len(cell)} characters; at most {MAX_FIELD_CHARS} "
                                     "are allowed")
        yield first, row


class _Where:
    """Formats error locations: the file (or 'torque map'), the row and, for CSV, the line.

    Arrays are named by their API names and units (``theta`` in rad); CSV files by their
    column names and units (``theta_deg`` in deg), so a message shows the value as the
    user wrote it.
    """

    _CSV_NAMES: ClassVar[dict[str, str]] = {
        "theta": "theta_deg", "pressure": "pressure_bar", "torque": "torque_nm"
    }

    def __init__(self, source: str | None, lines: Sequence[int] | None = None) -> None:
        self.source = source
        self.name = source or "torque map"
        self.lines = lines

    def row(self, i: int) -> str:
        if self.lines is None:
            return f"data row {i + 1}"
        return f"line {self.lines[i]} (data row {i + 1})"

    def cell(self, i: int, column: str, value: object, problem: str) -> str:
        if self.lines is not None:
            if column == "theta" and isinstance(value, float):
                value = float(np.rad2deg(value))
            column = self._CSV_NAMES.get(column, column)
        if isinstance(value, np.generic):
            value = value.item()
        return f"{self.name}, {self.row(i)}, column {column!r}: value {value!r} {problem}"


def _as_1d(values: ArrayLike, name: str, where: _Where, dtype: type) -> np.ndarray:
    try:
        arr: np.ndarray = np.array(values, dtype=dtype)
    except (TypeError, ValueError) as e:
        raise TorqueMapError(f"{where.name}: column {name!r} is not numeric: {e}") from None
    if arr.ndim != 1:
        raise TorqueMapError(f"{where.name}: column {name!r} must be 1-D, got shape {arr.shape}")
    return arr


def _check_duplicates(
    chamber: np.ndarray,
    theta: np.ndarray,
    pressure: np.ndarray,
    torque: np.ndarray,
    sweep: np.ndarray | None,
    where: _Where,
) -> None:
    """Two captures of the same (chamber, θ, p, sweep) must agree; repeats are allowed."""
    seen: dict[tuple[int, float, float, str], int] = {}
    sw = sweep if sweep is not None else [""] * chamber.size
    for i, key in enumerate(zip(chamber.tolist(), theta.tolist(), pressure.tolist(), sw)):
        j = seen.setdefault(key, i)
        if j != i and torque[j] != torque[i]:
            raise TorqueMapError(
                f"{where.name}: {where.row(i)} conflicts with {where.row(j)}: same chamber "
                f"{key[0]}, angle {math.degrees(key[1])!r} deg, pressure {key[2]!r} bar"
                + (f", sweep {key[3]!r}" if key[3] else "")
                + f" but torque {float(torque[i])!r} vs {float(torque[j])!r} N·m"
            )
