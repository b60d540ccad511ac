"""Floating-base dynamics in minimal coordinates, contact Jacobians and the impact map."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from exostab.gait.contact import impact_map, stance_acceleration
from exostab.gait.dynamics import build_floating_base_dynamics, qpos_from_coordinates, qvel_from_coordinates
from exostab.model.standing import standing_configuration

SEEDS = range(10)


@pytest.fixture(scope="module")
def dynamics(description):
    return build_floating_base_dynamics(description)


def random_coordinates(description, seed, height=3.0):
    rng = np.random.default_rng(seed)
    x = np.concatenate(
        [
            rng.uniform(-1, 1, 2),
            [height],
            rng.uniform(-0.5, 0.5, 3),
            [rng.uniform(*joint.range) for joint in description.joints],
        ]
    )
    return x, rng.normal(size=x.size)


def velocity_map(x):
    """Numeric T with qvel_mujoco = T(x) ẋ (built column by column)."""
    return np.array([qvel_from_coordinates(x, e) for e in np.eye(x.size)]).T


@pytest.mark.parametrize("seed", SEEDS)
def test_free_dynamics_match_mujoco(description, mujoco_model, dynamics, seed):
    """Zero-torque accelerations from M_x, h_x equal MuJoCo's qacc (base far above the floor),
    with qacc = T ẍ + Ṫ ẋ and Ṫ ẋ by central differences (step 1e-6)."""
    x, xd = random_coordinates(description, seed)
    data = mujoco.MjData(mujoco_model)
    data.qpos[:], data.qvel[:] = qpos_from_coordinates(x), qvel_from_coordinates(x, xd)
    mujoco.mj_forward(mujoco_model, data)
    assert data.ncon == 0
    mass = np.array(dynamics.mass_matrix(x))
    xdd = np.linalg.solve(mass, -np.array(dynamics.bias(x, xd)).ravel())
    eps = 1e-6
    map_dot_xd = (velocity_map(x + eps * xd) - velocity_map(x - eps * xd)) / (2 * eps) @ xd
    predicted = velocity_map(x) @ xdd + map_dot_xd
    assert np.abs(predicted - data.qacc).max() / np.abs(data.qacc).max() < 1e-7
    np.testing.assert_allclose(mass, mass.T, atol=1e-12)
    assert np.linalg.eigvalsh(mass).min() > 0


def rotation_log(rotation):
    angle = np.arccos(np.clip((np.trace(rotation) - 1) / 2, -1, 1))
    skew = (rotation - rotation.T) / 2
    vector = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
    return vector if angle < 1e-12 else vector * angle / np.sin(angle)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("side", ["left", "right"])
def test_contact_jacobian_matches_finite_differences(description, dynamics, seed, side):
    """J_c ẋ is the sole twist in the sole frame; J̇_c ẋ the derivative of J_c ẋ along ẋ.
    Central differences with step 1e-6; tolerance 1e-6 relative."""
    x, xd = random_coordinates(description, seed)
    eps = 1e-6
    position = lambda z: np.array(dynamics.sole_position[side](z)).ravel()  # noqa: E731
    rotation = lambda z: np.array(dynamics.sole_rotation[side](z))  # noqa: E731
    linear_world = (position(x + eps * xd) - position(x - eps * xd)) / (2 * eps)
    angular_world = rotation_log(rotation(x + eps * xd) @ rotation(x - eps * xd).T) / (2 * eps)
    twist = np.concatenate([rotation(x).T @ linear_world, rotation(x).T @ angular_world])
    jacobian = np.array(dynamics.contact_jacobian[side](x))
    assert np.abs(jacobian @ xd - twist).max() / np.abs(twist).max() < 1e-6
    jacobian_step = lambda z: np.array(dynamics.contact_jacobian[side](z)) @ xd  # noqa: E731
    drift_fd = (jacobian_step(x + eps * xd) - jacobian_step(x - eps * xd)) / (2 * eps)
    drift = np.array(dynamics.contact_drift[side](x, xd)).ravel()
    assert np.abs(drift - drift_fd).max() / np.abs(drift_fd).max() < 1e-6


def standing_coordinates(description):
    qpos = standing_configuration(description).qpos
    return np.concatenate([qpos[:3], np.zeros(3), qpos[7:]])  # the standing pose has an upright base


def test_static_single_support_wrench_carries_the_weight_under_the_com(description, dynamics):
    """Holding a static pose on the left foot: the wrench solving the contact dynamics with the
    torques from inverse dynamics supports m·g, and its COP is the COM's ground projection."""
    x = standing_coordinates(description)
    xd = np.zeros_like(x)
    bias = np.array(dynamics.bias(x, xd)).ravel()
    jacobian = np.array(dynamics.contact_jacobian["left"](x))
    # Static inverse dynamics: B u + J_cᵀ λ = h.
    unknowns = np.linalg.solve(np.hstack([dynamics.actuation, jacobian.T]), bias)
    torque = unknowns[:12]
    result = stance_acceleration(dynamics, x, xd, torque, "left")
    assert np.abs(result.xdd).max() < 1e-8
    weight = description.total_mass * description.gravity
    assert abs(result.wrench[2] - weight) < 1e-8 * weight
    rotation = np.array(dynamics.sole_rotation["left"](x))
    sole = np.array(dynamics.sole_position["left"](x)).ravel()
    com_in_sole = rotation.T @ (np.array(dynamics.com(x)).ravel() - sole)
    cop = np.array([-result.wrench[4], result.wrench[3]]) / result.wrench[2]
    np.testing.assert_allclose(cop, com_in_sole[:2], atol=1e-9)


@pytest.mark.parametrize("seed", SEEDS)
def test_impact_map_invariants(description, dynamics, seed):
    x, xd = random_coordinates(description, seed)
    result = impact_map(dynamics, x, xd, "right")
    jacobian = np.array(dynamics.contact_jacobian["right"](x))
    assert np.abs(jacobian @ result.xd_post).max() < 1e-9 * max(1.0, np.abs(xd).max())
    assert result.kinetic_energy_post <= result.kinetic_energy_pre * (1 + 1e-12)
    again = impact_map(dynamics, x, result.xd_post, "right")
    np.testing.assert_allclose(again.xd_post, result.xd_post, atol=1e-9)
    np.testing.assert_allclose(again.impulse, 0.0, atol=1e-7)
