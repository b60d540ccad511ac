"""A statically balanced double-support standing configuration.

At joint zero the ATALANTE + user COM lies behind the soles (the exo tips backwards), so
standing needs a slight forward lean of the shanks. :func:`standing_configuration` solves, with
MuJoCo's kinematics, for the symmetric pose with both soles flat on the ground, the pelvis
upright, a requested knee flexion, and the whole-body COM above the middle of the two soles.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.optimize import least_squares

from exostab.errors import ExostabError
from exostab.model.description import ExoDescription
from exostab.model.mjcf import build_mujoco_model
from exostab.model.side import Side


@dataclass(frozen=True)
class StandingPose:
    """Result of :func:`standing_configuration`.

    qpos: MuJoCo configuration (base position [m], quaternion w, x, y, z, 12 joints [rad]);
    residual: max absolute residual of the pose equations ([m] or [rad]);
    position_com_in_world: (3,) in [m]; position_sole_centres_in_world: (2, 3), left then right.
    """

    qpos: np.ndarray
    residual: float
    position_com_in_world: np.ndarray
    position_sole_centres_in_world: np.ndarray


def _joint_index(description: ExoDescription, name: str) -> int:
    return description.joint_names.index(name)


def standing_configuration(
    description: ExoDescription, knee_flexion: float = 0.05, tolerance: float = 1e-9
) -> StandingPose:
    """Solve the double-support standing pose of ``description``.

    knee_flexion: knee angle in [rad] (positive = flexed); tolerance: required max residual.
    Raises :class:`~exostab.errors.ExostabError` when no pose meets the tolerance.
    """
    model = build_mujoco_model(description)
    data = mujoco.MjData(model)
    sides = [foot.side for foot in description.feet]
    sole_sites = [model.site(f"{side}_sole").id for side in sides]
    sole_boxes = [model.geom(f"{side}_sole_box").id for side in sides]
    index = {
        (side, part): _joint_index(description, f"{Side(side).prefix}{part}Joint")
        for side in sides
        for part in ("SagittalHip", "SagittalKnee", "SagittalAnkle", "HenkeAnkle")
    }

    def configure(x: np.ndarray) -> np.ndarray:
        base_height, hip, ankle, henke = x
        qpos = np.zeros(model.nq)
        qpos[2] = base_height
        qpos[3] = 1.0
        for side in sides:
            # Mirror symmetry: sagittal joints equal, the Henke joint changes sign.
            qpos[7 + index[(side, "SagittalHip")]] = hip
            qpos[7 + index[(side, "SagittalKnee")]] = knee_flexion
            qpos[7 + index[(side, "SagittalAnkle")]] = ankle
            qpos[7 + index[(side, "HenkeAnkle")]] = henke if side == "left" else -henke
        return qpos

    def residuals(x: np.ndarray) -> np.ndarray:
        data.qpos[:] = configure(x)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        rows = []
        for site in sole_sites:
            rotation = data.site_xmat[site].reshape(3, 3)
            rows += [data.site_xpos[site][2], rotation[2, 0], rotation[2, 1]]
        centre = np.mean([data.geom_xpos[g] for g in sole_boxes], axis=0)
        rows.append(data.subtree_com[1][0] - centre[0])
        return np.array(rows)

    initial = np.array([description.standing_height(), 0.0, 0.0, 0.0])
    solution = least_squares(residuals, initial, xtol=1e-15, ftol=1e-15, gtol=1e-15)
    qpos = configure(solution.x)
    worst = float(np.max(np.abs(residuals(solution.x))))
    if worst > tolerance:
        raise ExostabError(
            f"standing_configuration: no flat-footed balanced pose for knee_flexion={knee_flexion} "
            f"(residual {worst:.2e})"
        )
    for joint, value in zip(description.joints, qpos[7:], strict=True):
        if not joint.range[0] <= value <= joint.range[1]:
            raise ExostabError(f"standing_configuration: {joint.name}={value:.3f} rad is outside its range")
    return StandingPose(
        qpos=qpos,
        residual=worst,
        position_com_in_world=data.subtree_com[1].copy(),
        position_sole_centres_in_world=np.array([data.geom_xpos[g].copy() for g in sole_boxes]),
    )
