"""ModelLike: what allocation, feasibility, simulation and code generation need of a model.

A second model family (nonlinear in pressure, with hysteresis branches) plugs in by
providing these members; nothing downstream reads a model otherwise. :class:`RECModel`
(the seed's linear family) implements them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["MODEL_MEMBERS", "ModelLike", "missing_members"]


@runtime_checkable
class ModelLike(Protocol):
    """The model interface every consumer is typed against.

    Attributes
    ----------
    theta_range : (float, float)
        Valid angle range (low, high) in rad.
    center, scale : float
        The scaled angle ``x = (θ − center)/scale`` (rad) in which
        :attr:`matrix_coefficients` are polynomials.
    pressure_model : str
        The model family: ``"linear"`` for τᵢ = αᵢ(θ)pᵢ + βᵢ(θ), whose E and r do not
        depend on the pressures (the exact box QP is then the whole allocation).
    metadata : mapping
        Free-form information (source, fit date); untrusted when it came from a file.

    Each family's kernels read tables of their own, which its models provide besides
    these (:class:`recopt.allocation.Family`'s ``members``): a model linear in pressure its
    ``matrix_coefficients`` — (6, n), the polynomial coefficients (ascending powers of x) of
    E₁₁, E₁₂, E₂₁, E₂₂, r₁, r₂ in N·m/bar, N·m/(rad·bar), N·m and N·m/rad — and a spline
    model its knots and coefficients.
    """

    @property
    def theta_range(self) -> tuple[float, float]:
        """The valid angle range (rad) the model was fitted on."""
        ...

    @property
    def center(self) -> float:
        """Centre of the scaled angle ``x = (θ − center)/scale``, rad."""
        ...

    @property
    def scale(self) -> float:
        """Scale of the scaled angle ``x = (θ − center)/scale``, rad."""
        ...

    @property
    def metadata(self) -> Mapping[str, Any]:
        """Free-form information (source, fit date); untrusted when read from a file."""
        ...

    @property
    def pressure_model(self) -> str:
        """The family: ``"linear"`` (affine in pressure) or ``"spline"``."""
        ...

    def matrices(self, theta: ArrayLike, p1: ArrayLike | None = None,
                 p2: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
        """E(θ, p) (…, 2, 2) and r(θ, p) (…, 2), the linearisation [τ, K] ≈ E·p + r at p.

        For ``pressure_model="linear"`` it is exact and independent of p.

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : array_like, optional
            Pressures to linearise at, bar.
        """
        ...

    def torque(self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike) -> np.ndarray | float:
        """Joint torque in N·m.

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : array_like
            Chamber pressures in bar (gauge).
        """
        ...

    def stiffness(self, theta: ArrayLike, p1: ArrayLike,
                  p2: ArrayLike) -> np.ndarray | float:
        """Joint stiffness K = −∂τ/∂θ in N·m/rad.

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : array_like
            Chamber pressures in bar (gauge).
        """
        ...


#: The members of :class:`ModelLike`, in the order of its docstring.
MODEL_MEMBERS: tuple[str, ...] = ("theta_range", "center", "scale", "metadata",
                                  "pressure_model", "matrices", "torque", "stiffness")


def missing_members(model: object, extra: tuple[str, ...] = ()) -> list[str]:
    """The :class:`ModelLike` members (and the ``extra`` ones) ``model`` lacks (empty for
    a model)."""
    import inspect

    missing = object()
    # static lookup: a property is not evaluated (it may be costly, or raise)
    return [name for name in (*MODEL_MEMBERS, *extra)
            if inspect.getattr_static(model, name, missing) is missing]
