"""Standing calibration: what a clinic measures before the first step (issue 11; ours, not from
the paper).

The user stands in the exoskeleton, both soles flat on level ground, at rest. Then two things the
walking controller cannot see are measurable from its own sensors:

- **each IMU's orientation bias.** With both soles flat, the leg forward kinematics (encoders,
  the model's links) give every link's roll and pitch exactly; the IMU's reading differs from
  it by its bias. The bias is kept as a rotation B in the IMU frame (R_measured = R_true · B);
  the world yaw, which the legs cannot give, is taken from the reading itself, so B is the
  smallest rotation consistent with both.
- **where the body's COM really is.** At rest the load cells' COP (both soles, summed) is the
  ground projection of the true COM. Its offset Δ from the model's COM at the same joint angles
  is what a heavier torso, a COM elsewhere, or sagging flexible joints move.

The controller then reads its IMUs through B⁻¹. With ``calibration_lean`` it also leans its
desired pelvis roll and pitch so that the COM goes back over the gait's: a lean δ about the
ankles moves the COM by h δ (h the COM height above the soles; +pitch towards +x, +roll towards
−y, as in :mod:`exostab.control.posture_trim`), so pitch = −Δx / h and roll = +Δy / h, in the
pelvis's heading axes, clipped to ``limit``. That lean walked fewer steps than no lean on the
mass-error profile (docs/control.md), so it is off unless asked for. With ``calibration_shift``
the controller steps under the lateral offset instead: both legs turn about the pelvis x axis by
Δy / L through the hips (:class:`~exostab.control.hip_regulator.HipRegulator`), which walked
more steps on the hardware profile (docs/control.md); also off unless asked for.

Both readings are relative to the same stand of the nominal robot (``reference``), which
removes what the procedure itself gets wrong: a soft contact sinks unevenly under the COP and
tilts the soles by ≈ 0.05°, and the PD-held pose still creeps by ≈ 1 mm of COP after 3 s.

What it assumes: level ground under both soles (the walk's start zone), a still robot, the
model's link geometry. It does not see a mass error that leaves the COM's ground projection in
place (a heavier user with the same COM), nor biases that change during the walk.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from exostab.control.com_estimator import BodyKinematics
from exostab.control.sensors import SensorReading
from exostab.errors import ConfigError
from exostab.model.description import ExoDescription, quat_to_matrix
from exostab.model.load_cells import LoadCellArray
from exostab.model.rotations import rotation_from_rpy, rpy_from_rotation

LEAN_LIMIT = math.radians(3.0)
"""Largest calibrated lean [rad] per axis (the posture trim's limit; chosen, not tuned)."""
MIN_STANDING_LOAD = 0.5
"""Both soles together must carry at least this fraction of the model's weight at rest."""


@dataclass(frozen=True)
class StandingCalibration:
    """A standing calibration's result.

    imu_bias: per IMU name, B (3, 3), the bias as a rotation in the IMU frame
    (R_measured = R_true · B); com_offset (2,) [m]: true − model COM, horizontal, in the pelvis's
    heading axes (x forward, y left); com_height [m]: the model COM's height above the soles;
    lean_rpy (2,) [rad]: the (roll, pitch) added to the desired pelvis orientation;
    weight_ratio [-]: the load cells' total Fz over the model's weight; samples: readings used.
    """

    imu_bias: dict[str, np.ndarray]
    com_offset: np.ndarray
    com_height: float
    lean_rpy: np.ndarray
    weight_ratio: float
    samples: int

    def bias_rpy(self, name: str) -> np.ndarray:
        """IMU ``name``'s bias as (roll, pitch, yaw) [rad] (for reports)."""
        return rpy_from_rotation(self.imu_bias[name])

    def summary(self) -> dict[str, object]:
        """JSON-ready values (degrees and millimetres)."""
        return {
            "imu_bias_deg": {
                name: np.degrees(self.bias_rpy(name)).round(3).tolist() for name in self.imu_bias
            },
            "com_offset_mm": (1000.0 * self.com_offset).round(1).tolist(),
            "lean_deg": np.degrees(self.lean_rpy).round(3).tolist(),
            "weight_ratio": round(self.weight_ratio, 4),
            "samples": self.samples,
        }


def _mean_rotation(quats: np.ndarray) -> np.ndarray:
    """The rotation of the sign-aligned, normalised mean of (N, 4) quaternions (w, x, y, z)."""
    aligned = quats * np.sign(quats @ quats[0])[:, None]
    mean = aligned.mean(axis=0)
    return quat_to_matrix(mean / np.linalg.norm(mean))


def calibrate_standing(
    readings: Sequence[SensorReading],
    description: ExoDescription,
    reference: StandingCalibration | None = None,
    limit: float = LEAN_LIMIT,
) -> StandingCalibration:
    """The calibration from ``readings`` of the robot standing still with both soles flat on
    level ground (see the module docstring), relative to ``reference``: the same stand's
    calibration on the nominal model (what the sensors of a robot exactly as modelled would
    read; it carries the procedure's own errors, e.g. soles tilted by a soft contact's uneven
    sink, a stance still settling). Raises :class:`~exostab.errors.ConfigError` when there are no
    readings or the soles do not carry the body."""
    if not readings:
        raise ConfigError("standing calibration: expected at least one standing reading, got none")
    kinematics = BodyKinematics(description)
    joints = np.mean([r.joint_positions for r in readings], axis=0)
    rotations, positions = kinematics.poses(joints)
    feet = {foot.side: foot for foot in description.feet}
    # The level frame: the right sole's (flat on the ground, so its z is the world's up).
    right = feet["right"]
    right_body = kinematics.index[right.body]
    rotation_pelvis_in_level = rotations[right_body].T
    origin = positions[right_body] + rotations[right_body] @ right.position_sole_in_foot

    imu_bias = {}
    for imu in description.imus:
        rotation_imu_in_pelvis = rotations[kinematics.index[imu.body]] @ quat_to_matrix(imu.quat)
        true_in_level = rotation_pelvis_in_level @ rotation_imu_in_pelvis
        measured = _mean_rotation(np.array([r.imus[imu.name].quat for r in readings]))
        # measured = Rz(ψ) · true_in_level · B, B small: ψ from the reading, then B.
        heading = rpy_from_rotation(measured @ true_in_level.T)[2]
        imu_bias[imu.name] = true_in_level.T @ rotation_from_rpy((0.0, 0.0, heading)).T @ measured

    # COP of both soles (load cells, mean over the readings) against the model COM, level frame.
    moment, load = np.zeros(2), 0.0
    for side, foot in feet.items():
        cells = np.mean([r.load_cells[side] for r in readings], axis=0)
        fz = float(cells[:, 2].sum())
        if fz <= 0.0:
            continue
        cop_in_sole = LoadCellArray.from_foot(foot).center_of_pressure(cells, min_normal_force=0.0)
        body = kinematics.index[foot.body]
        point_in_foot = np.asarray(foot.position_sole_in_foot, dtype=float) + np.array([*cop_in_sole, 0.0])
        point = rotation_pelvis_in_level @ (positions[body] + rotations[body] @ point_in_foot - origin)
        moment += fz * point[:2]
        load += fz
    weight = kinematics.total_mass * description.gravity
    if load < MIN_STANDING_LOAD * weight:
        raise ConfigError(
            f"standing calibration: the soles carry {load:.0f} N, expected at least "
            f"{MIN_STANDING_LOAD:.0%} of the model's weight ({weight:.0f} N): the robot is not standing"
        )
    com = rotation_pelvis_in_level @ (kinematics.com_in_pelvis(rotations, positions) - origin)
    offset_level = moment / load - com[:2]
    # Into the pelvis's heading axes (the right sole is turned by its toe-out).
    pelvis_heading = rpy_from_rotation(rotation_pelvis_in_level)[2]
    offset = rotation_from_rpy((0.0, 0.0, -pelvis_heading))[:2, :2] @ offset_level
    weight_ratio = load / weight
    if reference is not None:
        imu_bias = {name: bias @ reference.imu_bias[name].T for name, bias in imu_bias.items()}
        offset = offset - reference.com_offset
        weight_ratio = weight_ratio / reference.weight_ratio
    height = float(com[2])
    lean = np.clip(np.array([offset[1] / height, -offset[0] / height]), -limit, limit)
    return StandingCalibration(
        imu_bias=imu_bias,
        com_offset=offset,
        com_height=height,
        lean_rpy=lean,
        weight_ratio=weight_ratio,
        samples=len(readings),
    )
