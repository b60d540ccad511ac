"""Hip regulator on the pelvis orientation (issue 11, part 1): signs from the kinematics,
phase blending, clipping, and the default-off controller unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from exostab.control.controller import AnkleCompensationController, ControllerConfig
from exostab.control.gait_references import LegRotations, pelvis_roll_pitch_on_flat_stance
from exostab.control.hip_regulator import HipRegulator, canonical_hips, parse_hip_components
from exostab.control.sensors import ImuReading, SensorReading
from exostab.control.trajectory import GaitTrajectory
from exostab.errors import ConfigError
from exostab.model.rotations import rpy_from_rotation


def test_components_parse():
    # 'on' is the hip regulator; the foot placement is chosen by name only.
    others = {
        "foot_placement": False,
        "posture_trim": False,
        "feedforward": False,
        "swing_reach": False,
        "standing_calibration": False,
        "calibration_shift": False,
        "phase_lock": False,
        "heading": False,
        "swing_level": False,
        "swing_flat": False,
        "forward_lean": False,
    }
    assert parse_hip_components("on") == {"hip_roll": True, "hip_pitch": True, **others}
    assert not any(parse_hip_components("off").values())
    assert parse_hip_components("hip_roll") == {"hip_roll": True, "hip_pitch": False, **others}
    assert canonical_hips("feedforward,posture_trim") == "posture_trim,feedforward"
    assert canonical_hips("swing_reach,feedforward") == "feedforward,swing_reach"
    assert canonical_hips("foot_placement, hip_roll") == "hip_roll,foot_placement"
    assert canonical_hips("hip_pitch, hip_roll") == "on"
    assert canonical_hips("hip_roll,hip_pitch,foot_placement") == "hip_roll,hip_pitch,foot_placement"
    with pytest.raises(ConfigError, match="hips: unknown component 'knee'"):
        parse_hip_components("hip_roll,knee")
    assert parse_hip_components("standing_calibration,calibration_shift")["calibration_shift"]
    with pytest.raises(ConfigError, match="calibration_shift needs standing_calibration"):
        parse_hip_components("swing_reach,calibration_shift")
    assert parse_hip_components("standing_calibration,forward_lean")["forward_lean"]
    with pytest.raises(ConfigError, match="forward_lean needs standing_calibration"):
        parse_hip_components("swing_flat,forward_lean")


@pytest.mark.parametrize("stance", ["right", "left"])
def test_stance_correction_turns_the_pelvis_toward_the_target(description, gait, stance):
    """With the stance foot flat, the stance hip's offset turns the pelvis by + gain × error (roll
    and pitch, both legs), checked by forward kinematics of the whole leg."""
    regulator = HipRegulator(description)
    legs = LegRotations(description)
    joints = GaitTrajectory(gait, description).setpoint(stance, 0.5).joint_positions
    before = pelvis_roll_pitch_on_flat_stance(legs, stance, joints)
    for error_roll, error_pitch in ((0.02, 0.0), (0.0, -0.03), (-0.01, 0.015)):
        correction = regulator.correction(stance, 1.0, error_roll, error_pitch)  # full stance weight
        after = pelvis_roll_pitch_on_flat_stance(legs, stance, regulator.apply(joints, correction))
        turned = after - before
        # The rates are taken at joint zero: at mid-stance posture the axes couple roll and pitch
        # by a few %, and the magnitudes differ by as much.
        scale = max(0.15 * abs(error_roll), 0.1 * abs(error_pitch))
        assert turned[0] == pytest.approx(0.15 * error_roll, abs=0.15 * scale)
        assert turned[1] == pytest.approx(0.1 * error_pitch, abs=0.15 * scale)


def test_swing_correction_keeps_the_swing_leg_in_the_world(description, gait):
    """The swing hip turns the leg in the pelvis by + gain × error: the leg's world angle is the
    pelvis's plus the leg's in the pelvis, so the leg comes back toward the plan."""
    regulator = HipRegulator(description)
    legs = LegRotations(description)
    joints = GaitTrajectory(gait, description).setpoint("right", 0.0).joint_positions
    correction = regulator.correction("right", 0.0, 0.02, 0.0)  # phase 0: full swing weight
    before = rpy_from_rotation(legs.rotation_foot_in_pelvis("left", joints))[0]
    after = rpy_from_rotation(legs.rotation_foot_in_pelvis("left", regulator.apply(joints, correction)))[0]
    assert after - before == pytest.approx(0.15 * 0.02, abs=2e-4)


def test_blending_and_clipping(description):
    regulator = HipRegulator(description)
    start = dict(zip(*_as_lists(regulator.correction("right", 0.0, 0.1, 0.1)), strict=True))
    end = dict(zip(*_as_lists(regulator.correction("right", 1.0, 0.1, 0.1)), strict=True))
    names = description.joint_names
    right_frontal, left_frontal = names.index("RightFrontalHipJoint"), names.index("LeftFrontalHipJoint")
    assert start[right_frontal] == 0.0 and end[left_frontal] == 0.0  # stance ∝ τ, swing ∝ 1 − τ
    assert start[left_frontal] != 0.0 and end[right_frontal] != 0.0
    huge = regulator.correction("right", 1.0, 100.0, 100.0)
    targets = regulator.apply(np.zeros(12), huge)
    for index, offset in zip(huge.indices, huge.offsets, strict=True):
        if offset == 0.0:  # the swing hip at τ = 1
            continue
        low, high = description.joints[index].range
        assert low <= targets[index] <= high and targets[index] in (low, high)


def _as_lists(correction):
    return list(correction.indices), list(correction.offsets)


def _reading(description, gait, roll: float) -> SensorReading:
    joints = GaitTrajectory(gait, description).setpoint("right", 0.5).joint_positions
    imus = {
        imu.name: ImuReading(np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), np.array([0.0, 0.0, 9.81]))
        for imu in description.imus
    }
    pelvis_imu = next(imu for imu in description.imus if imu.name == "pelvis_imu")
    from exostab.model.description import quat_to_matrix
    from exostab.model.rotations import quat_wxyz_from_rotation, rotation_from_rpy

    rotation_imu = rotation_from_rpy((roll, 0.0, 0.0)) @ quat_to_matrix(pelvis_imu.quat)
    imus["pelvis_imu"] = ImuReading(
        quat_wxyz_from_rotation(rotation_imu), np.zeros(3), np.array([0.0, 0.0, 9.81])
    )
    cells = {
        side: np.tile([0.0, 0.0, (1200.0 if side == "right" else 0.0) / 4], (4, 1))
        for side in ("left", "right")
    }
    return SensorReading(0.5, joints.copy(), np.zeros(12), imus, cells)


def test_default_controller_ignores_the_hips_and_on_moves_only_hip_torques(description, gait):
    reading = _reading(description, gait, roll=0.05)
    plain = AnkleCompensationController(gait, description, ControllerConfig()).step(reading)
    with_hips = AnkleCompensationController(
        gait, description, ControllerConfig.from_components("on", hips="on")
    ).step(reading)
    changed = np.flatnonzero(np.abs(plain.torques - with_hips.torques) > 1e-9)
    hips = {
        description.joint_names.index(f"{s}{j}HipJoint")
        for s in ("Left", "Right")
        for j in ("Frontal", "Sagittal")
    }
    assert changed.size and set(changed.tolist()) <= hips


@pytest.mark.parametrize("roll_on", [False, True])
def test_leg_roll_moves_both_soles_sideways_by_the_hip_height_times_the_turn(description, gait, roll_on):
    """The standing calibration's shift: ``leg_roll`` θ turns both legs about the pelvis x axis, so
    both soles move by ≈ L θ towards +y in the pelvis frame (L: hip height above the soles), on
    top of the regulator's own offsets, which it leaves as they are."""
    from exostab.control.hip_regulator import hip_height_above_soles
    from exostab.control.leg_kinematics import LegKinematics

    regulator = HipRegulator(description, roll=roll_on, pitch=False)
    joints = GaitTrajectory(gait, description).setpoint("right", 0.5).joint_positions
    height = hip_height_above_soles(description)
    assert 0.8 < height < 1.1  # ATALANTE's legs
    theta = 0.012 / height  # a 12 mm COM offset to the left
    plain = regulator.correction("right", 0.5, 0.01, 0.0)
    shifted = regulator.correction("right", 0.5, 0.01, 0.0, leg_roll=theta)
    for side in ("left", "right"):
        legs = LegKinematics(description, side)
        moved = (
            legs.pose(regulator.apply(joints, shifted)).sole - legs.pose(regulator.apply(joints, plain)).sole
        )
        assert moved[1] == pytest.approx(0.012, rel=0.1)
        assert abs(moved[0]) < 1e-3
    if roll_on:
        frontal = {description.joint_names.index(f"{p}FrontalHipJoint") for p in ("Left", "Right")}
        base = dict(zip(plain.indices, plain.offsets, strict=True))
        for index, offset in zip(shifted.indices, shifted.offsets, strict=True):
            assert index in frontal and offset != base[index]
    else:
        assert plain.indices == () and len(shifted.indices) == 2


def _offsets(correction) -> dict[int, float]:
    return dict(zip(correction.indices, correction.offsets, strict=True))


def test_swing_level_holds_the_swing_leg_to_the_landing_and_the_landed_leg_fades_it(description):
    """The level term: the swing hip turns by gain × error / rate, ramped in over τ ∈ [0, ramp]
    and held to the landing (τ = 1 and past it); the leg that landed starts its stance with the
    offset it landed with (continuous targets) and fades it out by τ = fade."""
    regulator = HipRegulator(description, roll=False, pitch=False, level=True, level_gains=(0.5, 0.0))
    frontal = {
        side: description.joint_names.index(f"{prefix}FrontalHipJoint")
        for side, prefix in (("left", "Left"), ("right", "Right"))
    }
    rate = regulator._rate["left"][0]
    error = 0.1
    assert _offsets(regulator.correction("right", 0.0, error, 0.0))[frontal["left"]] == 0.0
    assert _offsets(regulator.correction("right", 0.15, error, 0.0))[frontal["left"]] == pytest.approx(
        0.5 * 0.5 * error / rate
    )
    for phase in (0.3, 0.9, 1.0, 1.3):
        held = _offsets(regulator.correction("right", phase, error, 0.0))
        assert held[frontal["left"]] == pytest.approx(0.5 * error / rate, rel=1e-12)
        assert held[frontal["right"]] == 0.0  # the stance leg holds nothing yet
    landed_with = held[frontal["left"]]
    regulator.end_step()  # the left leg lands; its stance starts
    after = _offsets(regulator.correction("left", 0.0, -0.2, 0.0))
    assert after[frontal["left"]] == pytest.approx(landed_with, rel=1e-12)  # continuous at the swap
    assert after[frontal["right"]] == 0.0  # the new swing leg ramps in from zero
    assert _offsets(regulator.correction("left", 0.1, -0.2, 0.0))[frontal["left"]] == pytest.approx(
        landed_with / 2
    )
    assert _offsets(regulator.correction("left", 0.2, -0.2, 0.0))[frontal["left"]] == 0.0
    # No pitch gain: the sagittal hips get no level term.
    sagittal = description.joint_names.index("LeftSagittalHipJoint")
    assert sagittal not in after
    regulator.reset()
    regulator.end_step()
    assert _offsets(regulator.correction("left", 0.0, 0.0, 0.0))[frontal["left"]] == 0.0


def test_swing_level_off_leaves_the_regulator_unchanged(description):
    plain = HipRegulator(description)
    levelled_off = HipRegulator(description, level=False, level_gains=(1.0, 1.0))
    for phase in (0.0, 0.4, 1.0):
        assert plain.correction("left", phase, 0.03, -0.02) == levelled_off.correction(
            "left", phase, 0.03, -0.02
        )


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"swing_level_gain": (-0.1, 0.0)}, "swing_level_gain"),
        ({"swing_level_gain": (0.5,)}, "swing_level_gain"),
        ({"swing_level_ramp": 0.0}, "swing_level_ramp"),
        ({"swing_level_fade": 1.5}, "swing_level_fade"),
    ],
)
def test_bad_swing_level_settings_are_refused_with_the_field_named(description, gait, overrides, field):
    config = ControllerConfig.from_components("on", "swing_level", **overrides)
    with pytest.raises(ConfigError, match=field):
        AnkleCompensationController(gait, description, config)
