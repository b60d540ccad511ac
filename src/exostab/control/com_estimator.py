"""COM state from the robot's own sensors (issue 11, part 3): encoders, the pelvis IMU and the
stance leg (from the controller's impact logic / load cells), no simulator truth.

Position: forward kinematics of the description (NumPy, every body's pose in the pelvis frame)
gives the whole-body COM and the stance sole origin in the pelvis frame; the pelvis IMU's
orientation turns their difference into world axes:

    r = R_world_pelvis · (c_pelvis(q) − s_pelvis(q)),

the COM relative to the stance sole, the quantity step-to-step laws (H-LIP) act on. It assumes
the model's masses (a heavier user biases it) and rigid links (the hip and ankle flexibility of
the reality gap is invisible to the encoders).

Velocity, ``velocity="kinematic"``: the derivative of r from the encoder velocities and the
pelvis gyro, with no differencing in time,

    ṙ = R_world_pelvis · (ω_pelvis × r_pelvis + ∂r_pelvis/∂q · q̇),

the joint part by a central difference of the FK along q̇ (the same model assumptions as the
position), then the same low-pass. Differencing r at 1 kHz amplifies the IMU's orientation noise
(2e-3 rad on ``hardware``: ≈ 1.7 m/s per tick before the filter); the gyro and encoder
velocities carry a few mm/s of noise instead.

Velocity, ``velocity="difference"`` (the default, as before): the time derivative of r by a
backward difference over the control period, low-passed by a first-order filter (time constant
``velocity_time_constant``, 20 ms by default: chosen to reject encoder quantisation and IMU
noise at 1 kHz while lagging a 1 s step by 2 %). At a leg swap r jumps to the new stance sole, so
that tick is not differenced; the filtered velocity carries over (relative to a planted sole the
COM velocity is the world one, continuous at the swap).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exostab.control.ankle_kinematics import skew
from exostab.control.fixed_order import apply3, cross3, row_times, times3
from exostab.model.description import ExoDescription, quat_to_matrix


@dataclass(frozen=True)
class ComState:
    """COM relative to the stance sole origin, world axes: position [m], velocity [m/s]."""

    position: np.ndarray
    velocity: np.ndarray


class BodyKinematics:
    """Every body's pose in the pelvis (root) frame as a function of the 12 joints (NumPy FK)."""

    def __init__(self, description: ExoDescription) -> None:
        names = description.joint_names
        self._bodies = []
        index_of = {body.name: i for i, body in enumerate(description.bodies)}
        for body in description.bodies[1:]:
            axis = np.asarray(body.joint.axis, dtype=float) if body.joint is not None else np.zeros(3)
            norm = np.linalg.norm(axis)
            axis_skew = skew(axis / norm) if norm > 0 else np.zeros((3, 3))
            self._bodies.append(
                (
                    index_of[body.parent],
                    quat_to_matrix(body.quat),
                    np.asarray(body.pos, dtype=float),
                    axis_skew,
                    axis_skew @ axis_skew,
                    names.index(body.joint.name) if body.joint is not None else None,
                )
            )
        self.masses = np.array([body.inertial.mass for body in description.bodies])
        self.coms_in_body = np.array(
            [np.asarray(body.inertial.com, dtype=float) for body in description.bodies]
        )
        self.total_mass = float(self.masses.sum())
        self.index = index_of

    def poses(self, joint_positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rotations (n, 3, 3), positions (n, 3)) of every body in the pelvis frame."""
        n = len(self._bodies) + 1
        rotations = np.empty((n, 3, 3))
        positions = np.empty((n, 3))
        rotations[0], positions[0] = np.eye(3), np.zeros(3)
        for k, (parent, fixed, offset, axis_skew, axis_skew_squared, joint) in enumerate(
            self._bodies, start=1
        ):
            rotation = times3(rotations[parent], fixed)
            if joint is not None:
                angle = float(joint_positions[joint])
                rotation = times3(
                    rotation,
                    np.eye(3) + np.sin(angle) * axis_skew + (1 - np.cos(angle)) * axis_skew_squared,
                )
            rotations[k] = rotation
            positions[k] = positions[parent] + apply3(rotations[parent], offset)
        return rotations, positions

    def com_in_pelvis(self, rotations: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """Whole-body COM [m] in the pelvis frame from :meth:`poses`."""
        c = self.coms_in_body
        # Each body's rotation @ its COM, summed in a fixed order, (0 + 2) + 1: numpy's einsum
        # summed so on the machines measured (two SIMD lanes), but its order is the CPU's choice,
        # and the compiled phase lock writes this sum out (exostab.control.kernel).
        rotated = (rotations[:, :, 0] * c[:, None, 0] + rotations[:, :, 2] * c[:, None, 2]) + (
            rotations[:, :, 1] * c[:, None, 1]
        )
        coms = positions + rotated
        return row_times(self.masses, coms) / self.total_mass


class ComEstimator:
    """Estimates :class:`ComState` at each control tick (see the module docstring).

    axes: 'world' (default) or 'stance_heading' (see :meth:`position`)."""

    def __init__(
        self,
        description: ExoDescription,
        velocity_time_constant: float = 0.02,
        axes: str = "world",
        heading_offset: dict[str, float] | None = None,
        velocity: str = "difference",
    ) -> None:
        if axes not in ("world", "stance_heading"):
            raise ValueError(f"axes: expected 'world' or 'stance_heading', got {axes!r}")
        if velocity not in ("difference", "kinematic"):
            raise ValueError(f"velocity: expected 'difference' or 'kinematic', got {velocity!r}")
        self.axes = axes
        self.velocity_mode = velocity
        self.heading_offset = dict(heading_offset or {})
        self.kinematics = BodyKinematics(description)
        self._feet = {
            foot.side: (self.kinematics.index[foot.body], foot.position_sole_in_foot)
            for foot in description.feet
        }
        imu = next(imu for imu in description.imus if imu.name == "pelvis_imu")
        self._rotation_imu_in_pelvis = quat_to_matrix(imu.quat)
        self.time_constant = velocity_time_constant
        self.reset()

    def reset(self) -> None:
        """Forget the velocity history (call at a leg swap or a new walk)."""
        self._last: tuple[float, np.ndarray, str] | None = None
        self._velocity = np.zeros(3)
        self._heading = 0.0

    def position(self, joint_positions: np.ndarray, quat_pelvis_imu: np.ndarray, stance: str) -> np.ndarray:
        """COM − stance sole origin [m] in world axes, or in the stance sole's heading axes
        (``axes="stance_heading"``: world axes turned by the sole's yaw minus
        ``heading_offset[stance]`` [rad], e.g. the foot's toe-out, so that x is the walking
        direction whichever foot is down)."""
        return self._position_and_heading(joint_positions, quat_pelvis_imu, stance)[0]

    def _offset_in_pelvis(self, joint_positions: np.ndarray, stance: str) -> tuple[np.ndarray, np.ndarray]:
        """(COM − stance sole in the pelvis frame [m], the stance foot's rotation in the pelvis)."""
        rotations, positions = self.kinematics.poses(joint_positions)
        body, sole_in_foot = self._feet[stance]
        sole = positions[body] + apply3(rotations[body], sole_in_foot)
        return self.kinematics.com_in_pelvis(rotations, positions) - sole, rotations[body]

    def _position_and_heading(
        self, joint_positions: np.ndarray, quat_pelvis_imu: np.ndarray, stance: str
    ) -> tuple[np.ndarray, float]:
        offset_in_pelvis, rotation_foot = self._offset_in_pelvis(joint_positions, stance)
        rotation_pelvis_in_world = times3(quat_to_matrix(quat_pelvis_imu), self._rotation_imu_in_pelvis.T)
        offset = apply3(rotation_pelvis_in_world, offset_in_pelvis)
        if self.axes == "world":
            return offset, 0.0
        rotation_sole_in_world = times3(rotation_pelvis_in_world, rotation_foot)
        yaw = math.atan2(rotation_sole_in_world[1, 0], rotation_sole_in_world[0, 0])
        yaw -= self.heading_offset.get(stance, 0.0)
        return _yawed(offset, -yaw), yaw

    def kinematic_velocity(
        self,
        joint_positions: np.ndarray,
        joint_velocities: np.ndarray,
        quat_pelvis_imu: np.ndarray,
        gyro_pelvis_imu: np.ndarray,
        stance: str,
        heading: float = 0.0,
    ) -> np.ndarray:
        """ṙ [m/s] from encoders and the pelvis gyro (module docstring), in world axes turned by
        −``heading`` [rad]."""
        step = VELOCITY_STEP
        q = np.asarray(joint_positions, dtype=float)
        qd = np.asarray(joint_velocities, dtype=float)
        offset, _ = self._offset_in_pelvis(q, stance)
        ahead, _ = self._offset_in_pelvis(q + step * qd, stance)
        behind, _ = self._offset_in_pelvis(q - step * qd, stance)
        rate_in_pelvis = (ahead - behind) / (2.0 * step)
        # Products in fixed_order's order, as the compiled kernel does them.
        omega_pelvis = apply3(self._rotation_imu_in_pelvis, np.asarray(gyro_pelvis_imu, dtype=float))
        rotation_pelvis_in_world = times3(quat_to_matrix(quat_pelvis_imu), self._rotation_imu_in_pelvis.T)
        velocity = apply3(rotation_pelvis_in_world, cross3(omega_pelvis, offset) + rate_in_pelvis)
        return velocity if self.axes == "world" else _yawed(velocity, -heading)

    def update(
        self,
        time: float,
        joint_positions: np.ndarray,
        quat_pelvis_imu: np.ndarray,
        stance: str,
        joint_velocities: np.ndarray | None = None,
        gyro_pelvis_imu: np.ndarray | None = None,
    ) -> ComState:
        """The state at ``time`` [s]: position now, filtered velocity. ``joint_velocities``
        [rad/s] and ``gyro_pelvis_imu`` [rad/s, IMU frame]: needed by ``velocity="kinematic"``."""
        position, heading = self._position_and_heading(joint_positions, quat_pelvis_imu, stance)
        if self.velocity_mode == "kinematic":
            if joint_velocities is None or gyro_pelvis_imu is None:
                raise ValueError("velocity='kinematic' needs joint_velocities and gyro_pelvis_imu")
            raw = self.kinematic_velocity(
                joint_positions, joint_velocities, quat_pelvis_imu, gyro_pelvis_imu, stance, heading
            )
            if self._last is None or time <= self._last[0]:
                self._velocity = raw
            else:
                dt = time - self._last[0]
                self._velocity = self._velocity + dt / (self.time_constant + dt) * (raw - self._velocity)
            self._last = (time, position, stance)
            self._heading = heading
            return ComState(position, self._velocity.copy())
        if self._last is not None and self._last[2] != stance:
            # New stance frame: carry the velocity over into its axes.
            self._velocity = _yawed(self._velocity, self._heading - heading)
        elif self._last is not None and time > self._last[0]:
            dt = time - self._last[0]
            raw = (position - self._last[1]) / dt
            blend = dt / (self.time_constant + dt)
            self._velocity = self._velocity + blend * (raw - self._velocity)
        self._last = (time, position, stance)
        self._heading = heading
        return ComState(position, self._velocity.copy())


VELOCITY_STEP = 1e-4
"""[s] step along q̇ of the central difference of the FK (its error is O(step²·q̈-like terms),
far below the encoder noise)."""


def _yawed(vector: np.ndarray, angle: float) -> np.ndarray:
    """``vector`` turned by ``angle`` [rad] about z."""
    cos, sin = np.cos(angle), np.sin(angle)
    return np.array([cos * vector[0] - sin * vector[1], sin * vector[0] + cos * vector[1], vector[2]])
