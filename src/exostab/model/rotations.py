"""Orientation conventions in NumPy: roll-pitch-yaw with ``R = Rz(yaw) Ry(pitch) Rx(roll)``,
quaternions (w, x, y, z), and the map from rpy rates to the base-frame angular velocity.

The CasADi counterparts used by the optimiser are in :mod:`exostab.gait.dynamics`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from exostab.model.description import quat_to_matrix


def rotation_from_rpy(rpy: Sequence[float]) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) for ``rpy = (roll, pitch, yaw)`` in [rad]."""
    roll, pitch, yaw = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = (
        np.cos(roll),
        np.sin(roll),
        np.cos(pitch),
        np.sin(pitch),
        np.cos(yaw),
        np.sin(yaw),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rpy_from_rotation(rotation: np.ndarray) -> np.ndarray:
    """(roll, pitch, yaw) in [rad] of R = Rz Ry Rx; pitch in [−π/2, π/2], roll and yaw in (−π, π]."""
    # atan2 of sine and cosine (not arcsin) keeps full precision near pitch = ±π/2. math.atan2
    # (libm), not np.arctan2: on AVX-512 machines numpy's arctan2 takes SIMD loops that differ
    # from libm in the last bit on ≈ 8 % of inputs, and the compiled kernel calls libm (its
    # bit-equality with this reference rests on it). np.hypot is libm's hypot on every machine;
    # math.hypot is CPython's own and differs.
    return np.array(
        [
            math.atan2(rotation[2, 1], rotation[2, 2]),
            math.atan2(-rotation[2, 0], np.hypot(rotation[0, 0], rotation[1, 0])),
            math.atan2(rotation[1, 0], rotation[0, 0]),
        ]
    )


def quat_wxyz_from_rotation(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix.

    The branch-on-the-largest-diagonal method of MuJoCo's ``mju_mat2Quat`` (same branches, same
    signs), in NumPy so that this module (used by the controller) does not load MuJoCo;
    ``tests/test_rotations.py`` checks it against ``mju_mat2Quat``."""
    m = np.asarray(rotation, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        w = 0.5 * np.sqrt(trace + 1.0)
        quat = np.array(
            [w, (m[2, 1] - m[1, 2]) / (4 * w), (m[0, 2] - m[2, 0]) / (4 * w), (m[1, 0] - m[0, 1]) / (4 * w)]
        )
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        x = 0.5 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        quat = np.array(
            [(m[2, 1] - m[1, 2]) / (4 * x), x, (m[0, 1] + m[1, 0]) / (4 * x), (m[0, 2] + m[2, 0]) / (4 * x)]
        )
    elif m[1, 1] > m[2, 2]:
        y = 0.5 * np.sqrt(1.0 - m[0, 0] + m[1, 1] - m[2, 2])
        quat = np.array(
            [(m[0, 2] - m[2, 0]) / (4 * y), (m[0, 1] + m[1, 0]) / (4 * y), y, (m[1, 2] + m[2, 1]) / (4 * y)]
        )
    else:
        z = 0.5 * np.sqrt(1.0 - m[0, 0] - m[1, 1] + m[2, 2])
        quat = np.array(
            [(m[1, 0] - m[0, 1]) / (4 * z), (m[0, 2] + m[2, 0]) / (4 * z), (m[1, 2] + m[2, 1]) / (4 * z), z]
        )
    return quat / np.linalg.norm(quat)


def quat_wxyz_from_rpy(rpy: Sequence[float]) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of ``R = Rz(yaw) Ry(pitch) Rx(roll)``, rpy in [rad]."""
    return quat_wxyz_from_rotation(rotation_from_rpy(rpy))


def rpy_from_quat_wxyz(quat_wxyz: Sequence[float]) -> np.ndarray:
    """(roll, pitch, yaw) in [rad] of a (w, x, y, z) quaternion (normalised first)."""
    return rpy_from_rotation(quat_to_matrix(np.asarray(quat_wxyz, dtype=float)))


def body_rate_matrix(rpy: Sequence[float]) -> np.ndarray:
    """E with ``ω_base = E(rpy) · d(rpy)/dt`` (angular velocity in the base frame, [rad/s])."""
    roll, pitch = float(rpy[0]), float(rpy[1])
    return np.array(
        [
            [1.0, 0.0, -np.sin(pitch)],
            [0.0, np.cos(roll), np.sin(roll) * np.cos(pitch)],
            [0.0, -np.sin(roll), np.cos(roll) * np.cos(pitch)],
        ]
    )


def rotation_angle(rotation_a: np.ndarray, rotation_b: np.ndarray) -> float:
    """Geodesic distance in [rad] between two rotation matrices (accurate at small angles)."""
    relative = rotation_a.T @ rotation_b
    skew = relative - relative.T
    sine = 0.5 * np.linalg.norm([skew[2, 1], skew[0, 2], skew[1, 0]])
    cosine = 0.5 * (np.trace(relative) - 1.0)
    return math.atan2(sine, cosine)
