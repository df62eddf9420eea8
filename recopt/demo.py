"""The main job on the embedded default: virtual rig → torque map → fit → validation."""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .data import TorqueMap
from .model import RECModel, Validation, fit, validate
from .plant import VirtualRig, VirtualSREC, virtual_srec

__all__ = ["FIG12_DEMANDS", "DemoResult", "PamDemoResult", "fig12_study", "run_demo",
           "run_pam_demo", "validation_grid"]


@dataclass
class DemoResult:
    """Everything the demo produced.

    Attributes
    ----------
    plant : VirtualSREC
        The ground truth.
    torque_map : TorqueMap
        The rig's captures.
    protocol_duration : float
        Simulated rig time, s.
    model : RECModel
        The fitted model (``passive="once"``).
    validations : dict of str to Validation
        Each passive mode against the rig's both-chambers measurement.
    fig12 : dict
        For each seed Fig. 12 demand (τ_d N·m, σ_d N·m/deg): the fraction of angles where
        the seed's inversion leaves the 0.4–6 bar box, and the largest violation (bar).
    files : dict of str to Path
        What was written, by role.
    elapsed : float
        Wall-clock time of the run, s.
    """

    plant: VirtualSREC
    torque_map: TorqueMap
    protocol_duration: float
    model: RECModel
    validations: dict[str, Validation]
    fig12: dict[tuple[float, float], dict[str, float]] = field(default_factory=dict)
    files: dict[str, Path] = field(default_factory=dict)
    elapsed: float = 0.0


def validation_grid(
    plant: VirtualSREC, n_angles: int = 18, pressures: tuple[float, ...] = (0.4, 1.5, 3.0,
                                                                            4.5, 6.0),
    margin: float = math.radians(1.0),
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Angles (rad) × pressure pairs (bar) for validation, ``margin`` inside the range."""
    lo, hi = plant.theta_range
    th = np.linspace(lo + margin, hi - margin, n_angles)
    T, P1, P2 = np.meshgrid(th, pressures, pressures, indexing="ij")
    return T.ravel(), P1.ravel(), P2.ravel()


#: Demands drawn in the 35° region figure (τ N·m, K N·m/rad): the seed's §4.1 points
#: (−15 N·m with 0.4 and 0.5 N·m/deg) and two it could not have met.
SEED_35DEG_DEMANDS: tuple[tuple[float, float], ...] = (
    (-15.0, math.degrees(0.4)), (-15.0, math.degrees(0.5)), (-35.0, 10.0), (5.0, 45.0))
#: The seed's Fig. 12 demands: (τ_d in N·m, σ_d in N·m/deg).
FIG12_DEMANDS: tuple[tuple[float, float], ...] = ((1.0, 0.4), (15.0, 0.2))


def fig12_study(model: RECModel, n_angles: int = 181) -> dict[tuple[float, float],
                                                             dict[str, float]]:
    """Where the seed's inversion leaves the box for its Fig. 12 demands, and what the QP does.

    Returns, per demand, the fraction of angles where E⁻¹(d − r) leaves [0.4, 6] bar, the
    largest violation (bar), and the fraction where the bounded QP meets the demand.
    """
    from .allocation import Allocator, Status

    th = np.linspace(*model.theta_range, n_angles)
    inv = Allocator(model, method="inverse")
    qp = Allocator(model)
    out = {}
    for tau, sigma in FIG12_DEMANDS:
        k = math.degrees(sigma)  # N·m/deg → N·m/rad
        a = inv.allocate_batch(th, tau, k)
        b = qp.allocate_batch(th, tau, k)
        out[(tau, sigma)] = {
            "inverse_out_of_box": float(np.mean(a.violation > 0)),
            "inverse_max_violation_bar": float(np.max(a.violation)),
            "qp_feasible": float(np.mean(b.status == int(Status.FEASIBLE))),
        }
    return out


def run_demo(
    out_dir: str | os.PathLike[str] | None = "recopt-demo",
    seed: int = 0,
    figures: bool = True,
    progress: Callable[[str], None] | None = None,
) -> DemoResult:
    """Measure the virtual sREC on the virtual rig, fit the model and validate it.

    Parameters
    ----------
    out_dir : path or None
        Folder for ``torque_map.csv``, ``model.json`` and the figures; None writes nothing.
    seed : int
        Seed of the rig's sensor noise.
    figures : bool
        Whether to draw the PNG figures (needs ``out_dir``).
    progress : callable, optional
        Called with a short line before each step (the CLI prints them on stderr).

    Returns
    -------
    DemoResult
    """
    say = progress or (lambda line: None)
    start = time.perf_counter()
    plant = virtual_srec()
    rig = VirtualRig(plant, seed=seed)
    say("measuring the torque maps on the virtual rig")
    measurement = rig.measure()
    tm = measurement.torque_map
    say("fitting the model")
    model = fit(tm, source_name="virtual sREC rig")
    say("validating against both-chambers measurements")
    th, p1, p2 = validation_grid(plant)
    joint = rig.measure_joint(th, p1, p2)
    stiffness = rig.measure_joint_stiffness(th, p1, p2)
    validations = {
        mode: validate(model.with_passive(mode), th, p1, p2, joint.torque, stiffness)
        for mode in ("once", "paper")
    }
    result = DemoResult(plant, tm, measurement.duration, model, validations,
                        fig12=fig12_study(model))
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        result.files["torque_map"] = tm.to_csv(out / "torque_map.csv")
        result.files["model"] = model.save(out / "model.json")
        if figures:
            from . import plotting

            say("drawing the figures")
            figs = {
                "fig_torque_map": plotting.plot_torque_map(tm),
                "fig_hysteresis": plotting.plot_hysteresis(tm),
                "fig_fit": plotting.plot_fit(model, tm),
                "fig_residuals": plotting.plot_residuals(model.fit_report),
                "fig_stiffness": plotting.plot_stiffness(model, plant=plant),
                "fig_validation": plotting.plot_validation(list(validations.values())),
                "fig_required_pressures": plotting.plot_required_pressures(model),
                "fig_region_35deg": plotting.plot_region(
                    model, math.radians(35.0), demands=SEED_35DEG_DEMANDS,
                    supplies=[4.0, 5.0], uncertainty=True),
                "fig_envelopes": plotting.plot_envelopes(model),
            }
            result.files.update(_save_figures(figs, out))
    result.elapsed = time.perf_counter() - start
    return result


@dataclass
class PamDemoResult:
    """What the pneumatic-muscle demo produced.

    Attributes
    ----------
    plant : VirtualMusclePair
        The ground truth.
    torque_map : TorqueMap
        The rig's captures.
    models : dict
        ``"linear"`` (RECModel) and ``"spline"`` (SplineModel) fitted to the same map.
    tracking : dict
        Per model, :func:`recopt.bench.plant_tracking`'s figures: what the plant delivers
        at the allocated pressures for demands from its own attainable set.
    files : dict of str to Path
        What was written, by role.
    elapsed : float
        Wall-clock time of the run, s.
    """

    plant: Any
    torque_map: TorqueMap
    models: dict[str, Any]
    tracking: dict[str, dict[str, float]]
    files: dict[str, Path] = field(default_factory=dict)
    elapsed: float = 0.0


def run_pam_demo(out_dir: str | os.PathLike[str] | None = "recopt-demo-pam", seed: int = 0,
                 figures: bool = True, n_demands: int = 10_000,
                 progress: Callable[[str], None] | None = None) -> PamDemoResult:
    """The whole pipeline on the virtual pneumatic-muscle pair, linear beside spline.

    The rig measures the muscle pair (±30°, 0–6 bar in 0.5 bar steps), both model
    families are fitted to the same map, and each model's default allocator serves
    ``n_demands`` demands drawn from the plant's own attainable set; the plant judges
    the result.

    Parameters
    ----------
    out_dir : path or None
        Folder for ``torque_map.csv``, ``model_linear.json``, ``model_spline.json`` and
        the figures; None writes nothing.
    seed : int
        Seed of the rig's sensor noise (the demands use the same seed).
    figures : bool
        Whether to draw the PNG figures.
    n_demands : int
        Demands for the tracking comparison.
    progress : callable, optional
        Called with a short line before each step (the CLI prints them on stderr).

    Returns
    -------
    PamDemoResult
    """
    from .bench import plant_tracking
    from .plant import pam_rig_protocol, virtual_muscle_pair

    say = progress or (lambda line: None)
    start = time.perf_counter()
    plant = virtual_muscle_pair()
    say("measuring the virtual muscle pair on the rig")
    tm = VirtualRig(plant, pam_rig_protocol(), seed=seed).measure().torque_map
    say("fitting the linear and the spline model")
    models: dict[str, Any] = {
        "linear": fit(tm, source_name="virtual muscle pair rig"),
        "spline": fit(tm, pressure_model="spline", source_name="virtual muscle pair rig")}
    errors: dict[str, dict[str, np.ndarray]] = {name: {} for name in models}
    say(f"allocating {n_demands:,} demands with each model and judging them on the plant")
    tracking = {name: plant_tracking(plant, m, n=n_demands, seed=seed, errors=errors[name])
                for name, m in models.items()}
    result = PamDemoResult(plant, tm, models, tracking)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        result.files["torque_map"] = tm.to_csv(out / "torque_map.csv")
        for name, m in models.items():
            result.files[f"model_{name}"] = m.save(out / f"model_{name}.json")
        if figures:
            from . import plotting

            say("drawing the figures")
            labels = {"linear": "linear in pressure", "spline": "spline"}
            figs = {
                "fig_torque_map": plotting.plot_torque_map(tm, "Virtual muscle pair: "
                                                               "single-muscle torque maps"),
                "fig_pressure_fits": plotting.plot_pressure_fits(
                    tm, {labels[k]: m for k, m in models.items()}),
                "fig_tracking": plotting.plot_tracking(
                    {labels[k]: e for k, e in errors.items()}),
            }
            result.files.update(_save_figures(figs, out))
    result.elapsed = time.perf_counter() - start
    return result


def _save_figures(figs: dict[str, Any], out: Path) -> dict[str, Path]:
    """Each ``fig_NAME`` figure as ``out/NAME.png`` (110 dpi); the paths by role."""
    from ._atomic import save_figure

    files = {}
    for name, fig in figs.items():
        path = out / f"{name.removeprefix('fig_')}.png"
        save_figure(fig, path, dpi=110)
        files[name] = path
    return files
