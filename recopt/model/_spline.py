"""SplineModel: chamber torque maps nonlinear in pressure, as tensor-product B-splines.

The seed's model is affine in each chamber's pressure; pneumatic muscles are not (slack
below a threshold pressure that moves with the angle, stiffening membranes). Here each
chamber's rig torque is a smooth function of angle and pressure,

    cᵢ(θ, p) = Σⱼ Σₖ Cᵢ[j, k] Bⱼ(θ) Nₖ(p)        (cubic B-splines Bⱼ in θ, Nₖ in p)

and the joint torque counts the passive torque once, as :class:`RECModel` does:
τ = c₂(θ, p₂) − c₁(θ, p₁) − ½(c₂(θ, 0) − c₁(θ, 0)) (``passive="once"``; ``"paper"`` drops
the last term). K = −∂τ/∂θ; the linearisation at p is E = ∂[τ, K]/∂[p₁, p₂], r = [τ, K] − E·p.

A model may carry a hysteresis band (``recopt.fit(..., pressure_model="spline",
hysteresis=True)``): each chamber's half gap between its down and up sweeps as a spline on
the same knots, hᵢ(θ, p) = Σⱼ Σₖ Hᵢ[j, k] Bⱼ(θ) Nₖ(p). Branch z ∈ [−1, 1] (+1 the
increasing-angle branch) is τ_z = τ − z·H with the joint band
H = h₁(θ, p₁) + h₂(θ, p₂) − ½(h₁(θ, 0) + h₂(θ, 0)) — each chamber was measured with the
other vented, so the unpressurised friction is counted once, as the linear family's
H = a₁p₁ + a₂p₂ + (b₁ + b₂)/2 counts it. Equivalently, branch z is the model whose chamber
maps are c₁ + z·h₁ and c₂ − z·h₂, its passive term ½(c₂ − c₁)(θ, 0) shifted by
−½z(h₁ + h₂)(θ, 0): that is how the allocator evaluates it. K_z = −∂τ_z/∂θ at fixed z.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ExtrapolationWarning, ModelError, ModelFileError, OutOfRangeError
from ._limits import DEGREE, EXTRAPOLATION_MODES, MAX_TABLE_VALUE, PASSIVE_MODES, checked_branch
from ._schema import SPLINE_FORMAT, dump_model, load_model, register_model_class
from ._spline_limits import (
    MIN_KNOT_GAP,
    band_bound_problem,
    checked_knot_vector,
    spline_bound_problem,
)

if TYPE_CHECKING:
    import casadi as ca

__all__ = ["MIN_KNOT_GAP", "SplineModel", "checked_knot_vector"]

_RANGE_SLACK = 1e-9


class SplineModel:
    r"""Torque model with each chamber's map a cubic tensor-product B-spline in (θ, p).

    Parameters
    ----------
    knots_theta : array_like
        Full knot vector in θ (rad), ``DEGREE + 1`` repeated end knots on each side.
    knots_pressure : array_like
        Full knot vector in p (bar), likewise; its span must include 0 bar (the vented
        chamber, where the passive torque is read).
    coefficients1, coefficients2 : array_like
        Cᵢ[j, k], shape (len(knots_theta) − 4, len(knots_pressure) − 4), N·m.
    passive : {"once", "paper"}
        How the passive torque enters the joint torque (see the module docstring).
    extrapolation : {"raise", "warn", "clamp"}
        What evaluating outside the valid angle or pressure range does.
    metadata : mapping, optional
        Free-form JSON-serialisable information.
    band : array_like, optional
        The hysteresis band (see the module docstring): H₁ and H₂, shape (2, …) like the
        coefficients, N·m — each chamber's half gap between its down and up sweeps.

    Raises
    ------
    ModelError
        For knots or coefficients that are not a cubic spline's (knots beyond ±1e9 rad or
        bar included), and for a model whose partial derivatives up to the third in θ and
        in p, or joint torque or stiffness, can exceed
        :data:`~recopt.model.MAX_TABLE_VALUE` on the valid range: a rigorous bound from
        the knots and coefficients (the convex hull of the derivatives' B-spline
        coefficients), naming the argument, its closest knots and the bound. With a band,
        the same bounds on both extreme branches z = ±1 (every branch between is a convex
        combination of the two, so its bounds lie within theirs).
    """

    def __init__(self, knots_theta: ArrayLike, knots_pressure: ArrayLike,
                 coefficients1: ArrayLike, coefficients2: ArrayLike, *,
                 passive: str = "once", extrapolation: str = "raise",
                 metadata: Mapping[str, Any] | None = None,
                 band: ArrayLike | None = None) -> None:
        self.knots_theta = checked_knot_vector(knots_theta, "knots_theta")
        self.knots_pressure = checked_knot_vector(knots_pressure, "knots_pressure")
        shape = (self.knots_theta.size - DEGREE - 1, self.knots_pressure.size - DEGREE - 1)
        self.coefficients = np.stack([_table(c, shape, f"coefficients{i + 1}")
                                      for i, c in enumerate((coefficients1, coefficients2))])
        self.band: np.ndarray | None = None
        if band is not None:
            try:
                rows = list(band)  # type: ignore[arg-type]
            except TypeError:
                rows = []
            if len(rows) != 2:
                raise ModelError("band must hold two coefficient tables (H1, H2), one per "
                                 f"chamber, got {band!r}"[:200])
            self.band = np.stack([_table(h, shape, f"band[{i}]") for i, h in enumerate(rows)])
        self.theta_range = (float(self.knots_theta[0]), float(self.knots_theta[-1]))
        self.pressure_range = (float(self.knots_pressure[0]), float(self.knots_pressure[-1]))
        if not self.pressure_range[0] <= 0.0 <= self.pressure_range[1]:
            raise ModelError(f"the pressure knots span {self.pressure_range} bar; they must "
                             "include 0 bar, where the passive torque is read")
        if passive not in PASSIVE_MODES:
            raise ModelError(f"passive must be one of {PASSIVE_MODES}, got {passive!r}")
        problem = spline_bound_problem(self.knots_theta, self.knots_pressure,
                                       self.coefficients, passive)
        if problem is None and self.band is not None:
            problem = band_bound_problem(self.knots_theta, self.knots_pressure,
                                         self.coefficients, self.band, passive)
        if problem is not None:
            raise ModelError(problem)
        self.passive = passive
        self.extrapolation = extrapolation
        self.metadata: dict[str, Any] = dict(metadata or {})
        self.fit_report: Any = None

    # -- the ModelLike members -------------------------------------------------------------
    @property
    def pressure_model(self) -> str:
        """The model family: ``"spline"``, nonlinear in pressure."""
        return "spline"

    @property
    def center(self) -> float:
        """Middle of the valid angle range, rad."""
        return 0.5 * (self.theta_range[0] + self.theta_range[1])

    @property
    def scale(self) -> float:
        """Half the valid angle range, rad."""
        return 0.5 * (self.theta_range[1] - self.theta_range[0])

    @property
    def extrapolation(self) -> str:
        """What evaluating outside the valid range does: raise, warn or clamp."""
        return self._extrapolation

    @extrapolation.setter
    def extrapolation(self, mode: str) -> None:
        if mode not in EXTRAPOLATION_MODES:
            raise ModelError(f"extrapolation must be one of {EXTRAPOLATION_MODES}, got {mode!r}")
        self._extrapolation = mode

    def __repr__(self) -> str:
        lo, hi = self.theta_range
        return (f"SplineModel({self.coefficients.shape[1]}×{self.coefficients.shape[2]} "
                f"basis, {math.degrees(lo):.4g}..{math.degrees(hi):.4g} deg, "
                f"{self.pressure_range[0]:g}..{self.pressure_range[1]:g} bar, "
                f"passive={self.passive!r})")

    # -- evaluation ------------------------------------------------------------------------
    @property
    def has_band(self) -> bool:
        """Whether the model has a hysteresis band (branches other than the centre)."""
        return self.band is not None

    def without_band(self) -> SplineModel:
        """The centre model alone (what every branch is without a band)."""
        return SplineModel(self.knots_theta, self.knots_pressure, *self.coefficients,
                           passive=self.passive, extrapolation=self.extrapolation,
                           metadata=self.metadata)

    def with_passive(self, passive: str) -> SplineModel:
        """The same maps with the passive torque entering as ``passive`` (see the module
        docstring), the band kept.

        Parameters
        ----------
        passive : {"once", "paper"}
            How the passive torque enters the joint torque.

        Raises
        ------
        ModelError
            For an unknown mode, or ``"paper"`` for a model with a hysteresis band (a band
            counts the unpressurised friction once).
        """
        m = SplineModel(self.knots_theta, self.knots_pressure, *self.coefficients,
                        passive=passive, extrapolation=self.extrapolation,
                        metadata=self.metadata, band=self.band)
        m.fit_report = self.fit_report
        return m

    @cached_property
    def _splines(self) -> tuple[Any, ...]:
        """scipy splines of c₁, c₂ and, with a band, h₁, h₂."""
        from scipy.interpolate import NdBSpline

        t = (self.knots_theta, self.knots_pressure)
        tables = [*self.coefficients, *(self.band if self.band is not None else ())]
        return tuple(NdBSpline(t, c, DEGREE, extrapolate=True) for c in tables)

    def _check(self, value: ArrayLike, rng: tuple[float, float], what: str,
               unit: str) -> np.ndarray:
        v = np.asarray(value, dtype=float)
        if np.any(np.isnan(v)):
            raise ModelError(f"{what} contains NaN")
        lo, hi = rng
        outside = (v < lo - _RANGE_SLACK) | (v > hi + _RANGE_SLACK)
        if np.any(outside):
            bad = float(v[outside].flat[0]) if v.ndim else float(v)
            msg = (f"{what} = {bad!r} {unit} is outside the model's valid range "
                   f"{lo:.6g}..{hi:.6g} {unit}")
            if self._extrapolation == "raise":
                raise OutOfRangeError(msg + "; set extrapolation='clamp' or 'warn' to evaluate")
            if self._extrapolation == "warn":
                warnings.warn(msg + "; the splines are extrapolated", ExtrapolationWarning,
                              stacklevel=4)
            else:
                v = np.clip(v, lo, hi)
        return v

    def _eval(self, table: int, theta: np.ndarray, p: np.ndarray,
              nu: tuple[int, int]) -> np.ndarray:
        """Spline ``table`` (1, 2: c₁, c₂; 3, 4: h₁, h₂) or its derivative ``nu``."""
        th, pp = np.broadcast_arrays(theta, p)
        pts = np.stack([th.ravel(), pp.ravel()], -1)
        return self._splines[table - 1](pts, nu=nu).reshape(th.shape)

    def _parts(self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike,
               nu_theta: int, nu_p: int = 0, branch: ArrayLike = 0.0
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(∂ c₁(θ,p₁), ∂ c₂(θ,p₂), passive part) for the derivative orders asked, of
        branch z (see the module docstring): τ_z = c₂ − c₁ − passive part."""
        th = self._check(theta, self.theta_range, "theta", "rad")
        a = self._check(p1, self.pressure_range, "p1", "bar")
        b = self._check(p2, self.pressure_range, "p2", "bar")
        z = checked_branch(branch)
        try:  # the result's shape: the inputs' and the branch's, with a band or without
            shape = np.broadcast_shapes(th.shape, a.shape, b.shape, z.shape)
        except ValueError:
            raise ModelError(f"theta, p1, p2 and branch must broadcast to one shape, got "
                             f"{th.shape}, {a.shape}, {b.shape} and {z.shape}") from None
        c1 = self._eval(1, th, a, (nu_theta, nu_p))
        c2 = self._eval(2, th, b, (nu_theta, nu_p))
        zero = np.zeros_like(th)
        if self.passive == "once" and nu_p == 0:
            base = 0.5 * (self._eval(2, th, zero, (nu_theta, 0))
                          - self._eval(1, th, zero, (nu_theta, 0)))
        else:
            base = np.zeros(np.broadcast(th, a, b).shape)
        if self.band is None or (z.ndim == 0 and z == 0.0):
            # the centre model, exactly
            return (np.broadcast_to(c1, shape), np.broadcast_to(c2, shape),
                    np.broadcast_to(base, shape))
        h1, h2, h0 = self._band_terms(th, a, b, nu_theta, nu_p)
        return (np.broadcast_to(c1 + z * h1, shape), np.broadcast_to(c2 - z * h2, shape),
                np.broadcast_to(base - z * h0, shape))

    def _band_terms(self, th: np.ndarray, a: np.ndarray, b: np.ndarray, nu_theta: int,
                    nu_p: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | float]:
        """(∂ h₁(θ,p₁), ∂ h₂(θ,p₂), ∂ ½(h₁ + h₂)(θ, 0)) for the derivative orders asked (the
        last 0 for a derivative in p): the band's parts of the joint band H and of a
        branch (see the module docstring). Inputs already checked; a band model only."""
        h1 = self._eval(3, th, a, (nu_theta, nu_p))
        h2 = self._eval(4, th, b, (nu_theta, nu_p))
        if nu_p:
            return h1, h2, 0.0
        zero = np.zeros_like(th)
        return h1, h2, 0.5 * (self._eval(3, th, zero, (nu_theta, 0))
                              + self._eval(4, th, zero, (nu_theta, 0)))

    def torque(self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike,
               branch: ArrayLike = 0.0) -> np.ndarray | float:
        """Joint torque τ in N·m.

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : array_like
            Chamber pressures in bar (gauge).
        branch : float or array_like
            z ∈ [−1, 1]: 0 the centre model (default), +1 the increasing-angle branch, −1
            the decreasing one (see the module docstring); without a band all are the
            centre.
        """
        c1, c2, base = self._parts(theta, p1, p2, 0, 0, branch)
        return _out(c2 - c1 - base)

    def stiffness(self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike,
                  branch: ArrayLike = 0.0) -> np.ndarray | float:
        """Joint stiffness K = −∂τ/∂θ in N·m/rad, along branch z.

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : array_like
            Chamber pressures in bar (gauge).
        branch : float or array_like
            The hysteresis branch z (see :meth:`torque`).
        """
        c1, c2, base = self._parts(theta, p1, p2, 1, 0, branch)
        return _out(-(c2 - c1 - base))

    def band_torque(self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike
                    ) -> np.ndarray | float:
        """The joint's friction band H = h₁(θ, p₁) + h₂(θ, p₂) − ½(h₁ + h₂)(θ, 0) in N·m
        (0 without a band): half the gap between the decreasing- and increasing-angle
        branches, τ₋₁ − τ₊₁ = 2H.

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : array_like
            Chamber pressures in bar (gauge).
        """
        th = self._check(theta, self.theta_range, "theta", "rad")
        a = self._check(p1, self.pressure_range, "p1", "bar")
        b = self._check(p2, self.pressure_range, "p2", "bar")
        if self.band is None:
            return _out(np.zeros(np.broadcast_shapes(th.shape, a.shape, b.shape)))
        h1, h2, h0 = self._band_terms(th, a, b, 0, 0)
        return _out(h1 + h2 - h0)

    def chamber_torque(self, chamber: int, theta: ArrayLike,
                       pressure: ArrayLike) -> np.ndarray | float:
        """Fitted rig torque cᵢ(θ, p) of one chamber in N·m.

        Parameters
        ----------
        chamber : {1, 2}
            The chamber.
        theta : float or array_like
            Joint angle in rad.
        pressure : array_like
            That chamber's pressure in bar.
        """
        if chamber not in (1, 2):
            raise ModelError(f"chamber must be 1 or 2, got {chamber!r}")
        th = self._check(theta, self.theta_range, "theta", "rad")
        p = self._check(pressure, self.pressure_range, "pressure", "bar")
        return _out(self._eval(chamber, th, p, (0, 0)))

    def passive_torque(self, theta: ArrayLike) -> np.ndarray | float:
        """Joint torque with both chambers vented (0 bar), N·m."""
        return self.torque(theta, 0.0, 0.0)

    def matrices(self, theta: ArrayLike, p1: ArrayLike | None = None,
                 p2: ArrayLike | None = None, branch: ArrayLike = 0.0
                 ) -> tuple[np.ndarray, np.ndarray]:
        """The linearisation at p: E = ∂[τ, K]/∂[p₁, p₂] (…, 2, 2) and r (…, 2) with
        [τ, K] = E·p + r at that p, of branch z.

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : array_like
            Pressures to linearise at, bar (needed: E depends on them).
        branch : float or array_like
            The hysteresis branch z (see :meth:`torque`).
        """
        if p1 is None or p2 is None:
            raise ModelError("a spline model's E and r depend on the pressures: pass p1 and "
                             "p2 (bar) to matrices(theta, p1, p2)")
        d1, d2, _ = self._parts(theta, p1, p2, 0, 1, branch)
        k1, k2, _ = self._parts(theta, p1, p2, 1, 1, branch)
        E = np.stack([np.stack([-d1, d2], -1), np.stack([k1, -k2], -1)], -2)
        tau = np.asarray(self.torque(theta, p1, p2, branch))
        k = np.asarray(self.stiffness(theta, p1, p2, branch))
        p = np.stack(np.broadcast_arrays(np.asarray(p1, float), np.asarray(p2, float)), -1)
        y = np.stack(np.broadcast_arrays(tau, k), -1)
        shape = np.broadcast_shapes(E.shape[:-2], p.shape[:-1], y.shape[:-1])
        E = np.broadcast_to(E, (*shape, 2, 2))
        r = np.broadcast_to(y, (*shape, 2)) - np.einsum("...ij,...j->...i", E, p)
        return np.array(E), r

    # -- CasADi ----------------------------------------------------------------------------
    @cached_property
    def expressions(self) -> dict[str, ca.MX]:
        """CasADi MX expressions (B-spline nodes): ``theta``, ``p1``, ``p2`` (symbols);
        ``chamber_torque1``, ``chamber_torque2``, ``torque``, ``stiffness`` (K = −∂τ/∂θ),
        ``E`` (∂[τ, K]/∂p) and ``r`` ([τ, K] − E·p), all of the centre model; ``band``, the
        joint band H (0 without one: branch z's torque is τ − z·H, its stiffness
        K + z·∂H/∂θ) and ``band_slope``, ∂H/∂θ."""
        import casadi as ca

        theta, p1, p2 = ca.MX.sym("theta"), ca.MX.sym("p1"), ca.MX.sym("p2")
        knots = [list(map(float, self.knots_theta)), list(map(float, self.knots_pressure))]

        def c(i: int, p: ca.MX, table: np.ndarray | None = None) -> ca.MX:
            table = self.coefficients[i] if table is None else table
            return ca.bspline(ca.vertcat(theta, p), ca.DM(table.ravel(order="F")),
                              knots, [DEGREE, DEGREE], 1, {})

        tau1, tau2 = c(0, p1), c(1, p2)
        tau = tau2 - tau1
        if self.passive == "once":
            tau = tau - 0.5 * (c(1, ca.MX(0.0)) - c(0, ca.MX(0.0)))
        k = -ca.jacobian(tau, theta)
        y = ca.vertcat(tau, k)
        p = ca.vertcat(p1, p2)
        E = ca.jacobian(y, p)
        band = ca.MX(0.0)
        if self.band is not None:
            h1, h2 = self.band
            band = (c(0, p1, h1) + c(1, p2, h2)
                    - 0.5 * (c(0, ca.MX(0.0), h1) + c(1, ca.MX(0.0), h2)))
        return {"theta": theta, "p1": p1, "p2": p2, "chamber_torque1": tau1,
                "chamber_torque2": tau2, "torque": tau, "stiffness": k, "E": E,
                "r": y - ca.mtimes(E, p), "band": band,
                "band_slope": ca.jacobian(band, theta)}

    @cached_property
    def functions(self) -> dict[str, ca.Function]:
        """CasADi Functions: ``torque``, ``stiffness``, ``matrices(θ, p1, p2) -> (E, r)``,
        ``chamber_torques``, ``band(θ, p1, p2) -> (H, ∂H/∂θ)`` (zeros without a band)."""
        import casadi as ca

        ex = self.expressions
        args = [ex["theta"], ex["p1"], ex["p2"]]
        names = ["theta", "p1", "p2"]
        return {
            "torque": ca.Function("torque", args, [ex["torque"]], names, ["torque"]),
            "stiffness": ca.Function("stiffness", args, [ex["stiffness"]], names,
                                     ["stiffness"]),
            "matrices": ca.Function("matrices", args, [ex["E"], ex["r"]], names, ["E", "r"]),
            "chamber_torques": ca.Function(
                "chamber_torques", args, [ex["chamber_torque1"], ex["chamber_torque2"]],
                names, ["chamber_torque1", "chamber_torque2"]),
            "band": ca.Function("band", args, [ex["band"], ex["band_slope"]], names,
                                ["band", "band_slope"]),
        }

    # -- files -------------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the model as versioned JSON (no pickle). Returns the path."""
        return dump_model(self, Path(path))

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SplineModel:
        """Read a spline model written by :meth:`save` (see :func:`recopt.model.load`)."""
        model = load_model(Path(path))
        if not isinstance(model, SplineModel):
            raise ModelFileError(f"{path}: is a {type(model).__name__} file, not a "
                                 "SplineModel; read it with recopt.model.load")
        return model

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SplineModel):
            return NotImplemented
        return (np.array_equal(self.knots_theta, other.knots_theta)
                and np.array_equal(self.knots_pressure, other.knots_pressure)
                and np.array_equal(self.coefficients, other.coefficients)
                and _same_band(self.band, other.band)
                and (self.passive, self.extrapolation) == (other.passive, other.extrapolation))

    __hash__ = None  # type: ignore[assignment]
    _CACHES = ("expressions", "functions", "_splines")

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k not in self._CACHES}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)


# the file reader builds a model from a file of this format; it sits below this module (the
# class's save and load call it), so it learns the class here instead of importing it
register_model_class(SPLINE_FORMAT, SplineModel)


def _same_band(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    """Whether two models' bands are the same: both absent, or equal tables."""
    if a is None or b is None:
        return a is None and b is None
    return bool(np.array_equal(a, b))


def _table(values: ArrayLike, shape: tuple[int, int], what: str) -> np.ndarray:
    """A coefficient table, checked: numbers of the knots' shape, finite, within the cap."""
    try:
        a = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{what} must be numbers") from None
    if a.shape != shape:
        raise ModelError(f"{what} has shape {a.shape}; the knots need {shape}")
    if not np.all(np.isfinite(a)) or np.max(np.abs(a)) > MAX_TABLE_VALUE:
        raise ModelError(f"{what} must be finite and at most {MAX_TABLE_VALUE:g} N·m in "
                         "magnitude")
    return a


def _out(value: np.ndarray) -> np.ndarray | float:
    value = np.asarray(value)
    return float(value) if value.ndim == 0 else value
