"""The fixed-order products equal ``@`` up to rounding, and their order is the documented one
(each entry summed left to right, one rounding per product and sum), bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from exostab.control.fixed_order import (
    apply2,
    apply3,
    apply3_into,
    apply_rows,
    apply_rows_into,
    cross3,
    row_times,
    row_times3,
    row_times3_into,
    row_times_into,
    times3,
    times3_into,
)


def _left_to_right(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """a @ v, in Python floats, each row summed left to right from its first product."""
    out = []
    for row in a:
        acc = float(row[0]) * float(v[0])
        for x, y in zip(row[1:], v[1:], strict=True):
            acc = acc + float(x) * float(y)
        out.append(acc)
    return np.array(out)


@pytest.mark.parametrize("seed", range(5))
def test_products_equal_matmul_and_sum_in_their_order(seed):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    v, w = rng.normal(size=3), rng.normal(size=2)
    m, powers = rng.normal(size=(12, 9)), rng.uniform(0.0, 1.0) ** np.arange(9)
    a2 = rng.normal(size=(2, 2))
    masses, coms = rng.uniform(1.0, 9.0, size=14), rng.normal(size=(14, 3))
    np.testing.assert_allclose(times3(a, b), a @ b, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(apply3(a, v), a @ v, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(row_times3(v, a), v @ a, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(apply2(a2, w), a2 @ w, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(apply_rows(m, powers), m @ powers, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(row_times(masses, coms), masses @ coms, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(cross3(v, b[0]), np.cross(v, b[0]), rtol=1e-13, atol=1e-15)
    # The order, bit for bit.
    a0, a1, a2_ = (float(x) for x in v)
    b0, b1, b2 = (float(x) for x in b[0])
    assert np.array_equal(
        cross3(v, b[0]), np.array([a1 * b2 - a2_ * b1, a2_ * b0 - a0 * b2, a0 * b1 - a1 * b0])
    )
    assert np.array_equal(times3(a, b), np.column_stack([_left_to_right(a, b[:, j]) for j in range(3)]))
    assert np.array_equal(apply3(a, v), _left_to_right(a, v))
    assert np.array_equal(row_times3(v, a), _left_to_right(a.T, v))
    assert np.array_equal(apply2(a2, w), _left_to_right(a2, w))
    assert np.array_equal(apply_rows(m, powers), _left_to_right(m, powers))
    assert np.array_equal(row_times(masses, coms), _left_to_right(coms.T, masses))


@pytest.mark.parametrize("seed", range(3))
def test_compiled_forms_give_the_numpy_forms_floats(seed):
    rng = np.random.default_rng(10 + seed)
    a, b, v = rng.normal(size=(3, 3)), rng.normal(size=(3, 3)), rng.normal(size=3)
    m, powers = rng.normal(size=(12, 9)), rng.normal(size=9)
    masses, coms = rng.uniform(1.0, 9.0, size=14), rng.normal(size=(14, 3))
    out33, out3, out12 = np.empty((3, 3)), np.empty(3), np.empty(12)
    times3_into(a, b, out33)
    assert np.array_equal(out33, times3(a, b))
    apply3_into(a, v, out3)
    assert np.array_equal(out3, apply3(a, v))
    row_times3_into(v, a, out3)
    assert np.array_equal(out3, row_times3(v, a))
    apply_rows_into(m, powers, out12)
    assert np.array_equal(out12, apply_rows(m, powers))
    row_times_into(masses, coms, out3)
    assert np.array_equal(out3, row_times(masses, coms))
