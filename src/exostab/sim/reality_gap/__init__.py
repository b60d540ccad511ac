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
from dataclasses import dataclass
from typing import Any

import numpy as np

from exostab.model.description import ExoDescription, Inertial
from exostab.model.sim_options import (
    ContactSettings,
    FlexJoint,
    SimulationOptions,
    Terrain,
    random_tiles,
)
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
from exostab.sim.reality_gap.sensor_model import NOISE_BATCH, SensorModel
from exostab.sim.reality_gap.streams import (
    _STREAM_CONTACT,
    _STREAM_DELAY,
    _STREAM_FLEX,
    _STREAM_MASS,
    _STREAM_TERRAIN,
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
