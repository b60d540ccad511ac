"""Rollout index → (variant, seed, sampled parameters, pushes, reality-gap realisation).

Indices interleave the variants: index = seed_index × n_variants + variant_index, so that a
partial campaign (interrupted, or still running) always holds all variants for about the same
seeds. Everything sampled depends on (campaign seed, seed_index) only, never on the variant:
rollouts of different variants with the same seed index see the same disturbances and the same
reality gap, so variants can be compared seed by seed (paired).

Random streams: parameter ``p`` is drawn from ``default_rng([campaign seed, seed_index, 1,
p.stream])``; the seed passed to :func:`~exostab.sim.reality_gap.sample_gap` (tile layout,
contact, flexibility scatter, sensor noise sequence) is drawn from ``default_rng([campaign
seed, seed_index, 0])``. Each parameter having its own stream, adding or removing one from a
spec leaves the others' values unchanged.

How a sampled parameter is realised (the profile's own sampling is kept for everything else):

- ``push_*``: one :class:`~exostab.sim.push.Push` (parameters not sampled take the Push
  defaults; a peak force of 0 is no push);
- ``ground_height_std`` / ``ground_tilt_max_deg``: the terrain effect is switched on with
  that tile-height std (and max = 2.5 × std, the ratio of the ``hardware`` profile) / that
  maximum tile tilt; tile heights and tilts are then drawn per tile from the gap seed;
- ``torso_mass_scale``, ``torso_com_offset_x/y``: set exactly (the mass effect is switched on;
  the ones not sampled keep the profile's draw, or 1 and 0 if the profile has the effect off);
- ``flex_stiffness_scale``: multiplies every flex joint's stiffness after the profile's
  scatter (the flexibility effect is switched on with its nominal values if it was off);
- ``sensor_noise_scale``: multiplies every noise std and bias bound of the sensor model
  (quantisation unchanged; the sensor effect is switched on if it was off).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from exostab.campaign.spec import PARAMETERS, CampaignSpec, Variant
from exostab.sim.push import Push
from exostab.sim.reality_gap import RealityGap, SampledGap, sample_gap

HEIGHT_MAX_PER_STD = 2.5
"""Tile height bound per unit of height std (the ``hardware`` profile: 5 mm / 2 mm)."""

_SENSOR_SCALED = (
    "encoder_noise",
    "encoder_velocity_noise",
    "imu_orientation_noise",
    "imu_orientation_bias_max",
    "gyro_noise",
    "gyro_bias_max",
    "accel_noise",
    "load_cell_noise",
    "load_cell_bias_max",
)


@dataclass(frozen=True)
class RolloutPlan:
    """Everything one rollout needs besides the model and gait.

    index: rollout index in [0, spec.rollouts); seed_index: in [0, spec.seeds); variant; gap_seed:
    the seed of the profile's own sampling; parameters: sampled values by name (units of
    :data:`~exostab.campaign.spec.PARAMETERS`); pushes: the resulting pushes.
    """

    index: int
    seed_index: int
    variant: Variant
    gap_seed: int
    parameters: dict[str, float]
    pushes: tuple[Push, ...]

    @property
    def push_impulse(self) -> float:
        """Total push impulse [N·s] (0 without push)."""
        return float(sum(push.impulse for push in self.pushes))


def plan_rollout(spec: CampaignSpec, index: int) -> RolloutPlan:
    """The plan of rollout ``index`` (deterministic in (spec, index))."""
    if not 0 <= index < spec.rollouts:
        raise IndexError(f"rollout index {index} outside [0, {spec.rollouts})")
    seed_index, variant_index = divmod(index, len(spec.variants))
    gap_seed = int(np.random.default_rng([spec.seed, seed_index, 0]).integers(0, 2**31 - 1))
    parameters = {}
    for sampled in spec.sample:
        rng = np.random.default_rng([spec.seed, seed_index, 1, PARAMETERS[sampled.name].stream])
        # uniform(a, a) is exactly a: fixed values need no special case.
        parameters[sampled.name] = float(rng.uniform(sampled.low, sampled.high))
    pushes: tuple[Push, ...] = ()
    if parameters.get("push_peak_force", 0.0) > 0.0:
        defaults = Push(peak_force=0.0)
        pushes = (
            Push(
                peak_force=parameters["push_peak_force"],
                direction=math.radians(
                    parameters.get("push_direction_deg", math.degrees(defaults.direction))
                ),
                start=parameters.get("push_start", defaults.start),
                duration=parameters.get("push_duration", defaults.duration),
                height=parameters.get("push_height", defaults.height),
            ),
        )
    return RolloutPlan(
        index=index,
        seed_index=seed_index,
        variant=spec.variants[variant_index],
        gap_seed=gap_seed,
        parameters=parameters,
        pushes=pushes,
    )


def campaign_gap(gap: RealityGap, parameters: dict[str, float]) -> RealityGap:
    """The profile with the effects the sampled parameters need switched on and set (before
    sampling; exact per-rollout values are applied by :func:`realise_gap`)."""
    changes = {}
    terrain = gap.terrain
    if "ground_height_std" in parameters or "ground_tilt_max_deg" in parameters:
        if not terrain.enabled:
            terrain = dataclasses.replace(terrain, height_std=0.0, height_max=0.0, tilt_max_deg=0.0)
        terrain = dataclasses.replace(terrain, enabled=True)
        if "ground_height_std" in parameters:
            std = parameters["ground_height_std"]
            terrain = dataclasses.replace(terrain, height_std=std, height_max=HEIGHT_MAX_PER_STD * std)
        if "ground_tilt_max_deg" in parameters:
            terrain = dataclasses.replace(terrain, tilt_max_deg=parameters["ground_tilt_max_deg"])
        changes["terrain"] = terrain
    mass_keys = ("torso_mass_scale", "torso_com_offset_x", "torso_com_offset_y")
    if any(key in parameters for key in mass_keys) and not gap.mass.enabled:
        changes["mass"] = dataclasses.replace(
            gap.mass, enabled=True, torso_mass_scale_range=(1.0, 1.0), com_offset_max=(0.0, 0.0)
        )
    if "flex_stiffness_scale" in parameters and not gap.flexibility.enabled:
        changes["flexibility"] = dataclasses.replace(gap.flexibility, enabled=True)
    if "sensor_noise_scale" in parameters:
        scale = parameters["sensor_noise_scale"]
        sensors = gap.sensors
        scaled = {name: getattr(sensors, name) * scale for name in _SENSOR_SCALED}
        changes["sensors"] = dataclasses.replace(sensors, enabled=True, **scaled)
    return dataclasses.replace(gap, **changes) if changes else gap


def realise_gap(gap: RealityGap, plan: RolloutPlan) -> SampledGap:
    """The reality-gap realisation of ``plan``: the profile (adjusted by :func:`campaign_gap`)
    sampled with the plan's gap seed, then the exactly-set parameters applied."""
    parameters = plan.parameters
    sampled = sample_gap(campaign_gap(gap, parameters), plan.gap_seed)
    changes = {}
    if "torso_mass_scale" in parameters:
        changes["torso_mass_scale"] = parameters["torso_mass_scale"]
    if "torso_com_offset_x" in parameters or "torso_com_offset_y" in parameters:
        x, y, z = sampled.torso_com_offset
        changes["torso_com_offset"] = (
            parameters.get("torso_com_offset_x", x),
            parameters.get("torso_com_offset_y", y),
            z,
        )
    if "flex_stiffness_scale" in parameters:
        scale = parameters["flex_stiffness_scale"]
        changes["flex_joints"] = tuple(
            dataclasses.replace(flex, stiffness=flex.stiffness * scale) for flex in sampled.flex_joints
        )
    return dataclasses.replace(sampled, **changes) if changes else sampled
