"""COM estimation from encoders + pelvis IMU against MuJoCo's truth (issue 11, part 3)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from exostab.control.com_estimator import ComEstimator
from exostab.model.crosscheck import random_state
from exostab.model.description import load_description
from exostab.model.mjcf import build_mujoco_model


@pytest.mark.parametrize("model_name", ["atalante_loaded", "atalante_empty"])
def test_position_matches_mujoco_at_random_states(model_name):
    description = load_description(model_name)
    model = build_mujoco_model(description)
    data = mujoco.MjData(model)
    estimator = ComEstimator(description)
    imu = model.sensor("pelvis_imu_quat")
    for seed in range(10):
        qpos, _ = random_state(model, description, np.random.default_rng(seed))
        data.qpos[:] = qpos
        mujoco.mj_forward(model, data)
        quat = data.sensordata[imu.adr[0] : imu.adr[0] + 4]
        for stance in ("left", "right"):
            truth = data.subtree_com[1] - data.site_xpos[model.site(f"{stance}_sole").id]
            estimate = estimator.position(qpos[7:], quat, stance)
            assert np.abs(estimate - truth).max() < 1e-9


def test_velocity_follows_a_steady_motion():
    """A constant joint rate: the filtered finite difference converges to the true rate of r."""
    description = load_description("atalante_loaded")
    estimator = ComEstimator(description)
    quat = np.array([1.0, 0.0, 0.0, 0.0])
    rate = np.zeros(12)
    rate[description.joint_names.index("RightSagittalAnkleJoint")] = 0.2
    state = None
    for tick in range(300):
        state = estimator.update(tick * 1e-3, rate * tick * 1e-3, quat, "right")
    ahead = estimator.position(rate * 0.3005, quat, "right")
    behind = estimator.position(rate * 0.2985, quat, "right")
    true_velocity = (ahead - behind) / 0.002
    assert np.abs(state.velocity - true_velocity).max() < 0.05 * np.abs(true_velocity).max()


def test_kinematic_velocity_matches_mujoco_at_random_states():
    """ṙ from encoders + gyro equals MuJoCo's COM velocity minus the sole's, at any state."""
    description = load_description("atalante_loaded")
    model = build_mujoco_model(description)
    data = mujoco.MjData(model)
    estimator = ComEstimator(description, velocity="kinematic")
    quat_sensor = model.sensor("pelvis_imu_quat")
    gyro_sensor = model.sensor("pelvis_imu_gyro")
    velocity = np.zeros(6)
    for seed in range(6):
        qpos, qvel = random_state(model, description, np.random.default_rng(seed))
        data.qpos[:], data.qvel[:] = qpos, qvel
        mujoco.mj_forward(model, data)
        mujoco.mj_subtreeVel(model, data)
        quat = data.sensordata[quat_sensor.adr[0] : quat_sensor.adr[0] + 4].copy()
        gyro = data.sensordata[gyro_sensor.adr[0] : gyro_sensor.adr[0] + 3].copy()
        for stance in ("left", "right"):
            site = model.site(f"{stance}_sole").id
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, site, velocity, 0)
            truth = data.subtree_linvel[1] - velocity[3:]
            estimate = estimator.kinematic_velocity(qpos[7:], qvel[6:], quat, gyro, stance)
            # The FK's central difference along q̇ (step 1e-4 s) is the only approximation.
            assert np.abs(estimate - truth).max() < 1e-5 * max(1.0, np.abs(truth).max())
