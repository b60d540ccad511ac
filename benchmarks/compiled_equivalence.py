"""The compiled controller against the reference beyond the tests: other gaits, users, profiles.

Run: python benchmarks/compiled_equivalence.py [--steps N] [--seed S] [--hips H1;H2;...] [--json]
For the shipped gait and every held-out gait in results/gaits/*.json (built by
``python benchmarks/build_gaits.py``; missing ones are reported), for the ideal and hardware
profiles, with each ``--hips`` selection (default ``off;on``: without and with the hip
regulator; ``all`` stands for every hip component at once, the foot placement and the posture
trim included): the same walk with ``WalkSettings(compiled=True)``
and ``compiled=False`` (equal iff the torque and qpos logs are bit-equal), and the reference
walk's readings replayed through both controllers (max |Δτ| [N·m]). Also a patient-sized plant
(50 kg / 1.60 m) walking the shipped gait. A configuration both controllers refuse (e.g. a gait
whose nominal COP leaves no COP-filter window) is a row saying so. Prints a table and, with
--json, one JSON object as the last line.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from exostab.control.compiled import CompiledController
from exostab.control.controller import AnkleCompensationController, ControllerConfig
from exostab.control.hip_regulator import every_walking_component
from exostab.errors import ExostabError
from exostab.gait.check import nominal_cop_envelope
from exostab.gait.gait_file import load_gait
from exostab.gait.library import default_gait_path
from exostab.model.description import load_description
from exostab.model.patient import Patient, patient_description
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import WalkSettings, logged_readings, simulate_walk

GAITS_DIR = Path(__file__).resolve().parent.parent / "results" / "gaits"
HELD_OUT = ("two_domain", "frost_like", "fast", "long_step", "slow", "narrow", "short_step")


# Every --hips component but the standing calibration's two, which need a still stand first.
ALL_HIPS = every_walking_component()


def compare(description, gait, config, profile: str, seed: int, steps: int, plant=None) -> dict:
    walks = [
        simulate_walk(
            description,
            gait,
            config,
            sample_gap(load_reality_gap(profile), seed),
            WalkSettings(steps=steps, log=True, compiled=compiled),
            plant=plant,
        )
        for compiled in (True, False)
    ]
    same = all(np.array_equal(walks[0].log[key], walks[1].log[key]) for key in ("torques", "qpos"))
    cop = nominal_cop_envelope(gait, description) if config.cop_filter else None
    reference = AnkleCompensationController(gait, description, config, cop)
    compiled = CompiledController(gait, description, config, cop)
    worst = 0.0
    for reading in logged_readings(walks[1].log, description):
        worst = max(
            worst, float(np.abs(reference.step(reading).torques - compiled.step(reading).torques).max())
        )
    return {"steps": [w.steps_walked for w in walks], "walks_equal": same, "replay_max_diff": worst}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3)
    parser.add_argument("--seed", type=int, default=4)
    parser.add_argument(
        "--hips",
        default="off;on",
        help="';'-separated --hips selections to compare (all: every hip component at once)",
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    description = load_description()
    cases = [("default", default_gait_path(), None)]
    cases += [(name, GAITS_DIR / f"{name}.json", None) for name in HELD_OUT]
    cases.append(
        ("default, patient 50 kg / 1.60 m plant", default_gait_path(), Patient(mass=50.0, height=1.60))
    )
    rows = []
    print(
        f"{'gait':40s} {'profile':9s} {'hips':5s} {'steps c/r':10s} {'walks equal':12s} replay max |Δτ| [N·m]"
    )
    for name, path, patient in cases:
        plant = patient_description(patient) if patient is not None else None
        for profile in ("ideal", "hardware"):
            for hips in args.hips.split(";"):
                row = {"gait": name, "profile": profile, "hips": hips}
                try:
                    gait = load_gait(path, description.joint_names)
                    row |= compare(
                        description,
                        gait,
                        ControllerConfig.from_components("on", ALL_HIPS if hips == "all" else hips),
                        profile,
                        args.seed,
                        args.steps,
                        plant,
                    )
                    steps = f"{row['steps'][0]}/{row['steps'][1]}"
                    text = f"{steps:10s} {row['walks_equal']!s:12s} {row['replay_max_diff']:.3g}"
                except (ExostabError, OSError) as error:
                    row["not_run"] = str(error).splitlines()[0]
                    text = f"not run: {row['not_run'][:70]}"
                rows.append(row)
                print(f"{name:40s} {profile:9s} {hips:5s} {text}")
    if args.json:
        print(json.dumps({"seed": args.seed, "steps": args.steps, "rows": rows}))


if __name__ == "__main__":
    main()
