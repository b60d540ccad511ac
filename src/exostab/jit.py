"""numba's ``njit``, or a pass-through where numba is not installed.

The compiled kernels (:mod:`exostab.control.kernel`, the sensor model's read) cache their
machine code on disk (``cache=True``: in ``__pycache__`` next to the module, or numba's user
cache directory when that is not writable). Without numba they run as plain Python: correct,
and about two orders of magnitude slower.

numba checks a cached function against its own source file only, yet a compiled function
carries the code of every compiled function it calls: edit :mod:`exostab.control.fixed_order`
and the kernel's cache would keep the old products. A function compiled here is checked
against every exostab module with compiled code instead (:func:`kernel_sources`; their
contents' hashes): editing any of them recompiles them all on their next call.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

_log = logging.getLogger(__name__)
_TAG = "_exostab_compiled"

try:
    from numba import njit as _numba_njit
    from numba import types as _types
    from numba.core.imputils import impl_ret_borrowed as _impl_ret_borrowed
    from numba.extending import intrinsic as _intrinsic
    from numba.np.arrayobj import make_array as _make_array
    from numba.np.arrayobj import populate_array as _populate_array
except ImportError:  # pragma: no cover - only where numba is missing
    _numba_njit = None

HAVE_NUMBA = _numba_njit is not None


@functools.cache
def kernel_sources() -> tuple[Path, ...]:
    """Every module of the exostab package with compiled functions (it imports this module's
    decorators), sorted: a compiled function's cache is checked against all of them."""
    root = Path(__file__).resolve().parent
    return tuple(
        path
        for path in sorted(root.rglob("*.py"))
        if path.name == "jit.py" or "from exostab.jit import" in path.read_text(encoding="utf-8")
    )


@functools.cache
def _content_hash(path: Path, mtime_ns: int, size: int) -> bytes:  # noqa: ARG001 - the memo key
    return hashlib.sha256(path.read_bytes()).digest()


def sources_stamp() -> tuple[bytes, ...]:
    """The hashes of :func:`kernel_sources`' contents (re-read when a file's time or size moves)."""
    stamps = []
    for path in kernel_sources():
        stat = path.stat()
        stamps.append(_content_hash(path, stat.st_mtime_ns, stat.st_size))
    return tuple(stamps)


def _register_locators() -> None:
    """Put, in front of numba's own cache locators, one per kind (user directory, in tree, user
    wide) that serves only functions compiled here and adds :func:`sources_stamp` to the source
    stamp. numba has no public hook for this: when its classes are not found (another numba
    version), caches fall back to numba's own check (a warning says so)."""
    from numba.core import caching

    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    kinds = [
        getattr(caching, name, None) or getattr(caching, "_" + name, None)
        for name in ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator")
    ]
    if impl is None or not isinstance(getattr(impl, "_locator_classes", None), list) or None in kinds:
        _log.warning("numba's cache locators not found: kernels are checked against their own file only")
        return
    if any(getattr(cls, _TAG, False) for cls in impl._locator_classes):
        return

    def stamped(kind: type) -> type:
        def get_source_stamp(self: Any) -> Any:
            return (kind.get_source_stamp(self), sources_stamp())

        def from_function(cls: type, py_func: Callable[..., Any], py_file: str) -> Any:
            if not getattr(py_func, _TAG, False):
                return None
            return super(cls, cls).from_function.__func__(cls, py_func, py_file)

        return type(
            "Exostab" + kind.__name__.lstrip("_"),
            (kind,),
            {_TAG: True, "get_source_stamp": get_source_stamp, "from_function": classmethod(from_function)},
        )

    impl._locator_classes[:0] = [stamped(kind) for kind in kinds]


if _numba_njit is not None:
    _register_locators()


def _tagged(function: Callable[..., Any]) -> Callable[..., Any]:
    setattr(function, _TAG, True)
    return function


def njit(function: Callable[..., Any]) -> Callable[..., Any]:
    """``numba.njit(cache=True, nogil=True)`` when numba is available (nogil: threads can run
    kernels in parallel), else ``function`` itself. The cache is checked against every exostab
    module with compiled code (module docstring)."""
    if _numba_njit is None:  # pragma: no cover
        return function
    return _numba_njit(cache=True, nogil=True)(_tagged(function))


def njit_unmanaged(function: Callable[..., Any] | None = None, *, inline: bool = False) -> Any:
    """:func:`njit` without numba's reference counting (its runtime, NRT), for kernels that
    allocate nothing and only view the arrays they are given.

    With the runtime, every view (a slice, a row, a reshape) increments and decrements its
    parent's reference count with atomic instructions: about a fifth of the controller kernel's
    time went there (``perf``: ``NRT_incref``/``NRT_decref``). Without it a view is just a
    pointer and strides. The price: such a function may not create an array (numba refuses to
    compile one that does), and whatever it calls must be compiled the same way (a callee with
    the runtime that returned a new view would never see its reference released), and it can
    return no view it made: a helper that does (``inline=True``) is inlined into its callers
    by numba before typing, so its views never cross a call.

    ``@njit_unmanaged`` or ``@njit_unmanaged(inline=True)``."""
    if function is None:
        return lambda f: njit_unmanaged(f, inline=inline)
    if _numba_njit is None:  # pragma: no cover
        return function
    options = {"inline": "always"} if inline else {}
    return _numba_njit(cache=True, nogil=True, _nrt=False, **options)(_tagged(function))


def _c_view_python(array: np.ndarray, start: int, shape: tuple[int, ...]) -> np.ndarray:
    return array[start : start + math.prod(shape)].reshape(shape)


if _numba_njit is None:  # pragma: no cover
    c_view = _c_view_python
else:

    @_intrinsic
    def c_view(typingctx, array, start, shape):  # noqa: ARG001 - numba's signature
        """``array[start : start + prod(shape)].reshape(shape)`` for a C-contiguous 1-D
        ``array``, built directly as a C-contiguous view: numba's ``reshape`` calls a C helper
        that handles every layout (≈ 50 ns a call; a tenth of the controller kernel's time with
        every hip part). No bounds check: the caller's offsets and shapes must fit its array."""
        if not (
            isinstance(array, _types.Array)
            and array.ndim == 1
            and array.layout == "C"
            and isinstance(shape, _types.UniTuple)
            and isinstance(shape.dtype, _types.Integer)
        ):
            return None
        result = _types.Array(array.dtype, shape.count, "C")
        signature = result(array, start, shape)

        def codegen(context, builder, sig, args):
            source = _make_array(sig.args[0])(context, builder, args[0])
            first = context.cast(builder, args[1], sig.args[1], _types.intp)
            dims = [
                context.cast(builder, builder.extract_value(args[2], k), sig.args[2].dtype, _types.intp)
                for k in range(sig.args[2].count)
            ]
            itemsize = context.get_constant(
                _types.intp, context.get_abi_sizeof(context.get_data_type(sig.args[0].dtype))
            )
            strides = [itemsize]
            for dim in reversed(dims[1:]):
                strides.insert(0, builder.mul(dim, strides[0]))
            view = _make_array(sig.return_type)(context, builder)
            _populate_array(
                view,
                data=builder.gep(source.data, [first]),
                shape=dims,
                strides=strides,
                itemsize=itemsize,
                meminfo=source.meminfo,
                parent=source.parent,
            )
            return _impl_ret_borrowed(context, builder, sig.return_type, view._getvalue())

        return signature, codegen
