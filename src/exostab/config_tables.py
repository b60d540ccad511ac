"""Typed overrides of frozen configuration dataclasses from parsed TOML tables.

One mechanism for every settings file of the package (gait constraints and transcription,
reality-gap profiles): each field's default value gives its expected type, unknown keys and
wrong types raise a one-line :class:`~exostab.errors.ConfigError` naming ``section.key``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Collection
from typing import Any

from exostab.errors import ConfigError


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def parse_field(value: Any, default: Any, where: str, *, signed: bool = False, positive: bool = False) -> Any:
    """``value`` checked against the type of ``default``: bool, str, int (≥ 0), float (finite,
    ≥ 0 unless ``signed``, > 0 if ``positive``) or a tuple of floats of the same length (a
    ``[min, max]`` pair must be ordered)."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ConfigError(f"{where}: expected a non-negative integer, got {value!r}")
        return value
    if isinstance(default, tuple):
        if not isinstance(value, list) or len(value) != len(default) or not all(_number(v) for v in value):
            raise ConfigError(f"{where}: expected a list of {len(default)} numbers, got {value!r}")
        numbers = tuple(float(v) for v in value)
        if not signed and min(numbers) < 0:
            raise ConfigError(f"{where}: expected non-negative numbers, got {value!r}")
        if positive and min(numbers) <= 0:
            raise ConfigError(f"{where}: expected positive numbers, got {value!r}")
        if len(numbers) == 2 and numbers[0] > numbers[1]:
            raise ConfigError(f"{where}: expected [min, max] with min <= max, got {value!r}")
        return numbers
    if not _number(value):
        raise ConfigError(f"{where}: expected a finite number, got {value!r}")
    if not signed and value < 0:
        raise ConfigError(f"{where}: expected a non-negative number, got {value!r}")
    if positive and value <= 0:
        raise ConfigError(f"{where}: expected a positive number, got {value!r}")
    return float(value)


def override_dataclass(
    instance: Any, table: Any, section: str, *, signed: Collection[str] = (), positive: Collection[str] = ()
) -> Any:
    """A copy of the frozen dataclass ``instance`` with the fields given in ``table`` replaced.

    signed: fields that may be negative; positive: fields that must be > 0.
    """
    if not isinstance(table, dict):
        raise ConfigError(f"{section}: expected a table, got {table!r}")
    names = [field.name for field in dataclasses.fields(instance)]
    changes = {}
    for key, value in table.items():
        if key not in names:
            raise ConfigError(f"{section}.{key}: unknown setting (expected one of {', '.join(names)})")
        changes[key] = parse_field(
            value, getattr(instance, key), f"{section}.{key}", signed=key in signed, positive=key in positive
        )
    return dataclasses.replace(instance, **changes)
