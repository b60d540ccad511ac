"""Recorded walks shared by the controller tests (the compiled kernel against the reference,
the fault model): the shipped model and gait, and the readings of short walks, made once per
test process."""

from __future__ import annotations

import functools

import pytest

from exostab.control.compiled import CompiledController
from exostab.control.controller import AnkleCompensationController, ControllerConfig
from exostab.control.sensors import SensorReading
from exostab.gait.gait_file import Gait, load_gait
from exostab.gait.library import default_gait_path
from exostab.model.description import ExoDescription, load_description
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import WalkSettings, logged_readings, simulate_walk

# A behaviour of the controller checked on each implementation, one in the fast run and the
# other in the slow run (CI runs both). That the two give the same torques and flags tick by tick
# is tests/test_compiled_controller.py's and tests/test_faults.py's fast agreement tests.
EACH_IMPLEMENTATION = pytest.mark.parametrize(
    "implementation", ["compiled", pytest.param("reference", marks=pytest.mark.slow)]
)
"""Parametrize over ``implementation``: 'compiled' in the fast run (the reference's ticks cost
≈ 150 times the kernel's), 'reference' in the slow run."""

EACH_IMPLEMENTATION_COM = pytest.mark.parametrize(
    "implementation", ["reference", pytest.param("compiled", marks=pytest.mark.slow)]
)
"""The same, the other way round, for a controller with a user of the COM estimate (the phase
lock, the foot placement): its kernel is a second numba specialisation, ≈ 16–24 s of compile on
an empty cache that ``exostab compile-kernels`` warms only with ``--hips`` (docs/performance.md, "a second
specialisation"), so the fast run keeps the reference."""

IMPLEMENTATIONS = {"compiled": CompiledController, "reference": AnkleCompensationController}
"""The controller class of each ``implementation`` name."""


@functools.cache
def shipped_model() -> tuple[ExoDescription, Gait]:
    """The default description and the shipped gait."""
    description = load_description()
    return description, load_gait(default_gait_path(), description.joint_names)


@functools.cache
def recorded_readings(profile: str, seed: int, steps: int = 2) -> tuple[SensorReading, ...]:
    """The readings of a ``steps``-step walk of the shipped gait with the ankle controller on
    ``profile``, ``seed`` (it must walk them all, with no sensor fault)."""
    description, gait = shipped_model()
    walk = simulate_walk(
        description,
        gait,
        ControllerConfig(),
        sample_gap(load_reality_gap(profile), seed),
        WalkSettings(steps=steps, log=True),
    )
    assert walk.steps_walked == steps and walk.faults == 0
    return tuple(logged_readings(walk.log, description))
