"""The argparse types of the commands' values: checked numbers and output paths.

Each raises :class:`argparse.ArgumentTypeError`, which argparse reports as a wrong argument
naming the option (exit status 2).
"""

from __future__ import annotations

import argparse
import functools
import math
from collections.abc import Callable
from pathlib import Path

from .outputs import IS_A_FOLDER, NOT_A_FOLDER, nearest_existing

__all__ = ["figure_path", "finite_float", "knot_counts", "nonnegative_int", "output_dir",
           "output_file", "positive_int", "time_scale"]


def nonnegative_int(text: str) -> int:
    """A whole number >= 0 (a seed)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {value}")
    return value


def positive_int(text: str) -> int:
    """A whole number >= 1 (a count of demands)."""
    value = nonnegative_int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {value}")
    return value


def knot_counts(text: str) -> tuple[int, int]:
    """Two whole numbers >= 0, ``NT,NP``: a spline's interior knots in angle and pressure."""
    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected two whole numbers NT,NP (interior knots "
                                         f"in angle and in pressure, e.g. 8,6), got {text!r}")
    try:
        return nonnegative_int(parts[0].strip()), nonnegative_int(parts[1].strip())
    except argparse.ArgumentTypeError as e:
        raise argparse.ArgumentTypeError(f"{e} in {text!r} (NT,NP: interior knots in angle "
                                         "and in pressure)") from None


def finite_float(text: str) -> float:
    """A finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def time_scale(text: str) -> float:
    """A fraction in (0, 1]."""
    value = finite_float(text)
    if not 0 < value <= 1:
        raise argparse.ArgumentTypeError(f"expected a fraction in (0, 1], got {text!r}")
    return value


def figure_path(text: str) -> str:
    """A figure file name whose extension matplotlib can write."""
    from matplotlib.backend_bases import FigureCanvasBase

    formats = FigureCanvasBase.get_supported_filetypes()
    ext = Path(text).suffix.lower().lstrip(".")
    if ext not in formats:
        raise argparse.ArgumentTypeError(
            f"cannot write a figure as {text!r}: the extension must be one of "
            f"{', '.join(sorted(formats))}")
    _check_output_file(text)
    return text


def output_file(text: str) -> str:
    """A file to write: not a folder, in an existing folder."""
    _check_output_file(text)
    return text


def output_dir(text: str) -> str:
    """A folder to write into: it, or its nearest existing parent, is a folder."""
    _check_output_dir(text)
    return text


def _checked_path(check: Callable[[str], None]) -> Callable[[str], None]:
    """``check`` with a path the system cannot look at (too long, a loop of links) refused
    as a wrong argument, not left to escape as an OSError from argparse."""

    @functools.wraps(check)
    def checked(text: str) -> None:
        try:
            check(text)
        except OSError as e:
            raise argparse.ArgumentTypeError(
                f"cannot use the path {_shown_path(text)}: {e.strerror or e}") from None

    return checked


def _shown_path(text: str) -> str:
    return repr(text) if len(text) <= 80 else repr(text[:77] + "...")


@_checked_path
def _check_output_file(text: str) -> None:
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(IS_A_FOLDER.format(repr(text)))
    parent = path.parent
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"cannot write {text!r}: {str(parent)!r} is not an "
                                         "existing folder")


@_checked_path
def _check_output_dir(text: str) -> None:
    existing = nearest_existing(Path(text))
    if existing.exists() and not existing.is_dir():
        raise argparse.ArgumentTypeError(NOT_A_FOLDER.format(repr(text), repr(str(existing))))
