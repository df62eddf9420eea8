"""The robust fit both model families share: Huber weights by iteratively reweighted least
squares, with a scale that a map of mostly tiny residuals does not fool."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = ["ROBUST_ITERATIONS", "ROBUST_TOLERANCE", "ROBUST_Z", "Downweighted", "fit_quality",
           "huber_weights", "reweighted", "robust_scale"]

#: The robust fit (``robust=True``) gives a capture whose residual lies more than this many
#: robust standard deviations (:func:`robust_scale`) from the median the Huber weight
#: ``ROBUST_Z / z`` instead of 1. It lies well beyond the largest residual of a clean map
#: (docs/model.md has the measured ones), so a clean map is fitted by plain least squares,
#: bit for bit, while a spike (a mistyped value, tens of N·m) lies far beyond it.
ROBUST_Z = 8.0
#: Reweighting stops when no weight changes by more than this, or after ROBUST_ITERATIONS:
#: a cap far above what a map with a few spikes needs (docs/model.md), so that it only
#: ends a reweighting that oscillates.
ROBUST_TOLERANCE = 1e-4
ROBUST_ITERATIONS = 30


def robust_scale(residual: np.ndarray) -> tuple[float, float]:
    """Median and robust standard deviation of residuals, N·m.

    The deviation is the 90th percentile of the distances from the median over 1.6449
    (equal to σ for Gaussian residuals), floored at 1 µN·m (below any torque sensor's
    resolution). It stands up to 10 % of outliers; unlike 1.4826·MAD it is not fooled by
    a map most of whose residuals are tiny (a muscle's slack region, fitted almost exactly)
    into taking the rest for outliers.
    """
    med = float(np.median(residual))
    q90 = float(np.quantile(np.abs(residual - med), 0.9))
    return med, max(q90 / 1.6449, 1e-6)


def huber_weights(residual: np.ndarray) -> np.ndarray:
    """Huber weights ``min(1, ROBUST_Z / z)`` of residuals, z their distance from the median
    in robust standard deviations (:func:`robust_scale`)."""
    med, sigma = robust_scale(residual)
    z = np.abs(residual - med) / sigma
    return np.asarray(np.minimum(1.0, ROBUST_Z / np.maximum(z, 1e-300)))


def reweighted(solve: Callable[[np.ndarray | None], np.ndarray], A: np.ndarray, y: np.ndarray,
               robust: bool) -> tuple[np.ndarray, np.ndarray]:
    """Least squares, or (``robust``) a Huber M-estimate by iteratively reweighted least
    squares.

    Parameters
    ----------
    solve : callable
        ``solve(w)`` returns the coefficients minimising ``Σ wᵢ (yᵢ − (A c)ᵢ)²`` (plus
        whatever penalty the family adds); ``w`` is None for the plain fit.
    A, y : ndarray
        Design matrix and data (N·m) the residuals are taken of.
    robust : bool
        Reweight, starting from the plain fit, until the weights settle.

    Returns
    -------
    coefficients, weights : ndarray
        The solution and the final weight of each point (all 1: the plain fit, unchanged).
    """
    sol = solve(None)
    w = np.ones(y.size)
    if not robust:
        return sol, w
    for _ in range(ROBUST_ITERATIONS):
        w_new = huber_weights(y - A @ sol)
        if np.max(np.abs(w_new - w)) <= ROBUST_TOLERANCE:
            break
        w = w_new
        sol = solve(w)
    return sol, w


def fit_quality(y: np.ndarray, resid: np.ndarray,
                weights: np.ndarray) -> tuple[float, float, float]:
    """RMSE (N·m), R² and residual sum of squares (N·m²) of a fit, weighted by the robust
    fit's ``weights``; where every weight is 1, exactly as for plain least squares.

    A constant ``y`` (no variance to explain) gives R² = 1 − RSS.
    """
    if np.all(weights == 1.0):
        rss = float(resid @ resid)
        ss_tot = float(np.sum((y - y.mean()) ** 2)) or 1.0
        return float(np.sqrt(np.mean(resid ** 2))), 1.0 - rss / ss_tot, rss
    rss = float((weights * resid) @ resid)
    total = float(np.sum(weights))
    y_w = float(weights @ y) / total
    return math.sqrt(rss / total), 1.0 - rss / (float(weights @ (y - y_w) ** 2) or 1.0), rss


class Downweighted:
    """What a chamber's fit report says of its robust weights (a mixin of the report's
    dataclass, which holds ``weights``)."""

    weights: np.ndarray | None

    @property
    def downweighted(self) -> np.ndarray:
        """Indices of the points the robust fit gave a weight below 1 (outliers)."""
        if self.weights is None:
            return np.zeros(0, dtype=np.int64)
        return np.flatnonzero(self.weights < 1.0)
