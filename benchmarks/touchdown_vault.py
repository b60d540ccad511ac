"""Whether the body can get onto each new stance foot after a push, and whether that predicts the
fall (issue 11).

    python benchmarks/touchdown_vault.py [--pushes 48] [--push-seed 7] [--max-peak 400]
        [--directions left,right,forward,backward] [--profile ideal] [--steps 10]
        --variant NAME=ANKLE/HIPS[/key=value,...]... [--workers 2] [--json]

Why: the paper gait's COM is behind the COP window's heel edge at every touchdown
(``push_trace.py``'s header: 37 mm along the sole), so the body gets onto the new foot on its
forward speed alone. For a linear pendulum whose COP is held at the window's heel edge h, the
COM gets over that edge exactly when its capture point along the sole, ξ = x + v/λ, is in front
of it (the orbital energy v² − λ²(h − x)² > 0 for x < h is ξ > h). The traces of pushed walks
that fell (docs/control.md, "What the push target runs into") showed a body that reached a new
foot too slowly and stalled behind its heel, after backward and lateral pushes alike. This asks
how general that is.

How: the pushes of ``push_variants.py`` (the same plan), each walked with its log. At every
touchdown after the push starts (30 ms after the detected impact, past the impact's transient),
from the simulator's truth: ξ − h along the new stance sole's axis [mm] (the whole-body COM and
its velocity, λ = √(g/z0) of the gait's mean COM height). A touchdown with ξ − h < 0 is a
*stall*. Per variant and direction: the walks that fell and those that walked on, each split by
whether a stall came before the fall (or the walk's end). The unpushed walk's smallest touchdown
margin is printed beside it.

A second count: touchdowns after which the support was not handed over. Traced backward steps
(docs/control.md, "A double-support hold after a stall, probed") showed a foot that landed
behind and took no load while the foot that was standing carried the body, and was driven as
the swing leg by a controller that the impact detector had already swapped. From the walk's
load cells: within 20–150 ms of a detected impact, the foot that was standing carries more than
half of both feet's summed Fz for 20 ms without a break (:func:`failed_handovers`). Per variant
and direction: the falls and the survivals with at least one, and the unpushed walk's count.
The last line is one JSON object (``--json``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import mujoco
import numpy as np
from hip_stabilization import check_variant
from push_trace import gait_margins, walk_pushed
from push_variants import add_push_plan_arguments, check_push_plan, map_with_progress, push_header, push_jobs

from exostab.gait.library import EXPERIMENT_GAIT
from exostab.model.side import SIDES

SETTLE = 0.03
"""[s] after a detected impact at which the touchdown's state is read."""
HANDOVER_WINDOW = (0.02, 0.15)
"""[s] after a detected impact: the window in which a failed hand-over of support is looked for."""
HANDOVER_HOLD = 0.02
"""[s] the foot that was standing must carry more than half of the feet's summed Fz for this
long, without a break, in that window, for the hand-over to count as failed."""

_RIG: dict = {}
"""Per worker process: the realised model and data of the last (profile, gap seed, gait), and
the COP window's heel edge and λ of the gait."""


def _rig(profile: str, gap_seed: int, gait_name: str):
    key = (profile, gap_seed, gait_name)
    if _RIG.get("key") != key:
        from push_trace import _setup

        from exostab.sim.walker import WalkSettings, walk_rig

        description, gait, realisation = _setup(profile, gap_seed, gait_name)
        rig = walk_rig(description, gait, realisation, WalkSettings())
        margins = gait_margins(gait_name=gait_name)
        frames = {side: description.foot(side).sole_frame_name for side in SIDES}
        _RIG.update(
            key=key,
            model=rig.model,
            data=rig.data,
            heel=margins["heel"],
            lam=margins["lambda"],
            sole_frames=frames,
        )
    return _RIG


def touchdown_margins(
    log: dict, profile: str, gap_seed: int, after: float, gait_name: str = EXPERIMENT_GAIT
) -> list[tuple[float, float]]:
    """(time [s], ξ − h [m]) at each touchdown later than ``after`` [s] of a walk of
    ``gait_name`` (module docstring)."""
    rig = _rig(profile, gap_seed, gait_name)
    model, data, heel, lam = rig["model"], rig["data"], rig["heel"], rig["lam"]
    sites = {side: model.site(frame).id for side, frame in rig["sole_frames"].items()}
    time = log["time"]
    period = float(np.median(np.diff(time)))
    out = []
    for k in np.flatnonzero(log["impact"]):
        if time[k] <= after:
            continue
        j = min(k + int(round(SETTLE / period)), time.size - 1)
        stance = "left" if int(log["stance"][j]) == 1 else "right"
        data.qpos[:] = log["qpos"][j]
        data.qvel[:] = log["qvel"][j]
        mujoco.mj_forward(model, data)
        mujoco.mj_subtreeVel(model, data)
        axis = data.site_xmat[sites[stance]].reshape(3, 3)[:2, 0]
        axis = axis / np.linalg.norm(axis)
        x = float(axis @ (data.subtree_com[1][:2] - data.site_xpos[sites[stance]][:2]))
        v = float(axis @ data.subtree_linvel[1][:2])
        out.append((float(time[k]), x + v / lam - heel))
    return out


def failed_handovers(log: dict, after: float) -> list[float]:
    """Times [s] of the touchdowns later than ``after`` [s] after which the foot that was
    standing went on carrying the body (module docstring): more than half of both feet's summed
    load-cell Fz for :data:`HANDOVER_HOLD` without a break, within :data:`HANDOVER_WINDOW` of
    the impact."""
    time = log["time"]
    period = float(np.median(np.diff(time)))
    force = {side: log[f"load_cells_{side}"][:, :, 2].sum(axis=1) for side in SIDES}
    need = max(int(round(HANDOVER_HOLD / period)), 1)
    low, high = (int(round(edge / period)) for edge in HANDOVER_WINDOW)
    out = []
    for k in np.flatnonzero(log["impact"]):
        if time[k] <= after:
            continue
        # The foot that was standing: the other one than the stance the controller swapped to.
        old = "right" if int(log["stance"][min(k + low, time.size - 1)]) == 1 else "left"
        window = slice(k + low, min(k + high, time.size))
        total = force["left"][window] + force["right"][window]
        carrying = force[old][window] > 0.5 * np.maximum(total, 1e-9)
        run = longest = 0
        for flag in carrying:
            run = run + 1 if flag else 0
            longest = max(longest, run)
        if longest >= need:
            out.append(float(time[k]))
    return out


def _walk(arguments: tuple) -> dict:
    from exostab.experiments.lateral_push import fall_kind

    direction, push, variant, profile, gap_seed, steps, gait_name = arguments
    name = variant.partition("=")[0]
    pushes = (push,) if push is not None else ()
    result = walk_pushed(variant, pushes, profile, gap_seed, steps, log=True, gait_name=gait_name)
    fell = bool(result.fell or result.steps_walked < steps)
    start = push.start if push is not None else 0.0
    margins = touchdown_margins(result.log, profile, gap_seed, start, gait_name)
    return {
        "direction": direction,
        "variant": name,
        "impulse": push.impulse if push is not None else 0.0,
        "start": start,
        "fell": fell,
        "touchdowns": margins,
        "stalled": any(m < 0.0 for _, m in margins),
        "failed_handovers": failed_handovers(result.log, start),
        "end": float(result.log["time"][-1]),
        "fall_kind": fall_kind(result.fall_reason if result.fell else ("stopped short" if fell else "")),
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_push_plan_arguments(
        parser, pushes=48, push_seed=7, max_peak=400.0, directions="left,right,forward,backward"
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    directions = check_push_plan(parser, args)
    if not args.variant:
        parser.error("--variant: expected at least one NAME=ANKLE/HIPS[/key=value,...]")
    if args.workers < 1 or args.steps < 1:
        parser.error("--workers, --steps: expected >= 1")
    names = [check_variant(variant) for variant in args.variant]
    nominal = map_with_progress(
        _walk,
        [("none", None, v, args.profile, args.gap_seed, args.steps, args.gait) for v in args.variant],
        args.workers,
    )
    walks = map_with_progress(_walk, push_jobs(args, directions, args.variant), args.workers)
    margins = gait_margins(gait_name=args.gait)
    print(
        f"profile {args.profile}, gait {args.gait}, push seed {args.push_seed}, {args.pushes} pushes per "
        f"direction up to "
        f"{args.max_peak:g} N; COP window heel edge {1000 * margins['heel']:+.0f} mm, lambda "
        f"{margins['lambda']:.2f} 1/s; a stall: a touchdown after the push with xi - h < 0"
    )
    print(
        "| variant | unpushed: smallest xi - h [mm] | direction | fell: after a stall / without | "
        "walked on: after a stall / without | first stall to the fall, median [s] | "
        "falls without a stall, by kind | failed hand-overs: unpushed; falls / walked on with one |"
    )
    print("|---|---|---|---|---|---|---|---|")
    rows = []
    for name, unpushed in zip(names, nominal, strict=True):
        smallest = min((m for _, m in unpushed["touchdowns"]), default=math.nan)
        for direction in directions:
            group = [w for w in walks if w["variant"] == name and w["direction"] == direction]
            count = {
                (fell, stalled): sum(1 for w in group if w["fell"] == fell and w["stalled"] == stalled)
                for fell in (True, False)
                for stalled in (True, False)
            }
            leads = [
                w["end"] - next(t for t, m in w["touchdowns"] if m < 0.0)
                for w in group
                if w["fell"] and w["stalled"]
            ]
            lead = float(np.median(leads)) if leads else math.nan
            clear = [w["fall_kind"] for w in group if w["fell"] and not w["stalled"]]
            clear_kinds = {kind: clear.count(kind) for kind in sorted(set(clear))}
            handover = {
                fell: sum(1 for w in group if w["fell"] == fell and w["failed_handovers"])
                for fell in (True, False)
            }
            # JSON has no NaN: a missing value is null.
            row = {
                "variant": name,
                "direction": direction,
                "unpushed_smallest_margin": smallest if math.isfinite(smallest) else None,
                "lead": lead if math.isfinite(lead) else None,
                "fell_clear_kinds": clear_kinds,
                "unpushed_failed_handovers": len(unpushed["failed_handovers"]),
                "fell_failed_handover": handover[True],
                "walked_failed_handover": handover[False],
            }
            for (fell, stalled), n in count.items():
                row[f"{'fell' if fell else 'walked'}_{'stalled' if stalled else 'clear'}"] = n
            rows.append(row)
            print(
                f"| {name} | {1000 * smallest:+.0f}{' (fell)' if unpushed['fell'] else ''} | {direction} | "
                f"{count[True, True]} / {count[True, False]} | "
                f"{count[False, True]} / {count[False, False]} | {lead:.2f} | "
                f"{', '.join(f'{k} {n}' for k, n in clear_kinds.items()) or '-'} | "
                f"{len(unpushed['failed_handovers'])}; {handover[True]} / {handover[False]} |"
            )
    output = {"plan": push_header(args), "rows": rows, "walks": walks}
    if args.json:
        print(json.dumps(output))
    return output


if __name__ == "__main__":
    main(sys.argv[1:])
