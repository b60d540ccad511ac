"""Time to build the models from the description, and raw MuJoCo stepping speed.

Run: python benchmarks/model_build.py [--json]
Prints a table (median of repeats) and, with --json, one JSON object as the last line.
"""

from __future__ import annotations

import argparse
import json
import time

import mujoco
import numpy as np

from exostab.model.backends import build_adam, build_pinocchio
from exostab.model.description import load_description
from exostab.model.mjcf import build_mujoco_model, mjcf_string
from exostab.model.standing import standing_configuration
from exostab.model.urdf import urdf_string


def median_seconds(function, repeats: int) -> float:
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        samples.append(time.perf_counter() - start)
    return float(np.median(samples))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    description = load_description()
    rows = {
        "load description (TOML)": median_seconds(load_description, 20),
        "MJCF string": median_seconds(lambda: mjcf_string(description), 20),
        "MuJoCo compile": median_seconds(lambda: build_mujoco_model(description), 10),
        "URDF string": median_seconds(lambda: urdf_string(description), 20),
        "Pinocchio model": median_seconds(lambda: build_pinocchio(description), 10),
        "adam/CasADi model": median_seconds(lambda: build_adam(description), 5),
        "standing pose solve": median_seconds(lambda: standing_configuration(description), 3),
    }
    model = build_mujoco_model(description)
    data = mujoco.MjData(model)
    data.qpos[:] = standing_configuration(description).qpos
    steps = 2000
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    step_rate = steps / (time.perf_counter() - start)
    print(f"{'operation':<28}{'median [ms]':>12}")
    for name, seconds in rows.items():
        print(f"{name:<28}{1e3 * seconds:>12.2f}")
    print(
        f"{'mj_step (double support)':<28}{1e6 / step_rate:>12.3f} µs/step = {step_rate:,.0f} steps/s "
        f"({step_rate * model.opt.timestep:.0f}x real time)"
    )
    if args.json:
        print(json.dumps({"ms": {k: 1e3 * v for k, v in rows.items()}, "mj_steps_per_s": step_rate}))


if __name__ == "__main__":
    main()
