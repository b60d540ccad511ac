"""The fixed-order products equal ``@`` up to rounding, and their order is the documented one
(each entry summed left to right, one rounding per product and sum), bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from exostab.control.fixed_order import apply2, apply3, apply_rows, row_times3, times3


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
    np.testing.assert_allclose(times3(a, b), a @ b, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(apply3(a, v), a @ v, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(row_times3(v, a), v @ a, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(apply2(a2, w), a2 @ w, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(apply_rows(m, powers), m @ powers, rtol=1e-12, atol=1e-14)
    # The order, bit for bit.
    assert np.array_equal(times3(a, b), np.column_stack([_left_to_right(a, b[:, j]) for j in range(3)]))
    assert np.array_equal(apply3(a, v), _left_to_right(a, v))
    assert np.array_equal(row_times3(v, a), _left_to_right(a.T, v))
    assert np.array_equal(apply2(a2, w), _left_to_right(a2, w))
    assert np.array_equal(apply_rows(m, powers), _left_to_right(m, powers))
