"""The compiled controller (numba kernel) against the readable reference controller.

The reference (:class:`AnkleCompensationController`) is the specification: the kernel must give
the same torques (to 1e-9 N·m; in practice bit-equal) and the same status on recorded walks of
both profiles (impacts and the swing/stance blends included) and on random readings, faults
included; a closed-loop walk with either must be the same walk; and the loop's hot path must
not allocate per tick.
"""

from __future__ import annotations

import functools
import math
import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from walk_recordings import recorded_readings, shipped_model

from exostab.control.compiled import CompiledController, make_controller
from exostab.control.controller import AnkleCompensationController, ControllerConfig
from exostab.control.hip_regulator import every_walking_component
from exostab.control.sensors import SensorLayout, SensorReading
from exostab.errors import ConfigError
from exostab.sim.closed_loop import run_closed_loop
from exostab.sim.ground_contact import GroundContactCheck
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import WalkSettings, simulate_walk, walk_rig

# "Every hip component": but the standing calibration's two, which need a still stand before the
# walk (tests/test_standing_calibration.py replays them).
CONFIGS = {
    "ankle on": ("on", "off"),
    "ankle off": ("off", "off"),
    "pelvis loop only": ("pelvis_loop", "off"),
    "swing IK + COP filter": ("swing_foot_ik,cop_filter", "off"),
    "ankle on + hip regulator": ("on", "on"),
    "ankle on + feedforward": ("on", "feedforward"),
    "ankle on + swing reach": ("on", "swing_reach"),
    "ankle on + phase lock": ("on", "phase_lock"),
    "ankle on + heading": ("on", "heading"),
    "ankle on + foot placement": ("on", "foot_placement"),
    "ankle on + foot placement, kinematic COM velocity": (
        "on",
        "foot_placement",
        {"com_velocity": "kinematic"},
    ),
    "ankle on + posture trim": ("on", "posture_trim"),
    "ankle on + swing level": ("on", "swing_level"),
    "every hip component": ("on", every_walking_component()),
    "every hip component but the placement": ("on", every_walking_component("foot_placement")),
    "every hip component but the COM estimate's users": (
        "on",
        every_walking_component("foot_placement", "phase_lock"),
    ),
}
# The kernel is compiled without the foot placement's code for a controller without it, and
# without the COM estimate's (the phase lock's and the placement's) for a controller with
# neither; each other specialisation compiles on first use (≈ 20 s in a fresh clone): the fast
# run leaves them to the slow run.
WITH_COM = tuple(
    label for label, (_, hips, *_) in CONFIGS.items() if "foot_placement" in hips or "phase_lock" in hips
)


FAST_ROWS = (("hardware", "ankle on"), ("hardware", "every hip component but the COM estimate's users"))


def _model():
    return shipped_model()


def _config(label: str) -> ControllerConfig:
    ankle, hips, *overrides = CONFIGS[label]
    return ControllerConfig.from_components(ankle, hips, **(overrides[0] if overrides else {}))


def _recorded(profile: str) -> tuple[SensorReading, ...]:
    """The readings of a 2-step walk on ``profile``, seed 1."""
    return recorded_readings(profile, 1)


def _compare(reference, compiled, readings) -> tuple[float, int]:
    """(max |torque difference| [N·m], ticks whose status differs)."""
    worst, mismatches = 0.0, 0
    for reading in readings:
        a, b = reference.step(reading), compiled.step(reading)
        worst = max(worst, float(np.abs(a.torques - b.torques).max()))
        sa, sb = a.status, b.status
        fields = ("stance", "steps", "impact", "faults", "ik_converged", "ik_iterations", "cop_saturated")
        same = all(getattr(sa, f) == getattr(sb, f) for f in fields)
        same = same and (sa.phase == sb.phase or (math.isnan(sa.phase) and math.isnan(sb.phase)))
        same = same and np.array_equal(sa.desired_pelvis_rpy, sb.desired_pelvis_rpy)
        mismatches += not same
    return worst, mismatches


# The default run replays the full controller with and without the hips; the other
# combinations (each component alone or off) are slow.
@pytest.mark.parametrize(
    ("profile", "label"),
    [
        # Fast: the paper's controller, and with every hip component but the phase lock and the
        # placement at once, on the hardware walk (impacts, blends, flex, noise); every
        # (profile, configuration) pair in the slow run.
        (profile, label)
        if (profile, label) in FAST_ROWS
        else pytest.param(profile, label, marks=pytest.mark.slow)
        for profile in ("ideal", "hardware")
        for label in CONFIGS
    ],
)
def test_recorded_walks_give_the_reference_torques(profile, label):
    description, gait = _model()
    readings = _recorded(profile)
    config = _config(label)
    reference = AnkleCompensationController(gait, description, config)
    compiled = CompiledController(gait, description, config)
    worst, mismatches = _compare(reference, compiled, readings)
    assert worst <= 1e-9, f"{profile}, {label}: torques differ by {worst:.3g} N·m"
    assert mismatches == 0


@pytest.mark.slow
def test_foot_placement_at_its_clips_and_deadband_gives_the_reference_torques():
    # The deadbeat gain with tight clips (every tick clipped; then an inward clip of its own),
    # an along gain and band of their own, then a deadband and a trim gain that reaches its
    # limit within the walk (last): the branches the shipped gains rarely take.
    description, gait = _model()
    readings = _recorded("hardware")
    for overrides in (
        {"placement_gain": 1.0, "placement_max_offset": (0.02, 0.01)},
        {"placement_gain": 1.0, "placement_max_offset": (0.02, 0.03), "placement_max_inward": 0.005},
        {"placement_gain": 0.1, "placement_along_gain": 3.0, "placement_along_deadband": 0.005},
        {"placement_gain": 1.0, "placement_deadband": 0.01, "trim_gain": 5.0},
    ):
        config = ControllerConfig.from_components("on", "foot_placement,posture_trim", **overrides)
        reference = AnkleCompensationController(gait, description, config)
        compiled = CompiledController(gait, description, config)
        worst, mismatches = _compare(reference, compiled, readings)
        assert worst <= 1e-9 and mismatches == 0, overrides
        assert np.abs(reference.placement_offset).max() > 0.0
    # The last configuration's trim reached its limit (hardware: a heavier user, biased IMUs).
    assert max(abs(reference.trim.roll), abs(reference.trim.pitch)) == pytest.approx(config.trim_limit)


@pytest.mark.slow
def test_phase_lock_at_a_high_gain_gives_the_reference_torques():
    # Gain 5 and a band: the clock's shift and the velocity scaling are large and switch on and
    # off; with the reach and the feedforward, on the hardware walk (the COM estimate off the
    # model's by the flex and the mass error).
    description, gait = _model()
    config = ControllerConfig.from_components(
        "on", "phase_lock,swing_reach,feedforward", phase_lock_gain=5.0, phase_lock_deadband=0.05
    )
    reference = AnkleCompensationController(gait, description, config)
    compiled = CompiledController(gait, description, config)
    rates = []
    for reading in _recorded("hardware"):
        a, b = reference.step(reading), compiled.step(reading)
        assert np.array_equal(a.torques, b.torques)
        assert a.status.phase == b.status.phase
        rates.append(reference.phase_lock.rate)
    assert min(rates) < 0.99 and max(rates) > 1.01  # the clock did move both ways


def test_late_landings_give_the_reference_torques():
    # The recorded walks strike before τ = 1; their time stamps stretched by 1.3 put the strikes
    # at τ ≈ 1.3, so both controllers run the swing reach's extrapolation through late landings.
    description, gait = _model()
    config = ControllerConfig.from_components("on", "swing_reach")
    reference = AnkleCompensationController(gait, description, config)
    compiled = CompiledController(gait, description, config)
    stretched = []
    for reading in _recorded("hardware"):
        late = reading.copy()
        late.buffer[0] = 1.3 * reading.time
        stretched.append(late)
    trajectory = reference.trajectory
    worst, beyond, stopped = 0.0, 0, 0
    for reading in stretched:
        a, b = reference.step(reading, 0.0013), compiled.step(reading, 0.0013)
        worst = max(worst, float(np.abs(a.torques - b.torques).max()))
        assert a.status.phase == b.status.phase and a.status.impact == b.status.impact
        beyond += a.status.phase > 1.0
        stance = a.status.stance
        stopped += a.status.phase > 1.0 + trajectory.reach_time[stance] / trajectory.step_duration[stance]
    assert beyond > 100, "the replay never went past τ = 1"
    assert stopped > 100, "the replay never went past the reach's stop at the joint ranges"
    assert worst <= 1e-9, f"torques differ by {worst:.3g} N·m"


def test_recorded_walk_exercises_impacts_and_blends():
    # The comparison above means something only if the replay crosses impacts and blends.
    description, gait = _model()
    compiled = CompiledController(gait, description, ControllerConfig())
    impacts = 0
    for reading in _recorded("hardware"):
        impacts += compiled.step(reading).status.impact
    assert impacts == 2


@st.composite
def _readings(draw):
    """Ten consecutive readings around a recorded one, perturbed, some with faults."""
    base = draw(st.sampled_from(_recorded("ideal")[::97]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    scale = draw(st.sampled_from([0.0, 0.01, 0.2]))
    readings = []
    time = base.time
    for _ in range(10):
        reading = base.copy()
        buffer = reading.buffer
        time += draw(st.sampled_from([0.001, 0.001, 0.3]))
        buffer[0] = time
        buffer[1:] += scale * rng.standard_normal(buffer.size - 1) * np.abs(buffer[1:]).clip(0.1)
        fault = draw(st.sampled_from(["none", "none", "none", "nan", "spike", "dead_cell", "quat"]))
        if fault == "nan":
            buffer[draw(st.integers(1, buffer.size - 1))] = math.nan
        elif fault == "spike":
            buffer[draw(st.integers(1, buffer.size - 1))] = 1e4
        elif fault == "dead_cell":
            side = draw(st.sampled_from(["left", "right"]))
            reading.load_cells[side][:, 2] += 300.0
            reading.load_cells[side][draw(st.integers(0, 3))] = 0.0
        elif fault == "quat":
            reading.imus[draw(st.sampled_from(["pelvis_imu", "left_tibia_imu"]))].quat[:] = 0.1
        readings.append(reading)
    return readings


@functools.cache
def _pair(label: str) -> tuple[AnkleCompensationController, CompiledController]:
    """The reference and the compiled controller of ``label``, built once (a build with the
    foot placement or the posture trim takes ≈ 0.5 s); each example resets both."""
    description, gait = _model()
    config = _config(label)
    reference = AnkleCompensationController(gait, description, config)
    return reference, CompiledController(gait, description, config)


def _random_readings_give_the_reference_torques(readings, label):
    reference, compiled = _pair(label)
    reference.reset(readings[0].time - 0.5)
    compiled.reset(readings[0].time - 0.5)
    worst, mismatches = _compare(reference, compiled, readings)
    assert worst <= 1e-9
    assert mismatches == 0


@settings(max_examples=25, deadline=None)
@given(readings=_readings(), label=st.sampled_from([label for label in CONFIGS if label not in WITH_COM]))
def test_random_readings_give_the_reference_torques(readings, label):
    _random_readings_give_the_reference_torques(readings, label)


@pytest.mark.slow
@settings(max_examples=15, deadline=None)
@given(readings=_readings(), label=st.sampled_from(WITH_COM))
def test_random_readings_with_the_phase_lock_or_the_placement_give_the_reference_torques(readings, label):
    _random_readings_give_the_reference_torques(readings, label)


@pytest.mark.parametrize(
    ("profile", "hips", "overrides"),
    [
        ("ideal", "off", {}),
        pytest.param("hardware", "off", {}, marks=pytest.mark.slow),
        pytest.param("hardware", "phase_lock", {}, marks=pytest.mark.slow),
        pytest.param("hardware", "foot_placement,posture_trim", {}, marks=pytest.mark.slow),
        pytest.param(
            "hardware", "foot_placement,phase_lock", {"com_velocity": "kinematic"}, marks=pytest.mark.slow
        ),
    ],
)
def test_closed_loop_walk_is_the_reference_walk(profile, hips, overrides):
    description, gait = _model()
    walks = [
        simulate_walk(
            description,
            gait,
            ControllerConfig.from_components("on", hips, **overrides),
            sample_gap(load_reality_gap(profile), 2),
            WalkSettings(steps=2, log=True, compiled=compiled),
        )
        for compiled in (True, False)
    ]
    assert walks[0].steps_walked == walks[1].steps_walked == 2
    for key in ("torques", "qpos", "joint_positions", "load_cells_left"):
        assert np.array_equal(walks[0].log[key], walks[1].log[key]), key
    assert walks[0].pelvis_roll_rms == walks[1].pelvis_roll_rms


def test_every_configuration_is_compiled():
    description, gait = _model()
    kinematic = ControllerConfig.from_components("on", "foot_placement", com_velocity="kinematic")
    assert isinstance(make_controller(gait, description, kinematic), CompiledController)
    for hips in ("feedforward", "hip_roll,hip_pitch,foot_placement", "posture_trim"):
        config = ControllerConfig.from_components("on", hips)
        assert isinstance(make_controller(gait, description, config), CompiledController)
    assert isinstance(make_controller(gait, description, ControllerConfig()), CompiledController)
    assert isinstance(
        make_controller(gait, description, ControllerConfig(), compiled=False), AnkleCompensationController
    )


def test_reading_is_views_on_one_buffer():
    layout = SensorLayout(12, ("pelvis_imu", "left_tibia_imu"))
    reading = SensorReading.on_buffer(layout)
    reading.buffer[:] = np.arange(layout.size)
    assert reading.time == 0.0
    assert reading.joint_positions[0] == 1.0 and reading.joint_velocities[0] == 13.0
    assert reading.imus["left_tibia_imu"].quat[0] == layout.imu("left_tibia_imu")
    assert reading.load_cells["right"][3, 2] == layout.size - 1
    copy = reading.copy()
    reading.buffer[:] = 0.0
    assert copy.load_cells["right"][3, 2] == layout.size - 1
    with pytest.raises(ValueError, match="buffer"):
        SensorReading.on_buffer(layout, np.zeros(3))


def test_hot_path_does_not_allocate_per_tick():
    """The closed loop (sensor read in place, compiled tick, command delay, physics, capture)
    with a contact check: no memory kept per tick over 1000 ticks (hardware profile: noise,
    bias, quantisation, flex joints, delay)."""
    description, gait = _model()
    rig = walk_rig(description, gait, sample_gap(load_reality_gap("hardware"), 0))
    controller = CompiledController(gait, description, ControllerConfig())
    controller.reset(rig.data.time)
    ground = GroundContactCheck(rig.model, description)

    def control(reading):
        controller.tick(reading)
        return controller.torques

    def after_tick(_reading):
        ground.touching_body(rig.model, rig.data)
        return False

    run_closed_loop(rig, control, after_tick, 300)  # compile, bind, allocate the noise batch
    tracemalloc.start()
    try:
        before, _ = tracemalloc.get_traced_memory()
        run_closed_loop(rig, control, after_tick, 1000)
        after, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    # One array kept per tick would be >= 600 kB here, a float per tick 24 kB; a few one-off
    # blocks (a fault's cleaned reading, interpreter caches) are allowed.
    assert after - before < 8000, f"{after - before} bytes kept over 1000 ticks"
    # And nothing accumulates transiently either (a per-tick list of arrays would).
    assert peak - before < 400_000


def test_a_reading_of_another_layout_is_refused_in_one_line():

    description, gait = _model()
    compiled = CompiledController(gait, description, ControllerConfig())
    imus = tuple(imu.name for imu in description.imus)
    with pytest.raises(ConfigError, match="expected 12 joints"):
        compiled.tick(SensorReading.on_buffer(SensorLayout(11, imus)))
    with pytest.raises(ConfigError, match="no left_tibia_imu"):
        compiled.tick(SensorReading.on_buffer(SensorLayout(12, ("pelvis_imu", "right_tibia_imu"))))
