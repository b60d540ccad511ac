"""Stabilization beyond the ankles (issue 11): steps walked per seed, ankle-only against the hip
regulator and the H-LIP foot placement, on one reality-gap profile and one or more gaits.

    python benchmarks/hip_stabilization.py [--profile hardware] [--seeds 0:50] [--steps 100]
        [--gaits default] [--variant NAME=ANKLE/HIPS[/key=value,...]]... [--torso SCALE:X:Y]
        [--workers 2] [--json]

Each variant is ``ankle components / hip components`` with optional controller overrides, e.g.
``placement=on/foot_placement/placement_gain=0.5`` (``a:b`` for a tuple, e.g.
``placement_max_offset=0:0.12``; true/false are booleans; another word stays a string, e.g.
``com_velocity=kinematic``), or ``NAME=@FILE`` with a controller file (``exostab walk
--controller``, e.g. ``best=@../configs/controllers/hardware_lateral_step.toml``; keys after a
``/`` go on top), and ``torso_family=DIR``: walk the member of that torso family
(``exostab gait torso-family``; its gait must be the row's gait) that the standing calibration
picks, e.g. ``fam=on/standing_calibration,.../torso_family=results/family_paper``.
Defaults: ankle only, ankle + hip regulator, ankle + hip regulator + foot placement. Prints,
per gait and variant, the share of seeds that walk every step, median and min steps, and per
seed whether the variant walked fewer steps than the first (ankle-only) variant (a
regression), how many walks walked every step with every landing on the tiles ("all on
tiles") and how many left the tiles (a landing sole beyond the strip's width or past its end:
the rest of that walk is on the flat floor), and the falls on the tiles per step walked on
them (a walk that left them counts the steps before); the last line is one JSON object with every
walk's steps (``--json``). A walk that cannot run (missing gait, a gait the controller refuses)
counts −1 steps and its reason is kept. ``--torso 1.1:-30:0`` sets every seed's torso mass
factor and COM offset [mm] (pelvis frame: x forward, y left) instead of sampling them; the seed's
other draws (terrain, contact, ...) stay: which torso errors cost, one at a time.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import functools
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from exostab.campaign.report import wilson_interval
from exostab.control.controller import ControllerConfig
from exostab.control.controller_file import load_controller_file
from exostab.errors import ConfigError, ExostabError
from exostab.gait.gait_file import load_gait
from exostab.gait.library import gait_path
from exostab.gait.torso_family import load_torso_family
from exostab.model.description import load_description
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import WalkSettings, first_landing_off_terrain, simulate_walk

_controller_file = functools.cache(load_controller_file)
"""A variant's controller file, read once per process (every walk job parses its variant; the
overrides are copied out, never changed in place)."""
_torso_family = functools.cache(load_torso_family)
"""A walk job's torso family, read once per worker process (its member files are still checked
against the index at every walk)."""

DEFAULT_VARIANTS = (
    "ankle=on/off",
    "ankle+hips=on/hip_roll,hip_pitch",
    "ankle+hips+placement=on/hip_roll,hip_pitch,foot_placement",
)


def _number_or_word(value: str) -> bool | float | str:
    if value in ("true", "false"):
        return value == "true"
    try:
        return float(value)
    except ValueError:
        return value


def parse_variant(text: str) -> tuple[str, str, str, dict[str, float]]:
    """'NAME=ANKLE/HIPS[/key=value,...]' or 'NAME=@FILE.toml[/key=value,...]' (a controller file,
    ``exostab walk --controller``: its components and gains, the keys after it on top) →
    (name, ankle, hips, overrides)."""
    name, _, rest = text.partition("=")
    overrides: dict[str, float | tuple[float, ...]] = {}
    if rest.startswith("@"):
        # The keys start after the file's name (which may hold slashes) and its ".toml/".
        path, cut, extra = rest[1:].partition(".toml/")
        path += ".toml" if cut else ""
        try:
            loaded = _controller_file(path)
        except ConfigError as error:
            raise SystemExit(f"--variant {text!r}: {error}") from None
        parts = [loaded.ankle or "on", loaded.hips or "off", extra]
        overrides.update(loaded.overrides)
    else:
        parts = rest.split("/", 2)  # a value may be a path (torso_family=DIR)
    if not name or len(parts) not in (2, 3):
        raise SystemExit(f"--variant: expected NAME=ANKLE/HIPS[/key=value,...] or NAME=@FILE, got {text!r}")
    if len(parts) == 3 and parts[2]:
        for item in parts[2].split(","):
            key, _, value = item.partition("=")
            # 'a:b' is a tuple (e.g. placement_max_offset=0:0.12); a word stays a string
            # (e.g. com_velocity=kinematic).
            overrides[key] = (
                tuple(float(v) for v in value.split(":")) if ":" in value else _number_or_word(value)
            )
    return name, parts[0], parts[1], overrides


def check_variant(text: str) -> str:
    """The variant's name, after building its controller configuration once: a bad component,
    key or value stops the run here with one line, before any walk."""
    name, ankle, hips, overrides = parse_variant(text)
    family = overrides.pop("torso_family", None)
    try:
        ControllerConfig.from_components(ankle, hips, **overrides)
        if family is not None:
            load_torso_family(str(family))
    except (ConfigError, TypeError, ValueError) as error:
        raise SystemExit(f"--variant {text!r}: {error}") from None
    return name


def parse_seeds(text: str) -> list[int]:
    """'A:B' (A … B−1) or a comma list."""
    if ":" in text:
        start, stop = text.split(":")
        return list(range(int(start), int(stop)))
    return [int(seed) for seed in text.split(",")]


def parse_torso(text: str) -> tuple[float, float, float]:
    """'SCALE:X:Y' (mass factor, COM offset x and y [mm], pelvis frame) → (scale, x [m], y [m])."""
    try:
        scale, x, y = (float(value) for value in text.split(":"))
    except ValueError:
        raise SystemExit(f"--torso: expected SCALE:X_MM:Y_MM (e.g. 1.1:-30:0), got {text!r}") from None
    if not scale > 0.0:
        raise SystemExit(f"--torso: the mass factor must be positive, got {scale}")
    return scale, x / 1000.0, y / 1000.0


def walk_job(arguments: tuple) -> tuple[str, str, int, int, str, float, str]:
    """One walk: (gait, variant, seed, profile, steps[, torso[, sink_offset]]) → (gait, variant
    name, seed, steps walked, fall reason, wall time [s], off the tiles: "" if every landing was
    on them, else "side" or "end" and the step, e.g. "side@23", "-" without tiles); −1 steps
    when it cannot run. ``torso``
    (scale, x, y) sets the realisation's torso mass factor and COM offset [m] instead of the
    sampled ones (the rest of the seed's draws, e.g. its terrain, stay); ``sink_offset`` [m]
    lowers the start by that much more than the walker's default (the null check)."""
    gait_name, variant, seed, profile, steps, *extra = arguments
    torso = extra[:1]
    sink_offset = extra[1] if len(extra) > 1 else 0.0
    name, ankle, hips, overrides = parse_variant(variant)
    family = overrides.pop("torso_family", None)
    description = load_description("atalante_loaded")
    path = gait_path(gait_name)
    try:
        gait = load_gait(path, description.joint_names)
        config = ControllerConfig.from_components(ankle, hips, **overrides)
        realisation = sample_gap(load_reality_gap(profile), seed)
        if torso and torso[0] is not None:
            scale, x, y = torso[0]
            realisation = dataclasses.replace(
                realisation, torso_mass_scale=scale, torso_com_offset=(x, y, 0.0)
            )
        settings = WalkSettings(
            steps=steps, torso_family=_torso_family(str(family)) if family is not None else None
        )
        if sink_offset:
            settings = dataclasses.replace(settings, initial_sink=settings.initial_sink + sink_offset)
        result = simulate_walk(description, gait, config, realisation, settings)
    except (ExostabError, OSError) as error:
        # A gait that is missing, or that the controller refuses (e.g. its COP needs a window
        # beyond the sole): reported as not run, the other walks go on.
        return gait_name, name, seed, -1, f"not run: {error}", 0.0, ""
    step, how = first_landing_off_terrain(realisation.terrain, result.steps)
    off = f"{how}@{step}" if step is not None else ("" if realisation.terrain else "-")
    return gait_name, name, seed, result.steps_walked, result.fall_reason, result.wall_time, off


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", default="hardware")
    parser.add_argument("--seeds", default="0:10")
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument(
        "--gaits", default="default", help="comma list of gait files or shipped names (default, paper)"
    )
    parser.add_argument("--variant", action="append", help="NAME=ANKLE/HIPS[/key=value,...] (repeatable)")
    parser.add_argument(
        "--torso",
        help="SCALE:X_MM:Y_MM: set every seed's torso mass factor and COM offset (pelvis frame) "
        "instead of sampling them (the profile's mass gap must be on)",
    )
    parser.add_argument(
        "--null-check",
        type=float,
        metavar="NM",
        help="also walk every seed with the start lowered NM nanometres more (a change of no "
        "physical meaning) and report how many seeds then walk a different number of steps: the "
        "noise floor of a per-seed comparison",
    )
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    torso = parse_torso(args.torso) if args.torso else None
    try:
        profile = load_reality_gap(args.profile)
    except (ExostabError, OSError) as error:
        # Before any walk: a bad profile would otherwise become one error row per walk.
        raise SystemExit(f"--profile: {error}") from None
    if torso is not None and not profile.mass.enabled:
        raise SystemExit(f"--torso: the profile {args.profile!r} has no mass gap (its [mass] is off)")
    variants = args.variant or list(DEFAULT_VARIANTS)
    names = [check_variant(variant) for variant in variants]
    seeds = parse_seeds(args.seeds)
    gaits = args.gaits.split(",")
    if args.null_check is not None and not args.null_check > 0.0:
        raise SystemExit(f"--null-check: expected a positive number of nanometres, got {args.null_check}")
    offsets = [0.0] if args.null_check is None else [0.0, args.null_check * 1e-9]
    jobs = [
        (gait, variant, seed, args.profile, args.steps, torso, offset)
        for gait in gaits
        for seed in seeds
        for variant in variants
        for offset in offsets
    ]
    steps: dict[tuple[str, str, int], int] = {}
    reasons: dict[tuple[str, str, int], str] = {}
    off_tiles: dict[tuple[str, str, int], str] = {}
    perturbed: dict[tuple[str, str, int], int] = {}
    start = time.perf_counter()
    with concurrent.futures.ProcessPoolExecutor(max_workers=args.workers) as pool:
        results = zip(jobs, pool.map(walk_job, jobs), strict=True)
        for done, (job, (gait, name, seed, walked, reason, _wall, off)) in enumerate(results, start=1):
            if job[-1]:
                perturbed[gait, name, seed] = walked
            else:
                steps[gait, name, seed] = walked
                reasons[gait, name, seed] = reason
                off_tiles[gait, name, seed] = off
            print(f"\r{done}/{len(jobs)} walks", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    rows = []
    torso_text = f", torso {args.torso} (mass factor:x mm:y mm)" if torso is not None else ""
    print(
        f"profile {args.profile}{torso_text}, seeds {args.seeds}, {args.steps} steps, "
        f"{time.perf_counter() - start:.0f} s"
    )
    null_title = f" {f'changed by {args.null_check:g} nm':>22}" if perturbed else ""
    print(
        f"{'gait':<28} {'variant':<24} {'all steps':>9} {'95 % CI':>11} {'median':>7} {'min':>4} "
        f"{'worse than first':>17} {'all on tiles':>12} {'left tiles':>10} {'falls/step on tiles':>19}"
        f"{null_title}"
    )
    for gait in gaits:
        first = names[0]
        for name in names:
            walked = np.array([steps[gait, name, seed] for seed in seeds])
            baseline = np.array([steps[gait, first, seed] for seed in seeds])
            worse = [seed for seed, a, b in zip(seeds, walked, baseline, strict=True) if a < b]
            # Seeds are chaotic (an ulp in the controller changes the steps walked on ~40 % of
            # hardware seeds), so the rate is read with its binomial interval.
            low, high = wilson_interval(int(np.sum(walked >= args.steps)), len(seeds))
            # A walk that leaves the tiles (sideways, or past their end) walks its remaining
            # steps on the flat floor: "all on tiles" counts the walks that walked every step
            # with every landing on them.
            off = [off_tiles[gait, name, seed] for seed in seeds]
            tiled = any(o != "-" for o in off)
            on_tiles = int(sum(w >= args.steps and not o for w, o in zip(walked, off, strict=True)))
            off = [o if o != "-" else "" for o in off]
            # Falls per step walked on the tiles (a walk that left them counts its steps before).
            on_steps = [
                min(int(w), int(o.split("@")[1]) - 1) if o else max(int(w), 0)
                for w, o in zip(walked, off, strict=True)
            ]
            falls_on = sum(0 <= w < args.steps and not o for w, o in zip(walked, off, strict=True))
            hazard = falls_on / sum(on_steps) if tiled and sum(on_steps) else None
            row = {
                "gait": gait,
                "variant": name,
                "success_rate": float(np.mean(walked >= args.steps)),
                "success_interval_95": [low, high],
                "steps_median": float(np.median(walked)),
                "steps_min": int(walked.min()),
                "seeds_worse_than_first": worse,
                "all_steps_on_tiles": on_tiles if tiled else None,
                "falls_per_step_on_tiles": hazard,
                "left_tiles": {str(seed): o for seed, o in zip(seeds, off, strict=True) if o},
                "steps": {str(seed): int(steps[gait, name, seed]) for seed in seeds},
                "fall_reasons": {
                    str(seed): reasons[gait, name, seed] for seed in seeds if reasons[gait, name, seed]
                },
            }
            null_text = ""
            if perturbed:
                moved = np.array([perturbed[gait, name, seed] for seed in seeds])
                changed = [seed for seed, a, b in zip(seeds, walked, moved, strict=True) if a != b]
                row["null_check"] = {
                    "sink_offset_nm": args.null_check,
                    "seeds_changed": changed,
                    "success_rate": float(np.mean(moved >= args.steps)),
                    "steps": {str(seed): int(perturbed[gait, name, seed]) for seed in seeds},
                }
                still = row["null_check"]["success_rate"]
                null_text = f" {f'{len(changed)} ({still:.0%} all)':>22}"
            rows.append(row)
            print(
                f"{Path(gait).stem:<28} {name:<24} {row['success_rate']:>9.0%} "
                f"{f'{low:.0%}–{high:.0%}':>11} {row['steps_median']:>7.1f} "
                f"{row['steps_min']:>4} {len(worse):>17} {on_tiles if tiled else '–':>12} "
                f"{sum(bool(o) for o in off) if tiled else '–':>10} "
                f"{f'{hazard:.1%}' if hazard is not None else '–':>19}{null_text}"
            )
    if args.json:
        payload = {
            "profile": args.profile,
            "torso": args.torso,
            "seeds": seeds,
            "steps": args.steps,
            "null_check_nm": args.null_check,
        }
        print(json.dumps({**payload, "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
