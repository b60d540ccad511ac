"""benchmarks/step_probes.py's inputs are checked before any walk starts, and each probe refuses
a controller it cannot patch."""

from __future__ import annotations

import pytest

BENCHMARK = "step_probes"
"""benchmarks/step_probes.py, imported by the ``benchmark`` fixture (conftest.py)."""

GOOD = ["--probe", "hold", "--variant", "a=on/foot_placement"]


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["--variant", "a=on/foot_placement"], "--probe"),
        (["--probe", "hold"], "--variant"),
        ([*GOOD, "--pushes", "0"], "--pushes"),
        ([*GOOD, "--directions", "up"], "--directions"),
        ([*GOOD, "--probe", "lateral_timing"], "--probe"),  # built in since (phase_lock_lateral_gain)
    ],
)
def test_bad_arguments_are_refused_before_any_walk(benchmark, argv, field, capsys):
    with pytest.raises(SystemExit):
        benchmark.main(argv)
    assert field in capsys.readouterr().err


def test_a_controller_without_what_a_probe_patches_is_refused(benchmark):
    class Controller:
        placement = None

    with pytest.raises(SystemExit, match="--variant: .*foot_placement"):
        benchmark.hold_landing_offset(Controller())
