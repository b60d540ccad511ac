"""Bezier outputs: interpolation of the end coefficients, derivatives, CasADi compatibility."""

from __future__ import annotations

import casadi as cs
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from exostab.gait.bezier import bezier, bezier_derivative


def coefficients(seed, rows=12, degree=7):
    return np.random.default_rng(seed).uniform(-1, 1, (rows, degree + 1))


@given(seed=st.integers(0, 10_000), degree=st.integers(1, 9))
@settings(max_examples=50, deadline=None)
def test_end_points_and_end_slopes(seed, degree):
    alpha = coefficients(seed, degree=degree)
    np.testing.assert_allclose(bezier(alpha, 0.0), alpha[:, 0], atol=1e-14)
    np.testing.assert_allclose(bezier(alpha, 1.0), alpha[:, -1], atol=1e-14)
    np.testing.assert_allclose(
        bezier_derivative(alpha, 0.0), degree * (alpha[:, 1] - alpha[:, 0]), atol=1e-12
    )


@given(seed=st.integers(0, 10_000), tau=st.floats(0.01, 0.99))
@settings(max_examples=50, deadline=None)
def test_derivatives_match_finite_differences(seed, tau):
    alpha = coefficients(seed)
    eps = 1e-6
    first = (bezier(alpha, tau + eps) - bezier(alpha, tau - eps)) / (2 * eps)
    np.testing.assert_allclose(bezier_derivative(alpha, tau), first, atol=1e-7)
    second = (bezier_derivative(alpha, tau + eps) - bezier_derivative(alpha, tau - eps)) / (2 * eps)
    np.testing.assert_allclose(bezier_derivative(alpha, tau, order=2), second, atol=1e-5)


def test_constant_coefficients_give_a_constant():
    alpha = np.full((3, 8), 0.7)
    for tau in np.linspace(0, 1, 11):
        np.testing.assert_allclose(bezier(alpha, tau), 0.7, atol=1e-14)
        np.testing.assert_allclose(bezier_derivative(alpha, tau), 0.0, atol=1e-12)


def test_casadi_symbols_give_the_same_numbers():
    alpha_sym = cs.SX.sym("alpha", 12, 8)
    tau_sym = cs.SX.sym("tau")
    function = cs.Function(
        "y", [alpha_sym, tau_sym], [bezier(alpha_sym, tau_sym), bezier_derivative(alpha_sym, tau_sym)]
    )
    alpha = coefficients(3)
    value, slope = function(alpha, 0.37)
    np.testing.assert_allclose(np.array(value).ravel(), bezier(alpha, 0.37), atol=1e-14)
    np.testing.assert_allclose(np.array(slope).ravel(), bezier_derivative(alpha, 0.37), atol=1e-12)
