"""One push, walked by each variant, traced tick by tick; or a grid of pushes by start and size
(issue 11).

    python benchmarks/push_trace.py --direction backward --start 4.07 --peak 275
        --variant NAME=ANKLE/HIPS[/key=value,...]... [--profile ideal] [--gap-seed 0] [--gait paper]
        [--steps 10] [--window 3.9:6.5] [--every 0.05] [--json]
    python benchmarks/push_trace.py --direction backward --start 3.97,4.37,4.77
        --peak 200,250,300 --variant ...  [--workers 2] [--json]

Why: the push benchmarks (``push_variants.py``, ``push_timing.py``) say how often a walk falls;
this says how it falls. The verdicts on the push laws in docs/control.md (a caught push whose
walk falls later, a body that vaults over the stance heel) were read from such traces, and this
script makes them reproducible.

Header: the gait's COM over the stance sole (``ComReference``: position x*, y* and velocity
along the walking axes of the stance sole; x* also along the sole's own axis, 8° of toe-out
apart), against the COP filter's window (the sole shrunk by the controller's α), and the
linear-pendulum capture point ξ = x* + v*/λ (λ = √(g/z0), z0 the gait's mean COM height): the
largest velocity step the stance ankle alone absorbs at τ, with the COP held at the window's
edge, is λ·(ξ − edge), given as an impulse on the model's mass.

Trace (a single --start and --peak): every ``--every`` s in ``--window``, from the walk's truth
(the simulator's whole-body COM) and its sensors (the COP from the stance foot's load cells):
stance, τ, the clock's rate (dτ/dt·T), COM and its velocity relative to the stance sole, the COP
relative to the sole centre (and whether the COP filter saturated), the swing sole relative to
the stance sole, pelvis pitch and roll, and the controller's desired roll. Grid (a list of
starts or peaks): steps walked and whether the walk fell, per variant (``+`` walked all
``--steps``, ``x`` fell), compiled walks.
The last line is one JSON object (``--json``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import mujoco
import numpy as np
from hip_stabilization import check_variant, parse_variant
from push_variants import check_gait, map_with_progress

from exostab.experiments.lateral_push import DIRECTIONS, PUSH_DURATION
from exostab.gait.library import EXPERIMENT_GAIT
from exostab.model.load_cells import LoadCellArray
from exostab.model.side import SIDES


def _setup(profile: str, gap_seed: int, gait_name: str = EXPERIMENT_GAIT):
    from exostab.gait.gait_file import load_gait
    from exostab.gait.library import gait_path
    from exostab.model.description import load_description
    from exostab.sim.reality_gap import load_reality_gap, sample_gap

    description = load_description("atalante_loaded")
    gait = load_gait(gait_path(gait_name), description.joint_names)
    return description, gait, sample_gap(load_reality_gap(profile), gap_seed)


def gait_margins(samples: int = 11, gait_name: str = EXPERIMENT_GAIT) -> dict:
    """The header's table (module docstring) of ``gait_name``, right stance (the left one
    mirrors it)."""
    from exostab.control.controller import cop_alpha_for_gait
    from exostab.control.cop_filter import CopFilter
    from exostab.control.foot_placement import HlipPlacement, com_reference
    from exostab.control.trajectory import GaitTrajectory
    from exostab.gait.check import nominal_cop_envelope

    description, gait, _ = _setup("ideal", 0, gait_name)
    reference = com_reference(gait, description)
    alpha = cop_alpha_for_gait(None, nominal_cop_envelope(gait, description))
    window = CopFilter.from_description(description, "right", alpha)
    centre = np.asarray(description.foot("right").sole_pos, dtype=float)
    heel, toe = (edge - centre[0] for edge in window.x_range)
    # The right sole's outer edge is on its right (−y): a push towards the stance foot.
    outer = window.y_range[0] - centre[1]
    position, velocity = reference.position["right"], reference.velocity["right"]
    # The placement law's own pendulum (z0: the gait's mean COM height over both stances).
    pendulum = HlipPlacement(GaitTrajectory(gait, description), description, reference=reference).gains
    z0, lam = pendulum.z0, pendulum.lam
    mass = description.total_mass
    # The reference is in the walking axes; the window is in the sole's, toe_out from them.
    toe_out = reference.toe_out["right"]
    to_sole = np.array([[math.cos(toe_out), math.sin(toe_out)], [-math.sin(toe_out), math.cos(toe_out)]])
    rows = []
    for tau in np.linspace(0.0, 1.0, samples):
        p, v = (
            np.array([float(np.interp(tau, reference.tau, table[:, axis])) for axis in (0, 1)])
            for table in (position, velocity)
        )
        xi = to_sole @ (p + v / lam)
        com_in_sole = to_sole @ p
        # A push along the walking axis moves ξ along it: the distance to the edge line is
        # the sole-frame distance over cos(toe-out).
        rows.append(
            {
                "tau": float(tau),
                "x": float(p[0]),
                "vx": float(v[0]),
                "y": float(p[1]),
                "x_in_sole": float(com_in_sole[0]),
                "xi_in_sole": float(xi[0]),
                "backward_impulse": mass * lam * (xi[0] - heel) / math.cos(toe_out),
                "forward_impulse": mass * lam * (toe - xi[0]) / math.cos(toe_out),
                "xi_across_in_sole": float(xi[1]),
                "towards_stance_impulse": mass * lam * (xi[1] - outer) / math.cos(toe_out),
            }
        )
    return {
        "alpha": alpha,
        "toe_out": toe_out,
        "heel": heel,
        "toe": toe,
        "outer": outer,
        "z0": z0,
        "lambda": lam,
        "mass": mass,
        "rows": rows,
    }


def walk_pushed(
    variant: str,
    pushes: tuple,
    profile: str,
    gap_seed: int,
    steps: int,
    log: bool,
    setup: tuple | None = None,
    gait_name: str = EXPERIMENT_GAIT,
):
    """``gait_name`` (by default the paper gait) walked by ``variant`` under ``pushes``
    (compiled; the WalkResult). ``setup``: :func:`_setup`'s (description, gait, realisation) of
    the same profile, gap seed and gait, when the caller has them already."""
    from exostab.control.controller import ControllerConfig
    from exostab.sim.walker import WalkSettings, simulate_walk

    _, ankle, hips, overrides = parse_variant(variant)
    description, gait, realisation = setup if setup is not None else _setup(profile, gap_seed, gait_name)
    config = ControllerConfig.from_components(ankle, hips, **overrides)
    return simulate_walk(
        description, gait, config, realisation, WalkSettings(steps=steps, pushes=pushes, log=log)
    )


def _push(direction: str, start: float, peak: float):
    """The plan's push (a 0.2 s half-sine) of ``peak`` [N] towards ``direction`` at ``start`` [s]."""
    from exostab.sim.push import Push

    return Push(peak, DIRECTIONS[direction], start, PUSH_DURATION)


def _impulse(peak: float) -> float:
    """[N·s] of the plan's push of ``peak`` [N]."""
    return _push("forward", 0.0, peak).impulse


def _walk(arguments: tuple) -> tuple[int, bool]:
    """A grid cell: (steps walked, fell) of one compiled walk."""
    variant, direction, start, peak, profile, gap_seed, steps, gait_name = arguments
    pushes = (_push(direction, start, peak),) if peak > 0 else ()
    result = walk_pushed(variant, pushes, profile, gap_seed, steps, log=False, gait_name=gait_name)
    return result.steps_walked, bool(result.fell or result.steps_walked < steps)


def trace(variant: str, direction: str, start: float, peak: float, args) -> dict:
    """The trace of one walk (module docstring)."""
    from exostab.control.foot_placement import com_reference
    from exostab.control.trajectory import GaitTrajectory
    from exostab.sim.walker import WalkSettings, walk_rig

    description, gait, realisation = _setup(args.profile, args.gap_seed, args.gait)
    durations = GaitTrajectory(gait, description).step_duration
    toe_out = com_reference(gait, description).toe_out
    pushes = (_push(direction, start, peak),) if peak > 0 else ()
    setup = (description, gait, realisation)
    result = walk_pushed(variant, pushes, args.profile, args.gap_seed, args.steps, True, setup=setup)
    rig = walk_rig(description, gait, realisation, WalkSettings(steps=args.steps))
    model, data = rig.model, rig.data
    sites = {s: model.site(description.foot(s).sole_frame_name).id for s in SIDES}
    cells = {s: LoadCellArray.from_foot(description.foot(s)) for s in SIDES}
    log = result.log
    time = log["time"]
    stride = max(int(round(args.every / float(np.median(np.diff(time))))), 1)
    low, high = args.window
    rows = []
    for k in range(0, time.size, stride):
        if not low <= time[k] <= high:
            continue
        data.qpos[:] = log["qpos"][k]
        data.qvel[:] = log["qvel"][k]
        mujoco.mj_forward(model, data)
        mujoco.mj_subtreeVel(model, data)
        stance = "left" if int(log["stance"][k]) == 1 else "right"
        swing = "right" if stance == "left" else "left"
        # Walking axes of the stance sole (the controller's: its heading less the gait's toe-out).
        rotation = data.site_xmat[sites[stance]].reshape(3, 3)
        heading = math.atan2(rotation[1, 0], rotation[0, 0]) - toe_out[stance]
        axes = np.array([[math.cos(heading), math.sin(heading)], [-math.sin(heading), math.cos(heading)]])
        sole = data.site_xpos[sites[stance]][:2]
        com = axes @ (data.subtree_com[1][:2] - sole)
        com_velocity = axes @ data.subtree_linvel[1][:2]
        swing_sole = axes @ (data.site_xpos[sites[swing]][:2] - sole)
        corner_forces = log[f"load_cells_{stance}"][k]
        # NaN for an unloaded stance foot (the walk's sensors, in the sole frame).
        cop = cells[stance].center_of_pressure(corner_forces)
        k_next = min(k + 1, time.size - 1)
        dtau = (
            float(log["phase"][k_next] - log["phase"][k])
            if log["stance"][k_next] == log["stance"][k]
            else math.nan
        )
        dt = float(time[k_next] - time[k]) or math.nan
        rows.append(
            {
                "time": float(time[k]),
                "stance": stance,
                "tau": float(log["phase"][k]),
                # None at a step change (τ restarts): JSON has no NaN.
                "rate": dtau / dt * float(durations[stance]) if math.isfinite(dtau) else None,
                "com": com.tolist(),
                "com_velocity": com_velocity.tolist(),
                # JSON has no NaN: an unloaded foot's COP is null.
                "cop": cop.tolist() if np.isfinite(cop).all() else None,
                "normal_force": float(corner_forces[:, 2].sum()),
                "cop_saturated": bool(log["cop_saturated"][k]),
                "swing_sole": swing_sole.tolist(),
                "pitch_deg": math.degrees(float(log["pelvis_rpy"][k][1])),
                "roll_deg": math.degrees(float(log["pelvis_rpy"][k][0])),
                "desired_roll_deg": math.degrees(float(log["desired_pelvis_rpy"][k][0])),
            }
        )
    steps = [
        {"stance": s.stance, "duration": s.duration, "landing": [s.landing_x, s.landing_y]}
        for s in result.steps
    ]
    return {
        "variant": variant.partition("=")[0],
        "steps_walked": result.steps_walked,
        "fell": bool(result.fell),
        "fall_reason": result.fall_reason,
        "steps": steps,
        "trace": rows,
    }


def _floats(text: str, flag: str) -> list[float]:
    try:
        values = [float(item) for item in text.split(",")]
    except ValueError:
        raise SystemExit(f"{flag}: expected a comma list of numbers, got {text!r}") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise SystemExit(f"{flag}: expected finite numbers, got {text!r}")
    return values


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--direction", required=True, help="left, right, forward or backward")
    parser.add_argument("--start", required=True, help="push start [s], or a comma list (a grid)")
    parser.add_argument("--peak", required=True, help="peak force [N], or a comma list (a grid)")
    parser.add_argument("--variant", action="append", required=True, help="NAME=ANKLE/HIPS[/key=value,...]")
    parser.add_argument("--profile", default="ideal")
    parser.add_argument("--gap-seed", type=int, default=0)
    parser.add_argument(
        "--gait", default=EXPERIMENT_GAIT, help="a shipped gait's name (paper, default) or a gait file"
    )
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--window", default="3.9:6.5", help="trace times [s] FROM:TO")
    parser.add_argument("--every", type=float, default=0.05, help="trace period [s]")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if args.direction not in DIRECTIONS:
        parser.error(f"--direction: expected one of {', '.join(DIRECTIONS)}, got {args.direction!r}")
    starts, peaks = _floats(args.start, "--start"), _floats(args.peak, "--peak")
    if any(p < 0 for p in peaks):
        parser.error(f"--peak: expected forces >= 0 [N], got {args.peak!r}")
    if args.steps < 1 or args.workers < 1 or not args.every > 0:
        parser.error("--steps, --workers: expected >= 1; --every: expected > 0 [s]")
    window = _floats(args.window.replace(":", ","), "--window")
    if len(window) != 2 or window[0] >= window[1]:
        parser.error(f"--window: expected FROM:TO with FROM < TO [s], got {args.window!r}")
    args.window = tuple(window)
    for variant in args.variant:
        check_variant(variant)
    check_gait(parser, args.gait)
    margins = gait_margins(gait_name=args.gait)
    print(
        f"gait {args.gait}: COM over the right stance sole (COP window heel "
        f"{1000 * margins['heel']:+.0f} mm, toe "
        f"{1000 * margins['toe']:+.0f} mm, outer edge {1000 * margins['outer']:+.0f} mm from the sole "
        f"centre, alpha {margins['alpha']:.2f}; "
        f"lambda {margins['lambda']:.2f} 1/s, z0 {margins['z0']:.3f} m)"
    )
    print(
        "  tau   x* [mm]  v* [m/s]  y* [mm]  x* in the sole [mm]  xi in the sole x/y [mm]  "
        "stance ankle alone: backward / forward / towards the stance foot [N s]"
    )
    for row in margins["rows"]:
        print(
            f"  {row['tau']:.1f}  {1000 * row['x']:+7.0f}  {row['vx']:+8.3f}  {1000 * row['y']:+7.0f}  "
            f"{1000 * row['x_in_sole']:+7.0f}  "
            f"{1000 * row['xi_in_sole']:+5.0f} {1000 * row['xi_across_in_sole']:+5.0f}  "
            f"{row['backward_impulse']:6.1f} / {row['forward_impulse']:5.1f} / "
            f"{row['towards_stance_impulse']:5.1f}"
        )
    output: dict = {
        "direction": args.direction,
        "profile": args.profile,
        "gap_seed": args.gap_seed,
        "gait": args.gait,
        "margins": margins,
    }
    if len(starts) == 1 and len(peaks) == 1:
        impulse = _impulse(peaks[0])
        output["walks"] = []
        for variant in args.variant:
            walk = trace(variant, args.direction, starts[0], peaks[0], args)
            output["walks"].append(walk)
            print(
                f"\n== {walk['variant']}: {impulse:.1f} N s {args.direction} at {starts[0]} s: "
                f"{walk['steps_walked']} steps, {walk['fall_reason'] or 'walked on'}"
            )
            for index, step in enumerate(walk["steps"], start=1):
                print(
                    f"  step {index} {step['stance']:5s} {step['duration']:.2f} s, landed at "
                    f"({step['landing'][0]:.3f}, {step['landing'][1]:+.3f}) m"
                )
            print(
                "  t [s]  st  tau   rate  com x/y [mm]   v x/y [m/s]   cop x/y [mm] sat  "
                "swing x/y [mm]  pitch/roll (desired roll) [deg]"
            )
            for r in walk["trace"]:
                rate = math.nan if r["rate"] is None else r["rate"]
                cop = (math.nan, math.nan) if r["cop"] is None else r["cop"]
                print(
                    f"  {r['time']:.2f}  {r['stance'][0]}  {r['tau']:.2f}  {rate:+5.2f}  "
                    f"{1000 * r['com'][0]:+4.0f} {1000 * r['com'][1]:+4.0f}  {r['com_velocity'][0]:+5.2f} "
                    f"{r['com_velocity'][1]:+5.2f}  {1000 * cop[0]:+4.0f} {1000 * cop[1]:+4.0f}  "
                    f"{'*' if r['cop_saturated'] else ' '}  {1000 * r['swing_sole'][0]:+4.0f} "
                    f"{1000 * r['swing_sole'][1]:+4.0f}  {r['pitch_deg']:+5.1f} {r['roll_deg']:+5.1f} "
                    f"({r['desired_roll_deg']:+5.1f})"
                )
    else:
        jobs = [
            (variant, args.direction, start, peak, args.profile, args.gap_seed, args.steps, args.gait)
            for variant in args.variant
            for start in starts
            for peak in peaks
        ]
        results = iter(map_with_progress(_walk, jobs, args.workers))
        output["grid"] = []
        for variant in args.variant:
            print(f"\n== {variant.partition('=')[0]} ({args.direction}; + walked {args.steps} steps, x fell)")
            print("  start [s] | " + " ".join(f"{_impulse(p):5.1f}" for p in peaks) + "  [N s]")
            for start in starts:
                cells = []
                for peak in peaks:
                    steps, fell = next(results)
                    cells.append(f"{'x' if fell else '+'}{steps:<4d}")
                    output["grid"].append(
                        {
                            "variant": variant.partition("=")[0],
                            "start": start,
                            "peak": peak,
                            "impulse": _impulse(peak),
                            "steps_walked": steps,
                            "fell": fell,
                        }
                    )
                print(f"  {start:9.2f} | " + " ".join(cells))
    if args.json:
        print(json.dumps(output))
    return output


if __name__ == "__main__":
    main(sys.argv[1:])
