"""The heading loop through the hip yaw joints (exostab.control.heading): its law, its limits,
and the compiled kernel's copy of it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from walk_recordings import recorded_readings, shipped_model

from exostab.control.compiled import CompiledController
from exostab.control.controller import AnkleCompensationController, ControllerConfig
from exostab.control.heading import HeadingLoop
from exostab.errors import ConfigError


def _loop(**kwargs) -> tuple[HeadingLoop, dict[str, int]]:
    description, _ = shipped_model()
    loop = HeadingLoop(description, **kwargs)
    return loop, loop.index


def test_a_constant_yaw_error_turns_the_next_landing_the_other_way_after_a_stride():
    loop, index = _loop(gain=0.5)
    error = math.radians(2.0)
    targets = np.zeros(12)
    loop.update(0.0, 0.0)  # the first tick sets the heading to keep
    for step in range(2):
        for _tick in range(9 if step == 0 else 10):
            loop.update(error, 0.0)
        loop.end_step()
    # Two step means, (0 + 9 e) / 10 and e: the command is −k times their average.
    assert loop.command == pytest.approx(-0.5 * 0.5 * (0.9 * error + error))
    assert loop.held == 0.0  # the stride's first command is taken by the next landing
    swing_end = loop.apply(targets, "right", 1.0)
    assert swing_end[index["left"]] == pytest.approx(loop.command)  # the swing (left) hip
    assert swing_end[index["right"]] == 0.0  # the stance hip holds 0 (nothing landed yet)
    loop.end_step()
    # The leg that landed starts its stance with the offset it landed with: no jump.
    assert loop.apply(targets, "left", 0.0)[index["left"]] == pytest.approx(swing_end[index["left"]])
    assert loop.apply(targets, "left", 1.0)[index["left"]] == 0.0  # faded out over the stance


def test_offsets_are_clipped_to_the_command_limit_and_the_joint_ranges():
    loop, index = _loop(gain=10.0, max_offset=math.radians(8.0))
    for _ in range(3):
        loop.update(0.0, 0.0)
        for _tick in range(5):
            loop.update(math.radians(5.0), 0.0)
        loop.end_step()
    assert loop.command == pytest.approx(-math.radians(8.0))
    low, _ = loop.range["left"]
    targets = np.zeros(12)
    targets[index["left"]] = low + 0.01
    assert loop.apply(targets, "right", 1.0)[index["left"]] == low


@pytest.mark.parametrize(
    ("field", "value"), [("heading_gain", -0.1), ("heading_max_offset", 1.0), ("heading_gain", math.nan)]
)
def test_bad_gains_are_refused_in_one_line(field, value):
    description, gait = shipped_model()
    config = ControllerConfig.from_components("on", "heading", **{field: value})
    with pytest.raises(ConfigError, match=field):
        AnkleCompensationController(gait, description, config)


@pytest.mark.slow
def test_the_kernel_gives_the_reference_torques_with_the_heading_loop():
    # A 4-step hardware walk (noise, flex, the turns the tiles cause) replayed with a high gain,
    # so the command and the held offset are degrees, not round-off.
    description, gait = shipped_model()
    config = ControllerConfig.from_components("on", "heading,swing_reach,phase_lock", heading_gain=1.0)
    reference = AnkleCompensationController(gait, description, config)
    compiled = CompiledController(gait, description, config)
    commands, held = [], []
    for reading in recorded_readings("hardware", 1, steps=4):
        a, b = reference.step(reading), compiled.step(reading)
        assert np.array_equal(a.torques, b.torques)
        commands.append(abs(reference.heading.command))
        held.append(abs(reference.heading.held))
    assert max(commands) > math.radians(1.0) and max(held) > math.radians(0.5)


@pytest.mark.slow
def test_on_the_ideal_profile_the_loop_walks_as_the_plain_controller_and_barely_steers():
    from exostab.sim.reality_gap import load_reality_gap, sample_gap
    from exostab.sim.walker import WalkSettings, simulate_walk

    description, gait = shipped_model()
    realisation = sample_gap(load_reality_gap("ideal"), 0)
    commands = []

    def record(controller):
        commands.append(controller)
        return controller

    plain, steered = (
        simulate_walk(
            description,
            gait,
            ControllerConfig.from_components("on", hips),
            realisation,
            WalkSettings(steps=6, compiled=False),
            wrap_controller=record,
        )
        for hips in ("off", "heading")
    )
    assert plain.steps_walked == steered.steps_walked == 6 and not steered.fell
    assert 0.0 < abs(commands[1].heading.command) < math.radians(0.5)
