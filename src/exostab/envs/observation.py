"""The observation of ``ExoWalk-v0``: what the hardware measures, plus the controller's step
phase and stance leg, in one flat float64 vector.

Layout (:class:`ObservationLayout`; n = 12 joints, 6 IMUs on the shipped models)::

    [ joint positions (n) [rad] | joint velocities (n) [rad/s]
    | per IMU, in the model's IMU order: quaternion (4) (w, x, y, z) of the IMU frame in the
      world, angular velocity (3) [rad/s] and proper acceleration (3) [m/s²] in the IMU frame
    | per foot, left then right: four 3-axis load cells (4 × 3, row-major) [N], ground on foot in
      the sole frame (front left, front right, rear left, rear right)
    | phase τ (1) of the current step (0 at its start, ≈ 1 at the gait's impact)
    | stance (1): 1.0 if the left leg is the stance leg, 0.0 if the right ]

The measurements are a :class:`~exostab.control.sensors.SensorReading`'s flat buffer without its
time stamp, through the reality gap's sensor model (noise, bias, quantisation) exactly as the
controller receives them; phase and stance are the controller's own estimate after its tick on
that reading (impact detection from the load cells), not the simulator's truth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from exostab.control.sensors import CELLS_SIZE, IMU_SIZE, SensorLayout


@dataclass(frozen=True)
class ObservationLayout:
    """Offsets of the observation's parts (module docstring), from the reading's layout and the
    model's joint names."""

    sensors: SensorLayout
    joint_names: tuple[str, ...]

    @property
    def joint_positions(self) -> slice:
        """Encoder positions [rad], model joint order."""
        return slice(0, self.sensors.joint_count)

    @property
    def joint_velocities(self) -> slice:
        """Encoder velocities [rad/s], model joint order."""
        n = self.sensors.joint_count
        return slice(n, 2 * n)

    def imu(self, name: str) -> slice:
        """IMU ``name``'s quaternion (4), gyro (3) [rad/s] and accelerometer (3) [m/s²]."""
        start = self.sensors.imu(name) - 1
        return slice(start, start + IMU_SIZE)

    def load_cells(self, side: str) -> slice:
        """``side``'s four 3-axis load cells [N], row-major (4, 3)."""
        start = self.sensors.cells(side) - 1
        return slice(start, start + CELLS_SIZE)

    @property
    def phase(self) -> int:
        """Index of the step phase τ."""
        return self.sensors.size - 1

    @property
    def stance(self) -> int:
        """Index of the stance flag (1.0 left, 0.0 right)."""
        return self.sensors.size

    @property
    def size(self) -> int:
        """Length of the observation."""
        return self.sensors.size + 1

    def names(self) -> tuple[str, ...]:
        """One name per entry, e.g. ``joint_positions.LeftSagittalHipJoint``,
        ``pelvis_imu.gyro[1]``, ``load_cells.left[2, 0]`` (cell 2, x)."""
        names = [f"joint_positions.{joint}" for joint in self.joint_names]
        names += [f"joint_velocities.{joint}" for joint in self.joint_names]
        for imu in self.sensors.imu_names:
            names += [f"{imu}.quat[{i}]" for i in range(4)]
            names += [f"{imu}.gyro[{i}]" for i in range(3)]
            names += [f"{imu}.accel[{i}]" for i in range(3)]
        for side in self.sensors.sides:
            names += [f"load_cells.{side}[{cell}, {axis}]" for cell in range(4) for axis in range(3)]
        return (*names, "phase", "stance_left")

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of the Box: unbounded, except the stance flag in [0, 1]."""
        low = np.full(self.size, -np.inf)
        high = np.full(self.size, np.inf)
        low[self.stance], high[self.stance] = 0.0, 1.0
        return low, high
