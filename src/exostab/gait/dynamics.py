"""Full-order floating-base dynamics in minimal coordinates, symbolic (adam + CasADi).

Coordinates (the optimizer's and the gait files'): ``x = [p (3), rpy (3), q (12)]`` with base
position p in the world [m], base orientation ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (rpy in [rad]),
and the 12 joints in model order. Velocities are ``ẋ``.

adam works with body-fixed base velocities ``ν = [Rᵀṗ, ω_base, q̇] = T(x) ẋ``; the Lagrangian
dynamics in x then read ``M_x = Tᵀ M T`` and ``h_x = Tᵀ (h + M Ṫ ẋ)``, so that

    M_x(x) ẍ + h_x(x, ẋ) = B u + J_c(x)ᵀ λ,        J_c ẍ + J̇_c ẋ = 0,

with ``B = [0₆ₓ₁₂; I₁₂]``. ``J_c`` is the 6 × 18 Jacobian of the stance sole's twist expressed in
the sole frame (linear velocity of the sole origin, then angular velocity), so λ is the ground
reaction wrench on the sole in the sole frame: force [N], then moment about the sole origin
[N·m]. It is derived here from the sole's symbolic pose (not from adam's frame Jacobians), and
``J̇_c ẋ`` by exact directional differentiation.

Convert to MuJoCo with :func:`qpos_from_coordinates` / :func:`qvel_from_coordinates`.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as cs
import numpy as np

from exostab.model.backends import build_adam
from exostab.model.description import ExoDescription
from exostab.model.rotations import body_rate_matrix as body_rate_matrix_numpy
from exostab.model.rotations import quat_wxyz_from_rpy

BASE_DOF = 6


def rotation_rpy(rpy: cs.SX) -> cs.SX:
    """R = Rz(yaw) Ry(pitch) Rx(roll) of ``rpy = (roll, pitch, yaw)`` in [rad] (CasADi)."""
    roll, pitch, yaw = rpy[0], rpy[1], rpy[2]
    cr, sr, cp, sp, cy, sy = (
        cs.cos(roll),
        cs.sin(roll),
        cs.cos(pitch),
        cs.sin(pitch),
        cs.cos(yaw),
        cs.sin(yaw),
    )
    return cs.vertcat(
        cs.horzcat(cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
        cs.horzcat(sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
        cs.horzcat(-sp, cp * sr, cp * cr),
    )


def body_rate_matrix(rpy: cs.SX) -> cs.SX:
    """E with ``ω_base = E(rpy) · d(rpy)/dt`` (angular velocity in the base frame)."""
    roll, pitch = rpy[0], rpy[1]
    return cs.vertcat(
        cs.horzcat(1, 0, -cs.sin(pitch)),
        cs.horzcat(0, cs.cos(roll), cs.sin(roll) * cs.cos(pitch)),
        cs.horzcat(0, -cs.sin(roll), cs.cos(roll) * cs.cos(pitch)),
    )


def _vee(skew: cs.SX) -> cs.SX:
    return cs.vertcat(skew[2, 1] - skew[1, 2], skew[0, 2] - skew[2, 0], skew[1, 0] - skew[0, 1]) / 2


@dataclass(frozen=True)
class FloatingBaseDynamics:
    """CasADi functions of the model in minimal coordinates (see module docstring).

    mass_matrix(x) → (18, 18); bias(x, ẋ) → (18,); com(x) → (3,) [m];
    sole_position[side](x) → (3,) [m] world; sole_rotation[side](x) → (3, 3) sole to world;
    contact_jacobian[side](x) → (6, 18); contact_drift[side](x, ẋ) → (6,) = J̇_c ẋ;
    actuation: B (18, 12).
    """

    description: ExoDescription
    mass_matrix: cs.Function
    bias: cs.Function
    com: cs.Function
    sole_position: dict[str, cs.Function]
    sole_rotation: dict[str, cs.Function]
    contact_jacobian: dict[str, cs.Function]
    contact_drift: dict[str, cs.Function]
    actuation: np.ndarray

    @property
    def nx(self) -> int:
        """Number of generalised coordinates (18)."""
        return BASE_DOF + len(self.description.joints)


def build_floating_base_dynamics(description: ExoDescription) -> FloatingBaseDynamics:
    """Build the symbolic dynamics of ``description`` from its URDF (via adam)."""
    kindyn = build_adam(description)
    n_joints = len(description.joints)
    x = cs.SX.sym("x", BASE_DOF + n_joints)
    xd = cs.SX.sym("xd", BASE_DOF + n_joints)
    position, rpy, joints = x[:3], x[3:6], x[6:]
    rotation = rotation_rpy(rpy)
    base_transform = cs.SX.eye(4)
    base_transform[:3, :3] = rotation
    base_transform[:3, 3] = position
    velocity_map = cs.SX.zeros(BASE_DOF + n_joints, BASE_DOF + n_joints)
    velocity_map[:3, :3] = rotation.T
    velocity_map[3:6, 3:6] = body_rate_matrix(rpy)
    velocity_map[6:, 6:] = cs.SX.eye(n_joints)
    nu = velocity_map @ xd

    mass_nu = kindyn.mass_matrix(base_transform, joints)
    bias_nu = kindyn.bias_force(base_transform, joints, nu[:6], nu[6:])
    map_dot_xd = cs.jtimes(nu, x, xd)  # Ṫ ẋ
    mass_x = velocity_map.T @ mass_nu @ velocity_map
    bias_x = velocity_map.T @ (bias_nu + mass_nu @ map_dot_xd)

    sole_position, sole_rotation, contact_jacobian, contact_drift = {}, {}, {}, {}
    for foot in description.feet:
        pose = kindyn.forward_kinematics(foot.sole_frame_name, base_transform, joints)
        sole_p, sole_r = pose[:3, 3], pose[:3, :3]
        linear_world = cs.jtimes(sole_p, x, xd)
        angular_world = _vee(cs.jtimes(sole_r, x, xd) @ sole_r.T)
        twist_in_sole = cs.vertcat(sole_r.T @ linear_world, sole_r.T @ angular_world)
        jacobian = cs.jacobian(twist_in_sole, xd)
        side = foot.side
        sole_position[side] = cs.Function(f"sole_position_{side}", [x], [sole_p])
        sole_rotation[side] = cs.Function(f"sole_rotation_{side}", [x], [sole_r])
        contact_jacobian[side] = cs.Function(f"contact_jacobian_{side}", [x], [jacobian])
        contact_drift[side] = cs.Function(f"contact_drift_{side}", [x, xd], [cs.jtimes(jacobian @ xd, x, xd)])

    actuation = np.zeros((BASE_DOF + n_joints, n_joints))
    actuation[BASE_DOF:, :] = np.eye(n_joints)
    return FloatingBaseDynamics(
        description=description,
        mass_matrix=cs.Function("mass_matrix", [x], [mass_x]),
        bias=cs.Function("bias", [x, xd], [bias_x]),
        com=cs.Function("com", [x], [kindyn.CoM_position(base_transform, joints)]),
        sole_position=sole_position,
        sole_rotation=sole_rotation,
        contact_jacobian=contact_jacobian,
        contact_drift=contact_drift,
        actuation=actuation,
    )


def qpos_from_coordinates(x: np.ndarray) -> np.ndarray:
    """MuJoCo ``qpos`` (quaternion w, x, y, z) of coordinates ``x = [p, rpy, q]``."""
    x = np.asarray(x, dtype=float)
    return np.concatenate([x[:3], quat_wxyz_from_rpy(x[3:6]), x[6:]])


def qvel_from_coordinates(x: np.ndarray, xd: np.ndarray) -> np.ndarray:
    """MuJoCo ``qvel`` (world linear, base-frame angular) of ``(x, ẋ)``."""
    x, xd = np.asarray(x, dtype=float), np.asarray(xd, dtype=float)
    return np.concatenate([xd[:3], body_rate_matrix_numpy(x[3:6]) @ xd[3:6], xd[6:]])
