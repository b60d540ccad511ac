"""Free-flyer conventions of MuJoCo, Pinocchio and adam, and the maps between them.

=============  ===========================================  =====================================
library        configuration                                velocity
=============  ===========================================  =====================================
MuJoCo         ``qpos = [p_world (3), quat (w,x,y,z), q]``   ``qvel = [ṗ in world (3), ω in base
                                                             frame (3), q̇]``
Pinocchio      ``q = [p_world (3), quat (x,y,z,w), q]``     ``v = [Rᵀṗ (3), ω in base (3), q̇]``
adam (body-    ``H`` 4×4 base-to-world transform, ``q``     ``[Rᵀṗ, ω in base]`` and ``q̇``
fixed repr.)
=============  ===========================================  =====================================

With ``S = blockdiag(R, I₃, I₁₂)`` (R: base-to-world rotation), ``qvel = S v``. Kinetic energy
is the same in both, so ``M_pin = Sᵀ M_mj S``; generalised forces map as ``τ_pin = Sᵀ τ_mj``,
and the bias forces as ``h_pin = Sᵀ (h_mj + M_mj Ṡ v)`` with ``Ṡ v = [R (ω × v_lin), 0, 0]``.
"""

from __future__ import annotations

import numpy as np

from exostab.model.description import quat_to_matrix


def qpos_mujoco_to_pinocchio(qpos: np.ndarray) -> np.ndarray:
    """MuJoCo ``qpos`` (quaternion w, x, y, z) to Pinocchio ``q`` (quaternion x, y, z, w)."""
    q = np.array(qpos, dtype=float)
    q[3:7] = np.roll(qpos[3:7], -1)
    return q


def qpos_pinocchio_to_mujoco(q: np.ndarray) -> np.ndarray:
    """Pinocchio ``q`` (quaternion x, y, z, w) to MuJoCo ``qpos`` (quaternion w, x, y, z)."""
    qpos = np.array(q, dtype=float)
    qpos[3:7] = np.roll(q[3:7], 1)
    return qpos


def base_transform(qpos: np.ndarray) -> np.ndarray:
    """4×4 base-to-world transform from MuJoCo ``qpos`` (adam's ``base_transform``)."""
    transform = np.eye(4)
    transform[:3, :3] = quat_to_matrix(qpos[3:7])
    transform[:3, 3] = qpos[:3]
    return transform


def velocity_map(qpos: np.ndarray) -> np.ndarray:
    """The matrix S with ``qvel_mujoco = S @ v_pinocchio`` at configuration ``qpos`` (MuJoCo)."""
    nv = len(qpos) - 1
    mapping = np.eye(nv)
    mapping[:3, :3] = quat_to_matrix(qpos[3:7])
    return mapping


def qvel_mujoco_to_pinocchio(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """MuJoCo ``qvel`` (linear velocity in world) to Pinocchio ``v`` (linear velocity in base)."""
    v = np.array(qvel, dtype=float)
    v[:3] = quat_to_matrix(qpos[3:7]).T @ qvel[:3]
    return v


def bias_mujoco_to_pinocchio(
    qpos: np.ndarray, qvel: np.ndarray, mass_matrix_mujoco: np.ndarray, bias_mujoco: np.ndarray
) -> np.ndarray:
    """Bias forces (Coriolis, centrifugal, gravity) in Pinocchio's coordinates from MuJoCo's."""
    rotation = quat_to_matrix(qpos[3:7])
    v = qvel_mujoco_to_pinocchio(qpos, qvel)
    s_dot_v = np.zeros_like(v)
    s_dot_v[:3] = rotation @ np.cross(v[3:6], v[:3])
    return velocity_map(qpos).T @ (bias_mujoco + mass_matrix_mujoco @ s_dot_v)
