"""The MuJoCo side of the gait check: the model of a description with its sole sites and boxes,
site Jacobians, the mass matrix and the plastic flat-foot impact."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from exostab.model.description import ExoDescription
from exostab.model.mjcf import build_mujoco_model
from exostab.model.rotations import quat_wxyz_from_rotation


def homogeneous_transform(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    """4×4 transform of a rotation (3, 3) and a position (3,) [m]."""
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = position
    return transform


def inverse_transform(transform: np.ndarray) -> np.ndarray:
    """Inverse of a 4×4 rigid transform."""
    rotation = transform[:3, :3]
    return homogeneous_transform(rotation.T, -rotation.T @ transform[:3, 3])


@dataclass(frozen=True, eq=False)
class ImpactResult:
    """Plastic flat-foot impact: qvel (18,) after it; impulse_in_world (6,) ground-on-sole
    linear [N·s] and angular [N·m·s] impulse at the sole origin, world axes; impulse_in_sole
    (6,) the same in the sole frame."""

    qvel: np.ndarray
    impulse_in_world: np.ndarray
    impulse_in_sole: np.ndarray


def site_jacobian(model: mujoco.MjModel, data: mujoco.MjData, site: int) -> np.ndarray:
    """6×nv Jacobian of a site, rows = world linear velocity of its origin, then world angular
    velocity (kinematics of ``data`` must be current)."""
    jacobian = np.zeros((6, model.nv))
    mujoco.mj_jacSite(model, data, jacobian[:3], jacobian[3:], site)
    return jacobian


def mass_matrix(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Dense nv×nv mass matrix [kg, kg·m, kg·m²] (``mj_forward`` or ``mj_fwdPosition`` done)."""
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    return mass


def plastic_impact(
    model: mujoco.MjModel, data: mujoco.MjData, qpos: np.ndarray, qvel: np.ndarray, site: int
) -> ImpactResult:
    """Rigid, perfectly plastic impact of the sole ``site`` (it comes to rest, the other sole is
    free): solves ``[M, −Jᵀ; J, 0] [q̇⁺; Λ] = [M q̇⁻; 0]``. ``data`` is scratch space."""
    data.qpos[:] = qpos
    data.qvel[:] = 0.0
    mujoco.mj_fwdPosition(model, data)
    mass = mass_matrix(model, data)
    jacobian = site_jacobian(model, data, site)
    nv, nc = model.nv, jacobian.shape[0]
    kkt = np.zeros((nv + nc, nv + nc))
    kkt[:nv, :nv] = mass
    kkt[:nv, nv:] = -jacobian.T
    kkt[nv:, :nv] = jacobian
    solution = np.linalg.solve(kkt, np.concatenate([mass @ qvel, np.zeros(nc)]))
    rotation_sole_to_world = data.site_xmat[site].reshape(3, 3)
    impulse = solution[nv:]
    in_sole = np.concatenate([rotation_sole_to_world.T @ impulse[:3], rotation_sole_to_world.T @ impulse[3:]])
    return ImpactResult(qvel=solution[:nv], impulse_in_world=impulse, impulse_in_sole=in_sole)


class Machine:
    """MuJoCo model + scratch data + the sole sites and boxes of one description."""

    def __init__(self, description: ExoDescription) -> None:
        self.description = description
        self.model = build_mujoco_model(description)
        # Contacts never enter the bias forces; switching them off only saves collision work.
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        self.data = mujoco.MjData(self.model)
        self.site = {side: self.model.site(f"{side}_sole").id for side in ("left", "right")}
        self.box = {side: self.model.geom(f"{side}_sole_box").id for side in ("left", "right")}
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
        self.box_corners = {side: signs * self.model.geom_size[self.box[side]] for side in self.box}

    def kinematics(self, qpos: np.ndarray) -> None:
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)

    def transform_site_to_world(self, side: str) -> np.ndarray:
        site = self.site[side]
        return homogeneous_transform(
            self.data.site_xmat[site].reshape(3, 3).copy(), self.data.site_xpos[site].copy()
        )

    def lowest_box_point(self, side: str) -> float:
        box = self.box[side]
        rotation = self.data.geom_xmat[box].reshape(3, 3)
        return float(np.min((self.box_corners[side] @ rotation.T)[:, 2] + self.data.geom_xpos[box][2]))

    def base_from_stance(
        self, joints: np.ndarray, stance: str, transform_sole_to_world: np.ndarray
    ) -> np.ndarray:
        """qpos whose ``stance`` sole has the pose ``transform_sole_to_world``."""
        local = np.concatenate([np.zeros(3), [1.0, 0.0, 0.0, 0.0], joints])
        self.kinematics(local)
        transform_sole_to_base = self.transform_site_to_world(stance)
        transform_base_to_world = transform_sole_to_world @ inverse_transform(transform_sole_to_base)
        return np.concatenate(
            [transform_base_to_world[:3, 3], quat_wxyz_from_rotation(transform_base_to_world[:3, :3]), joints]
        )

    def differentiate(self, qpos_from: np.ndarray, qpos_to: np.ndarray) -> np.ndarray:
        velocity = np.zeros(self.model.nv)
        mujoco.mj_differentiatePos(self.model, velocity, 1.0, qpos_from, qpos_to)
        return velocity
