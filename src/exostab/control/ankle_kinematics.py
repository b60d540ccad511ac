"""Ankle kinematics from the shank IMU and the swing-foot inverse kinematics (paper Eq. 4).

The foot orientation in the world follows from the measured shank orientation and the two ankle
joints:

    R_foot = R_shank · R_ankle_mount · Ry(q_sa) · R(a_henke, q_ha),
    R_shank = R_imu · R_imu_in_shankᵀ,

with R_ankle_mount the fixed rotation of the sagittal-ankle body in the shank (an 8° yaw on
ATALANTE) and a_henke = (0.788, 0, 0.616). :class:`SwingFootIK` solves
``FK(IMU_shank, q_sa, q_ha) = (roll 0, pitch 0)`` (foot flat in the world, any yaw) by
Newton–Raphson with the analytic Jacobian. With a target tilt (the gait's own swing-foot
orientation, :mod:`exostab.control.gait_references`) it solves for the foot whose z-components
of its x and y axes equal the target's instead of zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exostab.control.fixed_order import apply3, row_times3, times3
from exostab.model.description import ExoDescription, quat_to_matrix
from exostab.model.side import Side


def skew(vector: np.ndarray) -> np.ndarray:
    """[v]× such that [v]× w = v × w."""
    x, y, z = vector
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


_EYE3 = np.eye(3)
_EYE3.flags.writeable = False


def axis_rotation(axis_skew: np.ndarray, axis_skew_squared: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by ``angle`` [rad] about a unit axis given by its precomputed [a]× and [a]×²."""
    return _EYE3 + math.sin(angle) * axis_skew + (1.0 - math.cos(angle)) * axis_skew_squared


@dataclass(frozen=True)
class AnkleGeometry:
    """Fixed ankle geometry of one leg (all from the model description).

    rotation_imu_in_shank: tibia-IMU frame in the shank body; rotation_mount: sagittal-ankle body
    in the shank; axis_sagittal, axis_henke: joint axes (unit) in their bodies;
    position_sole_in_foot [m]: sole frame origin in the foot (Henke) body; ranges [rad] of
    (q_sa, q_ha); joint indices in the model's joint vector.
    """

    rotation_imu_in_shank: np.ndarray
    rotation_mount: np.ndarray
    axis_sagittal: np.ndarray
    axis_henke: np.ndarray
    position_sole_in_foot: np.ndarray
    range_sagittal: tuple[float, float]
    range_henke: tuple[float, float]
    index_sagittal: int
    index_henke: int

    @classmethod
    def from_description(cls, description: ExoDescription, side: str) -> AnkleGeometry:
        prefix = Side.parse(side).prefix
        imu = next(imu for imu in description.imus if imu.name == f"{side}_tibia_imu")
        if imu.body != f"{prefix}SagittalKneeLink":
            raise ValueError(f"{imu.name} must be on the shank ({prefix}SagittalKneeLink)")
        sagittal = description.body(f"{prefix}SagittalAnkleLink")
        henke = description.body(f"{prefix}HenkeAnkleLink")
        if sagittal.parent != f"{prefix}SagittalKneeLink" or henke.parent != sagittal.name:
            raise ValueError("ankle chain must be shank → sagittal ankle → Henke ankle")
        if np.linalg.norm(henke.pos) > 1e-12 or np.abs(np.asarray(henke.quat) - [1, 0, 0, 0]).max() > 1e-12:
            raise ValueError("the Henke joint must sit at the sagittal-ankle body origin")
        names = description.joint_names
        return cls(
            rotation_imu_in_shank=quat_to_matrix(imu.quat),
            rotation_mount=quat_to_matrix(sagittal.quat),
            axis_sagittal=np.asarray(sagittal.joint.axis),
            axis_henke=np.asarray(henke.joint.axis),
            position_sole_in_foot=description.foot(side).position_sole_in_foot,
            range_sagittal=sagittal.joint.range,
            range_henke=henke.joint.range,
            index_sagittal=names.index(sagittal.joint.name),
            index_henke=names.index(henke.joint.name),
        )


class AnkleKinematics:
    """Forward kinematics of one ankle from the shank orientation."""

    def __init__(self, geometry: AnkleGeometry) -> None:
        self.geometry = geometry
        self._skew_sa = skew(geometry.axis_sagittal)
        self._skew_sa2 = self._skew_sa @ self._skew_sa
        self._skew_h = skew(geometry.axis_henke)
        self._skew_h2 = self._skew_h @ self._skew_h
        self._imu_to_shank = geometry.rotation_imu_in_shank.T
        if np.abs(geometry.axis_sagittal - [0.0, 1.0, 0.0]).max() > 1e-12:
            raise ValueError("the fast ankle kinematics assume the sagittal ankle axis is the body y axis")
        self._henke = tuple(float(v) for v in geometry.axis_henke)

    def correct_imu_bias(self, bias: np.ndarray) -> None:
        """Read the tibia IMU through a known orientation bias B (R_measured = R_true · B, IMU
        frame), e.g. a standing calibration's."""
        self._imu_to_shank = np.asarray(bias, dtype=float).T @ self._imu_to_shank

    def rotation_shank_from_imu(self, rotation_imu_to_world: np.ndarray) -> np.ndarray:
        """Shank-to-world rotation from the tibia IMU's orientation."""
        return times3(rotation_imu_to_world, self._imu_to_shank)

    def rotation_foot(
        self, rotation_shank_to_world: np.ndarray, q_sagittal: float, q_henke: float
    ) -> np.ndarray:
        """Foot (Henke body) to world rotation."""
        mount = times3(rotation_shank_to_world, self.geometry.rotation_mount)
        return times3(
            times3(mount, axis_rotation(self._skew_sa, self._skew_sa2, q_sagittal)),
            axis_rotation(self._skew_h, self._skew_h2, q_henke),
        )

    def axes_in_world(
        self, rotation_shank_to_world: np.ndarray, q_sagittal: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """World directions of the sagittal and Henke axes (the Henke axis at any q_ha)."""
        mount = times3(rotation_shank_to_world, self.geometry.rotation_mount)
        sagittal_body = times3(mount, axis_rotation(self._skew_sa, self._skew_sa2, q_sagittal))
        return apply3(mount, self.geometry.axis_sagittal), apply3(sagittal_body, self.geometry.axis_henke)

    def flatness_row(self, rotation_shank_to_world: np.ndarray) -> tuple[float, float, float]:
        """Third row of R_shank · R_mount: all the flatness residual needs (computed once per
        tick; the Newton iterations then run on plain floats)."""
        row = row_times3(rotation_shank_to_world[2], self.geometry.rotation_mount)
        return float(row[0]), float(row[1]), float(row[2])

    def flatness_residual(
        self, rotation_shank_to_world: np.ndarray, q_sagittal: float, q_henke: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """r = z-components of the foot's x and y axes (zero iff the foot is flat) and dr/dq (2×2)."""
        r0, r1, j00, j01, j10, j11 = self._residual(
            self.flatness_row(rotation_shank_to_world), q_sagittal, q_henke
        )
        return np.array([r0, r1]), np.array([[j00, j01], [j10, j11]])

    def _residual(
        self, row: tuple[float, float, float], q_sagittal: float, q_henke: float
    ) -> tuple[float, float, float, float, float, float]:
        # Row-vector algebra on floats: w = row · Ry(q_sa); r = (w · R_a(q_h))[:2];
        # ∂r/∂q_sa = (w · [y]× · R_a)[:2]; ∂r/∂q_h = (w · R_a · [a]×)[:2].
        # The sagittal axis is the body y axis on ATALANTE (checked in AnkleGeometry use).
        c, s_ = math.cos(q_sagittal), math.sin(q_sagittal)
        w0 = row[0] * c - row[2] * s_
        w1 = row[1]
        w2 = row[0] * s_ + row[2] * c
        # w · [y]× = (−w2, 0, w0)
        d0, d1, d2 = -w2, 0.0, w0
        ax, ay, az = self._henke
        ch, sh = math.cos(q_henke), math.sin(q_henke)
        t = 1.0 - ch
        # Columns 0 and 1 of R_a(q_h) (Rodrigues).
        m00, m10, m20 = ch + ax * ax * t, az * sh + ay * ax * t, -ay * sh + az * ax * t
        m01, m11, m21 = -az * sh + ax * ay * t, ch + ay * ay * t, ax * sh + az * ay * t
        m02, m12, m22 = ay * sh + ax * az * t, -ax * sh + ay * az * t, ch + az * az * t
        v0 = w0 * m00 + w1 * m10 + w2 * m20
        v1 = w0 * m01 + w1 * m11 + w2 * m21
        v2 = w0 * m02 + w1 * m12 + w2 * m22
        # v · [a]× = (v1 az − v2 ay, v2 ax − v0 az, v0 ay − v1 ax)
        return (
            v0,
            v1,
            d0 * m00 + d1 * m10 + d2 * m20,
            v1 * az - v2 * ay,
            d0 * m01 + d1 * m11 + d2 * m21,
            v2 * ax - v0 * az,
        )


@dataclass(frozen=True)
class IKResult:
    """q_sagittal, q_henke [rad]; converged: residual below tolerance within the iteration bound
    and inside the joint ranges; iterations used; residual: max |foot roll/pitch| proxy [rad]."""

    q_sagittal: float
    q_henke: float
    converged: bool
    iterations: int
    residual: float


class SwingFootIK:
    """Newton–Raphson for the ankle angles that put the swing foot flat in the world.

    tolerance: on the z-components of the foot's x/y axes (≈ roll and pitch in [rad]);
    max_iterations: bound per call. Warm-started from the last solution; if it does not
    converge or leaves the joint ranges, the result is clamped to the ranges and flagged
    (the caller keeps tracking a safe value).
    """

    def __init__(
        self, kinematics: AnkleKinematics, tolerance: float = 1e-10, max_iterations: int = 10
    ) -> None:
        self.kinematics = kinematics
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        self._last = (0.0, 0.0)

    def reset(self, q_sagittal: float, q_henke: float) -> None:
        """Set the warm start [rad]."""
        self._last = (q_sagittal, q_henke)

    def solve(
        self, rotation_shank_to_world: np.ndarray, target_up_in_foot: tuple[float, float] = (0.0, 0.0)
    ) -> IKResult:
        """Ankle angles [rad] that make the foot flat given the shank orientation, or, with
        ``target_up_in_foot`` = (x, y) of the world's up direction in the desired foot frame,
        tilted as that target."""
        geometry = self.kinematics.geometry
        row = self.kinematics.flatness_row(rotation_shank_to_world)
        residual_of = self.kinematics._residual
        t0, t1 = float(target_up_in_foot[0]), float(target_up_in_foot[1])
        q_sa, q_h = self._last
        iterations = 0
        r0, r1, j00, j01, j10, j11 = residual_of(row, q_sa, q_h)
        r0 -= t0
        r1 -= t1
        residual_norm = max(abs(r0), abs(r1))
        while residual_norm >= self.tolerance and iterations < self.max_iterations:
            determinant = j00 * j11 - j01 * j10
            if not abs(determinant) > 1e-9:
                break
            q_sa -= (j11 * r0 - j01 * r1) / determinant
            q_h -= (-j10 * r0 + j00 * r1) / determinant
            iterations += 1
            r0, r1, j00, j01, j10, j11 = residual_of(row, q_sa, q_h)
            r0 -= t0
            r1 -= t1
            residual_norm = max(abs(r0), abs(r1))
        finite = math.isfinite(q_sa) and math.isfinite(q_h)
        inside = (
            geometry.range_sagittal[0] <= q_sa <= geometry.range_sagittal[1]
            and geometry.range_henke[0] <= q_h <= geometry.range_henke[1]
        )
        converged = finite and residual_norm < self.tolerance and inside
        if not finite:
            q_sa, q_h = self._last
        q_sa = min(max(q_sa, geometry.range_sagittal[0]), geometry.range_sagittal[1])
        q_h = min(max(q_h, geometry.range_henke[0]), geometry.range_henke[1])
        self._last = (q_sa, q_h)
        return IKResult(q_sa, q_h, converged, iterations, residual_norm)
