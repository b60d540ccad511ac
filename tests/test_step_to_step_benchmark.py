"""benchmarks/step_to_step.py's arithmetic: the H-LIP's own map and deadbeat gain, and the fit
of a step-to-step map from deviations (no walks)."""

from __future__ import annotations

import numpy as np
import pytest

BENCHMARK = "step_to_step"
"""benchmarks/step_to_step.py, imported by the ``benchmark`` fixture (conftest.py)."""


def test_the_hlip_maps_deadbeat_gain_is_the_published_one(benchmark):
    lam, duration = 3.383, 1.0
    A, B = benchmark.hlip_map(lam, duration)
    gain = benchmark.deadbeat(A, B)
    expected = [1.0, 1.0 / (np.tanh(lam * duration) * lam)]
    np.testing.assert_allclose(gain, [expected, expected], rtol=1e-9)
    # With it, both axes' closed loops are nilpotent (every eigenvalue 0).
    closed = A + B @ benchmark.law_matrix(expected[1], 1.0)
    np.testing.assert_allclose(np.linalg.matrix_power(closed, 2), 0.0, atol=1e-8)


def test_a_known_map_is_recovered_from_walk_rows(benchmark):
    rng = np.random.default_rng(3)
    A = 0.5 * rng.standard_normal((4, 4))
    B = rng.standard_normal((4, 2))
    base_x, base_u = np.array([0.05, 0.2, 0.1, -0.1]), np.array([0.2, 0.28])
    nominal = {"rows": [{"step": j, "x": base_x.tolist(), "u": base_u.tolist()} for j in range(10)]}
    perturbed = []
    for _ in range(6):
        dx = np.zeros(4)
        rows = []
        for j in range(10):
            du = rng.uniform(-0.02, 0.02, 2) if j >= 4 else np.zeros(2)
            rows.append({"step": j, "x": (base_x + dx).tolist(), "u": (base_u + du).tolist()})
            dx = A @ dx + B @ du if j >= 4 else dx
        perturbed.append({"rows": rows})
    fit = benchmark.fit_map(nominal, perturbed, inject_step=4)
    np.testing.assert_allclose(fit["A"], A, atol=1e-8)
    np.testing.assert_allclose(fit["B"], B, atol=1e-8)
    assert fit["residual_rms"].max() < 1e-9


def test_too_few_steps_to_fit_is_refused(benchmark):
    nominal = {"rows": [{"step": j, "x": [0.0] * 4, "u": [0.0] * 2} for j in range(6)]}
    with pytest.raises(SystemExit, match="too few step pairs"):
        benchmark.fit_map(nominal, [nominal], inject_step=4)


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["--walks", "1"], "--walks"),
        (["--inject-step", "9"], "--inject-step"),
        (["--amplitude", "0"], "--amplitude"),
        (["--variant", "ankle=on/off"], "foot_placement"),
    ],
)
def test_bad_arguments_are_refused_before_any_walk(benchmark, argv, field, capsys):
    with pytest.raises(SystemExit):
        benchmark.main(argv)
    assert field in capsys.readouterr().err
