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

A profile only describes the effects and their ranges; one seeded draw of them is
:func:`~exostab.sim.reality_gap.sampling.sample_gap`'s.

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
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from exostab.config_tables import override_dataclass
from exostab.errors import ConfigError
from exostab.user_files import load_toml

BUILTIN_GAPS = ("ideal", "hardware", "hardware_legacy", "terrain", "imperfections")
"""Names accepted by :func:`load_reality_gap` besides TOML file paths."""


# --------------------------------------------------------------------------- the effects


@dataclass(frozen=True)
class FlexibilityGap:
    """Series flex joints (see the module docstring for where).

    stiffness_* in [N·m/rad], damping_* in [N·m·s/rad], armature_* in [kg·m²]; the ankle values
    apply to both ankle axes. stiffness_scatter [-]: each flex joint's stiffness is multiplied by
    a factor uniform in [1 − s, 1 + s], drawn per seed.

    Defaults (the ``hardware`` profile), for the 133 kg exoskeleton + user:

    - hip frontal 1·10⁵ N·m/rad, damping 10 N·m·s/rad: the only public value from Wandercraft
      [Jiminy-flex], there on a ball flexibility at the transverse hip. Placement: ATALANTE's hip
      chain is pelvis → frontal (x) → transverse (z) → sagittal (y) hip, so the roll axis of that
      ball flexibility sits between the same bodies as a roll flex at the frontal hip, up to the
      short link between the two joints; the roll axis is the one the upper body loads in single
      support (the moment this controller compensates). Its yaw and pitch axes are not modelled
      (no public value tells them apart from the roll axis, and the sagittal chain is not this
      study's subject). In single support the stance frontal hip holds the rest of the robot
      (≈ 92 kg) with its COM ≈ 0.1–0.18 m off the hip axis, ≈ 90–160 N·m → 0.9–1.6 mrad
      (0.05–0.09°) of pelvis roll: the swing foot drops ≈ 0.2–0.3 mm and sways ≈ 1 mm sideways.
      The damping gives ζ ≈ 0.005 for the ≈ 10 kg·m² leg about the hip axis (100 rad/s): a
      lightly damped structure, as in Jiminy.
    - ankle 1.5·10⁴ N·m/rad, damping 100 N·m·s/rad: no public anchor; engineering estimate: the
      stance ankle carries up to ≈ 1300 N × 0.06 m ≈ 80 N·m → 5 mrad (0.3°), moving the pelvis
      ≈ 5 mm at 0.95 m; standing in double support on the joint PD deflects it 0.14° (measured
      here). ζ ≈ 0.04 in stance.
    - armature: inertia of the frame between flex and actuated joint (the actuator housing).
      It is not cosmetic: the joint PD is explicit at 1 kHz, and with a near-massless frame
      between the flex spring and the PD the pair chatters at the control rate, saturating the
      torque. Measured (standing joint PD at 1 kHz, frame kicked at 1 rad/s: flex dof +1 rad/s,
      frontal hip −1 rad/s; chatter = the frame mode still oscillating 0.4–0.5 s later, with a
      tick-to-tick torque change of ≈ 300 N·m RMS and the torque saturated 30–40 % of the time;
      no chatter = a decay to the ≈ 0.12 N·m RMS of standing without a kick), for stiffnesses
      0.9–1.1·10⁵ N·m/rad (the scatter range): without delay 0.30 kg·m² chatters and 0.35 does
      not; with the 1-tick delay 0.80 chatters, 0.85 is marginal (1–10 N·m RMS) and 0.90 does
      not. 2.0 kg·m² (a 2.2× margin at 1 tick, ≈ 20 % of the leg's inertia about the hip axis)
      is used; it also passes a 3 rad/s kick. (The legacy 2·10⁴ N·m/rad needed ≳ 0.25 kg·m² without
      delay and ≳ 0.5 kg·m² with 1 tick, and used 1.0.) At 2 ticks or more the joint PD chatters
      even on the rigid model, with any armature: see :class:`DelayGap`. 0.01 kg·m² suffices at
      the ankle (kd = 30 N·m·s/rad) without delay and with 1 tick.
    - scatter 10 %: no public anchor for unit-to-unit variation; engineering estimate. For
      comparison [Jiminy-env] perturbs stiffness by ±1000 N·m/rad (±1 % of 1·10⁵) and damping
      by ±10 N·m·s/rad.
    """

    enabled: bool = False
    stiffness_hip_frontal: float = 1.0e5
    damping_hip_frontal: float = 10.0
    stiffness_ankle: float = 1.5e4
    damping_ankle: float = 100.0
    stiffness_scatter: float = 0.1
    armature_hip_frontal: float = 2.0
    armature_ankle: float = 0.01


@dataclass(frozen=True)
class MassGap:
    """The user's torso differs from the model's (the ``torso`` body: pelvis, trunk, arms).

    torso_mass_scale_range: (min, max) [-] of the uniform mass factor; the inertia is scaled by
    the same factor. com_offset_max: (x, y) in [m], the COM offset is uniform in ± that per axis,
    in the pelvis frame.

    Defaults (the ``hardware`` profile): mass ×[0.8, 1.2] (≈ ±10 kg on the 51 kg torso) and COM
    ±5 cm in x and y, as other ATALANTE environments randomise the pelvis: mass ×[0.8, 1.2]
    [IsaacLab-exo], COM ±0.05 m ([IsaacLab-exo]'s base configuration; [AMBER] offsets the torso
    body by ±0.05 m). The vertical COM offset of those environments is not modelled.
    """

    enabled: bool = False
    torso_mass_scale_range: tuple[float, float] = (0.8, 1.2)
    com_offset_max: tuple[float, float] = (0.05, 0.05)


@dataclass(frozen=True)
class ContactGap:
    """Ground contact: MuJoCo solref time constant in [s] (softness) and sliding friction [-],
    each uniform in its (min, max) range.

    Defaults (the ``hardware`` profile):

    - time constant 0.02–0.03 s: no public anchor (the anchors' contact models are not MuJoCo's
      solref); engineering estimate: the model's 0.02 s up to a softer floor, e.g. a gym mat.
    - friction 0.7–1.4, uniform: [AMBER], the robot's own lab, for its exoskeleton environments.
      [Jiminy-env] samples 0.2–2.0 log-uniformly for any walking robot; its low end (ice-like) is
      outside the indoor clinic floors the exoskeleton walks on. Both stay above the gait's
      planned μ = 0.6.
    """

    enabled: bool = False
    solref_timeconst_range: tuple[float, float] = (0.02, 0.03)
    friction_range: tuple[float, float] = (0.7, 1.4)


@dataclass(frozen=True)
class TerrainGap:
    """Tiled floor (:func:`~exostab.model.sim_options.random_tiles`): tile heights in [m] with
    std ``height_std`` clipped to [0, height_max], roll and pitch each uniform in ±tilt_max_deg
    [deg], square tiles of ``tile_size`` [m]; tiles cover ``length`` [m] of the walking strip
    after a flat start zone of ``flat_start`` [m] (x ∈ [−0.3, 0.3] by default: the robot starts on
    the flat floor), over ``width`` [m] centred on the walking line (beyond it the floor is flat
    at height 0; a walk that drifts sideways off a narrow strip leaves the terrain), its grid
    shifted sideways by ``offset_y`` [m] (0: a tile centred on the walking line, so a seam runs at
    y = ±tile_size/2, under the soles of a gait whose feet are ≈ 0.145 m apart from it).

    Defaults (the ``hardware`` profile):

    - heights std 2 mm, max 5 mm, tiles 0.25 m: no public anchor; engineering estimate: joints
      between floor tiles and mats of an indoor floor.
    - tilt ±2°: [AMBER] tilts its ground by ±2°. There the whole plane is one slope; here each
      tile tilts on its own, so neighbouring tiles can meet with a step (a 2° tilt lifts a
      0.25 m tile's edge 4.4 mm above its centre), which is harsher than one slope of 2°.
    """

    enabled: bool = False
    height_std: float = 0.002
    height_max: float = 0.005
    tilt_max_deg: float = 2.0
    tile_size: float = 0.25
    length: float = 6.0
    flat_start: float = 0.6
    width: float = 1.2
    offset_y: float = 0.0


@dataclass(frozen=True)
class SensorGap:
    """Measurement errors. All noises are white Gaussian (the value is the std per sample and
    per axis); biases are uniform in ± the given maximum per axis, drawn once per seed and then
    constant.

    encoder_noise [rad], encoder_velocity_noise [rad/s], encoder_quantization [rad] (step of the
    17-bit absolute encoders, 2π/2¹⁷); imu_orientation_noise and imu_orientation_bias_max [rad]
    (a small rotation applied in the IMU frame, as estimator error plus mounting misalignment);
    gyro_noise, gyro_bias_max [rad/s]; accel_noise [m/s²]; load_cell_noise, load_cell_bias_max
    [N] per cell and per axis.

    Defaults (the ``hardware`` profile):

    - load cells: noise 2 N, bias ≤ 4 N, per axis: [Jiminy-env]'s force sensors.
    - IMU orientation bias ≤ 0.01 rad per axis: [Jiminy-env]'s IMU rotation bias.
    - encoders (1·10⁻⁴ rad, 5·10⁻³ rad/s, 17-bit steps), IMU orientation noise 2·10⁻³ rad, gyro
      noise 5·10⁻³ rad/s and bias ≤ 2·10⁻³ rad/s, accelerometer noise 5·10⁻² m/s²: not part of
      this recalibration; engineering estimates typical of industrial 17-bit encoders and a MEMS
      IMU with an onboard attitude filter (≈ 0.1° noise). For comparison [Jiminy-env] declares
      no encoder position noise, 0.02 rad/s encoder velocity noise, no orientation noise,
      0.01 rad/s gyro noise, 0.02 rad/s gyro bias and 0.2 m/s² accelerometer noise.
    """

    enabled: bool = False
    encoder_noise: float = 1e-4
    encoder_velocity_noise: float = 5e-3
    encoder_quantization: float = 2 * math.pi / 2**17
    imu_orientation_noise: float = 2e-3
    imu_orientation_bias_max: float = 1e-2
    gyro_noise: float = 5e-3
    gyro_bias_max: float = 2e-3
    accel_noise: float = 5e-2
    load_cell_noise: float = 2.0
    load_cell_bias_max: float = 4.0


@dataclass(frozen=True)
class DelayGap:
    """The torque command is applied a whole number of control ticks (of 1 ms) late, drawn per
    seed uniformly in ``control_delay_ticks_range`` = (min, max), both included, from the
    delay's own random stream (``(n, n)``: always n ticks).

    Default (the ``hardware`` profile) 0–1 tick. [Jiminy-env] draws encoder delays uniform in
    0–3 ms (a sensing delay; for the joint PD loop it adds the same lag as a command delay).
    Here 2 ticks or more make the explicit joint PD at the model's gains (up to 41 000 N·m/rad)
    chatter at the control rate even on the rigid model: standing without any kick, a 2-tick
    delay gives a tick-to-tick torque change of up to ≈ 260 N·m RMS (knees), 1 tick 0.17 N·m;
    after a 1 rad/s kick 2 and 3 ticks leave the torque saturated 68–77 % of the time. So the
    range is Jiminy's cut at the stability limit of this loop; ``control_delay_ticks_range =
    [0, 3]`` in a profile TOML gives Jiminy's full range (expect chatter and falls).
    """

    enabled: bool = False
    control_delay_ticks_range: tuple[int, int] = (0, 1)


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
    description="ATALANTE hardware calibrated on public anchors (Jiminy, AMBER lab): flexibility, "
    "torso mass/COM error, contact, tiles, sensor noise, 0-1 ms delay",
    **{key: cls(enabled=True) for key, cls in _EFFECTS.items()},
)
"""Every effect enabled with the documented default values."""

HARDWARE_LEGACY = RealityGap(
    name="hardware_legacy",
    description="the hardware profile before its recalibration on public anchors (exostab issue 10): "
    "stiffer-damped hip flex, torso ±5 %/±1 cm, friction 0.8-1.0, tilts ≤ 1°, 1 ms delay",
    flexibility=FlexibilityGap(
        enabled=True,
        stiffness_hip_frontal=2.0e4,
        damping_hip_frontal=300.0,
        stiffness_ankle=1.5e4,
        damping_ankle=100.0,
        stiffness_scatter=0.1,
        armature_hip_frontal=1.0,
        armature_ankle=0.01,
    ),
    mass=MassGap(enabled=True, torso_mass_scale_range=(0.95, 1.05), com_offset_max=(0.01, 0.01)),
    contact=ContactGap(enabled=True, solref_timeconst_range=(0.02, 0.03), friction_range=(0.8, 1.0)),
    terrain=TerrainGap(
        enabled=True,
        height_std=0.002,
        height_max=0.005,
        tilt_max_deg=1.0,
        tile_size=0.25,
        length=6.0,
        flat_start=0.6,
    ),
    sensors=SensorGap(
        enabled=True,
        encoder_noise=1e-4,
        encoder_velocity_noise=5e-3,
        encoder_quantization=2 * math.pi / 2**17,
        imu_orientation_noise=2e-3,
        imu_orientation_bias_max=5e-3,
        gyro_noise=5e-3,
        gyro_bias_max=2e-3,
        accel_noise=5e-2,
        load_cell_noise=5.0,
        load_cell_bias_max=10.0,
    ),
    delay=DelayGap(enabled=True, control_delay_ticks_range=(1, 1)),
)
"""The ``hardware`` profile as it was before the recalibration, every value spelled out (so that
later changes of the defaults leave it alone): same seed, same realisation as that profile."""


def ideal_with(name: str, description: str, **effects: dict[str, Any]) -> RealityGap:
    """The ``ideal`` profile with the named effects switched on, each with optional field
    overrides, e.g. ``ideal_with("d", "...", delay={"control_delay_ticks_range": (1, 1)})``."""
    return dataclasses.replace(
        IDEAL,
        name=name,
        description=description,
        **{
            effect: dataclasses.replace(getattr(IDEAL, effect), enabled=True, **overrides)
            for effect, overrides in effects.items()
        },
    )


FIXED_ONE_TICK_DELAY = {"control_delay_ticks_range": (1, 1)}
"""Delay overrides: one control tick (1 ms) on every seed."""

TERRAIN = ideal_with(
    "terrain",
    "the ideal simulator on mm-scale tiles (2 mm height std, tilts up to 2 deg): the one "
    "single imperfection that makes joint PD fall within a few steps (exostab experiment imperfections)",
    terrain={},
)
"""Ideal + the ``hardware`` terrain: the paper's simulation stand-in (``exostab compare``'s default)."""

IMPERFECTIONS = ideal_with(
    "imperfections",
    "the paper's documented imperfections on the ideal simulator: mm-scale tiles, joint "
    "flexibility and a 1 ms command delay (no mass, contact or sensor-noise effects)",
    terrain={},
    flexibility={},
    delay=FIXED_ONE_TICK_DELAY,
)
"""Terrain + flexibility + a fixed 1-tick delay (with the user mismatch, the paper's situation)."""

_BUILTIN = {
    "ideal": IDEAL,
    "hardware": HARDWARE,
    "hardware_legacy": HARDWARE_LEGACY,
    "terrain": TERRAIN,
    "imperfections": IMPERFECTIONS,
}


# --------------------------------------------------------------------------- TOML loading

# Settings that may be negative.
_SIGNED = {"offset_y"}

# Settings that must be > 0 (the rest must be ≥ 0, unless signed).
_POSITIVE = {
    "stiffness_hip_frontal",
    "stiffness_ankle",
    "tile_size",
    "width",
    "torso_mass_scale_range",
    "solref_timeconst_range",
    "friction_range",
}


# [min, max] ranges of whole numbers (override_dataclass reads any pair as floats).
_INTEGER_RANGES = {"control_delay_ticks_range"}

MAX_TILES = 100_000
"""Most terrain tiles a profile may ask for (each is a MuJoCo geom): 1 km of the default
0.25 m tiles is 20 000."""

BOUNDS: dict[str, tuple[float, float]] = {
    # flexibility: the default stiffnesses are 1.5e4–1e5 N·m/rad; 1e8 is rigid at 1 kHz.
    "stiffness_hip_frontal": (0.0, 1.0e8),
    "stiffness_ankle": (0.0, 1.0e8),
    "damping_hip_frontal": (0.0, 1.0e5),
    "damping_ankle": (0.0, 1.0e5),
    "armature_hip_frontal": (0.0, 100.0),
    "armature_ankle": (0.0, 100.0),
    # mass: the user's torso at most 3× the model's, its COM within half a metre.
    "torso_mass_scale_range": (0.0, 3.0),
    "com_offset_max": (0.0, 0.5),
    # contact: time constants beyond 1 s are no floor; friction coefficients of floors are < 2.
    "solref_timeconst_range": (0.0, 1.0),
    "friction_range": (0.0, 10.0),
    # terrain: steps and tilts of a walkable floor; at most 1 km of strip.
    "height_std": (0.0, 0.1),
    "height_max": (0.0, 0.2),
    "tilt_max_deg": (0.0, 45.0),
    "tile_size": (0.01, 10.0),
    "length": (0.0, 1000.0),
    "flat_start": (0.0, 1000.0),
    "width": (0.0, 1000.0),
    "offset_y": (-10.0, 10.0),
    # sensors: noises and biases far beyond any real sensor still run.
    "encoder_noise": (0.0, 0.1),
    "encoder_velocity_noise": (0.0, 10.0),
    "encoder_quantization": (0.0, 0.1),
    "imu_orientation_noise": (0.0, 0.5),
    "imu_orientation_bias_max": (0.0, 0.5),
    "gyro_noise": (0.0, 10.0),
    "gyro_bias_max": (0.0, 10.0),
    "accel_noise": (0.0, 100.0),
    "load_cell_noise": (0.0, 1.0e4),
    "load_cell_bias_max": (0.0, 1.0e4),
    # delay: at most 1 s of 1 ms control ticks (the delay FIFO holds one command per tick).
    "control_delay_ticks_range": (0, 1000),
}
"""Inclusive bounds of every number a profile TOML may set (units as on the dataclasses)."""


def _override(effect: Any, table: Any, section: str) -> Any:
    changed = override_dataclass(effect, table, section, signed=_SIGNED, positive=_POSITIVE, bounds=BOUNDS)
    if getattr(changed, "stiffness_scatter", 0.0) >= 1:
        raise ConfigError(
            f"{section}.stiffness_scatter: expected a number in [0, 1), got {changed.stiffness_scatter!r}"
        )
    for key in _INTEGER_RANGES.intersection(table):
        value = table[key]
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            raise ConfigError(f"{section}.{key}: expected [min, max] as whole numbers, got {value!r}")
        changed = dataclasses.replace(changed, **{key: (int(value[0]), int(value[1]))})
    if isinstance(changed, TerrainGap):
        tiles = math.ceil(max(changed.length - changed.flat_start, 0.0) / changed.tile_size) * math.ceil(
            changed.width / changed.tile_size
        )
        if tiles > MAX_TILES:
            raise ConfigError(
                f"{section}.tile_size: expected at most {MAX_TILES} tiles over length {changed.length:g} m "
                f"and width {changed.width:g} m, got {tiles} tiles of {changed.tile_size:g} m"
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

    The file may set ``base`` to one of :data:`BUILTIN_GAPS` (default ``hardware``), ``name`` and
    ``description`` at top level, and tables ``[flexibility]``, ``[mass]``, ``[contact]``,
    ``[terrain]``, ``[sensors]``, ``[delay]`` whose keys override the base's fields (same names
    and units as the dataclasses; ranges as ``[min, max]``). Unknown tables or keys raise a
    one-line :class:`ConfigError` naming the field.
    """
    if isinstance(source, str) and source in _BUILTIN:
        return _BUILTIN[source]
    path = Path(source)
    if not path.exists():
        raise ConfigError(
            f"reality_gap: expected one of {', '.join(BUILTIN_GAPS)} or a TOML file, got {str(source)!r}"
        )
    return parse_reality_gap(load_toml(path, "reality_gap"), default_name=path.stem)
