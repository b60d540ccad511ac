"""benchmarks/hip_strategy.py: bad arguments are refused before any walk; the torso is the
description's, and an added stance-hip torque moves the ground force as the measurement says
(its sign, its size against a torso on a fixed pivot, the swing impulse's formula)."""

from __future__ import annotations

import math

import pytest

BENCHMARK = "hip_strategy"
"""benchmarks/hip_strategy.py, imported by the ``benchmark`` fixture (conftest.py)."""


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["--swing", "0.1,x"], "--swing"),
        (["--swing", "-0.1"], "--swing"),
        (["--step", "0"], "--step"),
        (["--gait", "no_such_gait.json"], "--gait"),
        (["--variant", "a=on/nonsense"], "nonsense"),
    ],
)
def test_bad_arguments_are_refused_before_any_walk(benchmark, argv, field, capsys):
    with pytest.raises(SystemExit) as raised:
        benchmark.main(argv)
    assert field in capsys.readouterr().err + str(raised.value)


def test_swing_impulse_is_the_pendulum_s_for_a_fixed_pivot(benchmark):
    # A torso on a fixed pivot (f = 1/z, a = 1/I): first order in λt₁, J = λ³·I·θ/g.
    inertia, height, mass, lam, gravity = 12.0, 0.86, 133.0, 3.38, 9.81
    slow = benchmark.swing_impulse(1 / height, 1 / inertia, 1e6, 1e-3, lam, height, mass, gravity)
    assert slow == pytest.approx(lam**3 * inertia * 1e-3 / gravity, rel=1e-3)


@pytest.mark.slow
def test_the_stance_hip_s_torque_reaches_the_ground_as_measured(benchmark, description):
    out = benchmark.main(["--samples", "3", "--swing", "0.2"])
    torso = description.body("torso").inertial
    assert out["torso_mass"] == pytest.approx(torso.mass)
    sagittal = [r for r in out["rows"] if r["axis"] == "sagittal"]
    frontal = [r for r in out["rows"] if r["axis"] == "frontal"]
    # Measured (docs/control.md, "What a torso swing would buy"): at mid-step a sagittal hip
    # torque reaches the ground force at a seventh of a fixed pivot's, a frontal one at all of it.
    assert all(0.05 < r["ratio"] < 0.3 for r in sagittal[1:])
    assert all(0.8 < r["ratio"] < 1.2 for r in frontal)
    for row in out["rows"]:
        assert row["fixed_pivot_force_per_nm"] == pytest.approx(1 / row["height"])
        assert math.isfinite(row["torso_accel_per_nm"]) and row["torso_accel_per_nm"] > 0
    assert all(s["impulse"] < s["fixed_pivot_impulse"] for s in out["swings"])
