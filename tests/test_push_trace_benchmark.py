"""benchmarks/push_trace.py: its inputs are checked before any walk, and the gait margins it
prints are the paper gait's COM against the COP window."""

from __future__ import annotations

import math

import pytest

BENCHMARK = "push_trace"
"""benchmarks/push_trace.py, imported by the ``benchmark`` fixture (conftest.py)."""

GOOD = ["--direction", "backward", "--start", "4.07", "--peak", "275", "--variant", "a=on/off"]


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"--direction": "up"}, "--direction"),
        ({"--peak": "-5"}, "--peak"),
        ({"--start": "soon"}, "--start"),
        ({"--peak": "nan"}, "--peak"),
        ({"--window": "5:4"}, "--window"),
        ({"--every": "0"}, "--every"),
        ({"--variant": "a=on/nonsense"}, "nonsense"),
        ({"--gait": "no_such_gait.json"}, "--gait"),
    ],
)
def test_bad_arguments_are_refused_before_any_walk(benchmark, change, field, capsys):
    argv = list(GOOD)
    for flag, value in change.items():
        if flag in argv:
            argv[argv.index(flag) + 1] = value
        else:
            argv += [flag, value]
    with pytest.raises(SystemExit) as raised:
        benchmark.main(argv)
    assert field in capsys.readouterr().err + str(raised.value)


def test_gait_margins_put_the_paper_gait_com_behind_the_window_at_touchdown(benchmark):
    margins = benchmark.gait_margins(samples=11)
    assert margins["heel"] < 0.0 < margins["toe"]
    assert margins["heel"] == pytest.approx(-margins["toe"])
    assert margins["lambda"] == pytest.approx(math.sqrt(9.81 / margins["z0"]), rel=1e-3)
    first, middle = margins["rows"][0], margins["rows"][5]
    # The gait vaults over the heel: the COM starts each step behind the COP window's rear edge,
    # along the sole's own axis and along the walking direction.
    assert first["x_in_sole"] < margins["heel"] and first["x"] < margins["heel"]
    assert middle["x_in_sole"] > margins["heel"]
    # The stance ankle alone can absorb less backwards at touchdown than at mid-step, where the
    # capture point has moved forward over the sole.
    assert 0.0 < first["backward_impulse"] < middle["backward_impulse"]
    for row in margins["rows"]:
        # The capture point's distance to an edge, times λ and the mass, over cos(toe-out).
        scale = margins["mass"] * margins["lambda"] / math.cos(margins["toe_out"])
        assert row["backward_impulse"] == pytest.approx(scale * (row["xi_in_sole"] - margins["heel"]))
        assert row["forward_impulse"] == pytest.approx(scale * (margins["toe"] - row["xi_in_sole"]))


def test_gait_margins_are_those_of_the_gait_named(benchmark):
    paper, default = benchmark.gait_margins(samples=3), benchmark.gait_margins(samples=3, gait_name="default")
    assert [row["x"] for row in paper["rows"]] != pytest.approx([row["x"] for row in default["rows"]])
