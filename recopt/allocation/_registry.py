"""The registry of allocation methods: one module each, imported only when used."""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from ..errors import BackendUnavailableError, ConfigurationError

__all__ = ["METHODS", "MethodInfo", "load_method", "methods_for", "methods_where",
           "qp_backends"]


@dataclass(frozen=True)
class MethodInfo:
    """Where a method lives, what it needs and what it can do: the one statement of a
    method's capabilities, from which every list in the code, the docs, the benchmark and
    the tests is derived.

    Attributes
    ----------
    module : str
        The module with its ``OPTIONS`` and ``build``.
    description : str
        One line for listings.
    extra : str, optional
        The pip extra that provides its backend.
    backend : str, optional
        The import its backend needs.
    families : tuple of str
        The model families (``pressure_model``) it allocates.
    priorities : tuple
        The ``priority`` settings it solves (None: the weighted problem).
    concurrent : bool
        Whether calls from several threads run in parallel (False: a lock of the Allocator
        serialises them around one solver object).
    compiled_batch : bool
        Whether ``allocate_batch`` runs as compiled code (numba or C) rather than as a
        Python loop over the demands.
    exportable : bool
        Whether :func:`recopt.generate_c` exports an allocator of this method.
    needs : tuple of str
        Options it requires beyond the model (one of them), e.g. ``("torque_map",
        "lookup")``.
    slow : bool
        Milliseconds a call: benchmarks time fewer calls of it.
    """

    module: str
    description: str
    extra: str | None = None
    backend: str | None = None
    families: tuple[str, ...] = ("linear",)
    priorities: tuple[str | None, ...] = (None,)
    concurrent: bool = True
    compiled_batch: bool = True
    exportable: bool = False
    needs: tuple[str, ...] = ()
    slow: bool = False


_ALL_PRIORITIES = (None, "torque", "stiffness")

METHODS: dict[str, MethodInfo] = {
    "exact": MethodInfo("recopt.allocation.methods.exact",
                        "closed-form box QP, numba-compiled (default)",
                        priorities=_ALL_PRIORITIES, exportable=True),
    "osqp": MethodInfo("recopt.allocation.methods.osqp",
                       "OSQP, set up once, every call from the same state", "osqp", "osqp",
                       concurrent=False, compiled_batch=False),
    "cvxpy": MethodInfo("recopt.allocation.methods.cvxpy", "cvxpy DPP problem (Clarabel)",
                        "cvxpy", "cvxpy", concurrent=False, compiled_batch=False, slow=True),
    "casadi": MethodInfo("recopt.allocation.methods.casadi", "CasADi qpsol with qpOASES",
                         None, "casadi", concurrent=False, compiled_batch=False),
    "daqp": MethodInfo("recopt.allocation.methods.daqp",
                       "DAQP dual active-set, one workspace, every call from a cold start",
                       "daqp", "daqp", concurrent=False, compiled_batch=False),
    "quadprog": MethodInfo("recopt.allocation.methods.quadprog",
                           "quadprog (Goldfarb–Idnani dual active-set), stateless", "quadprog",
                           "quadprog", concurrent=False, compiled_batch=False),
    "proxsuite": MethodInfo("recopt.allocation.methods.proxsuite",
                            "ProxQP (proxsuite, dense), initialised once", "proxsuite",
                            "proxsuite", concurrent=False, compiled_batch=False),
    "nonlinear": MethodInfo("recopt.allocation.methods.nonlinear",
                            "the certified global optimum: Gauss–Newton from a start grid, "
                            "then branch and bound; for models nonlinear in pressure (their "
                            "default)",
                            families=("spline",), priorities=_ALL_PRIORITIES,
                            exportable=True),
    "ipopt": MethodInfo("recopt.allocation.methods.ipopt",
                        "CasADi nlpsol with IPOPT on the model's own functions (reference "
                        "for nonlinear models)", None, "casadi", families=("spline",),
                        concurrent=False, compiled_batch=False, slow=True),
    "compiled": MethodInfo("recopt.allocation.methods.compiled",
                           "the exported C allocator via ctypes (needs a C compiler)",
                           families=("linear", "spline"), priorities=_ALL_PRIORITIES,
                           exportable=True),
    "inverse": MethodInfo("recopt.allocation.methods.inverse",
                          "seed Eq. 13, p = E⁻¹(d − r), unclipped (baseline)"),
    "inverse_clip": MethodInfo("recopt.allocation.methods.inverse",
                               "seed Eq. 13, then clipped to the box (baseline)"),
    "delta_pressure": MethodInfo("recopt.allocation.methods.delta_pressure",
                                 "seed Eq. 2, p₁,₂ = p₀ ± Δp (baseline)"),
    "lookup": MethodInfo("recopt.allocation.methods.lookup",
                         "torque-only inversion of the measured maps, seed Eq. 3 (baseline)",
                         compiled_batch=False, needs=("torque_map", "lookup")),
}


def methods_for(family: str) -> list[str]:
    """The methods that allocate models of ``family`` (a family's name), in order.

    Parameters
    ----------
    family : {"linear", "spline"}
        The model family.
    """
    return [name for name, info in METHODS.items() if family in info.families]


def methods_where(**capabilities: object) -> list[str]:
    """The methods whose :class:`MethodInfo` has each given attribute value, in order
    (e.g. ``methods_where(concurrent=False)``)."""
    return [name for name, info in METHODS.items()
            if all(getattr(info, k) == v for k, v in capabilities.items())]


def qp_backends() -> list[str]:
    """The methods that solve the linear family's box QP with an external solver (OSQP,
    cvxpy, CasADi, DAQP, quadprog, ProxQP), in order: those of the linear family with a
    backend import."""
    return [name for name, info in METHODS.items()
            if info.backend is not None and "linear" in info.families]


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
