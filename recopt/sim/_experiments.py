"""The seed's experiments (§3.1, §4) in simulation, each comparing allocators and models."""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..allocation import Allocator, Status
from ..allocation.observer import HysteresisObserver
from ..errors import ConfigurationError
from ..model import RECModel
from ._components import DrivenLoad, FixedLoad, FreeLoad
from ._loop import Trace, simulate
from ._seed_calibration import FIG13, FIG13_THETA
from .seed_reference import FIG13A_STIFFNESS_AMPLITUDE, SEED_METHOD

__all__ = ["CONFIGS", "EXPERIMENTS", "ExperimentResult", "pressure_statistics", "run_experiment",
           "steady_mask"]

DEG = math.pi / 180
#: (allocation method, passive mode) compared in every experiment; the last is the seed's
#: own controller (Eq. 13 on the Eq. 8 model, clipped to the valves), ``SEED_METHOD``.
CONFIGS: tuple[tuple[str, str], ...] = (("exact", "once"), ("exact", "paper"),
                                        ("inverse_clip", "once"), ("delta_pressure", "once"),
                                        ("inverse_clip", "paper"))
#: Every metric skips the start-up transient, the first second (half a run shorter than
#: 2 s): the valves start from 0.4 bar.
SETTLE = 1.0
#: What a configuration's name ends with when it allocates on the model's branch from a
#: HysteresisObserver (the same allocator as the configuration without it).
COMPENSATED_SUFFIX = "+hysteresis"
#: The hysteresis-compensated configuration (the exact QP on the model's branch from a
#: HysteresisObserver), run beside CONFIGS where a spec asks for it and the model has a band.
COMPENSATED = "exact/once" + COMPENSATED_SUFFIX
#: Angle sensor noise of the hysteresis experiments' rig encoder, rad (standard deviation).
ANGLE_NOISE = 0.02 * math.pi / 180
#: The observer's deadband: 4 standard deviations of the angle noise.
DEADBAND = 4 * ANGLE_NOISE
#: A rest: the true angle unchanged for this long (s) before a sample (ripple metric).
REST = 0.5


@dataclass
class ExperimentResult:
    """Traces and metrics of one experiment, by configuration ``"method/passive"``."""

    name: str
    description: str
    traces: dict[str, Trace]
    metrics: dict[str, dict[str, float | None]]
    files: dict[str, Path] = field(default_factory=dict)
    #: The hysteresis observer of the compensated configuration, if one ran.
    observer: HysteresisObserver | None = None
    #: Torque–angle curves by name, (θ rad, τ N·m) (``fig8-delta-pressure``).
    curves: dict[str, Any] = field(default_factory=dict)
    #: Whether the figure adds torque–angle loops.
    loops: bool = False


@dataclass(frozen=True)
class _Spec:
    description: str
    duration: float
    load: Callable[[Any], Any]  # plant -> load
    demand: Callable[[str, Any, Any], Callable[[float, float], tuple[float, float]]]
    free: bool = False
    extra_configs: tuple[tuple[str, str], ...] = ()
    #: An experiment on its own plant and models: seed -> (plant, {config: Allocator}),
    #: instead of the sREC model's CONFIGS.
    setup: Callable[[int], tuple[Any, dict[str, Allocator]]] | None = None
    #: Also run COMPENSATED (needs a model with a hysteresis band).
    compensate: bool = False
    #: The description of what a run actually did, from its traces (a shortened run may
    #: not reach what ``description`` announces); None keeps ``description``.
    describe: Callable[[dict[str, Trace]], str] | None = None
    #: An experiment with its own allocators on the sREC model: model -> {config: Allocator}
    #: instead of CONFIGS.
    allocators: Callable[[RECModel], dict[str, Allocator]] | None = None
    #: Its own analysis: (traces, model, plant) -> (metrics by config, curves by name),
    #: instead of the tracking metrics.
    analyse: Callable[[dict[str, Trace], Any, Any], tuple[dict, dict]] | None = None
    #: The figure adds torque–angle loops (where hysteresis matters).
    loops: bool = False


def _sine(mean: float, amp: float, f: float) -> Callable[[float], float]:
    return lambda t: mean + amp * math.sin(2 * math.pi * f * t)


def _const_demand(tau: Callable[[float], float], k: Callable[[float], float]) -> Callable:
    def make(method: str, plant: Any, model: Any) -> Callable[[float, float], tuple]:
        return lambda t, th: (tau(t), k(t))
    return make


def _natural_equilibrium(plant: Any, p: float = 0.0) -> float:
    """Where the joint's torque is zero with both chambers at ``p`` bar, rad (default:
    vented, the passive material's own equilibrium θₙ, the "natural equilibrium" the seed's
    §4.2 starts from). On the calibrated sREC it is an unstable one (the passive stiffness
    is negative mid-range): the run starts with the valves at 0.4 bar, whose torque there
    kicks the joint until the controller's pressures are in (the start-up)."""
    from scipy.optimize import brentq

    lo, hi = plant.theta_range
    return brentq(lambda th: float(plant.joint_torque(th, p, p)), lo + 1e-6, hi - 1e-6)




def _waypoints(points: tuple[tuple[float, float], ...]) -> Callable[[float], float]:
    """θ(t) in rad through (time s, angle deg) points, linear between them."""
    t = np.array([p[0] for p in points])
    a = np.radians([p[1] for p in points])
    return lambda time: float(np.interp(time, t, a))


#: hri-reversals: 10° → 30° → 15° → 25° → 10° at 4 deg/s with 2–3 s rests in between.
_REVERSALS = ((0.0, 10.0), (2.0, 10.0), (7.0, 30.0), (10.0, 30.0), (13.75, 15.0),
              (16.75, 15.0), (19.25, 25.0), (22.25, 25.0), (26.0, 10.0), (30.0, 10.0))


def _drift_stiffness(t: float) -> float:
    return (0.15 + 0.35 * min(1.0, max(0.0, (t - 2.0) / 12.0))) / DEG


def _three_angles(t: float) -> float:
    """10°, 20°, 30° for 10 s each, the rig motor moving between them in 0.5 s."""
    k = min(2, int(t // 10))
    frac = min(1.0, max(0.0, (t - 10 * k) / 0.5)) if k > 0 else 1.0
    return (10.0 * k + 10.0 * frac) * DEG if k > 0 else 10.0 * DEG


def _drift_demand(method: str, plant: Any, model: Any) -> Callable:
    """§3.1: hold 30° then raise the stiffness demand (for delta-pressure: raise p₀)."""
    k_of_t = _drift_stiffness
    if method != "delta_pressure":
        return lambda t, th: (0.0, k_of_t(t))
    # delta-pressure holds 30° with the Δp that balances the plant there at the start
    alloc = Allocator(model, method="delta_pressure")
    law = alloc.params  # (p₀ or NaN, gain, r_K(θ_ref), slope), see methods.delta_pressure
    gain = float(law[1])
    k0 = k_of_t(0.0)
    p0 = (k0 - law[2]) / law[3]
    from scipy.optimize import brentq

    dp = brentq(lambda d: float(plant.joint_torque(30 * DEG, p0 + d, p0 - d)), -p0, p0)
    tau_hold = -dp * gain
    return lambda t, th: (tau_hold, k_of_t(t))


def _signed(value: float) -> str:
    """``value`` to 3 significant digits with a true minus sign, as the figures print it."""
    return f"{value:.3g}".replace("-", "\u2212")


def _saturation_description(traces: dict[str, Trace]) -> str:
    """The saturation ramp as run: its end and whether the exact QP saturated at all."""
    tau = next(iter(traces.values())).tau_d
    saturated = bool(np.any(traces["exact/once"].status == int(Status.SATURATED)))
    outcome = ("the demand leaves the attainable set part of the time and the bounds decide "
               "the outcome" if saturated else "the demand stays inside the passive-once model's "
               "attainable set (exact/once never saturates)")
    return (f"lever locked at 35°, σ_d = 0.4 N·m/deg, τ_d ramped from {_signed(tau[0])} to "
            f"{_signed(tau[-1])} N·m: {outcome}")


def _pam_setup(seed: int) -> tuple[Any, dict[str, Allocator]]:
    """The virtual muscle pair, measured on the rig, with the exact QP on its linear model
    and the nonlinear allocator on its spline model."""
    from ..model import fit
    from ..plant import VirtualRig, pam_rig_protocol, virtual_muscle_pair

    plant = virtual_muscle_pair()
    tm = VirtualRig(plant, pam_rig_protocol(), seed=seed).measure().torque_map
    linear, spline = fit(tm), fit(tm, pressure_model="spline")
    paper = linear.with_passive("paper")  # the seed's Eq. 8 reading of the linear model
    linear.extrapolation = spline.extrapolation = paper.extrapolation = "clamp"
    return plant, {"exact/linear": Allocator(linear), "nonlinear/spline": Allocator(spline),
                   SEED_METHOD: Allocator(paper, method="inverse_clip")}


def _moves(start: float, rests: tuple[tuple[float, float], ...], speed: float
           ) -> tuple[tuple[float, float], ...]:
    """(time s, angle deg) waypoints: 2 s at ``start`` deg, then to each (angle deg, rest s)
    at ``speed`` deg/s and held there for the rest."""
    t, a = 2.0, start
    out = [(0.0, start), (t, start)]
    for angle, rest in rests:
        t += abs(angle - a) / speed
        a = angle
        out += [(t, a), (t + rest, a)]
        t += rest
    return tuple(out)


#: pam-reversals: −15° → 15° → −5° → 10° → −15° at 2 deg/s (the seed's HRI speed, §4.3)
#: with 2.5–3 s rests (the muscle pair's range is ±30°).
PAM_REVERSALS_SPEED = 2.0
_PAM_REVERSALS = _moves(-15.0, ((15.0, 3.0), (-5.0, 3.0), (10.0, 3.0), (-15.0, 2.5)),
                        PAM_REVERSALS_SPEED)


def _pam_band_setup(seed: int) -> tuple[Any, dict[str, Allocator]]:
    """The virtual muscle pair, measured on the rig in both sweeps, its spline model fitted
    with the hysteresis band; the nonlinear allocator on it, without and with the
    observer's branch."""
    from ..model import fit
    from ..plant import VirtualRig, pam_rig_protocol, virtual_muscle_pair

    plant = virtual_muscle_pair()
    tm = VirtualRig(plant, pam_rig_protocol(), seed=seed).measure().torque_map
    spline = fit(tm, pressure_model="spline", hysteresis=True)
    spline.extrapolation = "clamp"
    alloc = Allocator(spline)
    return plant, {"nonlinear/spline": alloc,
                   "nonlinear/spline" + COMPENSATED_SUFFIX: alloc}


#: fig8-delta-pressure: the seed's constant Δp and offset p₀ (§3.1, Fig. 8, Eq. 2), bar.
FIG8_DELTA_P = -1.0
FIG8_OFFSET = 3.0
#: Its one run: delta-pressure with p₀ fixed and a gain of 1 N·m/bar, so that the torque
#: "demand" −Δp gives Δp exactly (p₁ = p₀ + Δp, p₂ = p₀ − Δp).
FIG8_CONFIG = "delta_pressure/fixed"
#: Its sweep: 2 s held at the low end (the valves fill), over the range in 15 s, back in
#: 15 s, 1 s held.
_FIG8_HOLD, _FIG8_SWEEP = 2.0, 15.0


def _fig8_load(plant: Any) -> DrivenLoad:
    lo, hi = plant.theta_range
    t = (0.0, _FIG8_HOLD, _FIG8_HOLD + _FIG8_SWEEP, _FIG8_HOLD + 2 * _FIG8_SWEEP)
    a = (lo, lo, hi, lo)
    return DrivenLoad(lambda time: float(np.interp(time, t, a)))


def _fig8_allocators(model: RECModel) -> dict[str, Allocator]:
    variant = model.with_passive("once")
    variant.extrapolation = "clamp"
    return {FIG8_CONFIG: Allocator(variant, method="delta_pressure",
                                   options={"offset_pressure": FIG8_OFFSET, "gain": 1.0})}


def _zero_crossing(theta: np.ndarray, torque: np.ndarray) -> float | None:
    """The angle (rad) where a restoring torque curve first falls through zero (linear
    between samples), or None; NaN samples are skipped."""
    ok = np.isfinite(torque)
    theta, torque = theta[ok], torque[ok]
    idx = np.flatnonzero((torque[:-1] >= 0) & (torque[1:] < 0))
    if idx.size == 0:
        return None
    i = int(idx[0])
    return float(theta[i] + (theta[i + 1] - theta[i]) * torque[i] / (torque[i] - torque[i + 1]))


def _curve_metrics(grid: np.ndarray, torque: np.ndarray, natural: float | None
                   ) -> dict[str, float | None]:
    """Equilibrium, end torques and the stiffness there of a torque–angle curve."""
    eq = _zero_crossing(grid, torque)
    ok = np.isfinite(torque)
    slope = np.gradient(torque, grid)
    k_eq = None if eq is None else -float(np.interp(eq, grid[ok], slope[ok]))
    return {"equilibrium_deg": None if eq is None else eq / DEG,
            "natural_equilibrium_deg": None if natural is None else natural / DEG,
            "torque_at_low_end_nm": float(torque[ok][0]) if ok.any() else None,
            "torque_at_high_end_nm": float(torque[ok][-1]) if ok.any() else None,
            "stiffness_at_equilibrium_nm_per_rad": k_eq}


def _branch(theta: np.ndarray, torque: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """A sweep's torque on ``grid`` (NaN outside the angles it covered)."""
    if theta.size < 2:
        return np.full(grid.shape, np.nan)
    order = np.argsort(theta, kind="stable")
    th, tq = theta[order], torque[order]
    out = np.interp(grid, th, tq)
    out[(grid < th[0]) | (grid > th[-1])] = np.nan
    return out


def _fig8_analyse(traces: dict[str, Trace], model: Any, plant: Any
                  ) -> tuple[dict[str, dict[str, float | None]], dict[str, Any]]:
    """Restoring torque against angle: the plant's up and down sweeps (measured), and the
    passive-once and paper models' predictions at the same constant pressures."""
    tr = traces[FIG8_CONFIG]
    lo, hi = plant.theta_range
    grid = np.linspace(lo, hi, 181)
    keep = steady_mask(tr.t)
    step = np.diff(tr.theta, append=tr.theta[-1])
    up, down = keep & (step > 0), keep & (step < 0)
    t_up = _branch(tr.theta[up], tr.torque_measured[up], grid)
    t_down = _branch(tr.theta[down], tr.torque_measured[down], grid)
    both = np.isfinite(t_up) & np.isfinite(t_down)
    centre = np.where(both, 0.5 * (t_up + t_down), np.where(np.isfinite(t_up), t_up, t_down))
    p0, dp = FIG8_OFFSET, FIG8_DELTA_P
    nat_grid = np.linspace(lo + 1e-6, hi - 1e-6, 901)
    natural_plant = _zero_crossing(nat_grid, np.asarray(plant.joint_torque(nat_grid, p0, p0)))
    measured = _curve_metrics(grid, centre, natural_plant)
    eq_up, eq_down = _zero_crossing(grid, t_up), _zero_crossing(grid, t_down)
    gap = (t_up - t_down)[both]
    measured.update({
        "equilibrium_up_deg": None if eq_up is None else eq_up / DEG,
        "equilibrium_down_deg": None if eq_down is None else eq_down / DEG,
        "up_down_gap_max_nm": float(np.max(np.abs(gap))) if gap.size else None,
        "up_down_gap_mean_nm": float(np.mean(gap)) if gap.size else None,
        **pressure_statistics(tr, keep)})
    metrics: dict[str, dict[str, float | None]] = {FIG8_CONFIG: measured}
    curves: dict[str, Any] = {"measured, up": (grid, t_up), "measured, down": (grid, t_down),
                              "plant without friction": (grid, np.asarray(
                                  plant.joint_torque(grid, p0 + dp, p0 - dp)))}
    for passive in ("once", "paper"):
        m = model.with_passive(passive)
        pred = np.asarray(m.torque(grid, p0 + dp, p0 - dp), dtype=float)
        natural = _zero_crossing(nat_grid, np.asarray(m.torque(nat_grid, p0, p0), dtype=float))
        metrics[f"model/{passive}"] = {**_curve_metrics(grid, pred, natural),
                                       "equilibrium_up_deg": None,
                                       "equilibrium_down_deg": None,
                                       "up_down_gap_max_nm": None, "up_down_gap_mean_nm": None}
        curves[f"model/{passive}"] = (grid, pred)
    return metrics, curves


EXPERIMENTS: dict[str, _Spec] = {
    "fixed-stiffness-sine": _Spec(
        f"§4.1, Fig. 13a: lever locked at 35°, τ_d = −15 N·m, σ_d = 0.4 ± "
        f"{FIG13A_STIFFNESS_AMPLITUDE:g} N·m/deg at 0.3 Hz (the seed prints '± 15': read as "
        f"± {FIG13A_STIFFNESS_AMPLITUDE:g}, a dropped '0.'; the other reading, ± 0.1, fits "
        "the paper's pressures worse)",
        10.0, lambda plant: FixedLoad(FIG13_THETA),
        _const_demand(lambda t: FIG13["a"]["tau"],
                      _sine(FIG13["a"]["sigma"] / DEG, FIG13["a"]["amplitude"] / DEG, 0.3))),
    "fixed-torque-sine": _Spec(
        "§4.1, Fig. 13b: lever locked at 35°, τ_d = −15 ± 5 N·m at 0.2 Hz, σ_d = 0.5 N·m/deg",
        10.0, lambda plant: FixedLoad(FIG13_THETA),
        _const_demand(_sine(FIG13["b"]["tau"], FIG13["b"]["amplitude"], 0.2),
                      lambda t: FIG13["b"]["sigma"] / DEG)),
    "fixed-superposition": _Spec(
        "§4.1, Fig. 14: lever locked at 10°, 20°, 30° in turn; τ_d = −5 ± 5 N·m at 0.1 Hz and "
        "σ_d = 0.3 ± 0.1 N·m/deg at 0.2 Hz (the moves leave friction held at rest: also "
        "with hysteresis compensation)",
        30.0, lambda plant: DrivenLoad(_three_angles),
        _const_demand(_sine(-5.0, 5.0, 0.1), _sine(0.3 / DEG, 0.1 / DEG, 0.2)),
        compensate=True),
    "free-stiffness-steps": _Spec(
        "§4.2, Fig. 15: free joint from its natural equilibrium, τ_d = 0, σ_d stepped from 0.1 "
        "to 0.5 N·m/deg by 0.05 N·m/deg every 3 s (the seed saw ±1.8° from model error)",
        27.0, lambda plant: FreeLoad(_natural_equilibrium(plant, 0.0)),
        _const_demand(lambda t: 0.0, lambda t: (0.1 + 0.05 * min(8, int(t // 3))) / DEG),
        free=True),
    "hri-deflection": _Spec(
        "§4.3, Fig. 16: the rig motor drives 5° → 35° → 5° at 2 deg/s, τ_d = 5 N·m, "
        "σ_d = 0.15 N·m/deg (the seed saw up to 2 N·m torque error from hysteresis); "
        "with and without hysteresis compensation",
        30.0, lambda plant: DrivenLoad(lambda t: (5.0 + 2.0 * (t if t < 15 else 30 - t)) * DEG,
                                       angle_noise=ANGLE_NOISE),
        _const_demand(lambda t: 5.0, lambda t: 0.15 / DEG), compensate=True, loops=True),
    "hri-reversals": _Spec(
        "the rig motor drives 10° → 30° → 15° → 25° → 10° at 4 deg/s with rests of 2–3 s, "
        "τ_d = 5 N·m, σ_d = 0.15 N·m/deg, a noisy angle sensor (0.02°): reversals and what "
        "rest holds, with and without hysteresis compensation",
        30.0, lambda plant: DrivenLoad(_waypoints(_REVERSALS), angle_noise=ANGLE_NOISE),
        _const_demand(lambda t: 5.0, lambda t: 0.15 / DEG), compensate=True, loops=True),
    "delta-pressure-drift": _Spec(
        "§3.1, Figs. 7–8: free joint at 30°, the stiffness demand raised from 0.15 to "
        "0.5 N·m/deg; delta-pressure raises p₀ with a constant Δp, so the joint drifts "
        "toward the natural equilibrium (p₁ = p₂); the QP and the seed's method demand zero "
        "torque at the current angle, and each moves the joint only by its model's error",
        16.0, lambda plant: FreeLoad(30 * DEG), _drift_demand, free=True),
    "fig8-delta-pressure": _Spec(
        f"§3.1, Fig. 8: constant Δp = {_signed(FIG8_DELTA_P)} bar about p₀ = {FIG8_OFFSET:g} "
        "bar (Eq. 2: p₁ = p₀ + Δp, p₂ = p₀ − Δp), the rig motor driving the joint over the "
        "whole range in 15 s and back: the nonlinear restoring torque, the natural "
        "equilibrium (p₁ = p₂ = p₀) and the new one, measured and as the passive-once and "
        "the paper's (Eq. 8) models predict (the pressures are the experiment's, so no "
        "allocator runs but delta-pressure's)",
        2 * _FIG8_SWEEP + _FIG8_HOLD + 1.0, _fig8_load,
        _const_demand(lambda t: -FIG8_DELTA_P, lambda t: 0.0),
        allocators=_fig8_allocators, analyse=_fig8_analyse),
    "saturation": _Spec(
        "lever locked at 35°, σ_d = 0.4 N·m/deg, τ_d ramped from −10 to −35 N·m: the demand "
        "leaves the attainable set part of the time and the bounds decide the outcome",
        10.0, lambda plant: FixedLoad(35 * DEG),
        _const_demand(lambda t: -10.0 - 25.0 * min(1.0, t / 8.0), lambda t: 0.4 / DEG),
        extra_configs=(("inverse", "once"),), describe=_saturation_description),
    "pam-torque-stiffness": _Spec(
        "the virtual pneumatic-muscle pair, lever locked at 15°: τ_d = 8 ± 8 N·m at 0.2 Hz, "
        "K_d = 25 ± 8 N·m/rad at 0.3 Hz; the linear model with the exact QP against the spline "
        "model with the nonlinear allocator (the linear model misses the muscles' slack knee)",
        10.0, lambda plant: FixedLoad(15 * DEG),
        _const_demand(_sine(8.0, 8.0, 0.2), _sine(25.0, 8.0, 0.3)),
        setup=_pam_setup),
    "pam-reversals": _Spec(
        "the virtual pneumatic-muscle pair (Maxwell-slip friction growing with the "
        f"pressures), the rig motor driving −15° → 15° → −5° → 10° → −15° at "
        f"{PAM_REVERSALS_SPEED:g} deg/s with rests of 2.5–3 s, τ_d = 5 N·m, K_d = 25 N·m/rad, a "
        "noisy angle sensor (0.02°): the nonlinear allocator on the spline model, with and "
        "without hysteresis compensation (the model's band and the observer's branch)",
        _PAM_REVERSALS[-1][0],
        lambda plant: DrivenLoad(_waypoints(_PAM_REVERSALS), angle_noise=ANGLE_NOISE),
        _const_demand(lambda t: 5.0, lambda t: 25.0), setup=_pam_band_setup, loops=True),
}


def _rest_ripple(tr: Trace) -> float | None:
    """Chatter at rest: the RMS of the commanded pressures about their 51-sample (51 ms)
    moving average, over the samples where the true angle has not changed for ``REST`` s,
    bar; None without a rest. A smooth change of the demand hardly shows; an observer's
    (or allocator's) sample-to-sample jitter does."""
    from scipy.ndimage import uniform_filter1d

    n = max(1, round(REST * tr.meta["rate_hz"]))
    if tr.t.size <= n:
        return None
    moved = np.abs(np.diff(tr.theta)) > 0
    last_move = np.maximum.accumulate(np.where(np.r_[True, moved], np.arange(tr.t.size), 0))
    still = (np.arange(tr.t.size) - last_move >= n) & steady_mask(tr.t)
    if not np.any(still):
        return None
    dev = [(p - uniform_filter1d(p, 51, mode="nearest"))[still] for p in (tr.p1_cmd, tr.p2_cmd)]
    return float(np.sqrt(np.mean(np.concatenate(dev) ** 2)))


def steady_mask(t: np.ndarray) -> np.ndarray:
    """The steady part of a run: from ``SETTLE`` s on (from half-way in a run shorter than
    twice that), the same for every metric.

    Parameters
    ----------
    t : ndarray
        The run's sample times, s.
    """
    return t >= min(SETTLE, t[-1] / 2)


def pressure_statistics(tr: Trace, keep: np.ndarray) -> dict[str, float | None]:
    """Each chamber's measured (true chamber) and commanded pressure over ``keep``: the band
    the paper's "mean ± amplitude" reads off a trace — its centre, (max + min)/2, and its
    half-width, (max − min)/2 — bar. The centre, not the time average: over a steady part
    that is not a whole number of periods (9 s of a 0.3 Hz sine is 2.7) the average is
    biased by the window (0.07 bar for Fig. 13a's p₁), the centre is not.

    Parameters
    ----------
    tr : Trace
        A simulated run.
    keep : ndarray of bool
        The samples to count (:func:`steady_mask`).
    """
    out: dict[str, float | None] = {}
    for name, series in (("p1", tr.p1), ("p2", tr.p2), ("p1_cmd", tr.p1_cmd),
                         ("p2_cmd", tr.p2_cmd)):
        x = series[keep]
        out[f"{name}_mean_bar"] = float(0.5 * (np.max(x) + np.min(x))) if x.size else None
        out[f"{name}_amplitude_bar"] = float(0.5 * (np.max(x) - np.min(x))) if x.size else None
    return out


def _drift(t: np.ndarray, theta: np.ndarray) -> float:
    """The least-squares straight line's change of θ over the steady part, deg: the ramp a
    free joint drifts along, without the wobble about it."""
    if t.size < 2 or t[-1] == t[0]:
        return 0.0
    slope = np.polyfit(t - t[0], theta, 1)[0]
    return float(slope * (t[-1] - t[0])) / DEG


def _metrics(tr: Trace, free: bool, p_min: float, p_max: float,
             theta0: float) -> dict[str, float | None]:
    """Every metric over the steady part (:func:`steady_mask`)."""
    keep = steady_mask(tr.t)
    terr = (tr.torque_measured - tr.tau_d)[keep]
    kerr = (tr.stiffness - tr.k_d)[keep]
    viol = np.maximum(np.maximum(p_min - tr.p1_cmd, tr.p1_cmd - p_max),
                      np.maximum(p_min - tr.p2_cmd, tr.p2_cmd - p_max))[keep]
    true_err = (tr.torque - tr.tau_d)[keep]
    track = np.concatenate([(tr.p1 - tr.p1_cmd)[keep], (tr.p2 - tr.p2_cmd)[keep]])
    return {
        "max_torque_error_nm": None if free else float(np.max(np.abs(terr))),
        "rms_torque_error_nm": None if free else float(np.sqrt(np.mean(terr**2))),
        "rms_stiffness_error_nm_per_rad": float(np.sqrt(np.mean(kerr**2))),
        # from the start angle (the natural equilibrium): where the start-up left the joint
        # counts; the excursion counts only what moved it after the start-up
        "max_position_deviation_deg": (float(np.max(np.abs(tr.theta[keep] - theta0))) / DEG
                                       if free else None),
        "max_position_excursion_deg": (
            float(np.max(np.abs(tr.theta[keep] - tr.theta[keep][0]))) / DEG if free else None),
        "position_drift_deg": _drift(tr.t[keep], tr.theta[keep]) if free else None,
        "max_pressure_bound_violation_bar": float(max(0.0, np.max(viol))),
        "saturated_fraction": float(np.mean(tr.status[keep] == int(Status.SATURATED))),
        # the plant's torque without the torque sensor's noise (hysteresis comparisons)
        "max_true_torque_error_nm": None if free else float(np.max(np.abs(true_err))),
        "rms_true_torque_error_nm": None if free else float(np.sqrt(np.mean(true_err**2))),
        "rest_pressure_ripple_bar": _rest_ripple(tr),
        # the chambers against their commands (the valves' lag and limits)
        "rms_pressure_tracking_error_bar": float(np.sqrt(np.mean(track**2))),
        **pressure_statistics(tr, keep),
    }


def run_experiment(name: str, model: RECModel | None, plant: Any, out_dir: str | os.PathLike[str]
                   | None = None, time_scale: float = 1.0, seed: int = 0,
                   progress: Callable[[str], None] | None = None,
                   configs: Sequence[str] | None = None, valve: Any = None) -> ExperimentResult:
    """Run one named experiment for every configuration; optionally write its files.

    Parameters
    ----------
    name : str
        One of :data:`EXPERIMENTS`.
    model : RECModel
        The fitted model (``passive="once"``; the ``paper`` variant is derived from it).
        Not used by an experiment with its own plant and models (``pam-torque-stiffness``,
        ``pam-reversals``).
    plant : Plant
        The simulated actuator (likewise).
    out_dir : path, optional
        Writes ``traces.csv``, ``<name>.png`` and ``metrics.json`` there.
    time_scale : float
        Fraction of the experiment's duration to simulate (tests use less than 1).
    seed : int
        Sensor-noise seed.
    progress : callable, optional
        Called with a short line before each configuration's run (the CLI prints them on
        stderr).
    configs : sequence of str, optional
        Run only these configurations (``"method/passive"``, e.g. ``"inverse_clip/paper"``)
        of the experiment's; None runs them all.
    valve : ProportionalValve or MassFlowValve, optional
        The valves of both chambers (default: :func:`simulate`'s).
    """
    spec = EXPERIMENTS.get(name)
    if spec is None:
        raise ConfigurationError(f"unknown experiment {name!r}; known: {', '.join(EXPERIMENTS)}")
    if not 0 < time_scale <= 1:
        raise ConfigurationError(f"time_scale must be in (0, 1], got {time_scale!r}")
    duration = spec.duration * time_scale
    traces, metrics = {}, {}
    if spec.setup is not None:  # its own plant and models
        plant, allocators = spec.setup(seed)
    else:
        if model is None:
            raise ConfigurationError(f"experiment {name!r} needs a fitted model and its plant")
        allocators = {} if spec.allocators is None else spec.allocators(model)
        for method, passive in (() if spec.allocators else (*CONFIGS, *spec.extra_configs)):
            variant = model.with_passive(passive)
            variant.extrapolation = "clamp"
            allocators[f"{method}/{passive}"] = Allocator(variant, method=method)
        if spec.compensate and getattr(model, "has_band", False):
            allocators[COMPENSATED] = allocators["exact/once"]
    if configs is not None:
        unknown = [c for c in configs if c not in allocators]
        if unknown:
            raise ConfigurationError(f"experiment {name!r} has no configuration "
                                     f"{', '.join(map(repr, unknown))}; it has: "
                                     f"{', '.join(allocators)}")
        allocators = {k: v for k, v in allocators.items() if k in configs}
    observer = None
    for i, (key, alloc) in enumerate(allocators.items()):
        if progress is not None:
            progress(f"simulating {key} ({i + 1}/{len(allocators)}, {duration:g} s at 1 kHz)")
        load = spec.load(plant)
        theta0 = load.theta0 if isinstance(load, FreeLoad) else 0.0
        compensated = key.endswith(COMPENSATED_SUFFIX)
        if compensated:
            observer = _observer(alloc.model, plant, seed)
        tr = simulate(plant, alloc, load, spec.demand(alloc.method, plant, alloc.model),
                      duration, seed=seed, observer=observer if compensated else None,
                      valve=valve)
        traces[key] = tr
        metrics[key] = _metrics(tr, spec.free, alloc.settings.p_min, alloc.settings.p_max,
                                theta0)
    curves: dict[str, Any] = {}
    if spec.analyse is not None:
        metrics, curves = spec.analyse(traces, model, plant)
    description = spec.description if spec.describe is None else spec.describe(traces)
    if time_scale < 1:
        description += f" (the first {duration:g} s of {spec.duration:g} s)"
    result = ExperimentResult(name, description, traces, metrics, curves=curves,
                              loops=spec.loops)
    if observer is not None:
        result.observer = observer
    if out_dir is not None:
        _write(result, Path(out_dir), spec.free)
    return result


def _observer(model: Any, plant: Any, seed: int) -> HysteresisObserver:
    """The compensated configuration's observer: its width fitted to a reversal the rig
    (sweeping the plant's range) measures mid-range at 2 bar in both chambers, its deadband
    4σ of the angle noise."""
    from ..plant import RigProtocol, VirtualRig

    lo, hi = model.theta_range
    a, b = plant.theta_range  # the seed's rig for the sREC (0–45°), the plant's range else
    rig = VirtualRig(plant, RigProtocol(theta_start=a, theta_stop=b), seed=seed)
    rev = rig.measure_reversal(0.5 * (lo + hi) - 0.03, 2.0, 2.0)
    return HysteresisObserver.fit(model, rev, deadband=DEADBAND)


def _write(result: ExperimentResult, out: Path, free: bool) -> None:
    from .. import plotting
    from .._atomic import atomic_open, save_figure, write_text

    out.mkdir(parents=True, exist_ok=True)
    path = out / "traces.csv"
    with atomic_open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        cols = None
        for key, tr in result.traces.items():
            c = tr.columns()
            if cols is None:
                cols = list(c)
                w.writerow(["config", *cols])
            for i in range(tr.t.size):
                w.writerow([key, *(f"{c[k][i]:.6g}" for k in cols)])
    result.files["traces"] = path
    mpath = out / "metrics.json"
    doc: dict[str, Any] = {"experiment": result.name, "description": result.description,
                           "metrics": result.metrics}
    if result.observer is not None:
        o = result.observer
        doc["observer"] = {"width_rad": o.width, "deadband_rad": o.deadband,
                           **(o.fit_info or {})}
    write_text(mpath, json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    result.files["metrics"] = mpath
    fig = (plotting.plot_torque_angle(result) if result.curves
           else plotting.plot_experiment(result, free=free))
    ppath = out / f"{result.name}.png"
    save_figure(fig, ppath, dpi=110)
    result.files["figure"] = ppath
