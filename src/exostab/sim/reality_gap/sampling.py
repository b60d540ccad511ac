"""Sampling a reality gap: one seeded realisation of a profile.

:func:`sample_gap` draws one realisation (:class:`SampledGap`) of a
:class:`~exostab.sim.reality_gap.profiles.RealityGap` for a seed; it yields the perturbed
description, the MuJoCo :class:`~exostab.model.sim_options.SimulationOptions` and a
:class:`~exostab.sim.reality_gap.sensor_model.SensorModel`. Every effect has its own random
stream (:mod:`~exostab.sim.reality_gap.streams`), so switching one effect on or off does not
change the others' draws.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from exostab.model.description import ExoDescription
from exostab.model.side import SIDES
from exostab.model.sim_options import (
    ContactSettings,
    FlexJoint,
    SimulationOptions,
    Terrain,
    random_tiles,
)
from exostab.sim.reality_gap.profiles import _EFFECTS, FlexibilityGap, RealityGap
from exostab.sim.reality_gap.sensor_model import SensorModel
from exostab.sim.reality_gap.streams import (
    _STREAM_CONTACT,
    _STREAM_DELAY,
    _STREAM_FLEX,
    _STREAM_MASS,
    _STREAM_TERRAIN,
)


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
        scale = self.torso_mass_scale
        return base.with_body_mass_scaled(
            "torso",
            scale,
            self.torso_com_offset,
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
    for side in (s.prefix for s in SIDES):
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
            width=t.width,
            offset_y=t.offset_y,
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
