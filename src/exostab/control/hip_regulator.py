"""Hip regulator on the pelvis orientation (issue 11, first part; the paper's future work:
"closing the loop on the pelvis roll through active control of the hips").

The pelvis IMU's roll (and pitch) error against the gait's desired pelvis orientation,
``e = desired − measured`` (Z-Y-X angles, so both are relative to the pelvis heading), shifts
the frontal (and sagittal) hip joint targets of both legs:

- stance leg: with its foot on the ground, the pelvis turns opposite to the leg's rotation in
  the pelvis frame, so the stance hip rotates the leg by ``−k e`` (the pelvis then turns by
  ``+k e``, toward the desired orientation);
- swing leg: the leg's world orientation is the pelvis's plus its own in the pelvis, so the swing
  hip rotates it by ``+k e``, keeping the swing leg (and where it lands) where the gait put it in
  the world while the pelvis is off.

The leg rotation a hip joint produces about the pelvis x (roll) or y (pitch) axis is its axis's
component on that axis at the gait's posture; ``∂(leg angle)/∂q`` is computed from the model by
forward kinematics at construction (:class:`HipRegulator`), so signs and left/right mirroring
come from the description, not from conventions typed in here.

Blending over the step phase τ: the stance hip's correction is weighted by τ, the swing hip's by
``1 − τ``; so each hip's correction fades out before its leg changes role at the impact and the
joint targets stay continuous across the leg swap. Targets are clipped to the joint ranges.

Gains: ``roll_gain`` 0.15 and ``pitch_gain`` 0.1 rad of hip per rad of pelvis error, the values of
the AMBER lab's ATALANTE MuJoCo environment (prior art named in issue 11; not tuned here).

The swing level (``swing_level``, ``level_gains``): the regulator's swing term fades out before
the landing, which is when a pelvis error matters most to the swing foot: a pelvis rolled by 6°
towards the stance side lifts the swing sole by ≈ 3 cm at the step's end (the soles sit
≈ 0.29 m apart), the foot lands late and the robot tips over (most `hardware` falls on the
tiles, docs/control.md). The level term turns the swing hip by ``+g e`` (the leg's world roll
kept at the gait's, as above), ramped in over τ ∈ [0, ``level_ramp``] and held to the landing;
the leg that landed keeps the offset it had and fades it out over τ ∈ [0, ``level_fade``] of
its stance, so the targets stay continuous across the swap. It adds to the regulator's terms
when those are on, before the same clip.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from exostab.control.foot_placement import smoothstep
from exostab.control.gait_references import LegRotations
from exostab.control.selection import select_components
from exostab.errors import ConfigError
from exostab.model.description import ExoDescription
from exostab.model.rotations import rpy_from_rotation
from exostab.model.side import SIDES

HIP_COMPONENTS = (
    "hip_roll",
    "hip_pitch",
    "foot_placement",
    "posture_trim",
    "feedforward",
    "swing_reach",
    "standing_calibration",
    "calibration_shift",
    "phase_lock",
    "heading",
    "swing_level",
    "swing_flat",
    "forward_lean",
)
"""Switchable parts of the stabilization beyond the paper's ankle controller (``--hips``): the
hip regulator on the pelvis roll and pitch (this module), the H-LIP foot placement
(:mod:`exostab.control.foot_placement`), the posture trim from the load cells' COP
(:mod:`exostab.control.posture_trim`), the gait's torques as feedforward
(:mod:`exostab.control.feedforward`) and the swing leg's reach for a floor lower than planned
past the step's end (:meth:`exostab.control.trajectory.GaitTrajectory.setpoint`); and a standing
calibration of the IMU biases and the COM before the walk
(:mod:`exostab.control.standing_calibration`; the walk runner stands the robot and measures),
and, with it, stepping under the measured lateral COM offset (``calibration_shift``: both legs
turned through the hips, :meth:`HipRegulator.correction`'s ``leg_roll``); and the step's phase
clock locked to the COM's progress over the stance foot (``phase_lock``,
:mod:`exostab.control.phase_lock`); and the heading loop through the hip yaw joints
(``heading``, :mod:`exostab.control.heading`); and the swing leg held at its world attitude
until it lands (``swing_level``, :class:`HipRegulator`'s ``level_gains``); and the swing foot
flattened before the landing (``swing_flat``,
:func:`exostab.control.controller.swing_flat_weight`); and the body leaned forward over a COM
that the standing calibration measured behind the gait's (``forward_lean``, one-sided:
:class:`~exostab.control.controller.ControllerConfig`)."""
HIPS_ON = ("hip_roll", "hip_pitch")
"""What ``--hips on`` selects: the hip regulator. The foot placement is chosen by name only: on
the ``hardware`` profile it walked fewer steps than the ankle controller alone on 30 of 50
held-out seeds (``python benchmarks/hip_stabilization.py --profile hardware --seeds 100:150
--steps 100``, see docs/control.md)."""
STANDING_COMPONENTS = ("standing_calibration", "calibration_shift", "forward_lean")
"""The components that act on a still stand before the walk (the walk runner stands the robot);
a replay of recorded readings has no stand to give them."""
_USES_OF_THE_CALIBRATION = {"calibration_shift": "steps under", "forward_lean": "leans by"}
"""The :data:`STANDING_COMPONENTS` that use what ``standing_calibration`` measures, and how."""
_DERIVATIVE_STEP = 1e-6
"""[rad] finite-difference step for ∂(leg angle)/∂q."""


def every_walking_component(*left_out: str) -> str:
    """Every :data:`HIP_COMPONENTS` but :data:`STANDING_COMPONENTS` and ``left_out``, as a
    ``--hips`` comma list (what the equivalence tests and benchmarks call "every hip component")."""
    excluded = (*STANDING_COMPONENTS, *left_out)
    return ",".join(component for component in HIP_COMPONENTS if component not in excluded)


def parse_hip_components(components: str) -> dict[str, bool]:
    """'on' (:data:`HIPS_ON`), 'off' (none) or a comma list of :data:`HIP_COMPONENTS` →
    {name: chosen}."""
    chosen = select_components(components, HIP_COMPONENTS, "hips", on=HIPS_ON)
    if "standing_calibration" not in chosen:
        for name, use in _USES_OF_THE_CALIBRATION.items():
            if name in chosen:
                raise ConfigError(
                    f"hips: {name} needs standing_calibration (it {use} the COM offset the "
                    "standing calibration measures)"
                )
    return {name: name in chosen for name in HIP_COMPONENTS}


def canonical_hips(components: str) -> str:
    """The selection in canonical form: 'on', 'off' or the chosen names in
    :data:`HIP_COMPONENTS` order."""
    chosen = [name for name, on in parse_hip_components(components).items() if on]
    if tuple(chosen) == HIPS_ON:
        return "on"
    return ",".join(chosen) or "off"


def hip_height_above_soles(description: ExoDescription) -> float:
    """[m] The frontal hip joints' mean height above their soles at zero joint angles (the
    lever of a leg turn about the pelvis x axis: the sole moves sideways by it times the turn)."""
    # The joints sit at their bodies' origins; the soles are standing_height() below the root.
    hips = [
        description.transform_body_to_root_at_zero(body.name)[2, 3]
        for body in description.bodies
        if body.joint is not None and body.joint.name in {f"{side.prefix}FrontalHipJoint" for side in SIDES}
    ]
    return description.standing_height() + float(np.mean(hips))


@dataclass(frozen=True)
class HipCorrection:
    """Joint indices and the target offsets [rad] to add to them."""

    indices: tuple[int, ...]
    offsets: tuple[float, ...]


class HipRegulator:
    """Hip target corrections from the pelvis orientation error, for one model.

    roll, pitch: which corrections are on; roll_gain, pitch_gain [rad/rad]; reference_joints:
    the posture at which ∂(leg angle)/∂q is evaluated (default: all joints at 0); level: the swing
    level on (module docstring), level_gains (roll, pitch) [rad/rad], level_ramp and level_fade
    [τ]. The swing level has state: :meth:`reset` at a walk's start, :meth:`end_step` at each
    impact (the controller calls both).
    """

    def __init__(
        self,
        description: ExoDescription,
        roll: bool = True,
        pitch: bool = True,
        roll_gain: float = 0.15,
        pitch_gain: float = 0.1,
        reference_joints: np.ndarray | None = None,
        level: bool = False,
        level_gains: tuple[float, float] = (0.5, 0.0),
        level_ramp: float = 0.3,
        level_fade: float = 0.2,
    ) -> None:
        if roll_gain < 0 or pitch_gain < 0:
            raise ConfigError(f"hips: gains must be non-negative, got roll {roll_gain}, pitch {pitch_gain}")
        if len(level_gains) != 2 or not all(0.0 <= g <= 2.0 for g in level_gains):
            raise ConfigError(f"swing_level_gain: expected (roll, pitch) in [0, 2], got {tuple(level_gains)}")
        for name, value in (("swing_level_ramp", level_ramp), ("swing_level_fade", level_fade)):
            if not 0.0 < value <= 1.0:
                raise ConfigError(f"{name}: expected a step phase in (0, 1], got {value}")
        self.roll, self.pitch = roll, pitch
        self.gains = (roll_gain, pitch_gain)
        self.level = level
        self.level_gains = (float(level_gains[0]), float(level_gains[1]))
        self.level_ramp, self.level_fade = float(level_ramp), float(level_fade)
        self.reset()
        names = description.joint_names
        q0 = np.zeros(len(names)) if reference_joints is None else np.asarray(reference_joints, dtype=float)
        legs = LegRotations(description)
        self._index: dict[str, tuple[int, int]] = {}
        self._rate: dict[str, tuple[float, float]] = {}
        self._range: dict[int, tuple[float, float]] = {}
        for side in SIDES:
            frontal = names.index(f"{side.prefix}FrontalHipJoint")
            sagittal = names.index(f"{side.prefix}SagittalHipJoint")
            self._index[side] = (frontal, sagittal)
            rates = []
            for axis, index in ((0, frontal), (1, sagittal)):
                # Leg (foot frame) roll/pitch in the pelvis frame as the hip joint turns.
                plus, minus = q0.copy(), q0.copy()
                plus[index] += _DERIVATIVE_STEP
                minus[index] -= _DERIVATIVE_STEP
                angle_plus = rpy_from_rotation(legs.rotation_foot_in_pelvis(side, plus))[axis]
                angle_minus = rpy_from_rotation(legs.rotation_foot_in_pelvis(side, minus))[axis]
                rate = (angle_plus - angle_minus) / (2 * _DERIVATIVE_STEP)
                if abs(rate) < 0.1:
                    raise ConfigError(
                        f"hips: {names[index]} barely turns the leg about the pelvis "
                        f"{'xy'[axis]} axis (rate {rate:.3f}); the regulator needs it"
                    )
                rates.append(rate)
            self._rate[side] = (rates[0], rates[1])
            for index in (frontal, sagittal):
                self._range[index] = description.joints[index].range

    def reset(self) -> None:
        """Forget the swing level's offsets (a new walk)."""
        self._level_last = [0.0, 0.0]
        """[rad of leg] The swing level's roll and pitch terms at the last tick (swing leg)."""
        self._level_held = [0.0, 0.0]
        """[rad of leg] Those of the leg that landed last, which it fades out."""

    def end_step(self) -> None:
        """An impact: the swing leg landed with its level offsets; it keeps and fades them."""
        self._level_held, self._level_last = self._level_last, [0.0, 0.0]

    @property
    def enabled(self) -> bool:
        """Any correction is on."""
        return self.roll or self.pitch or self.level

    def correction(
        self, stance: str, phase: float, error_roll: float, error_pitch: float, leg_roll: float = 0.0
    ) -> HipCorrection:
        """Offsets for the four hip joints at step phase τ = ``phase`` given the pelvis errors
        (desired − measured, [rad]); ``leg_roll`` [rad] turns both legs about the pelvis x axis
        besides (+: the soles towards +y; the standing calibration's shift), whether the roll
        regulator is on or not. With the swing level on, it records the swing leg's level terms
        (which :meth:`end_step` hands to the landed leg): call it once per tick."""
        weight_stance = min(max(phase, 0.0), 1.0)
        indices, offsets = [], []
        for side in SIDES:
            is_stance = side == stance
            # Stance: leg turns by −k e (the pelvis by +k e); swing: leg by +k e.
            sign = -1.0 if is_stance else 1.0
            weight = weight_stance if is_stance else 1.0 - weight_stance
            for axis, on, gain, error in (
                (0, self.roll, self.gains[0], error_roll),
                (1, self.pitch, self.gains[1], error_pitch),
            ):
                index, rate = self._index[side][axis], self._rate[side][axis]
                shift = leg_roll if axis == 0 else 0.0
                level = self.level and self.level_gains[axis] > 0.0
                if on or shift != 0.0 or level:
                    indices.append(index)
                    offset = sign * weight * gain * error / rate if on else 0.0
                    offset = offset + shift / rate
                    if level:
                        if is_stance:
                            fade = 1.0 - smoothstep(weight_stance / self.level_fade)
                            offset = offset + self._level_held[axis] * fade / rate
                        else:
                            term = (
                                smoothstep(weight_stance / self.level_ramp) * self.level_gains[axis] * error
                            )
                            self._level_last[axis] = term
                            offset = offset + term / rate
                    offsets.append(offset)
        return HipCorrection(tuple(indices), tuple(offsets))

    def apply(self, joint_targets: np.ndarray, correction: HipCorrection) -> np.ndarray:
        """``joint_targets`` [rad] with the correction added and clipped to the joint ranges."""
        targets = joint_targets.copy()
        for index, offset in zip(correction.indices, correction.offsets, strict=True):
            low, high = self._range[index]
            targets[index] = min(max(targets[index] + offset, low), high)
        return targets
