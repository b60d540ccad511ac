"""Orientation helpers: round trips and the rpy-rate map against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from exostab.model.description import quat_to_matrix
from exostab.model.rotations import (
    body_rate_matrix,
    quat_wxyz_from_rpy,
    rotation_angle,
    rotation_from_rpy,
    rpy_from_quat_wxyz,
    rpy_from_rotation,
)


@pytest.mark.parametrize("seed", range(10))
def test_round_trips(seed):
    rng = np.random.default_rng(seed)
    rpy = rng.uniform([-np.pi, -1.5, -np.pi], [np.pi, 1.5, np.pi])
    np.testing.assert_allclose(rpy_from_rotation(rotation_from_rpy(rpy)), rpy, atol=1e-12)
    np.testing.assert_allclose(rpy_from_quat_wxyz(quat_wxyz_from_rpy(rpy)), rpy, atol=1e-12)
    np.testing.assert_allclose(quat_to_matrix(quat_wxyz_from_rpy(rpy)), rotation_from_rpy(rpy), atol=1e-12)


@pytest.mark.parametrize("seed", range(10))
def test_body_rate_matrix_matches_finite_differences(seed):
    """ω_base = E(rpy) ṙpy: compare with the skew part of Rᵀ Ṙ by central differences (1e-6)."""
    rng = np.random.default_rng(seed)
    rpy, rates = rng.uniform(-1.0, 1.0, 3), rng.normal(size=3)
    eps = 1e-6
    rotation_dot = (rotation_from_rpy(rpy + eps * rates) - rotation_from_rpy(rpy - eps * rates)) / (2 * eps)
    skew = rotation_from_rpy(rpy).T @ rotation_dot
    omega = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
    np.testing.assert_allclose(body_rate_matrix(rpy) @ rates, omega, atol=1e-8)


def test_rotation_angle():
    assert rotation_angle(np.eye(3), rotation_from_rpy([0.0, 0.0, 0.3])) == pytest.approx(0.3, abs=1e-12)
    assert rotation_angle(np.eye(3), rotation_from_rpy([1e-9, 0.0, 0.0])) == pytest.approx(1e-9, rel=1e-6)


def test_quaternion_of_a_rotation_is_mujocos():
    """The NumPy port of mju_mat2Quat, on random rotations and the four branch corner cases."""
    import mujoco
    from scipy.spatial.transform import Rotation

    from exostab.model.rotations import quat_wxyz_from_rotation

    rotations = list(Rotation.random(2000, random_state=3).as_matrix())
    rotations += [
        np.eye(3),
        np.diag([1.0, -1.0, -1.0]),
        np.diag([-1.0, 1.0, -1.0]),
        np.diag([-1.0, -1.0, 1.0]),
    ]
    for rotation in rotations:
        expected = np.zeros(4)
        mujoco.mju_mat2Quat(expected, rotation.ravel())
        assert np.abs(quat_wxyz_from_rotation(rotation) - expected).max() < 1e-14


def test_the_controller_does_not_load_mujoco():
    """STYLE.md: the controller and its imports know nothing of the simulator."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "import exostab.control.controller, exostab.control.pose_hold, exostab.control.hip_regulator\n"
        "import exostab.control.com_estimator\n"
        "assert 'mujoco' not in sys.modules, 'mujoco was imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
