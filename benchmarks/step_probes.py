"""Probes of stepping laws that are not in the controller, on pushed walks (issue 11).

    python benchmarks/step_probes.py --probe hold
        [--pushes 48] [--push-seed 7] [--max-peak 400] [--directions left,right]
        [--profile ideal] [--steps 10] --variant NAME=ANKLE/HIPS[/key=value,...]... [--workers 2]

Each probe patches the readable reference controller from outside, through
``simulate_walk(wrap_controller=…)``, so a law can be measured before it is built in (the
compiled kernel cannot be patched). Every variant needs ``foot_placement``; its name gets
``+PROBE``. The reference controller runs ≈ 15 s a walk (2 workers: ≈ 25 min for 192 walks).

- ``hold``: the landed leg holds its landing offset over its whole stance and fades it out over
  its next swing (``smoothstep(τ / ramp)``, in joint space), instead of fading it over
  τ ∈ [0, ramp] of the stance. Why: ``benchmarks/step_to_step.py`` found that a landing moves the
  next step's COM state 20–30× less than the H-LIP says, and the shipped fade carries the body to
  its nominal place over the new foot; this asks whether a body left where the push sent it,
  relative to the new foot, catches more pushes.

The lateral-timing probe of the twenty-fourth session is built in since: the phase lock's
``phase_lock_lateral_gain`` (:mod:`exostab.control.phase_lock`), compiled, so
``push_variants.py`` runs it.

The pushes are those of ``benchmarks/push_variants.py`` (the same plan). The last line is one
JSON object in ``push_variants.py --json``'s form, so ``push_variants.py --from-json`` and
``push_timing.py --from-json`` summarise it, merged with a ``push_variants.py --json`` run of the
same pushes (e.g. the ankle controller and the variants without the probe): give both files to
``--from-json``.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from hip_stabilization import check_variant, parse_variant
from push_variants import add_push_plan_arguments, check_push_plan, map_with_progress, push_header, push_jobs

from exostab.experiments.lateral_push import push_trial


def hold_landing_offset(controller):
    """Patch the reference ``controller``'s placement (module doc) and return it."""
    from exostab.control.foot_placement import smoothstep

    placement = controller.placement
    if placement is None:
        raise SystemExit("--variant: the hold needs hips with foot_placement (the probe patches it)")
    placement.stance_weight = lambda tau: 1.0
    placement.stance_weight_rate = lambda tau: 0.0
    place_swing_foot = controller._place_swing_foot
    state = {"steps": controller.steps, "held": np.zeros(5), "fading": np.zeros(5)}

    def patched(reading, phase, q_desired, v_desired):
        if controller.steps != state["steps"]:
            # The leg that was standing is now swinging: it fades what it held.
            state["steps"], state["fading"] = controller.steps, state["held"].copy()
        q, converged = place_swing_foot(reading, phase, q_desired, v_desired)
        state["held"] = controller._stance_offset.copy()
        swing = controller.leg_ik[controller.swing].indices
        q[swing] += (1.0 - smoothstep(phase / placement.ramp)) * state["fading"]
        return q, converged

    controller._place_swing_foot = patched
    return controller


PROBES = {"hold": hold_landing_offset}
"""Each probe's patch: a function of the reference controller that returns it patched."""


def walk_job(arguments: tuple) -> dict:
    """One pushed walk of a variant with the probe → its trial as push_variants.py writes it."""
    from exostab.control.controller import ControllerConfig

    direction, push, variant, profile, gap_seed, steps, probe = arguments
    name, ankle, hips, overrides = parse_variant(variant)
    config = ControllerConfig.from_components(ankle, hips, **overrides)
    wrap = PROBES[probe]
    trial = push_trial(
        direction, f"{name}+{probe}", config, push, profile, gap_seed, steps, wrap_controller=wrap
    )
    return {
        key: getattr(trial, key)
        for key in ("variant", "direction", "impulse", "start", "fell", "fall_reason")
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--probe", choices=tuple(PROBES), required=True)
    add_push_plan_arguments(parser, pushes=48, push_seed=7, max_peak=400.0, directions="left,right")
    args = parser.parse_args(argv)
    if not args.variant:
        parser.error("--variant: expected at least one NAME=ANKLE/HIPS[/key=value,...] with foot_placement")
    directions = check_push_plan(parser, args)
    names = [check_variant(variant) for variant in args.variant]
    trials = map_with_progress(walk_job, push_jobs(args, directions, args.variant, args.probe), args.workers)
    rows = [
        {
            "direction": direction,
            "variant": f"{name}+{args.probe}",
            "trials": [
                {key: t[key] for key in ("impulse", "start", "fell", "fall_reason")}
                for t in trials
                if t["direction"] == direction and t["variant"] == f"{name}+{args.probe}"
            ],
        }
        for direction in directions
        for name in names
    ]
    print(json.dumps(push_header(args) | {"rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
