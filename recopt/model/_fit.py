""":func:`fit`, the one entry to both model families' fits: the arguments both share
checked once, then the family's own fit (:mod:`._linear_fit`, :mod:`._spline_fit`)."""

from __future__ import annotations

import os
from typing import Literal, overload

import numpy as np

from ..data import TorqueMap
from ..errors import ModelError
from ._linear_fit import fit_linear_family
from ._model import RECModel
from ._spline import SplineModel
from ._spline_fit import fit_spline_family

__all__ = ["fit"]


@overload
def fit(torque_map: TorqueMap | str | os.PathLike[str], alpha_degree: int = ...,
        beta_degree: int = ...,
        passive: str = ..., *, extrapolation: str = ..., source_name: str | None = ...,
        pressure_model: Literal["linear"] = ..., knots: None = ...,
        monotone: bool = ..., hysteresis: bool = ...,
        band_degrees: tuple[int, int] = ..., check_semantics: bool = ...,
        robust: bool = ...) -> RECModel: ...


@overload
def fit(torque_map: TorqueMap | str | os.PathLike[str], alpha_degree: int = ...,
        beta_degree: int = ...,
        passive: str = ..., *, extrapolation: str = ..., source_name: str | None = ...,
        pressure_model: Literal["spline"], knots: tuple[int, int] | None = ...,
        monotone: bool = ..., hysteresis: Literal[False] = ...,
        band_degrees: tuple[int, int] = ..., check_semantics: bool = ...,
        robust: bool = ...) -> SplineModel: ...


@overload
def fit(torque_map: TorqueMap | str | os.PathLike[str], alpha_degree: int = ...,
        beta_degree: int = ...,
        passive: str = ..., *, extrapolation: str = ..., source_name: str | None = ...,
        pressure_model: str = ..., knots: tuple[int, int] | None = ...,
        monotone: bool = ..., hysteresis: bool = ...,
        band_degrees: tuple[int, int] = ...,
        check_semantics: bool = ..., robust: bool = ...) -> RECModel | SplineModel: ...


def fit(
    torque_map: TorqueMap | str | os.PathLike[str],
    alpha_degree: int = 4,
    beta_degree: int = 5,
    passive: str = "once",
    *,
    extrapolation: str = "raise",
    source_name: str | None = None,
    pressure_model: str = "linear",
    knots: tuple[int, int] | None = None,
    monotone: bool = True,
    hysteresis: bool = False,
    band_degrees: tuple[int, int] = (2, 2),
    check_semantics: bool = True,
    robust: bool = True,
) -> RECModel | SplineModel:
    r"""Fit ``τᵢ = αᵢ(θ) pᵢ + βᵢ(θ)`` to each chamber's map by linear least squares
    (``pressure_model="linear"``, the default, the seed's model), or a cubic B-spline in
    angle and pressure per chamber (``"spline"``, see :func:`recopt.model.fit_spline`).

    Up and down sweeps are averaged first (seed §2.1: the average cancels friction). Each
    chamber is fitted on its own (seed Eq. 7) with ``scipy.linalg.lstsq``, in the scaled
    angle ``x = (θ − θ_mid)/θ_half`` that maps the measured range onto [−1, 1].

    Why scaled: with θ in degrees the column θ⁵ reaches 45⁵ ≈ 1.8·10⁸ while the constant
    column is 1, and with θ in rad (θ < 1) the high powers are tiny instead; either way the
    design matrix is far worse conditioned than in the scaled angle (the virtual rig's
    numbers are in docs/model.md). Each report keeps the condition number in all three
    (:class:`ChamberFit`), measured on the data at hand.

    Robust by default (``robust=True``): a capture whose residual lies more than
    ``ROBUST_Z`` = 8 robust standard deviations (:func:`robust_scale`) from the median — a spike, a
    mistyped value — is down-weighted by Huber's weight ``ROBUST_Z / z`` (iteratively
    reweighted least squares), so a few spikes no longer bend the whole polynomial. A map
    without such captures is fitted by plain least squares, bit for bit; ``robust=False``
    always does that. The weights are in the report
    (:attr:`ChamberFit.weights`, :attr:`ChamberFit.downweighted`).

    Parameters
    ----------
    torque_map : TorqueMap or path
        Measured single-chamber maps of both chambers, or the path of a torque-map CSV
        (read with :meth:`TorqueMap.from_csv`).
    alpha_degree : int
        Degree of αᵢ (seed: 4).
    beta_degree : int
        Degree of βᵢ (seed: 5).
    passive : {"once", "paper"}
        How the passive torque enters the joint torque; see :class:`RECModel`.
    extrapolation : {"raise", "warn", "clamp"}
        The model's behaviour outside the measured angle range.
    source_name : str, optional
        Name of the data source recorded in the model's metadata (default: the map's
        ``source``).
    pressure_model : {"linear", "spline"}
        The model family: affine in each chamber's pressure (seed) or nonlinear in it.
    knots : (int, int), optional
        ``"spline"`` only: interior knots in angle and pressure (default from the data).
    monotone : bool
        ``"spline"`` only: impose that a chamber's torque does not fall with its own
        pressure.
    hysteresis : bool
        Also fit each chamber's hysteresis band, half the gap between its down and up
        sweeps: ``hᵢ = aᵢ(x) pᵢ + bᵢ(x)`` by least squares for ``"linear"`` (the model's
        branches, see :class:`RECModel`), a spline on the model's knots for ``"spline"``
        (see :class:`SplineModel`). Needs both sweeps at every captured angle and
        pressure. The centre model is the same as without it, bit for bit.
    band_degrees : (int, int)
        ``"linear"`` only: degrees of aᵢ and bᵢ of the band (default 2 and 2: friction
        changes slowly with angle; the fit report's band RMSE says whether that holds).
    check_semantics : bool
        Refuse maps whose physics is implausible (a chamber's torque falling with its own
        pressure: the sign-convention mistake; swapped chambers), see
        :func:`check_map_semantics`. False only for an actuator that really behaves so.
    robust : bool
        Down-weight outlying captures (Huber M-estimate, see above) in either family; False:
        plain least squares.

    Returns
    -------
    RECModel or SplineModel
        The model, valid over the measured angle range, with ``fit_report`` set and a fit
        summary in ``metadata``.

    Raises
    ------
    TorqueMapError
        If a chamber has fewer distinct angles or pressures than the degrees need, or its
        design matrix is rank-deficient.
    ModelError
        For invalid degrees, passive mode or ``robust``.
    TypeError
        If ``torque_map`` is neither a TorqueMap nor a path.
    """
    torque_map = _checked_shared_arguments(torque_map, robust)
    if pressure_model == "spline":
        _refuse_linear_only_arguments(alpha_degree, beta_degree, band_degrees)
        return fit_spline_family(torque_map, knots, passive, monotone=monotone,
                                 extrapolation=extrapolation, source_name=source_name,
                                 check_semantics=check_semantics, robust=robust,
                                 hysteresis=hysteresis)
    if pressure_model != "linear":
        raise ModelError(f"pressure_model must be 'linear' or 'spline', got "
                         f"{pressure_model!r}")
    _refuse_spline_only_arguments(knots, monotone)
    return fit_linear_family(torque_map, alpha_degree, beta_degree, passive,
                             extrapolation=extrapolation, source_name=source_name,
                             hysteresis=hysteresis, band_degrees=band_degrees,
                             check_semantics=check_semantics, robust=robust)


def _checked_shared_arguments(torque_map: TorqueMap | str | os.PathLike[str],
                              robust: bool) -> TorqueMap:
    """The checks of the arguments both families take: the map (a path is read as a
    torque-map CSV) and ``robust``; returns the map."""
    if isinstance(torque_map, (str, os.PathLike)):
        torque_map = TorqueMap.from_csv(torque_map)
    elif not isinstance(torque_map, TorqueMap):
        raise TypeError(f"fit() takes a TorqueMap or the path of a torque-map CSV (str or "
                        f"os.PathLike), got {type(torque_map).__name__}")
    if not isinstance(robust, (bool, np.bool_)):
        raise ModelError(f"robust must be True or False, got {robust!r}")
    return torque_map


def _refuse_linear_only_arguments(alpha_degree: int, beta_degree: int,
                                  band_degrees: tuple[int, int]) -> None:
    """A spline fit refuses the linear family's degrees (other than the defaults), its
    band's among them."""
    if tuple(band_degrees) != (2, 2):
        raise ModelError("band_degrees belong to the linear model's band; a spline model's "
                         "band is a spline on the model's own knots (set by knots=)")
    if (alpha_degree, beta_degree) != (4, 5):
        raise ModelError("alpha_degree and beta_degree belong to the linear model; a "
                         "spline model's resolution is set by knots=(n_theta, n_p)")


def _refuse_spline_only_arguments(knots: tuple[int, int] | None, monotone: bool) -> None:
    """A linear fit refuses the spline family's knots and its monotonicity constraint."""
    if knots is not None:
        raise ModelError("knots belong to pressure_model='spline'; the linear model's "
                         "resolution is set by alpha_degree and beta_degree")
    if not monotone:
        raise ModelError("monotone belongs to pressure_model='spline' (the spline fit's "
                         "constraint that a chamber's torque does not fall with its own "
                         "pressure); a linear fit checks that sign on the map instead "
                         "(check_semantics)")
