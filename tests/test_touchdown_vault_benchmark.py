"""benchmarks/touchdown_vault.py: its inputs are checked before any walk; an unpushed walk gets
onto every new foot, and a walk pushed hard backwards stalls behind a heel before it falls; a
failed hand-over of support is told from a clean one by the load cells."""

from __future__ import annotations

import math

import numpy as np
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
        (["--variant", "a=on/off", "--gait", "no_such_gait.json"], "--gait"),
    ],
)
def test_bad_arguments_are_refused_before_any_walk(benchmark, argv, field, capsys):
    with pytest.raises(SystemExit) as raised:
        benchmark.main(argv)
    assert field in capsys.readouterr().err + str(raised.value)


def _touchdowns(old_foot_load_time: float) -> dict:
    """A 1 kHz log: touchdowns at 1.0 s (left lands) and 2.0 s (right lands); after each, the
    foot that was standing keeps the whole 1200 N for ``old_foot_load_time`` [s], then the new
    one does (4 cells of 300 N)."""
    time = np.arange(0.0, 3.0, 0.001)
    stance = np.where(time < 1.0, 0, np.where(time < 2.0, 1, 0))
    impact = np.zeros(time.size, dtype=bool)
    impact[[1000, 2000]] = True
    cells = {side: np.zeros((time.size, 4, 3)) for side in ("left", "right")}
    for k, t in enumerate(time):
        new = "left" if stance[k] == 1 else "right"
        old = "right" if new == "left" else "left"
        since = t - (2.0 if t >= 2.0 else 1.0 if t >= 1.0 else -1.0)
        carrier = old if 0.0 <= since < old_foot_load_time else new
        cells[carrier][k, :, 2] = 300.0
    return {"time": time, "stance": stance, "impact": impact} | {
        f"load_cells_{side}": value for side, value in cells.items()
    }


def test_a_failed_hand_over_is_the_old_foot_carrying_the_body_after_the_impact(benchmark):
    # Unloaded within 5 ms (the unpushed walk's impacts): handed over.
    assert benchmark.failed_handovers(_touchdowns(0.005), after=0.0) == []
    # Still carrying 20 ms into the window: a failed hand-over at both touchdowns.
    assert benchmark.failed_handovers(_touchdowns(0.05), after=0.0) == [1.0, 2.0]
    # Only the touchdowns after the push count.
    assert benchmark.failed_handovers(_touchdowns(0.05), after=1.5) == [2.0]
    # 30 ms of carrying ends inside the window after 10 ms of it: not long enough.
    assert benchmark.failed_handovers(_touchdowns(0.03), after=0.0) == []


@pytest.mark.slow
def test_the_unpushed_walk_vaults_and_a_hard_backward_push_stalls(benchmark):
    from exostab.sim.push import Push

    unpushed = benchmark._walk(("none", None, "a=on/off", "ideal", 0, 4, "paper"))
    assert not unpushed["fell"]
    assert len(unpushed["touchdowns"]) >= 3
    assert all(margin > 0.0 for _, margin in unpushed["touchdowns"])
    # 38 N·s backwards late in a right stance (τ ≈ 0.8): the ankle controller falls a step later.
    push = Push(peak_force=300.0, direction=math.pi, start=4.77, duration=0.2)
    pushed = benchmark._walk(("backward", push, "a=on/off", "ideal", 0, 10, "paper"))
    assert pushed["fell"] and pushed["stalled"]
    assert all(time > push.start for time, _ in pushed["touchdowns"])
