"""Posture trim: the pelvis orientation the stance ankle tracks, corrected slowly from the load
cells' COP (issue 11; ours, not from the paper).

The pelvis loop makes the pelvis IMU read the gait's desired roll and pitch. Two things the
controller cannot see then shift the whole body over the stance foot:

- an IMU orientation bias b: the loop holds the true pelvis at ``desired − b``;
- a user heavier or lighter than modelled, or with the COM elsewhere: the same posture puts the
  COM elsewhere over the foot.

Either way the stance foot's COP, which the load cells measure without either error, moves off
the gait's own COP at that phase, and the stance ankle spends its COP window (a few cm at the
heel, see :mod:`exostab.control.cop_filter`) holding the shifted body. The trim turns that COP
error into an offset on the desired pelvis roll and pitch, so the loop leans the body back over
the gait's COP. Per stride, at each impact:

    trim_pitch += g · ē_x / h,     trim_roll −= g · ē_y / h,

with ē the mean of (nominal − measured) COP over the last two steps (one per foot; the walk's
first step, which has no partner yet, its own), x, y in the
stance sole frame (x toward the toe, y to the left), h the gait's mean COM height above the sole
(a lean δ moves the COM by h δ: +pitch toward +x, +roll toward −y) and g the gain per step.

Why per step and over a stride, both found on the ``ideal`` profile (comfort default gait, seed
0): the COP error within a step carries the COM's acceleration, which changes sign within the
step and first goes the wrong way when the body is leaned (an integrator on it, at a 2 s time
constant, toppled the ideal walk within 3 steps); and a COP that sits inward (or outward) on both
soles is the gait's width, not a lean, whereas a lean moves both soles' COP the same way (per
step, the roll trim flipped sign with the stance leg and grew). Samples count only while the
stance foot carries the body (Fz above ``min_normal_force``, past the leg swap's blend), and the
trim is clipped to ``limit``.

Nominal COP: the gait's inverse dynamics with the stance sole flat, as a table over τ
(:func:`nominal_cop_table`), in the right sole's frame; a left stance mirrors y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exostab.errors import ConfigError
from exostab.gait.gait_file import Gait
from exostab.model.description import ExoDescription
from exostab.model.load_cells import LoadCellArray
from exostab.model.side import Side


@dataclass(frozen=True)
class NominalCop:
    """The gait's COP over its step: tau (N,) increasing in [0, 1]; cop (N, 2) [m] in the right
    stance sole's frame (a left stance mirrors y)."""

    tau: np.ndarray
    cop: np.ndarray

    def at(self, stance: str, phase: float) -> tuple[float, float]:
        """(x, y) [m] in ``stance``'s sole frame at τ = ``phase`` (clamped to the table)."""
        x = float(np.interp(phase, self.tau, self.cop[:, 0]))
        y = float(np.interp(phase, self.tau, self.cop[:, 1]))
        return x, (-y if Side.parse(stance) == "left" else y)


class PostureTrim:
    """The trim (roll, pitch) [rad] on the desired pelvis orientation (module docstring).

    nominal: the gait's COP; height [m]: COM height above the sole; gain [-] per step; limit
    [rad]: |trim| per axis; min_normal_force [N]: below it the foot is not carrying the body.
    """

    def __init__(
        self,
        nominal: NominalCop,
        height: float,
        gain: float = 0.5,
        limit: float = math.radians(3.0),
        min_normal_force: float = 300.0,
    ) -> None:
        for name, value in (("height", height), ("gain", gain), ("limit", limit)):
            if not value > 0:
                raise ConfigError(f"posture_trim: {name} must be positive, got {value}")
        self.nominal = nominal
        self.height = height
        self.gain = gain
        self.limit = limit
        self.min_normal_force = min_normal_force
        self.reset()

    def reset(self) -> None:
        """Start from no trim."""
        self.roll = 0.0
        self.pitch = 0.0
        self._sum = np.zeros(2)
        self._count = 0
        self.last_error = np.zeros(2)
        self._have_last = False

    def update(self, stance: str, phase: float, corner_forces: np.ndarray, cells: LoadCellArray) -> None:
        """Add one tick's COP error: ``corner_forces`` (4, 3) [N] of the stance foot's ``cells``
        in its sole frame."""
        normal = corner_forces[:, 2]
        total = ((normal[0] + normal[1]) + normal[2]) + normal[3]
        if not total >= self.min_normal_force:
            return
        # LoadCellArray.center_of_pressure with its sums in a fixed order (numpy's matrix
        # product picks its own by CPU; the compiled kernel sums in this one).
        positions = cells.position_cells_in_sole
        x = ((normal[0] * positions[0, 0] + normal[1] * positions[1, 0]) + normal[2] * positions[2, 0]) + (
            normal[3] * positions[3, 0]
        )
        y = ((normal[0] * positions[0, 1] + normal[1] * positions[1, 1]) + normal[2] * positions[2, 1]) + (
            normal[3] * positions[3, 1]
        )
        x_nominal, y_nominal = self.nominal.at(stance, phase)
        self._sum[0] += x_nominal - float(x / total)
        self._sum[1] += y_nominal - float(y / total)
        self._count += 1

    def end_step(self) -> None:
        """At an impact: move the trim by ``gain`` times the lean that the stride's mean COP
        error asks for."""
        if self._count:
            step_error = self._sum / self._count
            # Over a stride (both feet): a COP that sits inward (or outward) on both soles is the
            # gait's width, not a lean; a lean moves both the same way.
            error = 0.5 * (step_error + self.last_error) if self._have_last else step_error
            self.last_error, self._have_last = step_error, True
            limit = self.limit
            self.pitch = min(max(self.pitch + self.gain * error[0] / self.height, -limit), limit)
            self.roll = min(max(self.roll - self.gain * error[1] / self.height, -limit), limit)
        self._sum[:] = 0.0
        self._count = 0


def nominal_cop_table(
    gait: Gait, description: ExoDescription, samples: int = 101
) -> tuple[NominalCop, float]:
    """The gait's :class:`NominalCop` (first domain; a right stance, or mirrored into one) and
    its mean COM height above the stance sole [m], from the gait check's inverse dynamics with
    the stance sole flat at the origin."""
    # The check's sampler, imported here: only a controller with the trim needs it.
    from exostab.control.com_estimator import BodyKinematics
    from exostab.gait.check.checker import nominal_domain_samples
    from exostab.model.rotations import rotation_from_rpy

    domain = gait.domains[0]
    sampled = nominal_domain_samples(gait, description, samples)[0]
    cop = np.array(sampled.cop_in_sole, dtype=float)
    if Side.parse(domain.stance) == "left":
        cop[:, 1] = -cop[:, 1]
    kinematics = BodyKinematics(description)
    heights = []
    for qpos, rpy, joints in zip(sampled.qpos, sampled.base_rpy, sampled.joint_positions, strict=True):
        rotations, positions = kinematics.poses(joints)
        heights.append(qpos[2] + (rotation_from_rpy(rpy) @ kinematics.com_in_pelvis(rotations, positions))[2])
    return NominalCop(np.asarray(sampled.tau, dtype=float), cop), float(np.mean(heights))
