"""Where the feet are: stance-sole positions of each domain in the world, the natural toe-out
yaw of the feet, and the residual of a sole pose (used by the transcription and the guess)."""

from __future__ import annotations

from typing import Any

import casadi as cs
import numpy as np

from exostab.gait.dynamics import FloatingBaseDynamics
from exostab.gait.settings import GaitConstraints
from exostab.model.description import ExoDescription


def natural_foot_yaw(description: ExoDescription) -> dict[str, float]:
    yaw = {}
    for foot in description.feet:
        rotation = description.transform_body_to_root_at_zero(foot.body)[:3, :3]
        yaw[foot.side] = float(np.arctan2(rotation[1, 0], rotation[0, 0]))
    return yaw


def stance_position_in_world(domain_index: int, stance: str, constraints: GaitConstraints) -> np.ndarray:
    side = -1.0 if stance == "right" else 1.0
    return np.array([domain_index * constraints.step_length, side * constraints.step_width / 2, 0.0])


def pose_residual(dynamics: FloatingBaseDynamics, side: str, x: Any, position: np.ndarray, yaw: float):
    """Sole at ``position`` [m], flat, heading ``yaw`` [rad]: 6 residuals (CasADi or NumPy)."""
    p = dynamics.sole_position[side](x)
    r = dynamics.sole_rotation[side](x)
    return cs.vertcat(p - position, r[2, 0], r[2, 1], r[1, 0] * np.cos(yaw) - r[0, 0] * np.sin(yaw))
