"""Bezier polynomials of the phase, the virtual-constraint outputs of HZD gaits.

An output row i of degree M follows ``y_i(τ) = Σ_k α[i, k] · C(M, k) τ^k (1 − τ)^(M−k)`` for the
phase ``τ = (t − t0) / T`` ∈ [0, 1]. Coefficient matrices are ``(n_outputs, M + 1)``: one row per
output (e.g. the 12 joints in model order), one column per Bezier order k = 0 … M. This is the
layout of FROST's ``coeff_jt`` (12 × 8 for degree 7).

Every function works on NumPy arrays and on CasADi symbols (the optimizer's decision
variables), since it only uses products and sums.
"""

from __future__ import annotations

from math import comb
from typing import Any


def bernstein_basis(degree: int, tau: Any) -> list[Any]:
    """The ``degree + 1`` Bernstein polynomials of ``degree`` at phase ``tau`` (scalar)."""
    return [comb(degree, k) * tau**k * (1 - tau) ** (degree - k) for k in range(degree + 1)]


def bernstein_matrix(degree: int, tau: Any) -> Any:
    """(P, degree + 1) matrix of the Bernstein polynomials at the phases ``tau`` (P,) (NumPy):
    ``bernstein_matrix(M, tau) @ coefficients.T`` evaluates Bezier rows at every phase."""
    import numpy as np

    return np.column_stack(np.broadcast_arrays(*bernstein_basis(degree, np.asarray(tau, dtype=float))))


def bernstein_to_monomial(degree: int) -> Any:
    """(degree + 1, degree + 1) matrix C with ``coefficients @ C`` the power-basis coefficients:
    ``Σ_k α_k B_k(τ) = Σ_j (α @ C)_j τ^j`` (NumPy)."""
    import numpy as np

    conversion = np.zeros((degree + 1, degree + 1))
    for k in range(degree + 1):
        for j in range(k, degree + 1):
            conversion[k, j] = comb(degree, k) * comb(degree - k, j - k) * (-1) ** (j - k)
    return conversion


def fit_bezier(tau: Any, values: Any, degree: int) -> tuple[Any, float]:
    """Least-squares Bezier coefficients (rows, degree + 1) of ``values`` (samples, rows) at
    the phases ``tau`` (samples,), and the max absolute residual (NumPy)."""
    import numpy as np

    basis = bernstein_matrix(degree, tau)
    coefficients, *_ = np.linalg.lstsq(basis, values, rcond=None)
    residual = float(np.abs(basis @ coefficients - values).max())
    return coefficients.T, residual


def bezier(coefficients: Any, tau: Any) -> Any:
    """Outputs ``(n_outputs,)`` at phase ``tau`` for coefficients ``(n_outputs, M + 1)``."""
    degree = coefficients.shape[1] - 1
    basis = bernstein_basis(degree, tau)
    value = coefficients[:, 0] * basis[0]
    for k in range(1, degree + 1):
        value = value + coefficients[:, k] * basis[k]
    return value


def bezier_derivative_coefficients(coefficients: Any) -> Any:
    """Coefficients ``(n_outputs, M)`` of d y / d τ (a Bezier polynomial of degree M − 1)."""
    degree = coefficients.shape[1] - 1
    return degree * (coefficients[:, 1:] - coefficients[:, :-1])


def bezier_derivative(coefficients: Any, tau: Any, order: int = 1) -> Any:
    """The ``order``-th derivative with respect to τ at ``tau`` (divide by Tᵒʳᵈᵉʳ for time)."""
    for _ in range(order):
        coefficients = bezier_derivative_coefficients(coefficients)
    return bezier(coefficients, tau)
