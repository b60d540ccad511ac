"""Pushes while walking for any controller variants, with gain overrides (issue 11): the
half-fall impulse per direction and variant.

    python benchmarks/push_variants.py [--pushes 8] [--push-seed 1] [--max-peak 300]
        [--directions left,right,forward,backward] [--profile ideal] [--steps 10]
        [--variant NAME=ANKLE/HIPS[/key=value,...]]... [--json]

The pushes are those of ``exostab experiment lateral-push``
(:func:`exostab.experiments.lateral_push.plan_pushes`: 0.2 s half-sines, peak uniform in
[0, ``--max-peak``] N, start uniform in [2, 6] s), the same for every variant; a walk survives when it walks
``--steps`` steps. Variants are written as in ``benchmarks/hip_stabilization.py``; the default
compares the ankle controller, the hip regulator, and every hip component. Prints each
direction's outcomes per variant (impulse in N·s, ``+`` walked on, ``x`` fell) and the half-fall
impulse; the last line is one JSON object (``--json``).

The half-fall impulse cannot exceed the largest impulse tried (a 0.2 s half-sine of peak F
carries 0.4·F/π N·s: 38 N·s at the default 300 N), so a ratio against the ankle controller's
≈ 23 N·s is bounded by ≈ 1.6 unless ``--max-peak`` is raised.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import math
import os
import sys

from hip_stabilization import DEFAULT_VARIANTS, parse_variant

from exostab.experiments.lateral_push import DIRECTIONS, PushTrial, half_fall_impulse, plan_pushes, push_trial


def _walk(arguments: tuple) -> PushTrial:
    from exostab.control.controller import ControllerConfig

    direction, push, variant, profile, steps = arguments
    name, ankle, hips, overrides = parse_variant(variant)
    config = ControllerConfig.from_components(ankle, hips, **overrides)
    return push_trial(direction, name, config, push, profile, 0, steps)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pushes", type=int, default=8, help="pushes per direction")
    parser.add_argument("--push-seed", type=int, default=1)
    parser.add_argument("--max-peak", type=float, default=300.0, help="largest peak force [N]")
    parser.add_argument("--directions", default=",".join(DIRECTIONS))
    parser.add_argument("--profile", default="ideal")
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--variant", action="append", help="NAME=ANKLE/HIPS[/key=value,...] (repeatable)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if not args.max_peak > 0:
        parser.error(f"--max-peak: expected a positive force [N], got {args.max_peak}")
    if args.pushes < 1:
        parser.error(f"--pushes: expected at least 1, got {args.pushes}")
    variants = args.variant or list(DEFAULT_VARIANTS)
    directions = args.directions.split(",")
    jobs = [
        (direction, push, variant, args.profile, args.steps)
        for direction in directions
        for push in plan_pushes(direction, args.pushes, args.max_peak, args.push_seed)
        for variant in variants
    ]
    with concurrent.futures.ProcessPoolExecutor(max_workers=args.workers) as pool:
        trials = []
        for trial in pool.map(_walk, jobs):
            trials.append(trial)
            print(f"\r{len(trials)}/{len(jobs)} walks", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    rows = []
    print(
        f"profile {args.profile}, {args.pushes} pushes per direction (push seed {args.push_seed}, "
        f"peak up to {args.max_peak:.0f} N), {args.steps} steps"
    )
    for direction in directions:
        for variant in variants:
            name = parse_variant(variant)[0]
            group = sorted(
                (t for t in trials if t.direction == direction and t.variant == name), key=lambda t: t.impulse
            )
            half = half_fall_impulse(group)
            outcomes = " ".join(f"{t.impulse:.0f}{'x' if t.fell else '+'}" for t in group)
            print(f"{direction:<9} {name:<24} half-fall {half:>6.1f} N·s   {outcomes}")
            rows.append(
                {
                    "direction": direction,
                    "variant": name,
                    "half_fall_impulse": half if math.isfinite(half) else None,
                    "trials": [{"impulse": t.impulse, "start": t.start, "fell": t.fell} for t in group],
                }
            )
    if args.json:
        print(
            json.dumps(
                {
                    "profile": args.profile,
                    "pushes": args.pushes,
                    "push_seed": args.push_seed,
                    "max_peak": args.max_peak,
                    "rows": rows,
                }
            )
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
