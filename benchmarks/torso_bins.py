"""Which torso draws fall: the 100-step rate of each variant of a ``hip_stabilization.py --json``
run, split by the seed's drawn torso mass factor (issue 11).

Run: python benchmarks/torso_bins.py RUN.log [RUN.log ...] [--bins 0.8,0.9,1.0,1.1,1.2]
     [--plot FIG.png] [--json]

Each file is the output of ``hip_stabilization.py --json`` (its last line is the JSON object);
rows of the same gait and variant in several files are pooled. A seed's torso factor is
``sample_gap(load_reality_gap(profile), seed).torso_mass_scale``, so runs with ``--torso`` (a set
torso) are refused. Prints, per gait, variant and bin, the seeds and the share that walked every
step, with its 95 % Wilson interval; ``--plot`` draws the same as bars.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from exostab.campaign.report import wilson_interval
from exostab.sim.reality_gap import load_reality_gap, sample_gap


def load_run(path: Path) -> dict:
    """The JSON object on the last line of a ``hip_stabilization.py --json`` output."""
    lines = [line for line in path.read_text().splitlines() if line.startswith("{")]
    if not lines:
        raise SystemExit(f"{path}: expected the output of hip_stabilization.py --json (no JSON line)")
    run = json.loads(lines[-1])
    if run.get("torso"):
        raise SystemExit(f"{path}: a run with --torso {run['torso']} has no sampled torso to split by")
    return run


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--bins", default="0.8,0.9,1.0,1.1,1.2", help="bin edges of the torso mass factor")
    parser.add_argument("--plot", type=Path, help="write a bar chart (PNG)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    edges = [float(edge) for edge in args.bins.split(",")]
    finished: dict[tuple[str, str], dict[int, bool]] = {}
    scale: dict[tuple[str, int], float] = {}
    for path in args.runs:
        run = load_run(path)
        profile = load_reality_gap(run["profile"])
        for row in run["rows"]:
            target = finished.setdefault((row["gait"], row["variant"]), {})
            for seed, steps in row["steps"].items():
                key = (run["profile"], int(seed))
                if key not in scale:
                    scale[key] = sample_gap(profile, int(seed)).torso_mass_scale
                target[key] = steps >= run["steps"]
    table = []
    for (gait, variant), walks in finished.items():
        for low, high in zip(edges[:-1], edges[1:], strict=True):
            inside = [
                ok
                for key, ok in walks.items()
                if low <= scale[key] < high or (high == edges[-1] and scale[key] == high)
            ]
            share = float(np.mean(inside)) if inside else float("nan")
            interval = wilson_interval(int(sum(inside)), len(inside)) if inside else (float("nan"),) * 2
            table.append(
                {
                    "gait": gait,
                    "variant": variant,
                    "bin": [low, high],
                    "seeds": len(inside),
                    "share": share,
                    "interval_95": list(interval),
                }
            )
    print(f"{'gait':<14} {'variant':<22} {'torso mass x':>13} {'seeds':>6} {'all steps':>10} {'95 % CI':>13}")
    for row in table:
        low, high = row["bin"]
        print(
            f"{row['gait']:<14} {row['variant']:<22} {f'{low:g}-{high:g}':>13} {row['seeds']:>6} "
            f"{row['share']:>10.0%} {row['interval_95'][0]:>6.0%}-{row['interval_95'][1]:.0%}"
        )
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from exostab.atomic_io import save_figure_atomic

        groups = list(finished)
        figure, axis = plt.subplots(figsize=(7, 3.5))
        width = 0.8 / len(groups)
        centres = np.arange(len(edges) - 1)
        for i, (gait, variant) in enumerate(groups):
            rows = [row for row in table if (row["gait"], row["variant"]) == (gait, variant)]
            shares = [row["share"] for row in rows]
            errors = np.array(
                [[row["share"] - row["interval_95"][0], row["interval_95"][1] - row["share"]] for row in rows]
            ).T
            axis.bar(
                centres + (i - (len(groups) - 1) / 2) * width,
                shares,
                width,
                yerr=errors,
                capsize=3,
                label=f"{gait}: {variant}",
            )
        axis.set_xticks(
            centres, [f"{low:g}–{high:g}" for low, high in zip(edges[:-1], edges[1:], strict=True)]
        )
        axis.set_xlabel("drawn torso mass factor")
        axis.set_ylabel("walks of every step")
        axis.set_ylim(0, 1.05)
        axis.legend(fontsize=8, loc="lower left")
        figure.tight_layout()
        save_figure_atomic(figure, args.plot)
        print(f"wrote {args.plot}")
    if args.json:
        print(json.dumps({"runs": [str(path) for path in args.runs], "bins": table}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
