"""The compiled kernels' building blocks (exostab.jit): views built without numba's reshape,
and functions compiled without its reference counting."""

from __future__ import annotations

import numpy as np
import pytest

from exostab.jit import HAVE_NUMBA, c_view, njit_unmanaged

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")


@njit_unmanaged
def _views(floats, ints):
    table = c_view(floats, 3, (2, 3, 4))
    pairs = c_view(ints, 1, (2, 2))
    table[1, 2, 3] = -1.0  # writes through to floats
    return table[0, 1, 2] + table[1, 0, 0], pairs[1, 0], table.strides[0], table.strides[1]


def test_c_view_is_the_reshaped_slice_and_writes_through():
    floats = np.arange(40.0)
    ints = np.arange(10, dtype=np.int64)
    total, pair, stride0, stride1 = _views(floats, ints)
    expected = floats[3:27].reshape((2, 3, 4))
    assert total == expected[0, 1, 2] + expected[1, 0, 0]
    assert pair == ints[1:5].reshape((2, 2))[1, 0]
    assert (stride0, stride1) == expected.strides[:2]
    assert floats[3 + 12 + 8 + 3] == -1.0


def test_an_unmanaged_function_cannot_allocate():
    # The property njit_unmanaged's callers rely on: numba refuses to compile an allocation.
    @njit_unmanaged
    def allocates(n):
        return np.zeros(n).sum()

    from numba.core.errors import TypingError

    # Without the runtime an array can only be returned by the function it was passed to.
    with pytest.raises(TypingError, match="returning of array passed into the function"):
        allocates(3)
