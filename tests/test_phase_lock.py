"""The phase clock locked to the COM's progress (control/phase_lock.py)."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from walk_recordings import EACH_IMPLEMENTATION_COM, IMPLEMENTATIONS, recorded_readings, shipped_model

from exostab.control.compiled import CompiledController, make_controller
from exostab.control.controller import AnkleCompensationController, ControllerConfig
from exostab.control.phase_lock import PhaseLockGains
from exostab.control.trajectory import GaitTrajectory
from exostab.errors import ConfigError
from exostab.experiments.lateral_push import DIRECTIONS
from exostab.sim.push import Push
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import WalkSettings, simulate_walk


@pytest.mark.parametrize(
    ("gains", "field"),
    [
        ({"gain": -1.0}, "phase_lock_gain"),
        ({"bias_time": 0.0}, "phase_lock_bias_time"),
        ({"rate": (1.2, 2.0)}, "phase_lock_rate"),
        ({"rate": (0.5, 0.9)}, "phase_lock_rate"),
        ({"deadband": -0.1}, "phase_lock_deadband"),
        ({"deadband": 1.0}, "phase_lock_deadband"),
        ({"lateral_gain": -1.0}, "phase_lock_lateral_gain"),
        ({"lateral_deadband": -0.01}, "phase_lock_lateral_deadband"),
        ({"lateral_inward_gain": float("nan")}, "phase_lock_lateral_inward_gain"),
        ({"lateral_floor": -0.1}, "phase_lock_lateral_floor"),
        ({"lateral_floor": 1.5}, "phase_lock_lateral_floor"),
    ],
)
def test_bad_gains_are_refused_with_the_field_named(gains, field):
    with pytest.raises(ConfigError, match=field):
        PhaseLockGains(**gains)


@pytest.mark.slow  # the reference's 2-s walk: the kernel does not expose the state phase
def test_state_phase_follows_the_clock_on_a_nominal_walk():
    # Gain 0: the clock is the plain time-based one, and the state phase is only measured.
    description, gait = shipped_model()
    controller = AnkleCompensationController(
        gait, description, ControllerConfig(phase_lock=True, phase_lock_gain=0.0)
    )
    differences = []
    for reading in recorded_readings("ideal", 0):
        controller.step(reading)
        differences.append(controller.phase_lock.difference)
    differences = np.abs(differences)
    # 0.08 of a step ≈ 1 cm of COM: the pelvis and the legs' tracking errors of the ideal walk.
    assert differences.max() < 0.08
    assert differences.mean() < 0.03


@EACH_IMPLEMENTATION_COM
def test_zero_gain_or_a_band_wider_than_the_error_is_the_controller_without_it_to_the_bit(implementation):
    # Gain 0 leaves the time-based clock alone. At gain 5 with no band the clock moves within
    # the first step (the same readings); a band of 0.5 of a step holds every error of a nominal
    # walk (< 0.08, test_state_phase_follows_the_clock_on_a_nominal_walk), so the rate stays 1.
    # One loop for the three, so that the plain controller runs once.
    description, gait = shipped_model()
    make = IMPLEMENTATIONS[implementation]
    plain = make(gait, description, ControllerConfig())
    zero_gain = make(gait, description, ControllerConfig(phase_lock=True, phase_lock_gain=0.0))
    banded = make(
        gait, description, ControllerConfig(phase_lock=True, phase_lock_gain=5.0, phase_lock_deadband=0.5)
    )
    unbanded = make(gait, description, ControllerConfig(phase_lock=True, phase_lock_gain=5.0))
    moved = False
    # Through the first impact (at ≈ 1 s) and the leg swap's blend.
    for reading in recorded_readings("hardware", 1)[:1300]:
        reference = plain.step(reading).torques
        assert np.array_equal(reference, zero_gain.step(reading).torques)
        assert np.array_equal(reference, banded.step(reading).torques)
        if implementation == "reference":  # the kernel keeps its clock rate to itself
            assert banded.phase_lock.rate == 1.0
        if not moved:  # once it has moved, it has shown what it shows
            moved = not np.array_equal(reference, unbanded.step(reading).torques)
    assert moved


def test_phase_lock_is_compiled():
    # The kernel's torques against the reference's: tests/test_compiled_controller.py.
    description, gait = shipped_model()
    config = ControllerConfig(phase_lock=True)
    assert isinstance(make_controller(gait, description, config), CompiledController)


@pytest.mark.slow
def test_nominal_walk_keeps_the_clock_and_a_forward_push_speeds_it():
    description, gait = shipped_model()
    config = ControllerConfig.from_components("on", "phase_lock")
    ideal = sample_gap(load_reality_gap("ideal"), 0)
    nominal = simulate_walk(description, gait, config, ideal, WalkSettings(steps=3, log=True))
    assert nominal.steps_walked == 3 and not nominal.fell
    planned = GaitTrajectory(gait, description).step_duration
    # Undisturbed, the clock runs at the gait's own rate (steps within 3 % of the plan).
    for step in nominal.steps:
        assert abs(step.duration - planned[step.stance]) < 0.03 * planned[step.stance]
    # A forward push early in the second step: the COM is ahead of the gait, so that step ends
    # sooner than the plain controller's.
    push = Push(peak_force=250.0, direction=DIRECTIONS["forward"], start=1.1, duration=0.2)
    settings = WalkSettings(steps=3, pushes=(push,))
    locked = simulate_walk(description, gait, config, ideal, settings)
    plain = simulate_walk(description, gait, ControllerConfig(), ideal, settings)
    assert locked.steps[1].duration < plain.steps[1].duration - 0.05


def test_the_kernel_interpolation_is_numpys_on_increasing_tables():
    from exostab.control.kernel import interp_increasing

    rng = np.random.default_rng(3)
    for size in (2, 3, 401):
        xp = np.cumsum(rng.uniform(1e-4, 1e-2, size)) - 0.13
        fp = np.sort(rng.uniform(0.0, 1.0, size))
        inside = rng.uniform(xp[0], xp[-1], 200)
        for x in (*inside, *xp, xp[0] - 1e-3, xp[-1] + 1e-3, np.nextafter(xp[-1], 0.0)):
            expected = np.interp(x, xp, fp)
            assert interp_increasing(float(x), xp, fp) == expected
    assert np.isnan(interp_increasing(float("nan"), xp, fp))


def test_a_gait_whose_com_does_not_advance_is_refused():
    from exostab.control.phase_lock import PhaseLock

    description, gait = shipped_model()
    controller = AnkleCompensationController(gait, description, ControllerConfig(phase_lock=True))
    # On a copy: the controller's reference is shared, and read-only (com_reference).
    reference = copy.copy(controller.phase_lock.reference)
    reversed_position = {side: position[::-1].copy() for side, position in reference.position.items()}
    object.__setattr__(reference, "position", reversed_position)
    with pytest.raises(ConfigError, match="phase_lock: the gait's COM does not move forward"):
        PhaseLock(reference, description, PhaseLockGains())


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("phase_lock_lateral_gain", 10.0),
        ("phase_lock_lateral_inward_gain", 10.0),
        ("phase_lock_lateral_inward_gain", -4.0),
        ("phase_lock_lateral_floor", 0.3),
    ],
)
@pytest.mark.parametrize("components", [{"phase_lock": True}, {"foot_placement": True}])
def test_the_lateral_timing_without_the_phase_lock_or_the_foot_placement_is_refused(field, value, components):
    description, gait = shipped_model()
    config = ControllerConfig(**components, **{field: value})
    with pytest.raises(ConfigError, match=f"{field}: expected 0 without phase_lock and foot_placement"):
        AnkleCompensationController(gait, description, config)


LATERAL_LOCK = {
    "phase_lock": True,
    "foot_placement": True,
    "placement_max_offset": (0.2, 0.08),
    # An along gain and band of their own, so that the kernel's per-axis law is checked too.
    "placement_along_gain": 2.0,
    "placement_along_deadband": 0.01,
}
LATERAL_GAINS = {"phase_lock_lateral_gain": 20.0, "phase_lock_lateral_inward_gain": 10.0}
TICKS = 600
"""Ticks of the recorded hardware walk the fast test replays (0.6 s of its first step)."""


def test_each_lateral_timing_gain_speeds_the_clock():
    # The hardware walk's law errors are centimetres (its masses are not the model's): gains
    # of 20 /m (outward) and 10 /m (inward), each alone, speed the clock past the plain lock's
    # within the first step (until a gain acts the two are the same floats). The reference
    # only: the kernel's COM specialisation compiles for ≈ 20 s (the slow test below compares
    # it, and a band wider than every error).
    description, gait = shipped_model()
    band = {"phase_lock_lateral_deadband": 0.002}
    plain = AnkleCompensationController(gait, description, ControllerConfig(**LATERAL_LOCK))
    alone = {
        name: AnkleCompensationController(
            gait, description, ControllerConfig(**LATERAL_LOCK, **band, **{name: v})
        )
        for name, v in LATERAL_GAINS.items()
    }
    faster = dict.fromkeys(LATERAL_GAINS, 0)
    outward = []
    for reading in recorded_readings("hardware", 1)[:TICKS]:
        plain.step(reading)
        for name, controller in alone.items():
            controller.step(reading)
            faster[name] += controller.phase_lock.rate > plain.phase_lock.rate
            outward.append(controller._outward_error)
    assert max(outward) > 0.002 and min(outward) < -0.002  # both signs, beyond the band
    assert min(faster.values()) > 10, f"a gain never sped the clock: {faster}"


def test_the_lateral_wait_slows_the_clock_down_to_a_stop_and_never_back():
    # A negative inward gain (the lateral wait) slows the clock while the law's error points
    # towards the stance foot; at -500 /m the hardware walk's centimetres of error stop it
    # (rate 0), and it never runs backwards.
    description, gait = shipped_model()
    plain = AnkleCompensationController(gait, description, ControllerConfig(**LATERAL_LOCK))
    waiting = AnkleCompensationController(
        gait, description, ControllerConfig(**LATERAL_LOCK, phase_lock_lateral_inward_gain=-500.0)
    )
    slower = stopped = 0
    for reading in recorded_readings("hardware", 1)[:TICKS]:
        plain.step(reading)
        waiting.step(reading)
        rate, plain_rate = waiting.phase_lock.rate, plain.phase_lock.rate
        assert rate >= 0.0
        slower += rate < plain_rate
        stopped += rate == 0.0
    assert slower > 10 and stopped > 0, (slower, stopped)


def test_the_lateral_wait_stops_at_its_floor():
    # With a floor of 0.3 the same wait slows the clock to 0.3 and no lower (nor below where
    # the plain lock put it), and it does slow it there: the floor binds.
    description, gait = shipped_model()
    plain = AnkleCompensationController(gait, description, ControllerConfig(**LATERAL_LOCK))
    floored = AnkleCompensationController(
        gait,
        description,
        ControllerConfig(**LATERAL_LOCK, phase_lock_lateral_inward_gain=-500.0, phase_lock_lateral_floor=0.3),
    )
    at_floor = 0
    for reading in recorded_readings("hardware", 1)[:TICKS]:
        plain.step(reading)
        floored.step(reading)
        rate = floored.phase_lock.rate
        assert rate >= min(0.3, plain.phase_lock.rate) - 1e-12
        at_floor += rate == 0.3
    assert at_floor > 0


@pytest.mark.slow  # the kernel's COM specialisation: ≈ 20 s of compile on an empty cache
@pytest.mark.parametrize(
    "gains",
    [
        LATERAL_GAINS,
        {"phase_lock_lateral_gain": 20.0, "phase_lock_lateral_inward_gain": -40.0},
        {
            "phase_lock_lateral_gain": 20.0,
            "phase_lock_lateral_inward_gain": -40.0,
            "phase_lock_lateral_floor": 0.3,
        },
    ],
)
def test_the_lateral_timing_gives_the_reference_torques_in_the_kernel(gains):
    # Through the first impact (≈ 1 s) and the leg swap's blend, with a sooner or a later
    # narrow step (the lateral wait, which stops the clock here); a band wider than every error
    # leaves the plain lock's torques to the bit.
    description, gait = shipped_model()
    config = ControllerConfig(**LATERAL_LOCK, **gains, phase_lock_lateral_deadband=0.002)
    reference = AnkleCompensationController(gait, description, config)
    compiled = CompiledController(gait, description, config)
    plain = AnkleCompensationController(gait, description, ControllerConfig(**LATERAL_LOCK))
    wide = ControllerConfig(**LATERAL_LOCK, **gains, phase_lock_lateral_deadband=1.0)
    banded = CompiledController(gait, description, wide)
    moved = False
    for reading in recorded_readings("hardware", 1)[:1300]:
        expected = reference.step(reading).torques
        assert np.array_equal(expected, compiled.step(reading).torques)
        unbanded = plain.step(reading).torques
        assert np.array_equal(unbanded, banded.step(reading).torques)
        moved = moved or not np.array_equal(expected, unbanded)
    assert moved
