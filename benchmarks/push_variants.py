"""Pushes while walking for any controller variants, with gain overrides (issue 11): the
half-fall impulse per direction and variant.

    python benchmarks/push_variants.py [--pushes 8] [--push-seed 1] [--max-peak 300]
        [--directions left,right,forward,backward] [--profile ideal] [--gait paper] [--steps 10]
        [--variant NAME=ANKLE/HIPS[/key=value,...]]... [--resamples 1000] [--json]
    python benchmarks/push_variants.py --from-json RUN.json [--from-json RUN2.json]... [--resamples 1000]
        [--json]

The pushes are those of ``exostab experiment lateral-push``
(:func:`exostab.experiments.lateral_push.plan_pushes`: 0.2 s half-sines, peak uniform in [0,
``--max-peak``] N, start uniform in [2, 6] s), the same for every variant; a walk survives when it
walks ``--steps`` steps of ``--gait`` (by default the paper gait, on which every push law was
chosen; a held-out gait tells whether a verdict survives another gait). Variants are written as in
``benchmarks/hip_stabilization.py``; the default compares the ankle controller, the hip regulator,
and every hip component. Prints each direction's outcomes per variant (impulse in N·s, ``+`` walked
on, ``x`` fell; then how the walks fell, :func:`exostab.experiments.lateral_push.fall_kind`), the
half-fall impulse (the threshold; then the logistic fit's 50 % point) with its 95 % bootstrap
interval over the pushes, and its ratio to the first variant's with the interval of the paired ratio
(:func:`exostab.experiments.lateral_push.half_fall_intervals`); the last line is one JSON object
(``--json``), which ``--from-json`` summarises again without walking (several runs of the same
pushes by different variants are merged, e.g. with ``step_probes.py``'s).

The half-fall impulse cannot exceed the largest impulse tried (a 0.2 s half-sine of peak F
carries 0.4·F/π N·s: 38 N·s at the default 300 N), so a ratio against the ankle controller's
≈ 23 N·s is bounded by ≈ 1.6 unless ``--max-peak`` is raised.
"""

from __future__ import annotations

import argparse
import collections
import concurrent.futures
import json
import math
import os
import sys
from collections.abc import Callable

from hip_stabilization import DEFAULT_VARIANTS, check_variant, parse_variant

from exostab.experiments.lateral_push import (
    DIRECTIONS,
    PushTrial,
    fall_kind,
    half_fall_impulse,
    half_fall_intervals,
    half_fall_logistic,
    plan_pushes,
    push_trial,
)
from exostab.gait.library import EXPERIMENT_GAIT


def _walk(arguments: tuple) -> PushTrial:
    from exostab.control.controller import ControllerConfig

    direction, push, variant, profile, gap_seed, steps, gait = arguments
    name, ankle, hips, overrides = parse_variant(variant)
    config = ControllerConfig.from_components(ankle, hips, **overrides)
    return push_trial(direction, name, config, push, profile, gap_seed, steps, gait=gait)


def add_push_plan_arguments(
    parser: argparse.ArgumentParser, pushes: int, push_seed: int, max_peak: float, directions: str
) -> None:
    """The push plan's options (and the variants', profile's, steps' and workers'), with these
    defaults; shared by the push benchmarks."""
    parser.add_argument("--pushes", type=int, default=pushes, help="pushes per direction")
    parser.add_argument("--push-seed", type=int, default=push_seed)
    parser.add_argument("--max-peak", type=float, default=max_peak, help="largest peak force [N]")
    parser.add_argument("--directions", default=directions)
    parser.add_argument("--profile", default="ideal")
    parser.add_argument(
        "--gap-seed", type=int, default=0, help="the profile's realisation (its masses, sensors, floor)"
    )
    parser.add_argument(
        "--gait",
        default=EXPERIMENT_GAIT,
        help="the gait walked: a shipped gait's name (paper, default) or a gait file (default: paper)",
    )
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--variant", action="append", help="NAME=ANKLE/HIPS[/key=value,...] (repeatable)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)


def add_summary_arguments(parser: argparse.ArgumentParser) -> None:
    """The table's options: bootstrap ``--resamples`` (checked by :func:`check_summary`) and
    ``--json``."""
    parser.add_argument("--resamples", type=int, default=1000, help="bootstrap resamples of the pushes")
    parser.add_argument("--json", action="store_true")


def check_summary(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """A one-line error for a resample count below 1."""
    if args.resamples < 1:
        parser.error(f"--resamples: expected at least 1, got {args.resamples}")


def check_push_plan(parser: argparse.ArgumentParser, args: argparse.Namespace) -> list[str]:
    """The plan's directions, after a one-line error for a bad force bound, count or direction."""
    if not args.max_peak > 0:
        parser.error(f"--max-peak: expected a positive force [N], got {args.max_peak}")
    if args.pushes < 1:
        parser.error(f"--pushes: expected at least 1, got {args.pushes}")
    directions = args.directions.split(",")
    if any(direction not in DIRECTIONS for direction in directions):
        parser.error(f"--directions: expected names among {', '.join(DIRECTIONS)}, got {args.directions!r}")
    check_gait(parser, args.gait)
    return directions


def check_gait(parser: argparse.ArgumentParser, gait: str) -> None:
    """A one-line error naming ``--gait`` for a gait that is neither shipped nor a readable gait
    file of the model, before any walk."""
    from exostab.errors import ExostabError
    from exostab.gait.gait_file import load_gait
    from exostab.gait.library import gait_path
    from exostab.model.description import load_description

    try:
        load_gait(gait_path(gait), load_description("atalante_loaded").joint_names)
    except (ExostabError, OSError) as error:
        parser.error(
            f"--gait: expected a shipped gait's name (paper, default) or a gait file, got {gait!r} ({error})"
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_push_plan_arguments(parser, pushes=8, push_seed=1, max_peak=300.0, directions=",".join(DIRECTIONS))
    add_summary_arguments(parser)
    parser.add_argument(
        "--from-json",
        action="append",
        help="summarise the JSON line of an earlier run instead of walking (repeatable: runs of the "
        "same pushes by other variants are merged)",
    )
    args = parser.parse_args(argv)
    check_summary(parser, args)
    if args.from_json:
        return summarise(*load_runs(args.from_json, parser), args.resamples, args.json)
    directions = check_push_plan(parser, args)
    variants = args.variant or list(DEFAULT_VARIANTS)
    names = [check_variant(variant) for variant in variants]
    trials = map_with_progress(_walk, push_jobs(args, directions, variants), args.workers)
    header = push_header(args)
    return summarise(header, directions, names, trials, args.resamples, args.json)


PLAN_KEYS = ("profile", "gap_seed", "gait", "pushes", "push_seed", "max_peak", "steps")
"""The push plan a run's JSON line starts with (what ``--from-json`` runs must share)."""
PLAN_DEFAULTS = {"gap_seed": 0, "steps": 10, "gait": EXPERIMENT_GAIT}
"""Plan keys an older run may lack, and what it walked then."""


def push_header(args: argparse.Namespace) -> dict:
    """The push plan (:data:`PLAN_KEYS`) of this run's arguments."""
    return {key: getattr(args, key) for key in PLAN_KEYS}


def push_jobs(args: argparse.Namespace, directions: list[str], variants: list[str], *extra) -> list[tuple]:
    """One job per (direction, push of the plan, variant): (direction, push, variant, profile,
    gap seed, steps, gait, *extra), in the order every push benchmark walks them."""
    return [
        (direction, push, variant, args.profile, args.gap_seed, args.steps, args.gait, *extra)
        for direction in directions
        for push in plan_pushes(direction, args.pushes, args.max_peak, args.push_seed)
        for variant in variants
    ]


def map_with_progress(function: Callable, jobs: list, workers: int) -> list:
    """``function`` over ``jobs`` in ``workers`` processes, in order, with a walk count on stderr."""
    results = []
    with concurrent.futures.ProcessPoolExecutor(max_workers=workers) as pool:
        for result in pool.map(function, jobs):
            results.append(result)
            print(f"\r{len(results)}/{len(jobs)} walks", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    return results


def load_runs(
    paths: list[str], parser: argparse.ArgumentParser
) -> tuple[dict, list[str], list[str], list[PushTrial]]:
    """:func:`load_run` of each path, merged: the runs must share their push plan (profile,
    pushes, push seed, peak, steps, directions), and a variant may come from one run only."""
    header, directions, names, trials = load_run(paths[0], parser)
    for path in paths[1:]:
        other, more_directions, more_names, more_trials = load_run(path, parser)
        if other != header or sorted(more_directions) != sorted(directions):
            parser.error(
                f"--from-json: {path} has another push plan ({other}, {more_directions}) than "
                f"{paths[0]} ({header}, {directions})"
            )
        twice = [name for name in more_names if name in names]
        if twice:
            parser.error(f"--from-json: variants {twice} are in {path} and in an earlier run")
        names += more_names
        trials += more_trials
    return header, directions, names, trials


def load_run(
    path: str, parser: argparse.ArgumentParser
) -> tuple[dict, list[str], list[str], list[PushTrial]]:
    """(header, directions, variant names, trials) of an earlier run's JSON line."""
    try:
        with open(path, encoding="utf-8") as stream:
            lines = [line for line in stream if line.startswith("{")]
        run = json.loads(lines[-1])
        plan = PLAN_DEFAULTS | run  # a key the run lacks and has no default: KeyError below
        header = {key: plan[key] for key in PLAN_KEYS}
        directions, names, trials = [], [], []
        for row in run["rows"]:
            direction, name = str(row["direction"]), str(row["variant"])
            directions += [direction] if direction not in directions else []
            names += [name] if name not in names else []
            for trial in row["trials"]:
                impulse, start, fell = float(trial["impulse"]), float(trial["start"]), bool(trial["fell"])
                reason = str(trial.get("fall_reason", ""))  # runs before 2026-12-23 have none
                trials.append(PushTrial(direction, name, impulse, start, -1, fell, reason))
    except (OSError, IndexError, KeyError, TypeError, ValueError) as error:
        parser.error(
            f"--from-json: expected the JSON line of a push_variants.py --json run in {path} ({error})"
        )
    return header, directions, names, trials


def summarise(
    header: dict,
    directions: list[str],
    names: list[str],
    trials: list[PushTrial],
    resamples: int,
    as_json: bool,
) -> int:
    """Print the table (and the JSON line) of a run's trials."""
    rows = []
    print(
        f"profile {header['profile']}, gait {header['gait']}, {header['pushes']} pushes per direction "
        f"(push seed "
        f"{header['push_seed']}, peak up to {header['max_peak']:.0f} N), {header['steps']} steps; "
        f"95 % intervals over {resamples} resamples of the pushes, ratios to {names[0]}\n"
        f"{'direction':<9} {'variant':<20} {'threshold [N·s] (interval) ×ratio (interval)':<45} "
        f"{'logistic 50 % [N·s] (interval) ×ratio (interval)':<45} outcomes"
    )
    for direction in directions:
        groups = {
            name: sorted(
                (t for t in trials if t.direction == direction and t.variant == name), key=lambda t: t.impulse
            )
            for name in names
        }
        row = {name: {"direction": direction, "variant": name} for name in names}
        text = {name: "" for name in names}
        for key, estimator in (("half_fall_impulse", half_fall_impulse), ("logistic", half_fall_logistic)):
            intervals = half_fall_intervals(groups, names[0], resamples, estimator=estimator)
            base = estimator(groups[names[0]])
            for name, group in groups.items():
                half, interval = estimator(group), intervals[name]
                ratio = half / base
                text[name] += (
                    f"{half:>6.1f} ({interval.impulse[0]:.1f}–{interval.impulse[1]:.1f}) ×{ratio:.2f} "
                    f"({interval.ratio[0]:.2f}–{interval.ratio[1]:.2f})  "
                )
                row[name] |= {
                    key: _finite(half),
                    f"{key}_interval": [_finite(v) for v in interval.impulse],
                    f"{key}_ratio": _finite(ratio),
                    f"{key}_ratio_interval": [_finite(v) for v in interval.ratio],
                }
        for name, group in groups.items():
            outcomes = " ".join(f"{t.impulse:.0f}{'x' if t.fell else '+'}" for t in group)
            kinds = collections.Counter(fall_kind(t.fall_reason) for t in group if t.fell and t.fall_reason)
            how = ", ".join(f"{kind} {count}" for kind, count in kinds.most_common())
            print(f"{direction:<9} {name:<20} {text[name]} {outcomes}" + (f"  (falls: {how})" if how else ""))
            trials_out = [
                {"impulse": t.impulse, "start": t.start, "fell": t.fell, "fall_reason": t.fall_reason}
                for t in group
            ]
            rows.append(row[name] | {"trials": trials_out, "fall_kinds": dict(kinds)})
    if as_json:
        print(json.dumps({**header, "resamples": resamples, "rows": rows}))
    return 0


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


if __name__ == "__main__":
    sys.exit(main())
