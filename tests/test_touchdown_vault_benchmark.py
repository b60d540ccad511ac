"""benchmarks/touchdown_vault.py: its inputs are checked before any walk; an unpushed walk gets
onto every new foot, and a walk pushed hard backwards stalls behind a heel before it falls."""

from __future__ import annotations

import math

import pytest

BENCHMARK = "touchdown_vault"
"""benchmarks/touchdown_vault.py, imported by the ``benchmark`` fixture (conftest.py)."""


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["--pushes", "4"], "--variant"),
        (["--variant", "a=on/off", "--directions", "up"], "--directions"),
        (["--variant", "a=on/off", "--pushes", "0"], "--pushes"),
        (["--variant", "a=on/nonsense"], "nonsense"),
    ],
)
def test_bad_arguments_are_refused_before_any_walk(benchmark, argv, field, capsys):
    with pytest.raises(SystemExit) as raised:
        benchmark.main(argv)
    assert field in capsys.readouterr().err + str(raised.value)


@pytest.mark.slow
def test_the_unpushed_walk_vaults_and_a_hard_backward_push_stalls(benchmark):
    from exostab.sim.push import Push

    unpushed = benchmark._walk(("none", None, "a=on/off", "ideal", 0, 4))
    assert not unpushed["fell"]
    assert len(unpushed["touchdowns"]) >= 3
    assert all(margin > 0.0 for _, margin in unpushed["touchdowns"])
    # 38 N·s backwards late in a right stance (τ ≈ 0.8): the ankle controller falls a step later.
    push = Push(peak_force=300.0, direction=math.pi, start=4.77, duration=0.2)
    pushed = benchmark._walk(("backward", push, "a=on/off", "ideal", 0, 10))
    assert pushed["fell"] and pushed["stalled"]
    assert all(time > push.start for time, _ in pushed["touchdowns"])
