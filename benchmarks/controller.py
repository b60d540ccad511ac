"""Controller tick time and closed-loop real-time factor.

Run: python benchmarks/controller.py [--steps N] [--json]
- tick: AnkleCompensationController.step on the readings recorded along a walk (ideal profile),
  replayed; p50 / p99 in µs (goal: p99 < 50 µs), ankle components on and off, and on with the
  hip regulator and with every hip component (regulator + H-LIP foot placement);
- closed loop: simulated seconds per wall-clock second of a walk, per profile and ankle setting
  (goal: >= 30x on one core), split into controller / sensor read / physics shares.
Prints a table and, with --json, one JSON object as the last line.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from exostab.control.controller import AnkleCompensationController, ControllerConfig
from exostab.gait.gait_file import load_gait
from exostab.gait.library import default_gait_path
from exostab.model.description import load_description
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import WalkSettings, simulate_walk


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    description = load_description()
    gait = load_gait(default_gait_path(), description.joint_names)

    # Record the readings of a walk, then replay them through a fresh controller.
    from exostab.control.sensors import ImuReading, SensorReading

    walk = simulate_walk(
        description,
        gait,
        ControllerConfig(),
        sample_gap(load_reality_gap("ideal"), 0),
        WalkSettings(steps=args.steps, log=True),
    )
    log = walk.log
    imu_names = [imu.name for imu in description.imus]
    readings = [
        SensorReading(
            float(log["time"][k]),
            log["joint_positions"][k],
            log["joint_velocities"][k],
            {
                name: ImuReading(log[f"{name}_quat"][k], log[f"{name}_gyro"][k], log[f"{name}_accel"][k])
                for name in imu_names
            },
            {"left": log["load_cells_left"][k], "right": log["load_cells_right"][k]},
        )
        for k in range(log["time"].size)
    ]
    rows = {}
    for label, components, hips in (
        ("on", "on", "off"),
        ("off", "off", "off"),
        ("on + hip regulator", "on", "hip_roll,hip_pitch"),
        ("on + hips on", "on", "on"),
    ):
        controller = AnkleCompensationController(
            gait, description, ControllerConfig.from_components(components, hips)
        )
        durations = np.empty(len(readings))
        for k, reading in enumerate(readings):
            start = time.perf_counter()
            controller.step(reading)
            durations[k] = time.perf_counter() - start
        rows[f"tick, ankle {label}"] = (
            float(np.percentile(durations, 50) * 1e6),
            float(np.percentile(durations, 99) * 1e6),
        )
    loops = {}
    for profile in ("ideal", "hardware"):
        for components in ("on", "off"):
            result = simulate_walk(
                description,
                gait,
                ControllerConfig.from_components(components),
                sample_gap(load_reality_gap(profile), 1),
                WalkSettings(steps=args.steps),
            )
            loops[f"{profile}, ankle {components}"] = (result.time, result.wall_time, result.steps_walked)
    print(f"{'controller tick':<34}{'p50 [µs]':>10}{'p99 [µs]':>10}   (goal p99 < 50 µs)")
    for name, (p50, p99) in rows.items():
        print(f"{name:<34}{p50:>10.1f}{p99:>10.1f}")
    header = f"{'closed loop (1 core)':<28}{'sim [s]':>10}{'wall [s]':>10}{'RT factor':>11}{'steps':>7}"
    print(header + "   (goal >= 30x)")
    for name, (simulated, wall, steps) in loops.items():
        print(f"{name:<28}{simulated:>10.2f}{wall:>10.2f}{simulated / wall:>10.1f}x{steps:>7}")
    if args.json:
        print(
            json.dumps(
                {
                    "tick_us": {k: {"p50": v[0], "p99": v[1]} for k, v in rows.items()},
                    "closed_loop": {
                        k: {"sim_s": v[0], "wall_s": v[1], "rt": v[0] / v[1]} for k, v in loops.items()
                    },
                }
            )
        )


if __name__ == "__main__":
    main()
