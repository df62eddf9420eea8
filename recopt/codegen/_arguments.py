"""The (model, settings) pair every entry point of the C export takes, given either as
two arguments or as one Allocator that carries both."""

from __future__ import annotations

import os
from typing import Any

from ..errors import ConfigurationError

__all__ = ["model_and_settings"]


def model_and_settings(model: Any, settings: Any) -> tuple[Any, Any]:
    """(model, settings) from either of them or an Allocator (which carries both).

    Parameters
    ----------
    model : ModelLike or Allocator
        The model, or an Allocator carrying its model and settings.
    settings : AllocatorSettings or None
        The allocator's settings; None (or a path, as ``export_c(allocator, "out/")``
        passes its directory there) when ``model`` is an Allocator.

    Returns
    -------
    (model, settings) : tuple

    Raises
    ------
    ConfigurationError
        If ``settings`` is missing and ``model`` is not an Allocator.
    """
    if settings is None or isinstance(settings, (str, os.PathLike)):
        if hasattr(model, "settings") and hasattr(model, "model"):  # an Allocator
            return model.model, model.settings
        raise ConfigurationError("export_c needs a model and the allocator's settings "
                                 "(export_c(model, alloc.settings, ...)) or an Allocator")
    return model, settings
