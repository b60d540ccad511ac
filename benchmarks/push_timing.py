"""When in the step a push comes, and what that does to the half-fall impulse (issue 11).

    python benchmarks/push_timing.py [--pushes 48] [--push-seed 7] [--max-peak 400]
        [--directions left,right] [--profile ideal] [--steps 10]
        [--variant NAME=ANKLE/HIPS[/key=value,...]]... [--from-json RUN]... [--json]

Why: a step can only catch a push once it lands. For a linear inverted pendulum (λ = √(g/z0))
whose ankle holds the capture point within a COP margin m, a velocity step Δv is survived
without a step when Δv ≤ λ m; a landing that can move by up to c, t_r after the push, adds
c·e^(−λ t_r): Δv ≤ λ (m + c e^(−λ t_r)). With the gait's 1 s steps the push comes 0.5 s before
the landing on average, where e^(−λ t_r) ≈ 0.18: a placement's gain should sit in the pushes
that come late in the step, and fall off as e^(−λ t_r) for earlier ones. This measures it.

How: the pushes of ``benchmarks/push_variants.py`` (the same plan and walks; or its saved
``--json`` run with ``--from-json``, the variants named as in that run). Each variant walks once
unpushed on the profile to give its nominal impact times and stances; every push is then placed
by its midpoint: t_r [s] to the next nominal impact, and whether it pushes towards the swing
foot's side (the side the next landing is on) or the stance foot's side (lateral directions
only: left and right are pooled, a sagittal direction is given alone). Per group, the logistic
50 % point of the falls on the impulse
(:func:`exostab.experiments.lateral_push.half_fall_logistic`) and its ratio to the first
variant's; beside it the pendulum's ratio 1 + (c/m) e^(−λ t_r) at the group's median t_r, with m
from the first variant's overall 50 % point (m = Δv / λ, Δv = impulse / the model's mass) and c
the variant's across (lateral) or along clip. The last line is one JSON object (``--json``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np
from hip_stabilization import check_variant, parse_variant
from push_variants import (
    _walk,
    add_push_plan_arguments,
    check_push_plan,
    load_runs,
    map_with_progress,
    push_jobs,
)

from exostab.experiments.lateral_push import PushTrial, half_fall_logistic

TIME_BINS = ((0.0, 1.0 / 3.0), (1.0 / 3.0, 2.0 / 3.0), (2.0 / 3.0, 10.0))
"""t_r bins [s] (the last one open: a push that ends after a late landing waits a whole step)."""


def nominal_schedule(arguments: tuple) -> dict:
    """One unpushed walk of a variant → its impact times [s] and the stance after each."""
    from push_trace import walk_pushed

    from exostab.control.controller import ControllerConfig

    variant, profile, gap_seed, steps, gait_name = arguments
    name, ankle, hips, overrides = parse_variant(variant)
    config = ControllerConfig.from_components(ankle, hips, **overrides)
    result = walk_pushed(variant, (), profile, gap_seed, steps, log=True, gait_name=gait_name)
    log = result.log
    impacts = np.flatnonzero(log["impact"])
    return {
        "variant": name,
        "impact_times": log["time"][impacts].tolist(),
        "stance": [("right", "left")[int(s)] for s in log["stance"]],
        "time": log["time"].tolist(),
        "clip": list(config.placement_max_offset) if config.foot_placement else [0.0, 0.0],
        "steps_walked": result.steps_walked,
    }


def pendulum_constants(gait_name: str) -> tuple[float, float]:
    """(λ [1/s] of the gait, as its foot placement computes it; the model's mass [kg])."""
    from exostab.control.foot_placement import HlipPlacement
    from exostab.control.trajectory import GaitTrajectory
    from exostab.gait.gait_file import load_gait
    from exostab.gait.library import gait_path
    from exostab.model.description import load_description

    description = load_description("atalante_loaded")
    gait = load_gait(gait_path(gait_name), description.joint_names)
    return HlipPlacement(GaitTrajectory(gait, description), description).gains.lam, description.total_mass


def place(trial: PushTrial, schedule: dict, duration: float) -> tuple[float, str]:
    """(t_r [s] from the push's midpoint to the next nominal impact, 'swing' / 'stance' / '':
    the side the push goes towards, lateral pushes only)."""
    middle = trial.start + 0.5 * duration
    later = [t for t in schedule["impact_times"] if t > middle]
    t_r = later[0] - middle if later else math.nan
    side = ""
    if trial.direction in ("left", "right"):
        index = min(int(np.searchsorted(schedule["time"], middle)), len(schedule["stance"]) - 1)
        side = "stance" if schedule["stance"][index] == trial.direction else "swing"
    return t_r, side


def _logistic(trials: list[PushTrial]) -> float:
    """The group's logistic 50 % point [N·s]; NaN for fewer than 4 pushes or when every walk fell,
    +inf when none did (the point lies beyond the largest push: see :func:`_cell`)."""
    if len(trials) < 4 or all(t.fell for t in trials):
        return math.nan
    if not any(t.fell for t in trials):
        return math.inf
    return half_fall_logistic(sorted(trials, key=lambda t: t.impulse))


def _cell(half: float, reference: float, pendulum: float, trials: list[PushTrial]) -> str:
    """A table cell: the 50 % point (×ratio, ×pendulum's ratio); a group in which no walk fell
    reads "> the largest impulse" and its ratio "> that over the reference"."""
    if math.isinf(half):
        largest = max(t.impulse for t in trials)
        return f"> {largest:.1f} (× > {largest / reference:.2f}, ×{pendulum:.2f})"
    return f"{half:.1f} (×{half / reference:.2f}, ×{pendulum:.2f})"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_push_plan_arguments(parser, pushes=48, push_seed=7, max_peak=400.0, directions="left,right")
    parser.add_argument(
        "--from-json", action="append", help="the JSON line of a push_variants.py --json run (repeatable)"
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if not args.variant:
        parser.error("--variant: expected at least one NAME=ANKLE/HIPS[/key=value,...]")
    directions = check_push_plan(parser, args)
    names = [check_variant(variant) for variant in args.variant]
    from exostab.experiments.lateral_push import PUSH_DURATION

    def check_directions(directions: list[str]) -> None:
        # Left and right pool (the groups say towards which foot); a sagittal one stands alone.
        if not set(directions) <= {"left", "right"} and len(directions) > 1:
            parser.error(f"--directions: expected left and/or right, or one sagittal one, got {directions}")

    check_directions(directions)

    schedules = dict(
        zip(
            names,
            map_with_progress(
                nominal_schedule,
                [(v, args.profile, args.gap_seed, args.steps, args.gait) for v in args.variant],
                args.workers,
            ),
            strict=True,
        )
    )
    if args.from_json:
        header, directions, run_names, trials = load_runs(args.from_json, parser)
        if (header["profile"], header["gap_seed"], header["steps"], header["gait"]) != (
            args.profile,
            args.gap_seed,
            args.steps,
            args.gait,
        ):
            parser.error(
                f"--profile/--gap-seed/--steps/--gait: the run walked {header['profile']} (gap seed "
                f"{header['gap_seed']}) for {header['steps']} steps of gait {header['gait']}; give "
                "the same, so that the unpushed schedules match"
            )
        check_directions(directions)
        missing = [name for name in run_names if name not in names]
        if missing:
            parser.error(f"--variant: the run's variants {missing} need their definitions")
        names = [name for name in names if name in run_names]
    else:
        trials = map_with_progress(_walk, push_jobs(args, directions, args.variant), args.workers)
    for name, schedule in schedules.items():
        if schedule["steps_walked"] < args.steps:
            raise SystemExit(f"--variant {name}: its unpushed walk fell at step {schedule['steps_walked']}")

    base = names[0]
    lam, mass = pendulum_constants(args.gait)
    lateral = all(direction in ("left", "right") for direction in directions)
    overall = _logistic([t for t in trials if t.variant == base])
    margin = overall / mass / lam  # [m] the first variant's margin, as a pendulum's
    placed = {
        name: [(t, *place(t, schedules[name], PUSH_DURATION)) for t in trials if t.variant == name]
        for name in names
    }
    groups = [("all", lambda t_r, side: True)]
    groups += [
        (f"t_r {lo:.2f}–{min(hi, 1.0):.2f} s", lambda t_r, side, lo=lo, hi=hi: lo <= t_r < hi)
        for lo, hi in TIME_BINS
    ]
    if lateral:
        groups += [(f"towards the {s} foot", lambda t_r, side, s=s: side == s) for s in ("swing", "stance")]
        groups += [
            (
                f"towards the swing foot, t_r {lo:.2f}–{min(hi, 1.0):.2f} s",
                lambda t_r, side, lo=lo, hi=hi: side == "swing" and lo <= t_r < hi,
            )
            for lo, hi in TIME_BINS
        ]
    print(
        f"profile {args.profile}, gait {args.gait}, directions {','.join(directions)}, "
        f"{len(trials) // len(names)} pushes per variant; "
        f"pendulum: λ = {lam:.3f} /s, mass {mass:.1f} kg, {base}'s margin m = {margin * 1000:.0f} mm"
    )
    print("| group | pushes | " + " | ".join(f"{name} 50 % [N·s] (×, pendulum ×)" for name in names) + " |")
    print("|---|---|" + "---|" * len(names))
    rows = []
    for label, keep in groups:
        cells, row = [], {"group": label}
        chosen = {name: [t for t, t_r, side in placed[name] if keep(t_r, side)] for name in names}
        median_t_r = float(
            np.nanmedian([t_r for t, t_r, side in placed[base] if keep(t_r, side)] or [math.nan])
        )
        reference = _logistic(chosen[base])
        for name in names:
            half = _logistic(chosen[name])
            clip = schedules[name]["clip"][1 if lateral else 0]
            pendulum = 1.0 + clip / margin * math.exp(-lam * median_t_r)
            cells.append(_cell(half, reference, pendulum, chosen[name]))
            row[name] = {
                "half_fall": _finite(half),
                "ratio": _finite(half / reference),
                "pendulum_ratio": _finite(pendulum),
            }
        row |= {"pushes": len(chosen[base]), "median_t_r": _finite(median_t_r)}
        rows.append(row)
        print(f"| {label} | {len(chosen[base])} | " + " | ".join(cells) + " |")
    if args.json:
        out = [
            {
                "direction": t.direction,
                "variant": t.variant,
                "impulse": t.impulse,
                "start": t.start,
                "fell": t.fell,
                "t_r": _finite(t_r),
                "towards": side,
            }
            for name in names
            for t, t_r, side in placed[name]
        ]
        print(
            json.dumps(
                {
                    "profile": args.profile,
                    "gap_seed": args.gap_seed,
                    "gait": args.gait,
                    "directions": directions,
                    "margin": margin,
                    "lambda": lam,
                    "rows": rows,
                    "trials": out,
                }
            )
        )
    return 0


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


if __name__ == "__main__":
    sys.exit(main())
