"""The exception and warning hierarchy of recopt.

Every error recopt raises on purpose is a :class:`RecoptError`. Each subclass also inherits
the builtin exception a caller would naturally catch (``ValueError``, ``ImportError``), so
``except ValueError`` keeps working for code that does not know recopt.
"""

from __future__ import annotations

__all__ = [
    "ArgumentTypeError",
    "BackendUnavailableError",
    "CacheWarning",
    "ConfigurationError",
    "DemandFileError",
    "ExtrapolationWarning",
    "FitWarning",
    "InvalidDemandError",
    "ModelError",
    "ModelFileError",
    "OutOfRangeError",
    "RecoptError",
    "RecoptWarning",
    "TorqueMapError",
]


class RecoptError(Exception):
    """Base class of every error raised by recopt."""


class TorqueMapError(RecoptError, ValueError):
    """A torque map (CSV file or arrays) is malformed or unfit for the requested use."""


class ModelError(RecoptError, ValueError):
    """A model cannot be built or evaluated as asked."""


class ModelFileError(ModelError):
    """A model file is missing, of another format version, or has malformed fields."""


class OutOfRangeError(ModelError):
    """A model was evaluated outside its valid angle range with ``extrapolation="raise"``."""


class ConfigurationError(RecoptError, ValueError):
    """A setting (allocator bounds, weights, rig protocol, ...) is invalid."""


class BackendUnavailableError(RecoptError, ImportError):
    """An optional solver backend is not installed; the message names the pip extra."""


class RecoptWarning(UserWarning):
    """Base class of every warning issued by recopt."""


class CacheWarning(RecoptWarning):
    """The cache of compiled code is not the user's own (another user owns or can write a
    folder or file of it), so nothing is loaded from it and a private temporary cache is
    used for the process. The message names the folder or file and why."""


class ExtrapolationWarning(RecoptWarning):
    """A model was evaluated outside its valid angle range with ``extrapolation="warn"``."""


class InvalidDemandError(RecoptError, ValueError):
    """An allocation input is NaN, infinite or absurd and ``on_invalid="raise"`` was set."""


class DemandFileError(RecoptError, ValueError):
    """A demand-trajectory CSV file is malformed (the message names the file, line,
    column and value)."""


class FitWarning(RecoptWarning):
    """A fit succeeded but its data or result look wrong: a low R², outliers, a suspected
    unit mistake or an ill-conditioned design. The message names the chamber and the
    evidence."""


class ArgumentTypeError(RecoptError, TypeError):
    """An argument that is not a number has the wrong type (e.g. ``out=`` of
    ``allocate_batch`` that is not an AllocationBatch); the message names the argument and
    what it must be."""
