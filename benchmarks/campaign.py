"""Campaign throughput: rollouts per second vs local workers, and the scaling efficiency.

Run: python benchmarks/campaign.py [--seeds N] [--horizon STEPS] [--workers 1 2]
                                   [--backends local threads] [--json]
The campaign is the shipped default (configs/campaigns/default.toml: hardware profile, off vs
on, every parameter sampled) cut down to ``--seeds`` seeds and ``--horizon`` steps, run from
scratch into a temporary directory for each worker count (workers = 1 runs in-process: the
serial baseline), on each backend (``local``: processes, ``threads``: threads in this process).
Efficiency = rate(N) / (N × rate(1)). Prints a table and, with --json, one JSON object as the
last line.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import tomllib
from pathlib import Path

from exostab.campaign.runner import run_campaign
from exostab.campaign.spec import parse_campaign_spec

DEFAULT_SPEC = Path(__file__).resolve().parent.parent / "configs" / "campaigns" / "default.toml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8, help="seeds per variant (rollouts = 2 × seeds)")
    parser.add_argument("--horizon", type=int, default=4, help="steps per rollout")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--backends", nargs="+", default=["local", "threads"], choices=["local", "threads"])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    data = tomllib.loads(DEFAULT_SPEC.read_text())
    data.update(seeds=args.seeds, horizon_steps=args.horizon, name="benchmark")
    spec = parse_campaign_spec(data, base_dir=DEFAULT_SPEC.parent)

    results = []
    for backend in args.backends:
        for workers in args.workers:
            if workers == 1 and backend != args.backends[0]:
                continue  # one serial baseline: workers = 1 runs in this process on any backend
            with tempfile.TemporaryDirectory() as folder:
                summary = run_campaign(spec, Path(folder) / "run", workers=workers, backend=backend)
            results.append(
                {
                    "backend": backend if workers > 1 else "serial",
                    "workers": workers,
                    "rollouts": summary.ran,
                    "wall_time": summary.wall_time,
                }
            )
    base_rate = results[0]["rollouts"] / results[0]["wall_time"] / results[0]["workers"]
    print(
        f"campaign benchmark: {spec.rollouts} rollouts (hardware, off vs on, {args.horizon} steps), "
        f"{os.cpu_count()} CPUs"
    )
    header = (
        ("backend", 9),
        ("workers", 8),
        ("rollouts", 10),
        ("wall [s]", 10),
        ("rollouts/s", 12),
        ("speed-up", 10),
    )
    print("".join(f"{name:>{width}}" for name, width in header) + f"{'efficiency':>12}")
    for row in results:
        rate = row["rollouts"] / row["wall_time"]
        row["rate"] = rate
        row["speedup"] = rate / (base_rate * results[0]["workers"])
        row["efficiency"] = rate / (base_rate * row["workers"])
        print(
            f"{row['backend']:>9}{row['workers']:>8}{row['rollouts']:>10}{row['wall_time']:>10.1f}{rate:>12.2f}"
            f"{row['speedup']:>10.2f}{row['efficiency']:>12.0%}"
        )
    if args.json:
        print(json.dumps({"rollouts": spec.rollouts, "horizon": args.horizon, "results": results}))


if __name__ == "__main__":
    main()
