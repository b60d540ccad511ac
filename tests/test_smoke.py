"""Smoke tests in the style of mujoco_menagerie: the model compiles, steps under noise, and
stands in double support under joint PD."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from exostab.model.description import load_description
from exostab.model.mjcf import build_mujoco_model
from exostab.model.standing import standing_configuration
from exostab.sim.foot_sensors import FootForceReader


@pytest.mark.parametrize("name", ["atalante_loaded", "atalante_empty"])
def test_compiles_and_steps_under_noise(name):
    description = load_description(name)
    model = build_mujoco_model(description)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    rng = np.random.default_rng(0)
    limits = np.array([joint.torque_limit for joint in description.joints])
    for _ in range(200):
        data.ctrl[:] = rng.uniform(-0.1, 0.1, model.nu) * limits
        mujoco.mj_step(model, data)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.sensordata))


@pytest.mark.parametrize("name", ["atalante_loaded", "atalante_empty"])
def test_stands_two_seconds_under_joint_pd(name):
    description = load_description(name)
    model = build_mujoco_model(description)
    data = mujoco.MjData(model)
    pose = standing_configuration(description)
    data.qpos[:] = pose.qpos
    target = pose.qpos[7:].copy()
    kp = np.array([joint.kp for joint in description.joints])
    kd = np.array([joint.kd for joint in description.joints])
    reader = FootForceReader(model, description)
    steps = int(round(2.0 / model.opt.timestep))
    summed_fz = []
    for step in range(steps):
        data.ctrl[:] = kp * (target - data.qpos[7:]) - kd * data.qvel[6:]
        mujoco.mj_step(model, data)
        if step >= steps - 500:  # last 0.5 s
            summed_fz.append(sum(reader.corner_forces(data, side)[:, 2].sum() for side in reader.sides))
    up = data.xmat[1].reshape(3, 3)[:, 2]
    assert data.qpos[2] > pose.qpos[2] - 0.05, "pelvis dropped"
    assert up[2] > np.cos(np.deg2rad(5.0)), "pelvis tilted more than 5 degrees"
    weight = description.total_mass * description.gravity
    assert abs(np.mean(summed_fz) - weight) < 0.01 * weight
