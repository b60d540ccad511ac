"""Heading loop through the hip yaw (transverse) joints: walk straight on uneven ground
(issue 11).

Why: on the ``hardware`` profile's tiles the paper's controller turns. Over 100 steps of the
paper gait with calibration + shift + reach + phase lock, the walks that finished had turned by a
median 27° and ended a median 4.7 m to the side of their start, off the 1.2 m tiled strip
(``python benchmarks/terrain_diagnosis.py --seeds 150:200 --steps 100``; on ``hardware_flat``,
30 steps: 2.3°). The paper's hardware walked with an operator's corrections; nothing in its
controller holds the heading: the stance foot's yaw is whatever the landing left, and the gait's
hip yaw trajectory turns the pelvis relative to it.

The law, per step (Raibert-style step-to-step steering through the swing hip's yaw, as in the
heading control of 3D bipeds, e.g. Gong et al., "Feedback control of a Cassie bipedal robot:
walking, standing, and riding a Segway", ACC 2019, which turns Cassie by its swing hip yaw):

- every tick, the pelvis yaw error e = ψ − ψ*(τ) − ψ₀ [rad]: ψ from the pelvis IMU (mount
  removed), ψ*(τ) the gait's own pelvis yaw, ψ₀ their difference at the walk's first tick (the
  heading the walk started with is the one it keeps);
- at each impact, ē = the mean of e over the last two steps (a stride: the gait's yaw swings
  the other way on each stance, so one step's mean is biased by about ±0.5°), and the command
  c = clip(−k ē, ±c_max);
- the swing hip's yaw target moves by c·s(τ) (s the smoothstep), so the foot lands turned by
  −ē·k in the world; the leg that lands keeps its offset and fades it out, (1 − s(τ))·c, over
  its stance, which turns the pelvis onto the foot's heading. Targets are clipped to the joint
  ranges; the joint velocities are the gait's.

Gains: k = 0.25, c_max = 8°. Chosen on ``ideal`` seed 0 with a 5° heading step (k = 0.5
overshot, k = 1 oscillated by ±10–16° from step to step), in a throwaway script that applied
this law from outside the controller (not in the repository). What it does on ``hardware_long_floor``
(docs/control.md, "Off the tiles"): the walks stay on the tiles (22 → 2 of 50 left the strip
sideways over 100 steps), where they fall more often per step (2.6 → 5.0 %); k = 0.1 was tried
on a dev set and did not do better held out. Off by default.
"""

from __future__ import annotations

import math

import numpy as np

from exostab.control.foot_placement import smoothstep
from exostab.errors import ConfigError
from exostab.model.description import ExoDescription
from exostab.model.side import SIDES


class HeadingLoop:
    """The heading loop's state and law for one model: gain k [rad/rad], max_offset c_max [rad]."""

    def __init__(
        self, description: ExoDescription, gain: float = 0.25, max_offset: float = math.radians(8.0)
    ):
        if not gain >= 0:
            raise ConfigError(f"heading_gain: expected >= 0 [rad/rad], got {gain}")
        if not 0 <= max_offset <= math.radians(30.0):
            raise ConfigError(f"heading_max_offset: expected 0 to 0.52 rad (30 deg), got {max_offset}")
        self.gain, self.max_offset = float(gain), float(max_offset)
        names = description.joint_names
        self.index = {side: names.index(f"{side.prefix}TransverseHipJoint") for side in SIDES}
        self.range = {side: description.joints[self.index[side]].range for side in SIDES}
        self.reset()

    def reset(self) -> None:
        """Forget the walk: the next :meth:`update` sets the heading to keep."""
        self.reference: float | None = None
        self.error_sum, self.error_count = 0.0, 0
        self.step_means: list[float] = []
        self.command = 0.0
        """[rad] The swing hip's yaw offset at the end of this step."""
        self.held = 0.0
        """[rad] The stance hip's yaw offset at the start of this step (faded out over it)."""

    def end_step(self) -> None:
        """At an impact: the landed leg keeps its offset; the next step's command from the last
        stride's mean error."""
        self.held = self.command
        self.step_means.append(self.error_sum / max(self.error_count, 1))
        del self.step_means[:-2]
        self.error_sum, self.error_count = 0.0, 0
        if len(self.step_means) == 2:
            stride = 0.5 * (self.step_means[-1] + self.step_means[-2])
            self.command = min(max(-self.gain * stride, -self.max_offset), self.max_offset)

    def update(self, yaw: float, desired_yaw: float) -> float:
        """Accumulate this tick's error from the pelvis yaw and the gait's [rad]; returns it."""
        if self.reference is None:
            self.reference = yaw - desired_yaw
        error = math.remainder(yaw - desired_yaw - self.reference, math.tau)
        self.error_sum += error
        self.error_count += 1
        return error

    def apply(self, joint_targets: np.ndarray, stance: str, phase: float) -> np.ndarray:
        """``joint_targets`` [rad] with the swing and stance hip yaw offsets at τ = ``phase``,
        clipped to the joint ranges."""
        targets = joint_targets.copy()
        blend = smoothstep(phase)
        for side in SIDES:
            offset = self.held * (1.0 - blend) if side == stance else self.command * blend
            index = self.index[side]
            low, high = self.range[side]
            targets[index] = min(max(targets[index] + offset, low), high)
        return targets
