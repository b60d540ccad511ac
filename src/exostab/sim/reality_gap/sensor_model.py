"""The sensor model: MuJoCo sensor data read the way the hardware reports it.

:class:`SensorModel` turns ``data.sensordata`` and the captured sole wrenches into a
:class:`~exostab.control.sensors.SensorReading` with the encoder, IMU and load-cell noise, bias
and quantisation of a :class:`~exostab.sim.reality_gap.profiles.SensorGap`. A realisation's
model comes from :meth:`~exostab.sim.reality_gap.sampling.SampledGap.sensor_model`.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from exostab.control.fixed_order import apply_rows_into
from exostab.control.sensors import SensorLayout, SensorReading
from exostab.jit import c_view, njit_unmanaged
from exostab.model.description import ExoDescription
from exostab.sim.foot_sensors import FootForceReader
from exostab.sim.reality_gap.profiles import SensorGap
from exostab.sim.reality_gap.streams import _STREAM_SENSORS


def _hamilton_tensor() -> np.ndarray:
    """(4, 16) T with a ⊗ b = T @ vec(a bᵀ) for (w, x, y, z) quaternions."""
    tensor = np.zeros((4, 4, 4))
    for b, c, sign, a in (
        (0, 0, 1, 0), (1, 1, -1, 0), (2, 2, -1, 0), (3, 3, -1, 0),
        (0, 1, 1, 1), (1, 0, 1, 1), (2, 3, 1, 1), (3, 2, -1, 1),
        (0, 2, 1, 2), (1, 3, -1, 2), (2, 0, 1, 2), (3, 1, 1, 2),
        (0, 3, 1, 3), (1, 2, 1, 3), (2, 1, -1, 3), (3, 0, 1, 3),
    ):  # fmt: skip
        tensor[a, b, c] = sign
    return tensor.reshape(4, 16)


_HAMILTON = _hamilton_tensor()
"""(4, 16): the Hamilton product q ⊗ r as _HAMILTON @ (q_a r_b products), summed left to right
by the read's kernel."""

NOISE_BATCH = 128
"""Reads whose noise :class:`SensorModel` draws at once."""


class _Layout:
    """Sensor addresses of one model, and the per-entry noise std and bias vectors."""

    def __init__(
        self,
        model: mujoco.MjModel,
        description: ExoDescription,
        foot_reader: FootForceReader,
        settings: SensorGap,
        bias_rng: np.random.Generator,
    ) -> None:
        def address(name: str, size: int) -> list[int]:
            start = int(model.sensor(name).adr[0])
            return list(range(start, start + size))

        joints = description.joint_names
        imus = [imu.name for imu in description.imus]
        self.model = model
        self.imu_names = tuple(imus)
        self.sides = foot_reader.sides
        linear = [a for name in joints for a in address(f"{name}_pos", 1)]
        linear += [a for name in joints for a in address(f"{name}_vel", 1)]
        linear += [a for name in imus for a in address(f"{name}_gyro", 3)]
        linear += [a for name in imus for a in address(f"{name}_accel", 3)]
        quat = [a for name in imus for a in address(f"{name}_quat", 4)]
        # The sensordata addresses the read takes: the linear entries, then the quaternions.
        addresses = np.array(linear + quat, dtype=np.int64)
        # The load-cell split is linear in the sole wrench: FootForceReader.corner_forces as one
        # matrix, ≈ 50× faster than calling it.
        nf = len(self.sides)
        cell_map = np.zeros((12 * nf, 6 * nf))
        for k, side in enumerate(self.sides):
            array = foot_reader.arrays[side]
            for j in range(6):
                unit = np.zeros(6)
                unit[j] = 1.0
                cell_map[12 * k : 12 * k + 12, 6 * k + j] = array.corner_forces(unit[:3], unit[3:]).ravel()
        nj, ni = len(joints), len(imus)
        self.gyro = slice(2 * nj, 2 * nj + 3 * ni)
        step = settings.encoder_quantization
        inverse_step = 1.0 / step if step > 0 else 0.0
        # Noise vector layout: [linear entries, cell forces, IMU rotation vectors].
        self.n_linear, self.n_cells = len(linear), 12 * nf
        s = settings
        sigma = np.concatenate(
            [
                np.full(nj, s.encoder_noise),
                np.full(nj, s.encoder_velocity_noise),
                np.full(3 * ni, s.gyro_noise),
                np.full(3 * ni, s.accel_noise),
                np.full(12 * nf, s.load_cell_noise),
                np.full(3 * ni, s.imu_orientation_noise),
            ]
        )
        # Drawn in a fixed order (gyro, load cells, orientation) from their own stream: constant
        # over time and the same for the same seed whatever the noise stream has produced.
        gyro_bias = bias_rng.uniform(-s.gyro_bias_max, s.gyro_bias_max, 3 * ni)
        cell_bias = bias_rng.uniform(-s.load_cell_bias_max, s.load_cell_bias_max, 12 * nf)
        orientation_bias = bias_rng.uniform(-s.imu_orientation_bias_max, s.imu_orientation_bias_max, 3 * ni)
        bias = np.zeros_like(sigma)
        bias[self.gyro] = gyro_bias
        bias[self.n_linear : self.n_linear + self.n_cells] = cell_bias
        bias[self.n_linear + self.n_cells :] = orientation_bias
        self.sigma, self.bias = sigma, bias
        # The flat reading's layout and the read's scratch (so a read allocates nothing): the
        # linear entries, the cell forces, the quaternion products (ni, 16), the quaternions.
        self.reading_layout = SensorLayout(nj, self.imu_names, tuple(self.sides))
        n_scratch = len(linear) + 12 * nf + 16 * ni + 4 * ni
        # The read kernel's constants in two arrays (one argument each instead of eight):
        # floats [inverse step, step, the cell map (12 nf × 6 nf), the Hamilton tensor (4 × 16),
        # the scratch]; ints [nj, ni, the cell map's rows and columns, the addresses].
        rows, columns = cell_map.shape
        self.kernel_floats = np.concatenate(
            [
                [inverse_step, step],
                cell_map.ravel(),
                _HAMILTON.ravel(),
                np.zeros(n_scratch),
            ]
        )
        self.kernel_ints = np.concatenate([[nj, ni, rows, columns], addresses]).astype(np.int64)
        self.biases = {
            "gyro": {name: gyro_bias[3 * i : 3 * i + 3].copy() for i, name in enumerate(imus)},
            "imu_orientation": {
                name: orientation_bias[3 * i : 3 * i + 3].copy() for i, name in enumerate(imus)
            },
            "load_cells": {
                side: cell_bias[12 * k : 12 * k + 12].reshape(4, 3).copy()
                for k, side in enumerate(self.sides)
            },
        }


class SensorModel:
    """Turns MuJoCo sensor data into a :class:`~exostab.control.sensors.SensorReading` the way
    the hardware reports it, with the noise, bias and quantisation of ``settings``.

    Noise comes from a numpy Generator seeded with ``seed``; biases from a second, independent
    one, drawn once when the model is bound (at construction if ``model``/``description``/
    ``foot_reader`` are given, else at the first :meth:`read`) and constant afterwards. With
    ``settings.enabled`` false the reading holds MuJoCo's exact values (load cells: the
    :class:`~exostab.sim.foot_sensors.FootForceReader` split, up to rounding ≈ 1e-13 N).

    Orientation error is a rotation by the vector r = bias + noise [rad] in the IMU frame:
    q_measured = q ⊗ [1, r/2]/‖[1, r/2]‖ (rotation angle ≈ ‖r‖ for small r).
    """

    def __init__(
        self,
        settings: SensorGap,
        seed: int | Sequence[int] = 0,
        model: mujoco.MjModel | None = None,
        description: ExoDescription | None = None,
        foot_reader: FootForceReader | None = None,
    ) -> None:
        self.settings = settings
        self.seed = seed
        entropy = [int(seed)] if np.ndim(seed) == 0 else [int(v) for v in seed]
        self._rng = np.random.default_rng([*entropy, _STREAM_SENSORS, 0])
        self._bias_entropy = [*entropy, _STREAM_SENSORS, 1]
        self._layout: _Layout | None = None
        # The noise batch: per read, its additive noise (the first n_linear + n_cells entries of
        # a row) and its orientation error quaternion per IMU; reads left in it: the rows from
        # _next to _batch_end.
        self._noise = np.zeros((0, 0))
        self._rotation_batch = np.zeros((0, 0, 4))
        self._next = self._batch_end = 0
        # Views of the last data and foot reader read (MuJoCo builds a new array at every
        # attribute access); sensordata has a fixed size, so they stay valid while data lives.
        self._data: mujoco.MjData | None = None
        self._sensordata = np.zeros(0)
        self._foot_reader: FootForceReader | None = None
        self._captured = np.zeros(0)
        if model is not None and description is not None:
            self.bind(model, description, foot_reader or FootForceReader(model, description))

    def bind(self, model: mujoco.MjModel, description: ExoDescription, foot_reader: FootForceReader) -> None:
        """Precompute the sensor addresses of ``model`` and draw the biases."""
        self._layout = _Layout(
            model, description, foot_reader, self.settings, np.random.default_rng(self._bias_entropy)
        )
        self._next = self._batch_end = 0

    def _draw_batch(self, layout: _Layout) -> None:
        """Noise for the next :data:`NOISE_BATCH` reads in one draw (a per-read draw and its
        scaling would cost about a third of a read); the sequence depends on the seed only."""
        # Drawn into the same arrays every batch (the same numbers as a fresh draw).
        if self._noise.shape != (NOISE_BATCH, layout.sigma.size):
            self._noise = np.empty((NOISE_BATCH, layout.sigma.size))
            self._rotation_batch = np.empty((NOISE_BATCH, len(layout.imu_names), 4))
        noise = self._rng.standard_normal(out=self._noise)
        noise *= layout.sigma
        noise += layout.bias
        split = layout.n_linear + layout.n_cells
        # Rotation by r in the IMU frame: q ⊗ [1, r/2] / ‖[1, r/2]‖.
        rotations = self._rotation_batch
        rotations[:, :, 0] = 1.0
        rotations[:, :, 1:] = 0.5 * noise[:, split:].reshape(NOISE_BATCH, -1, 3)
        rotations /= np.linalg.norm(rotations, axis=2, keepdims=True)
        self._next, self._batch_end = 0, NOISE_BATCH

    @property
    def biases(self) -> dict[str, dict[str, np.ndarray]]:
        """The drawn biases (gyro [rad/s] and orientation [rad] per IMU, (4, 3) load cells [N]
        per side), all zero when sensor errors are off; empty before the model is bound."""
        if self._layout is None:
            return {}
        if not self.settings.enabled:
            return {
                key: {k: np.zeros_like(v) for k, v in d.items()} for key, d in self._layout.biases.items()
            }
        return self._layout.biases

    def read(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        description: ExoDescription,
        foot_reader: FootForceReader,
        out: SensorReading | None = None,
    ) -> SensorReading:
        """The reading of ``data.sensordata``, stamped ``data.time`` [s]: written in place into
        ``out`` (a reading of this model's layout, as a driver fills its packet; no allocation) and
        returned, or into a new reading when ``out`` is None.

        MuJoCo computes sensordata in the forward pass: after ``mj_forward`` it is the current
        state, after ``mj_step`` the state at the start of that step (one timestep older than
        ``data.time``); a loop that reads right after ``mj_step`` thus adds one tick of sensing
        delay.
        """
        layout = self._layout
        if layout is None or layout.model is not model:
            self.bind(model, description, foot_reader)
            layout = self._layout
        if out is None:
            out = SensorReading.on_buffer(layout.reading_layout)
        elif out.layout is not layout.reading_layout and out.layout != layout.reading_layout:
            raise ValueError(f"out: expected a reading of layout {layout.reading_layout}, got {out.layout}")
        if data is not self._data:
            self._data, self._sensordata = data, data.sensordata
        if foot_reader is not self._foot_reader:
            self._foot_reader, self._captured = foot_reader, foot_reader.captured.reshape(-1)
        settings = self.settings
        enabled = settings.enabled
        row = self._next
        if enabled:
            if row == self._batch_end:
                self._draw_batch(layout)
                row = 0
            self._next = row + 1
        _read_into(
            layout.kernel_floats,
            layout.kernel_ints,
            self._sensordata,
            self._captured,
            self._noise,
            self._rotation_batch,
            data.time,
            row,
            enabled,
            out.buffer,
        )
        return out


@njit_unmanaged
def _read_into(floats, ints, sensordata, captured, noise, rotations, time, row, enabled, out):
    """SensorModel.read's arithmetic into the flat buffer ``out``: the ``sensordata`` entries at
    ``addresses`` (the linear ones, then the quaternions), the load cells from the ``captured``
    sole wrenches, and when ``enabled`` the noise of batch row ``row`` (``noise``: additive,
    ``rotations``: each IMU's orientation error quaternion). ``floats`` and ``ints`` are the
    layout's constants (``_Layout.kernel_floats``, ``kernel_ints``). The two matrix products
    (cells from the wrenches, the error quaternion's Hamilton product) are summed left to right
    in plain loops (:mod:`exostab.control.fixed_order`'s rule: the same floats on every
    machine, no BLAS call).
    """
    n_joints, n_imus, n_cells, n_wrench = ints[0], ints[1], ints[2], ints[3]
    addresses = ints[4:]
    inverse_step, step = floats[0], floats[1]
    cell_map = c_view(floats, 2, (n_cells, n_wrench))
    hamilton = c_view(floats, 2 + n_cells * n_wrench, (4, 16))
    scratch = floats[2 + n_cells * n_wrench + 64 :]
    n_linear = 2 * n_joints + 6 * n_imus
    linear = scratch[:n_linear]
    cells = scratch[n_linear : n_linear + n_cells]
    products = c_view(scratch, n_linear + n_cells, (n_imus, 16))
    quats = c_view(scratch, n_linear + n_cells + 16 * n_imus, (n_imus, 4))
    for k in range(n_linear):
        linear[k] = sensordata[addresses[k]]
    apply_rows_into(cell_map, captured, cells)
    for i in range(n_imus):
        for a in range(4):
            quats[i, a] = sensordata[addresses[n_linear + 4 * i + a]]
    if enabled:
        for k in range(n_linear):
            linear[k] += noise[row, k]
        for k in range(n_cells):
            cells[k] += noise[row, n_linear + k]
        if inverse_step > 0:
            for k in range(n_joints):
                linear[k] = np.rint(linear[k] * inverse_step) * step
        for i in range(n_imus):
            for a in range(4):
                for b in range(4):
                    products[i, 4 * a + b] = quats[i, a] * rotations[row, i, b]
        for i in range(n_imus):
            apply_rows_into(hamilton, products[i], quats[i])
    out[0] = time
    for k in range(2 * n_joints):
        out[1 + k] = linear[k]
    start = 1 + 2 * n_joints
    for i in range(n_imus):
        for a in range(4):
            out[start + 10 * i + a] = quats[i, a]
        for a in range(3):
            out[start + 10 * i + 4 + a] = linear[2 * n_joints + 3 * i + a]
            out[start + 10 * i + 7 + a] = linear[2 * n_joints + 3 * n_imus + 3 * i + a]
    start += 10 * n_imus
    for k in range(n_cells):
        out[start + k] = cells[k]
