"""``exostab walk`` and ``exostab compare``: walking the gait in MuJoCo.

``walk`` walks one gait with one controller configuration, reality gap and seed, and can write a
video and a log of every sensor and command; ``compare`` walks with and without ankle compensation
(and optionally with the hips) over many seeds and plots the steps walked.
:func:`register` adds the commands to the ``exostab`` parser (:mod:`exostab.cli.main`).
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from exostab.cli.common import (
    HIP_CHOICES,
    MAX_SEED,
    MAX_STEPS,
    MAX_WORKERS,
    add_controller_argument,
    add_json,
    add_model_arguments,
    bounded_int,
    emit_json,
    gait_path,
    load_controller_argument,
    load_gait_argument,
    model_description,
    progress_bar,
)
from exostab.errors import ConfigError
from exostab.output_paths import check_output_dir, check_output_file

if TYPE_CHECKING:
    from exostab.control.controller_file import ControllerFile
    from exostab.gait.gait_file import Gait
    from exostab.gait.torso_family import TorsoFamily
    from exostab.model.description import ExoDescription

PROFILE_CHOICES = "ideal, hardware, hardware_legacy, terrain, imperfections or a TOML file"
"""The names of exostab.sim.reality_gap.BUILTIN_GAPS (tests/test_reality_gap.py checks it), or a file."""


def _gait_and_family(
    args: argparse.Namespace, description: ExoDescription
) -> tuple[Gait, TorsoFamily | None]:
    """The ``--gait`` and the ``--torso-family`` if any; without ``--gait``, a family's own gait
    (a family is of one gait), else the default gait. Sets ``args.gait`` to what was loaded."""
    family = None
    if args.torso_family:
        from exostab.gait.torso_family import load_torso_family

        family = load_torso_family(args.torso_family)
        if args.gait is None:
            args.gait = str(family.directory / str(family.base_member().file))
    if args.gait is None:
        args.gait = "default"
    return load_gait_argument(args.gait, description), family


def _controller_file(args: argparse.Namespace) -> ControllerFile:
    """The ``--controller`` file (:func:`~exostab.cli.common.load_controller_argument`), and
    ``args.ankle`` / ``args.hips`` set to what walks: the command line's when given, else the
    file's, else on / off."""
    loaded = load_controller_argument(args)
    if hasattr(args, "ankle"):
        args.ankle = args.ankle or "on"
    args.hips = args.hips or "off"
    return loaded


CONTROLLER_HELP = (
    "controller TOML: components (ankle, hips) and gains, e.g. configs/controllers/"
    "hardware_lateral_step.toml; --ankle / --hips given on the command line replace the file's"
)


def _cmd_walk(args: argparse.Namespace) -> int:
    import math

    import numpy as np

    from exostab.sim.reality_gap import load_reality_gap, sample_gap
    from exostab.sim.walker import WalkSettings, simulate_walk

    for path, flag in ((args.video, "--video"), (args.log, "--log")):
        if path:
            check_output_file(path, flag)
    controller = _controller_file(args)
    description = model_description(args)
    gait, family = _gait_and_family(args, description)
    config = controller.config(args.ankle, args.hips)
    gap = load_reality_gap(args.profile)
    settings = WalkSettings(steps=args.steps, log=bool(args.log), torso_family=family)
    recorder = None
    if args.video:
        from exostab.sim.video import VideoRecorder

        recorder = VideoRecorder(args.video)
    bar = progress_bar(args.steps, "step", f"walk ({args.ankle}, {gap.name}, seed {args.seed})")

    def progress(_time: float, steps: int) -> None:
        bar.update(steps - bar.n)

    try:
        result = simulate_walk(
            description, gait, config, sample_gap(gap, args.seed), settings, progress, recorder
        )
    except BaseException:
        if recorder is not None:
            recorder.discard()
        raise
    bar.close()
    video = recorder.close() if recorder else None
    print(
        f"walk: gait {gait_path(args.gait).name}, ankle {args.ankle}, hips {args.hips}, profile {gap.name}, "
        f"seed {args.seed}" + (f", controller {args.controller}" if args.controller else "")
    )
    if result.torso_family is not None:
        print(
            f"  torso family: the calibration measured a torso mass x "
            f"{result.torso_family['torso_mass_scale_estimate']:.3f}; walked the member x "
            f"{result.torso_family['member']:g}"
        )
    outcome = f"fell ({result.fall_reason})" if result.fell else "did not fall"
    print(
        f"  steps walked: {result.steps_walked} of {args.steps}, {outcome}, {result.time:.2f} s simulated "
        f"in {result.wall_time:.1f} s ({result.time / max(result.wall_time, 1e-9):.1f}x real time)"
    )
    print(
        f"  pelvis tracking RMS: roll {math.degrees(result.pelvis_roll_rms):.2f} deg, "
        f"pitch {math.degrees(result.pelvis_pitch_rms):.2f} deg; sensor faults flagged: {result.faults}"
    )
    if result.steps:
        print(f"  {'step':>5}{'stance':>8}{'duration [s]':>14}{'roll RMS [deg]':>16}{'pitch RMS [deg]':>17}")
        for record in result.steps:
            print(
                f"  {record.index:>5}{record.stance:>8}{record.duration:>14.3f}"
                f"{math.degrees(record.pelvis_roll_rms):>16.2f}{math.degrees(record.pelvis_pitch_rms):>17.2f}"
            )
    if args.log and result.log is not None:
        import io

        from exostab.atomic_io import write_bytes_atomic

        buffer = io.BytesIO()
        # What `exostab replay` needs to rebuild the walked model (exostab.sim.replay.META_KEYS).
        meta = {
            "model": args.model,
            "user_mass": args.user_mass,
            "user_height": args.user_height,
            "profile": args.profile,
            "seed": args.seed,
            "gait": args.gait,
        }
        np.savez_compressed(buffer, **result.log, **{f"meta_{k}": np.array(v) for k, v in meta.items()})
        write_bytes_atomic(args.log, buffer.getvalue())
        print(f"  wrote log {args.log} ({len(result.log['time'])} ticks)")
    if video:
        print(f"  wrote video {video}")
    if args.json:
        emit_json(
            {
                **result.summary(),
                "controller": args.controller,
                "video": str(video) if video else None,
                "log": args.log,
            }
        )
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from exostab.control.hip_regulator import canonical_hips
    from exostab.experiments.walking import VARIANTS, compare_walks, format_table, write_compare_figures
    from exostab.sim.reality_gap import load_reality_gap

    controller = _controller_file(args)
    out_dir = check_output_dir(args.out)
    description = model_description(args)
    gait, family = _gait_and_family(args, description)
    gap = load_reality_gap(args.profile)
    variants = dict(VARIANTS)
    if args.hips != "off":
        variants["with compensation + hips"] = (controller.ankle or "on", canonical_hips(args.hips))
    elif family is not None:
        raise ConfigError(
            "--torso-family: expected --hips with standing_calibration (the hips variant walks it)"
        )
    elif controller.overrides:
        raise ConfigError("--controller: expected hips in the file or --hips (the hips variant walks it)")
    bar = progress_bar(len(variants) * args.seeds, "walk", f"compare ({gap.name}, {args.seeds} seeds)")

    def progress(done: int, _total: int) -> None:
        bar.update(done - bar.n)

    result = compare_walks(
        description,
        gait,
        gap,
        args.seeds,
        args.steps,
        args.workers,
        variants=variants,
        progress=progress,
        torso_family=family,
        overrides=controller.overrides,
    )
    bar.close()
    print(
        f"compare: gait {gait_path(args.gait).name}, profile {gap.name}, {args.seeds} seeds, "
        f"up to {args.steps} steps"
    )
    print(format_table(result))
    figures = write_compare_figures(result, out_dir)
    for figure in figures:
        print(f"  wrote {figure}")
    if args.json:
        emit_json(
            {
                "profile": gap.name,
                "seeds": args.seeds,
                "target_steps": args.steps,
                "variants": [summary.__dict__ for summary in result.summaries],
                "steps_walked": {
                    name: [w.steps_walked for w in walks] for name, walks in result.walks.items()
                },
                "fall_reasons": {
                    name: [w.fall_reason for w in walks] for name, walks in result.walks.items()
                },
                "figures": [str(f) for f in figures],
            }
        )
    return 0


def register(commands: argparse._SubParsersAction) -> None:
    """Add ``walk`` and ``compare`` to the subparsers object ``commands`` of the main parser."""
    walk = commands.add_parser("walk", help="walk the gait in MuJoCo with the ankle controller")
    add_model_arguments(walk)
    walk.add_argument(
        "--gait",
        default=None,
        help="gait file, or 'default' (comfort gait; the default) or 'paper' (the gait the paper "
        "reproduction used); with --torso-family, the family's own gait by default",
    )
    walk.add_argument(
        "--ankle",
        default=None,
        help="on (default), off, or a comma list of swing_foot_ik, pelvis_loop, cop_filter",
    )
    walk.add_argument("--profile", default="hardware", help=f"reality gap: {PROFILE_CHOICES}")
    walk.add_argument(
        "--hips",
        default=None,
        help="stabilization beyond the ankles: off (default: the paper's controller), on (the hip "
        f"regulator on the pelvis orientation: hip_roll,hip_pitch), or a comma list of {HIP_CHOICES}",
    )
    add_controller_argument(walk, CONTROLLER_HELP)
    walk.add_argument(
        "--steps", type=bounded_int(1, MAX_STEPS), default=20, help="stop after this many steps"
    )
    walk.add_argument("--seed", type=bounded_int(0, MAX_SEED), default=0, help="seed of the reality gap")
    walk.add_argument(
        "--torso-family",
        help="folder of `exostab gait torso-family`: walk its gait re-solved for the torso mass the "
        "standing calibration measures (needs --hips with standing_calibration)",
    )
    walk.add_argument("--video", help="write an MP4 (headless rendering)")
    walk.add_argument("--log", help="write every sensor and command at the control rate (.npz)")
    add_json(walk)
    walk.set_defaults(handler=_cmd_walk)
    compare = commands.add_parser("compare", help="walks with vs without ankle compensation over many seeds")
    add_model_arguments(compare)
    compare.add_argument(
        "--gait",
        default=None,
        help="gait file, or 'default' (comfort gait; the default) or 'paper' (the gait the paper "
        "reproduction used); with --torso-family, the family's own gait by default",
    )
    compare.add_argument(
        "--profile",
        default="terrain",
        help=f"reality gap: {PROFILE_CHOICES} (default terrain: the ideal simulator on mm-scale tiles, the "
        "imperfection that makes joint PD fall; see exostab experiment imperfections)",
    )
    compare.add_argument(
        "--hips",
        default=None,
        help="also walk the ankle controller with stabilization beyond the ankles (on, or a comma list of "
        f"{HIP_CHOICES}) as a third variant",
    )
    add_controller_argument(compare, CONTROLLER_HELP)
    compare.add_argument(
        "--torso-family",
        help="folder of `exostab gait torso-family`: the hips variant walks its gait re-solved for the "
        "torso mass the standing calibration measures (needs --hips with standing_calibration)",
    )
    compare.add_argument("--seeds", type=bounded_int(1, 100_000), default=20, help="seeds per variant")
    compare.add_argument(
        "--steps", type=bounded_int(1, MAX_STEPS), default=30, help="steps per walk (success = all of them)"
    )
    compare.add_argument(
        "--workers", type=bounded_int(1, MAX_WORKERS), default=None, help="processes (default: all CPUs)"
    )
    compare.add_argument("--out", default="results/compare", help="directory for figures")
    add_json(compare)
    compare.set_defaults(handler=_cmd_compare)
