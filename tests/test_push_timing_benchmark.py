"""benchmarks/push_timing.py: where a push falls in the step (no walks), and its inputs."""

from __future__ import annotations

import dataclasses
import math

import pytest

from exostab.experiments.lateral_push import PushTrial

BENCHMARK = "push_timing"
"""benchmarks/push_timing.py, imported by the ``benchmark`` fixture (conftest.py)."""

SCHEDULE = {
    "impact_times": [1.0, 2.0, 3.0],
    # 1 ms ticks; right stance before 1 s and from 2 s, left stance between.
    "time": [i / 1000 for i in range(3500)],
    "stance": ["right" if i < 1000 or i >= 2000 else "left" for i in range(3500)],
}


@pytest.mark.parametrize(
    ("direction", "start", "t_r", "towards"),
    [
        ("left", 1.2, 0.7, "stance"),  # left stance: a push to the left is over the stance foot
        ("right", 1.2, 0.7, "swing"),
        ("left", 2.7, 0.2, "swing"),
        ("forward", 0.0, 0.9, ""),
    ],
)
def test_a_push_is_placed_by_its_midpoint(benchmark, direction, start, t_r, towards):
    trial = PushTrial(direction, "v", 10.0, start, 10, False)
    placed_t_r, side = benchmark.place(trial, SCHEDULE, duration=0.2)
    assert placed_t_r == pytest.approx(t_r)
    assert side == towards


def test_a_push_after_the_last_impact_has_no_time_to_landing(benchmark):
    placed_t_r, _ = benchmark.place(PushTrial("left", "v", 1.0, 3.2, 10, False), SCHEDULE, duration=0.2)
    assert math.isnan(placed_t_r)


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        ([], "--variant"),
        (["--variant", "a=on/off", "--max-peak", "0"], "--max-peak"),
        (["--variant", "a=on/off", "--directions", "up"], "--directions"),
    ],
)
def test_bad_arguments_are_refused_before_any_walk(benchmark, argv, field, capsys):
    with pytest.raises(SystemExit):
        benchmark.main(argv)
    assert field in capsys.readouterr().err


def test_a_group_where_no_walk_fell_reads_beyond_its_largest_push(benchmark):
    trials = [PushTrial("left", "v", impulse, 3.0, 10, False) for impulse in (5.0, 10.0, 20.0, 40.0)]
    half = benchmark._logistic(trials)
    assert math.isinf(half)
    assert benchmark._cell(half, 20.0, 1.5, trials).startswith("> 40.0 (× > 2.00")
    assert math.isnan(benchmark._logistic(trials[:3]))  # too few pushes
    assert math.isnan(benchmark._logistic([dataclasses.replace(t, fell=True) for t in trials]))
