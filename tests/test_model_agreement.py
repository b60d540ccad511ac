"""MuJoCo, Pinocchio and adam (CasADi) built from the generated MJCF/URDF agree.

20 seeded random configurations and velocities; every quantity to 1e-9 relative (to the
largest entry of the reference quantity, or to 1 m for positions). The free-flyer convention
differences are handled by :mod:`exostab.model.floating_base`.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from exostab.model import floating_base as fb
from exostab.model.backends import build_adam, build_pinocchio

pin = pytest.importorskip("pinocchio", reason="Pinocchio is in the 'test' extra")

TOLERANCE = 1e-9
SEEDS = range(20)


def random_state(model, description, seed):
    rng = np.random.default_rng(seed)
    qpos = np.zeros(model.nq)
    qpos[:3] = rng.uniform(-1.0, 1.0, 3)
    quat = rng.normal(size=4)
    qpos[3:7] = quat / np.linalg.norm(quat)
    qpos[7:] = [rng.uniform(*joint.range) for joint in description.joints]
    qvel = rng.normal(scale=1.0, size=model.nv)
    return qpos, qvel


def relative(a, b, scale=None):
    scale = np.abs(b).max() if scale is None else scale
    return np.abs(np.asarray(a) - np.asarray(b)).max() / max(scale, 1e-300)


@pytest.fixture(scope="module")
def backends(description):
    pin_model, pin_data = build_pinocchio(description)
    kindyn = build_adam(description)
    return pin_model, pin_data, kindyn


def frame_names(description):
    names = [imu.name for imu in description.imus]
    for foot in description.feet:
        names.append(foot.sole_frame_name)
        names += [cell.name for cell in foot.load_cells]
    return names


def test_total_mass_agrees(description, mujoco_model, backends):
    pin_model, _, kindyn = backends
    assert relative(mujoco_model.body_subtreemass[1], description.total_mass) < TOLERANCE
    assert relative(pin.computeTotalMass(pin_model), description.total_mass) < TOLERANCE
    assert relative(float(kindyn.get_total_mass()), description.total_mass) < TOLERANCE


@pytest.mark.parametrize("seed", SEEDS)
def test_dynamics_and_frames_agree(description, mujoco_model, backends, seed):
    pin_model, pin_data, kindyn = backends
    qpos, qvel = random_state(mujoco_model, description, seed)
    data = mujoco.MjData(mujoco_model)
    data.qpos[:], data.qvel[:] = qpos, qvel
    mujoco.mj_forward(mujoco_model, data)

    mass_mujoco = np.zeros((mujoco_model.nv, mujoco_model.nv))
    mujoco.mj_fullM(mujoco_model, data, mass_mujoco)
    velocity_map = fb.velocity_map(qpos)
    q, v = fb.qpos_mujoco_to_pinocchio(qpos), fb.qvel_mujoco_to_pinocchio(qpos, qvel)

    mass_pin = pin.crba(pin_model, pin_data, q)
    mass_pin = np.triu(mass_pin) + np.triu(mass_pin, 1).T
    assert relative(velocity_map.T @ mass_mujoco @ velocity_map, mass_pin) < TOLERANCE

    bias_pin = pin.nonLinearEffects(pin_model, pin_data, q, v)
    bias_from_mujoco = fb.bias_mujoco_to_pinocchio(qpos, qvel, mass_mujoco, data.qfrc_bias.copy())
    assert relative(bias_from_mujoco, bias_pin) < TOLERANCE

    transform = fb.base_transform(qpos)
    mass_adam = np.array(kindyn.mass_matrix_fun()(transform, qpos[7:]))
    bias_adam = np.array(kindyn.bias_force_fun()(transform, qpos[7:], v[:6], v[6:])).ravel()
    assert relative(mass_adam, mass_pin) < TOLERANCE
    assert relative(bias_adam, bias_pin) < TOLERANCE

    com_pin = pin.centerOfMass(pin_model, pin_data, q)
    com_adam = np.array(kindyn.CoM_position_fun()(transform, qpos[7:])).ravel()
    assert relative(com_pin, data.subtree_com[1], scale=1.0) < TOLERANCE
    assert relative(com_adam, data.subtree_com[1], scale=1.0) < TOLERANCE

    pin.framesForwardKinematics(pin_model, pin_data, q)
    for name in frame_names(description):
        site = data.site(name)
        pose_pin = pin_data.oMf[pin_model.getFrameId(name)]
        pose_adam = np.array(kindyn.forward_kinematics_fun(name)(transform, qpos[7:]))
        rotation_mujoco = site.xmat.reshape(3, 3)
        assert relative(pose_pin.translation, site.xpos, scale=1.0) < TOLERANCE, name
        assert relative(pose_pin.rotation, rotation_mujoco, scale=1.0) < TOLERANCE, name
        assert relative(pose_adam[:3, 3], site.xpos, scale=1.0) < TOLERANCE, name
        assert relative(pose_adam[:3, :3], rotation_mujoco, scale=1.0) < TOLERANCE, name


def test_velocity_convention_is_not_trivial(description, mujoco_model):
    """Guard against a vacuous agreement: at a rotated base, skipping the velocity map must
    make the mass matrices disagree."""
    qpos, _ = random_state(mujoco_model, description, 0)
    data = mujoco.MjData(mujoco_model)
    data.qpos[:] = qpos
    mujoco.mj_forward(mujoco_model, data)
    mass_mujoco = np.zeros((mujoco_model.nv, mujoco_model.nv))
    mujoco.mj_fullM(mujoco_model, data, mass_mujoco)
    velocity_map = fb.velocity_map(qpos)
    assert relative(velocity_map.T @ mass_mujoco @ velocity_map, mass_mujoco) > 1e-3
