"""Orientation references implied by a gait's joint trajectory (stance-leg forward kinematics).

The controller tracks joints, the pelvis orientation and (on the swing side) the foot's
orientation in the world. A gait file stores all three, but only the joints are what the robot
executes; the base columns are a second description of the same motion that agrees with the
joints only when the gait is consistent (an imported FROST gait read in the wrong Euler
convention, for instance, is off by over a degree). With the stance sole flat on the ground the
joints alone fix

- the pelvis orientation: ``R_world_pelvis = Rz(ψ) · R_pelvis_stance(q)ᵀ``, whose roll and pitch
  do not depend on the sole's heading ψ (Z-Y-X angles: a heading change only changes yaw);
- the swing foot's tilt: the world's up direction in the swing foot frame,
  ``up_in_swing = R_stance_swing(q)ᵀ · e_z``, again independent of ψ. The paper's swing-foot IK
  keeps the foot flat (``up = e_z``); a gait whose swing foot is meant to tilt (heel strike,
  toe-off) is followed instead, and a flat-footed gait gives ``e_z`` back.

So these references are computed here, from the joints, by NumPy forward kinematics of the
description (rotations only), sampled over the step and least-squares fitted by a Bezier
polynomial (so they are evaluated at 1 kHz as cheaply as the joints). The fit residual is kept
(:attr:`OrientationReference.fit_residual`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from exostab.control.ankle_kinematics import skew
from exostab.gait.bezier import fit_bezier
from exostab.model.description import ExoDescription, quat_to_matrix
from exostab.model.rotations import rpy_from_rotation
from exostab.model.side import Side

FIT_SAMPLES = 201
"""τ samples per step for the fit."""
FIT_DEGREES = (12, 16, 20)
"""Bezier degrees tried in order; the first whose residual is below :data:`FIT_TOLERANCE` is kept."""
FIT_TOLERANCE = 1e-5
"""[rad] (or [-] for the up vector): fit residual accepted (0.0006°, far below the IMU's noise)."""


class LegRotations:
    """Rotation of each foot (Henke body) frame in the pelvis frame as a function of the joints.

    Each body's frame is its parent's, moved by the body's fixed pose and then rotated about its
    joint axis by the joint angle (the MJCF convention), so
    ``R_pelvis_foot = Π R(quat_b) · R(axis_b, q_b)`` along the chain.
    """

    def __init__(self, description: ExoDescription) -> None:
        names = description.joint_names
        self._chains: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray, int | None]]] = {}
        for foot in description.feet:
            chain = []
            name = foot.body
            while name != description.root.name:
                body = description.body(name)
                index = names.index(body.joint.name) if body.joint is not None else None
                axis = np.asarray(body.joint.axis, dtype=float) if body.joint is not None else np.zeros(3)
                axis_skew = skew(axis / max(np.linalg.norm(axis), 1e-300))
                chain.append((quat_to_matrix(body.quat), axis_skew, axis_skew @ axis_skew, index))
                name = body.parent
            self._chains[foot.side] = chain[::-1]

    def rotation_foot_in_pelvis(self, side: str, joint_positions: np.ndarray) -> np.ndarray:
        """R_pelvis_foot (maps foot coordinates to pelvis coordinates) at ``joint_positions``
        [rad]: (3, 3) for one (12,) configuration, (N, 3, 3) for (N, 12) of them."""
        q = np.atleast_2d(np.asarray(joint_positions, dtype=float))
        rotation = np.broadcast_to(np.eye(3), (q.shape[0], 3, 3))
        for fixed, axis_skew, axis_skew_squared, index in self._chains[side]:
            rotation = rotation @ fixed
            if index is not None:
                angle = q[:, index, None, None]
                rotation = rotation @ (
                    np.eye(3) + np.sin(angle) * axis_skew + (1.0 - np.cos(angle)) * axis_skew_squared
                )
        return rotation[0] if np.ndim(joint_positions) == 1 else rotation


def _rpy_from_rotations(rotations: np.ndarray) -> np.ndarray:
    """Z-Y-X (roll, pitch, yaw) [rad] of (N, 3, 3) rotations (as :func:`rpy_from_rotation`)."""
    return np.array([rpy_from_rotation(rotation) for rotation in rotations])


def pelvis_roll_pitch_on_flat_stance(
    legs: LegRotations, stance: str, joint_positions: np.ndarray
) -> np.ndarray:
    """(roll, pitch) [rad] of the pelvis when the ``stance`` sole is flat on the ground; (2,) or
    (N, 2) for (N, 12) joint positions."""
    rotations = legs.rotation_foot_in_pelvis(stance, joint_positions)
    if rotations.ndim == 2:
        return rpy_from_rotation(rotations.T)[:2]
    return _rpy_from_rotations(np.swapaxes(rotations, 1, 2))[:, :2]


def swing_up_in_swing_foot(legs: LegRotations, stance: str, joint_positions: np.ndarray) -> np.ndarray:
    """(x, y) components of the world's up direction in the swing foot frame when the ``stance``
    sole is flat (both 0 when the swing foot is flat too); (2,) or (N, 2)."""
    swing = Side(stance).other
    rotation_stance_in_pelvis = legs.rotation_foot_in_pelvis(stance, joint_positions)
    rotation_swing_in_pelvis = legs.rotation_foot_in_pelvis(swing, joint_positions)
    rotation_swing_in_stance = np.swapaxes(rotation_stance_in_pelvis, -1, -2) @ rotation_swing_in_pelvis
    return rotation_swing_in_stance[..., 2, :2].copy()  # = (R_stance_swingᵀ e_z)[:2]


@dataclass(frozen=True)
class OrientationReference:
    """References of one stance leg over τ ∈ [0, 1], as Bezier coefficients.

    pelvis: (2, d + 1) roll, pitch [rad]; swing_up: (2, d + 1) x, y of the world's up in the
    swing foot frame [-]; fit_residual: max fit error over both [rad or -];
    max_base_difference: max |pelvis reference − the gait's base roll/pitch columns| [rad] (0 for
    a consistent gait, up to the base columns' own accuracy).
    """

    pelvis: np.ndarray
    swing_up: np.ndarray
    fit_residual: float
    max_base_difference: float


def orientation_reference(
    legs: LegRotations,
    stance: str,
    joints_at: Callable[[float], np.ndarray],
    base_roll_pitch_at: Callable[[float], np.ndarray],
) -> OrientationReference:
    """Sample the joint trajectory ``joints_at(τ)`` of a ``stance`` step and fit the references."""
    tau = np.linspace(0.0, 1.0, FIT_SAMPLES)
    joints = np.array([joints_at(t) for t in tau])
    pelvis = pelvis_roll_pitch_on_flat_stance(legs, stance, joints)
    swing_up = swing_up_in_swing_foot(legs, stance, joints)
    base = np.array([base_roll_pitch_at(t) for t in tau])
    # Roll/pitch stay far from ±π here; keep them on the base columns' branch all the same.
    pelvis = base + np.angle(np.exp(1j * (pelvis - base)))
    values = np.hstack([pelvis, swing_up])
    for degree in FIT_DEGREES:
        coefficients, residual = fit_bezier(tau, values, degree)
        if residual < FIT_TOLERANCE:
            break
    return OrientationReference(
        pelvis=coefficients[:2],
        swing_up=coefficients[2:],
        fit_residual=residual,
        max_base_difference=float(np.abs(pelvis - base).max()),
    )
