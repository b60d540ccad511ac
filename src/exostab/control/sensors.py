"""What the exoskeleton's computer sees at each control tick, and what it sends back.

A :class:`SensorReading` holds exactly the hardware's measurements: joint encoders, IMUs and the
four 3-axis load cells of each foot. The simulator adapter (:mod:`exostab.sim`) fills it from
MuJoCo with the configured noise, bias, quantisation and delay; on hardware a driver would.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class ImuReading:
    """One IMU: orientation quaternion (w, x, y, z) of the IMU frame in the world, angular
    velocity in [rad/s] and proper acceleration in [m/s²], both in the IMU frame."""

    quat: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray


@dataclass(frozen=True)
class SensorReading:
    """All measurements at time ``time`` [s].

    joint_positions [rad], joint_velocities [rad/s]: (12,) in model joint order (encoders);
    imus: by IMU site name (``pelvis_imu``, ``left_tibia_imu``, ...);
    load_cells: by side ('left', 'right'), (4, 3) forces in [N] in the sole frame, ground on
    foot, cells in the model's order (front left, front right, rear left, rear right).
    """

    time: float
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    imus: dict[str, ImuReading]
    load_cells: dict[str, np.ndarray]


@dataclass(frozen=True)
class ControlStatus:
    """What the controller did at one tick.

    stance: current stance side; phase: τ of the current step; steps: impacts detected so
    far; impact: an impact was detected at this tick; faults: sensor faults flagged at this
    tick (e.g. 'nan:joint_positions', 'spike:load_cells.left', 'dead_cell:right[2]');
    ik_converged, ik_iterations: the swing-ankle Newton–Raphson; cop_saturated: the COP filter
    changed the stance-ankle torques; desired_pelvis_rpy: (3,) [rad].
    """

    stance: str
    phase: float
    steps: int
    impact: bool
    faults: tuple[str, ...] = ()
    ik_converged: bool = True
    ik_iterations: int = 0
    cop_saturated: bool = False
    desired_pelvis_rpy: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass(frozen=True)
class ControlCommand:
    """torques: (12,) joint torques in [N·m], already within the actuator limits."""

    torques: np.ndarray
    status: ControlStatus
