"""The single-support stand, the push test (Fig. 9) and the tilting platform (Fig. 10-11):
metric functions on synthetic data, then each rig on a short horizon."""

import math

import mujoco
import numpy as np
import pytest

from exostab.control.pose_hold import PoseHoldConfig
from exostab.experiments.push_recovery import (
    PushTrial,
    detect_lift_off,
    run_push_test,
    sample_pushes,
    summarize_trials,
)
from exostab.experiments.single_support import build_stand_model, run_single_support
from exostab.experiments.tilting_platform import PlatformProfile, run_tilting_platform, tilt_metrics
from exostab.model.description import load_description
from exostab.sim.push import Push

# ------------------------------------------------------------------ lift-off on synthetic traces


def _trace(heel_dip=None, toe_dip=None, tilt=None, n=1000, dt=0.001):
    """Flat foot with 300 N per cell; optional dips (start, stop) [s] of a pair to 0 N and a
    foot pitch ramp (start, degrees)."""
    time = np.arange(n) * dt
    cells = np.zeros((n, 4, 3))
    cells[:, :, 2] = 300.0
    for dip, pair in ((heel_dip, slice(2, 4)), (toe_dip, slice(0, 2))):
        if dip is not None:
            inside = (time >= dip[0]) & (time < dip[1])
            cells[inside, pair, 2] = 0.0
    angles = np.zeros((n, 2))
    if tilt is not None:
        angles[:, 1] = np.where(time >= tilt[0], math.radians(tilt[1]) * (time - tilt[0]) / 0.1, 0.0)
    return time, cells, angles


def test_heel_lift_detected_at_its_start():
    time, cells, angles = _trace(heel_dip=(0.5, 0.52))
    lift = detect_lift_off(time, cells, angles, start_time=0.2)
    assert lift.lifted and lift.edge == "heel"
    assert lift.time == pytest.approx(0.5)
    assert lift.heel_min == 0.0 and lift.toe_min == 600.0


def test_dip_shorter_than_min_duration_is_not_lift_off():
    time, cells, angles = _trace(toe_dip=(0.5, 0.503))
    assert not detect_lift_off(time, cells, angles, start_time=0.2, min_duration=0.005).lifted
    assert detect_lift_off(time, cells, angles, start_time=0.2, min_duration=0.003).edge == "toe"


def test_dip_before_the_start_is_ignored():
    time, cells, angles = _trace(heel_dip=(0.1, 0.2))
    lift = detect_lift_off(time, cells, angles, start_time=0.3)
    assert not lift.lifted and lift.edge == "" and math.isnan(lift.time)


def test_foot_tilt_alone_counts():
    time, cells, angles = _trace(tilt=(0.6, 2.0))
    lift = detect_lift_off(time, cells, angles, start_time=0.2, tilt_threshold=math.radians(1.0))
    assert lift.lifted and lift.edge == "tilt"
    assert lift.time == pytest.approx(0.65, abs=2e-3)


def test_lift_off_rejects_bad_shapes():
    time, cells, angles = _trace()
    with pytest.raises(ValueError, match="corner_forces"):
        detect_lift_off(time, cells[:, :3], angles, 0.0)


def test_summary_bounds_impulses():
    def trial(force, lifted, fell=False):
        lift = detect_lift_off(*_trace(heel_dip=(0.5, 0.6) if lifted else None), start_time=0.0)
        return PushTrial("pd", "forward", Push(peak_force=force, duration=0.2), lift, fell, math.nan)

    (summary,) = summarize_trials(
        [trial(100, False), trial(150, False), trial(200, True, True), trial(250, True)]
    )
    assert summary.largest_impulse_without_lift_off == pytest.approx(
        Push(peak_force=150, duration=0.2).impulse
    )
    assert summary.smallest_impulse_with_lift_off == pytest.approx(Push(peak_force=200, duration=0.2).impulse)
    assert summary.lift_off_fraction == 0.5 and summary.fall_fraction == 0.25
    assert summary.lift_off_when_standing == pytest.approx(1 / 3)


def test_pushes_are_seeded():
    assert sample_pushes(3, 4) == sample_pushes(3, 4)
    assert sample_pushes(3, 4) != sample_pushes(4, 4)
    directions = [name for name, _ in sample_pushes(0, 2)]
    assert directions == ["forward", "forward", "backward", "backward"]


# ------------------------------------------------------------------ tilt metrics and profile


def test_tilt_metrics_of_a_scaled_pelvis():
    time = np.linspace(0.0, 10.0, 2001)
    platform = np.where(time > 2.0, 0.1 * np.sin(time - 2.0), 0.0)
    metrics = tilt_metrics(time, 0.01 + 0.2 * platform, platform, platform, start=2.0)
    assert metrics.pelvis_ratio == pytest.approx(0.2, rel=1e-6)
    assert metrics.pelvis_rms_ratio == pytest.approx(0.2, rel=1e-6)
    assert metrics.foot_to_platform_max == pytest.approx(0.0, abs=1e-15)
    with pytest.raises(ValueError, match="platform_pitch"):
        tilt_metrics(time, platform, platform, np.zeros_like(time), start=2.0)


def test_platform_profile_starts_and_ends_at_rest_and_rate_is_the_derivative():
    profile = PlatformProfile(amplitude=math.radians(5.0), period=2.0, cycles=2, start=1.0)
    assert profile(0.5) == (0.0, 0.0) and profile(profile.end + 0.1) == (0.0, 0.0)
    times = np.linspace(1.0, profile.end, 4001)
    angles = np.array([profile(t)[0] for t in times])
    rates = np.array([profile(t)[1] for t in times])
    assert np.abs(angles).max() == pytest.approx(profile.amplitude, rel=1e-3)
    assert np.allclose(np.gradient(angles, times), rates, atol=2e-3 * profile.peak_rate)
    assert abs(angles[0]) < 1e-12 and abs(angles[-1]) < 1e-9


# ------------------------------------------------------------------ the rigs, short horizons


@pytest.fixture(scope="module")
def loaded(description, balance_pose):
    return description, balance_pose


def test_stand_model_with_platform_compiles_and_steps_under_noise():
    description = load_description("atalante_loaded")
    model = build_stand_model(description, platform=True)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for _ in range(100):
        data.ctrl[:] = rng.normal(scale=5.0, size=model.nu)
        mujoco.mj_step(model, data)
    assert np.all(np.isfinite(data.qpos))
    assert model.joint("platform_pitch").id >= 0


@pytest.mark.parametrize("cop_filter", [pytest.param(False, marks=pytest.mark.slow), True])
def test_pose_is_held_on_the_stand(loaded, cop_filter):
    description, pose = loaded
    run = run_single_support(description, pose, PoseHoldConfig(cop_filter=cop_filter), duration=1.0)
    assert not run.fell
    settled = run.time > 0.2
    # Quiet standing on one foot: the sole is flat and loaded on all four cells.
    assert np.ptp(run.foot_rpy[settled, 1]) < math.radians(0.2)
    assert run.corner_forces[settled, :, 2].min() > 50.0
    assert run.corner_forces[settled, :, 2].sum(axis=1).mean() == pytest.approx(
        float(sum(b.inertial.mass for b in description.bodies)) * 9.81, rel=0.02
    )


@pytest.mark.slow  # 4 pushed trials and 2 example runs on the stand
def test_push_test_runs_and_filter_keeps_a_moderate_push_flat(loaded):
    description, pose = loaded
    result = run_push_test(description, pose, seed=0, count=1, example_peak_force=180.0)
    assert len(result.trials) == 4 and len(result.summaries) == 4
    assert set(result.example_runs) == {"pd", "cop_filter"}
    lifts = {
        mode: detect_lift_off(run.time, run.corner_forces, run.foot_rpy[:, :2], result.example_push.start)
        for mode, run in result.example_runs.items()
    }
    # 180 N forward for 0.2 s: the PD ankle rolls the foot onto its heel on the rebound; the
    # filter keeps all four cells loaded.
    assert lifts["pd"].lifted
    assert not lifts["cop_filter"].lifted


@pytest.mark.slow  # a platform cycle in each of two modes
def test_tilting_platform_pelvis_loop_keeps_the_pelvis_level(loaded):
    description, pose = loaded
    profile = PlatformProfile(amplitude=math.radians(3.0), period=1.5, cycles=1, start=0.5)
    runs = run_tilting_platform(description, pose, profile)
    loop = runs["pelvis_loop"]
    assert not loop.run.fell
    assert loop.metrics.pelvis_ratio < 0.4
    assert loop.metrics.foot_to_platform_max < math.radians(0.3)
    # Without the loop the robot turns with the platform (and topples): much larger deviation.
    assert runs["joint"].metrics.pelvis_ratio > 2 * loop.metrics.pelvis_ratio
