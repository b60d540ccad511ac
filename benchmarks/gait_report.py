"""The comfort and effort figures of gaits, side by side (issue 14: frost_like vs the default).

Run: python benchmarks/gait_report.py [GAIT ...] [--model M] [--out DIR] [--json]
(GAIT: a file or a shipped gait's name, default and paper; default GAITs: the shipped gait and
results/gaits/frost_like.json, built by
``python benchmarks/build_gaits.py --only frost_like``).

Everything is measured by the independent check (:func:`exostab.gait.check.check_gait`: MuJoCo
inverse dynamics on 200 samples per step), not taken from the optimiser:

- cost: ∫‖u‖²dt per step [N²·m²·s] of the check's torques (trapezoid in t = τ·T), beside the
  optimiser's own cost (which adds its pelvis term);
- peak torque / limit, max over joints and samples;
- COP in the stance sole frame about the sole box's centre: x and y range [mm], the fraction of
  the sole's half extents reached, and the share of the step inside the paper's 96 × 36 mm
  rectangle under the ankle and inside the rectangle of 80 % of the sole centred on it;
- clearance: swing sole height at τ = ½ and its maximum [mm];
- swing sole at impact (τ = 1, before the impact): vertical and horizontal speed [m/s] and
  angular speed ‖ω‖ [rad/s]; the same at lift-off (τ = 0);
- pelvis roll range [deg]; the check's verdict.

With ``--out DIR`` the check's figures of each gait go to ``DIR/<gait name>/``. Prints a table
and, with --json, one JSON object as the last line.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
PAPER_COP = (0.096, 0.036)
"""The paper's COP rectangle under the ankle [m] (length, width)."""
SOLE_FRACTION = 0.8


def sole_velocity(machine: Any, qpos: np.ndarray, qvel: np.ndarray, side: str) -> np.ndarray:
    """(6,) world linear [m/s] and angular [rad/s] velocity of ``side``'s sole at (qpos, qvel)."""
    import mujoco

    from exostab.gait.check.machine import site_jacobian

    machine.data.qpos[:] = qpos
    mujoco.mj_fwdPosition(machine.model, machine.data)
    return site_jacobian(machine.model, machine.data, machine.site[side]) @ qvel


def gait_figures(gait: Any, description: Any, out: Path | None) -> dict[str, Any]:
    """The figures of one gait (see the module docstring)."""
    from exostab.gait.check import check_gait, plot_gait_check
    from exostab.gait.check.machine import Machine

    report = check_gait(gait, description)
    machine = Machine(description)
    integral, duration = 0.0, 0.0
    inside_paper, inside_sole, loaded_samples = 0, 0, 0
    mid_heights, impacts, liftoffs = [], [], []
    cops = []
    for samples in report.domains:
        foot = description.foot(samples.stance)
        time = samples.tau * samples.step_duration
        integral += float(np.trapezoid(np.sum(samples.torques**2, axis=1), time))
        duration += samples.step_duration
        loaded = samples.wrench_in_sole[:, 2] > 0
        cop = samples.cop_in_sole[loaded]
        cops.append(cop * (1.0 if samples.stance == "right" else np.array([1.0, -1.0])))
        ankle = foot.position_ankle_in_sole[:2]
        half_sole = foot.sole_half_extent_in_foot[:2]
        inside_paper += int(np.sum(np.all(np.abs(cop - ankle) <= np.array(PAPER_COP) / 2, axis=1)))
        inside_sole += int(np.sum(np.all(np.abs(cop) <= SOLE_FRACTION * half_sole, axis=1)))
        loaded_samples += int(np.sum(loaded))
        mid_heights.append(float(np.interp(0.5, samples.tau, samples.swing_height)))
        impacts.append(sole_velocity(machine, samples.qpos[-1], samples.qvel[-1], samples.swing))
        liftoffs.append(sole_velocity(machine, samples.qpos[0], samples.qvel[0], samples.swing))
    cop = np.concatenate(cops)
    half = report.sole_half_extent
    roll = np.concatenate([samples.base_rpy[:, 0] for samples in report.domains])
    steps = len(report.domains)
    impact, liftoff = impacts[0], liftoffs[0]  # domain 0 (the symmetric form has one)
    figures = plot_gait_check(report, out) if out is not None else []
    return {
        "passed": report.passed,
        "failing": [item.name for item in report.items if not item.passed],
        "optimiser_cost": gait.solver.get("cost"),
        "iterations": gait.solver.get("iterations"),
        "solve_time_s": gait.solver.get("solve_time_s"),
        "torque_squared_per_step": integral / steps,
        "peak_torque_ratio": report.item("torque").value,
        "cop_x_range_mm": [float(cop[:, 0].min() * 1e3), float(cop[:, 0].max() * 1e3)],
        "cop_y_range_mm": [float(cop[:, 1].min() * 1e3), float(cop[:, 1].max() * 1e3)],
        "cop_fraction_of_sole": [
            float(np.abs(cop[:, 0]).max() / half[0]),
            float(np.abs(cop[:, 1]).max() / half[1]),
        ],
        "cop_inside_paper_rectangle": inside_paper / loaded_samples,
        "cop_inside_80pct_sole": inside_sole / loaded_samples,
        "clearance_mid_step_mm": min(mid_heights) * 1e3,
        "clearance_max_mm": float(max(s.swing_height.max() for s in report.domains) * 1e3),
        "impact_vertical_speed": float(impact[2]),
        "impact_horizontal_speed": float(math.hypot(impact[0], impact[1])),
        "impact_angular_speed": float(np.linalg.norm(impact[3:])),
        "liftoff_vertical_speed": float(liftoff[2]),
        "liftoff_horizontal_speed": float(math.hypot(liftoff[0], liftoff[1])),
        "liftoff_angular_speed": float(np.linalg.norm(liftoff[3:])),
        "pelvis_roll_range_deg": [float(np.degrees(roll.min())), float(np.degrees(roll.max()))],
        "figures": [str(f) for f in figures],
    }


ROWS = (
    ("check", lambda r: "passed" if r["passed"] else "FAILED: " + ",".join(r["failing"])),
    ("optimiser cost (incl. pelvis term)", lambda r: f"{r['optimiser_cost']:.0f}"),
    ("∫‖u‖²dt per step [N²m²s]", lambda r: f"{r['torque_squared_per_step']:.0f}"),
    ("peak |u| / limit", lambda r: f"{r['peak_torque_ratio']:.3f}"),
    ("COP x range about sole centre [mm]", lambda r: "{:.1f} .. {:.1f}".format(*r["cop_x_range_mm"])),
    ("COP y range [mm]", lambda r: "{:.1f} .. {:.1f}".format(*r["cop_y_range_mm"])),
    ("COP / sole half extent x, y", lambda r: "{:.2f}, {:.2f}".format(*r["cop_fraction_of_sole"])),
    ("COP in paper 96x36 mm (ankle)", lambda r: f"{r['cop_inside_paper_rectangle']:.0%}"),
    ("COP in 80 % of sole (centred)", lambda r: f"{r['cop_inside_80pct_sole']:.0%}"),
    (
        "clearance at mid-step / max [mm]",
        lambda r: f"{r['clearance_mid_step_mm']:.1f} / {r['clearance_max_mm']:.1f}",
    ),
    ("impact vertical speed [m/s]", lambda r: f"{r['impact_vertical_speed']:.3f}"),
    ("impact horizontal speed [m/s]", lambda r: f"{r['impact_horizontal_speed']:.3f}"),
    ("foot angular speed at impact [rad/s]", lambda r: f"{r['impact_angular_speed']:.3f}"),
    ("lift-off vertical speed [m/s]", lambda r: f"{r['liftoff_vertical_speed']:.3f}"),
    ("lift-off horizontal speed [m/s]", lambda r: f"{r['liftoff_horizontal_speed']:.3f}"),
    ("foot angular speed at lift-off [rad/s]", lambda r: f"{r['liftoff_angular_speed']:.3f}"),
    ("pelvis roll range [deg]", lambda r: "{:.1f} .. {:.1f}".format(*r["pelvis_roll_range_deg"])),
    ("iterations / solve [s]", lambda r: f"{r['iterations']} / {r['solve_time_s']:.1f}"),
)


def format_table(results: dict[str, dict[str, Any]]) -> str:
    """One row per figure, one column per gait."""
    names = list(results)
    width = max(len(label) for label, _ in ROWS)
    lines = [f"{'':<{width}}" + "".join(f"{name:>22}" for name in names)]
    lines.append("-" * len(lines[0]))
    for label, cell in ROWS:
        lines.append(f"{label:<{width}}" + "".join(f"{cell(results[name]):>22}" for name in names))
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gaits", nargs="*", help="gait files or 'default'")
    parser.add_argument("--model", default="atalante_loaded")
    parser.add_argument("--out", type=Path, default=None, help="folder for the check's figures")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    from exostab.cli.common import gait_path
    from exostab.gait.gait_file import load_gait
    from exostab.model.description import load_description

    names = args.gaits or ["default", str(REPO / "results" / "gaits" / "frost_like.json")]
    description = load_description(args.model)
    results = {}
    for name in names:
        path = gait_path(name)
        label = name if Path(name) != path else path.stem  # a shipped gait's name, or the file's
        gait = load_gait(path, description.joint_names)
        results[label] = gait_figures(gait, description, args.out / label if args.out else None)
        results[label]["gait"] = str(path)
    print(format_table(results))
    for result in results.values():
        for figure in result["figures"]:
            print(f"  wrote {figure}")
    if args.json:
        print(json.dumps(results, sort_keys=True))


if __name__ == "__main__":
    main()
