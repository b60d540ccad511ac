"""Reality-gap profiles: how the simulated exoskeleton differs from the optimisation model.

A :class:`RealityGap` is a named set of independently switchable effects:

- :class:`FlexibilityGap`: structural deformation, as passive spring-damper hinges in series
  with the actuated joints (:class:`~exostab.model.sim_options.FlexJoint`, the way Wandercraft's
  Jiminy simulator models ATALANTE): one about x at each frontal hip (the hip abduction
  structure, loaded by the whole upper body in single support) and two at each sagittal ankle,
  about y (pitch) then x (roll) of the sagittal-ankle body (the shank-to-foot structure);
- :class:`MassGap`: the user's torso mass and centre of mass differ from the model's;
- :class:`ContactGap`: ground softness and friction;
- :class:`TerrainGap`: a tiled floor with mm-scale height steps and sub-degree tilts;
- :class:`SensorGap`: encoder, IMU and load-cell noise, bias and quantisation;
- :class:`DelayGap`: the torque command reaches the motors a few control ticks late.

:func:`sample_gap` draws one realisation (:class:`SampledGap`) for a seed; it yields the
perturbed description, the MuJoCo :class:`~exostab.model.sim_options.SimulationOptions` and a
:class:`SensorModel`. Every effect has its own random stream, so switching one effect on or off
does not change the others' draws.

Built-in profiles (:data:`BUILTIN_GAPS`): ``ideal`` (every effect off: the simulated model is the
optimisation model, up to MuJoCo's soft contact) and ``hardware`` (every effect on, with the
values documented on each dataclass's defaults). TOML files override either, see
:func:`load_reality_gap`.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from exostab.config_tables import override_dataclass
from exostab.control.sensors import ImuReading, SensorReading
from exostab.errors import ConfigError
from exostab.model.description import ExoDescription, Inertial
from exostab.model.sim_options import (
    ContactSettings,
    FlexJoint,
    SimulationOptions,
    Terrain,
    random_tiles,
)
from exostab.sim.foot_sensors import FootForceReader

BUILTIN_GAPS = ("ideal", "hardware")
"""Names accepted by :func:`load_reality_gap` besides TOML file paths."""

_SIDES = ("Left", "Right")

# One independent random stream per effect: [seed, stream].
_STREAM_FLEX, _STREAM_MASS, _STREAM_CONTACT, _STREAM_TERRAIN, _STREAM_SENSORS = range(5)


# --------------------------------------------------------------------------- the effects


@dataclass(frozen=True)
class FlexibilityGap:
    """Series flex joints (see the module docstring for where).

    stiffness_* in [N·m/rad], damping_* in [N·m·s/rad], armature_* in [kg·m²]; the ankle values
    apply to both ankle axes. stiffness_scatter [-]: each flex joint's stiffness is multiplied by
    a factor uniform in [1 − s, 1 + s], drawn per seed.

    Defaults (the ``hardware`` profile), for the 133 kg exoskeleton + user:

    - hip frontal 2·10⁴ N·m/rad: in single support the stance frontal hip holds the rest of
      the robot (≈ 92 kg) with its COM ≈ 0.1–0.18 m off the hip axis, ≈ 90–160 N·m → 4.5–8 mrad
      (0.25–0.45°) of pelvis roll: the swing foot drops ≈ 1–1.5 mm and sways 4–7 mm sideways.
      Damping 300 N·m·s/rad: ζ ≈ 0.3 for the ≈ 10 kg·m² leg about the hip axis (45 rad/s).
    - ankle 1.5·10⁴ N·m/rad: the stance ankle carries up to ≈ 1300 N × 0.06 m ≈ 80 N·m → 5 mrad
      (0.3°), moving the pelvis ≈ 5 mm at 0.95 m; in static double support the measured sagittal
      deflection is ≈ 0.2°. Damping 100 N·m·s/rad (lightly damped structure, ζ ≈ 0.04 in stance).
    - armature: inertia of the frame between flex and actuated joint (the actuator housing).
      It is not cosmetic: the joint PD is explicit at 1 kHz, and with a near-massless frame
      between the flex spring and the PD the pair chatters at the control rate, saturating the
      torque. The frontal hip (kp = 41 000 N·m/rad, kd = 500 N·m·s/rad) needs ≳ 0.25 kg·m²
      without delay and ≳ 0.5 kg·m² with the 1-tick delay (measured: 0.4 chatters after a
      velocity kick, 0.6 does not); 1.0 kg·m² (a 2× margin, ≈ 10 % of the leg's inertia about
      the hip axis) is used. 0.01 kg·m² suffices at the ankle (kd = 30 N·m·s/rad).
    - scatter 10 %.
    """

    enabled: bool = False
    stiffness_hip_frontal: float = 2.0e4
    damping_hip_frontal: float = 300.0
    stiffness_ankle: float = 1.5e4
    damping_ankle: float = 100.0
    stiffness_scatter: float = 0.1
    armature_hip_frontal: float = 1.0
    armature_ankle: float = 0.01


@dataclass(frozen=True)
class MassGap:
    """The user's torso differs from the model's (the ``torso`` body: pelvis, trunk, arms).

    torso_mass_scale_range: (min, max) [-] of the uniform mass factor; the inertia is scaled by
    the same factor. com_offset_max: (x, y) in [m], the COM offset is uniform in ± that per axis,
    in the pelvis frame. Defaults: ±5 % (≈ ±2.6 kg, a patient weighed in clothes or carrying a
    phone) and ±1 cm (strap placement, posture of the trunk).
    """

    enabled: bool = False
    torso_mass_scale_range: tuple[float, float] = (0.95, 1.05)
    com_offset_max: tuple[float, float] = (0.01, 0.01)


@dataclass(frozen=True)
class ContactGap:
    """Ground contact: MuJoCo solref time constant in [s] (softness) and sliding friction [-],
    each uniform in its (min, max) range. Defaults: 0.02–0.03 s (the model's 0.02 s up to a
    softer floor, e.g. a gym mat), friction 0.8–1.0 (rubber sole on indoor floors)."""

    enabled: bool = False
    solref_timeconst_range: tuple[float, float] = (0.02, 0.03)
    friction_range: tuple[float, float] = (0.8, 1.0)


@dataclass(frozen=True)
class TerrainGap:
    """Tiled floor (:func:`~exostab.model.sim_options.random_tiles`): tile heights in [m] with
    std ``height_std`` clipped to [0, height_max], tilts ≤ tilt_max_deg [deg], square tiles of
    ``tile_size`` [m]; tiles cover ``length`` [m] of the walking strip after a flat start zone of
    ``flat_start`` [m] (x ∈ [−0.3, 0.3] by default: the robot starts on the flat floor).
    Defaults: std 2 mm, max 5 mm, 1° (a tiled or slightly uneven indoor floor)."""

    enabled: bool = False
    height_std: float = 0.002
    height_max: float = 0.005
    tilt_max_deg: float = 1.0
    tile_size: float = 0.25
    length: float = 6.0
    flat_start: float = 0.6


@dataclass(frozen=True)
class SensorGap:
    """Measurement errors. All noises are white Gaussian (the value is the std per sample and
    per axis); biases are uniform in ± the given maximum per axis, drawn once per seed and then
    constant.

    encoder_noise [rad], encoder_velocity_noise [rad/s], encoder_quantization [rad] (step of the
    17-bit absolute encoders, 2π/2¹⁷); imu_orientation_noise and imu_orientation_bias_max [rad]
    (a small rotation applied in the IMU frame, as estimator error plus mounting misalignment);
    gyro_noise, gyro_bias_max [rad/s]; accel_noise [m/s²]; load_cell_noise, load_cell_bias_max
    [N] per cell and per axis. Defaults: typical of industrial 17-bit encoders, a MEMS IMU with
    an onboard attitude filter (≈ 0.1° noise, ≤ 0.3° bias), and strain-gauge load cells with
    a few N of drift after taring.
    """

    enabled: bool = False
    encoder_noise: float = 1e-4
    encoder_velocity_noise: float = 5e-3
    encoder_quantization: float = 2 * math.pi / 2**17
    imu_orientation_noise: float = 2e-3
    imu_orientation_bias_max: float = 5e-3
    gyro_noise: float = 5e-3
    gyro_bias_max: float = 2e-3
    accel_noise: float = 5e-2
    load_cell_noise: float = 5.0
    load_cell_bias_max: float = 10.0


@dataclass(frozen=True)
class DelayGap:
    """The torque command is applied ``control_delay_ticks`` control ticks (of 1 ms) late.

    Default 1 tick: with joint stiffnesses up to 41 000 N·m/rad, a few ms of delay alone
    destabilises any controller, so only the one-sample delay of a real sense → compute →
    command loop is modelled.
    """

    enabled: bool = False
    control_delay_ticks: int = 1


@dataclass(frozen=True)
class RealityGap:
    """A named profile: one setting per effect (each with its own ``enabled``)."""

    name: str
    description: str
    flexibility: FlexibilityGap = field(default_factory=FlexibilityGap)
    mass: MassGap = field(default_factory=MassGap)
    contact: ContactGap = field(default_factory=ContactGap)
    terrain: TerrainGap = field(default_factory=TerrainGap)
    sensors: SensorGap = field(default_factory=SensorGap)
    delay: DelayGap = field(default_factory=DelayGap)


_EFFECTS: dict[str, type] = {
    "flexibility": FlexibilityGap,
    "mass": MassGap,
    "contact": ContactGap,
    "terrain": TerrainGap,
    "sensors": SensorGap,
    "delay": DelayGap,
}

IDEAL = RealityGap(
    name="ideal",
    description="no reality gap: the simulated model is the optimisation model (MuJoCo soft contact only)",
)
"""Every effect disabled (the fields keep the ``hardware`` values, so a TOML file based on
``ideal`` can switch single effects on with ``enabled = true``)."""

HARDWARE = RealityGap(
    name="hardware",
    description="plausible ATALANTE hardware: flexibility, torso mass/COM error, contact, tiles, "
    "sensor noise, 1 ms delay",
    **{key: cls(enabled=True) for key, cls in _EFFECTS.items()},
)
"""Every effect enabled with the documented default values."""

_BUILTIN = {"ideal": IDEAL, "hardware": HARDWARE}


# --------------------------------------------------------------------------- TOML loading

# Settings that must be > 0 (the rest must be ≥ 0).
_POSITIVE = {
    "stiffness_hip_frontal",
    "stiffness_ankle",
    "tile_size",
    "torso_mass_scale_range",
    "solref_timeconst_range",
    "friction_range",
}


def _override(effect: Any, table: Any, section: str) -> Any:
    changed = override_dataclass(effect, table, section, positive=_POSITIVE)
    if getattr(changed, "stiffness_scatter", 0.0) >= 1:
        raise ConfigError(
            f"{section}.stiffness_scatter: expected a number in [0, 1), got {changed.stiffness_scatter!r}"
        )
    return changed


def parse_reality_gap(data: dict[str, Any], default_name: str = "custom") -> RealityGap:
    """A :class:`RealityGap` from parsed TOML (see :func:`load_reality_gap`); raises
    :class:`ConfigError` naming the offending field."""
    top_level = ("base", "name", "description")
    for key in data:
        if key not in top_level and key not in _EFFECTS:
            raise ConfigError(f"{key}: unknown table (expected one of {', '.join((*top_level, *_EFFECTS))})")
    for key in top_level:
        if key in data and (not isinstance(data[key], str) or not data[key]):
            raise ConfigError(f"{key}: expected a non-empty string, got {data[key]!r}")
    base_name = data.get("base", "hardware")
    if base_name not in _BUILTIN:
        raise ConfigError(f"base: expected one of {', '.join(BUILTIN_GAPS)}, got {base_name!r}")
    base = _BUILTIN[base_name]
    changes = {key: _override(getattr(base, key), data[key], key) for key in _EFFECTS if key in data}
    return dataclasses.replace(
        base,
        name=data.get("name", default_name),
        description=data.get("description", f"{base_name} profile with overrides"),
        **changes,
    )


def load_reality_gap(source: str | Path = "ideal") -> RealityGap:
    """A built-in profile by name (:data:`BUILTIN_GAPS`) or a TOML file.

    The file may set ``base = "ideal"`` or ``"hardware"`` (default ``hardware``), ``name`` and
    ``description`` at top level, and tables ``[flexibility]``, ``[mass]``, ``[contact]``,
    ``[terrain]``, ``[sensors]``, ``[delay]`` whose keys override the base's fields (same names
    and units as the dataclasses; ranges as ``[min, max]``). Unknown tables or keys raise a
    one-line :class:`ConfigError` naming the field.
    """
    if isinstance(source, str) and source in _BUILTIN:
        return _BUILTIN[source]
    path = Path(source)
    if not path.is_file():
        raise ConfigError(
            f"reality_gap: expected one of {', '.join(BUILTIN_GAPS)} or a TOML file, got {str(source)!r}"
        )
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML ({error})") from None
    return parse_reality_gap(data, default_name=path.stem)


# --------------------------------------------------------------------------- sampling


def _rng(seed: int, stream: int) -> np.random.Generator:
    return np.random.default_rng([seed, stream])


@dataclass(frozen=True)
class SampledGap:
    """One realisation of a :class:`RealityGap` for ``seed``.

    flex_joints: with their sampled stiffness; torso_mass_scale [-] (1 when the mass gap is
    off); torso_com_offset: (3,) in [m] in the pelvis frame; contact: sampled settings; terrain:
    the tiles or None; control_delay_ticks: 0 when the delay is off.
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
    return SampledGap(
        gap=gap,
        seed=seed,
        flex_joints=flex,
        torso_mass_scale=scale,
        torso_com_offset=offset,
        contact=contact,
        terrain=terrain,
        control_delay_ticks=gap.delay.control_delay_ticks if gap.delay.enabled else 0,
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


class CommandDelay:
    """A FIFO delaying torque commands by ``ticks`` control ticks (0: pass-through).

    :meth:`push` takes this tick's command and returns the one to apply now. Until ``ticks``
    commands have been pushed, the first command is repeated (the motors hold the start-up
    torque instead of dropping to zero for a tick).
    """

    def __init__(self, ticks: int) -> None:
        if ticks < 0:
            raise ValueError(f"ticks: expected a non-negative integer, got {ticks}")
        self.ticks = ticks
        self._buffer: list[np.ndarray] = []

    def push(self, torques: np.ndarray) -> np.ndarray:
        """Queue ``torques`` (N·m) and return the command issued ``ticks`` ticks ago."""
        if self.ticks == 0:
            return torques
        command = np.array(torques, dtype=float)
        if not self._buffer:
            self._buffer = [command] * self.ticks
        self._buffer.append(command)
        return self._buffer.pop(0)
