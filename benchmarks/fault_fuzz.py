"""The controller's fault model under a long seeded fuzz (issue 13): ≥ 10⁶ ticks.

Run: python benchmarks/fault_fuzz.py [--ticks N] [--seeds N] [--reference] [--json]
Records 4-step walks of the shipped gait (ideal and hardware profiles, seed 0), then replays
them through the compiled controller (``--reference``: the readable one, ~30× slower) with a
fault of a random kind (:data:`exostab.control.fault_injection.FAULT_KINDS`, random garbage
included) injected on 30 % of the ticks and bursts of one kind that reach the safe state
(:func:`~exostab.control.fault_injection.fuzz`), for each fuzz seed 0..N-1. Asserts nothing; reports
exceptions, ticks with a non-finite command before the final clip, torques out of limits,
injected faults not flagged on their tick, and the ticks per fault mode. Prints a table and,
with --json, one JSON object as the last line.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from exostab.control.compiled import CompiledController
from exostab.control.controller import AnkleCompensationController, ControllerConfig
from exostab.control.fault_injection import fuzz
from exostab.gait.gait_file import load_gait
from exostab.gait.library import default_gait_path
from exostab.model.description import load_description
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import WalkSettings, logged_readings, simulate_walk


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=250_000, help="ticks per fuzz seed")
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--reference", action="store_true", help="fuzz the reference controller")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    description = load_description()
    gait = load_gait(default_gait_path(), description.joint_names)
    sequences = []
    for profile in ("ideal", "hardware"):
        walk = simulate_walk(
            description,
            gait,
            ControllerConfig(),
            sample_gap(load_reality_gap(profile), 0),
            WalkSettings(steps=4, log=True),
        )
        sequences.append(logged_readings(walk.log, description))
    limits = np.array([j.torque_limit for j in description.joints])
    kind = AnkleCompensationController if args.reference else CompiledController
    rows = []
    print(
        f"{'seed':>4s} {'ticks':>9s} {'injected':>9s} {'missed':>7s} {'exceptions':>10s} "
        f"{'non-finite':>10s} {'out of limits':>13s} {'safe ticks':>10s} {'wall [s]':>9s}"
    )
    for seed in range(args.seeds):
        controller = kind(gait, description, ControllerConfig())
        start = time.perf_counter()
        report = fuzz(controller, limits, sequences, ticks=args.ticks, seed=seed)
        wall = time.perf_counter() - start
        row = {"seed": seed, "wall_time": wall, **report.__dict__}
        rows.append(row)
        print(
            f"{seed:4d} {report.ticks:9d} {report.injected:9d} {report.missed:7d} {report.exceptions:10d} "
            f"{report.non_finite_requested:10d} {report.out_of_limits:13d} {report.modes.get('safe', 0):10d} "
            f"{report.modes.get('resuming', 0):9d} {wall:9.1f}"
        )
        for example in report.missed_examples[:3] + report.exception_examples[:3]:
            print(f"     {example}")
    total = {key: sum(row[key] for row in rows) for key in ("ticks", "injected", "missed", "exceptions")}
    total |= {key: sum(row[key] for row in rows) for key in ("non_finite_requested", "out_of_limits")}
    print(
        f"total: {total['ticks']} ticks, {total['injected']} faults injected, {total['missed']} missed, "
        f"{total['exceptions']} exceptions, {total['non_finite_requested']} non-finite commands, "
        f"{total['out_of_limits']} out of limits"
    )
    if args.json:
        print(json.dumps({"controller": kind.__name__, "total": total, "rows": rows}))


if __name__ == "__main__":
    main()
