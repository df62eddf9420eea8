"""TorqueMap: the tidy table of single-chamber torque captures from a test rig."""

from __future__ import annotations

import csv
import io
import math
import os
import re
import unicodedata
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..errors import TorqueMapError

__all__ = ["MAX_COLUMNS", "MAX_CSV_BYTES", "MAX_FIELD_CHARS", "REQUIRED_COLUMNS", "SWEEPS",
           "CsvSchema", "HysteresisEstimate", "TorqueMap", "read_columns"]

#: Columns every torque-map CSV must have, in the order :meth:`TorqueMap.to_csv` writes them.
REQUIRED_COLUMNS: tuple[str, ...] = ("chamber", "theta_deg", "pressure_bar", "torque_nm")
#: Allowed values of the optional ``sweep`` column ("" means: no sweep given).
SWEEPS: tuple[str, ...] = ("up", "down")
_OPTIONAL = ("sweep",)
_NUMERIC = ("theta_deg", "pressure_bar", "torque_nm")
#: Largest torque-map CSV read, bytes (a rig's map is tens of KiB; 32 MiB is ≈ 800,000
#: captures). Reading costs at most 20 bytes of memory per byte of file, whatever the
#: content (measured ≤ 10 at the cap, docs/csv-format.md), and ≤ 2 s per 32 MiB for every
#: shape, quoted cells included (the C scanner; measured 0.3-1.2 s on a shared 2-core
#: machine); without a C compiler the numpy path takes up to ≈ 9 s (12 s quoted).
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
        trusted: bool = False,
    ) -> None:
        # trusted: from_csv's own fresh float64 arrays and object arrays of str (no copies,
        # so that reading costs a bounded number of bytes per byte of file)
        convert = _own_1d if trusted else _as_1d
        cols = {
            "chamber": convert(chamber, "chamber", where, dtype=float),
            "theta": convert(theta, "theta", where, dtype=float),
            "pressure": convert(pressure, "pressure", where, dtype=float),
            "torque": convert(torque, "torque", where, dtype=float),
        }
        n = cols["chamber"].size
        if n == 0:
            raise TorqueMapError(f"{where.name}: the torque map has no rows")
        sw = None if sweep is None else convert(sweep, "sweep", where, dtype=object)
        # kept as Python strings in object arrays: astype(str) would store every cell at
        # the longest cell's width (a 4,096-character cell made each of a column's cells
        # 16 KiB)
        ex = {k: (convert(v, k, where, dtype=object) if trusted else
                  _as_strings(_as_1d(v, k, where, dtype=object)))
              for k, v in (extra or {}).items()}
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
        np.maximum(cols["pressure"], 0.0, out=cols["pressure"])
        if sw is not None:
            sw = _sweeps(sw, where)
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
        numeric, texts, lines = read_columns(path, TORQUE_MAP_CSV)
        where = _Where(name, lines)
        extra = {h: v for h, v in texts.items() if h not in _OPTIONAL}
        theta = numeric["theta_deg"]
        np.deg2rad(theta, out=theta)
        tm = cls.__new__(cls)
        tm._init(numeric["chamber"], theta, numeric["pressure_bar"], numeric["torque_nm"],
                 texts.get("sweep"), extra, where, trusted=True)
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


# -- the CSV parser --------------------------------------------------------------------------
@dataclass(frozen=True)
class CsvSchema:
    """What the CSV parser reads a file as: a torque map, or another table of numbers
    under the same rules (UTF-8, :data:`MAX_CSV_BYTES`, :data:`MAX_FIELD_CHARS`,
    :data:`MAX_COLUMNS`, the number grammar, non-finite values refused, file, line,
    column and value in every error).

    Attributes
    ----------
    what : str
        What such a file is, for messages ("torque-map CSV").
    expected : str
        The header it needs, for the message of an empty file.
    numeric : callable
        ``numeric(header, name)``: the header checked (raising TorqueMapError naming
        ``name``, line 1), returns the numeric columns in the order they are returned;
        every other column is read as text.
    """

    what: str
    expected: str
    numeric: Callable[[list[str], str], tuple[str, ...]]


def read_columns(path: Path, schema: CsvSchema) -> tuple[
        dict[str, np.ndarray], dict[str, np.ndarray], np.ndarray]:
    """The columns of the CSV file ``path`` by ``schema``: (numeric column → float array,
    text column → object array of str, file line of each data row).

    Raises
    ------
    TorqueMapError
        Whatever makes the file unreadable by the schema, naming the file, the line, the
        column and the value.
    OSError
        If the file cannot be read.
    """
    name = str(path)
    data = _read_bytes(path, name, schema.what)
    start = len(_BOM) if data.startswith(_BOM) else 0
    if _NONBLANK.search(data, start) is None:
        raise TorqueMapError(f"{name}: the file is empty; expected a header line with "
                             f"{schema.expected}")
    # a file without quotes (every rig's) is parsed vectorised; quoting needs the csv
    # module's state machine, row by row
    parsed = _parse_fast(data, start, name, schema) if len(data) >= _FAST_BYTES else None
    if parsed is None:
        parse = _parse_plain if data.find(b'"', start) < 0 else _parse_quoted
        _, cols = parse(data, start, name, schema)
        del data
        parsed = cols.finish()
    else:
        del data
    return parsed

#: Bytes a block of the file is parsed in (extended to the end of its last line): the
#: parser's scratch memory is a few dozen times this, independent of the file's size.
_BLOCK_BYTES = 1 << 18
#: Numeric cells up to this many bytes are validated and converted by a vectorised automaton;
#: longer ones (rare: ≥ 33 bytes each, so few per byte of file) one by one.
_SHORT_CELL = 32
#: The csv module's own cell limit: past it, it stops with "field larger than field limit".
_CSV_FIELD_LIMIT = csv.field_size_limit()
#: Text cells of at most this many bytes share one string object per distinct value.
_POOLED_BYTES = 3
_EOL = re.compile(rb"\r\n|\r|\n")
_NONBLANK = re.compile(rb"[^ \t\r\n]")
_BOM = b"\xef\xbb\xbf"


def _byte_table(chars: bytes, value: int = 1, base: int = 0) -> np.ndarray:
    table = np.full(256, base, dtype=np.uint8)
    table[np.frombuffer(chars, np.uint8)] = value
    return table


_IS_BLANK = _byte_table(b" \t").astype(bool)
# byte classes of the number automaton: 0 digit, 1 sign, 2 point, 3 exponent mark, 4 other
_CLASS = _byte_table(b"0123456789", 0, base=4)
_CLASS[np.frombuffer(b"+-", np.uint8)] = 1
_CLASS[ord(".")] = 2
_CLASS[np.frombuffer(b"eE", np.uint8)] = 3
# the DFA of _NUMBER: states 0 start, 1 sign, 2 integer digits, 3 point after digits,
# 4 fraction digits, 5 leading point, 6 fraction digits after a leading point, 7 exponent
# mark, 8 exponent sign, 9 exponent digits, 10 dead; a padding byte (class 5) keeps the state
_DEAD = 10
_DFA = np.full((11, 6), _DEAD, dtype=np.int8)
for _state, _moves in {0: {0: 2, 1: 1, 2: 5}, 1: {0: 2, 2: 5}, 2: {0: 2, 2: 3, 3: 7},
                       3: {0: 4, 3: 7}, 4: {0: 4, 3: 7}, 5: {0: 6}, 6: {0: 6, 3: 7},
                       7: {0: 9, 1: 8}, 8: {0: 9}, 9: {0: 9}}.items():
    for _cls, _to in _moves.items():
        _DFA[_state, _cls] = _to
_DFA[:, 5] = np.arange(11)
_ACCEPT = np.zeros(11, bool)
_ACCEPT[[2, 3, 4, 6, 9]] = True
_MANTISSA = np.zeros(11, bool)
_MANTISSA[[2, 4, 6]] = True
_FRACTION = np.zeros(11, bool)
_FRACTION[[4, 6]] = True
# the automaton's tables indexed by state * 6 + class: the next state, and whether the byte
# is a mantissa digit, a fraction digit, an exponent digit, the exponent's sign
_NEXT = _DFA.astype(np.intp).ravel()
_IS_MANTISSA = ((np.arange(6) == 0)[None, :] & _MANTISSA[_DFA]).ravel()
_IS_FRACTION = ((np.arange(6) == 0)[None, :] & _FRACTION[_DFA]).ravel()
_IS_EXPONENT = ((np.arange(6) == 0)[None, :] & (_DFA == 9)).ravel()
_IS_EXP_SIGN = ((np.arange(6) == 1)[None, :] & (_DFA == 8)).ravel()
#: Exact powers of ten: an integer below 2⁵³ times or over one of them is correctly rounded
#: (Clinger's fast path), so it equals float() of the decimal text.
_POW10 = 10.0 ** np.arange(23)


def _numbers(u: np.ndarray, starts: np.ndarray,
             ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parse the cells ``u[starts[i]:ends[i]]`` (already stripped) by the number grammar.

    Returns
    -------
    values : ndarray
        float() of each valid cell, bit for bit.
    ok : ndarray of bool
        Whether each cell is a number (the grammar) and finite.
    """
    n = starts.size
    values = np.zeros(n)
    ok = np.ones(n, bool)
    lengths = ends - starts
    short = lengths <= _SHORT_CELL
    slow = np.flatnonzero(~short)
    idx = np.flatnonzero(short)
    if idx.size:
        s, length = starts[idx], lengths[idx]
        width = int(length.max())
        # s + j stays inside for every cell, and so does s itself (the sign byte read
        # below) for an empty cell at the very end
        padded = np.r_[u, np.zeros(max(width, 1), np.uint8)]
        state = np.zeros(idx.size, np.intp)
        mant = np.zeros(idx.size, np.int64)
        digits = np.zeros(idx.size, np.int64)
        frac = np.zeros(idx.size, np.int64)
        expo = np.zeros(idx.size, np.int64)
        eneg = np.zeros(idx.size, bool)
        for j in range(width):
            byte = padded[s + j]
            cls = np.where(j < length, _CLASS[byte], 5)
            move = state * 6 + cls
            state = _NEXT[move]
            d = byte.astype(np.int64) - 48
            m = _IS_MANTISSA[move]
            mant = np.where(m, mant * 10 + d, mant)
            digits += m & (mant > 0)  # significant digits: leading zeros add none
            frac += _IS_FRACTION[move]
            x = _IS_EXPONENT[move]
            if x.any():
                expo = np.where(x, np.minimum(expo * 10 + d, 10**6), expo)
            eneg |= _IS_EXP_SIGN[move] & (byte == 45)
        neg = padded[s] == 45
        good = _ACCEPT[state] & (length > 0)
        ok[idx] = good
        e10 = np.where(eneg, -expo, expo) - frac
        fast = good & (digits <= 15) & (np.abs(e10) <= 22)
        mf = mant.astype(float)
        power = _POW10[np.minimum(np.abs(e10), 22)]
        v = np.where(e10 >= 0, mf * power, mf / power)
        values[idx] = np.where(neg, -v, v)
        # the rest (many digits or a large exponent) by the C library's correctly rounded
        # strtod, all at once: the cells are valid numbers, joined by spaces
        rest = idx[good & ~fast]
        if rest.size:
            values[rest] = _strtod(u, starts[rest], ends[rest])
    for i in slow:
        cell = u[starts[i]:ends[i]].tobytes().decode("utf-8", "replace")
        ok[i] = bool(_NUMBER.match(cell))
        if ok[i]:
            values[i] = float(cell)
    ok &= np.isfinite(values)
    return values, ok


def _gather(u: np.ndarray, starts: np.ndarray, ends: np.ndarray, sep: int) -> np.ndarray:
    """The bytes u[starts[i]:ends[i]], each followed by the byte ``sep``, in one array."""
    lengths = ends - starts
    total = int(lengths.sum())
    offsets = np.cumsum(lengths + 1) - (lengths + 1)
    buf = np.full(total + lengths.size, sep, np.uint8)
    if total:
        within = np.arange(total) - np.repeat(np.cumsum(lengths) - lengths, lengths)
        buf[np.repeat(offsets, lengths) + within] = u[np.repeat(starts, lengths) + within]
    return buf[:-1] if buf.size else buf


def _strtod(u: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """float() of validated number cells, at C speed: joined by spaces, one strtod pass."""
    out = np.fromstring(_gather(u, starts, ends, 32).tobytes().decode("ascii"), sep=" ")
    if out.size != starts.size:  # validated cells always parse; stay exact regardless
        out = np.array([float(u[a:b].tobytes()) for a, b in zip(starts, ends)])
    return out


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

    def __init__(self, source: str | None,
                 lines: Sequence[int] | np.ndarray | None = None) -> None:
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


def cell_message(name: str, lines: np.ndarray, i: int, column: str, value: object,
                 problem: str) -> str:
    """The reader's message on one cell: ``name``, the file line and data row of row ``i``
    (0-based; ``lines`` the file line of each row), the column, the value and ``problem``.

    Parameters
    ----------
    name : str
        The file.
    lines : ndarray
        File line of each data row.
    i : int
        The row, 0-based.
    column : str
        The column as the file names it.
    value : object
        The value as the file wrote it.
    problem : str
        What is wrong with it ("is not finite").

    Returns
    -------
    str
    """
    return _Where(name, lines).cell(i, column, value, problem)


def _as_1d(values: ArrayLike, name: str, where: _Where, dtype: type) -> np.ndarray:
    try:
        arr: np.ndarray = np.array(values, dtype=dtype)
    except (TypeError, ValueError) as e:
        raise TorqueMapError(f"{where.name}: column {name!r} is not numeric: {e}") from None
    if arr.ndim != 1:
        raise TorqueMapError(f"{where.name}: column {name!r} must be 1-D, got shape {arr.shape}")
    return arr


def _own_1d(values: Any, name: str, where: _Where, dtype: type) -> np.ndarray:
    """from_csv's arrays as they are (already 1-D, of the dtype, owned by the map)."""
    return np.asarray(values)


def _as_strings(arr: np.ndarray) -> np.ndarray:
    out = np.empty(arr.size, dtype=object)
    out[:] = [v if type(v) is str else str(v) for v in arr.tolist()]
    return out


def _is_control(ch: str) -> bool:
    return unicodedata.category(ch) in ("Cc", "Cf")


def _sweeps(sw: np.ndarray, where: _Where) -> np.ndarray:
    """Normalised sweep values ("up", "down", ""): spaces and tabs stripped, lower case;
    control characters are refused (str.strip would eat them: "up\x1f" read as up)."""
    def norm(s: object) -> str:
        return "" if s is None else str(s).strip(_BLANKS).lower()

    values = sw.tolist()
    try:
        table = {v: norm(v) for v in set(values)}
        out = [table[v] for v in values]
    except TypeError:  # unhashable cells (a caller's objects): one by one
        out = [norm(v) for v in values]
    distinct = set(out)
    if not distinct <= {"", *SWEEPS}:
        wrong = {v for v in distinct if v not in ("", *SWEEPS)}
        i = next(i for i, v in enumerate(out) if v in wrong)
        raw = values[i]
        if isinstance(raw, str) and any(_is_control(ch) for ch in raw):
            ch = next(ch for ch in raw if _is_control(ch))
            raise TorqueMapError(where.cell(
                i, "sweep", raw.strip(_BLANKS),
                f"contains the control character U+{ord(ch):04X}; must be 'up', 'down' or "
                "empty (delete the character)"))
        shown = raw.strip(_BLANKS) if isinstance(raw, str) else raw  # as written, not lowered
        raise TorqueMapError(where.cell(i, "sweep", shown, "must be 'up', 'down' or empty"))
    arr = np.empty(len(out), dtype=object)
    arr[:] = out
    return arr


def _check_duplicates(
    chamber: np.ndarray,
    theta: np.ndarray,
    pressure: np.ndarray,
    torque: np.ndarray,
    sweep: np.ndarray | None,
    where: _Where,
) -> None:
    """Two captures of the same (chamber, θ, p, sweep) must agree; repeats are allowed.

    Vectorised: a stable sort groups equal keys with each group's first capture (in file
    order) first; the first row, in file order, that differs from its group's first is
    reported against it.
    """
    n = chamber.size
    if sweep is not None:
        codes = {"": 0, "up": 1, "down": 2}
        sweep_code = np.fromiter(map(codes.__getitem__, sweep), np.int8, n)
        keys: tuple[np.ndarray, ...] = (sweep_code, pressure, theta, chamber)
    else:
        keys = (pressure, theta, chamber)
    order = np.lexsort(keys)
    new_group = np.zeros(n, bool)
    new_group[0] = True
    for k in keys:
        sorted_k = k[order]
        new_group[1:] |= sorted_k[1:] != sorted_k[:-1]
        del sorted_k
    group_first = np.maximum.accumulate(np.where(new_group, np.arange(n), 0))
    t = torque[order]
    conflict = np.flatnonzero(t != t[group_first])
    del t
    if not conflict.size:
        return
    rows = order[conflict]
    first = int(np.argmin(rows))
    i, j = int(rows[first]), int(order[group_first[conflict[first]]])
    s = "" if sweep is None else str(sweep[i])
    raise TorqueMapError(
        f"{where.name}: {where.row(i)} conflicts with {where.row(j)}: same chamber "
        f"{int(chamber[i])}, angle {math.degrees(float(theta[i]))!r} deg, pressure "
        f"{float(pressure[i])!r} bar" + (f", sweep {s!r}" if s else "")
        + f" but torque {float(torque[i])!r} vs {float(torque[j])!r} N·m"
    )


class _Columns:
    """Per-column accumulators of the parsed data rows, block by block."""

    def __init__(self, header: list[str], name: str, numeric: tuple[str, ...]) -> None:
        self.header = header
        self.name = name
        self.numeric_names = numeric
        self.numeric_index = [header.index(c) for c in numeric]
        self.text_index = [j for j, h in enumerate(header) if h not in numeric]
        self.numbers: list[list[np.ndarray]] = [[] for _ in self.numeric_index]
        self.texts: dict[int, list[np.ndarray]] = {j: [] for j in self.text_index}
        # one string object for all equal short cells: a cell of 2 or 3 bytes of file would
        # otherwise cost a string object of ~52 bytes
        self.pool: dict[str, str] = {}
        self.lines: list[np.ndarray] = []
        self.n = 0
        # per numeric column: (data row, line, cell) of its first bad cell
        self.bad: dict[int, tuple[int, int, str]] = {}

    def add_numbers(self, k: int, values: np.ndarray, first_bad: int, line_of: np.ndarray,
                    cell: Any) -> None:
        if first_bad >= 0 and k not in self.bad:
            self.bad[k] = (self.n + first_bad, int(line_of[first_bad]), cell(first_bad))
        if not self.bad:
            self.numbers[k].append(values)

    def add_texts(self, j: int, cells: list[str], short: np.ndarray) -> None:
        if short.all():
            cells = list(map(self.pool.setdefault, cells, cells))
        elif short.any():
            pool = self.pool
            for i in np.flatnonzero(short).tolist():
                cells[i] = pool.setdefault(cells[i], cells[i])
        block = np.empty(len(cells), dtype=object)
        block[:] = cells
        self.texts[j].append(block)

    def finish(self) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], np.ndarray]:
        if self.n == 0:
            raise TorqueMapError(f"{self.name}: the file has a header but no data rows")
        lines = np.concatenate(self.lines)
        for k, col in enumerate(self.numeric_names):
            if k in self.bad:
                row, _, cell = self.bad[k]
                where = _Where(self.name, lines)
                problem = ("is not finite" if _NUMBER.match(cell) else
                           "is not a number (plain decimal or scientific notation such as "
                           "1.5, -2 or 3e-4)")
                raise TorqueMapError(where.cell(row, col, cell, problem))
        numeric = {}
        for k, col in enumerate(self.numeric_names):
            numeric[col] = np.concatenate(self.numbers[k])
            self.numbers[k] = []
        texts = {}
        for j in self.text_index:
            texts[self.header[j]] = np.concatenate(self.texts.pop(j))
        self.pool.clear()
        return numeric, texts, lines


def check_header_limits(header: list[str], name: str) -> None:
    """Refuse a header of more than :data:`MAX_COLUMNS` columns or with a column twice."""
    if len(header) > MAX_COLUMNS:
        raise TorqueMapError(f"{name}, line 1 (header): {len(header)} "
                             f"columns; at most {MAX_COLUMNS} are allowed")
    dupes = sorted({h for h in header if header.count(h) > 1})
    if dupes:
        raise TorqueMapError(f"{name}, line 1 (header): duplicate column(s) {dupes}")


def _torque_map_header(header: list[str], name: str) -> tuple[str, ...]:
    """A torque map's header: the required columns present (in the order of the checks
    before the parser took a schema: the column count, the required columns, the
    duplicates); its numeric columns."""
    if len(header) > MAX_COLUMNS:
        check_header_limits(header, name)
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise TorqueMapError(
            f"{name}, line 1 (header): missing required column(s) "
            f"{', '.join(repr(m) for m in missing)}; found {header}"
        )
    check_header_limits(header, name)
    return ("chamber", *_NUMERIC)


#: The torque-map CSV (:meth:`TorqueMap.from_csv`).
TORQUE_MAP_CSV = CsvSchema("torque-map CSV", f"columns {', '.join(REQUIRED_COLUMNS)}",
                           _torque_map_header)


def _long_cell(name: str, line: int, field: int, chars: int) -> TorqueMapError:
    if chars > _CSV_FIELD_LIMIT:
        return TorqueMapError(f"{name}, line {line}: a cell of more than {MAX_FIELD_CHARS} "
                              "characters (the limit)")
    return TorqueMapError(f"{name}, line {line}, field {field}: a cell of {chars} characters; "
                          f"at most {MAX_FIELD_CHARS} are allowed")


def _char_count(u: np.ndarray, a: int, b: int) -> int:
    """Characters of the UTF-8 bytes u[a:b] (bytes that do not continue a character)."""
    return int(np.count_nonzero((u[a:b] & 0xC0) != 0x80))


def _parse_plain(data: bytes, start: int, name: str,
                 schema: CsvSchema) -> tuple[list[str], _Columns]:
    """Parse a file without any '"' (no quoting: a cell is what lies between commas),
    vectorised over blocks of lines."""
    u = np.frombuffer(data, np.uint8)
    header, pos = _plain_header(data, start, name)
    cols = _Columns(header, name, schema.numeric(header, name))
    ncols = len(header)
    line0 = 1  # physical lines before the block
    while pos < len(data):
        end = pos + _BLOCK_BYTES
        m = _EOL.search(data, end) if end < len(data) else None
        end = m.end() if m else len(data)
        line0 = _plain_block(data, u, pos, end, line0, ncols, cols)
        pos = end
    return header, cols


def _plain_header(data: bytes, start: int, name: str) -> tuple[list[str], int]:
    """The header of a file without quotes, and where its data lines begin."""
    m = _EOL.search(data, start)
    head_end, pos = (m.start(), m.end()) if m else (len(data), len(data))
    raw = data[start:head_end].decode("utf-8").split(",") if head_end > start else []
    for j, cell in enumerate(raw):
        if len(cell) > MAX_FIELD_CHARS:
            raise _long_cell(name, 1, j + 1, len(cell))
    return [h.strip(_BLANKS) for h in raw], pos


def _quoted_header(data: bytes, start: int) -> tuple[list[str], int] | None:
    """The header of a file with quotes as the csv module reads it, and where its data
    lines begin; None where the csv module must judge it (a quote open at the line's end,
    malformed quoting, a cell over the limit)."""
    m = _EOL.search(data, start)
    pos = m.end() if m else len(data)
    try:
        rows = list(csv.reader(io.StringIO(data[start:pos].decode("utf-8"), newline=""),
                               strict=True))
    except csv.Error:
        return None
    if len(rows) != 1 or any(len(cell) > MAX_FIELD_CHARS for cell in rows[0]):
        return None
    return [h.strip(_BLANKS) for h in rows[0]], pos


def _plain_block(data: bytes, whole: np.ndarray, pos: int, end: int, line0: int, ncols: int,
                 cols: _Columns) -> int:
    """Parse the lines in data[pos:end] into cols; return the physical lines counted."""
    name = cols.name
    b = whole[pos:end]
    size = b.size
    is_cr, is_lf = b == 13, b == 10
    term = is_cr | is_lf
    term[1:] &= ~(is_lf[1:] & is_cr[:-1])  # the \n of \r\n ends no second line
    stops = np.flatnonzero(term)
    nxt = stops + 1 + ((b[stops] == 13) & np.r_[is_lf[1:], False][stops])
    begins = np.r_[0, nxt].astype(np.int64)[:stops.size]
    if nxt.size == 0 or nxt[-1] < size:  # a last line without a terminator
        begins = np.r_[begins, nxt[-1] if nxt.size else 0]
        stops = np.r_[stops, size]
    line_no = line0 + 1 + np.arange(stops.size)
    filled = stops > begins
    commas = np.flatnonzero(b == 44)
    count = np.searchsorted(commas, stops) - np.searchsorted(commas, begins)
    # cells: between a line's start or a comma and the next comma or the line's end
    fb, fs = begins[filled], stops[filled]
    sep_mask = term | (b == 44)
    seps = np.flatnonzero(sep_mask)
    if stops.size and stops[-1] == size:
        seps = np.r_[seps, size]
    after = seps[:-1] + 1
    after += (b[seps[:-1]] == 13) & np.r_[is_lf[1:], False][seps[:-1]]
    cell_start = np.r_[0, after].astype(np.int64)
    cell_stop = seps
    ends_line = np.r_[term, True][seps]
    line_of = np.cumsum(ends_line) - ends_line  # the physical line (in the block) of a cell
    keep = filled[line_of]
    cell_start, cell_stop = cell_start[keep], cell_stop[keep]
    cell_line = (np.cumsum(filled) - 1)[line_of[keep]]  # index among filled lines
    first_cell = np.searchsorted(cell_line, np.arange(fb.size))
    problem = np.full(fb.size, 3, np.int8)  # 0 long cell, 1 field count, 2 all empty
    long_cells = np.flatnonzero(cell_stop - cell_start > MAX_FIELD_CHARS)
    chars: dict[int, tuple[int, int]] = {}
    for c in long_cells:
        n_chars = _char_count(b, int(cell_start[c]), int(cell_stop[c]))
        if n_chars > MAX_FIELD_CHARS:
            chars.setdefault(int(cell_line[c]), (int(c - first_cell[cell_line[c]]) + 1, n_chars))
    if chars:
        problem[list(chars)] = 0
    problem[(problem == 3) & (count[filled] != ncols - 1)] = 1
    blank = _IS_BLANK[b] | (b == 44) | term
    cum = np.r_[0, np.cumsum(~blank, dtype=np.int64)]
    problem[(problem == 3) & (cum[fs] - cum[fb] == 0)] = 2
    bad = np.flatnonzero(problem < 3)
    rows_before = cols.n
    if bad.size:
        i = int(bad[0])
        line = int(line_no[filled][i])
        row = rows_before + i + 1
        if problem[i] == 0:
            field, n_chars = chars[i]
            raise _long_cell(name, line, field, n_chars)
        if problem[i] == 1:
            raise TorqueMapError(f"{name}, line {line} (data row {row}): has "
                                 f"{int(count[filled][i]) + 1} fields, the header has {ncols}")
        raise TorqueMapError(f"{name}, line {line} (data row {row}): every field is empty; "
                             "delete the row or fill it in")
    n = fb.size
    lines = line_no[filled].astype(np.int32)
    cell_start = cell_start.reshape(n, ncols)
    cell_stop = cell_stop.reshape(n, ncols)
    if np.any(_IS_BLANK[b]):  # strip spaces and tabs from both ends of each cell
        idx = np.arange(size + 1)
        keep = np.r_[~_IS_BLANK[b], True]
        first_kept = np.minimum.accumulate(np.where(keep, idx, size)[::-1])[::-1]
        last_kept = np.maximum.accumulate(np.where(keep, idx, -1))
        cell_start = np.minimum(first_kept[cell_start], cell_stop)
        # the last kept byte before the cell's end, + 1; a cell ending at byte 0 (an empty
        # first cell) has none, and must not take the separator after it
        before_end = np.where(cell_stop > 0, last_kept[np.maximum(cell_stop - 1, 0)] + 1, 0)
        cell_stop = np.maximum(before_end, cell_start)
        cell_stop = np.where(cell_stop > cell_start, cell_stop, cell_start)
    ni = cols.numeric_index
    s_num, e_num = cell_start[:, ni].T.ravel(), cell_stop[:, ni].T.ravel()
    values, ok = _numbers(b, s_num, e_num)  # all numeric columns at once, column after column
    for k in range(len(ni)):
        part = slice(k * n, (k + 1) * n)
        s, e = s_num[part], e_num[part]
        bad = np.flatnonzero(~ok[part])
        cols.add_numbers(k, values[part], int(bad[0]) if bad.size else -1, lines,
                         lambda i, s=s, e=e: b[s[i]:e[i]].tobytes().decode("utf-8"))
    if cols.text_index:
        # the text cells, each ended by a newline (which no cell here holds), in file order:
        # one decode and one split for the whole block
        ti = cols.text_index
        starts, stops = cell_start[:, ti].ravel(), cell_stop[:, ti].ravel()
        marks = np.zeros(size + 2, np.int8)
        marks[starts] += 1
        marks[stops] -= 1
        chosen = np.cumsum(marks, dtype=np.int8).astype(bool)
        chosen[stops] = True
        copy = np.r_[b, np.uint8(10)]
        copy[stops] = 10
        flat = copy[chosen[:-1]].tobytes().decode("utf-8").split("\n")
        del copy, chosen, marks
        short = (stops - starts <= _POOLED_BYTES).reshape(n, len(ti))
        for k, j in enumerate(ti):
            cols.add_texts(j, flat[k:-1:len(ti)], short[:, k])
        del flat
    cols.lines.append(lines)
    cols.n += n
    return int(line_no[-1]) if line_no.size else line0


def _parse_quoted(data: bytes, start: int, name: str,
                  schema: CsvSchema) -> tuple[list[str], _Columns]:
    """Parse a file with '"' by the csv module, a block of rows at a time."""
    def lines() -> Iterator[str]:
        pos = start
        while pos < len(data):
            end = pos + _BLOCK_BYTES
            m = _EOL.search(data, end) if end < len(data) else None
            end = m.end() if m else len(data)
            yield from io.StringIO(data[pos:end].decode("utf-8"), newline="")
            pos = end

    reader = csv.reader(lines(), strict=True)
    rows = _records(reader, name)
    try:
        _, header = next(rows)
    except StopIteration:
        header = []
    header = [h.strip(_BLANKS) for h in header]
    cols = _Columns(header, name, schema.numeric(header, name))
    ncols = len(header)
    chunk: list[list[str]] = []
    chunk_lines: list[int] = []
    for line_no, row in rows:
        if not row:
            continue
        if len(row) != ncols:
            raise TorqueMapError(
                f"{name}, line {line_no} (data row {cols.n + len(chunk) + 1}): has {len(row)} "
                f"fields, the header has {ncols}")
        cells = [cell.strip(_BLANKS) for cell in row]
        if not any(cells):
            raise TorqueMapError(
                f"{name}, line {line_no} (data row {cols.n + len(chunk) + 1}): every field is "
                "empty; delete the row or fill it in")
        chunk.append(cells)
        chunk_lines.append(line_no)
        if len(chunk) >= 8192:
            _quoted_chunk(chunk, chunk_lines, cols)
            chunk, chunk_lines = [], []
    if chunk:
        _quoted_chunk(chunk, chunk_lines, cols)
    return header, cols


def _quoted_chunk(chunk: list[list[str]], chunk_lines: list[int], cols: _Columns) -> None:
    columns = list(zip(*chunk))
    lines = np.array(chunk_lines, np.int32)
    for k, j in enumerate(cols.numeric_index):
        cells = columns[j]
        text = "\n".join(cells)
        u = np.frombuffer(text.encode("utf-8"), np.uint8)
        lengths = np.fromiter(map(len, cells if text.isascii() else
                                  (c.encode("utf-8") for c in cells)), np.int64, len(cells))
        starts = np.cumsum(lengths + 1) - (lengths + 1)
        values, ok = _numbers(u, starts, starts + lengths)
        bad = np.flatnonzero(~ok)
        cols.add_numbers(k, values, int(bad[0]) if bad.size else -1, lines,
                         lambda i, cells=cells: cells[i])
    for j in cols.text_index:
        texts = list(columns[j])
        # characters, not bytes: a 3-character cell is at most 12 bytes, pooling it is cheap
        cols.add_texts(j, texts, np.fromiter(map(len, texts), np.int64, len(texts))
                       <= _POOLED_BYTES)
    cols.lines.append(lines)
    cols.n += len(chunk)



# -- the compiled scanner (large files) ------------------------------------------------------
#: Files of at least this many bytes are scanned by the C scanner (:mod:`._csv_scan`, built
#: once per machine and cached); smaller ones by the numpy path above, which needs no
#: compiler, so that a first build never makes a small file slow. Both read one grammar to
#: the same values; the scanner vouches only for files it accepts whole, anything else (an
#: error, quoting it does not handle) is parsed again by the numpy path or the csv module,
#: whose results and errors are the reader's.
_FAST_BYTES = 1 << 20
#: The automaton's next-state table as the scanner reads it (state * 6 + byte class).
_DFA_C = np.ascontiguousarray(_DFA, np.int8)


def _parse_fast(data: bytes, start: int, name: str, schema: CsvSchema) -> tuple[
        dict[str, np.ndarray], dict[str, np.ndarray], np.ndarray] | None:
    """The columns of a file by the C scanner, or None where the reference parsers must
    judge it (they then give the reader's result or error)."""
    from ._csv_scan import scanner

    scan = scanner()
    if scan is None:
        return None
    quoted = data.find(b'"', start) >= 0
    if quoted:
        found = _quoted_header(data, start)
        if found is None:
            return None
        header, pos = found
    else:
        header, pos = _plain_header(data, start, name)
    numeric = schema.numeric(header, name)
    text_names = [h for h in header if h not in numeric]
    kinds = np.array([numeric.index(h) if h in numeric else -1 - text_names.index(h)
                      for h in header], np.int64)
    # rows: at most one a line and one per ncols - 1 commas (the arrays below are sized
    # by this; pages never written are never resident)
    ends = data.count(b"\n", pos) + data.count(b"\r", pos) - data.count(b"\r\n", pos)
    ends += not data.endswith((b"\n", b"\r"))  # a last line without a terminator
    maxrows = min(ends, data.count(b",", pos) // (len(header) - 1) + 1)
    size = len(data) - pos + 1
    u = np.frombuffer(data, np.uint8)
    nums = np.empty((len(numeric), maxrows))
    lines = np.empty(maxrows, np.int32)
    ids = np.empty((maxrows, len(text_names)), np.int32)
    texts = np.empty(size, np.uint8)
    pool = np.empty(size, np.uint8)
    # a number strtod converts has ≥ 16 digits or a power of ten past 22 ("1e23"): ≥ 4
    # bytes and a separator
    slow_cap = size // 5 + 1
    slow = np.empty((slow_cap, 3), np.int64)
    counts = np.zeros(5, np.int64)
    status = scan(u.ctypes.data, u.size, pos, 1, kinds.ctypes.data, kinds.size,
                  len(text_names), maxrows, int(quoted), _CLASS.ctypes.data,
                  _DFA_C.ctypes.data, _ACCEPT.ctypes.data, _MANTISSA.ctypes.data,
                  _FRACTION.ctypes.data, _POW10.ctypes.data, MAX_FIELD_CHARS,
                  nums.ctypes.data, lines.ctypes.data, ids.ctypes.data, texts.ctypes.data,
                  pool.ctypes.data, slow.ctypes.data, slow_cap, size, counts.ctypes.data)
    n, tlen, plen, nslow, _ = (int(c) for c in counts)
    if status != 0 or n == 0:
        return None
    if nslow:
        s = slow[:nslow]
        values = _strtod(u, s[:, 0], s[:, 1])
        if not np.isfinite(values).all():
            return None
        nums.ravel()[s[:, 2]] = values
    del slow
    columns = {col: nums[k, :n].copy() if n < maxrows else nums[k]
               for k, col in enumerate(numeric)}
    del nums
    strings: dict[str, np.ndarray] = {}
    if text_names:
        shared = _split_cells(pool[:plen])
        del pool
        n_shared = shared.size
        n_own = int(np.count_nonzero(texts[:tlen] == 10))
        cells = np.empty(n_shared + n_own, dtype=object)
        cells[:n_shared] = shared
        del shared
        _split_cells(texts[:tlen], cells[n_shared:])
        del texts
        for t, h in enumerate(text_names):
            idx = ids[:n, t].astype(np.intp)
            own_cell = idx < 0
            idx[own_cell] = n_shared - 1 - idx[own_cell]  # -m: the m-th own cell
            strings[h] = cells[idx]
        del cells
    return columns, strings, lines[:n].copy() if n < maxrows else lines


#: Bytes of cell text decoded at a time: a whole column's text as one str (4 bytes a
#: character for emoji) and a list of all its cells would double the peak for a moment.
_DECODE_BYTES = 1 << 20


def _split_cells(buf: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """The newline-terminated UTF-8 cells in ``buf`` as str objects, in order, decoded a
    block of whole cells at a time into ``out`` (or a new object array)."""
    ends = np.flatnonzero(buf == 10)
    if out is None:
        out = np.empty(ends.size, dtype=object)
    data = buf.tobytes()
    start = i = 0
    while i < ends.size:
        j = int(np.searchsorted(ends, start + _DECODE_BYTES, side="right"))
        j = max(j, i + 1)  # at least one cell, however long
        stop = int(ends[j - 1])
        out[i:j] = data[start:stop].decode("utf-8").split("\n")
        start, i = stop + 1, j
    return out


def _read_bytes(path: Path, name: str, what: str = "torque-map CSV") -> bytes:
    """The file's bytes, checked to be UTF-8 text (a byte-order mark is allowed) of at most
    MAX_CSV_BYTES; ``what`` the file is, for the messages."""
    with path.open("rb") as fh:
        data = fh.read(MAX_CSV_BYTES + 1)
    if len(data) > MAX_CSV_BYTES:
        raise TorqueMapError(f"{name}: larger than {MAX_CSV_BYTES} bytes, the limit for a "
                             f"{what}")
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise TorqueMapError(f"{name}: the file is UTF-16 (it starts with a UTF-16 byte-order "
                             "mark); save it as UTF-8")
    nul = data.find(b"\x00")
    if nul >= 0:
        line = _line_and_byte(data, nul)[0]
        raise TorqueMapError(f"{name}, line {line}: the file contains NUL bytes (UTF-16 "
                             f"without a byte-order mark, or not a text file); a {what} "
                             "is UTF-8 text")
    # validated a block at a time (decoding it whole would hold up to 4 bytes per byte);
    # a block ends before an ASCII byte, which is never inside a character
    pos = 0
    while pos < len(data):
        m = _ASCII.search(data, pos + _BLOCK_BYTES)
        end = m.start() if m else len(data)
        try:
            str(data[pos:end], "utf-8")
        except UnicodeDecodeError as e:
            _utf8_error(data, name, pos + e.start)
        pos = end
    return data


_ASCII = re.compile(rb"[\x00-\x7f]")


def _line_and_byte(data: bytes, at: int) -> tuple[int, int]:
    """The line (1-based, with \\r\\n, \\r or \\n ending a line, as the parsers count
    them) and the byte within it of ``data[at]``."""
    line = data.count(b"\r", 0, at) + data.count(b"\n", 0, at) - data.count(b"\r\n", 0, at)
    start = max(data.rfind(b"\r", 0, at), data.rfind(b"\n", 0, at)) + 1
    return line + 1, at - start + 1


def _utf8_error(data: bytes, name: str, at: int) -> None:
    line, column = _line_and_byte(data, at)
    raise TorqueMapError(
        f"{name}, line {line}, byte {column} of the line: byte {data[at]:#04x} is "
        "not valid UTF-8 (the file is probably Latin-1 or Windows-1252); save it as "
        "UTF-8") from None
