"""The registry of allocation methods: one module each, imported only when used."""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from ..errors import BackendUnavailableError, ConfigurationError

__all__ = ["METHODS", "MethodInfo", "load_method", "methods_for"]


@dataclass(frozen=True)
class MethodInfo:
    """Where a method lives and what it needs."""

    module: str
    description: str
    extra: str | None = None  # pip extra that provides the backend
    backend: str | None = None  # the import the backend needs
    families: tuple[str, ...] = ("linear",)  # the model families (pressure_model) it allocates


METHODS: dict[str, MethodInfo] = {
    "exact": MethodInfo("recopt.allocation.methods.exact",
                        "closed-form box QP, numba-compiled (default)"),
    "osqp": MethodInfo("recopt.allocation.methods.osqp",
                       "OSQP, set up once, every call from the same state", "osqp", "osqp"),
    "cvxpy": MethodInfo("recopt.allocation.methods.cvxpy", "cvxpy DPP problem (Clarabel)",
                        "cvxpy", "cvxpy"),
    "casadi": MethodInfo("recopt.allocation.methods.casadi", "CasADi qpsol with qpOASES",
                         None, "casadi"),
    "nonlinear": MethodInfo("recopt.allocation.methods.nonlinear",
                            "Gauss–Newton with the exact box QP as its step, from a start "
                            "grid; for models nonlinear in pressure (their default)",
                            families=("spline",)),
    "ipopt": MethodInfo("recopt.allocation.methods.ipopt",
                        "CasADi nlpsol with IPOPT on the model's own functions (reference "
                        "for nonlinear models)", None, "casadi", families=("spline",)),
    "compiled": MethodInfo("recopt.allocation.methods.compiled",
                           "the exported C allocator via ctypes (needs a C compiler)",
                           families=("linear", "spline")),
    "inverse": MethodInfo("recopt.allocation.methods.inverse",
                          "seed Eq. 13, p = E⁻¹(d − r), unclipped (baseline)"),
    "inverse_clip": MethodInfo("recopt.allocation.methods.inverse",
                               "seed Eq. 13, then clipped to the box (baseline)"),
    "delta_pressure": MethodInfo("recopt.allocation.methods.delta_pressure",
                                 "seed Eq. 2, p₁,₂ = p₀ ± Δp (baseline)"),
    "lookup": MethodInfo("recopt.allocation.methods.lookup",
                         "torque-only inversion of the measured maps, seed Eq. 3 (baseline)"),
}


def methods_for(family: str) -> list[str]:
    """The methods that allocate models of ``family`` (a ``pressure_model``), in order.

    Parameters
    ----------
    family : {"linear", "spline"}
        The model family.
    """
    return [name for name, info in METHODS.items() if family in info.families]


def _listing() -> str:
    return "; ".join(f"{name} ({info.description})" for name, info in METHODS.items())


def load_method(name: str):  # type: ignore[no-untyped-def]
    """Import the module of method ``name`` and return it.

    Raises
    ------
    ConfigurationError
        For an unknown method; the message lists the known ones.
    BackendUnavailableError
        If the method's backend is not installed; the message names the pip extra.
    """
    info = METHODS.get(name)
    if info is None:
        raise ConfigurationError(f"unknown allocation method {name!r}; known methods: "
                                 f"{_listing()}")
    if info.backend is not None:
        try:
            importlib.import_module(info.backend)
        except ImportError as e:
            hint = (f"pip install 'recopt[{info.extra}]'" if info.extra
                    else f"pip install {info.backend}")
            raise BackendUnavailableError(
                f"allocation method {name!r} needs the {info.backend!r} package, which is not "
                f"installed ({e}); install it with: {hint}. Methods that need nothing more: "
                + ", ".join(n for n, i in METHODS.items() if i.backend is None)
            ) from e
    return importlib.import_module(info.module)
