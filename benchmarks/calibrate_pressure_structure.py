"""Calibrate the linear fit's pressure-structure test (``FitReport.pressure_structure_hint``).

    python benchmarks/calibrate_pressure_structure.py [--seeds N] [--out FILE]

Measures, on the virtual rig, every member of the actuator corpus and the virtual muscle
pair (maps nonlinear in pressure: the test must fire) and the virtual sREC, the seed's REC,
linear in pressure, with its rig's sensor noise and with ten times it, over ``--seeds``
seeds (the test must not fire); fits each with the linear family and prints each
chamber's statistic (:func:`recopt.model._linear_fit.pressure_structure`): the RMS of the
residual part that terms nonlinear in pressure explain, as a fraction of the torque's
spread, the share of the residual variance it is, and the F-test's p-value. The threshold
``PRESSURE_STRUCTURE_WARN`` lies between the two groups; the report gives the margin on
each side. About 10 s a seed.
"""

from __future__ import annotations

import argparse
import warnings

import recopt
from recopt.bench._machine_info import machine_info
from recopt.model._linear_fit import PRESSURE_STRUCTURE_P, PRESSURE_STRUCTURE_WARN
from recopt.plant import (
    RigProtocol,
    VirtualRig,
    actuator_corpus,
    pam_rig_protocol,
    virtual_muscle_pair,
    virtual_srec,
)

#: The rig's torque noise (N·m) the sREC is measured with: the protocol's default and ten
#: times it (the tolerance band widened so the rig still finds steady states).
NOISES = (0.03, 0.3)


def cases(seeds: int) -> list[tuple[str, bool, recopt.TorqueMap]]:
    """(name, nonlinear in pressure, torque map) of every calibration map."""
    out = [(m.name, True, VirtualRig(m.plant, m.protocol, seed=0).measure().torque_map)
           for m in actuator_corpus()]
    out.append(("virtual muscle pair", True,
                VirtualRig(virtual_muscle_pair(), pam_rig_protocol(), seed=0)
                .measure().torque_map))
    for seed in range(seeds):
        for noise in NOISES:
            protocol = RigProtocol(torque_noise=noise, torque_tolerance=max(0.15, 5 * noise))
            out.append((f"virtual sREC, noise {noise:g} N·m, seed {seed}", False,
                        VirtualRig(virtual_srec(), protocol, seed=seed).measure()
                        .torque_map))
    return out


def report(seeds: int) -> str:
    """The calibration table in Markdown."""
    rows, fire, quiet = [], [], []
    for name, nonlinear, tm in cases(seeds):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", recopt.errors.FitWarning)  # poor fits: expected
            rep = recopt.fit(tm).fit_report
        for c in rep.chambers:
            (fire if nonlinear else quiet).append(c.pressure_structure)
            rows.append(f"| {name} | {c.chamber} | {'yes' if nonlinear else 'no'} | "
                        f"{c.rmse:.3f} | {100 * c.pressure_structure:.2f} % | "
                        f"{100 * c.pressure_structure_share:.0f} % | "
                        f"{c.pressure_structure_pvalue:.1e} | "
                        f"{'fires' if c.shows_pressure_structure else '—'} |")
    m = machine_info()
    return "\n".join([
        "# The linear fit's pressure-structure test, calibrated", "",
        f"`python benchmarks/calibrate_pressure_structure.py --seeds {seeds}`. Machine: "
        f"{m.get('cpu', '?')}, Python {m.get('python', '?')}.", "",
        "Each map measured on the virtual rig and fitted with the linear family "
        "(`recopt.fit(tm)`); per chamber: the RMS of the residual part that terms "
        "x^j·(p/p_top)^m (j ≤ 2, m = 2, 3) explain, as a fraction of the torque's standard "
        "deviation; the share of the residual variance it is; the F-test's p-value. The "
        f"test fires at ≥ {100 * PRESSURE_STRUCTURE_WARN:g} % with p < "
        f"{PRESSURE_STRUCTURE_P:g}.", "",
        "| map | chamber | nonlinear in p | linear RMSE [N·m] | structure / spread | "
        "share of residual variance | F-test p | test |",
        "|---|---:|---|---:|---:|---:|---:|---|",
        *rows, "", _margins(fire, quiet), ""])


def _margins(fire: list[float], quiet: list[float]) -> str:
    """The sentence on how far each group lies from the threshold."""
    parts = []
    if fire:
        lo = min(fire)
        parts.append(f"Smallest statistic of a map nonlinear in pressure: {100 * lo:.2f} % "
                     f"({lo / PRESSURE_STRUCTURE_WARN:.1f} × the threshold).")
    if quiet:
        hi = max(quiet)
        parts.append(f"Largest of the sREC: {100 * hi:.2f} % "
                     f"({PRESSURE_STRUCTURE_WARN / hi:.1f} × below it).")
    if fire and quiet:
        parts.append("The share of the residual variance alone, or the F-test alone, does "
                     "not separate them: the sREC's residuals are mostly pressure structure "
                     "too (significant at its number of captures), but a small one against "
                     "its torque's spread.")
    return " ".join(parts)


def main() -> None:
    """Print the report (and write it with ``--out``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3, help="sREC seeds per noise (3)")
    parser.add_argument("--out", help="also write the report to this file")
    args = parser.parse_args()
    text = report(args.seeds)
    print(text)
    if args.out:
        from recopt._atomic import write_text

        write_text(args.out, text, encoding="utf-8")


if __name__ == "__main__":
    main()
