"""Probes of stepping and hip laws that are not in the controller, on pushed walks (issue 11).

    python benchmarks/step_probes.py --probe hold|double_support|handover|torso_swing|torso_roll
        [--pushes 48] [--push-seed 7] [--max-peak 400] [--directions left,right]
        [--profile ideal] [--gait paper] [--steps 10] --variant NAME=ANKLE/HIPS[/key=value,...]...
        [--workers 2] [--resamples 1000] [--json]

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
- ``double_support``: the foot that was standing stays on the ground after a touchdown while the
  body cannot get onto the new foot, and lifts once it can: a double-support hold. While the
  estimated capture point along the walking axis (the placement's COM estimate, ξ = x + v/λ) is
  behind the COP window's heel edge (:data:`HEEL_EDGE`) and τ < :data:`DOUBLE_SUPPORT_TAU_MAX`,
  the swing leg's own clock τ_s runs back to 0 (:data:`DOUBLE_SUPPORT_RETRACE` times the step's),
  and at τ_s = 0 the swing-leg IK keeps the rear sole where it stood in the stance sole's frame;
  released, τ_s reaches 1 with the step's τ, and the swing sole follows the gait's own path
  relative to the stance sole at τ_s (where it stood fading into that path over τ_s ∈ [0,
  ramp], the placement's ramp), with the placement's offset on top as shipped. Why:
  ``touchdown_vault.py`` found that most sagittal falls come after a touchdown with ξ behind
  the heel edge (a *stall*), and the shipped swing lifts the only foot behind the body at that
  moment. Needs ``phase_lock``.
- ``handover``: the same hold, while the foot that was standing carries more than half of both
  feet's summed load-cell Fz (before τ = :data:`DOUBLE_SUPPORT_TAU_MAX`). Why:
  ``touchdown_vault.py``'s failed hand-overs, touchdowns after which the foot that was standing
  went on carrying the body while the controller, swapped by the impact detector, lifted it as
  the swing leg; each was a walk's last touchdown before its fall. The impact detector is not
  changed: the legs are swapped as before, only the lift-off waits. Needs ``phase_lock``.
- ``torso_swing``: a hip strategy, proportional: the torso tilted over the stance leg towards the
  capture point's error beyond :data:`TORSO_BAND` (pushed back, pitched back; pushed left, rolled
  left), :data:`TORSO_GAINS` per metre up to :data:`TORSO_MAX`, through both hips (the pelvis
  turns over the stance leg; the swing leg keeps its attitude in the world) and the desired
  pelvis orientation (so the stance ankle's pelvis loop does not undo it). The error is the
  placement's COM estimate against the gait's, ξ − ξ*. Why: ``hip_strategy.py`` measured that
  an added frontal stance-hip torque reaches the ground force in full, which a tilt
  accelerating towards the push turns into a force against it. Needs ``foot_placement``.
- ``torso_roll``: the same tilt in roll only, as a swing: once the across error leaves the band,
  out to :data:`TORSO_MAX` along a smoothstep, held, and back slowly (:data:`ROLL_SWING`).

The lateral-timing probe of the twenty-fourth session is built in since: the phase lock's
``phase_lock_lateral_gain`` (:mod:`exostab.control.phase_lock`), compiled, so
``push_variants.py`` runs it.

The pushes are those of ``benchmarks/push_variants.py`` (the same plan). Prints the probed
variants' table as ``push_variants.py`` does (ratios to the first of them); with ``--json`` the
last line is one JSON object in ``push_variants.py --json``'s form, so ``push_variants.py --from-json`` and
``push_timing.py --from-json`` summarise it, merged with a ``push_variants.py --json`` run of the
same pushes (e.g. the ankle controller and the variants without the probe): give both files to
``--from-json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np
from hip_stabilization import check_variant, parse_variant
from push_variants import (
    add_push_plan_arguments,
    add_summary_arguments,
    check_push_plan,
    check_summary,
    map_with_progress,
    push_header,
    push_jobs,
    summarise,
)

from exostab.experiments.lateral_push import PushTrial, push_trial
from exostab.model.side import SIDES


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


DOUBLE_SUPPORT_TAU_MAX = 0.4
"""The double-support hold's last τ [-]: past it the swing runs whatever the capture point says."""
DOUBLE_SUPPORT_RETRACE = 4.0
"""How much faster than the step's clock the held swing retraces towards the ground [-]."""
DOUBLE_SUPPORT_HYSTERESIS = 0.02
"""How far [m] the capture point must fall below the heel edge again before a released swing
is held again (once the rear foot is held, the estimated COM velocity swings by 0.1–0.3 m/s
within 50 ms: docs/control.md, "A double-support hold after a stall, probed")."""
HEEL_EDGE = -0.110
"""The COP window's heel edge along the walking axis [m] from the sole centre (α = 0.80 of the
paper gait's sole, ``push_trace.py``'s header; the sole's 8° toe-out is neglected). Another
``--gait`` may shrink the sole by another α: ``push_trace.py --gait G`` prints its edge."""


def double_support_hold(controller):
    """Patch the reference ``controller``'s swing leg with the double-support hold (module doc):
    held while the estimated capture point is behind the heel edge. Returns it."""

    def behind_the_heel(self, reading, com, held, holding):
        capture = float(com.position[0] + com.velocity[0] / self.placement.gains.lam)
        # A released swing is held again only once ξ is back a hysteresis behind the edge.
        return capture < HEEL_EDGE - (DOUBLE_SUPPORT_HYSTERESIS if held and not holding else 0.0)

    return _swing_hold(controller, "the double-support hold", behind_the_heel)


def handover_hold(controller):
    """Patch the reference ``controller``'s swing leg with the hand-over hold (module doc): held
    while the foot that was standing carries more than half of both feet's summed Fz. Returns
    it."""

    def carrying(self, reading, com, held, holding):
        old = float(reading.load_cells[self.swing][:, 2].sum())
        new = float(reading.load_cells[self.stance][:, 2].sum())
        return old > 0.5 * max(old + new, 1e-9)

    return _swing_hold(controller, "the hand-over hold", carrying)


def _swing_hold(controller, what: str, hold_when):
    """The swing-leg patch of :func:`double_support_hold` and :func:`handover_hold`:
    ``hold_when(controller, reading, com_state, held, holding)`` says whether to hold now, before
    :data:`DOUBLE_SUPPORT_TAU_MAX` of a step after the first."""
    import types

    from exostab.control.fixed_order import apply3, times3
    from exostab.control.foot_placement import smoothstep

    if controller.placement is None:
        raise SystemExit(f"--variant: {what} needs hips with foot_placement (it patches it)")
    if controller.phase_lock is None:
        # The patch writes the swing leg's desired velocities in place, which is safe only on the
        # phase lock's scaled copy (without it they are the trajectory's own array).
        raise SystemExit(f"--variant: {what} needs hips with phase_lock")
    state = {"steps": None, "held": False, "holding": False}

    def patched(self, reading, phase, q_desired, v_desired):
        placement, legs = self.placement, self._legs
        swing_joints = self._leg_joints[self.swing]
        if self.steps != state["steps"]:
            # A new step: where the rear sole is in the stance sole frame (both feet down), and
            # how far that is from where the gait's τ = 0 puts it.
            stance_pose = legs[self.stance].pose(reading.joint_positions)
            swing_pose = legs[self.swing].pose(reading.joint_positions)
            rear = stance_pose.rotation_foot.T @ (swing_pose.sole - stance_pose.sole)
            q0 = self.trajectory.setpoint(self.stance, 0.0).joint_positions
            gait_stance, gait_swing = legs[self.stance].pose(q0), legs[self.swing].pose(q0)
            gait_rear = gait_stance.rotation_foot.T @ (gait_swing.sole - gait_stance.sole)
            state.update(steps=self.steps, mismatch=rear - gait_rear, held=False, holding=False)
            state.update(tau_swing=0.0, tau_last=0.0)
        # The COM estimate as the shipped placement takes it, except that a held swing leg is
        # taken as measured (it is on the ground, not where the gait puts it).
        joints, rates = reading.joint_positions.copy(), reading.joint_velocities.copy()
        if not state["held"]:
            joints[swing_joints], rates[swing_joints] = q_desired[swing_joints], v_desired[swing_joints]
        imu = reading.imus["pelvis_imu"]
        com = self.com_estimator.update(reading.time, joints, imu.quat, self.stance, rates, imu.gyro)
        error = placement.error(self.stance, phase, com.position, com.velocity, self._landing_shift)
        self._outward_error = float(-error[1] if self.stance == "left" else error[1])
        offset = placement.clip(self.stance, error)
        self.placement_offset = offset
        q = q_desired.copy()
        q[self.leg_ik[self.stance].indices] += placement.stance_weight(phase) * self._stance_offset
        tau = min(max(phase, 0.0), 1.0)
        d_tau = max(tau - state["tau_last"], 0.0)
        state["tau_last"] = tau
        holding = (
            self.steps > 0
            and tau < DOUBLE_SUPPORT_TAU_MAX
            and hold_when(self, reading, com, state["held"], state["holding"])
        )
        state["holding"] = holding
        if holding:
            state["held"] = True
            state["tau_swing"] = max(state["tau_swing"] - DOUBLE_SUPPORT_RETRACE * max(d_tau, 1e-3), 0.0)
        elif tau < 1.0:
            # Released: the swing's own clock reaches 1 with the step's.
            state["tau_swing"] += (1.0 - state["tau_swing"]) / (1.0 - tau + d_tau) * d_tau
        else:
            state["tau_swing"] = 1.0
        weight = placement.swing_weight(phase)
        if not state["held"] and weight <= 0.0:
            self._swing_offset = np.zeros(5)
            return q, True
        tau_swing = min(state["tau_swing"], 1.0) if state["held"] else phase
        # The gait at the swing's own τ_s (held steps only; else the step's own targets).
        swing_setpoint = self.trajectory.setpoint(self.stance, tau_swing) if state["held"] else None
        q_swing = q_desired if swing_setpoint is None else swing_setpoint.joint_positions
        # The swing sole where the gait puts it at tau_swing relative to the stance sole (plus the
        # fading landing mismatch), expressed at the stance leg's posture at τ.
        stance_pose = legs[self.stance].pose(q_desired)
        gait_stance, gait_swing = legs[self.stance].pose(q_swing), legs[self.swing].pose(q_swing)
        relative = gait_stance.rotation_foot.T @ (gait_swing.sole - gait_stance.sole)
        if state["held"]:
            relative = relative + state["mismatch"] * (1.0 - smoothstep(tau_swing / placement.ramp))
        shift = apply3(
            times3(stance_pose.rotation_foot, self._walking_in_sole[self.stance]),
            np.array([weight * offset[0], weight * offset[1], 0.0]),
        )
        up_in_pelvis = stance_pose.rotation_foot[:, 2]
        swing_in_stance = gait_stance.rotation_foot.T @ gait_swing.rotation_foot
        target_up = (swing_in_stance.T @ np.array([0.0, 0.0, 1.0]))[:2]
        swing_ik = self.leg_ik[self.swing]
        result = swing_ik.solve(
            q_desired,
            stance_pose.sole + stance_pose.rotation_foot @ relative + shift,
            up_in_pelvis,
            target_up,
            start=q_desired[swing_ik.indices] + self._swing_offset,
        )
        self._swing_offset = result.joint_positions[swing_ik.indices] - q_desired[swing_ik.indices]
        q[swing_ik.indices] = result.joint_positions[swing_ik.indices]
        if state["held"]:
            # The swing leg's desired velocities: the gait's at tau_swing on its own clock.
            scale = 0.0 if holding else (1.0 - tau_swing) / max(1.0 - tau, 1e-3)
            v_desired[swing_ik.indices] = swing_setpoint.joint_velocities[swing_ik.indices] * scale
        return q, result.converged

    controller._place_swing_foot = types.MethodType(patched, controller)
    controller._place_swing_foot_state = state  # read by the tests
    return controller


TORSO_GAINS = (2.0, 2.0)
"""[rad/m] (roll, pitch) torso tilt per metre of capture-point error beyond :data:`TORSO_BAND`
(``torso_swing``; chosen before any walk: 0.2 rad for the ≈ 10 cm a 2× backward push moves ξ)."""
TORSO_BAND = 0.03
"""[m] capture-point error the torso probes ignore (the sagittal step's band in Pw)."""
TORSO_MAX = 0.2
"""[rad] largest torso tilt the probes ask for, per axis."""
TORSO_RAMP = 0.05
"""[s] after a leg swap over which the new stance hip takes the tilt over (its old stance hip
drops it at the swap)."""
ROLL_SWING = (0.25, 0.3, 1.0)
"""[s] ``torso_roll``'s swing: out to :data:`TORSO_MAX` (a smoothstep: accelerated, then
stopped), held, and back (slowly, so that the return gives back little)."""


def torso_swing(controller):
    """Patch the reference ``controller`` with a proportional hip strategy (module doc): the
    torso tilted over the stance leg towards the capture point's error, per axis."""

    def law(error, time, state):
        roll = float(np.clip(-TORSO_GAINS[0] * error[1], -TORSO_MAX, TORSO_MAX))
        pitch = float(np.clip(TORSO_GAINS[1] * error[0], -TORSO_MAX, TORSO_MAX))
        return roll, pitch

    return _torso_tilt(controller, law)


def torso_roll(controller):
    """Patch the reference ``controller`` with a frontal torso swing (module doc): once the
    capture point's error across leaves :data:`TORSO_BAND`, the torso rolls towards it by
    :data:`TORSO_MAX` along :data:`ROLL_SWING`'s profile, and back."""
    from exostab.control.foot_placement import smoothstep

    out, hold, back = ROLL_SWING

    def law(error, time, state):
        start = state.get("roll_start")
        if start is None and error[1] != 0.0:
            state["roll_start"], state["roll_sign"] = time, -float(np.sign(error[1]))
            start = time
        if start is None:
            return 0.0, 0.0
        t = time - start
        if t < out + hold:
            size = smoothstep(t / out)
        elif t < out + hold + back:
            size = 1.0 - smoothstep((t - out - hold) / back)
        else:
            state["roll_start"] = None
            size = 0.0
        return state["roll_sign"] * TORSO_MAX * size, 0.0

    return _torso_tilt(controller, law)


def _torso_tilt(controller, law):
    """The setpoint patch of the torso probes: ``law(error, time, state)`` → (roll, pitch) [rad]
    of the torso over the stance leg, from the capture point's error (along, across) [m] beyond
    :data:`TORSO_BAND` (the placement's COM estimate against the gait's, at the last tick)."""
    placement = controller.placement
    if placement is None:
        raise SystemExit("--variant: the torso probes need hips with foot_placement (its COM estimate)")
    trajectory, hips = controller.trajectory, controller.hips
    lam = placement.gains.lam
    state: dict = {"com": None, "tilt": np.zeros(2), "time": 0.0}
    update = controller.com_estimator.update

    def recorded_update(time, joints, quat, stance, *args, **kwargs):
        state["com"], state["com_stance"] = update(time, joints, quat, stance, *args, **kwargs), stance
        return state["com"]

    setpoint = trajectory.setpoint

    def tilted_setpoint(stance, tau, **kwargs):
        point = setpoint(stance, tau, **kwargs)
        com = state["com"]
        if com is None or stance != controller.stance:
            return point
        if state["com_stance"] == stance:
            reference_position, reference_velocity = placement.reference.at(stance, min(max(tau, 0.0), 1.0))
            error = (com.position[:2] - reference_position[:2]) + (
                com.velocity[:2] - reference_velocity[:2]
            ) / lam
            error = np.sign(error) * np.maximum(np.abs(error) - TORSO_BAND, 0.0)
        else:
            # The tick of a leg swap: the estimate is still over the old stance sole.
            error = np.zeros(2)
        roll, pitch = law(error, state["time"], state)
        # A swap hands the tilt to the new stance hip, over TORSO_RAMP.
        ramp = min(max((state["time"] - controller.switch_time) / TORSO_RAMP, 0.0), 1.0)
        roll, pitch = ramp * roll, ramp * pitch
        state["tilt"] = np.array([roll, pitch])
        joints = point.joint_positions.copy()
        for axis, tilt in ((0, roll), (1, pitch)):
            # Both legs turn by −θ in the pelvis: the pelvis turns by +θ over the stance leg, and
            # the swing leg (and the placement's sole target, taken at these joints) keeps its
            # attitude in the world.
            for side in SIDES:
                index, rate = hips._index[side][axis], hips._rate[side][axis]
                low, high = hips._range[index]
                joints[index] = min(max(joints[index] - tilt / rate, low), high)
        pelvis = np.asarray(point.pelvis_rpy, dtype=float) + np.array([roll, pitch, 0.0])
        return dataclasses.replace(point, joint_positions=joints, pelvis_rpy=pelvis)

    step = controller.step

    def timed_step(reading, dt=None):
        state["time"] = reading.time
        return step(reading, dt)

    controller.com_estimator.update = recorded_update
    trajectory.setpoint = tilted_setpoint
    controller.step = timed_step
    controller._torso_state = state  # read by the tests
    return controller


PROBES = {
    "hold": hold_landing_offset,
    "double_support": double_support_hold,
    "handover": handover_hold,
    "torso_swing": torso_swing,
    "torso_roll": torso_roll,
}
"""Each probe's patch: a function of the reference controller that returns it patched."""


def walk_job(arguments: tuple) -> PushTrial:
    """One pushed walk of a variant with the probe (its name gets ``+PROBE``)."""
    from exostab.control.controller import ControllerConfig

    direction, push, variant, profile, gap_seed, steps, gait, probe = arguments
    name, ankle, hips, overrides = parse_variant(variant)
    config = ControllerConfig.from_components(ankle, hips, **overrides)
    wrap = PROBES[probe]
    return push_trial(
        direction, f"{name}+{probe}", config, push, profile, gap_seed, steps, wrap_controller=wrap, gait=gait
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--probe", choices=tuple(PROBES), required=True)
    add_push_plan_arguments(parser, pushes=48, push_seed=7, max_peak=400.0, directions="left,right")
    add_summary_arguments(parser)
    args = parser.parse_args(argv)
    check_summary(parser, args)
    if not args.variant:
        parser.error("--variant: expected at least one NAME=ANKLE/HIPS[/key=value,...] with foot_placement")
    directions = check_push_plan(parser, args)
    names = [check_variant(variant) for variant in args.variant]
    trials = map_with_progress(walk_job, push_jobs(args, directions, args.variant, args.probe), args.workers)
    probed = [f"{name}+{args.probe}" for name in names]
    return summarise(push_header(args), directions, probed, trials, args.resamples, args.json)


if __name__ == "__main__":
    sys.exit(main())
