"""The controller of the hanging-leg test (paper Sec. IV-A, Fig. 7): with the exoskeleton
hoisted, the hip and knee of one leg follow smooth random targets while its ankle is either held
at zero (``joint``) or kept flat by the swing-foot IK from the shank IMU (``ik``).

A plain class like the walking controller: ``step(reading, dt) -> HangingLegCommand``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exostab.control.ankle_kinematics import AnkleGeometry, AnkleKinematics, SwingFootIK
from exostab.control.sensors import SensorReading
from exostab.errors import ConfigError
from exostab.model.description import ExoDescription, quat_to_matrix
from exostab.model.side import Side

MODES = ("ik", "joint")


@dataclass(frozen=True)
class HangingLegCommand:
    """torques (n,) [N·m] within the limits; ik_converged: the swing-foot IK converged (True in
    ``joint`` mode)."""

    torques: np.ndarray
    ik_converged: bool


class HangingLegController:
    """Drive (frontal hip, sagittal hip, knee) of ``side`` to ``offsets`` + Σ amplitude ·
    sin(2π frequency t + phase) (each (3, k) [rad], [Hz], [rad]); every other joint is held at
    0 by joint PD, the ankle in ``mode``."""

    def __init__(
        self,
        description: ExoDescription,
        mode: str,
        side: str,
        offsets: np.ndarray,
        amplitudes: np.ndarray,
        frequencies: np.ndarray,
        phases: np.ndarray,
    ) -> None:
        if mode not in MODES:
            raise ConfigError(f"mode: expected 'ik' or 'joint', got {mode!r}")
        self.mode, self.side = mode, Side.parse(side)
        geometry = AnkleGeometry.from_description(description, side)
        self.kinematics = AnkleKinematics(geometry)
        self.ik = SwingFootIK(self.kinematics)
        names = description.joint_names
        prefix = self.side.prefix
        self.driven = [
            names.index(f"{prefix}{j}Joint") for j in ("FrontalHip", "SagittalHip", "SagittalKnee")
        ]
        self.ankle = [geometry.index_sagittal, geometry.index_henke]
        self.kp = np.array([j.kp for j in description.joints])
        self.kd = np.array([j.kd for j in description.joints])
        self.limits = np.array([j.torque_limit for j in description.joints])
        self.offsets, self.amplitudes = np.asarray(offsets), np.asarray(amplitudes)
        self.frequencies, self.phases = np.asarray(frequencies), np.asarray(phases)
        self._n = len(names)

    def reset(self, time: float = 0.0) -> None:
        """Nothing to reset but the IK's warm start (kept, as the walking controller keeps it)."""

    def step(self, reading: SensorReading, dt: float = 0.001) -> HangingLegCommand:
        """Torques for one tick (``dt`` unused: the targets are functions of ``reading.time``)."""
        target = np.zeros(self._n)
        phase = 2 * math.pi * self.frequencies * reading.time + self.phases
        target[self.driven] = self.offsets + (self.amplitudes * np.sin(phase)).sum(axis=1)
        converged = True
        if self.mode == "ik":
            rotation_imu = quat_to_matrix(reading.imus[f"{self.side}_tibia_imu"].quat)
            result = self.ik.solve(self.kinematics.rotation_shank_from_imu(rotation_imu))
            target[self.ankle] = (result.q_sagittal, result.q_henke)
            converged = result.converged
        torques = self.kp * (target - reading.joint_positions) - self.kd * reading.joint_velocities
        return HangingLegCommand(np.clip(torques, -self.limits, self.limits), converged)
