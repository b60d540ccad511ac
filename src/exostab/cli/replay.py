"""``exostab replay LOG.npz``: a recorded walk (``exostab walk --log``) in MuJoCo's interactive
viewer (pause, scrub, speed keys), or headless into an MP4 with ``--video``.
:func:`register` adds the command to the ``exostab`` parser (:mod:`exostab.cli.main`).
"""

from __future__ import annotations

import argparse

from exostab.cli.common import MAX_SEED, add_json, bounded_float, bounded_int, emit_json
from exostab.cli.walk import PROFILE_CHOICES

KEYS_HELP = (
    "keys: space pause/play, right/left 0.1 s forward/back, . and , one tick, up/down speed x2 / /2, "
    "Home/End first/last tick, R restart"
)


def _cmd_replay(args: argparse.Namespace) -> int:
    import os

    from exostab.cli.common import model_description
    from exostab.errors import ExostabError
    from exostab.output_paths import check_output_file
    from exostab.sim.reality_gap import load_reality_gap, sample_gap
    from exostab.sim.replay import WalkLog, replay_model, replay_video, show_replay

    if args.video:
        check_output_file(args.video, "--video")
    log = WalkLog.load(args.log)
    meta = log.meta
    # The walk's own settings (stored by `walk --log`) unless given here.
    model_args = argparse.Namespace(
        model=args.model or meta.get("model", "atalante_loaded"),
        user_mass=args.user_mass if args.user_mass is not None else float(meta.get("user_mass", 65.8)),
        user_height=args.user_height
        if args.user_height is not None
        else float(meta.get("user_height", 1.75)),
    )
    profile = args.profile or meta.get("profile", "ideal")
    seed = args.seed if args.seed is not None else int(meta.get("seed", 0))
    description = model_description(model_args)
    realisation = sample_gap(load_reality_gap(profile), seed)
    model = replay_model(description, realisation, log)
    duration = float(log.time[-1] - log.time[0])
    print(
        f"replay: {args.log}, {log.time.size} ticks ({duration:.2f} s), model {model_args.model}, "
        f"profile {realisation.gap.name}, seed {seed}"
    )
    payload = {
        "log": args.log,
        "ticks": int(log.time.size),
        "duration": duration,
        "model": model_args.model,
        "profile": realisation.gap.name,
        "seed": seed,
        "video": None,
        "frames": 0,
    }
    if args.video:
        path, frames = replay_video(model, log, args.video, speed=args.speed)
        print(f"  wrote video {path} ({frames} frames at 30 fps, speed {args.speed:g}x)")
        payload |= {"video": str(path) if path else None, "frames": frames}
    else:
        if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            raise ExostabError("replay: no display for the viewer (DISPLAY is not set); use --video OUT.mp4")
        print(f"  {KEYS_HELP}")
        show_replay(model, log, speed=args.speed)
    if args.json:
        emit_json(payload)
    return 0


def register(commands: argparse._SubParsersAction) -> None:
    """Add ``replay`` to the subparsers object ``commands`` of the main parser."""
    replay = commands.add_parser(
        "replay", help="replay a walk log (walk --log) in the MuJoCo viewer, or into an MP4 with --video"
    )
    replay.add_argument("log", help="a walk log (.npz) written by exostab walk --log")
    replay.add_argument("--video", help="render the replay headless into this MP4 instead of the viewer")
    replay.add_argument(
        "--speed",
        type=bounded_float(1 / 16, 16.0),
        default=1.0,
        help="replay speed (x real time, 1/16 to 16; viewer: start speed)",
    )
    replay.add_argument(
        "--model", default=None, help="the walk's --model (default: stored in the log, else atalante_loaded)"
    )
    replay.add_argument(
        "--user-mass", type=bounded_float(1.0, 1000.0), default=None, help="the walk's --user-mass [kg]"
    )
    replay.add_argument(
        "--user-height", type=bounded_float(0.1, 3.0), default=None, help="the walk's --user-height [m]"
    )
    replay.add_argument(
        "--profile",
        default=None,
        help=f"the walk's reality gap ({PROFILE_CHOICES}; default: stored in the log, else ideal): "
        "it sets the floor and the joints",
    )
    replay.add_argument(
        "--seed",
        type=bounded_int(0, MAX_SEED),
        default=None,
        help="the walk's seed (default: stored in the log, else 0)",
    )
    add_json(replay)
    replay.set_defaults(handler=_cmd_replay, epilog=KEYS_HELP)
