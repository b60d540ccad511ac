"""Typed overrides of frozen configuration dataclasses from parsed TOML tables.

One mechanism for every settings file of the package (gait constraints and transcription,
reality-gap profiles): each field's default value gives its expected type, unknown keys and
wrong types raise a one-line :class:`~exostab.errors.ConfigError` naming ``section.key``.
Each loader also gives the physical bounds of its fields (``bounds``: inclusive ``(low, high)``
per field, checked on every number of the field), so that no value a file can hold exhausts
memory or time further down (a delay of 10¹² ticks, a kilometre of mm tiles).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Collection, Mapping
from typing import Any

from exostab.errors import ConfigError


def rounded_for_hash(value: Any) -> Any:
    """``value`` (nested dicts, lists, tuples) with every float rounded to 12 significant digits
    and tuples as lists: floats whose last bit depends on the NumPy build hash alike."""
    if isinstance(value, float):
        return float(f"{value:.12g}")
    if isinstance(value, dict):
        return {key: rounded_for_hash(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [rounded_for_hash(item) for item in value]
    return value


def canonical_hash(value: Any) -> str:
    """SHA-256 (hex) of the canonical JSON of ``value`` (keys sorted, no spaces, floats through
    :func:`rounded_for_hash`): the content hash of models and gait settings."""
    canonical = json.dumps(rounded_for_hash(value), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()


def is_finite_number(value: Any) -> bool:
    """A real number (not a bool) that is finite, an integer beyond the float range included."""
    if not isinstance(value, int | float) or isinstance(value, bool):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an integer beyond the float range
        return False


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _check_bounds(
    numbers: tuple[float, ...], where: str, bounds: tuple[float, float] | None, value: Any
) -> None:
    """``numbers`` (parsed from ``value``, quoted as written in errors) within ``bounds``."""
    if bounds is not None and not all(bounds[0] <= number <= bounds[1] for number in numbers):
        raise ConfigError(f"{where}: expected values in [{bounds[0]:g}, {bounds[1]:g}], got {_shown(value)}")


def parse_field(
    value: Any,
    default: Any,
    where: str,
    *,
    signed: bool = False,
    positive: bool = False,
    bounds: tuple[float, float] | None = None,
) -> Any:
    """``value`` checked against the type of ``default``: bool, str, int (≥ 0), float (finite,
    ≥ 0 unless ``signed``, > 0 if ``positive``) or a tuple of floats of the same length (a
    ``[min, max]`` pair must be ordered); numbers also within ``bounds`` (inclusive) if given."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {_shown(value)}")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ConfigError(f"{where}: expected a non-negative integer, got {_shown(value)}")
        _check_bounds((value,), where, bounds, value)
        return value
    if isinstance(default, tuple):
        if (
            not isinstance(value, list)
            or len(value) != len(default)
            or not all(is_finite_number(v) for v in value)
        ):
            raise ConfigError(f"{where}: expected a list of {len(default)} numbers, got {_shown(value)}")
        numbers = tuple(float(v) for v in value)
        if not signed and min(numbers) < 0:
            raise ConfigError(f"{where}: expected non-negative numbers, got {value!r}")
        if positive and min(numbers) <= 0:
            raise ConfigError(f"{where}: expected positive numbers, got {value!r}")
        if len(numbers) == 2 and numbers[0] > numbers[1]:
            raise ConfigError(f"{where}: expected [min, max] with min <= max, got {value!r}")
        _check_bounds(numbers, where, bounds, value)
        return numbers
    if not is_finite_number(value):
        raise ConfigError(f"{where}: expected a finite number, got {_shown(value)}")
    if not signed and value < 0:
        raise ConfigError(f"{where}: expected a non-negative number, got {value!r}")
    if positive and value <= 0:
        raise ConfigError(f"{where}: expected a positive number, got {value!r}")
    _check_bounds((float(value),), where, bounds, value)
    return float(value)


def override_dataclass(
    instance: Any,
    table: Any,
    section: str,
    *,
    signed: Collection[str] = (),
    positive: Collection[str] = (),
    bounds: Mapping[str, tuple[float, float]] | None = None,
) -> Any:
    """A copy of the frozen dataclass ``instance`` with the fields given in ``table`` replaced.

    signed: fields that may be negative; positive: fields that must be > 0; bounds: inclusive
    ``(low, high)`` of a field's numbers.
    """
    bounds = bounds or {}
    if not isinstance(table, dict):
        raise ConfigError(f"{section}: expected a table, got {_shown(table)}")
    names = [field.name for field in dataclasses.fields(instance)]
    changes = {}
    for key, value in table.items():
        if key not in names:
            raise ConfigError(f"{section}.{key}: unknown setting (expected one of {', '.join(names)})")
        changes[key] = parse_field(
            value,
            getattr(instance, key),
            f"{section}.{key}",
            signed=key in signed,
            positive=key in positive,
            bounds=bounds.get(key),
        )
    return dataclasses.replace(instance, **changes)
