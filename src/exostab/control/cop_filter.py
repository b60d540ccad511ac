"""COP filter: saturate the stance-ankle torques so the stance foot stays in rigid contact
(paper Eq. 5-6).

Frames: the foot (Henke ankle) body, origin at the ankle joint; the ground force F (measured by
the four load cells, ground on foot) acts at the COP p = (x, y, z_sole) on the sole plane.
For a massless foot, equilibrium about each ankle axis gives the joint torques

    u_sa = −(p × F) · s,     u_ha = −(p × F) · a,

with s the sagittal-ankle axis and a the Henke axis, both expressed in the foot frame. These are
linear in (x, y), so the torques a controller commands imply a COP. The paper bounds each torque
separately by the foot dimensions (Eq. 5-6, ``Fz[−x_h, x_t] − Fx z_a`` and
``Fz[−y_i, y_e] − Fy z_a``), which is exact only when the axes are aligned with the foot. Here the
2 × 2 map through the actual (inclined) Henke axis is inverted instead: the commanded torques
give the implied COP; if that COP lies outside the sole rectangle shrunk by α (about its
centre), it is clipped to the rectangle and the torques are recomputed from the clipped COP. The
filter is therefore the identity whenever the COP is inside, and otherwise returns the torques
closest (in COP) to the command that keep the foot flat. With Fz below ``min_normal_force`` the
foot cannot carry any ankle torque and the torques are zeroed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exostab.control.ankle_kinematics import axis_rotation, skew
from exostab.control.fixed_order import apply2, row_times3
from exostab.model.description import ExoDescription, Foot
from exostab.model.side import Side

SINGULAR = 1e-12
"""|det| of the COP map below this times |F|² [N²] is singular (the COP is undetermined)."""


@dataclass(frozen=True)
class CopFilterResult:
    """torque_sagittal, torque_henke [N·m] after filtering; saturated: they were changed;
    cop_commanded, cop_applied: (x, y) in the foot frame [m] (NaN when the foot is unloaded)."""

    torque_sagittal: float
    torque_henke: float
    saturated: bool
    cop_commanded: tuple[float, float]
    cop_applied: tuple[float, float]


class CopFilter:
    """Stance-ankle torque saturation for one foot.

    alpha: shrink factor (< 1) of the sole rectangle about its centre; min_normal_force [N].
    """

    def __init__(
        self,
        foot: Foot,
        axis_sagittal: np.ndarray,
        axis_henke: np.ndarray,
        alpha: float = 0.8,
        min_normal_force: float = 30.0,
    ) -> None:
        if not 0.0 < alpha <= 1.0:
            raise ValueError(f"alpha: expected 0 < alpha <= 1, got {alpha}")
        half = foot.sole_half_extent_in_foot
        centre = np.asarray(foot.sole_pos, dtype=float)
        self.x_range = (centre[0] - alpha * half[0], centre[0] + alpha * half[0])
        self.y_range = (centre[1] - alpha * half[1], centre[1] + alpha * half[1])
        self.z_sole = float(foot.position_sole_in_foot[2])
        self.alpha = alpha
        self.min_normal_force = min_normal_force
        self._axis_sagittal = np.asarray(axis_sagittal, dtype=float)
        self._axis_henke = np.asarray(axis_henke, dtype=float)
        self._skew_h = skew(self._axis_henke)
        self._skew_h2 = self._skew_h @ self._skew_h

    @classmethod
    def from_description(
        cls, description: ExoDescription, side: str, alpha: float = 0.8, min_normal_force: float = 30.0
    ) -> CopFilter:
        prefix = Side.parse(side).prefix
        return cls(
            description.foot(side),
            np.asarray(description.body(f"{prefix}SagittalAnkleLink").joint.axis),
            np.asarray(description.body(f"{prefix}HenkeAnkleLink").joint.axis),
            alpha,
            min_normal_force,
        )

    def _rows(self, force: np.ndarray, q_henke: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # Sagittal axis seen from the foot: the Henke rotation turns the foot relative to it.
        sagittal = row_times3(self._axis_sagittal, axis_rotation(self._skew_h, self._skew_h2, q_henke))
        fx, fy, fz = force
        z = self.z_sole
        rows, offsets = [], []
        for axis in (sagittal, self._axis_henke):
            sx, sy, sz = axis
            # (p × F)·axis = x (sz Fy − sy Fz) + y (sx Fz − sz Fx) + z (sy Fx − sx Fy)
            rows.append((sz * fy - sy * fz, sx * fz - sz * fx))
            offsets.append(z * (sy * fx - sx * fy))
        return np.array(rows), np.array(offsets), sagittal

    def torques_for_cop(
        self, force: np.ndarray, q_henke: float, cop: tuple[float, float]
    ) -> tuple[float, float]:
        """Ankle torques [N·m] that balance ``force`` [N] (foot frame) applied at ``cop`` [m]."""
        rows, offsets, _ = self._rows(force, q_henke)
        moments = apply2(rows, np.asarray(cop, dtype=float)) + offsets
        return -float(moments[0]), -float(moments[1])

    def filter(
        self, torque_sagittal: float, torque_henke: float, force: np.ndarray, q_henke: float
    ) -> CopFilterResult:
        """Filter commanded stance torques [N·m] given the measured ground force [N] (foot
        frame = sole frame axes) and the Henke angle [rad]."""
        force = np.asarray(force, dtype=float)
        if not (
            force[2] >= self.min_normal_force
            and math.isfinite(torque_sagittal)
            and math.isfinite(torque_henke)
        ):
            nan = (math.nan, math.nan)
            return CopFilterResult(0.0, 0.0, True, nan, nan)
        rows, offsets, _ = self._rows(force, q_henke)
        # Implied COP: rows · (x, y) = −u − offsets.
        (a, b), (c, d) = rows.tolist()
        offset_sagittal, offset_henke = offsets.tolist()
        right = (-torque_sagittal - offset_sagittal, -torque_henke - offset_henke)
        determinant = a * d - b * c
        fx, fy, fz = (float(v) for v in force)
        if not abs(determinant) > SINGULAR * (fx * fx + fy * fy + fz * fz):
            # The force leaves the COP undetermined (e.g. along the Henke axis): the ankle
            # torques that keep the foot flat are unknown, so none is applied.
            nan = (math.nan, math.nan)
            return CopFilterResult(0.0, 0.0, True, nan, nan)
        cop = ((d * right[0] - b * right[1]) / determinant, (a * right[1] - c * right[0]) / determinant)
        commanded = (float(cop[0]), float(cop[1]))
        # A tolerance of 1 nm: COPs on the border (round-off of the 2 × 2 solve) count as inside.
        if (
            self.x_range[0] - 1e-9 <= cop[0] <= self.x_range[1] + 1e-9
            and self.y_range[0] - 1e-9 <= cop[1] <= self.y_range[1] + 1e-9
        ):
            return CopFilterResult(torque_sagittal, torque_henke, False, commanded, commanded)
        clipped = (
            min(max(cop[0], self.x_range[0]), self.x_range[1]),
            min(max(cop[1], self.y_range[0]), self.y_range[1]),
        )
        moments = apply2(rows, np.asarray(clipped, dtype=float)) + offsets
        return CopFilterResult(-float(moments[0]), -float(moments[1]), True, commanded, clipped)
