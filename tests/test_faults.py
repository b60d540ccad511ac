"""The controller's fault model (issue 13): every fault kind is flagged on the tick it arrives,
the command before the final clip stays finite, a lasting fault reaches the safe state and the
controller recovers, and a walk with one corrupted reading of any kind still walks.

These tests assert on the command *before* the final guard and clip (``requested``) and on the
flags: the clip alone would make any fault test pass.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from walk_recordings import EACH_IMPLEMENTATION, IMPLEMENTATIONS, recorded_readings, shipped_model

from exostab.control.compiled import CompiledController
from exostab.control.controller import AnkleCompensationController, ControllerConfig
from exostab.control.cop_filter import CopFilter
from exostab.control.fault_injection import FAULTS, fuzz
from exostab.control.fault_monitor import FaultConfig, FaultMonitor
from exostab.control.sensors import SensorReading
from exostab.errors import ConfigError
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import WalkSettings, simulate_walk


def _model():
    return shipped_model()


def _recorded(profile: str) -> tuple[SensorReading, ...]:
    """The readings of a 2-step walk on ``profile``, seed 3."""
    return recorded_readings(profile, 3)


def _controllers(config: ControllerConfig | None = None):
    description, gait = _model()
    return (
        AnkleCompensationController(gait, description, config),
        CompiledController(gait, description, config),
    )


# One kind per rule family in the fast run (encoders, IMU orientation, load cells, time); every
# kind in the slow run (CI runs both).
FAST_FAULT_KINDS = ("nan_joint", "zero_quat", "encoder_sign_flip", "cells_4999", "time_backwards", "stale")


# The reference controller in the slow run only: the fast run's
# test_compiled_and_reference_agree_through_faults_and_the_safe_state injects every kind and
# checks that both controllers raise the same flags on every tick.
@pytest.mark.parametrize(
    ("kind", "implementation"),
    [
        (name, implementation)
        if name in FAST_FAULT_KINDS and implementation == "compiled"
        else pytest.param(name, implementation, marks=pytest.mark.slow)
        for name, kind in FAULTS.items()
        if kind.flags
        for implementation in ("compiled", "reference")
    ],
)
def test_each_fault_is_flagged_on_its_tick_and_the_command_stays_finite(kind, implementation):
    readings = _recorded("hardware")
    fault = FAULTS[kind]
    description, gait = _model()
    limits = np.array([j.torque_limit for j in description.joints])
    controller = IMPLEMENTATIONS[implementation](gait, description, None)  # only this case's
    controller.reset(readings[0].time)
    for tick, reading in enumerate(readings[:900]):
        faulty = tick == 850  # late in the first step, where a false impact would swap legs
        if faulty:
            reading = reading.copy()
            fault.corrupt(reading, readings[tick - 1], np.random.default_rng(tick))
        command = controller.step(reading, 0.001)
        assert np.all(np.isfinite(command.requested)), (kind, tick)
        assert np.all(np.abs(command.torques) <= limits)
        if faulty:
            flags = command.status.faults
            assert any(f.startswith(fault.flags) for f in flags), (type(controller).__name__, flags)
            assert not command.status.impact
        elif tick < 850:
            assert command.status.faults == ()


def test_dt_out_of_range_is_flagged_and_the_nominal_period_used():
    readings = _recorded("ideal")
    for controller in _controllers():
        controller.reset(readings[0].time)
        for tick, reading in enumerate(readings[:20]):
            dt = (math.nan, 0.0, -1.0, 1.0)[tick % 4] if tick >= 10 else 0.001
            command = controller.step(reading, dt)
            assert ("dt" in command.status.faults) == (tick >= 10)
            # The nominal period then checks the time stamps: no time fault follows.
            assert not any(f.startswith("time:") for f in command.status.faults)


@EACH_IMPLEMENTATION
def test_a_lasting_fault_reaches_the_safe_state_and_the_controller_recovers(implementation):
    """NaN encoders for 120 ms mid-step: flagged every tick, safe state after hold_time (phase
    frozen, joint PD holding the pose, no impact), then back to normal through resuming."""
    description, gait = _model()
    faults = FaultConfig()
    readings = _recorded("ideal")
    start, end = 300, 420
    controller = IMPLEMENTATIONS[implementation](gait, description, None)
    controller.reset(readings[0].time)
    modes, phases = [], []
    for tick, reading in enumerate(readings[:1000]):
        if start <= tick < end:
            reading = reading.copy()
            reading.joint_positions[:] = math.nan
        command = controller.step(reading, 0.001)
        status = command.status
        modes.append(status.mode)
        phases.append(status.phase)
        assert np.all(np.isfinite(command.requested))
        if start <= tick < end:
            assert "nan:joint_positions" in status.faults
        if status.mode == "safe":
            assert not status.impact
            # Joint PD to the pose held on entry (the last valid encoders), nothing else.
            kp = np.array([j.kp for j in description.joints])
            kd = np.array([j.kd for j in description.joints])
            hold = readings[start - 1].joint_positions
            expected = kp * (hold - hold) - kd * reading.joint_velocities
            if start <= tick < end:
                assert np.allclose(command.requested, expected, rtol=0, atol=1e-9)
    # Each timer to within a tick (the time stamps are sums of floats).
    entered = modes.index("safe")
    assert abs(entered - (start + round(faults.hold_time / 0.001))) <= 1
    left = modes.index("resuming", entered)
    assert abs(left - (end + round(faults.recover_time / 0.001))) <= 1
    assert abs(modes.index("normal", left) - (left + round(faults.resume_time / 0.001))) <= 1
    # The phase is frozen in safe state and runs on from there.
    assert len(set(phases[entered:left])) == 1
    assert phases[left + 1] > phases[left - 1]


@pytest.mark.parametrize(
    "config",
    [
        None,
        # The phase lock's hold in the safe state and its bias through the faults (gain 5: the
        # clock moves enough that a missed hold would show).
        pytest.param(ControllerConfig(phase_lock=True, phase_lock_gain=5.0), marks=pytest.mark.slow),
        # The foot placement (its COM velocity filter, IK warm start) and the posture trim
        # (its COP sums, which read the cleaned load cells) through the faults and the safe state.
        pytest.param(
            ControllerConfig(foot_placement=True, placement_gain=1.0, posture_trim=True),
            marks=pytest.mark.slow,
        ),
    ],
    ids=["default", "phase lock", "placement + trim"],
)
def test_compiled_and_reference_agree_through_faults_and_the_safe_state(config):
    readings = _recorded("hardware")
    reference, compiled = _controllers(config)
    for controller in (reference, compiled):
        controller.reset(readings[0].time)
    rng = np.random.default_rng(5)
    names = list(FAULTS)
    injected = set()
    for tick, reading in enumerate(readings):
        if 200 <= tick < 1400 and rng.random() < 0.3:
            reading = reading.copy()
            name = names[rng.integers(len(names))]
            FAULTS[name].corrupt(reading, readings[tick - 1], rng)
            injected.add(name)
        a, b = reference.step(reading, 0.001), compiled.step(reading, 0.001)
        assert np.array_equal(a.torques, b.torques), tick
        assert np.array_equal(a.requested, b.requested), tick
        assert a.status.faults == b.status.faults and a.status.mode == b.status.mode, tick
        assert a.status.steps == b.status.steps and a.status.phase == b.status.phase, tick
    assert injected == set(FAULTS)  # every kind, so every flag rule is compared


@pytest.mark.parametrize(("ticks", "seed"), [(5_000, 0), pytest.param(100_000, 1, marks=pytest.mark.slow)])
def test_seeded_fuzz_never_crashes_and_flags_every_injected_fault(ticks, seed):
    """5·10³ ticks (10⁵ in the slow run) over recorded walks of both profiles, a random fault of
    a random kind on 30 % of them, and bursts of one kind long enough for the safe state
    (``benchmarks/fault_fuzz.py`` runs 10⁶)."""
    description, _ = _model()
    limits = np.array([j.torque_limit for j in description.joints])
    _, compiled = _controllers()
    report = fuzz(compiled, limits, [_recorded("ideal"), _recorded("hardware")], ticks=ticks, seed=seed)
    assert report.exceptions == 0
    assert report.non_finite_requested == 0 and report.out_of_limits == 0
    assert report.injected > 0.2 * ticks
    assert report.missed == 0, report.missed_examples[:5]
    # Bursts of faults reached the safe state, and the controller came back.
    assert report.modes.get("safe", 0) > 0 and report.modes.get("resuming", 0) > 0


@pytest.mark.parametrize(
    "kind",
    [k if k == "cells_4999" else pytest.param(k, marks=pytest.mark.slow) for k in FAULTS],
)
def test_a_walk_with_one_corrupted_reading_still_walks(kind):
    description, gait = _model()
    fault = FAULTS[kind]
    previous = {}
    tick_at = 850  # late in the first step

    def inject(tick: int, reading: SensorReading) -> None:
        if tick == tick_at:
            fault.corrupt(reading, previous["reading"], np.random.default_rng(0))
        previous["reading"] = reading.copy()

    realisation = sample_gap(load_reality_gap("ideal"), 0)
    clean = simulate_walk(description, gait, ControllerConfig(), realisation, WalkSettings(steps=3))
    walk = simulate_walk(
        description, gait, ControllerConfig(), realisation, WalkSettings(steps=3), inject=inject
    )
    assert not clean.fell and clean.steps_walked == 3
    assert not walk.fell and walk.steps_walked == 3, walk.fall_reason
    assert walk.faults >= 1


def test_singular_cop_map_gives_no_torque_instead_of_a_crash():
    """A stance force along the Henke axis with the Henke encoder at 0: the COP is undetermined."""
    description, _ = _model()
    cop = CopFilter.from_description(description, "right")
    force = 500.0 * cop._axis_henke / np.linalg.norm(cop._axis_henke)
    force = force if force[2] > 0 else -force
    result = cop.filter(10.0, 5.0, force, 0.0)
    assert (result.torque_sagittal, result.torque_henke, result.saturated) == (0.0, 0.0, True)


def test_fault_config_is_validated():
    with pytest.raises(ConfigError, match="faults.hold_time"):
        FaultConfig(hold_time=-1.0)
    with pytest.raises(ConfigError, match="faults.quat_norm_range"):
        FaultConfig(quat_norm_range=(1.0, 1.1))
    description, _ = _model()
    monitor = FaultMonitor(description)
    assert monitor.mode == "normal"


@EACH_IMPLEMENTATION
def test_a_sensor_clock_that_jumps_for_good_is_re_anchored(implementation):
    """The time stamps jump by +10 s and stay there: two flagged ticks, then the controller's
    clock runs on continuously (no safe state, the phase does not jump)."""
    readings = _recorded("ideal")
    description, gait = _model()
    controller = IMPLEMENTATIONS[implementation](gait, description, None)
    controller.reset(readings[0].time)
    phases = []
    for tick, reading in enumerate(readings[:600]):
        if tick >= 300:
            reading = reading.copy()
            reading.buffer[0] += 10.0
        command = controller.step(reading, 0.001)
        phases.append(command.status.phase)
        assert command.status.mode == "normal"
        assert bool(command.status.faults) == (tick in (300, 301)), (tick, command.status.faults)
    steps = np.diff(phases)
    assert np.allclose(steps, steps[0], rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    ("value", "implementation"),
    [
        (value, implementation)
        if math.isnan(value) and implementation == "compiled"  # the fast run's one
        else pytest.param(value, implementation, marks=pytest.mark.slow)
        for value in (math.nan, math.inf, 1e9)
        for implementation in IMPLEMENTATIONS
    ],
)
def test_a_bad_time_stamp_just_after_an_impact_swaps_no_leg(value, implementation):
    """Found by the fuzz on 5c372e5: time NaN right after an impact gave two phantom leg swaps,
    and one stamp at +inf or +1e9 s froze the phase for good."""
    readings = _recorded("ideal")
    # The clean step counts from the compiled controller (bit-equal to the reference on clean
    # walks: tests/test_compiled_controller.py).
    description, gait = _model()
    clean_controller = CompiledController(gait, description, None)
    clean_controller.reset(readings[0].time)
    clean = [clean_controller.step(reading, 0.001).status.steps for reading in readings]
    first = clean.index(1)
    controller = IMPLEMENTATIONS[implementation](gait, description, None)
    controller.reset(readings[0].time)
    steps = []
    for tick, reading in enumerate(readings):
        if tick == first + 1:
            reading = reading.copy()
            reading.buffer[0] = value
        steps.append(controller.step(reading, 0.001).status.steps)
    assert steps == clean
