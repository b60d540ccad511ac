"""Leg kinematics in the pelvis frame and the swing-leg Newton–Raphson IK that places the sole
while keeping the foot's tilt (issue 11, foot placement).

Each leg is the chain pelvis → hip frontal → hip transverse → hip sagittal → knee → ankle
sagittal → Henke (foot). Every body's frame is its parent's moved by the body's fixed pose and
then rotated about its joint axis (the MJCF convention), so forward kinematics gives, in the
pelvis frame, the sole origin ``p(q)``, the foot rotation ``R(q)`` and, for the Jacobian, each
joint's axis ``a_j`` and origin ``o_j``: ``∂p/∂q_j = a_j × (p − o_j)`` and ``∂R/∂q_j = [a_j]× R``.

:class:`SwingLegIK` solves, for five joints (hip frontal, hip sagittal, knee, ankle sagittal,
Henke; the transverse hip keeps its target), the five equations

    p(q) = p_target                         (sole origin, pelvis frame, 3)
    (R(q)ᵀ u)[:2] = up_target               (tilt: the pelvis-frame direction u seen from the
                                             foot, 2)

by Newton–Raphson with the analytic Jacobian. ``u`` is the world's up direction in the pelvis
frame at the gait's desired pelvis orientation, and ``up_target`` the gait's swing-foot tilt, so
the foot keeps the gait's orientation (flat for a flat-footed gait) wherever the sole is moved.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from exostab.control.ankle_kinematics import skew
from exostab.control.fixed_order import apply3, times3
from exostab.model.description import ExoDescription, quat_to_matrix
from exostab.model.side import Side

IK_JOINTS = (
    "FrontalHipJoint",
    "SagittalHipJoint",
    "SagittalKneeJoint",
    "SagittalAnkleJoint",
    "HenkeAnkleJoint",
)
"""The joints (after the side prefix) the swing-leg IK moves."""


@dataclass(frozen=True)
class LegPose:
    """Forward kinematics of one leg in the pelvis frame: sole origin [m], foot rotation, and the
    axes (unit) and origins [m] of the chain's joints, in chain order."""

    sole: np.ndarray
    rotation_foot: np.ndarray
    axes: np.ndarray
    origins: np.ndarray


class LegKinematics:
    """Forward kinematics of one leg (``side``) as a function of the model's joint vector."""

    def __init__(self, description: ExoDescription, side: str) -> None:
        names = description.joint_names
        foot = description.foot(side)
        chain = []
        name = foot.body
        while name != description.root.name:
            body = description.body(name)
            if body.joint is None:
                raise ValueError(f"leg chain of {side}: body {name} has no joint")
            axis = np.asarray(body.joint.axis, dtype=float)
            axis = axis / np.linalg.norm(axis)
            chain.append(
                (
                    np.asarray(body.pos, dtype=float),
                    quat_to_matrix(body.quat),
                    axis,
                    skew(axis),
                    skew(axis) @ skew(axis),
                    names.index(body.joint.name),
                )
            )
            name = body.parent
        self._chain = chain[::-1]
        self.joint_indices = tuple(link[5] for link in self._chain)
        self.sole_in_foot = foot.position_sole_in_foot
        self.side = side

    def pose(self, joint_positions: np.ndarray) -> LegPose:
        """The leg's :class:`LegPose` at ``joint_positions`` [rad] (the model's 12 joints)."""
        rotation = np.eye(3)
        position = np.zeros(3)
        axes = np.empty((len(self._chain), 3))
        origins = np.empty((len(self._chain), 3))
        # Products in com_estimator's fixed order (times3/apply3), not BLAS: the same floats on
        # every CPU, and the compiled kernel (exostab.control.kernel) does them as plain loops.
        for k, (offset, fixed, axis, axis_skew, axis_skew_squared, index) in enumerate(self._chain):
            position = position + apply3(rotation, offset)
            rotation = times3(rotation, fixed)
            axes[k] = apply3(rotation, axis)
            origins[k] = position
            angle = float(joint_positions[index])
            rotation = times3(
                rotation, np.eye(3) + np.sin(angle) * axis_skew + (1.0 - np.cos(angle)) * axis_skew_squared
            )
        return LegPose(position + apply3(rotation, self.sole_in_foot), rotation, axes, origins)


@dataclass(frozen=True)
class LegIKResult:
    """joint_positions: the 12 joints with the IK's five replaced [rad]; converged: residual below
    tolerance within the iteration bound, inside the joint ranges; iterations; residual: max
    |error| ([m] on the position, [-] on the tilt)."""

    joint_positions: np.ndarray
    converged: bool
    iterations: int
    residual: float


class SwingLegIK:
    """Newton–Raphson for the five swing-leg joints that put the sole at a target (module doc).

    tolerance: on the residual ([m] and [-]); max_iterations per call. Warm-started from the last
    solution's offset from its seed, the result is clipped to the joint ranges and flagged when
    it does not converge (the caller then still gets the clipped best iterate).
    """

    def __init__(
        self,
        description: ExoDescription,
        side: str,
        tolerance: float = 1e-8,
        max_iterations: int = 8,
    ) -> None:
        self.kinematics = LegKinematics(description, side)
        names = description.joint_names
        self.indices = np.array([names.index(Side.parse(side).prefix + joint) for joint in IK_JOINTS])
        chain = list(self.kinematics.joint_indices)
        self._columns = np.array([chain.index(index) for index in self.indices])
        joints = description.joints
        self.lower = np.array([joints[i].range[0] for i in self.indices])
        self.upper = np.array([joints[i].range[1] for i in self.indices])
        self.tolerance = tolerance
        self.max_iterations = max_iterations

    def residual(
        self,
        joint_positions: np.ndarray,
        target_sole: np.ndarray,
        up_in_pelvis: np.ndarray,
        target_up: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(residual (5,), Jacobian (5, 5)) at ``joint_positions`` (see the module docstring)."""
        pose = self.kinematics.pose(joint_positions)
        rotation_t = pose.rotation_foot.T
        up_in_foot = apply3(rotation_t, up_in_pelvis)
        residual = np.concatenate((pose.sole - target_sole, up_in_foot[:2] - target_up))
        axes = pose.axes[self._columns]
        position_rows = np.cross(axes, pose.sole - pose.origins[self._columns]).T
        # d(Rᵀ u)/dq_j = −Rᵀ [a_j]× u = Rᵀ (u × a_j), each column in apply3's order.
        crosses = np.cross(up_in_pelvis, axes)
        tilt_rows = (rotation_t[:2, 0:1] * crosses[:, 0] + rotation_t[:2, 1:2] * crosses[:, 1]) + rotation_t[
            :2, 2:3
        ] * crosses[:, 2]
        return residual, np.vstack((position_rows, tilt_rows))

    def solve(
        self,
        seed: np.ndarray,
        target_sole: np.ndarray,
        up_in_pelvis: np.ndarray,
        target_up: np.ndarray,
        start: np.ndarray | None = None,
    ) -> LegIKResult:
        """Joints that reach ``target_sole`` [m, pelvis frame] with the foot tilt ``target_up``.

        seed: the 12 joints the IK starts from and whose other joints it keeps; start: the five
        IK joints' first iterate (default: the seed's).
        """
        q = np.array(seed, dtype=float)
        if start is not None:
            q[self.indices] = start
        residual, jacobian = self.residual(q, target_sole, up_in_pelvis, target_up)
        iterations = 0
        while np.abs(residual).max() > self.tolerance and iterations < self.max_iterations:
            step = solve_linear(jacobian, residual)
            if step is None:
                break
            q[self.indices] -= step
            iterations += 1
            residual, jacobian = self.residual(q, target_sole, up_in_pelvis, target_up)
        error = float(np.abs(residual).max())
        inside = bool(np.all((q[self.indices] >= self.lower) & (q[self.indices] <= self.upper)))
        q[self.indices] = np.clip(q[self.indices], self.lower, self.upper)
        return LegIKResult(q, error <= self.tolerance and inside, iterations, error)


def solve_linear(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
    """x with ``matrix @ x = rhs`` for a small square system, by Gaussian elimination with
    partial pivoting (the first largest pivot) in a fixed order of operations; None when a
    pivot is exactly zero (singular).

    Instead of ``np.linalg.solve``: LAPACK's rounding depends on the build and CPU, and the
    compiled kernel (exostab.control.kernel) runs the same eliminations as plain loops, so the
    two agree to the bit."""
    a = np.array(matrix, dtype=float)
    x = np.array(rhs, dtype=float)
    n = x.size
    for k in range(n):
        pivot = k + int(np.argmax(np.abs(a[k:, k])))
        if a[pivot, k] == 0.0:
            return None
        if pivot != k:
            a[[k, pivot]] = a[[pivot, k]]
            x[[k, pivot]] = x[[pivot, k]]
        for i in range(k + 1, n):
            factor = a[i, k] / a[k, k]
            a[i, k + 1 :] -= factor * a[k, k + 1 :]
            x[i] -= factor * x[k]
    for i in range(n - 1, -1, -1):
        total = x[i]
        for j in range(i + 1, n):
            total -= a[i, j] * x[j]
        x[i] = total / a[i, i]
    return x
