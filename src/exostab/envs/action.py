"""From an action in [-1, 1] to the torques [N·m] a control tick sends (:class:`ActionMap`; the
modes are :class:`~exostab.envs.config.ActionConfig`'s)."""

from __future__ import annotations

import numpy as np

from exostab.envs.config import ActionConfig
from exostab.errors import ConfigError
from exostab.jit import njit

_GROUP_MARK = {"hips": "Hip", "knees": "Knee", "ankles": "Ankle"}


def action_joints(config: ActionConfig, joint_names: tuple[str, ...]) -> tuple[int, ...]:
    """Indices (model joint order) of the joints the action drives."""
    marks = [_GROUP_MARK[group] for group in config.groups()]
    indices = tuple(i for i, name in enumerate(joint_names) if any(mark in name for mark in marks))
    if not indices:
        raise ConfigError(f"action.joints: {config.joints!r} selects none of the joints {joint_names}")
    return indices


class ActionMap:
    """Holds one env step's action as per-joint torque terms and combines them with the
    controller's torques at every tick of the step.

    joint_names: model joint order; kp [N·m/rad]: the controller's joint gains (n,);
    torque_limit [N·m] (n,)."""

    def __init__(
        self, config: ActionConfig, joint_names: tuple[str, ...], kp: np.ndarray, torque_limit: np.ndarray
    ) -> None:
        self.config = config
        self.joints = np.array(action_joints(config, joint_names), dtype=np.intp)
        self.joint_names = tuple(joint_names[i] for i in self.joints)
        scale = config.resolved_scale
        if config.mode == "residual_targets":
            per_unit = kp[self.joints] * scale
        else:
            per_unit = torque_limit[self.joints] * scale
        self.per_unit = per_unit
        """[N·m] per unit of action, per driven joint."""
        self.torque_limit = np.asarray(torque_limit, dtype=float)
        self._term = np.zeros(self.joints.size)
        self._torques = np.zeros(self.torque_limit.size)
        self._replace = config.mode == "torques"
        self.effort = 0.0
        """mean_j (τ_j / τ_max,j)² of the last :meth:`torques`."""

    @property
    def size(self) -> int:
        """Dimension of the action."""
        return int(self.joints.size)

    def hold(self, action: np.ndarray) -> None:
        """Take ``action`` (clipped to [-1, 1]) for the coming ticks."""
        np.multiply(np.clip(action, -1.0, 1.0), self.per_unit, out=self._term)

    def torques(self, controller_torques: np.ndarray) -> np.ndarray:
        """This tick's torques [N·m] (a buffer rewritten at the next call): the controller's,
        with the held action added (residual modes) or substituted (``torques``) on the driven
        joints, clipped to the limits. :attr:`effort` is then mean_j (τ_j / τ_max,j)²."""
        self.effort = _combine(
            controller_torques, self.joints, self._term, self._replace, self.torque_limit, self._torques
        )
        return self._torques


@njit
def _combine(controller_torques, joints, term, replace, limit, out):
    """out = clip(controller torques with ``term`` added on (or, if ``replace``, written to) the
    ``joints``, ±limit); returns mean((out / limit)²)."""
    n = out.size
    for i in range(n):
        out[i] = controller_torques[i]
    for k in range(joints.size):
        j = joints[k]
        out[j] = term[k] if replace else out[j] + term[k]
    effort = 0.0
    for i in range(n):
        if out[i] > limit[i]:
            out[i] = limit[i]
        elif out[i] < -limit[i]:
            out[i] = -limit[i]
        ratio = out[i] / limit[i]
        effort += ratio * ratio
    return effort / n
