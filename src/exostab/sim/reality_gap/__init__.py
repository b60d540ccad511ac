"""Reality gap: how the simulated exoskeleton differs from the optimisation model, and one seeded
realisation of it. One concept per module:

- :mod:`~exostab.sim.reality_gap.profiles`: the independently switchable effects
  (:class:`FlexibilityGap`, :class:`MassGap`, :class:`ContactGap`, :class:`TerrainGap`,
  :class:`SensorGap`, :class:`DelayGap`, each documenting the public anchors of its defaults),
  the named :class:`RealityGap` profiles that combine them, the built-in profiles
  (:data:`BUILTIN_GAPS`) and their TOML overrides (:func:`parse_reality_gap`,
  :func:`load_reality_gap`);
- :mod:`~exostab.sim.reality_gap.sampling`: :func:`sample_gap` draws one realisation
  (:class:`SampledGap`) for a seed; it yields the perturbed description, the MuJoCo
  :class:`~exostab.model.sim_options.SimulationOptions` and a :class:`SensorModel`;
- :mod:`~exostab.sim.reality_gap.sensor_model`: :class:`SensorModel`, MuJoCo sensor data read
  the way the hardware reports it, with noise, bias and quantisation;
- :mod:`~exostab.sim.reality_gap.command_delay`: :class:`CommandDelay`, the FIFO that delays the
  torque commands by whole control ticks;
- :mod:`~exostab.sim.reality_gap.streams`: the random stream of each effect: every effect has
  its own, so switching one effect on or off does not change the others' draws.

Every public name is re-exported here, so ``from exostab.sim.reality_gap import sample_gap`` (the
import the rest of exostab uses) works whatever module holds it.
"""

from exostab.sim.reality_gap.command_delay import CommandDelay
from exostab.sim.reality_gap.profiles import (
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
from exostab.sim.reality_gap.sampling import SampledGap, sample_gap
from exostab.sim.reality_gap.sensor_model import NOISE_BATCH, SensorModel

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
