"""Pelvis orientation closed through the stance ankle (paper Sec. III-B, "closing the loop").

With the stance foot fixed on the ground, turning the sagittal and Henke ankle joints by
(q̇_sa, q̇_ha) turns everything above the ankle by −(s q̇_sa + a q̇_ha) in the world, with s, a
the two ankle axes in the world. So a pelvis roll/pitch error (about the world's x and y) maps
to ankle-joint corrections through the 2 × 2 matrix −[s a] restricted to (x, y). The controller
then applies its ankle PD gains to those corrections instead of to the ankle-angle errors.
"""

from __future__ import annotations

import math

import numpy as np

from exostab.control.fixed_order import apply3, times3
from exostab.control.sensors import ImuReading
from exostab.model.description import ExoDescription, quat_to_matrix
from exostab.model.rotations import rpy_from_rotation


class PelvisImu:
    """The pelvis orientation from the ``pelvis_imu`` (mounted on the pelvis body, possibly
    rotated in it)."""

    def __init__(self, description: ExoDescription) -> None:
        imu = next(imu for imu in description.imus if imu.name == "pelvis_imu")
        if imu.body != description.root.name:
            raise ValueError("pelvis_imu must be on the pelvis body")
        self._rotation_imu_to_pelvis = quat_to_matrix(imu.quat).T

    def correct_bias(self, bias: np.ndarray) -> None:
        """Read the IMU through a known orientation bias B (R_measured = R_true · B, IMU frame),
        e.g. a standing calibration's."""
        self._rotation_imu_to_pelvis = np.asarray(bias, dtype=float).T @ self._rotation_imu_to_pelvis

    def state(self, reading: ImuReading) -> tuple[np.ndarray, np.ndarray]:
        """Pelvis (roll, pitch, yaw) [rad] and angular velocity in the world [rad/s]."""
        rotation_imu_to_world = quat_to_matrix(reading.quat)
        return (
            rpy_from_rotation(times3(rotation_imu_to_world, self._rotation_imu_to_pelvis)),
            apply3(rotation_imu_to_world, np.asarray(reading.gyro, dtype=float)),
        )


SINGULAR = 1e-9
"""|det| [-] of the 2 × 2 ankle-axis map below which :func:`solve2` returns no correction."""


def solve2(matrix: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """2 × 2 linear solve by Cramer's rule (numpy's general solver costs ~15 µs per call)."""
    (a, b), (c, d) = matrix.tolist()
    v0, v1 = vector.tolist()
    determinant = a * d - b * c
    if not abs(determinant) > SINGULAR:
        # The ankle axes are (nearly) vertical, or NaN: no pelvis correction through them.
        return np.zeros(2)
    return np.array([(d * v0 - b * v1) / determinant, (a * v1 - c * v0) / determinant])


def pelvis_loop_correction(
    rpy_pelvis: np.ndarray,
    angular_velocity_pelvis_in_world: np.ndarray,
    setpoint_rpy: np.ndarray,
    setpoint_rate: np.ndarray,
    axis_sagittal_in_world: np.ndarray,
    axis_henke_in_world: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Ankle-joint corrections (sagittal, Henke) in [rad] and their rates in [rad/s] that
    remove the pelvis roll/pitch error.

    rpy_pelvis: measured (roll, pitch, yaw) [rad]; angular_velocity_pelvis_in_world [rad/s];
    setpoint_rpy (roll, pitch, …) [rad] and setpoint_rate [rad/s] are in the pelvis's heading
    frame (the gait yaws a few degrees), rotated here to world axes.
    """
    yaw_c, yaw_s = math.cos(rpy_pelvis[2]), math.sin(rpy_pelvis[2])
    error_local = np.asarray(setpoint_rpy[:2]) - np.asarray(rpy_pelvis[:2])
    rate_local = np.asarray(setpoint_rate[:2])
    error = np.array(
        [yaw_c * error_local[0] - yaw_s * error_local[1], yaw_s * error_local[0] + yaw_c * error_local[1]]
    )
    error_rate = (
        np.array(
            [yaw_c * rate_local[0] - yaw_s * rate_local[1], yaw_s * rate_local[0] + yaw_c * rate_local[1]]
        )
        - np.asarray(angular_velocity_pelvis_in_world)[:2]
    )
    jacobian = -np.array(
        [
            [axis_sagittal_in_world[0], axis_henke_in_world[0]],
            [axis_sagittal_in_world[1], axis_henke_in_world[1]],
        ]
    )
    return solve2(jacobian, error), solve2(jacobian, error_rate)
