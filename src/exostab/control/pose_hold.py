"""Holding a static single-support pose with the stance-ankle components (paper Fig. 9-11).

The paper tests the stance-foot components alone on the static one-leg balance pose: every
joint is PD-held at the pose, and the stance ankle is switched between

- plain joint PD on its two angles (the baseline),
- ``pelvis_loop``: PD on the pelvis roll/pitch error from the pelvis IMU, mapped through the
  ankle axes (:func:`~exostab.control.pelvis_loop.pelvis_loop_correction`), so the body above
  the ankle keeps its orientation when the ground under the foot tilts;
- ``cop_filter``: the stance-ankle torques are saturated so the COP implied by the load cells
  stays inside the sole (:class:`~exostab.control.cop_filter.CopFilter`), so a push cannot
  make the ankle roll the foot off the ground.

Like the walking controller this is a plain class: ``step(reading, dt) -> PoseHoldCommand``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from exostab.control.ankle_kinematics import AnkleGeometry
from exostab.control.pelvis_loop import PelvisImu
from exostab.control.sensors import SensorReading
from exostab.control.stance_ankle import StanceAnkle
from exostab.model.description import ExoDescription, quat_to_matrix


@dataclass(frozen=True)
class PoseHoldConfig:
    """stance: the side on the ground; pelvis_loop, cop_filter: the stance-ankle components;
    cop_alpha [-]: sole shrink factor; pelvis_kp_scale, pelvis_kd_scale [-]: pelvis-loop gains
    relative to the ankle joint gains (the walking controller's defaults)."""

    stance: str = "right"
    pelvis_loop: bool = False
    cop_filter: bool = False
    cop_alpha: float = 0.8
    pelvis_kp_scale: float = 0.5
    pelvis_kd_scale: float = 1.0


@dataclass(frozen=True)
class PoseHoldCommand:
    """torques (12,) [N·m] within the limits; cop_saturated: the filter changed the stance
    torques; cop_commanded, cop_applied: (x, y) in the stance foot frame [m] (NaN when off or
    the foot is unloaded)."""

    torques: np.ndarray
    cop_saturated: bool
    cop_commanded: tuple[float, float]
    cop_applied: tuple[float, float]


class PoseHoldController:
    """Hold ``joint_targets`` (12,) [rad] with the stance-ankle components of ``config``;
    ``pelvis_rpy_target`` (3,) [rad] is the pelvis-loop setpoint (the pose's own orientation)."""

    def __init__(
        self,
        description: ExoDescription,
        joint_targets: np.ndarray,
        pelvis_rpy_target: np.ndarray,
        config: PoseHoldConfig | None = None,
    ) -> None:
        self.config = config or PoseHoldConfig()
        if self.config.stance not in ("left", "right"):
            raise ValueError(f"stance: expected 'left' or 'right', got {self.config.stance!r}")
        joints = description.joints
        self.joint_targets = np.asarray(joint_targets, dtype=float)
        self.pelvis_rpy_target = np.asarray(pelvis_rpy_target, dtype=float)
        self.kp = np.array([j.kp for j in joints])
        self.kd = np.array([j.kd for j in joints])
        self.torque_limit = np.array([j.torque_limit for j in joints])
        geometry = AnkleGeometry.from_description(description, self.config.stance)
        self.ankle = [geometry.index_sagittal, geometry.index_henke]
        self.stance_ankle = StanceAnkle(
            description,
            self.config.stance,
            self.kp,
            self.kd,
            self.config.pelvis_loop,
            self.config.cop_filter,
            self.config.cop_alpha,
            self.config.pelvis_kp_scale,
            self.config.pelvis_kd_scale,
        )
        self.kinematics = self.stance_ankle.kinematics
        self.cop = self.stance_ankle.cop
        self.pelvis_imu = PelvisImu(description)

    def step(self, reading: SensorReading, dt: float = 0.001) -> PoseHoldCommand:
        """Torques for one tick; ``dt`` [s] is unused (static targets), kept for the interface."""
        q, v = reading.joint_positions, reading.joint_velocities
        torques = self.kp * (self.joint_targets - q) - self.kd * v
        stance = self.config.stance
        ankle_torques, result = self.stance_ankle.torques(
            reading,
            lambda: torques[self.ankle],
            lambda: self.kinematics.rotation_shank_from_imu(
                quat_to_matrix(reading.imus[f"{stance}_tibia_imu"].quat)
            ),
            lambda: self.pelvis_imu.state(reading.imus["pelvis_imu"]),
            self.pelvis_rpy_target,
            np.zeros(3),
        )
        torques[self.ankle] = ankle_torques
        saturated, commanded, applied = False, (np.nan, np.nan), (np.nan, np.nan)
        if result is not None:
            saturated, commanded, applied = result.saturated, result.cop_commanded, result.cop_applied
        torques = np.clip(np.nan_to_num(torques), -self.torque_limit, self.torque_limit)
        return PoseHoldCommand(torques, saturated, commanded, applied)
