"""RECModel: the fitted polynomial torque model, its CasADi expressions and fast evaluators."""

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
from ._limits import (
    EXTRAPOLATION_MODES,
    MAX_COEFFICIENTS,
    MAX_TABLE_VALUE,
    PASSIVE_MODES,
    checked_branch,
)
from ._schema import FORMAT, dump_model, load_model, register_model_class

if TYPE_CHECKING:
    import casadi as ca

__all__ = ["RECModel"]

#: Angles this close (rad) outside the valid range count as inside (float round-off).
_RANGE_SLACK = 1e-9


class RECModel:
    r"""Polynomial torque and stiffness model of an REC actuator (seed Eqs. 4–13).

    Each chamber's rig torque is ``τᵢ = αᵢ(θ) pᵢ + βᵢ(θ)`` with polynomials αᵢ, βᵢ of a
    scaled angle ``x = (θ − center)/scale``. The joint torque is

    * ``passive="once"`` (default): ``τ = α₂p₂ − α₁p₁ + (β₂ − β₁)/2``. Each chamber's map
      was measured with the other chamber vented, so each βᵢ holds the passive torque of
      the whole actuator's material (with the chamber's sign); their mean counts it once.
    * ``passive="paper"``: ``τ = τ₂ − τ₁`` literally (seed Eq. 8), which counts the passive
      torque twice.

    The joint stiffness is ``K = −∂τ/∂θ`` (N·m/rad, positive for a joint that springs
    back), derived symbolically by CasADi, never written by hand. At a fixed angle the model
    is affine in the pressures: ``[τ, K] = E(θ)·[p₁, p₂] + r(θ)`` (seed Eqs. 11–12).

    CasADi expressions are the source of truth (:attr:`expressions`, :attr:`functions`).
    The NumPy evaluators (:meth:`torque`, :meth:`stiffness`, :meth:`matrices`) use the
    polynomial coefficients of E and r that CasADi extracts from those expressions, in
    Horner form; they agree with the CasADi functions to round-off.

    Parameters
    ----------
    alpha1, alpha2 : sequence of float
        Coefficients of α₁, α₂ in ascending powers of x, N·m/bar.
    beta1, beta2 : sequence of float
        Coefficients of β₁, β₂ in ascending powers of x, N·m.
    theta_range : (float, float)
        Valid angle range (low, high) in rad, usually the measured range.
    center, scale : float
        Angle scaling ``x = (θ − center)/scale``, rad. ``center=0, scale=1`` means the
        coefficients are in powers of θ in rad (see :meth:`from_polynomials`).
    passive : {"once", "paper"}
        How the passive torque enters the joint torque (see above).
    extrapolation : {"raise", "warn", "clamp"}
        What evaluating outside ``theta_range`` does: raise :class:`OutOfRangeError`,
        evaluate the polynomials with an :class:`ExtrapolationWarning`, or evaluate at the
        nearest range end. Polynomials of degree 5 extrapolate badly, so the default raises.
    metadata : mapping, optional
        Free-form JSON-serialisable information (source file, fit date, fit summary).
    band : (a1, a2, b1, b2), optional
        The hysteresis band (``recopt.fit(..., hysteresis=True)``): each chamber's half gap
        between the down and up sweeps, ``hᵢ = aᵢ(x) pᵢ + bᵢ(x)`` (N·m; aᵢ in N·m/bar),
        ascending powers of the same scaled angle. With it the model has branches
        z ∈ [−1, 1] (see :meth:`torque`); without it every branch is the centre model.

    Notes
    -----
    **Branches.** The centre model (z = 0, the sweep average) is the seed's. The branch
    z = +1 is the increasing-angle sweep, −1 the decreasing one; in between, the
    presliding state after a reversal (:class:`recopt.HysteresisObserver`)::

        τ_z = τ − z·H,   H = a₁p₁ + a₂p₂ + (b₁ + b₂)/2,   K_z = −∂τ_z/∂θ (z fixed)

    H is the joint's friction band: each chamber's map was measured with the other vented,
    so each bᵢ holds the friction of the unpressurised actuator, and their mean counts it
    once (as ``passive="once"`` counts the passive torque; in either passive mode). K_z is
    the stiffness along a branch in steady sliding; right after a reversal the joint is
    stiffer than that by the presliding stiffness of its friction (≈ 2H/w for an observer of
    width w), which no pressure controls and no branch includes.
    """

    def __init__(
        self,
        alpha1: ArrayLike,
        alpha2: ArrayLike,
        beta1: ArrayLike,
        beta2: ArrayLike,
        theta_range: tuple[float, float],
        *,
        center: float = 0.0,
        scale: float = 1.0,
        passive: str = "once",
        extrapolation: str = "raise",
        metadata: Mapping[str, Any] | None = None,
        band: tuple[ArrayLike, ArrayLike, ArrayLike, ArrayLike] | None = None,
    ) -> None:
        self.alpha = (_coefficients(alpha1, "alpha1"), _coefficients(alpha2, "alpha2"))
        self.beta = (_coefficients(beta1, "beta1"), _coefficients(beta2, "beta2"))
        self.band: tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]] | None
        if band is None:
            self.band = None
        else:
            try:
                ba1, ba2, bb1, bb2 = band
            except (TypeError, ValueError):
                raise ModelError("band must be four coefficient lists (a1, a2, b1, b2), got "
                                 f"{band!r}"[:200]) from None
            self.band = ((_coefficients(ba1, "band a1"), _coefficients(bb1, "band b1")),
                         (_coefficients(ba2, "band a2"), _coefficients(bb2, "band b2")))
        try:
            lo, hi = (float(v) for v in theta_range)
        except (TypeError, ValueError):
            raise ModelError(
                f"theta_range must be two angles in rad, got {theta_range!r}"
            ) from None
        if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
            raise ModelError(f"theta_range must be finite with high > low, got {(lo, hi)!r} rad")
        self.theta_range = (lo, hi)
        if not (math.isfinite(center) and math.isfinite(scale) and scale > 0):
            raise ModelError(
                f"angle scaling needs finite center and positive scale, got {center!r}, {scale!r}"
            )
        self.center = float(center)
        self.scale = float(scale)
        if passive not in PASSIVE_MODES:
            raise ModelError(f"passive must be one of {PASSIVE_MODES}, got {passive!r}")
        self.passive = passive
        self.extrapolation = extrapolation  # validated by the setter
        self.metadata: dict[str, Any] = dict(metadata or {})
        self.fit_report: Any = None  # set by recopt.fit
        _check_bounded(self.matrix_coefficients, self.theta_range, self.center, self.scale)
        if self.band is not None:
            _check_bounded(self.band_coefficients, self.theta_range, self.center, self.scale)

    @classmethod
    def from_polynomials(
        cls,
        alpha1: ArrayLike,
        alpha2: ArrayLike,
        beta1: ArrayLike,
        beta2: ArrayLike,
        theta_range: tuple[float, float],
        **kwargs: Any,
    ) -> RECModel:
        """Build a model from coefficients someone already has (seed Eqs. 5–6).

        Parameters
        ----------
        alpha1, alpha2 : sequence of float
            ``a_i0 … a_i4``: ascending powers of θ in rad, N·m/bar per rad^j.
        beta1, beta2 : sequence of float
            ``b_i0 … b_i5``: ascending powers of θ in rad, N·m per rad^j.
        theta_range : (float, float)
            Valid angle range in rad.
        **kwargs
            ``passive``, ``extrapolation``, ``metadata`` as for :class:`RECModel`.
        """
        for k in ("center", "scale"):
            if k in kwargs:
                raise ModelError(
                    f"from_polynomials takes coefficients in rad; {k!r} is not allowed"
                )
        return cls(alpha1, alpha2, beta1, beta2, theta_range, **kwargs)

    # -- settings ----------------------------------------------------------------------------
    @property
    def extrapolation(self) -> str:
        """What evaluation outside ``theta_range`` does: "raise", "warn" or "clamp"."""
        return self._extrapolation

    @extrapolation.setter
    def extrapolation(self, mode: str) -> None:
        if mode not in EXTRAPOLATION_MODES:
            raise ModelError(f"extrapolation must be one of {EXTRAPOLATION_MODES}, got {mode!r}")
        self._extrapolation = mode

    def with_passive(self, passive: str) -> RECModel:
        """The same fitted chambers with the passive torque counted another way."""
        return self._variant(passive, self.band_polynomials)

    def _variant(self, passive: str, band: tuple | None) -> RECModel:
        """The same chambers, range, scaling, settings and fit report, with ``passive``
        and ``band``."""
        m = RECModel(*self.alpha, *self.beta, self.theta_range, center=self.center,
                     scale=self.scale, passive=passive, extrapolation=self.extrapolation,
                     metadata=self.metadata, band=band)
        m.fit_report = self.fit_report
        return m

    @property
    def has_band(self) -> bool:
        """Whether the model has a hysteresis band (branches other than the centre)."""
        return self.band is not None

    @property
    def band_polynomials(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """The band's (a1, a2, b1, b2) as given to the constructor, or None."""
        if self.band is None:
            return None
        return (self.band[0][0], self.band[1][0], self.band[0][1], self.band[1][1])

    def without_band(self) -> RECModel:
        """The centre model alone (what every branch is without a band)."""
        return self._variant(self.passive, None)

    @property
    def alpha_degree(self) -> int:
        """Polynomial degree of α (the larger of the two chambers')."""
        return max(a.size for a in self.alpha) - 1

    @property
    def beta_degree(self) -> int:
        """Polynomial degree of β (the larger of the two chambers')."""
        return max(b.size for b in self.beta) - 1

    def __repr__(self) -> str:
        lo, hi = (math.degrees(v) for v in self.theta_range)
        return (
            f"RECModel(alpha_degree={self.alpha_degree}, beta_degree={self.beta_degree}, "
            f"passive={self.passive!r}, theta_range=({lo:g}..{hi:g} deg))"
        )

    # -- CasADi: the symbolic source of truth ------------------------------------------------
    @cached_property
    def expressions(self) -> dict[str, ca.SX]:
        """CasADi SX expressions of the model.

        Keys: ``theta``, ``p1``, ``p2`` (symbols, rad and bar); ``chamber_torque1``,
        ``chamber_torque2`` (N·m); ``torque`` τ (N·m); ``stiffness`` K = −∂τ/∂θ (N·m/rad);
        ``E`` (2×2) and ``r`` (2×1) with [τ, K] = E·[p₁, p₂] + r.
        """
        import casadi as ca

        theta = ca.SX.sym("theta")
        p1 = ca.SX.sym("p1")
        p2 = ca.SX.sym("p2")
        x = (theta - self.center) / self.scale
        a1, a2 = (_horner(c, x) for c in self.alpha)
        b1, b2 = (_horner(c, x) for c in self.beta)
        tau1 = a1 * p1 + b1
        tau2 = a2 * p2 + b2
        if self.passive == "paper":
            tau = tau2 - tau1
        else:
            tau = a2 * p2 - a1 * p1 + 0.5 * (b2 - b1)
        stiffness = -ca.jacobian(tau, theta)
        y = ca.vertcat(tau, stiffness)
        p = ca.vertcat(p1, p2)
        E = ca.jacobian(y, p)
        r = ca.substitute(y, p, ca.SX.zeros(2))
        return {"theta": theta, "p1": p1, "p2": p2, "chamber_torque1": tau1,
                "chamber_torque2": tau2, "torque": tau, "stiffness": stiffness, "E": E, "r": r}

    @cached_property
    def functions(self) -> dict[str, ca.Function]:
        """CasADi Functions: ``torque(θ, p1, p2)``, ``stiffness(θ, p1, p2)``,
        ``matrices(θ) -> (E, r)``, ``chamber_torques(θ, p1, p2) -> (τ₁, τ₂)``."""
        import casadi as ca

        ex = self.expressions
        args = [ex["theta"], ex["p1"], ex["p2"]]
        names = ["theta", "p1", "p2"]
        return {
            "torque": ca.Function("torque", args, [ex["torque"]], names, ["torque"]),
            "stiffness": ca.Function("stiffness", args, [ex["stiffness"]], names, ["stiffness"]),
            "matrices": ca.Function("matrices", [ex["theta"]], [ex["E"], ex["r"]],
                                    ["theta"], ["E", "r"]),
            "chamber_torques": ca.Function(
                "chamber_torques", args, [ex["chamber_torque1"], ex["chamber_torque2"]],
                names, ["chamber_torque1", "chamber_torque2"]),
        }

    @cached_property
    def matrix_coefficients(self) -> np.ndarray:
        """Polynomial coefficients of E₁₁, E₁₂, E₂₁, E₂₂, r₁, r₂ in the scaled angle x.

        Shape (6, n), ascending powers of ``x = (θ − center)/scale``. They are the
        coefficients of the entries of the symbolic E and r (:attr:`expressions`), written
        out by polynomial algebra: with τ = α₂p₂ − α₁p₁ + c·(β₂ − β₁) (c = ½ for
        ``passive="once"``, 1 for ``"paper"``) and K = −∂τ/∂θ = −(1/scale)·∂τ/∂x,

            E = [[−α₁, α₂], [α₁′/scale, −α₂′/scale]],
            r = [c·(β₂ − β₁), −c·(β₂′ − β₁′)/scale],

        where ′ is d/dx. The cost is linear in the degree (CasADi's ``poly_coeff`` of the
        expanded expressions grows explosively with it); the tests check these tables
        against the CasADi expressions, which stay the source of truth. Read-only.
        """
        return _matrix_coefficients(self.alpha, self.beta, self.scale, self.passive)

    @cached_property
    def band_coefficients(self) -> np.ndarray:
        """What one unit of branch z adds to E and r: (6, n) coefficients in the scaled
        angle, like :attr:`matrix_coefficients` (zeros without a band)::

            ΔE = [[−a₁, −a₂], [a₁′/scale, a₂′/scale]],
            Δr = [−(b₁ + b₂)/2, (b₁′ + b₂′)/(2·scale)]

        so that the branch model is [τ_z, K_z] = (E + z ΔE)·p + (r + z Δr). Read-only.
        """
        if self.band is None:
            out = np.zeros((6, 1))
        else:
            der = np.polynomial.polynomial.polyder
            (a1, b1), (a2, b2) = self.band
            n = max(a1.size, a2.size, b1.size, b2.size)
            sb = 0.5 * (_pad(b1, n) + _pad(b2, n))
            rows = [-a1, -a2, der(a1) / self.scale, der(a2) / self.scale, -sb,
                    der(sb) / self.scale]
            out = np.vstack([_pad(r, n) for r in rows])
        out.setflags(write=False)
        return out

    def branch_coefficients(self) -> np.ndarray:
        """(12, n): :attr:`matrix_coefficients` then :attr:`band_coefficients`, padded to
        one length (what the allocation pipeline evaluates)."""
        c, b = self.matrix_coefficients, self.band_coefficients
        n = max(c.shape[1], b.shape[1])
        out = np.zeros((12, n))
        out[:6, : c.shape[1]] = c
        out[6:, : b.shape[1]] = b
        return out

    # -- range handling ----------------------------------------------------------------------
    def _angle(self, theta: ArrayLike) -> np.ndarray:
        """Check θ against the valid range by the extrapolation setting; return x."""
        t = np.asarray(theta, dtype=float)
        lo, hi = self.theta_range
        outside = (t < lo - _RANGE_SLACK) | (t > hi + _RANGE_SLACK)
        if np.any(outside):
            bad = float(t[outside].flat[0]) if t.ndim else float(t)
            msg = (f"theta = {bad!r} rad ({math.degrees(bad):.4g} deg) is outside the model's "
                   f"valid range {lo:.6g}..{hi:.6g} rad ({math.degrees(lo):.4g}.."
                   f"{math.degrees(hi):.4g} deg)")
            if self._extrapolation == "raise":
                raise OutOfRangeError(msg + "; set extrapolation='clamp' or 'warn' to evaluate")
            if self._extrapolation == "warn":
                warnings.warn(msg + "; the polynomials are extrapolated", ExtrapolationWarning,
                              stacklevel=3)
            else:
                t = np.clip(t, lo, hi)
        if np.any(np.isnan(t)):
            raise ModelError("theta contains NaN")
        return (t - self.center) / self.scale

    # -- fast NumPy evaluators ---------------------------------------------------------------
    def _entries(self, theta: ArrayLike, branch: ArrayLike = 0.0) -> np.ndarray:
        x = self._angle(theta)
        z = checked_branch(branch)
        if self.band is None or (z.ndim == 0 and z == 0.0):
            return _horner_rows(self.matrix_coefficients, x)  # the centre model, exactly
        x, z = np.broadcast_arrays(x, z)
        return (_horner_rows(self.matrix_coefficients, x)
                + z * _horner_rows(self.band_coefficients, x))

    def band_torque(self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike
                    ) -> np.ndarray | float:
        """The joint's friction band H = a₁p₁ + a₂p₂ + (b₁ + b₂)/2 in N·m (0 without a
        band): half the gap between the decreasing- and increasing-angle branches.

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : array_like
            Chamber pressures in bar (gauge).
        """
        x = self._angle(theta)
        b = _horner_rows(self.band_coefficients, x)
        return _out(-(b[0] * np.asarray(p1, float) + b[1] * np.asarray(p2, float) + b[4]))

    @property
    def pressure_model(self) -> str:
        """The model family: ``"linear"``, torque affine in each chamber's pressure."""
        return "linear"

    def matrices(self, theta: ArrayLike, p1: ArrayLike | None = None,
                 p2: ArrayLike | None = None, branch: ArrayLike = 0.0
                 ) -> tuple[np.ndarray, np.ndarray]:
        """E(θ) and r(θ) with [τ, K] = E·[p₁, p₂] + r (seed Eqs. 11–12), of branch z.

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : array_like, optional
            Pressures (bar) to linearise at. The linear family is affine in the pressures,
            so E and r do not depend on them; they are accepted so that every model family
            has the same signature (:class:`~recopt.model.ModelLike`).
        branch : float or array_like
            z ∈ [−1, 1]: 0 the centre model (default), +1 the increasing-angle branch, −1
            the decreasing one (see the class notes); without a band all are the centre.

        Returns
        -------
        E : ndarray, shape (..., 2, 2)
            Row 0: ∂τ/∂p (N·m/bar); row 1: ∂K/∂p (N·m/(rad·bar)).
        r : ndarray, shape (..., 2)
            Torque (N·m) and stiffness (N·m/rad) with both chambers at 0 bar.
        """
        e = self._entries(theta, branch)
        E = np.moveaxis(e[:4], 0, -1).reshape((*e.shape[1:], 2, 2))
        r = np.moveaxis(e[4:], 0, -1)
        return E, r

    def torque(self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike,
               branch: ArrayLike = 0.0) -> np.ndarray | float:
        """Joint torque τ in N·m; broadcasting.

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : array_like
            Chamber pressures in bar (gauge).
        branch : float or array_like
            Hysteresis branch z ∈ [−1, 1] (0: the centre model; see the class notes).
        """
        e = self._entries(theta, branch)
        return _out(e[0] * np.asarray(p1, float) + e[1] * np.asarray(p2, float) + e[4])

    def stiffness(self, theta: ArrayLike, p1: ArrayLike, p2: ArrayLike,
                  branch: ArrayLike = 0.0) -> np.ndarray | float:
        """Joint stiffness K = −∂τ/∂θ in N·m/rad (along branch z); broadcasting.

        Parameters
        ----------
        theta : float or array_like
            Joint angle in rad.
        p1, p2 : array_like
            Chamber pressures in bar (gauge).
        branch : float or array_like
            Hysteresis branch z ∈ [−1, 1] (0: the centre model; see the class notes).
        """
        e = self._entries(theta, branch)
        return _out(e[2] * np.asarray(p1, float) + e[3] * np.asarray(p2, float) + e[5])

    def passive_torque(self, theta: ArrayLike) -> np.ndarray | float:
        """Joint torque with both chambers vented (0 bar), N·m."""
        return self.torque(theta, 0.0, 0.0)

    def chamber_torque(
        self, chamber: int, theta: ArrayLike, pressure: ArrayLike
    ) -> np.ndarray | float:
        """Fitted rig torque of one chamber, ``αᵢ(θ) p + βᵢ(θ)`` in N·m (seed Eq. 4).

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
        x = self._angle(theta)
        a = np.polynomial.polynomial.polyval(x, self.alpha[chamber - 1])
        b = np.polynomial.polynomial.polyval(x, self.beta[chamber - 1])
        return _out(a * np.asarray(pressure, float) + b)

    def coefficients_rad(self) -> dict[str, np.ndarray]:
        """Coefficients of α₁, α₂, β₁, β₂ in ascending powers of θ in rad (seed Eqs. 5–6).

        Expanding the scaled polynomials in θ is exact algebra but loses digits when θ⁵ is
        large; the scaled coefficients stored in the model are the accurate ones.
        """
        P = np.polynomial.Polynomial
        out = {}
        for name, c in (("alpha1", self.alpha[0]), ("alpha2", self.alpha[1]),
                        ("beta1", self.beta[0]), ("beta2", self.beta[1])):
            x_of_theta = P([-self.center / self.scale, 1.0 / self.scale])
            poly = sum((ck * x_of_theta**k for k, ck in enumerate(c)), P([0.0]))
            coef = np.zeros(c.size)
            coef[: poly.coef.size] = poly.coef
            out[name] = coef
        return out

    # -- files -------------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the model as versioned JSON (no pickle). Returns the path."""
        return dump_model(self, Path(path))

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> RECModel:
        """Read a model written by :meth:`save`.

        Raises
        ------
        ModelFileError
            If the file is missing, not JSON, of another format version, or has missing or
            malformed fields; the message names the file and the field.
        """
        model = load_model(Path(path))
        if not isinstance(model, RECModel):
            raise ModelFileError(f"{path}: is a {type(model).__name__} file (nonlinear in "
                                 "pressure); read it with recopt.model.load or "
                                 f"{type(model).__name__}.load")
        return model

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RECModel):
            return NotImplemented
        return (
            all(np.array_equal(a, b) for a, b in zip(self.alpha + self.beta,
                                                     other.alpha + other.beta))
            and self.theta_range == other.theta_range
            and (self.center, self.scale, self.passive, self.extrapolation)
            == (other.center, other.scale, other.passive, other.extrapolation)
            and (self.band is None) == (other.band is None)
            and (self.band is None or all(
                np.array_equal(a, b) for a, b in zip(self.band_polynomials or (),
                                                     other.band_polynomials or ())))
        )

    __hash__ = None  # type: ignore[assignment]

    #: Derived caches that are rebuilt on demand and not transferred (CasADi objects
    #: cannot be pickled): a model sent to another process (dask, multiprocessing) carries
    #: its coefficients and settings only. Model *files* are JSON, see :meth:`save`.
    _CACHES = ("expressions", "functions", "matrix_coefficients", "band_coefficients")

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k not in self._CACHES}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)


# the file reader builds a model from a file of this format; it sits below this module (the
# class's save and load call it), so it learns the class here instead of importing it
register_model_class(FORMAT, RECModel)

_TABLE_NAMES = ("E11 (dtau/dp1)", "E12 (dtau/dp2)", "E21 (dK/dp1)", "E22 (dK/dp2)",
                "r1 (torque at 0 bar)", "r2 (stiffness at 0 bar)")


def _matrix_coefficients(alpha: tuple[np.ndarray, np.ndarray],
                         beta: tuple[np.ndarray, np.ndarray], scale: float,
                         passive: str) -> np.ndarray:
    """The (6, n) E/r coefficient table; see :attr:`RECModel.matrix_coefficients`."""
    der = np.polynomial.polynomial.polyder
    c = 0.5 if passive == "once" else 1.0
    a1, a2 = alpha
    n = max(a1.size, a2.size, beta[0].size, beta[1].size)
    db = _pad(beta[1], n) - _pad(beta[0], n)
    rows = [-a1, a2, der(a1) / scale, -der(a2) / scale, c * db, -c * der(db) / scale]
    out = np.vstack([_pad(r, n) for r in rows])
    out.setflags(write=False)
    return out


def _horner_rows(c: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Each row of ``c`` (ascending powers) at x: shape (rows, *x.shape)."""
    acc = np.multiply.outer(c[:, -1], np.ones_like(x))
    for k in range(c.shape[1] - 2, -1, -1):
        acc = acc * x + c[:, k].reshape((c.shape[0],) + (1,) * x.ndim)
    return acc


def _pad(c: np.ndarray, n: int) -> np.ndarray:
    out = np.zeros(n)
    out[: c.size] = c
    return out


def _check_bounded(table: np.ndarray, theta_range: tuple[float, float], center: float,
                   scale: float) -> None:
    """Refuse a model whose E or r can exceed :data:`MAX_TABLE_VALUE` on its valid range.

    ``Σ |c_k| X^k`` with X the largest |x| on the range bounds |Σ c_k x^k| there, so the
    check is rigorous (no sampling) and costs O(degree).
    """
    lo, hi = theta_range
    with np.errstate(over="ignore", invalid="ignore"):
        X = max(abs(lo - center), abs(hi - center)) / scale
        bounds = np.polynomial.polynomial.polyval(X, np.abs(table).T)
    for name, b in zip(_TABLE_NAMES, bounds):
        if not b <= MAX_TABLE_VALUE:  # also catches inf and NaN
            raise ModelError(
                f"the model does not evaluate on its own valid range: {name} can reach "
                f"{b:.3g} at scaled angles up to |x| = {X:.3g} (theta {lo:.6g}..{hi:.6g} rad, "
                f"center {center:.6g}, scale {scale:.3g} rad), beyond {MAX_TABLE_VALUE:g}; "
                "check the coefficients and the angle scaling")


def _coefficients(values: ArrayLike, name: str) -> np.ndarray:
    try:
        arr = np.array(values, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ModelError(f"{name} must be a sequence of numbers, got {values!r}") from None
    if arr.ndim != 1 or arr.size == 0:
        raise ModelError(f"{name} must be a non-empty 1-D sequence, got shape {arr.shape}")
    if arr.size > MAX_COEFFICIENTS:
        raise ModelError(f"{name} has {arr.size} coefficients (degree {arr.size - 1}); at "
                         f"most {MAX_COEFFICIENTS} (degree {MAX_COEFFICIENTS - 1}) are allowed")
    if not np.all(np.isfinite(arr)):
        raise ModelError(f"{name} has a non-finite coefficient: {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def _horner(coefficients: np.ndarray, x: ca.SX) -> ca.SX:
    import casadi as ca

    acc = ca.SX(float(coefficients[-1]))
    for c in coefficients[-2::-1]:
        acc = acc * x + float(c)
    return acc


def _out(value: np.ndarray) -> np.ndarray | float:
    return float(value) if np.ndim(value) == 0 else value


