"""COM estimator error against the simulator's truth over closed-loop walks (issue 11, part 3).

    python benchmarks/com_estimation.py [--profiles ideal,hardware] [--seeds 3] [--steps 10]
        [--velocity difference|kinematic] [--json]

Each walk (ankle controller on, the shipped gait) is logged at the control rate; the estimator
(:class:`exostab.control.com_estimator.ComEstimator`) runs on the *measured* encoders and pelvis
IMU (with the profile's noise, bias and quantisation) and the controller's stance leg, and is
compared with MuJoCo's COM minus the true stance sole origin of the simulated (perturbed) model.
Prints the RMS and max error of position [mm] and velocity [mm/s] per profile, over single
support (the first 20 ms after each leg swap excluded, while the filter re-converges).
"""

from __future__ import annotations

import argparse
import json
import sys

import mujoco
import numpy as np

from exostab.control.com_estimator import ComEstimator
from exostab.control.controller import ControllerConfig
from exostab.gait.gait_file import load_gait
from exostab.gait.library import default_gait_path
from exostab.model.description import load_description
from exostab.model.mjcf import build_mujoco_model
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import WalkSettings, simulate_walk


def walk_errors(profile: str, seed: int, steps: int, velocity: str = "difference") -> dict[str, np.ndarray]:
    description = load_description("atalante_loaded")
    gait = load_gait(default_gait_path(), description.joint_names)
    gap = load_reality_gap(profile)
    result = simulate_walk(
        description, gait, ControllerConfig(), sample_gap(gap, seed), WalkSettings(steps=steps, log=True)
    )
    log = result.log
    sampled = sample_gap(gap, seed)
    model = build_mujoco_model(
        sampled.description(description), options=sampled.simulation_options(collision_links=True)
    )
    data = mujoco.MjData(model)
    sites = {side: model.site(f"{side}_sole").id for side in ("left", "right")}
    estimator = ComEstimator(description, velocity=velocity)
    position_errors, velocity_errors = [], []
    previous_truth = None
    since_swap = 0.0
    for k in range(len(log["time"])):
        stance = "right" if log["stance"][k] == 0 else "left"
        estimate = estimator.update(
            float(log["time"][k]),
            log["joint_positions"][k],
            log["pelvis_imu_quat"][k],
            stance,
            log["joint_velocities"][k],
            log["pelvis_imu_gyro"][k],
        )
        data.qpos[:] = log["qpos"][k]
        data.qvel[:] = log["qvel"][k]
        mujoco.mj_forward(model, data)
        mujoco.mj_subtreeVel(model, data)  # not part of mj_forward without a subtree sensor
        truth = data.subtree_com[1] - data.site_xpos[sites[stance]]
        # True COM velocity relative to the (planted) stance sole: the COM's world velocity.
        truth_velocity = data.subtree_linvel[1].copy()
        since_swap = (
            0.0 if (previous_truth is not None and previous_truth[1] != stance) else since_swap + 1e-3
        )
        previous_truth = (truth, stance)
        if since_swap >= 0.02:
            position_errors.append(estimate.position - truth)
            velocity_errors.append(estimate.velocity - truth_velocity)
    return {
        "position": np.array(position_errors),
        "velocity": np.array(velocity_errors),
        "steps": result.steps_walked,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profiles", default="ideal,hardware")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument(
        "--velocity", default="difference", help="the estimator's velocity: difference (default) or kinematic"
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = []
    header = (
        f"{'profile':<10}{'seeds':>6}{'ticks':>8}{'pos RMS [mm]':>14}{'pos max [mm]':>14}"
        f"{'vel RMS [mm/s]':>16}{'vel max [mm/s]':>16}"
    )
    print(header)
    print("-" * len(header))
    for profile in args.profiles.split(","):
        errors = [walk_errors(profile, seed, args.steps, args.velocity) for seed in range(args.seeds)]
        position = np.concatenate([e["position"] for e in errors])
        velocity = np.concatenate([e["velocity"] for e in errors])
        row = {
            "profile": profile,
            "seeds": args.seeds,
            "ticks": len(position),
            "steps_walked": [int(e["steps"]) for e in errors],
            "position_rms_mm": float(1e3 * np.sqrt(np.mean(np.sum(position**2, axis=1)))),
            "position_max_mm": float(1e3 * np.linalg.norm(position, axis=1).max()),
            "velocity_rms_mm_s": float(1e3 * np.sqrt(np.mean(np.sum(velocity**2, axis=1)))),
            "velocity_max_mm_s": float(1e3 * np.linalg.norm(velocity, axis=1).max()),
        }
        rows.append(row)
        print(
            f"{profile:<10}{args.seeds:>6}{row['ticks']:>8}{row['position_rms_mm']:>14.2f}{row['position_max_mm']:>14.2f}"
            f"{row['velocity_rms_mm_s']:>16.1f}{row['velocity_max_mm_s']:>16.1f}"
        )
    if args.json:
        print(json.dumps({"rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
