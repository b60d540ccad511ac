"""Dynamics backends built from one description: MuJoCo (simulation), Pinocchio (fast numeric
dynamics, independent cross-check) and adam/CasADi (symbolic dynamics for the optimizer).

Pinocchio is an optional dependency (extra ``test``); it is imported only when asked for.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from exostab.model.description import ExoDescription
from exostab.model.urdf import urdf_string


def build_pinocchio(description: ExoDescription) -> tuple[Any, Any]:
    """Pinocchio ``(model, data)`` with a free-flyer root and the description's gravity."""
    import pinocchio as pin

    model = pin.buildModelFromXML(urdf_string(description), pin.JointModelFreeFlyer())
    model.gravity.linear = np.array([0.0, 0.0, -description.gravity])
    return model, model.createData()


def build_adam(description: ExoDescription) -> Any:
    """adam ``KinDynComputations`` (CasADi) in body-fixed velocity representation.

    Base velocity convention: ``[linear velocity in base frame, angular velocity in base frame]``,
    identical to Pinocchio's free-flyer ``v[:6]`` (see :mod:`exostab.model.floating_base`).
    """
    from adam.casadi import KinDynComputations
    from adam.core.constants import Representations

    kindyn = KinDynComputations(
        urdf_string(description),
        list(description.joint_names),
        gravity=np.array([0.0, 0.0, -description.gravity, 0.0, 0.0, 0.0]),
    )
    kindyn.set_frame_velocity_representation(Representations.BODY_FIXED_REPRESENTATION)
    return kindyn
