"""Standing calibration (issue 11): the IMU biases and the COM offset measured from a still
stance, and the controllers that read through them."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from walk_recordings import recorded_readings, shipped_model

from exostab.control.compiled import CompiledController
from exostab.control.controller import AnkleCompensationController, ControllerConfig
from exostab.control.pelvis_loop import PelvisImu
from exostab.control.sensors import ImuReading
from exostab.control.standing_calibration import StandingCalibration, calibrate_standing
from exostab.errors import ConfigError
from exostab.model.description import quat_to_matrix
from exostab.model.rotations import quat_wxyz_from_rotation, rotation_from_rpy, rpy_from_rotation
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import walk_calibration, walk_rig

IMUS = ("pelvis_imu", "left_tibia_imu", "right_tibia_imu")


def _in_body(description, name: str, rotvec_in_imu: np.ndarray) -> np.ndarray:
    """An IMU-frame rotation vector in its body's frame."""
    imu = next(i for i in description.imus if i.name == name)
    return quat_to_matrix(imu.quat) @ rotvec_in_imu


def test_nominal_robot_calibrates_to_nothing():
    description, gait = shipped_model()
    calibration = walk_calibration(description, gait, sample_gap(load_reality_gap("ideal"), 3))
    for name in IMUS:
        np.testing.assert_allclose(calibration.imu_bias[name], np.eye(3), atol=1e-9)
    np.testing.assert_allclose(calibration.com_offset, 0.0, atol=1e-9)
    assert calibration.weight_ratio == pytest.approx(1.0)


def test_imu_biases_are_recovered_but_for_the_vertical_axis():
    # The legs give each link's roll and pitch; a rotation about the vertical is invisible to
    # them (and to the controller's roll/pitch loops).
    description, gait = shipped_model()
    realisation = sample_gap(load_reality_gap("configs/reality_gap/imu_bias.toml"), 300)
    calibration = walk_calibration(description, gait, realisation)
    rig = walk_rig(description, gait, realisation)
    rig.sensors.read(rig.model, rig.data, rig.plant, rig.foot_reader)
    drawn = rig.sensors.biases["imu_orientation"]
    for name in IMUS:
        true = _in_body(description, name, drawn[name])
        found = _in_body(description, name, Rotation.from_matrix(calibration.imu_bias[name]).as_rotvec())
        # Body axes: the pelvis's and the tibias' z axes are near vertical when standing.
        np.testing.assert_allclose(found[:2], true[:2], atol=np.radians(0.06))
        assert np.abs(true[:2]).max() > np.radians(0.05)  # there was something to find
    # No mass error in this profile: the COP sits where the model's COM is.
    np.testing.assert_allclose(calibration.com_offset, 0.0, atol=1e-3)


def test_a_torso_com_behind_the_model_reads_as_a_com_offset_behind():
    description, gait = shipped_model()
    realisation = sample_gap(load_reality_gap("configs/reality_gap/only_mass.toml"), 304)
    torso_offset = np.array(realisation.torso_com_offset[:2])
    assert torso_offset[0] < -0.04 and torso_offset[1] < -0.02  # behind and to the right
    calibration = walk_calibration(description, gait, realisation)
    # The whole-body COM moves by the torso's share of the mass, in the same direction.
    assert -0.04 < calibration.com_offset[0] < -0.005
    assert -0.03 < calibration.com_offset[1] < -0.003
    assert calibration.lean_rpy[1] > 0.0 and calibration.lean_rpy[0] < 0.0  # forward, to the left


def test_calibrated_pelvis_imu_reads_the_true_orientation():
    description, _ = shipped_model()
    imu = PelvisImu(description)
    mount = quat_to_matrix(next(i for i in description.imus if i.name == "pelvis_imu").quat)
    true_pelvis = rotation_from_rpy(np.radians([2.0, -3.0, 10.0]))
    bias = Rotation.from_rotvec(np.radians([0.5, -0.4, 0.3])).as_matrix()
    measured = ImuReading(quat_wxyz_from_rotation(true_pelvis @ mount @ bias), np.zeros(3), np.zeros(3))
    assert np.abs(imu.state(measured)[0] - rpy_from_rotation(true_pelvis)).max() > np.radians(0.2)
    imu.correct_bias(bias)
    np.testing.assert_allclose(imu.state(measured)[0], rpy_from_rotation(true_pelvis), atol=1e-12)


def test_no_standing_readings_is_a_config_error():
    description, _ = shipped_model()
    with pytest.raises(ConfigError, match="standing calibration: expected at least one"):
        calibrate_standing([], description)


@pytest.mark.parametrize(
    "hips, overrides",
    [
        ("standing_calibration", {"calibration_lean": True}),
        # The shift's path is in the fast run through shift+lean (the lean keeps its pitch only).
        pytest.param("standing_calibration", {"calibration_shift": True}, marks=pytest.mark.slow),
        ("standing_calibration", {"calibration_shift": True, "calibration_lean": True}),
        pytest.param(
            "hip_roll,hip_pitch,standing_calibration", {"calibration_shift": True}, marks=pytest.mark.slow
        ),
        # The calibration below leans forward (pitch +0.02), so the one-sided lean acts.
        ("standing_calibration,calibration_shift,forward_lean", {}),
    ],
    ids=["lean", "shift", "shift+lean", "shift+hips", "shift+forward lean"],
)
def test_calibrated_kernel_gives_the_reference_torques(hips, overrides):
    description, gait = shipped_model()
    rng = np.random.default_rng(5)
    calibration = StandingCalibration(
        imu_bias={
            imu.name: Rotation.from_rotvec(rng.uniform(-0.01, 0.01, 3)).as_matrix()
            for imu in description.imus
        },
        com_offset=np.array([-0.02, 0.01]),
        com_height=0.86,
        lean_rpy=np.array([0.01, 0.02]),
        weight_ratio=1.0,
        samples=1,
    )
    config = ControllerConfig.from_components("on", hips, **overrides)
    reference = AnkleCompensationController(gait, description, config, calibration=calibration)
    compiled = CompiledController(gait, description, config, calibration=calibration)
    # The uncalibrated controller only shows that the calibration reaches the torques: the
    # compiled one (the same kernel, bit-equal to the reference on uncalibrated walks:
    # tests/test_compiled_controller.py) does that at a twentieth of the reference's cost.
    plain = CompiledController(gait, description, config)
    worst = changed = 0.0
    for reading in recorded_readings("hardware", 1):
        a, b, c = reference.step(reading), compiled.step(reading), plain.step(reading)
        worst = max(worst, float(np.abs(a.torques - b.torques).max()))
        changed = max(changed, float(np.abs(a.torques - c.torques).max()))
    assert worst <= 1e-9
    assert changed > 1.0  # the calibration does reach the torques


def _calibration(lean_pitch: float) -> StandingCalibration:
    """A calibration with no IMU bias whose lean is (0.01, ``lean_pitch``) [rad]."""
    description, _ = shipped_model()
    return StandingCalibration(
        imu_bias={imu.name: np.eye(3) for imu in description.imus},
        com_offset=np.array([-0.86 * lean_pitch, 0.0086]),
        com_height=0.86,
        lean_rpy=np.array([0.01, lean_pitch]),
        weight_ratio=1.0,
        samples=1,
    )


@pytest.mark.parametrize("lean_pitch", [0.02, -0.02], ids=["COM behind", "COM in front"])
def test_forward_lean_leans_forward_over_a_com_behind_and_never_back(lean_pitch):
    """forward_lean adds the calibration's pitch lean to the desired pelvis when it leans forward
    (the COM measured behind the model's), nothing when it would lean back, and never the roll;
    calibration_lean leans both ways."""
    description, gait = shipped_model()
    calibration = _calibration(lean_pitch)

    def pelvis_rpy(hips: str, **overrides) -> np.ndarray:
        config = ControllerConfig.from_components("on", hips, **overrides)
        trajectory = AnkleCompensationController(
            gait, description, config, calibration=calibration
        ).trajectory
        return np.array(
            [
                trajectory.setpoint(side, tau).pelvis_rpy
                for side in ("right", "left")
                for tau in (0.0, 0.4, 1.0)
            ]
        )

    plain = pelvis_rpy("standing_calibration")
    forward = pelvis_rpy("standing_calibration,forward_lean") - plain
    both_ways = pelvis_rpy("standing_calibration", calibration_lean=True) - plain
    np.testing.assert_allclose(forward[:, 0], 0.0, atol=1e-15)
    np.testing.assert_allclose(forward[:, 1], max(lean_pitch, 0.0), atol=1e-12)
    np.testing.assert_allclose(both_ways[:, 1], lean_pitch, atol=1e-12)
    np.testing.assert_allclose(forward[:, 2], 0.0, atol=1e-15)


def test_forward_lean_and_the_two_sided_lean_are_refused_together():
    description, gait = shipped_model()
    config = ControllerConfig.from_components(
        "on", "standing_calibration,forward_lean", calibration_lean=True
    )
    with pytest.raises(ConfigError, match="forward_lean: .*not both"):
        AnkleCompensationController(gait, description, config, calibration=_calibration(0.02))
