"""The hysteresis observer: the measured joint angle → the friction branch z ∈ [−1, 1] that
a direction-aware model (``recopt.fit(..., hysteresis=True)``) and the allocator's
``branch`` argument take. Plain floats, no allocation per call; the C export has the same
state and update (``recopt_observer_init``/``recopt_observer_update``), bit for bit.

Two stages:

1. **Play operator** (backlash) of half-width ``deadband`` b on the measured angle: its
   output y moves only when θ leaves [y − b, y + b], and then by as much as it left. Sensor
   noise inside ±b never moves y, so the branch does not chatter at rest. Choose b a few
   times the angle noise's standard deviation (4σ: a Gaussian sample leaves ±b once in
   ≈ 16,000).
2. **Dahl state** of presliding width w on the travel: dz/dθ = (1 − z·sgn(dθ))/w,
   integrated exactly over each step, ``z ← s − (s − z)·exp(−|u|/w)`` with s = sgn(u) and
   u the step's travel. While y keeps its direction, u = dy (y trails θ by b). The first
   move of y in a new direction confirms a reversal after θ has travelled 2b (b from a
   fresh start) back from its extreme: that step's travel is u = dy + 2b·s (dy + b·s), so
   the branch catches up with the travel the deadband held back instead of lagging 2b
   behind for the rest of the turn-over. After a reversal z turns from ∓1 to ±1 within a
   few w of travel, as the friction of a presliding contact does; at rest it holds.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import ConfigurationError
from ._input import real  # the allocator's rule for what is a number
from .kernels.pipeline import ABSURD  # as the allocator (and the C, which generates it from there)

__all__ = ["HysteresisObserver"]


class HysteresisObserver:
    """Branch variable z ∈ [−1, 1] from the measured angle (see the module docstring).

    z = +1: the joint has been moving toward larger angles (friction holds the torque below
    the centre model), −1 the other way, 0 the centre (the state of a fresh observer).

    Parameters
    ----------
    width : float
        Presliding width w of the Dahl state, rad (> 0): z covers 1 − e⁻¹ ≈ 63 % of the way
        to the new branch after w of travel past the deadband.
    deadband : float
        Half-width b of the play operator, rad (≥ 0); a few times the angle sensor's noise.
    branch : float
        Initial z in [−1, 1].

    Examples
    --------
    >>> obs = HysteresisObserver(width=0.005, deadband=0.001)
    >>> z = obs.update(0.30)   # in the loop, once per sample: then allocate(..., branch=z)
    """

    def __init__(self, width: float, deadband: float = 0.0, branch: float = 0.0) -> None:
        if not (isinstance(width, (int, float)) and math.isfinite(width) and width > 0):
            raise ConfigurationError(f"HysteresisObserver: width must be a positive angle in "
                                     f"rad, got {width!r}")
        if not (isinstance(deadband, (int, float)) and math.isfinite(deadband)
                and deadband >= 0):
            raise ConfigurationError(f"HysteresisObserver: deadband must be an angle >= 0 in "
                                     f"rad, got {deadband!r}")
        self.width = float(width)
        self.deadband = float(deadband)
        #: The width fit's summary (:meth:`fit`), else None.
        self.fit_info: dict[str, float] | None = None
        self.reset(branch=branch)

    @classmethod
    def fit(cls, model: Any, reversal: Any, deadband: float = 0.0) -> HysteresisObserver:
        """An observer whose presliding width is fitted to a measured reversal.

        The centre model's torque is subtracted from the measured presliding curve
        (:meth:`recopt.plant.VirtualRig.measure_reversal` or a real rig's captures after a
        reversal), which leaves the friction's turn-over −H·z(Δ) plus the model's small
        error; the Dahl curve z(Δ) = 1 − 2·exp(−Δ/w) from the decreasing branch is fitted
        to it by least squares (``scipy.optimize.least_squares``) for w, the band H
        (:meth:`RECModel.band_torque` if the model has a band, else fitted too) and a
        constant offset. The fit is stored as ``fit_info`` (width rad, band N·m, RMSE N·m).

        Parameters
        ----------
        model : RECModel
            The fitted model (its centre torque, and band if it has one).
        reversal : ReversalMeasurement
            ``theta`` (rad, increasing from the reversal point), ``torque`` (N·m), ``p1``,
            ``p2`` (bar).
        deadband : float
            The observer's deadband, rad (set from the angle sensor's noise; not fitted).

        Raises
        ------
        ConfigurationError
            If the measurement has fewer than 5 captures, is not increasing from its first
            angle, or shows no turn-over (the fitted band is not positive).
        """
        from scipy.optimize import least_squares

        theta = np.asarray(reversal.theta, dtype=float)
        torque = np.asarray(reversal.torque, dtype=float)
        if theta.ndim != 1 or theta.size < 5 or torque.shape != theta.shape:
            raise ConfigurationError(f"HysteresisObserver.fit needs at least 5 captures after "
                                     f"the reversal, got {theta.size}")
        if not (np.all(np.isfinite(theta)) and np.all(np.isfinite(torque))
                and np.all(np.diff(theta) > 0)):
            raise ConfigurationError("HysteresisObserver.fit needs finite captures at angles "
                                     "increasing from the reversal point")
        travel = theta - theta[0]
        resid = torque - np.asarray(model.torque(theta, reversal.p1, reversal.p2), float)
        band = np.asarray(model.band_torque(theta, reversal.p1, reversal.p2), float)
        fixed = bool(getattr(model, "has_band", False))

        def curve(x: np.ndarray) -> np.ndarray:
            w = math.exp(x[0])
            h = band if fixed else x[2]
            return x[1] - h * (1.0 - 2.0 * np.exp(-travel / w))

        span = float(travel[-1])
        h0 = 0.5 * float(np.ptp(resid))
        x0 = [math.log(span / 10), float(resid[-1] + (band[-1] if fixed else h0))]
        if not fixed:
            x0.append(h0)
        sol = least_squares(lambda x: curve(x) - resid, x0)
        width = math.exp(float(sol.x[0]))
        amplitude = float(np.mean(band)) if fixed else float(sol.x[2])
        if not amplitude > 0:
            raise ConfigurationError(f"HysteresisObserver.fit: the captures show no friction "
                                     f"turn-over (fitted band {amplitude:.3g} N·m)")
        obs = cls(width, deadband)
        obs.fit_info = {"width_rad": width, "band_nm": amplitude,
                        "rmse_nm": float(np.sqrt(np.mean(sol.fun ** 2)))}
        return obs

    def reset(self, theta: float | None = None, branch: float = 0.0) -> None:
        """Start again.

        Parameters
        ----------
        theta : float, optional
            The angle (rad) the play operator is centred on; default the first angle
            :meth:`update` sees.
        branch : float
            The branch z to start from, in [−1, 1].

        Raises
        ------
        ConfigurationError
            If ``branch`` is not in [−1, 1] or ``theta`` is not finite.
        """
        if not (isinstance(branch, (int, float)) and -1.0 <= branch <= 1.0):
            raise ConfigurationError(f"HysteresisObserver: branch must be in [-1, 1], got "
                                     f"{branch!r}")
        if theta is not None and not math.isfinite(real(theta)):
            raise ConfigurationError(f"HysteresisObserver: theta must be finite, got {theta!r}")
        self._z = float(branch)
        self._y = 0.0 if theta is None else real(theta)
        self._started = theta is not None
        self._dir = 0.0  # direction of y's last move (0: none yet)

    @property
    def branch(self) -> float:
        """The current z ∈ [−1, 1]."""
        return self._z

    @property
    def play_output(self) -> float:
        """The play operator's output y in rad (NaN before the first angle)."""
        return self._y if self._started else math.nan

    def update(self, theta: float) -> float:
        """Advance by one measured angle and return z. Never raises: an angle that is not
        a real number (text, complex, None, a number too large for a float; the rule of
        :meth:`Allocator.allocate`), not finite or beyond 1e9 is ignored and the last z
        returned.

        Parameters
        ----------
        theta : float
            The measured joint angle, rad.
        """
        th = theta if type(theta) is float else real(theta)
        if not -ABSURD <= th <= ABSURD:  # not a measurement: ignored
            return self._z
        if not self._started:
            self._y = th
            self._started = True
            return self._z
        b = self.deadband
        if th > self._y + b:
            d = th - b - self._y
        elif th < self._y - b:
            d = th + b - self._y
        else:
            return self._z
        self._y += d
        s = 1.0 if d > 0.0 else -1.0
        if s != self._dir:  # a reversal (or the first move) confirmed: add the held travel
            d += (b if self._dir == 0.0 else 2.0 * b) * s
            self._dir = s
        self._z = s - (s - self._z) * math.exp(-abs(d) / self.width)
        return self._z
