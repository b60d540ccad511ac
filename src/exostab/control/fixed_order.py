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


def times3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for 3 × 3 matrices, each entry summed (0 + 1) + 2."""
    return (a[:, 0:1] * b[0:1, :] + a[:, 1:2] * b[1:2, :]) + a[:, 2:3] * b[2:3, :]


def apply3(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``a @ v`` for a 3 × 3 matrix and a 3-vector, in :func:`times3`'s order."""
    return (a[:, 0] * v[0] + a[:, 1] * v[1]) + a[:, 2] * v[2]


def row_times3(v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``v @ a`` (= ``a.T @ v``) for a 3-vector and a 3 × 3 matrix: the rows of ``a`` weighted
    by ``v``, summed (0 + 1) + 2."""
    return (v[0] * a[0] + v[1] * a[1]) + v[2] * a[2]


def apply2(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``a @ v`` for a 2 × 2 matrix and a 2-vector."""
    return a[:, 0] * v[0] + a[:, 1] * v[1]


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
