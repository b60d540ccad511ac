"""Small matrix products summed in a fixed order, for the controller's per-tick arithmetic.

numpy's ``@`` hands these products to BLAS, which picks its kernel (and with it the order of the
sums, and fused multiply-adds) by CPU and by library build: the same walk can then round
differently on two machines. Written out, each entry is summed left to right, ``(x0 + x1) + x2 +
…``, one rounding per product and per sum, so the floats are the same everywhere, and the
compiled kernel (:mod:`exostab.control.kernel`) does the same operations in plain loops with no
BLAS call (a numba ``np.dot`` call costs ≈ 0.25 µs; a 3 × 3 product in loops ≈ 0.013 µs).

Each product comes twice: in numpy for the readable code, and as a compiled ``…_into(…, out)``
loop for the kernels, the two giving the same floats.
"""

from __future__ import annotations

import numpy as np

from exostab.jit import njit_unmanaged as njit

# The numpy forms work on Python floats: IEEE doubles, one rounding per product and per sum as
# in numpy's elementwise operations (the same floats), ≈ 2.5× faster than slicing numpy arrays for
# a 3 × 3 product (2.4 against 6.3 µs), which the reference controller and the COM reference
# tables do thousands of times.


def times3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for 3 × 3 matrices, each entry summed (0 + 1) + 2."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a.tolist()
    (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = b.tolist()
    return np.array(
        [
            [
                a00 * b00 + a01 * b10 + a02 * b20,
                a00 * b01 + a01 * b11 + a02 * b21,
                a00 * b02 + a01 * b12 + a02 * b22,
            ],
            [
                a10 * b00 + a11 * b10 + a12 * b20,
                a10 * b01 + a11 * b11 + a12 * b21,
                a10 * b02 + a11 * b12 + a12 * b22,
            ],
            [
                a20 * b00 + a21 * b10 + a22 * b20,
                a20 * b01 + a21 * b11 + a22 * b21,
                a20 * b02 + a21 * b12 + a22 * b22,
            ],
        ]
    )


def apply3(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``a @ v`` for a 3 × 3 matrix and a 3-vector, in :func:`times3`'s order."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a.tolist()
    v0, v1, v2 = v.tolist()
    return np.array(
        [a00 * v0 + a01 * v1 + a02 * v2, a10 * v0 + a11 * v1 + a12 * v2, a20 * v0 + a21 * v1 + a22 * v2]
    )


def row_times3(v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``v @ a`` (= ``a.T @ v``) for a 3-vector and a 3 × 3 matrix: the rows of ``a`` weighted
    by ``v``, summed (0 + 1) + 2."""
    v0, v1, v2 = v.tolist()
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a.tolist()
    return np.array(
        [v0 * a00 + v1 * a10 + v2 * a20, v0 * a01 + v1 * a11 + v2 * a21, v0 * a02 + v1 * a12 + v2 * a22]
    )


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross(a, b)`` for 3-vectors, each entry a product minus a product (numpy's order)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def apply2(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``a @ v`` for a 2 × 2 matrix and a 2-vector."""
    (a00, a01), (a10, a11) = a.tolist()
    v0, v1 = v.tolist()
    return np.array([a00 * v0 + a01 * v1, a10 * v0 + a11 * v1])


def apply_rows(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``a @ v`` for an (r, d) matrix and a d-vector, each row summed left to right from its
    first product (numpy's ``add.accumulate`` is sequential, unlike its pairwise ``sum``)."""
    return np.add.accumulate(a * v, axis=1)[:, -1]


def row_times(v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``v @ a`` for a d-vector and a (d, c) matrix, each column summed from its first row down
    (:func:`apply_rows` of ``a.T``: the same products, the same order)."""
    return np.add.accumulate(v[:, None] * a, axis=0)[-1]


@njit
def times3_into(a, b, out):
    """:func:`times3` into ``out`` (3, 3), which must not be ``a`` or ``b``."""
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]


@njit
def apply3_into(a, v, out):
    """:func:`apply3` into ``out`` (3,)."""
    for i in range(3):
        out[i] = a[i, 0] * v[0] + a[i, 1] * v[1] + a[i, 2] * v[2]


@njit
def row_times3_into(v, a, out):
    """:func:`row_times3` into ``out`` (3,)."""
    for j in range(3):
        out[j] = v[0] * a[0, j] + v[1] * a[1, j] + v[2] * a[2, j]


@njit
def apply_rows_into(a, v, out):
    """:func:`apply_rows` (and :func:`apply2`) into ``out`` (r,)."""
    for r in range(a.shape[0]):
        acc = a[r, 0] * v[0]
        for k in range(1, a.shape[1]):
            acc += a[r, k] * v[k]
        out[r] = acc


@njit
def row_times_into(v, a, out):
    """:func:`row_times` into ``out`` (c,)."""
    for j in range(a.shape[1]):
        acc = v[0] * a[0, j]
        for k in range(1, a.shape[0]):
            acc += v[k] * a[k, j]
        out[j] = acc
