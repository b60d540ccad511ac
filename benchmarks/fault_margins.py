"""How close clean walks come to the fault model's thresholds (issue 13): the false-alarm margin.

Run: python benchmarks/fault_margins.py [--steps N] [--seeds N] [--json]
Walks the shipped gait (and every held-out gait in results/gaits/*.json that exists, built by
``python benchmarks/build_gaits.py``, plus a 50 kg / 1.60 m patient plant) with the ankle
controller, under the ideal, terrain, imperfections and hardware profiles, seeds 0..N-1, logs
every reading, and reports for each detection rule of :mod:`exostab.control.fault_monitor` the
worst value a clean reading reached against the rule's threshold, and how many ticks the
monitor flagged (a clean walk must flag none). Prints a table and, with --json, one JSON object
as the last line.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from exostab.control.controller import ControllerConfig
from exostab.control.fault_monitor import USED_IMUS, FaultConfig, FaultMonitor
from exostab.errors import ExostabError
from exostab.gait.gait_file import load_gait
from exostab.gait.library import default_gait_path
from exostab.model.description import load_description
from exostab.model.patient import Patient, patient_description
from exostab.model.side import SIDES
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import WalkSettings, logged_readings, simulate_walk

GAITS_DIR = Path(__file__).resolve().parent.parent / "results" / "gaits"
HELD_OUT = ("two_domain", "frost_like", "fast", "long_step", "slow", "narrow", "short_step")
PROFILES = ("ideal", "terrain", "imperfections", "hardware")


def margins(readings, monitor: FaultMonitor, dt: float) -> dict[str, float]:
    """The worst value of each rule's statistic over ``readings``, and the flags raised."""
    config = monitor.config
    worst = {
        "abs_joint_position": 0.0,
        "abs_joint_speed": 0.0,
        "abs_gyro": 0.0,
        "abs_accel": 0.0,
        "joint_jump": 0.0,
        "quat_norm_error": 0.0,
        "cell_abs_force": 0.0,
        "cell_min_fz_plus_tension": math.inf,
        "foot_min_fz": math.inf,
        "foot_min_fz_plus_shear": math.inf,
        "foot_max_fz": 0.0,
        "imu_encoder_angle": 0.0,
        "time_gap_periods": 0.0,
        "stale": 0,
        "flagged_ticks": 0,
    }
    monitor.reset(readings[0].time)
    flags: dict[str, int] = {}
    for previous, reading in zip([None, *readings[:-1]], readings, strict=True):
        worst["abs_joint_position"] = max(
            worst["abs_joint_position"], float(np.abs(reading.joint_positions).max())
        )
        worst["abs_joint_speed"] = max(
            worst["abs_joint_speed"], float(np.abs(reading.joint_velocities).max())
        )
        for name in USED_IMUS:
            imu = reading.imus[name]
            worst["abs_gyro"] = max(worst["abs_gyro"], float(np.abs(imu.gyro).max()))
            worst["abs_accel"] = max(worst["abs_accel"], float(np.abs(imu.accel).max()))
            worst["quat_norm_error"] = max(
                worst["quat_norm_error"], abs(float(np.linalg.norm(imu.quat)) - 1.0)
            )
        for side in SIDES:
            cells = reading.load_cells[side]
            worst["cell_abs_force"] = max(worst["cell_abs_force"], float(np.abs(cells).max()))
            total = float(cells[:, 2].sum())
            shear = math.hypot(float(cells[:, 0].sum()), float(cells[:, 1].sum()))
            worst["cell_min_fz_plus_tension"] = min(
                worst["cell_min_fz_plus_tension"],
                float(cells[:, 2].min()) + config.cell_tension * (abs(total) + shear),
            )
            worst["foot_min_fz_plus_shear"] = min(
                worst["foot_min_fz_plus_shear"], total + config.shear_friction * shear
            )
            worst["foot_min_fz"] = min(worst["foot_min_fz"], total)
            worst["foot_max_fz"] = max(worst["foot_max_fz"], total)
            worst["imu_encoder_angle"] = max(
                worst["imu_encoder_angle"], monitor.imu_encoder.angle(side, reading)
            )
        if previous is not None:
            elapsed = reading.time - previous.time
            worst["time_gap_periods"] = max(worst["time_gap_periods"], elapsed / dt)
            jump = float(np.abs(reading.joint_positions - previous.joint_positions).max())
            worst["joint_jump"] = max(worst["joint_jump"], jump)
            worst["stale"] += int(np.array_equal(reading.buffer[1:], previous.buffer[1:]))
        check = monitor.check(reading, dt)
        worst["flagged_ticks"] += int(bool(check.faults))
        for fault in check.faults:
            flags[fault] = flags.get(fault, 0) + 1
    worst["flags"] = flags
    return worst


LOWER_BOUNDS = ("cell_min_fz_plus_tension", "foot_min_fz", "foot_min_fz_plus_shear")
"""Statistics whose threshold is a lower bound (the rest are upper bounds)."""
THRESHOLDS = {
    "abs_joint_position": lambda c: c.joint_position_limit,
    "abs_joint_speed": lambda c: c.joint_speed_limit,
    "abs_gyro": lambda c: c.gyro_limit,
    "abs_accel": lambda c: c.accel_limit,
    "joint_jump": lambda c: c.joint_speed_limit * c.period + c.joint_jump_margin,
    "quat_norm_error": lambda c: min(1.0 - c.quat_norm_range[0], c.quat_norm_range[1] - 1.0),
    "cell_abs_force": lambda c: c.cell_full_scale,
    "cell_min_fz_plus_tension": lambda c: -c.cell_negative,
    "foot_min_fz": lambda c: -c.cell_negative,
    "foot_min_fz_plus_shear": lambda c: -c.cell_negative,
    "foot_max_fz": lambda c: c.foot_load_limit,
    "imu_encoder_angle": lambda c: c.imu_encoder_angle,
    "time_gap_periods": lambda c: c.max_time_gap_periods,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument(
        "--only",
        default="",
        help="comma-separated case names: default, the held-out gaits, patient_50kg_1.60m (default: all)",
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    description = load_description()
    config = FaultConfig()
    monitor = FaultMonitor(description, config)
    cases = [("default", default_gait_path(), None)]
    cases += [
        (name, GAITS_DIR / f"{name}.json", None) for name in HELD_OUT if (GAITS_DIR / f"{name}.json").exists()
    ]
    cases.append(("patient_50kg_1.60m", default_gait_path(), Patient(mass=50.0, height=1.60)))
    if args.only:
        cases = [case for case in cases if case[0] in args.only.split(",")]
    total: dict[str, float] = {}
    flags: dict[str, int] = {}
    rows = []
    walks = 0
    for name, path, patient in cases:
        plant = patient_description(patient) if patient is not None else None
        for profile in PROFILES:
            for seed in range(args.seeds):
                try:
                    gait = load_gait(path, description.joint_names)
                    walk = simulate_walk(
                        description,
                        gait,
                        ControllerConfig(),
                        sample_gap(load_reality_gap(profile), seed),
                        WalkSettings(steps=args.steps, log=True),
                        plant=plant,
                    )
                except ExostabError as error:
                    rows.append({"gait": name, "profile": profile, "seed": seed, "not_run": str(error)})
                    continue
                walks += 1
                worst = margins(logged_readings(walk.log, description), monitor, 0.001)
                for fault, count in worst.pop("flags").items():
                    flags[fault] = flags.get(fault, 0) + count
                rows.append(
                    {"gait": name, "profile": profile, "seed": seed, "steps": walk.steps_walked, **worst}
                )
                for key, value in worst.items():
                    if key in LOWER_BOUNDS:
                        total[key] = min(total.get(key, math.inf), value)
                    elif key in ("stale", "flagged_ticks"):
                        total[key] = total.get(key, 0) + value
                    else:
                        total[key] = max(total.get(key, 0.0), value)
                print(
                    f"{name:32s} {profile:13s} seed {seed}: {walk.steps_walked:3d} steps, "
                    f"flagged ticks {worst['flagged_ticks']}"
                )
    print(f"\n{walks} clean walks of {args.steps} steps; worst clean value against each threshold:")
    print(f"{'rule statistic':26s} {'worst clean':>12s} {'threshold':>12s} {'margin':>8s}")
    for key, threshold in THRESHOLDS.items():
        limit = threshold(config)
        value = total.get(key, float("nan"))
        if key in LOWER_BOUNDS:
            margin = limit / value if value < 0 else math.inf
        else:
            margin = limit / value if value > 0 else math.inf
        shown = f"{margin:7.1f}×" if margin < 1e4 else "   >1e4"
        print(f"{key:26s} {value:12.4g} {limit:12.4g} {shown}")
    stale, flagged = total.get("stale", 0), total.get("flagged_ticks", 0)
    print(f"stale readings: {stale}; ticks flagged on clean walks: {flagged}")
    if flags:
        print("flags on clean walks: " + ", ".join(f"{k} ×{v}" for k, v in sorted(flags.items())))
    if args.json:
        print(
            json.dumps(
                {
                    "walks": walks,
                    "steps": args.steps,
                    "seeds": args.seeds,
                    "worst": total,
                    "flags": flags,
                    "rows": rows,
                }
            )
        )


if __name__ == "__main__":
    main()
