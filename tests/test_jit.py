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


_CALLER = """
import sys
from pathlib import Path

import exostab.jit

exostab.jit.kernel_sources = lambda: (Path(sys.argv[1]),)  # the test's "package": dep.py
sys.path.insert(0, str(Path(sys.argv[1]).parent))
from caller import f

print(f())
"""


def test_a_cached_kernel_is_recompiled_when_a_callee_in_another_file_changes(tmp_path):
    # numba alone checks caller.py only and would return the first constant after dep.py moved.
    import subprocess
    import sys

    (tmp_path / "dep.py").write_text("from exostab.jit import njit\n\n\n@njit\ndef g():\n    return 1\n")
    (tmp_path / "caller.py").write_text(
        "from dep import g\n\nfrom exostab.jit import njit\n\n\n@njit\ndef f():\n    return g()\n"
    )
    (tmp_path / "run.py").write_text(_CALLER)
    env = {**__import__("os").environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}

    def run() -> str:
        command = [sys.executable, str(tmp_path / "run.py"), str(tmp_path / "dep.py")]
        return subprocess.run(command, env=env, capture_output=True, text=True, check=True).stdout.strip()

    assert run() == "1"
    assert any((tmp_path / "cache").rglob("caller.f-*.nbi"))
    (tmp_path / "dep.py").write_text("from exostab.jit import njit\n\n\n@njit\ndef g():\n    return 2\n")
    assert run() == "2"


def test_only_functions_compiled_here_use_the_stamped_locator():
    import numba

    from exostab.control import kernel

    assert type(kernel.controller_tick._cache._impl._locator).__name__.startswith("Exostab")

    @numba.njit(cache=True)
    def plain(x):
        return x

    assert not type(plain._cache._impl._locator).__name__.startswith("Exostab")
