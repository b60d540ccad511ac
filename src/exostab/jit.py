"""numba's ``njit``, or a pass-through where numba is not installed.

The compiled kernels (:mod:`exostab.control.kernel`, the sensor model's read) cache their
machine code on disk (``cache=True``: in ``__pycache__`` next to the module, or numba's user
cache directory when that is not writable). Without numba they run as plain Python: correct,
and about two orders of magnitude slower.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

try:
    from numba import njit as _numba_njit
except ImportError:  # pragma: no cover - only where numba is missing
    _numba_njit = None

HAVE_NUMBA = _numba_njit is not None


def njit(function: Callable[..., Any]) -> Callable[..., Any]:
    """``numba.njit(cache=True, nogil=True)`` when numba is available (nogil: threads can run
    kernels in parallel), else ``function`` itself."""
    if _numba_njit is None:  # pragma: no cover
        return function
    return _numba_njit(cache=True, nogil=True)(function)
