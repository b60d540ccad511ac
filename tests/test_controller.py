"""The controller components: swing-foot IK, COP filter, impact detection, fault handling."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from exostab.control.ankle_kinematics import AnkleGeometry, AnkleKinematics, SwingFootIK
from exostab.control.controller import AnkleCompensationController, ControllerConfig
from exostab.control.cop_filter import CopFilter
from exostab.control.fault_monitor import ImuEncoderCheck
from exostab.control.impact_detector import ImpactDetector
from exostab.control.sensors import ImuReading, SensorReading
from exostab.errors import ConfigError
from exostab.model.rotations import quat_wxyz_from_rotation, rotation_from_rpy, rpy_from_rotation


def kinematics(description, side="left"):
    return AnkleKinematics(AnkleGeometry.from_description(description, side))


def tilt(rotation):
    """Angle between the body z axis and the world vertical [rad]."""
    return math.acos(min(1.0, max(-1.0, rotation[2, 2])))


# ------------------------------------------------------------------ swing-foot IK


@settings(max_examples=200, deadline=None)
@given(
    side=st.sampled_from(["left", "right"]),
    q_sagittal=st.floats(-0.29, 0.19),
    q_henke=st.floats(-0.29, 0.29),
    foot_yaw=st.floats(-math.pi, math.pi),
)
def test_ik_recovers_a_flat_foot_for_shank_tilts_up_to_20_degrees(
    description, side, q_sagittal, q_henke, foot_yaw
):
    """Construct a shank orientation for which (q_sa, q_ha) puts the foot flat; the IK,
    warm-started at zero, must converge to a flat foot (roll, pitch < 1e-8 rad) within its
    iteration bound."""
    ankle = kinematics(description, side)
    relative = ankle.rotation_foot(np.eye(3), q_sagittal, q_henke)  # foot in the shank frame
    shank = rotation_from_rpy([0.0, 0.0, foot_yaw]) @ relative.T
    assume(tilt(shank) <= math.radians(20.0))
    solver = SwingFootIK(ankle, tolerance=1e-10, max_iterations=10)
    result = solver.solve(shank)
    assert result.converged and result.iterations <= 10
    foot = ankle.rotation_foot(shank, result.q_sagittal, result.q_henke)
    roll, pitch, _ = rpy_from_rotation(foot)
    assert abs(roll) < 1e-8 and abs(pitch) < 1e-8


@settings(max_examples=100, deadline=None)
@given(side=st.sampled_from(["left", "right"]), pitch=st.floats(0.45, 0.8), yaw=st.floats(-1.0, 1.0))
def test_ik_reports_failure_when_no_solution_is_in_range(description, side, pitch, yaw):
    """A shank leaning so far forward that the foot would need more dorsiflexion than the
    −0.3 rad ankle limit: the IK must say it did not converge and stay within the ranges."""
    ankle = kinematics(description, side)
    shank = rotation_from_rpy([0.0, pitch, yaw])
    result = SwingFootIK(ankle).solve(shank)
    geometry = ankle.geometry
    assert not result.converged
    assert geometry.range_sagittal[0] <= result.q_sagittal <= geometry.range_sagittal[1]
    assert geometry.range_henke[0] <= result.q_henke <= geometry.range_henke[1]


def test_ik_jacobian_matches_finite_differences(description):
    ankle = kinematics(description)
    rng = np.random.default_rng(0)
    for _ in range(20):
        shank = rotation_from_rpy(rng.uniform(-0.3, 0.3, 3))
        q = rng.uniform(-0.25, 0.15, 2)
        _, jacobian = ankle.flatness_residual(shank, *q)
        eps = 1e-7
        for column in range(2):
            step = np.zeros(2)
            step[column] = eps
            plus, _ = ankle.flatness_residual(shank, *(q + step))
            minus, _ = ankle.flatness_residual(shank, *(q - step))
            np.testing.assert_allclose(jacobian[:, column], (plus - minus) / (2 * eps), atol=1e-7)


# ------------------------------------------------------------------ COP filter


def cop_filters(description):
    return {side: CopFilter.from_description(description, side, alpha=0.8) for side in ("left", "right")}


forces = st.tuples(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(40.0, 2000.0))


@settings(max_examples=300, deadline=None)
@given(
    side=st.sampled_from(["left", "right"]),
    force=forces,
    torques=st.tuples(st.floats(-300.0, 300.0), st.floats(-150.0, 150.0)),
    q_henke=st.floats(-0.3, 0.3),
)
def test_cop_filter_keeps_the_predicted_cop_inside_the_shrunk_sole(
    description, side, force, torques, q_henke
):
    cop_filter = cop_filters(description)[side]
    fz = force[2]
    force = np.array([force[0] * fz, force[1] * fz, fz])
    result = cop_filter.filter(torques[0], torques[1], force, q_henke)
    x, y = result.cop_applied
    assert cop_filter.x_range[0] - 1e-9 <= x <= cop_filter.x_range[1] + 1e-9
    assert cop_filter.y_range[0] - 1e-9 <= y <= cop_filter.y_range[1] + 1e-9
    # The filtered torques do imply that COP.
    np.testing.assert_allclose(
        cop_filter.torques_for_cop(force, q_henke, (x, y)),
        (result.torque_sagittal, result.torque_henke),
        atol=1e-6,
    )


@settings(max_examples=200, deadline=None)
@given(
    side=st.sampled_from(["left", "right"]),
    force=forces,
    fraction=st.tuples(st.floats(0, 1), st.floats(0, 1)),
    q_henke=st.floats(-0.3, 0.3),
)
def test_cop_filter_is_the_identity_inside(description, side, force, fraction, q_henke):
    cop_filter = cop_filters(description)[side]
    fz = force[2]
    force = np.array([force[0] * fz, force[1] * fz, fz])
    cop = (
        cop_filter.x_range[0] + fraction[0] * (cop_filter.x_range[1] - cop_filter.x_range[0]),
        cop_filter.y_range[0] + fraction[1] * (cop_filter.y_range[1] - cop_filter.y_range[0]),
    )
    torques = cop_filter.torques_for_cop(force, q_henke, cop)
    result = cop_filter.filter(*torques, force, q_henke)
    assert not result.saturated
    assert (result.torque_sagittal, result.torque_henke) == torques


def test_cop_torques_are_the_ankle_moments_of_the_ground_force(description):
    """Independent check with np.cross: u = −(p × F)·axis for both ankle axes."""
    from exostab.control.ankle_kinematics import axis_rotation, skew

    cop_filter = cop_filters(description)["left"]
    henke = np.asarray(description.body("LeftHenkeAnkleLink").joint.axis)
    rng = np.random.default_rng(2)
    for _ in range(20):
        force = np.array([*rng.uniform(-100, 100, 2), rng.uniform(100, 1500)])
        cop = (rng.uniform(-0.05, 0.15), rng.uniform(-0.04, 0.04))
        q_henke = rng.uniform(-0.3, 0.3)
        moment = np.cross([cop[0], cop[1], cop_filter.z_sole], force)
        k = skew(henke)
        sagittal_in_foot = axis_rotation(k, k @ k, q_henke).T @ np.array([0.0, 1.0, 0.0])
        expected = (-moment @ sagittal_in_foot, -moment @ henke)
        np.testing.assert_allclose(cop_filter.torques_for_cop(force, q_henke, cop), expected, atol=1e-9)


def test_unloaded_foot_gets_no_ankle_torque(description):
    result = cop_filters(description)["left"].filter(50.0, 20.0, np.array([0.0, 0.0, 5.0]), 0.0)
    assert result.saturated and result.torque_sagittal == 0.0 and result.torque_henke == 0.0


# ------------------------------------------------------------------ impact detection


_MID_STEP_JOINTS: dict[tuple[int, int, str], np.ndarray] = {}


_CHAINS: dict[int, ImuEncoderCheck] = {}


def _imu_chains(description) -> ImuEncoderCheck:
    if id(description) not in _CHAINS:
        _CHAINS[id(description)] = ImuEncoderCheck(description)
    return _CHAINS[id(description)]


def reading_at(description, gait, time, swing_fz, stance_fz=1200.0, stance="right"):
    from exostab.control.trajectory import GaitTrajectory

    # The joints stay those of mid-step on the right leg whatever ``stance`` says (which sets the
    # loaded foot): a joint vector that jumps to its mirror image at a leg swap is an encoder
    # fault to the fault monitor.
    key = (id(description), id(gait))
    if key not in _MID_STEP_JOINTS:  # a trajectory per reading would dominate the test's time
        _MID_STEP_JOINTS[key] = GaitTrajectory(gait, description).setpoint("right", 0.5).joint_positions
    joints = _MID_STEP_JOINTS[key]
    # Pelvis IMU level, tibia IMUs where the encoders put them (the fault monitor checks that),
    # and an accelerometer that, like any real sensor, never repeats a value exactly.
    imus = {
        imu.name: ImuReading(np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), np.array([0.0, 0.0, 9.81]))
        for imu in description.imus
    }
    chains = _imu_chains(description)
    for side in ("left", "right"):
        imus[f"{side}_tibia_imu"] = ImuReading(
            quat_wxyz_from_rotation(chains.predicted(side, joints)), np.zeros(3), np.zeros(3)
        )
    for imu in imus.values():
        imu.accel[2] = 9.81 + 1e-6 * math.sin(1e3 * time + 1.0)
    cells = {
        side: np.tile([0.0, 0.0, (stance_fz if side == stance else swing_fz) / 4], (4, 1))
        for side in ("left", "right")
    }
    return SensorReading(time, joints.copy(), np.zeros(12), imus, cells)


@pytest.mark.parametrize(
    "kind",
    # The compiled controller in the fast run (3000 ticks in 0.1 s); the reference (2.7 s) in
    # the slow run; the two are bit-equal on recorded walks (tests/test_compiled_controller.py).
    ["compiled", pytest.param("reference", marks=pytest.mark.slow)],
)
def test_impact_detection_triggers_once_per_step_despite_chatter(description, gait, kind):
    """The swing-foot force chatters around the threshold after touch-down; the controller must
    count exactly one impact per step."""
    from exostab.control.compiled import CompiledController

    controller_class = CompiledController if kind == "compiled" else AnkleCompensationController
    controller = controller_class(gait, description, ControllerConfig())
    rng = np.random.default_rng(0)
    impacts = 0
    dt = 0.001
    stance = "right"
    step_start = 0.0
    for tick in range(int(3.0 / dt)):
        time = tick * dt
        phase = (time - step_start) / 1.0
        # Swing foot lands at τ = 0.95, then the force rattles around 400 N for 50 ms.
        swing_fz = 0.0 if phase < 0.95 else 400.0 + rng.normal(0.0, 80.0)
        command = controller.step(reading_at(description, gait, time, swing_fz, stance=stance))
        if command.status.impact:
            impacts += 1
            stance = command.status.stance
            step_start = time
    assert impacts == 3
    detector = ImpactDetector()
    assert (
        not detector.detect(0.5, 5000.0)
        and detector.detect(0.85, 450.0)
        and not detector.detect(0.85, math.nan)
    )


# ------------------------------------------------------------------ faults


@pytest.mark.parametrize("fault", ["nan_joint", "spike_cell", "dead_cell", "nan_imu", "nan_everything"])
def test_faulty_sensors_never_produce_bad_torques(description, gait, fault):
    controller = AnkleCompensationController(gait, description, ControllerConfig())
    limits = np.array([j.torque_limit for j in description.joints])
    flagged = set()
    for tick in range(200):
        reading = reading_at(description, gait, tick * 0.001, 0.0)
        if tick >= 100:
            if fault == "nan_joint":
                reading.joint_positions[3] = math.nan
            elif fault == "spike_cell":
                reading.load_cells["right"][1, 2] = 1e6
            elif fault == "dead_cell":
                reading.load_cells["right"][2] = 0.0
            elif fault == "nan_imu":
                reading.imus["pelvis_imu"].quat[:] = math.nan
            else:
                reading.joint_positions[:] = math.nan
                reading.joint_velocities[:] = math.nan
                for imu in reading.imus.values():
                    imu.gyro[:] = math.nan
                for cells in reading.load_cells.values():
                    cells[:] = math.nan
        command = controller.step(reading)
        # Before the final guard and clip: the fault monitor, not the clip, kept it finite.
        assert np.all(np.isfinite(command.requested))
        assert np.all(np.abs(command.torques) <= limits)
        assert bool(command.status.faults) == (tick >= 100), (tick, command.status.faults)
        flagged.update(command.status.faults)
    assert flagged, "the fault was not flagged"


def test_unknown_component_is_a_config_error():
    with pytest.raises(ConfigError, match="ankle: unknown component 'swing'"):
        ControllerConfig.from_components("swing,cop_filter")
    assert not ControllerConfig.from_components("off").ankle_compensation
    config = ControllerConfig.from_components("cop_filter")
    assert config.cop_filter and not config.swing_foot_ik and not config.pelvis_loop


@pytest.mark.parametrize("stance", ["left", "right"])
def test_swing_reach_extends_only_the_swing_leg_past_the_step(description, gait, stance):
    from exostab.control.trajectory import GaitTrajectory

    trajectory = GaitTrajectory(gait, description)
    swing = trajectory.swing_joints[stance]
    other = "Left" if stance == "right" else "Right"
    names = description.joint_names
    assert [names[k] for k in swing] == [n for n in names if n.startswith(other)]
    stance_joints = np.setdiff1d(np.arange(len(description.joint_names)), swing)
    duration = trajectory.step_duration[stance]
    reach_time = trajectory.reach_time[stance]
    assert 0.0 < reach_time < 0.2 * duration  # the shipped gait's knee straightens ≈ 73 ms past τ = 1
    end = trajectory.setpoint(stance, 1.0 - 1e-9)
    within = 1.0 + 0.5 * reach_time / duration
    held = trajectory.setpoint(stance, within)
    reached = trajectory.setpoint(stance, within, reach=True)
    # Without the reach the whole target holds; with it the stance leg still holds.
    np.testing.assert_allclose(held.joint_positions, end.joint_positions, atol=1e-9)
    assert not held.joint_velocities.any()
    np.testing.assert_array_equal(reached.joint_positions[stance_joints], held.joint_positions[stance_joints])
    assert not reached.joint_velocities[stance_joints].any()
    # Within the reach time the swing leg goes on along the tangent at τ = 1.
    np.testing.assert_allclose(reached.joint_velocities[swing], end.joint_velocities[swing], atol=1e-6)
    expected = end.joint_positions[swing] + end.joint_velocities[swing] * 0.5 * reach_time
    np.testing.assert_allclose(reached.joint_positions[swing], expected, atol=1e-6)
    assert np.abs(reached.joint_velocities[swing]).max() > 1e-3  # the gait's swing does still move
    # Beyond it the leg holds where its first joint met its range, every joint inside its own.
    lower = np.array([joint.range[0] for joint in description.joints])
    upper = np.array([joint.range[1] for joint in description.joints])
    stopped = end.joint_positions[swing] + end.joint_velocities[swing] * reach_time
    for tau in (1.0 + reach_time / duration + 1e-6, 1.2, 1.5):
        late = trajectory.setpoint(stance, tau, reach=True)
        np.testing.assert_allclose(late.joint_positions[swing], stopped, atol=1e-6)
        assert not late.joint_velocities.any()
        assert np.all(late.joint_positions >= lower - 1e-12) and np.all(late.joint_positions <= upper + 1e-12)
    final = late.joint_positions[swing]
    assert np.minimum(np.abs(final - lower[swing]), np.abs(final - upper[swing])).min() < 1e-12
    # Before τ = 1 the reach changes nothing.
    before = trajectory.setpoint(stance, 0.7, reach=True).joint_positions
    np.testing.assert_array_equal(before, trajectory.setpoint(stance, 0.7).joint_positions)


def test_swing_flat_fades_the_gaits_swing_foot_tilt_to_flat_before_the_landing(description, gait):
    from walk_recordings import recorded_readings

    from exostab.control.controller import swing_flat_weight
    from exostab.control.trajectory import GaitTrajectory

    window = (0.6, 0.85)
    taus = np.linspace(0.0, 1.5, 301)
    weights = np.array([swing_flat_weight(tau, window) for tau in taus])
    assert np.all(weights[taus <= 0.6] == 1.0) and np.all(weights[taus >= 0.85] == 0.0)
    assert np.all(np.diff(weights) <= 0.0) and swing_flat_weight(0.725, window) == pytest.approx(0.5)
    # The reference controller hands the swing-foot IK that share of the gait's tilt (the
    # compiled kernel's torques against these: tests/test_compiled_controller.py).
    config = ControllerConfig.from_components("on", "swing_flat")
    controller = AnkleCompensationController(gait, description, config)
    calls = []
    for side, ik in controller.ik.items():
        solve = ik.solve

        def recorded(rotation, target_up=(0.0, 0.0), side=side, solve=solve):
            calls.append((side, np.array(target_up, dtype=float)))
            return solve(rotation, target_up)

        ik.solve = recorded
    trajectory = GaitTrajectory(gait, description)
    seen, late_tilt = set(), 0.0
    for reading in recorded_readings("ideal", 0)[:950]:  # the first step, before its impact
        calls.clear()
        phase = controller.step(reading, 0.001).status.phase
        assert controller.steps == 0
        (target_up,) = [target for side, target in calls if side == controller.swing]
        gait_tilt = trajectory.setpoint(controller.stance, phase).swing_up_in_swing_foot
        np.testing.assert_array_equal(target_up, gait_tilt * swing_flat_weight(phase, window))
        seen.add("gait" if phase <= 0.6 else "flat" if phase >= 0.85 else "fading")
        if phase >= 0.85:
            assert not target_up.any()
            late_tilt = max(late_tilt, np.abs(gait_tilt).max())
    assert seen == {"gait", "fading", "flat"}
    assert late_tilt > 0.01  # the gait itself still tilts its foot there (by > 0.6°)
    for window in ((0.9, 0.8), (0.5, 1.2), (-0.1, 0.5)):
        with pytest.raises(ConfigError, match="swing_flat_window"):
            config = ControllerConfig(swing_flat=True, swing_flat_window=window)
            AnkleCompensationController(gait, description, config)
