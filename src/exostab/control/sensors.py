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
class SensorLayout:
    """Where each measurement sits in a reading's flat buffer (float64), in this order:

    ``[time | joint positions (n) | joint velocities (n) | per IMU: quat (4), gyro (3),
    accel (3) | per side: load cells (4 × 3, row-major)]``

    with the IMUs in ``imu_names`` order and the sides in ``sides`` order. This is what a
    firmware driver would hand over: one contiguous packet, no per-tick objects.
    """

    joint_count: int
    imu_names: tuple[str, ...]
    sides: tuple[str, ...] = ("left", "right")

    @property
    def positions(self) -> int:
        """Offset of the joint positions."""
        return 1

    @property
    def velocities(self) -> int:
        """Offset of the joint velocities."""
        return 1 + self.joint_count

    def imu(self, name: str) -> int:
        """Offset of IMU ``name``'s quaternion (gyro at +4, accel at +7)."""
        return 1 + 2 * self.joint_count + IMU_SIZE * self.imu_names.index(name)

    def cells(self, side: str) -> int:
        """Offset of ``side``'s (4, 3) load cells."""
        return 1 + 2 * self.joint_count + IMU_SIZE * len(self.imu_names) + CELLS_SIZE * self.sides.index(side)

    @property
    def size(self) -> int:
        """Length of the buffer."""
        return 1 + 2 * self.joint_count + IMU_SIZE * len(self.imu_names) + CELLS_SIZE * len(self.sides)


IMU_SIZE = 10
"""Floats per IMU in a :class:`SensorLayout` (quaternion, gyro, accelerometer)."""
CELLS_SIZE = 12
"""Floats per foot in a :class:`SensorLayout` (four 3-axis load cells)."""


class SensorReading:
    """All measurements at time ``time`` [s], as named views on one flat buffer
    (:attr:`buffer`, laid out by :attr:`layout`).

    joint_positions [rad], joint_velocities [rad/s]: (n,) in model joint order (encoders);
    imus: by IMU site name (``pelvis_imu``, ``left_tibia_imu``, ...);
    load_cells: by side ('left', 'right'), (4, 3) forces in [N] in the sole frame, ground on
    foot, cells in the model's order (front left, front right, rear left, rear right).

    The constructor copies its arguments into a new buffer; :meth:`on_buffer` wraps an existing
    one, which a sensor driver then rewrites in place every tick (so a consumer that keeps a
    reading past its tick must :meth:`copy` it).
    """

    __slots__ = ("layout", "buffer", "joint_positions", "joint_velocities", "imus", "load_cells")

    def __init__(
        self,
        time: float,
        joint_positions: np.ndarray,
        joint_velocities: np.ndarray,
        imus: dict[str, ImuReading],
        load_cells: dict[str, np.ndarray],
    ) -> None:
        layout = SensorLayout(len(joint_positions), tuple(imus), tuple(load_cells))
        self._bind(layout, np.empty(layout.size))
        self.buffer[0] = time
        self.joint_positions[:] = joint_positions
        self.joint_velocities[:] = joint_velocities
        for name, imu in imus.items():
            view = self.imus[name]
            view.quat[:] = imu.quat
            view.gyro[:] = imu.gyro
            view.accel[:] = imu.accel
        for side, cells in load_cells.items():
            self.load_cells[side][:] = cells

    @classmethod
    def on_buffer(cls, layout: SensorLayout, buffer: np.ndarray | None = None) -> SensorReading:
        """A reading whose fields are views on ``buffer`` (a new zeroed one if None)."""
        reading = cls.__new__(cls)
        if buffer is None:
            buffer = np.zeros(layout.size)
        if buffer.shape != (layout.size,) or buffer.dtype != np.float64:
            raise ValueError(
                f"buffer: expected float64 of shape ({layout.size},), got {buffer.dtype} {buffer.shape}"
            )
        reading._bind(layout, buffer)
        return reading

    def _bind(self, layout: SensorLayout, buffer: np.ndarray) -> None:
        n = layout.joint_count
        self.layout = layout
        self.buffer = buffer
        self.joint_positions = buffer[1 : 1 + n]
        self.joint_velocities = buffer[1 + n : 1 + 2 * n]
        self.imus = {}
        for name in layout.imu_names:
            start = layout.imu(name)
            self.imus[name] = ImuReading(
                buffer[start : start + 4], buffer[start + 4 : start + 7], buffer[start + 7 : start + 10]
            )
        self.load_cells = {
            side: buffer[layout.cells(side) : layout.cells(side) + CELLS_SIZE].reshape(4, 3)
            for side in layout.sides
        }

    @property
    def time(self) -> float:
        """Time stamp [s]."""
        return float(self.buffer[0])

    def copy(self) -> SensorReading:
        """A reading on a copy of the buffer."""
        return SensorReading.on_buffer(self.layout, self.buffer.copy())

    def __repr__(self) -> str:
        return f"SensorReading(time={self.time!r}, layout={self.layout!r})"


@dataclass(frozen=True)
class ControlStatus:
    """What the controller did at one tick.

    stance: current stance side; phase: τ of the current step; steps: impacts detected so
    far; impact: an impact was detected at this tick; faults: sensor faults flagged at this
    tick (e.g. 'nan:joint_positions', 'spike:load_cells.left', 'dead_cell:right[2]');
    ik_converged, ik_iterations: the swing-ankle Newton–Raphson; cop_saturated: the COP filter
    changed the stance-ankle torques; desired_pelvis_rpy: (3,) [rad]; mode: the fault mode
    ('normal', 'safe', 'resuming'; :mod:`exostab.control.fault_monitor`).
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
    mode: str = "normal"


@dataclass(frozen=True)
class ControlCommand:
    """torques: (12,) joint torques in [N·m], within the actuator limits; requested: the
    command before the final guard (non-finite → 0) and clip to the limits (None when the
    controller does not report it)."""

    torques: np.ndarray
    status: ControlStatus
    requested: np.ndarray | None = None
