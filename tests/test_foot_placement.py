"""H-LIP foot placement and the swing-leg IK (issue 11, part 2)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from walk_recordings import EACH_IMPLEMENTATION_COM, IMPLEMENTATIONS, recorded_readings, shipped_model

from exostab.control import kernel
from exostab.control.com_estimator import ComEstimator
from exostab.control.controller import AnkleCompensationController, ControllerConfig
from exostab.control.foot_placement import ComReference, HlipPlacement, com_reference, hlip_gains
from exostab.control.leg_kinematics import LegKinematics, SwingLegIK, solve_linear
from exostab.control.trajectory import GaitTrajectory
from exostab.errors import ConfigError
from exostab.model.mjcf import actuated_addresses
from exostab.model.rotations import quat_wxyz_from_rpy


@pytest.mark.parametrize("side", ["left", "right"])
def test_leg_kinematics_matches_mujoco(description, mujoco_model, side):
    data = mujoco.MjData(mujoco_model)
    qpos_addresses, _ = actuated_addresses(mujoco_model, description)
    legs = LegKinematics(description, side)
    site = mujoco_model.site(f"{side}_sole").id
    for seed in range(5):
        q = np.random.default_rng(seed).uniform(-0.4, 0.4, 12)
        data.qpos[:] = 0.0
        data.qpos[3] = 1.0
        data.qpos[qpos_addresses] = q
        mujoco.mj_kinematics(mujoco_model, data)
        pose = legs.pose(q)
        assert np.abs(pose.sole - data.site_xpos[site]).max() < 1e-12
        assert np.abs(pose.rotation_foot - data.site_xmat[site].reshape(3, 3)).max() < 1e-12


def test_ik_jacobian_matches_finite_differences(description, gait):
    ik = SwingLegIK(description, "left")
    q = GaitTrajectory(gait, description).setpoint("right", 0.6).joint_positions
    target, up, up_target = (
        np.zeros(3),
        np.array([0.05, -0.02, 1.0]) / np.linalg.norm([0.05, -0.02, 1.0]),
        np.zeros(2),
    )
    _, jacobian = ik.residual(q, target, up, up_target)
    numeric = np.empty((5, 5))
    for column, index in enumerate(ik.indices):
        plus, minus = q.copy(), q.copy()
        plus[index] += 1e-6
        minus[index] -= 1e-6
        numeric[:, column] = (
            ik.residual(plus, target, up, up_target)[0] - ik.residual(minus, target, up, up_target)[0]
        ) / 2e-6
    assert np.abs(jacobian - numeric).max() < 1e-8


@pytest.mark.parametrize("stance", ["right", "left"])
def test_ik_moves_the_sole_and_keeps_the_foot_tilt(description, gait, stance):
    swing = "left" if stance == "right" else "right"
    trajectory = GaitTrajectory(gait, description)
    setpoint = trajectory.setpoint(stance, 0.7)
    q = setpoint.joint_positions
    ik = SwingLegIK(description, swing)
    stance_pose = LegKinematics(description, stance).pose(q)
    up = stance_pose.rotation_foot[:, 2]
    nominal = ik.kinematics.pose(q).sole
    # Outward and forward (inward, the frontal hip is near its range mid-swing).
    outward = 1.0 if swing == "left" else -1.0
    shift = stance_pose.rotation_foot @ np.array([0.04, 0.03 * outward, 0.01])
    result = ik.solve(q, nominal + shift, up, np.asarray(setpoint.swing_up_in_swing_foot))
    assert result.converged and result.iterations <= 6
    pose = ik.kinematics.pose(result.joint_positions)
    assert np.abs(pose.sole - nominal - shift).max() < 1e-8
    assert np.abs((pose.rotation_foot.T @ up)[:2] - setpoint.swing_up_in_swing_foot).max() < 1e-8
    untouched = np.setdiff1d(np.arange(12), ik.indices)
    assert np.array_equal(result.joint_positions[untouched], q[untouched])
    # The gait's own sole position and tilt are a fixed point: zero iterations.
    own_tilt = (ik.kinematics.pose(q).rotation_foot.T @ up)[:2]
    assert ik.solve(q, nominal, up, own_tilt).iterations == 0


def _lip_step(state: np.ndarray, step: float, lam: float, duration: float) -> np.ndarray:
    """Pre-impact (position, velocity) after stepping by ``step`` and one single support."""
    position, velocity = state[0] - step, state[1]
    c, s = math.cosh(lam * duration), math.sinh(lam * duration)
    return np.array([c * position + s / lam * velocity, lam * s * position + c * velocity])


def test_the_fixed_order_solve_is_a_solve_and_the_kernel_runs_the_same_floats():
    # leg_kinematics.solve_linear replaces np.linalg.solve (whose rounding is LAPACK's choice);
    # the kernel's copy must give the same bits, pivoting and a singular system included.
    rng = np.random.default_rng(3)
    systems = [(rng.normal(size=(5, 5)), rng.normal(size=5)) for _ in range(50)]
    pivoting = np.eye(5)[[1, 0, 3, 2, 4]] + 1e-3 * rng.normal(size=(5, 5))  # small diagonal
    systems.append((pivoting, rng.normal(size=5)))
    for matrix, rhs in systems:
        x = solve_linear(matrix, rhs)
        np.testing.assert_allclose(x, np.linalg.solve(matrix, rhs), rtol=1e-9, atol=1e-12)
        out = np.zeros(5)
        assert kernel.solve_linear(matrix, rhs, np.zeros((5, 5)), out)
        assert np.array_equal(out, x)
    singular = np.ones((5, 5))
    singular[:, 0] = 0.0
    assert solve_linear(singular, np.ones(5)) is None
    assert not kernel.solve_linear(singular, np.ones(5), np.zeros((5, 5)), np.zeros(5))


def test_hlip_gain_is_deadbeat_on_the_lip():
    """The step-to-step error dynamics of the LIP under u = u* + K(x − x*) are nilpotent: from
    any perturbed pre-impact state, two steps land back on the period-1 orbit exactly (the
    defining property of the deadbeat gain, with both closed-loop eigenvalues at 0; a gain 20 %
    off does not)."""
    gains = hlip_gains(z0=0.86, step_duration=0.9, gravity=9.81)
    lam, duration, nominal_step = gains.lam, gains.step_duration, 0.15
    c, s = math.cosh(lam * duration), math.sinh(lam * duration)
    transition = np.array([[c, s / lam], [lam * s, c]])
    orbit = np.linalg.solve(np.eye(2) - transition, -transition @ np.array([nominal_step, 0.0]))
    assert np.abs(_lip_step(orbit, nominal_step, lam, duration) - orbit).max() < 1e-12

    def two_steps(state: np.ndarray, velocity_gain: float) -> np.ndarray:
        for _ in range(2):
            step = nominal_step + (state - orbit) @ np.array([1.0, velocity_gain])
            state = _lip_step(state, step, lam, duration)
        return state

    for perturbation in ([0.02, 0.0], [0.0, -0.1], [-0.03, 0.15]):
        assert np.abs(two_steps(orbit + perturbation, gains.velocity_gain) - orbit).max() < 1e-12
    assert np.abs(two_steps(orbit + [0.0, -0.1], 1.2 * gains.velocity_gain) - orbit).max() > 1e-3


def test_offset_is_zero_on_the_gait_and_follows_the_error(description, gait):
    placement = HlipPlacement(GaitTrajectory(gait, description), description, gain=1.0)
    for stance in ("left", "right"):
        position, velocity = placement.reference.at(stance, 0.8)
        assert np.abs(placement.offset(stance, 0.8, position, velocity)).max() < 1e-15
        # COM 1 cm ahead and 0.05 m/s faster sideways than the gait: step longer and wider.
        offset = placement.offset(stance, 0.8, position + [0.01, 0.0, 0.0], velocity + [0.0, 0.05, 0.0])
        assert offset[0] == pytest.approx(0.01)
        assert offset[1] == pytest.approx(0.05 * placement.gains.velocity_gain)
    # Offsets are clipped.
    position, velocity = placement.reference.at("right", 0.5)
    assert np.abs(placement.offset("right", 0.5, position + 1.0, velocity)).max() == pytest.approx(0.08)


def test_deadband_ignores_errors_within_it_and_acts_on_the_excess(description, gait):
    trajectory = GaitTrajectory(gait, description)
    placement = HlipPlacement(trajectory, description, gain=0.5, deadband=0.02)
    position, velocity = placement.reference.at("left", 0.4)
    # 1.5 cm ahead and 1.5 cm to the right: both inside the band, no offset.
    assert np.abs(placement.offset("left", 0.4, position + [0.015, -0.015, 0.0], velocity)).max() == 0.0
    # 5 cm ahead, 3 cm to the right: the excess (3 cm, 1 cm) times the gain, signs kept.
    offset = placement.offset("left", 0.4, position + [0.05, -0.03, 0.0], velocity)
    assert offset == pytest.approx([0.015, -0.005])
    with pytest.raises(ConfigError, match="placement_deadband"):
        HlipPlacement(trajectory, description, deadband=-0.01)


def test_the_along_axis_takes_its_own_gain_and_deadband(description, gait):
    trajectory = GaitTrajectory(gait, description)
    placement = HlipPlacement(
        trajectory, description, gain=0.1, max_offset=(0.2, 0.08), along_gain=2.0, along_deadband=0.03
    )
    position, velocity = placement.reference.at("left", 0.4)
    # 5 cm behind and 2 cm to the right: along the excess (2 cm) times 2, across 2 cm times 0.1.
    offset = placement.offset("left", 0.4, position + [-0.05, -0.02, 0.0], velocity)
    assert offset == pytest.approx([-0.04, -0.002])
    # Within the along band: nothing along, across unchanged.
    offset = placement.offset("left", 0.4, position + [-0.02, -0.02, 0.0], velocity)
    assert offset[0] == 0.0 and offset[1] == pytest.approx(-0.002)
    # None: the across values (the same floats as a placement without them).
    same = HlipPlacement(trajectory, description, gain=0.1, deadband=0.01, max_offset=(0.2, 0.08))
    assert (same.along_gain, same.along_deadband) == (0.1, 0.01)
    for name in ("along_gain", "along_deadband"):
        with pytest.raises(ConfigError, match=f"placement_{name}"):
            HlipPlacement(trajectory, description, **{name: -0.01})


@EACH_IMPLEMENTATION_COM
def test_an_along_gain_equal_to_the_gain_is_the_placement_without_it_to_the_bit(implementation):
    # And a different one moves the walk (the same recorded readings).
    description, gait = shipped_model()
    make = IMPLEMENTATIONS[implementation]
    base = {"foot_placement": True, "placement_gain": 0.5, "placement_deadband": 0.005}
    plain = make(gait, description, ControllerConfig(**base))
    same = make(
        gait, description, ControllerConfig(**base, placement_along_gain=0.5, placement_along_deadband=0.005)
    )
    other = make(gait, description, ControllerConfig(**base, placement_along_gain=2.0))
    moved = False
    for reading in recorded_readings("hardware", 1)[:600]:
        expected = plain.step(reading).torques
        assert np.array_equal(expected, same.step(reading).torques)
        moved = moved or not np.array_equal(expected, other.step(reading).torques)
    assert moved


def test_the_inward_clip_bounds_only_a_step_towards_the_stance_foot(description, gait):
    trajectory = GaitTrajectory(gait, description)
    placement = HlipPlacement(trajectory, description, gain=1.0, max_offset=(0.08, 0.05), max_inward=0.01)
    for stance, inward in (("left", 1.0), ("right", -1.0)):  # a left stance's swing foot is on the right
        position, velocity = placement.reference.at(stance, 0.5)
        towards = placement.offset(stance, 0.5, position + [0.0, inward, 0.0], velocity)
        away = placement.offset(stance, 0.5, position - [0.0, inward, 0.0], velocity)
        assert towards[1] == pytest.approx(0.01 * inward) and away[1] == pytest.approx(-0.05 * inward)
    # None: the same clip both ways (the default); a negative one is refused.
    assert HlipPlacement(trajectory, description, max_offset=(0.08, 0.05)).max_inward == 0.05
    with pytest.raises(ConfigError, match="placement_max_inward"):
        HlipPlacement(trajectory, description, max_inward=-0.01)


def test_toe_out_walking_axes_make_both_stances_mirror_images(description, gait):
    placement = HlipPlacement(GaitTrajectory(gait, description), description)
    toe_out = placement.reference.toe_out
    assert toe_out["left"] == pytest.approx(-toe_out["right"])
    for tau in (0.0, 0.5, 1.0):
        right, _ = placement.reference.at("right", tau)
        left, _ = placement.reference.at("left", tau)
        # 0.1 mm: the reference model's left and right masses are not exact mirror images.
        assert np.abs(right - left * [1.0, -1.0, 1.0]).max() < 1e-4


def test_heading_axes_ignore_the_world_yaw(description, gait):
    q = GaitTrajectory(gait, description).setpoint("right", 0.3).joint_positions
    estimator = ComEstimator(description, axes="stance_heading")
    reference = estimator.position(q, quat_wxyz_from_rpy((0.02, -0.01, 0.0)), "right")
    for yaw in (0.5, -2.0, 3.0):
        turned = estimator.position(q, quat_wxyz_from_rpy((0.02, -0.01, yaw)), "right")
        assert np.abs(turned - reference).max() < 1e-12


@EACH_IMPLEMENTATION_COM
def test_placement_off_leaves_the_controller_unchanged(description, gait, implementation):
    """foot_placement on with gain 0 gives the same torques as off, tick by tick (the IK's
    zero offset and the fading landing offset are exact no-ops)."""
    from exostab.control.sensors import ImuReading, SensorReading

    make = IMPLEMENTATIONS[implementation]
    off = make(gait, description, ControllerConfig())
    zero = make(gait, description, ControllerConfig(foot_placement=True, placement_gain=0.0))
    rng = np.random.default_rng(0)
    trajectory = GaitTrajectory(gait, description)
    for tick in range(300):
        time = tick * 0.004
        q = trajectory.setpoint("right", time).joint_positions + rng.normal(0, 0.01, 12)
        imus = {
            name: ImuReading(
                quat=quat_wxyz_from_rpy(rng.normal(0, 0.02, 3)), gyro=np.zeros(3), accel=np.zeros(3)
            )
            for name in ("pelvis_imu", "left_tibia_imu", "right_tibia_imu")
        }
        cells = {"left": np.zeros((4, 3)), "right": np.tile([0.0, 0.0, 300.0], (4, 1))}
        reading = SensorReading(time, q, np.zeros(12), imus, cells)
        assert np.array_equal(off.step(reading).torques, zero.step(reading).torques)


def test_placement_can_estimate_the_com_velocity_kinematically(description, gait):
    config = ControllerConfig(foot_placement=True, com_velocity="kinematic", com_velocity_time_constant=0.005)
    controller = AnkleCompensationController(gait, description, config)
    assert controller.com_estimator.velocity_mode == "kinematic"
    assert controller.com_estimator.time_constant == 0.005
    with pytest.raises(ValueError, match="velocity: expected"):
        bad = ControllerConfig(foot_placement=True, com_velocity="x")
        AnkleCompensationController(gait, description, bad)


def test_the_com_reference_is_shared_by_content_and_read_only(description, gait):
    import dataclasses

    from exostab.gait.gait_file import load_gait
    from exostab.gait.library import default_gait_path
    from exostab.model.description import load_description

    shared = com_reference(gait, description)
    # Freshly loaded files of the same gait and model: the same tables, not rebuilt.
    again = load_description("atalante_loaded")
    assert com_reference(load_gait(default_gait_path(), again.joint_names), again) is shared
    built = ComReference(GaitTrajectory(gait, description), description)
    for stance in shared.position:
        assert np.array_equal(shared.position[stance], built.position[stance])
        assert np.array_equal(shared.velocity[stance], built.velocity[stance])
    with pytest.raises(ValueError, match="read-only"):
        shared.position["left"][0, 0] = 1.0
    with pytest.raises(AttributeError, match="read-only: cannot set 'position'"):
        shared.position = {}
    # One coefficient moved by one ulp: another gait, another reference.
    domain = gait.domains[0]
    coefficients = domain.joint_coefficients.copy()
    coefficients[0, 1] = np.nextafter(coefficients[0, 1], np.inf)
    moved = dataclasses.replace(
        gait, domains=(dataclasses.replace(domain, joint_coefficients=coefficients), *gait.domains[1:])
    )
    assert com_reference(moved, description) is not shared
