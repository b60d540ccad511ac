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
        ([*GOOD, "--timing-gain", "-1"], "--timing-gain"),
    ],
)
def test_bad_arguments_are_refused_before_any_walk(benchmark, argv, field, capsys):
    with pytest.raises(SystemExit):
        benchmark.main(argv)
    assert field in capsys.readouterr().err


class _Placement:
    gain = 0.1


@pytest.mark.parametrize(("placement", "phase_lock"), [(None, None), (None, object()), (_Placement(), None)])
def test_a_controller_without_what_a_probe_patches_is_refused(benchmark, placement, phase_lock):
    class Controller:
        pass

    controller = Controller()
    controller.placement, controller.phase_lock = placement, phase_lock
    with pytest.raises(SystemExit, match="--variant"):
        benchmark.lateral_timing(controller, 10.0)
    if placement is None:
        with pytest.raises(SystemExit, match="foot_placement"):
            benchmark.hold_landing_offset(controller)
