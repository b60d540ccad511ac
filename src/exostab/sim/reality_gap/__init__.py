"""Reality-gap profiles: how the simulated exoskeleton differs from the optimisation model.

A :class:`RealityGap` is a named set of independently switchable effects:

- :class:`FlexibilityGap`: structural deformation, as passive spring-damper hinges in series
  with the actuated joints (:class:`~exostab.model.sim_options.FlexJoint`, the way Wandercraft's
  Jiminy simulator models ATALANTE): one about x at each frontal hip (the hip abduction
  structure, loaded by the whole upper body in single support) and two at each sagittal ankle,
  about y (pitch) then x (roll) of the sagittal-ankle body (the shank-to-foot structure);
- :class:`MassGap`: the user's torso mass and centre of mass differ from the model's;
- :class:`ContactGap`: ground softness and friction;
- :class:`TerrainGap`: a tiled floor with mm-scale height steps and tilts of up to a few degrees;
- :class:`SensorGap`: encoder, IMU and load-cell noise, bias and quantisation;
- :class:`DelayGap`: the torque command reaches the motors a few control ticks late.

:func:`sample_gap` draws one realisation (:class:`SampledGap`) for a seed; it yields the
perturbed description, the MuJoCo :class:`~exostab.model.sim_options.SimulationOptions` and a
:class:`SensorModel`. Every effect has its own random stream, so switching one effect on or off
does not change the others' draws.

Built-in profiles (:data:`BUILTIN_GAPS`): ``ideal`` (every effect off: the simulated model is the
optimisation model, up to MuJoCo's soft contact), ``hardware`` (every effect on, with the values
documented on each dataclass's defaults, calibrated against public anchors: exostab issue 10)
``terrain`` (ideal + the tiled floor) and ``imperfections`` (ideal + tiles, flexibility and a 1 ms
delay), the scenarios of ``exostab experiment imperfections``, and ``hardware_legacy`` (every
effect on, with the values of the ``hardware`` profile before that
recalibration, kept so that earlier results stay reproducible). TOML files override any of them,
see :func:`load_reality_gap`.

Public anchors cited by the dataclass docstrings (repository, path @ commit of the version read):

- [Jiminy-flex] Jiminy's ATALANTE trajectory-follower test script, zeta1999/jiminy (a mirror of
  Wandercraft's Jiminy history), ``wdc/scenarios/exo_trajectory_follower_py/test_simulation.py``
  @ 5031bac: ``flexibleJointsNames = ["RightTransverseHipJoint"]``, stiffness 1.0e5 and damping
  1.0e1 on each of the three axes of that (ball) flexibility.
- [Jiminy-env] Jiminy's locomotion learning environment, duburcqa/jiminy,
  ``python/gym_jiminy/common/gym_jiminy/common/envs/env_locomotion.py`` @ 02847fb:
  ``GROUND_FRICTION_RANGE = (0.2, 2.0)`` sampled log-uniformly; encoder ``SENSOR_DELAY_SCALE``
  3.0e-3 s (delay uniform in [0, 3 ms]); force sensor ``SENSOR_NOISE_SCALE`` 2.0 N and
  ``SENSOR_BIAS_SCALE`` 4.0 N per axis; IMU ``SENSOR_BIAS_SCALE`` 0.01 on its first three
  components, the angle-axis rotation bias in [rad] (duburcqa/jiminy
  ``core/src/hardware/basic_sensors.cc``); ``FLEX_STIFFNESS_SCALE = 1000`` N·m/rad and
  ``FLEX_DAMPING_SCALE = 10`` N·m·s/rad. Except the friction, all are the bounds of uniform
  draws (± the value, or [0, value] for the delay) at ``std_ratio`` 1.
- [AMBER] AMBER lab's MJX exoskeleton environments (ATALANTE link names), Caltech-AMBER/ambersim,
  ``ambersim/envs/exo_parallel.py`` @ 067999a: ``randomizeSlopeGain`` draws the ground friction
  uniform in [0.7, 1.4] and tilts the ground plane about x or y by an angle uniform in
  ±``max_angle_degrees``, which ``TrajOptConfig`` (``ambersim/envs/traj_opt_utils.py`` @ 0877ca1)
  sets to 2.0°; ``randomizeSlopeGainWeight`` also offsets the torso body by ±0.05 m per axis.
- [IsaacLab-exo] An Isaac Lab ATALANTE environment, Zolkin1/robot_rl,
  ``source/robot_rl/robot_rl/tasks/manager_based/robot_rl/exo/exo_flat_env_cfg.py`` @ 27795e6:
  ``PelvisLink`` mass scaled by a factor uniform in [0.8, 1.2]; its base
  ``humanoid_env_cfg.py`` @ 0195361 offsets the pelvis COM by ±0.05 m in x and y (±0.01 m in z)
  (on a body named ``pelvis_link``: the exoskeleton subclass renames the mass event's body to
  ``PelvisLink``, not the COM event's).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from exostab.control.sensors import ImuReading, SensorReading
from exostab.model.description import ExoDescription, Inertial
from exostab.model.sim_options import (
    ContactSettings,
    FlexJoint,
    SimulationOptions,
    Terrain,
    random_tiles,
)
from exostab.sim.foot_sensors import FootForceReader
from exostab.sim.reality_gap.command_delay import CommandDelay
from exostab.sim.reality_gap.profiles import (
    _EFFECTS,
    BUILTIN_GAPS,
    FIXED_ONE_TICK_DELAY,
    HARDWARE,
    HARDWARE_LEGACY,
    IDEAL,
    IMPERFECTIONS,
    TERRAIN,
    ContactGap,
    DelayGap,
    FlexibilityGap,
    MassGap,
    RealityGap,
    SensorGap,
    TerrainGap,
    ideal_with,
    load_reality_gap,
    parse_reality_gap,
)

__all__ = [
    "BUILTIN_GAPS",
    "FIXED_ONE_TICK_DELAY",
    "HARDWARE",
    "HARDWARE_LEGACY",
    "IDEAL",
    "IMPERFECTIONS",
    "NOISE_BATCH",
    "TERRAIN",
    "CommandDelay",
    "ContactGap",
    "DelayGap",
    "FlexibilityGap",
    "MassGap",
    "RealityGap",
    "SampledGap",
    "SensorGap",
    "SensorModel",
    "TerrainGap",
    "ideal_with",
    "load_reality_gap",
    "parse_reality_gap",
    "sample_gap",
]

_SIDES = ("Left", "Right")

# One independent random stream per effect: [seed, stream]. Fixed forever: a new effect takes the
# next number, so adding it does not change the existing effects' draws.
_STREAM_FLEX, _STREAM_MASS, _STREAM_CONTACT, _STREAM_TERRAIN, _STREAM_SENSORS, _STREAM_DELAY = range(6)


# --------------------------------------------------------------------------- sampling


def _rng(seed: int, stream: int) -> np.random.Generator:
    return np.random.default_rng([seed, stream])


@dataclass(frozen=True)
class SampledGap:
    """One realisation of a :class:`RealityGap` for ``seed``.

    flex_joints: with their sampled stiffness; torso_mass_scale [-] (1 when the mass gap is
    off); torso_com_offset: (3,) in [m] in the pelvis frame; contact: sampled settings; terrain:
    the tiles or None; control_delay_ticks: the sampled command delay in control ticks (0 when
    the delay is off).
    """

    gap: RealityGap
    seed: int
    flex_joints: tuple[FlexJoint, ...]
    torso_mass_scale: float
    torso_com_offset: tuple[float, float, float]
    contact: ContactSettings
    terrain: Terrain | None
    control_delay_ticks: int

    def description(self, base: ExoDescription) -> ExoDescription:
        """``base`` with the mass gap applied to its ``torso`` body (``base`` itself when off)."""
        if not self.gap.mass.enabled:
            return base
        torso = base.body("torso").inertial
        scale = self.torso_mass_scale
        inertial = Inertial(
            mass=torso.mass * scale,
            com=tuple(float(c + d) for c, d in zip(torso.com, self.torso_com_offset, strict=True)),
            inertia_diag=tuple(float(i * scale) for i in torso.inertia_diag),
            inertia_quat=torso.inertia_quat,
        )
        return base.replace_inertials(
            {"torso": inertial},
            name=f"{base.name}-{self.gap.name}-seed{self.seed}",
            title=(
                f"{base.title} (torso mass ×{scale:.4f}, COM offset "
                f"({self.torso_com_offset[0] * 1e3:+.1f}, {self.torso_com_offset[1] * 1e3:+.1f}) mm)"
            ),
        )

    def simulation_options(
        self, *, collision_links: bool = False, timestep: float = 0.001
    ) -> SimulationOptions:
        """The MuJoCo-side options: flex joints, terrain, contact; ``collision_links`` and
        ``timestep`` [s] are passed through (with them at their defaults, the ``ideal`` profile
        gives ``SimulationOptions()``)."""
        return SimulationOptions(
            flex_joints=self.flex_joints,
            terrain=self.terrain,
            contact=self.contact,
            collision_links=collision_links,
            timestep=timestep,
        )

    def sensor_model(self) -> SensorModel:
        """A fresh sensor model: the same seed gives the same biases and noise sequence."""
        return SensorModel(self.gap.sensors, seed=self.seed)

    def summary(self) -> dict[str, Any]:
        """The sampled numbers as plain data (for logs and result files)."""
        heights = np.array([tile.height for tile in self.terrain.tiles]) if self.terrain else np.zeros(0)
        return {
            "gap": self.gap.name,
            "seed": self.seed,
            "enabled": [key for key in _EFFECTS if getattr(self.gap, key).enabled],
            "flex_stiffness": {flex.name: flex.stiffness for flex in self.flex_joints},
            "torso_mass_scale": self.torso_mass_scale,
            "torso_com_offset": list(self.torso_com_offset),
            "contact": dataclasses.asdict(self.contact),
            "tiles": len(heights),
            "tile_height_max": float(heights.max()) if heights.size else 0.0,
            "control_delay_ticks": self.control_delay_ticks,
        }


def _flex_joints(gap: FlexibilityGap, rng: np.random.Generator) -> tuple[FlexJoint, ...]:
    specs = []
    for side in _SIDES:
        specs.append((f"{side}FrontalHipJoint", (1.0, 0.0, 0.0), "", "hip_frontal"))
        specs.append((f"{side}SagittalAnkleJoint", (0.0, 1.0, 0.0), "y", "ankle"))
        specs.append((f"{side}SagittalAnkleJoint", (1.0, 0.0, 0.0), "x", "ankle"))
    factors = rng.uniform(1 - gap.stiffness_scatter, 1 + gap.stiffness_scatter, len(specs))
    return tuple(
        FlexJoint(
            joint=joint,
            axis=axis,
            stiffness=float(getattr(gap, f"stiffness_{part}") * factor),
            damping=getattr(gap, f"damping_{part}"),
            label=label,
            armature=getattr(gap, f"armature_{part}"),
        )
        for (joint, axis, label, part), factor in zip(specs, factors, strict=True)
    )


def sample_gap(gap: RealityGap, seed: int) -> SampledGap:
    """Draw the realisation of ``gap`` for ``seed`` (deterministic: same inputs, same result)."""
    flex: tuple[FlexJoint, ...] = ()
    if gap.flexibility.enabled:
        flex = _flex_joints(gap.flexibility, _rng(seed, _STREAM_FLEX))
    scale, offset = 1.0, (0.0, 0.0, 0.0)
    if gap.mass.enabled:
        rng = _rng(seed, _STREAM_MASS)
        scale = float(rng.uniform(*gap.mass.torso_mass_scale_range))
        dx, dy = (float(rng.uniform(-m, m)) for m in gap.mass.com_offset_max)
        offset = (dx, dy, 0.0)
    contact = ContactSettings()
    if gap.contact.enabled:
        rng = _rng(seed, _STREAM_CONTACT)
        contact = ContactSettings(
            solref_timeconst=float(rng.uniform(*gap.contact.solref_timeconst_range)),
            friction=float(rng.uniform(*gap.contact.friction_range)),
        )
    terrain = None
    if gap.terrain.enabled:
        t = gap.terrain
        terrain = random_tiles(
            _rng(seed, _STREAM_TERRAIN),
            length=t.length,
            tile_size=t.tile_size,
            height_std=t.height_std,
            height_max=t.height_max,
            tilt_max_deg=t.tilt_max_deg,
            flat_start=t.flat_start,
        )
    delay_ticks = 0
    if gap.delay.enabled:
        low, high = gap.delay.control_delay_ticks_range
        delay_ticks = int(_rng(seed, _STREAM_DELAY).integers(low, high, endpoint=True))
    return SampledGap(
        gap=gap,
        seed=seed,
        flex_joints=flex,
        torso_mass_scale=scale,
        torso_com_offset=offset,
        contact=contact,
        terrain=terrain,
        control_delay_ticks=delay_ticks,
    )


# --------------------------------------------------------------------------- sensors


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
        self.linear = np.array(linear, dtype=int)
        self.quat = np.array([a for name in imus for a in address(f"{name}_quat", 4)], dtype=int)
        # The load-cell split is linear in the sole wrench: FootForceReader.corner_forces as one
        # matrix, ≈ 50× faster than calling it.
        nf = len(self.sides)
        self.cell_map = np.zeros((12 * nf, 6 * nf))
        for k, side in enumerate(self.sides):
            array = foot_reader.arrays[side]
            for j in range(6):
                unit = np.zeros(6)
                unit[j] = 1.0
                self.cell_map[12 * k : 12 * k + 12, 6 * k + j] = array.corner_forces(
                    unit[:3], unit[3:]
                ).ravel()
        nj, ni = len(joints), len(imus)
        self.positions = slice(0, nj)
        self.velocities = slice(nj, 2 * nj)
        self.gyro = slice(2 * nj, 2 * nj + 3 * ni)
        self.accel = slice(2 * nj + 3 * ni, 2 * nj + 6 * ni)
        step = settings.encoder_quantization
        self.inverse_step = 1.0 / step if step > 0 else 0.0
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
        self._additive = np.zeros((0, 0))
        self._rotations = np.zeros((0, 0, 4))
        self._next = 0
        if model is not None and description is not None:
            self.bind(model, description, foot_reader or FootForceReader(model, description))

    def bind(self, model: mujoco.MjModel, description: ExoDescription, foot_reader: FootForceReader) -> None:
        """Precompute the sensor addresses of ``model`` and draw the biases."""
        self._layout = _Layout(
            model, description, foot_reader, self.settings, np.random.default_rng(self._bias_entropy)
        )
        self._additive = np.zeros((0, 0))
        self._rotations = np.zeros((0, 0, 4))
        self._next = 0

    def _draw_batch(self, layout: _Layout) -> None:
        """Noise for the next :data:`NOISE_BATCH` reads in one draw (a per-read draw and its
        scaling would cost about a third of a read); the sequence depends on the seed only."""
        noise = self._rng.standard_normal((NOISE_BATCH, layout.sigma.size))
        noise *= layout.sigma
        noise += layout.bias
        split = layout.n_linear + layout.n_cells
        self._additive = noise[:, :split]
        # Rotation by r in the IMU frame: q ⊗ [1, r/2] / ‖[1, r/2]‖.
        rotations = np.ones((NOISE_BATCH, len(layout.imu_names), 4))
        rotations[:, :, 1:] = 0.5 * noise[:, split:].reshape(NOISE_BATCH, -1, 3)
        rotations /= np.linalg.norm(rotations, axis=2, keepdims=True)
        self._rotations = rotations
        self._next = 0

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
    ) -> SensorReading:
        """The reading of ``data.sensordata``, stamped ``data.time`` [s].

        MuJoCo computes sensordata in the forward pass: after ``mj_forward`` it is the current
        state, after ``mj_step`` the state at the start of that step (one timestep older than
        ``data.time``); a loop that reads right after ``mj_step`` thus adds one tick of sensing
        delay.
        """
        layout = self._layout
        if layout is None or layout.model is not model:
            self.bind(model, description, foot_reader)
            layout = self._layout
        sensordata = data.sensordata
        linear = sensordata[layout.linear]
        # The sole wrenches the loop captured at the end of the last completed physics step
        # (see FootForceReader.capture): as old as the acceleration-stage sensordata.
        cells = layout.cell_map @ foot_reader.captured.ravel()
        quats = sensordata[layout.quat].reshape(-1, 4)
        if self.settings.enabled:
            if self._next == len(self._additive):
                self._draw_batch(layout)
            noise, delta = self._additive[self._next], self._rotations[self._next]
            self._next += 1
            linear += noise[: layout.n_linear]
            cells += noise[layout.n_linear :]
            if layout.inverse_step > 0:
                positions = linear[layout.positions]
                positions *= layout.inverse_step
                np.rint(positions, out=positions)
                positions *= self.settings.encoder_quantization
            quats = (quats[:, :, None] * delta[:, None, :]).reshape(-1, 16) @ _HAMILTON.T
        gyro = linear[layout.gyro].reshape(-1, 3)
        accel = linear[layout.accel].reshape(-1, 3)
        cells = cells.reshape(-1, 4, 3)
        return SensorReading(
            time=float(data.time),
            joint_positions=linear[layout.positions],
            joint_velocities=linear[layout.velocities],
            imus=dict(zip(layout.imu_names, map(ImuReading, quats, gyro, accel), strict=True)),
            load_cells=dict(zip(layout.sides, cells, strict=True)),
        )
