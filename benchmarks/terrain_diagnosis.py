"""What the tiled floor does to a walk (issue 11): drift, late steps before falls, and the
stance COP against the stance tile's roll; with an optional heading loop probed from outside
the controller.

    python benchmarks/terrain_diagnosis.py [--profile hardware] [--seeds 400:450] [--steps 30]
        [--gait paper] [--hips standing_calibration,calibration_shift,swing_reach,phase_lock]
        [--heading-gain 0] [--workers 2] [--json]

Per heading gain (a comma list; 0 is the controller as shipped), over the seeds:

- the share of seeds walking every step, with its 95 % Wilson interval, and the median steps;
- drift, over the walks that finished: the pelvis's lateral position |y| [m] at the last impact
  (the tiled strip is 1.2 m wide, the soles sit ≈ 0.15 m either side of the pelvis) and the
  heading change [deg] from the first to the last stride (the yaw at two consecutive impacts
  averaged, which removes the gait's own step-to-step yaw swing);
- falls whose last completed step lasted more than 1.25 nominal step durations;
- where each walk ended relative to the tiles: it fell on them, it left them sideways (a landing
  sole's centre beyond the strip's width) or past their far end before it fell or finished
  (the rest of that walk is on flat floor), or it walked every step on them;
- every single-support phase (τ in 0.2–0.8) binned by the stance sole's true roll, signed so that
  negative is "outer edge down": the share of ticks at which the COP filter saturated and the
  measured COP's outward offset [mm] (load cells, sole frame).

The heading loop (``--heading-gain K``): the controller's own ``heading`` component
(:mod:`exostab.control.heading`) added to ``--hips`` with ``heading_gain = K``.
The last line is one JSON object with every walk (``--json``).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import math
import sys
import time

import numpy as np

from exostab.campaign.report import wilson_interval
from exostab.control.controller import ControllerConfig
from exostab.gait.gait_file import load_gait
from exostab.gait.library import gait_path
from exostab.model.description import load_description
from exostab.model.rotations import rpy_from_rotation
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import WalkSettings, first_landing_off_terrain, simulate_walk

ROLL_BINS = (
    (-90.0, -1.0, "outer edge down ≥ 1°"),
    (-1.0, 1.0, "within ±1°"),
    (1.0, 90.0, "outer edge up ≥ 1°"),
)


def walk_job(arguments: tuple) -> dict:
    """One walk → its drift, last steps and per-stance rows."""
    profile, seed, steps, gait_name, hips, gain = arguments
    description = load_description("atalante_loaded")
    gait = load_gait(gait_path(gait_name), description.joint_names)
    overrides = {}
    if gain:
        hips, overrides = ("heading" if hips == "off" else f"{hips},heading"), {"heading_gain": gain}
    config = ControllerConfig.from_components("on", hips, **overrides)
    realisation = sample_gap(load_reality_gap(profile), seed)
    cells = np.array([cell.pos for cell in description.foot("left").load_cells])
    sole_rpy: list[np.ndarray] = []

    def record(model, data) -> None:
        sole_rpy.append(
            np.array(
                [
                    rpy_from_rotation(data.site(f"{side}_sole").xmat.reshape(3, 3))
                    for side in ("right", "left")
                ]
            )
        )

    result = simulate_walk(
        description,
        gait,
        config,
        realisation,
        WalkSettings(steps=steps, log=True),
        frame_callback=record,
    )
    log = result.log
    qpos, stance, phase, saturated = log["qpos"], log["stance"], log["phase"], log["cop_saturated"]
    impacts = np.flatnonzero(log["impact"])
    rpys = np.array(sole_rpy)
    left_at, left_how = first_landing_off_terrain(realisation.terrain, result.steps)
    yaw = np.degrees(2.0 * np.arctan2(qpos[impacts, 6], qpos[impacts, 3]))
    nominal = float(np.mean(list(gait_step_durations(gait))))
    stances = []
    bounds = [0, *impacts.tolist(), len(stance)]
    for first, last in zip(bounds[:-1], bounds[1:], strict=True):
        if last - first < 100:
            continue
        side_index = int(stance[first + 10])  # 0 right, 1 left
        side = ("right", "left")[side_index]
        fz = log[f"load_cells_{side}"][first:last, :, 2]
        total = fz.sum(axis=1)
        mid = (phase[first:last] > 0.2) & (phase[first:last] < 0.8) & (total > 100.0)
        if not mid.any():
            continue
        outward = 1.0 if side == "left" else -1.0
        cop_y = (fz @ cells[:, 1]) / np.where(total > 0, total, 1.0)
        stances.append(
            (
                float(np.degrees(rpys[first:last, side_index, 0][mid].mean()) * outward),
                float(saturated[first:last][mid].mean()),
                float(cop_y[mid].mean() * outward),
            )
        )
    durations = [record.duration for record in result.steps]
    return {
        "seed": seed,
        "gain": gain,
        "steps": result.steps_walked,
        "fall_reason": result.fall_reason,
        "y_last": float(qpos[impacts[-1], 1]) if len(impacts) else 0.0,
        "yaw_drift_deg": float(yaw[-2:].mean() - yaw[:2].mean()) if len(impacts) >= 4 else math.nan,
        "last_step_long": bool(result.fell and durations and durations[-1] > 1.25 * nominal),
        "left_tiles_at_step": left_at,
        "left_tiles": left_how,
        "stances": stances,
        "wall_time": result.wall_time,
    }


def gait_step_durations(gait) -> tuple[float, ...]:
    """The gait's nominal step durations [s] (one per domain)."""
    return tuple(float(domain.step_duration) for domain in gait.domains)


def summarise(rows: list[dict], steps: int) -> dict:
    finished = [row for row in rows if row["steps"] >= steps]
    fell = [row for row in rows if row["steps"] < steps]
    low, high = wilson_interval(len(finished), len(rows))
    stances = np.array([s for row in rows for s in row["stances"]]) if rows else np.zeros((0, 3))
    bins = []
    for lo, hi, label in ROLL_BINS:
        inside = (stances[:, 0] >= lo) & (stances[:, 0] < hi) if len(stances) else np.zeros(0, dtype=bool)
        bins.append(
            {
                "roll": label,
                "stances": int(inside.sum()),
                "saturated": float(stances[inside, 1].mean()) if inside.any() else math.nan,
                "cop_outward_mm": float(stances[inside, 2].mean() * 1000) if inside.any() else math.nan,
            }
        )
    return {
        "walks": len(rows),
        "success": len(finished) / len(rows) if rows else math.nan,
        "success_interval_95": [low, high],
        "median_steps": float(np.median([row["steps"] for row in rows])) if rows else math.nan,
        "finished_median_abs_y": float(np.median([abs(r["y_last"]) for r in finished]))
        if finished
        else math.nan,
        "finished_median_abs_yaw_drift_deg": float(np.median([abs(r["yaw_drift_deg"]) for r in finished]))
        if finished
        else math.nan,
        "falls": len(fell),
        "falls_after_long_step": sum(row["last_step_long"] for row in fell),
        # Where each walk ended relative to the tiles: it fell before leaving them, it left
        # them sideways or past their end (what happened after is on flat floor), or it walked
        # every step on them.
        "fell_on_tiles": sum(row["steps"] < steps and row["left_tiles_at_step"] is None for row in rows),
        "left_tiles_side": sum(row["left_tiles"] == "side" for row in rows),
        "left_tiles_end": sum(row["left_tiles"] == "end" for row in rows),
        "all_steps_on_tiles": sum(
            row["steps"] >= steps and row["left_tiles_at_step"] is None for row in rows
        ),
        "roll_bins": bins,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--profile", default="hardware")
    parser.add_argument("--seeds", default="400:450", help="A:B (half-open)")
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--gait", default="paper")
    parser.add_argument("--hips", default="standing_calibration,calibration_shift,swing_reach,phase_lock")
    parser.add_argument("--heading-gain", default="0", help="comma list of heading-loop gains (0: off)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    try:
        first, last = (int(v) for v in args.seeds.split(":"))
        gains = [float(v) for v in args.heading_gain.split(",")]
    except ValueError:
        parser.error("--seeds: expected A:B; --heading-gain: expected numbers separated by commas")
    if any(g < 0 for g in gains) or args.steps < 4 or first >= last:
        parser.error("--heading-gain: expected gains >= 0; --steps: at least 4; --seeds: A < B")
    jobs = [
        (args.profile, seed, args.steps, args.gait, args.hips, gain)
        for gain in gains
        for seed in range(first, last)
    ]
    start = time.perf_counter()
    rows: list[dict] = []
    with concurrent.futures.ProcessPoolExecutor(args.workers) as pool:
        for done, row in enumerate(pool.map(walk_job, jobs), start=1):
            rows.append(row)
            print(f"\r{done}/{len(jobs)} walks", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    summaries = {gain: summarise([r for r in rows if r["gain"] == gain], args.steps) for gain in gains}
    print(
        f"{args.profile}, gait {args.gait}, seeds {first}-{last - 1} x {args.steps} steps, hips {args.hips}"
    )
    print(
        "heading gain | walk all steps (95 %) | median steps | finished: median |y| [m] "
        "| median |yaw drift| [deg] | falls after a long step"
    )
    for gain, s in summaries.items():
        low, high = s["success_interval_95"]
        print(
            f"{gain:12g} | {100 * s['success']:3.0f} % ({100 * low:.0f}-{100 * high:.0f} %) "
            f"| {s['median_steps']:12g} | "
            f"{s['finished_median_abs_y']:25.2f} | {s['finished_median_abs_yaw_drift_deg']:24.1f} | "
            f"{s['falls_after_long_step']} of {s['falls']}"
        )
    print(
        "heading gain | fell on the tiles | left them sideways | left them past their end | all steps on them"
    )
    for gain, s in summaries.items():
        print(
            f"{gain:12g} | {s['fell_on_tiles']:17d} | {s['left_tiles_side']:18d} | {s['left_tiles_end']:24d} "
            f"| {s['all_steps_on_tiles']:d}"
        )
    print("mid-stance by stance-sole roll | stances | COP filter saturated | COP outward [mm]")
    for gain, s in summaries.items():
        for b in s["roll_bins"]:
            print(
                f"  gain {gain:g}, {b['roll']:22s} | {b['stances']:4d} | {b['saturated']:.3f} "
                f"| {b['cop_outward_mm']:+.1f}"
            )
    print(f"{time.perf_counter() - start:.0f} s")
    if args.json:
        print(json.dumps({"summaries": {str(k): v for k, v in summaries.items()}, "walks": rows}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
