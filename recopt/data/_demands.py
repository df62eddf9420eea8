"""A demand trajectory: the torque/stiffness demands a CSV file asks the allocator for
(``recopt allocate MODEL --demands FILE``), read by the torque-map reader's parser under
the same rules (:class:`~._torque_map.CsvSchema`)."""

from __future__ import annotations

import difflib
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DemandFileError, TorqueMapError
from ._torque_map import CsvSchema, cell_message, check_header_limits, read_columns

__all__ = ["DEMAND_COLUMNS", "MAX_DEMANDS", "DemandTrajectory", "read_demands"]

#: The columns of a demand file: per quantity, the column names it may be given by (one of
#: each, exactly), with the factor to SI.
DEMAND_COLUMNS: dict[str, dict[str, float]] = {
    "angle": {"theta_deg": math.pi / 180.0, "theta_rad": 1.0},
    "torque": {"torque_nm": 1.0},
    "stiffness": {"stiffness_nm_per_rad": 1.0, "stiffness_nm_per_deg": 180.0 / math.pi},
}
#: Most demands in one file (the file is also bounded by ``MAX_CSV_BYTES``).
MAX_DEMANDS = 1_000_000


@dataclass(frozen=True)
class DemandTrajectory:
    """Demands read from a CSV file, in SI units, in the file's order.

    Attributes
    ----------
    theta : ndarray
        Joint angle of each demand, rad.
    torque : ndarray
        Demanded torque, N·m.
    stiffness : ndarray
        Demanded stiffness, N·m/rad.
    columns : dict
        Quantity ("angle", "torque", "stiffness") → the column the file gave it in.
    written : dict
        Column → its values as the file wrote them (its unit).
    lines : ndarray
        The file line of each demand (the header is line 1).
    source : str
        The file's name, for messages.
    """

    theta: np.ndarray
    torque: np.ndarray
    stiffness: np.ndarray
    columns: dict[str, str]
    written: dict[str, np.ndarray]
    lines: np.ndarray
    source: str

    def __len__(self) -> int:
        return int(self.theta.size)

    def where(self, i: int, quantity: str, problem: str) -> str:
        """A message on demand ``i``'s ``quantity`` ("angle", "torque", "stiffness"): the
        file, its line and data row, the column and the value as written, and ``problem``.

        Parameters
        ----------
        i : int
            0-based index of the demand.
        quantity : str
            Which of its values.
        problem : str
            What is wrong with it.

        Returns
        -------
        str
        """
        column = self.columns[quantity]
        return cell_message(self.source, self.lines, i, column,
                            float(self.written[column][i]), problem)


def _demand_header(header: list[str], name: str) -> tuple[str, ...]:
    """A demand file's header: one column of each quantity, nothing else; its columns."""
    check_header_limits(header, name)
    known = [c for names in DEMAND_COLUMNS.values() for c in names]
    for h in header:
        if h not in known:
            close = difflib.get_close_matches(h, known, n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise TorqueMapError(f"{name}, line 1 (header): unknown column {h!r}{hint}; a "
                                 f"demand file has the columns {_expected()}")
    for quantity, names in DEMAND_COLUMNS.items():
        given = [c for c in names if c in header]
        if not given:
            raise TorqueMapError(f"{name}, line 1 (header): no {quantity} column (one of "
                                 f"{' or '.join(map(repr, names))}); found {header}")
        if len(given) > 1:
            raise TorqueMapError(f"{name}, line 1 (header): the {quantity} is given twice, "
                                 f"as {' and '.join(map(repr, given))}; keep one")
    return tuple(header)


def _expected() -> str:
    return ", ".join(" or ".join(names) for names in DEMAND_COLUMNS.values())


DEMANDS_CSV = CsvSchema("demand CSV", f"the columns {_expected()}", _demand_header)


def read_demands(path: str | os.PathLike[str]) -> DemandTrajectory:
    """Read a demand trajectory from a CSV file.

    Columns (in any order, nothing else): ``theta_deg`` or ``theta_rad``, ``torque_nm``,
    ``stiffness_nm_per_rad`` or ``stiffness_nm_per_deg``; one row per demand. Read by the
    torque-map reader's parser: UTF-8, at most ``MAX_CSV_BYTES`` bytes and
    :data:`MAX_DEMANDS` rows, numbers in plain decimal or scientific notation, finite.

    Parameters
    ----------
    path : path
        The CSV file.

    Returns
    -------
    DemandTrajectory
        In SI units (rad, N·m, N·m/rad).

    Raises
    ------
    DemandFileError
        If the file is empty, has an unknown, missing or duplicate column, a malformed,
        non-numeric or non-finite cell, or too many rows; the message names the file,
        line, column and value.
    OSError
        If the file cannot be read.
    """
    path = Path(path)
    name = str(path)
    try:
        numeric, _, lines = read_columns(path, DEMANDS_CSV)
    except TorqueMapError as e:
        raise DemandFileError(str(e)) from None
    n = int(lines.size)
    if n > MAX_DEMANDS:
        raise DemandFileError(f"{name}: {n:,} demands; at most {MAX_DEMANDS:,} are allowed "
                              "in one file (split the trajectory)")
    columns, values = {}, {}
    for quantity, names in DEMAND_COLUMNS.items():
        column = next(c for c in names if c in numeric)
        columns[quantity] = column
        with np.errstate(over="ignore"):
            values[quantity] = numeric[column] * names[column]
        bad = np.flatnonzero(~np.isfinite(values[quantity]))
        if bad.size:  # finite as written, beyond a float in SI (1e308 N·m/deg)
            raise DemandFileError(cell_message(
                name, lines, int(bad[0]), column, float(numeric[column][bad[0]]),
                f"is too large to convert to {'rad' if quantity == 'angle' else 'N·m/rad'}"))
    return DemandTrajectory(values["angle"], values["torque"], values["stiffness"], columns,
                            numeric, lines, name)
