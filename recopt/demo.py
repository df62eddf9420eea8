"""The main job on the embedded default: virtual rig → torque map → fit → validation."""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .data import TorqueMap
from .model import RECModel, Validation, fit, validate
from .plant import VirtualRig, VirtualSREC, virtual_srec

__all__ = ["DemoResult", "run_demo", "validation_grid"]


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


def run_demo(
    out_dir: str | os.PathLike[str] | None = "recopt-demo",
    seed: int = 0,
    figures: bool = True,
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

    Returns
    -------
    DemoResult
    """
    start = time.perf_counter()
    plant = virtual_srec()
    rig = VirtualRig(plant, seed=seed)
    measurement = rig.measure()
    tm = measurement.torque_map
    model = fit(tm, source_name="virtual sREC rig")
    th, p1, p2 = validation_grid(plant)
    joint = rig.measure_joint(th, p1, p2)
    stiffness = rig.measure_joint_stiffness(th, p1, p2)
    validations = {
        mode: validate(model.with_passive(mode), th, p1, p2, joint.torque, stiffness)
        for mode in ("once", "paper")
    }
    result = DemoResult(plant, tm, measurement.duration, model, validations)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        result.files["torque_map"] = tm.to_csv(out / "torque_map.csv")
        result.files["model"] = model.save(out / "model.json")
        if figures:
            from . import plotting

            figs = {
                "fig_torque_map": plotting.plot_torque_map(tm),
                "fig_hysteresis": plotting.plot_hysteresis(tm),
                "fig_fit": plotting.plot_fit(model, tm),
                "fig_residuals": plotting.plot_residuals(model.fit_report),
                "fig_stiffness": plotting.plot_stiffness(model, plant=plant),
                "fig_validation": plotting.plot_validation(list(validations.values())),
            }
            for name, fig in figs.items():
                path = out / f"{name.removeprefix('fig_')}.png"
                fig.savefig(path, dpi=110)
                result.files[name] = path
    result.elapsed = time.perf_counter() - start
    return result
