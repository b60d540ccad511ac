"""Tables derived from a gait on a model, built once per process for each exact content.

A campaign worker or a push study walks one gait hundreds of times, each walk from freshly
loaded files, so the objects differ and only their content says the tables are the same: the
gait's COM reference (the phase lock and the foot placement, ≈ 0.3 s), its nominal COP
envelope (the COP filter's window, ≈ 0.1 s) and its torque feedforward (≈ 0.1 s). The key is
the content itself, floats by their bytes or ``repr`` (not rounded), so an equal key means the
same tables to the bit. Whoever shares a table must not write into it: the builders return
read-only arrays or immutable values.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from exostab.gait.gait_file import Gait
from exostab.model.description import ExoDescription

T = TypeVar("T")

MAX_ENTRIES = 16
"""Tables kept per process (all kinds together); the cache is emptied when it is full."""

_TABLES: dict[tuple[str, bytes], Any] = {}


def content_key(gait: Gait, description: ExoDescription) -> bytes:
    """SHA-256 over everything ``gait`` and ``description`` hold: arrays by dtype, shape and
    bytes, other values by type and ``repr``, dataclasses and containers field by field."""
    digest = hashlib.sha256()

    def feed(value: Any) -> None:
        digest.update(type(value).__name__.encode())
        if isinstance(value, np.ndarray):
            digest.update(repr((value.dtype.str, value.shape)).encode())
            digest.update(np.ascontiguousarray(value).tobytes())
        elif dataclasses.is_dataclass(value) and not isinstance(value, type):
            for item in dataclasses.fields(value):
                digest.update(item.name.encode())
                feed(getattr(value, item.name))
        elif isinstance(value, dict):
            digest.update(str(len(value)).encode())
            for key in sorted(value, key=repr):
                feed(key)
                feed(value[key])
        elif isinstance(value, (list, tuple)):
            digest.update(str(len(value)).encode())
            for item in value:
                feed(item)
        else:
            digest.update(repr(value).encode())

    feed(gait)
    feed(description)
    return digest.digest()


def derived(kind: str, gait: Gait, description: ExoDescription, build: Callable[[], T]) -> T:
    """The ``kind`` table of ``gait`` on ``description``: ``build()`` the first time this
    process sees that content, the same object afterwards."""
    key = (kind, content_key(gait, description))
    table = _TABLES.get(key)
    if table is None:
        if len(_TABLES) >= MAX_ENTRIES:
            _TABLES.clear()
        table = _TABLES[key] = build()
    return table
