"""Static force laws of pneumatic muscles from the literature, a transmission whose lever
may change with the angle, and the antagonistic pair built from them: the plants of the
actuator corpus (:func:`recopt.plant.actuator_corpus`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from functools import cached_property
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ConfigurationError
from ._antagonistic_joint import AntagonisticJoint, check_chamber
from ._hysteresis import MaxwellSlip

__all__ = [
    "FESTO_DMSP20_FORCE_TABLE",
    "AntagonisticMusclePair",
    "CamTransmission",
    "ChouHannafordMuscle",
    "Muscle",
    "TabulatedMuscle",
    "TonduLopezMuscle",
    "festo_dmsp20_muscle",
]

_BAR = 1e5  # Pa per bar


def _slack_ramp(u: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """``w ln(1 + e^(u/w))`` and its derivative: a ramp max(u, 0) smoothed over ``w``."""
    z = u / width
    return width * np.logaddexp(0.0, z), 0.5 * (1.0 + np.tanh(0.5 * z))


def _check_positive(owner: object, names: tuple[str, ...]) -> None:
    for name in names:
        value = getattr(owner, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ConfigurationError(f"{type(owner).__name__}.{name} must be positive and "
                                     f"finite, got {value!r}")


def _check_finite_numbers(owner: object) -> None:
    for f in fields(owner):  # type: ignore[arg-type]
        value = getattr(owner, f.name)
        if isinstance(value, (int, float)) and not math.isfinite(value):
            raise ConfigurationError(f"{type(owner).__name__}.{f.name} must be finite, got "
                                     f"{value!r}")


@runtime_checkable
class Muscle(Protocol):
    """What :class:`AntagonisticMusclePair` needs of a muscle's static force law.

    Contraction ratio ε = (L₀ − L)/L₀ (dimensionless, positive when the muscle is shorter
    than at rest), pressure in bar (gauge), force in N (positive: pulling).
    """

    @property
    def length(self) -> float:
        """Rest length L₀ of the muscle, m."""
        ...

    @property
    def contraction_limits(self) -> tuple[float, float]:
        """The contractions (low, high) the force law is valid over (dimensionless)."""
        ...

    def force(self, pressure: ArrayLike,
              contraction: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Force (N) and its derivative with respect to the contraction (N per unit ε).

        Parameters
        ----------
        pressure : array_like
            Muscle pressure in bar (gauge).
        contraction : array_like
            Contraction ratio ε (dimensionless).
        """
        ...

    def threshold(self, contraction: ArrayLike) -> np.ndarray:
        """Pressure below which the muscle is slack at that contraction, bar."""
        ...


@dataclass(frozen=True)
class TonduLopezMuscle:
    r"""Tondu & Lopez's static McKibben model, with the slack of a real muscle.

    Tondu, B. and Lopez, P. (2000), *Modeling and control of McKibben artificial muscle
    robot actuators*, IEEE Control Systems Magazine 20(2), 15–38: the ideal cylinder of
    Chou–Hannaford with a correction ``k`` for the conical ends of a real muscle, in N::

        F(p, ε) = (π D₀²/4) · 10⁵ · s(p − p_th(ε)) · [a (1 − k ε)² − b],
        a = 3 / tan² α₀,  b = 1 / sin² α₀

    (``D₀`` the rest diameter, ``α₀`` the braid angle at rest). The membrane must be
    stretched against the braid before the muscle tensions: below the threshold
    ``p_th(ε) = p₀ + c_th ε`` (bar) it is slack; ``s(u) = w ln(1 + e^(u/w))`` is the
    smoothed ramp of :class:`recopt.plant.VirtualMusclePair` (``w`` bar wide).

    Parameters
    ----------
    length : float
        ``L₀``: rest length, m.
    diameter : float
        ``D₀``: rest diameter, m.
    braid_angle : float
        ``α₀``: braid angle at rest, rad (between 0 and the neutral 54.7°).
    end_correction : float
        ``k``: the end-effect correction (dimensionless, ≥ 1).
    threshold0 : float
        ``p₀``: threshold pressure of the uncontracted muscle, bar.
    threshold_slope : float
        ``c_th``: rise of the threshold per unit contraction, bar.
    slack_width : float
        ``w``: width of the slack-to-taut transition, bar.
    """

    length: float = 0.30
    diameter: float = 0.020
    braid_angle: float = math.radians(23.0)
    end_correction: float = 1.25
    threshold0: float = 0.20
    threshold_slope: float = 6.0
    slack_width: float = 0.05

    def __post_init__(self) -> None:
        _check_finite_numbers(self)
        _check_positive(self, ("length", "diameter", "end_correction", "slack_width"))
        if not 0 < self.braid_angle < math.radians(54.7):
            raise ConfigurationError(f"{type(self).__name__}.braid_angle must lie between 0 "
                                     "and the neutral 54.7° (a muscle that contracts), got "
                                     f"{self.braid_angle!r} rad")

    def _ab(self) -> tuple[float, float]:
        t, s = math.tan(self.braid_angle), math.sin(self.braid_angle)
        return 3.0 / (t * t), 1.0 / (s * s)

    @property
    def contraction_limits(self) -> tuple[float, float]:
        """(0, the contraction at which the force vanishes at any pressure)."""
        a, b = self._ab()
        return (0.0, (1.0 - math.sqrt(b / a)) / self.end_correction)

    def threshold(self, contraction: ArrayLike) -> np.ndarray:
        """Threshold pressure ``p₀ + c_th ε`` in bar at contraction ε (dimensionless)."""
        return self.threshold0 + self.threshold_slope * np.asarray(contraction, dtype=float)

    def force(self, pressure: ArrayLike,
              contraction: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Force (N) and ∂F/∂ε (N per unit contraction).

        Parameters
        ----------
        pressure : array_like
            Muscle pressure in bar (gauge).
        contraction : array_like
            Contraction ratio ε (dimensionless).
        """
        p = np.asarray(pressure, dtype=float)
        eps = np.asarray(contraction, dtype=float)
        a, b = self._ab()
        k = self.end_correction
        area = 0.25 * math.pi * self.diameter ** 2 * _BAR  # N per bar
        shape = a * (1.0 - k * eps) ** 2 - b
        dshape = -2.0 * a * k * (1.0 - k * eps)
        ramp, dramp = _slack_ramp(p - self.threshold(eps), self.slack_width)
        return (area * ramp * shape,
                area * (ramp * dshape - self.threshold_slope * dramp * shape))


@dataclass(frozen=True)
class ChouHannafordMuscle:
    r"""Chou & Hannaford's static McKibben model with the bladder's wall thickness, and a
    slack threshold.

    Chou, C.-P. and Hannaford, B. (1996), *Measurement and modeling of McKibben pneumatic
    artificial muscles*, IEEE Transactions on Robotics and Automation 12(1), 90–102. From
    the conservation of energy of a braided cylinder of fibre length ``b`` wound ``n`` times
    (``D_n = b/(nπ)``, the diameter the braid would have at a braid angle of 90°), at braid
    angle θ_b with ``cos θ_b = L/b``, the force in N is::

        F = (π D_n²/4) p′ (3 cos² θ_b − 1) + π p′ [D_n t_k (2 sin θ_b − 1/sin θ_b) − t_k²]

    the first term the thin-walled ideal, the second the correction for a bladder of wall
    thickness ``t_k`` (it lowers the force). In the rest length and braid angle:
    ``cos θ_b = (1 − ε) cos α₀`` and ``D_n = D₀/sin α₀`` (``D₀`` the rest diameter), so the
    ideal term is Tondu–Lopez's with k = 1. ``p′`` is the pressure that acts on the braid:
    here the gauge pressure less the membrane's threshold, smoothed,
    ``p′ = s(p − p₀ − c_th ε)`` (bar, as in :class:`TonduLopezMuscle`; Chou–Hannaford
    measured that threshold as the muscle's "dead zone" but did not model it).

    Parameters
    ----------
    length : float
        ``L₀``: rest length, m.
    diameter : float
        ``D₀``: rest diameter, m.
    braid_angle : float
        ``α₀``: braid angle at rest, rad.
    wall_thickness : float
        ``t_k``: thickness of the bladder wall, m (≥ 0).
    threshold0 : float
        ``p₀``: threshold pressure of the uncontracted muscle, bar.
    threshold_slope : float
        ``c_th``: rise of the threshold per unit contraction, bar.
    slack_width : float
        ``w``: width of the slack-to-taut transition, bar.
    """

    length: float = 0.15
    diameter: float = 0.0125
    braid_angle: float = math.radians(20.0)
    wall_thickness: float = 0.0016
    threshold0: float = 0.10
    threshold_slope: float = 2.0
    slack_width: float = 0.05

    def __post_init__(self) -> None:
        _check_finite_numbers(self)
        _check_positive(self, ("length", "diameter", "slack_width"))
        if not 0 < self.braid_angle < math.radians(54.7):
            raise ConfigurationError(f"{type(self).__name__}.braid_angle must lie between 0 "
                                     "and the neutral 54.7° (a muscle that contracts), got "
                                     f"{self.braid_angle!r} rad")
        # at rest the force per bar is π/4 · D₀²/sin²α₀ · … and falls to exactly 0 as the
        # wall fills the tube (t_k → D₀/2): any thinner wall leaves a pulling muscle
        if not 0 <= self.wall_thickness < 0.5 * self.diameter:
            raise ConfigurationError(f"{type(self).__name__}.wall_thickness must lie in "
                                     f"[0, diameter/2), got {self.wall_thickness!r} m")

    def _shape(self, eps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Force per bar acting on the braid (N/bar) and its ε-derivative."""
        c0 = math.cos(self.braid_angle)
        dn = self.diameter / math.sin(self.braid_angle)
        t = self.wall_thickness
        cos_b = (1.0 - eps) * c0
        sin_b = np.sqrt(1.0 - cos_b ** 2)
        dcos = -c0
        dsin = -cos_b * dcos / sin_b
        ideal = 0.25 * math.pi * dn ** 2 * (3.0 * cos_b ** 2 - 1.0)
        dideal = 0.25 * math.pi * dn ** 2 * 6.0 * cos_b * dcos
        wall = math.pi * (dn * t * (2.0 * sin_b - 1.0 / sin_b) - t * t)
        dwall = math.pi * dn * t * (2.0 + 1.0 / sin_b ** 2) * dsin
        return _BAR * (ideal + wall), _BAR * (dideal + dwall)

    @cached_property
    def _zero_force_contraction(self) -> float:
        # the first contraction where the force per bar is no longer positive (the wall
        # term moves it beyond the ideal cylinder's 3 cos² θ_b = 1): a grid, then bisection
        grid = np.linspace(0.0, 0.999, 1000)
        after = np.flatnonzero(self._shape(grid)[0] <= 0)
        if after.size == 0:
            return float(grid[-1])
        lo, hi = float(grid[after[0] - 1]), float(grid[after[0]])
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self._shape(np.array(mid))[0] > 0 else (lo, mid)
        return lo

    @property
    def contraction_limits(self) -> tuple[float, float]:
        """(0, the contraction at which the force vanishes at any pressure)."""
        return (0.0, self._zero_force_contraction)

    def threshold(self, contraction: ArrayLike) -> np.ndarray:
        """Threshold pressure ``p₀ + c_th ε`` in bar at contraction ε (dimensionless)."""
        return self.threshold0 + self.threshold_slope * np.asarray(contraction, dtype=float)

    def force(self, pressure: ArrayLike,
              contraction: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Force (N) and ∂F/∂ε (N per unit contraction).

        Parameters
        ----------
        pressure : array_like
            Muscle pressure in bar (gauge).
        contraction : array_like
            Contraction ratio ε (dimensionless).
        """
        p = np.asarray(pressure, dtype=float)
        eps = np.asarray(contraction, dtype=float)
        shape, dshape = self._shape(eps)
        ramp, dramp = _slack_ramp(p - self.threshold(eps), self.slack_width)
        return ramp * shape, ramp * dshape - self.threshold_slope * dramp * shape


#: Force of a Festo fluidic muscle DMSP-20 (inner diameter 20 mm), N, against its
#: contraction ratio (dimensionless, negative: stretched), one curve per pressure (bar):
#: the force–contraction diagram of Festo's data sheet *Fluidic Muscle DMSP/MAS*, as
#: digitised by the Agile and Adaptive Robotics Lab (Portland State University) for their
#: bipedal robot (github.com/Agile-and-Adaptive-Robotics/Bipedal_Robot,
#: ``Code/Matlab/Functions/FestoLookup.m``, commit 05ce5e1). Negative forces are the
#: membrane pushing back: a muscle on a cable cannot push, it goes slack.
FESTO_DMSP20_FORCE_TABLE: dict[float, tuple[tuple[float, ...], tuple[float, ...]]] = {
    0.0: ((-0.04, -0.03, -0.02, -0.01, 0.0, 0.03, 0.125, 0.25),
          (684.0, 416.0, 229.0, 96.0, 0.0, -160.0, -270.0, -287.0)),
    1.0: ((-0.04, -0.03, -0.02, -0.01, 0.0, 0.02, 0.06, 0.17, 0.25),
          (940.0, 672.0, 486.0, 352.0, 253.0, 123.0, -8.0, -147.0, -218.0)),
    2.0: ((-0.04, -0.02, -0.01, 0.01, 0.05, 0.12, 0.155, 0.25),
          (1194.0, 743.0, 608.0, 429.0, 240.0, 112.0, 8.7, -150.0)),
    3.0: ((-0.04, -0.03, -0.01, 0.01, 0.04, 0.12, 0.21, 0.25),
          (1451.0, 1187.0, 864.0, 678.0, 507.0, 241.0, 13.0, -84.0)),
    4.0: ((-0.04, -0.02, 0.0, 0.01, 0.04, 0.09, 0.16, 0.24, 0.25),
          (1707.0, 1257.0, 1012.0, 926.0, 737.0, 518.0, 271.0, 13.0, -19.0)),
    5.0: ((-0.04, -0.02, 0.0, 0.01, 0.04, 0.08, 0.13, 0.195, 0.22, 0.25),
          (1963.0, 1514.0, 1264.0, 1173.0, 966.0, 756.0, 531.0, 262.0, 162.0, 45.0)),
    6.0: ((-0.04, 0.0, 0.035, 0.065, 0.11, 0.25),
          (2219.0, 1515.0, 1228.0, 1040.0, 791.0, 107.0)),
}


@dataclass(frozen=True)
class TabulatedMuscle:
    r"""A muscle whose force is read from a measured force–contraction table.

    Each pressure's curve is interpolated in the contraction by a monotone cubic (PCHIP,
    Fritsch–Carlson, so no overshoot between the digitised points), the curves linearly in
    pressure (the map is the table's between its pressures; above the top curve it is
    extrapolated linearly), and the tension is the smoothed positive part, in N::

        F(p, ε) = w_F ln(1 + exp(F_table(p, ε)/w_F))

    (``w_F`` N wide): a muscle on a cable does not push; where the table is negative the
    muscle is slack. The threshold pressure is where ``F_table`` crosses zero.

    Parameters
    ----------
    table : dict
        Pressure (bar) → (contractions, forces in N), as :data:`FESTO_DMSP20_FORCE_TABLE`;
        at least two pressures, each curve with increasing contractions, forces that do not
        decrease with pressure at a given contraction.
    length : float
        ``L₀``: rest length, m (the table's contraction is relative, so any length).
    slack_force : float
        ``w_F``: width of the slack-to-taut transition, N.
    contraction_range : (float, float)
        The contractions the pair may use, within every curve's digitised span.
    """

    table: dict[float, tuple[tuple[float, ...], tuple[float, ...]]] = field(
        default_factory=lambda: dict(FESTO_DMSP20_FORCE_TABLE), hash=False)
    length: float = 0.30
    slack_force: float = 2.0
    contraction_range: tuple[float, float] = (0.0, 0.25)

    def __post_init__(self) -> None:
        _check_positive(self, ("length", "slack_force"))
        if len(self.table) < 2:
            raise ConfigurationError("TabulatedMuscle.table needs at least two pressures")
        lo, hi = self.contraction_range
        for p, (eps, force) in self.table.items():
            e, f = np.asarray(eps, dtype=float), np.asarray(force, dtype=float)
            if (e.ndim != 1 or e.shape != f.shape or e.size < 2 or not math.isfinite(p)
                    or not np.all(np.isfinite(e)) or not np.all(np.isfinite(f))
                    or np.any(np.diff(e) <= 0)):
                raise ConfigurationError(f"TabulatedMuscle.table[{p!r}] must be two equally "
                                         "long finite sequences, contractions increasing")
            if not e[0] <= lo < hi <= e[-1]:
                raise ConfigurationError(
                    f"TabulatedMuscle.contraction_range {self.contraction_range!r} leaves the "
                    f"curve at {p!r} bar, digitised over {float(e[0])!r}..{float(e[-1])!r}")
        grid = np.linspace(lo, hi, 201)
        values = self._curves(grid)
        if np.any(np.diff(values, axis=0) < 0):
            raise ConfigurationError("TabulatedMuscle.table: the force falls with pressure "
                                     "somewhere in the contraction range")

    @cached_property
    def _pressures(self) -> np.ndarray:
        return np.array(sorted(self.table), dtype=float)

    @cached_property
    def _curves_poly(self) -> tuple[Any, Any]:
        """Every curve's PCHIP as one vector-valued piecewise cubic on the union of the
        curves' breakpoints (one evaluation gives all curves), and its ε-derivative."""
        from scipy.interpolate import PchipInterpolator, PPoly

        curves = [PchipInterpolator(np.asarray(self.table[p][0], dtype=float),
                                    np.asarray(self.table[p][1], dtype=float))
                  for p in self._pressures]
        lo = max(float(c.x[0]) for c in curves)
        hi = min(float(c.x[-1]) for c in curves)
        x = np.unique(np.concatenate([c.x for c in curves]))
        x = x[(x >= lo) & (x <= hi)]
        left = x[:-1]  # within each union interval every curve is one cubic: its Taylor
        coef = np.stack([np.stack([c(left, 3) / 6.0, c(left, 2) / 2.0, c(left, 1), c(left)])
                         for c in curves], axis=-1)  # (4, intervals, curves)
        poly = PPoly(coef, x, extrapolate=True)
        return poly, poly.derivative()

    def _curves(self, eps: np.ndarray, nu: int = 0) -> np.ndarray:
        """Each curve's force (N) or its ε-derivative (``nu`` = 1) at ``eps``:
        shape (n_pressures, …)."""
        values = self._curves_poly[nu](eps)
        return np.moveaxis(values, -1, 0)

    def _raw(self, pressure: np.ndarray,
             eps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The table's force (N) at (p, ε), linear in p between curves, and ∂/∂ε."""
        p, e = np.broadcast_arrays(pressure, eps)
        ps = self._pressures
        i = np.clip(np.searchsorted(ps, p, side="right") - 1, 0, ps.size - 2)
        w = (p - ps[i]) / (ps[i + 1] - ps[i])
        f, df = self._curves(e), self._curves(e, 1)
        take = np.take_along_axis
        lo, hi = take(f, i[None], 0)[0], take(f, i[None] + 1, 0)[0]
        dlo, dhi = take(df, i[None], 0)[0], take(df, i[None] + 1, 0)[0]
        return lo + w * (hi - lo), dlo + w * (dhi - dlo)

    @property
    def contraction_limits(self) -> tuple[float, float]:
        """The contraction range the table is used over (dimensionless)."""
        return (float(self.contraction_range[0]), float(self.contraction_range[1]))

    def threshold(self, contraction: ArrayLike) -> np.ndarray:
        """Pressure (bar) at which the table's force crosses zero at contraction ε
        (dimensionless); the lowest pressure of the table where it is already positive."""
        eps = np.atleast_1d(np.asarray(contraction, dtype=float))
        f = self._curves(eps.ravel())  # (n_p, n)
        ps = self._pressures
        out = np.full(eps.size, np.inf)
        for j in range(eps.size):
            col = f[:, j]
            if col[0] >= 0:
                out[j] = ps[0]
                continue
            k = int(np.argmax(col >= 0)) if np.any(col >= 0) else ps.size - 1
            out[j] = ps[k - 1] + (ps[k] - ps[k - 1]) * (-col[k - 1]) / (col[k] - col[k - 1])
        return out.reshape(np.shape(contraction))

    def force(self, pressure: ArrayLike,
              contraction: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Force (N) and ∂F/∂ε (N per unit contraction).

        Parameters
        ----------
        pressure : array_like
            Muscle pressure in bar (gauge).
        contraction : array_like
            Contraction ratio ε (dimensionless).
        """
        raw, draw = self._raw(np.asarray(pressure, dtype=float),
                              np.asarray(contraction, dtype=float))
        ramp, dramp = _slack_ramp(raw, self.slack_force)
        return ramp, dramp * draw


def festo_dmsp20_muscle(length: float = 0.30) -> TabulatedMuscle:
    """A Festo DMSP-20 fluidic muscle from its data sheet's force map
    (:data:`FESTO_DMSP20_FORCE_TABLE`), over contractions 0–25 %.

    Parameters
    ----------
    length : float
        Rest length, m (the DMSP-20-300 of Martens & Boblan's measurements: 0.30 m).

    Returns
    -------
    TabulatedMuscle
    """
    return TabulatedMuscle(length=length)


@dataclass(frozen=True)
class CamTransmission:
    r"""How the muscles' cables turn the joint: a pulley, or a pair of mirrored cams.

    The lever arm of muscle 2 (which pulls θ up) and of muscle 1 (which pulls it down)::

        r₂(θ) = r₀ (1 + c sin θ),   r₁(θ) = r₀ (1 − c sin θ)

    and the cable each winds or unwinds from θ = 0 is the integral of its lever,
    ``u₂(θ) = r₀ (θ + c (1 − cos θ))``, ``u₁(θ) = r₀ (θ − c (1 − cos θ))`` (m). Each
    muscle's lever grows as it shortens, which offsets its falling force (a variable-radius
    pulley). ``c = 0`` is a circular pulley of radius ``r₀``.

    Parameters
    ----------
    radius : float
        ``r₀``: lever arm at θ = 0, m.
    eccentricity : float
        ``c``: relative change of the lever per unit sin θ, ``|c| < 1``.
    """

    radius: float = 0.030
    eccentricity: float = 0.0

    def __post_init__(self) -> None:
        _check_finite_numbers(self)
        _check_positive(self, ("radius",))
        if not abs(self.eccentricity) < 1:
            raise ConfigurationError(f"CamTransmission.eccentricity must lie in (−1, 1), got "
                                     f"{self.eccentricity!r}")

    def arm(self, chamber: int, theta: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Lever arm of a muscle (m) and its derivative dr/dθ (m/rad).

        Parameters
        ----------
        chamber : {1, 2}
            Muscle number.
        theta : array_like
            Joint angle in rad.
        """
        check_chamber(chamber)
        th = np.asarray(theta, dtype=float)
        c = self.eccentricity if chamber == 2 else -self.eccentricity
        return self.radius * (1.0 + c * np.sin(th)), self.radius * c * np.cos(th)

    def travel(self, chamber: int, theta: ArrayLike) -> np.ndarray:
        """Cable wound onto the joint by muscle ``chamber``'s side from θ = 0, m.

        Parameters
        ----------
        chamber : {1, 2}
            Muscle number.
        theta : array_like
            Joint angle in rad.
        """
        check_chamber(chamber)
        th = np.asarray(theta, dtype=float)
        c = self.eccentricity if chamber == 2 else -self.eccentricity
        return self.radius * (th + c * (1.0 - np.cos(th)))


@dataclass(frozen=True)
class AntagonisticMusclePair(AntagonisticJoint):
    r"""Two muscles pulling a joint against each other through a transmission.

    Muscle 2 shortens as θ grows, muscle 1 lengthens; at θ = 0 they are pre-contracted
    to ``ε₀,₁``, ``ε₀,₂``::

        ε₂ = ε₀,₂ + u₂(θ)/L₂,   ε₁ = ε₀,₁ − u₁(θ)/L₁
        T(θ, p₁, p₂, θ̇) = r₂(θ) F₂(p₂, ε₂) − r₁(θ) F₁(p₁, ε₁) − k_p θ + τ_f(θ̇, p₁, p₂)
        K = −∂T/∂θ = −r₂′F₂ − r₂² ∂F₂/∂ε / L₂ + r₁′F₁ − r₁² ∂F₁/∂ε / L₁ + k_p

    with the transmission's levers ``rᵢ`` and cable travel ``uᵢ``
    (:class:`CamTransmission`), each muscle's force law ``Fᵢ`` (any :class:`Muscle`), a
    passive spring ``k_p`` and the braid's friction ``τ_f = −s (F_c + F_p (p₁ + p₂))``
    as for :class:`recopt.plant.VirtualMusclePair` (which is this pair with two equal
    :class:`TonduLopezMuscle` on a pulley). Same interface as that plant, so
    :class:`recopt.VirtualRig` measures it and the simulator runs it.

    Parameters
    ----------
    muscle1, muscle2 : Muscle
        The force laws of muscle 1 (pulls θ down) and muscle 2 (pulls θ up).
    transmission : CamTransmission
        Levers and cable travel.
    pre_contraction1, pre_contraction2 : float
        ``ε₀,ᵢ``: each muscle's contraction at θ = 0.
    theta_lo, theta_hi : float
        Working range in rad.
    k_passive : float
        ``k_p``: passive joint stiffness, N·m/rad.
    friction_coulomb : float
        ``F_c``: Coulomb friction, N·m.
    friction_pressure : float
        ``F_p``: pressure-proportional friction, N·m/bar.
    friction_velocity : float
        ``ω_ε``: velocity scale of the smoothed sign, rad/s.
    hysteresis : MaxwellSlip or None
        The friction's memory (see :class:`recopt.plant.VirtualSREC`).
    """

    muscle1: Muscle = field(default_factory=TonduLopezMuscle)
    muscle2: Muscle = field(default_factory=TonduLopezMuscle)
    transmission: CamTransmission = field(default_factory=CamTransmission)
    pre_contraction1: float = 0.10
    pre_contraction2: float = 0.10
    theta_lo: float = math.radians(-30.0)
    theta_hi: float = math.radians(30.0)
    k_passive: float = 1.0
    friction_coulomb: float = 0.30
    friction_pressure: float = 0.06
    friction_velocity: float = 1e-3
    hysteresis: MaxwellSlip | None = field(default_factory=MaxwellSlip)

    def __post_init__(self) -> None:
        _check_finite_numbers(self)
        for name in ("muscle1", "muscle2"):
            if not isinstance(getattr(self, name), Muscle):
                raise ConfigurationError(f"AntagonisticMusclePair.{name} must be a muscle "
                                         f"force law, got {getattr(self, name)!r}")
        if not isinstance(self.transmission, CamTransmission):
            raise ConfigurationError("AntagonisticMusclePair.transmission must be a "
                                     f"CamTransmission, got {self.transmission!r}")
        if self.hysteresis is not None and not isinstance(self.hysteresis, MaxwellSlip):
            raise ConfigurationError("AntagonisticMusclePair.hysteresis must be a "
                                     f"MaxwellSlip or None, got {self.hysteresis!r}")
        if not self.theta_hi > self.theta_lo:
            raise ConfigurationError(f"AntagonisticMusclePair needs theta_hi > theta_lo, got "
                                     f"{self.theta_lo!r}..{self.theta_hi!r}")
        if not max(abs(self.theta_lo), abs(self.theta_hi)) < math.pi / 2:
            raise ConfigurationError("AntagonisticMusclePair: the range must lie within "
                                     "±90° (the cams' levers are defined there)")
        th = np.linspace(self.theta_lo, self.theta_hi, 201)
        for c in (1, 2):
            eps = self.contraction(c, th)
            lo, hi = getattr(self, f"muscle{c}").contraction_limits
            if float(eps.min()) < lo or float(eps.max()) >= hi:
                raise ConfigurationError(
                    f"AntagonisticMusclePair: muscle {c}'s contraction over the range is "
                    f"{float(eps.min()):.3f}..{float(eps.max()):.3f}; its force law holds "
                    f"over {lo:.3f}..{hi:.3f} (a muscle cannot push, nor contract beyond "
                    "its braid's limit)")

    def contraction(self, chamber: int, theta: ArrayLike) -> np.ndarray:
        """Contraction ratio εᵢ(θ) of one muscle (dimensionless).

        Parameters
        ----------
        chamber : {1, 2}
            Muscle number.
        theta : array_like
            Joint angle in rad.
        """
        check_chamber(chamber)
        if chamber == 2:
            return self.pre_contraction2 + self.transmission.travel(2, theta) / self.muscle2.length
        return self.pre_contraction1 - self.transmission.travel(1, theta) / self.muscle1.length

    def threshold(self, chamber: int, theta: ArrayLike) -> np.ndarray:
        """Pressure below which muscle ``chamber`` is slack at angle θ, bar.

        Parameters
        ----------
        chamber : {1, 2}
            Muscle number.
        theta : array_like
            Joint angle in rad.
        """
        muscle = self.muscle2 if chamber == 2 else self.muscle1
        return muscle.threshold(self.contraction(chamber, theta))

    def muscle_force(self, chamber: int, theta: ArrayLike,
                     pressure: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Force of one muscle (N) and its derivative with respect to θ (N/rad).

        Parameters
        ----------
        chamber : {1, 2}
            Muscle number.
        theta : array_like
            Joint angle in rad.
        pressure : array_like
            Muscle pressure in bar (gauge).
        """
        check_chamber(chamber)
        th = np.asarray(theta, dtype=float)
        muscle = self.muscle2 if chamber == 2 else self.muscle1
        r, _ = self.transmission.arm(chamber, th)
        deps = (1.0 if chamber == 2 else -1.0) * r / muscle.length
        f, df = muscle.force(pressure, self.contraction(chamber, th))
        return f, df * deps

    def active_torque(self, chamber: int, theta: ArrayLike, pressure: ArrayLike) -> np.ndarray:
        """Torque of one muscle in its working direction, N·m.

        Parameters
        ----------
        chamber : {1, 2}
            Muscle number.
        theta : array_like
            Joint angle in rad.
        pressure : array_like
            Muscle pressure in bar (gauge).
        """
        r, _ = self.transmission.arm(chamber, theta)
        return r * self.muscle_force(chamber, theta, pressure)[0]

    def _passive_torque(self, theta: np.ndarray) -> np.ndarray:
        return -self.k_passive * theta

    def _stiffness(self, th: np.ndarray, p1: ArrayLike, p2: ArrayLike) -> np.ndarray:
        """−∂T/∂θ without friction, N·m/rad (see :meth:`joint_stiffness`)."""
        out = np.asarray(self.k_passive, dtype=float)
        for c, p, sign in ((1, p1, -1.0), (2, p2, 1.0)):
            r, dr = self.transmission.arm(c, th)
            f, df = self.muscle_force(c, th, p)
            out = out - sign * (dr * f + r * df)
        return out
