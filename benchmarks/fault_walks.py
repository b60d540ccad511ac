"""Walks with one corrupted reading, for every fault kind (issue 13): does any fall where the
clean walk does not?

Run: python benchmarks/fault_walks.py [--steps N] [--seeds N] [--profiles P,Q] [--json]
For each profile and seed, the clean walk of the shipped gait with the ankle controller, then
for each fault kind (:data:`exostab.control.fault_injection.FAULT_KINDS`) the same walk with one
reading corrupted at a tick drawn uniformly over the clean walk's duration (seeded by the
walk's seed and the kind). Counts, per kind, the walks that fell although the clean one did not
and those that walked fewer steps. Prints a table and, with --json, one JSON object as the last
line.
"""

from __future__ import annotations

import argparse
import json
import zlib

import numpy as np

from exostab.control.controller import ControllerConfig
from exostab.control.fault_injection import FAULT_KINDS
from exostab.gait.gait_file import load_gait
from exostab.gait.library import default_gait_path
from exostab.model.description import load_description
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import WalkSettings, simulate_walk


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=6)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--profiles", default="ideal,hardware")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    description = load_description()
    gait = load_gait(default_gait_path(), description.joint_names)
    settings = WalkSettings(steps=args.steps)
    rows = []
    for profile in args.profiles.split(","):
        for seed in range(args.seeds):
            realisation = sample_gap(load_reality_gap(profile), seed)
            clean = simulate_walk(description, gait, ControllerConfig(), realisation, settings)
            ticks = int(clean.time / 0.001)
            for kind in FAULT_KINDS:
                rng = np.random.default_rng([seed, zlib.crc32(kind.name.encode())])
                at = int(rng.integers(1, max(2, ticks - 1)))
                previous = {}

                def inject(tick, reading, kind=kind, at=at, rng=rng, previous=previous):
                    if tick == at:
                        kind.corrupt(reading, previous["reading"], rng)
                    previous["reading"] = reading.copy()

                walk = simulate_walk(
                    description, gait, ControllerConfig(), realisation, settings, inject=inject
                )
                rows.append(
                    {
                        "profile": profile,
                        "seed": seed,
                        "kind": kind.name,
                        "tick": at,
                        "clean_steps": clean.steps_walked,
                        "clean_fell": clean.fell,
                        "steps": walk.steps_walked,
                        "fell": walk.fell,
                        "faults": walk.faults,
                    }
                )
            print(f"{profile} seed {seed}: clean {clean.steps_walked} steps{' (fell)' if clean.fell else ''}")
    print(f"\n{'kind':18s} {'walks':>5s} {'flagged':>7s} {'new falls':>9s} {'fewer steps':>11s}")
    summary = {}
    for kind in FAULT_KINDS:
        mine = [row for row in rows if row["kind"] == kind.name]
        new_falls = sum(row["fell"] and not row["clean_fell"] for row in mine)
        fewer = sum(row["steps"] < row["clean_steps"] for row in mine)
        flagged = sum(row["faults"] > 0 for row in mine)
        summary[kind.name] = {
            "walks": len(mine),
            "flagged": flagged,
            "new_falls": new_falls,
            "fewer_steps": fewer,
        }
        print(f"{kind.name:18s} {len(mine):5d} {flagged:7d} {new_falls:9d} {fewer:11d}")
    if args.json:
        print(json.dumps({"steps": args.steps, "seeds": args.seeds, "summary": summary, "rows": rows}))


if __name__ == "__main__":
    main()
