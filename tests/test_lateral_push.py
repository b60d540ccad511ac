"""Pushes while walking (issue 11, part 4): planning, the half-fall impulse, a tiny run."""

from __future__ import annotations

import math

import pytest

from exostab.experiments.lateral_push import (
    DIRECTIONS,
    FALL_KINDS,
    PushTrial,
    fall_kind,
    half_fall_impulse,
    half_fall_intervals,
    half_fall_logistic,
    plan_pushes,
    run_push_trials,
    summarize_trials,
)


def _trial(impulse: float, fell: bool) -> PushTrial:
    return PushTrial("left", "ankle only", impulse, 3.0, 3 if fell else 10, fell)


def test_half_fall_impulse():
    assert half_fall_impulse([_trial(1, False), _trial(2, False), _trial(3, True), _trial(4, True)]) == 2.5
    # One survival among the falls and one fall among the survivals: the first best split.
    assert half_fall_impulse([_trial(1, False), _trial(2, True), _trial(3, False), _trial(4, True)]) == 1.5
    assert math.isinf(half_fall_impulse([_trial(1, False), _trial(5, False)]))
    assert half_fall_impulse([_trial(0.5, True)]) == 0.5


def test_half_fall_intervals_bracket_the_estimate_and_pair_the_variants():
    pushes = [float(k) for k in range(1, 25)]
    ankle = [_trial(impulse, impulse > 10.0) for impulse in pushes]
    # Survives up to 20 N·s on the same pushes; one survival above its threshold (noise).
    hips = [_trial(impulse, impulse > 20.0 and impulse != 22.0) for impulse in pushes]
    intervals = half_fall_intervals({"ankle": ankle, "hips": hips}, "ankle", resamples=300)
    assert intervals["ankle"].ratio == (1.0, 1.0)
    low, high = intervals["hips"].impulse
    assert low <= half_fall_impulse(hips) <= high
    assert intervals["hips"].ratio[0] > 1.0  # every resample: the hips hold more
    assert intervals == half_fall_intervals({"ankle": ankle, "hips": hips}, "ankle", resamples=300)
    with pytest.raises(ValueError, match="same pushes"):
        half_fall_intervals({"ankle": ankle, "hips": hips[:-1]}, "ankle")


def test_logistic_half_fall_is_the_boundary_of_separable_outcomes_and_smooth_otherwise():
    separable = [_trial(float(k), k > 10) for k in range(1, 21)]
    assert 10.0 < half_fall_logistic(separable) < 11.0
    # One survival above the boundary moves the 50 % point up a little, not to the next gap.
    noisy = [_trial(float(k), k > 10 and k != 13) for k in range(1, 21)]
    assert half_fall_logistic(separable) < half_fall_logistic(noisy) < 13.0
    assert math.isinf(half_fall_logistic([_trial(1, False), _trial(5, False)]))
    assert math.isinf(half_fall_logistic([_trial(1, True), _trial(5, False)]))  # falls likelier below
    assert half_fall_logistic([_trial(2, True), _trial(5, True)]) == 2.0


def test_pushes_are_seeded_and_point_where_named():
    a, b = plan_pushes("left", 5, 300.0, 0), plan_pushes("left", 5, 300.0, 0)
    assert a == b and a != plan_pushes("left", 5, 300.0, 1)
    for push in a:
        assert 0 <= push.peak_force <= 300 and 2 <= push.start <= 6
        assert push.force_at(push.start + push.duration / 2)[1] > 0  # +y: to the robot's left
    assert set(DIRECTIONS) == {"left", "right", "forward", "backward"}


@pytest.mark.slow  # two pushed 3-step walks, the hip variant with foot placement
def test_a_tiny_run_walks_both_variants_on_the_same_push():
    trials = run_push_trials(1, max_peak=10.0, steps=3, directions=("left",), workers=1)
    assert [t.variant for t in trials] == ["ankle only", "ankle + hips"]
    assert trials[0].impulse == trials[1].impulse and not any(t.fell for t in trials)
    rows = summarize_trials(trials)
    assert [r["survival"] for r in rows] == [1.0, 1.0]


@pytest.mark.slow  # 16 pushed 6-step walks, half of them with the compiled foot placement
def test_the_experiment_reports_the_logistic_ratio_with_its_interval(tmp_path):
    from exostab.experiments.catalog import ExperimentContext, lateral_push
    from exostab.model.description import load_description

    outcome = lateral_push(ExperimentContext(load_description(), tmp_path, quick=True, workers=2))
    intervals = outcome.metrics["logistic_ratio_intervals"]
    assert set(intervals) == set(DIRECTIONS) == set(outcome.metrics["logistic_ratios"])
    for direction, (low, high) in intervals.items():
        ratio = outcome.metrics["logistic_ratios"][direction]
        assert low <= high and (math.isinf(ratio) or low <= ratio <= high or ratio == 1.0), direction
    assert "logistic 50 % point" in outcome.result


def test_fall_kinds_name_how_a_walk_fell():
    assert fall_kind("") == ""
    assert fall_kind("pelvis tilted over 35 deg, sagittal plane (roll +2, pitch -35 deg)") == "sagittal"
    assert fall_kind("pelvis tilted over 35 deg, frontal plane (roll +31, pitch -17 deg)") == "frontal"
    assert fall_kind("LeftTibiaLink touched the ground") == "contact"
    assert fall_kind("pelvis below 0.60 m") == "low"
    assert fall_kind("stopped short of its steps") == "short"
    assert fall_kind("simulation diverged (non-finite state)") == "other"
    assert set(FALL_KINDS) >= {"sagittal", "frontal", "contact", "low", "short"}
