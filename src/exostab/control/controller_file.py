"""A controller from a TOML file: ``exostab walk|compare --controller FILE``.

The file names the components and sets the gains, one flat table of
:class:`~exostab.control.controller.ControllerConfig` fields::

    ankle = "on"                      # optional: the ankle components (default "on")
    hips = "swing_reach,foot_placement"  # optional: as --hips (default "off")
    placement_gain = 0.1              # any gain of ControllerConfig, in its unit
    placement_max_offset = [0.0, 0.08]
    com_velocity = "kinematic"

Components are chosen only through ``ankle`` and ``hips`` (a switch such as
``foot_placement = true`` is refused, so a file cannot turn a part on in two ways), and the nested
settings (``impact``, ``faults``) are not settable here. A wrong key, type or value is a one-line
:class:`~exostab.errors.ConfigError` naming the file and the field; the whole file is checked
before anything walks. ``configs/controllers/`` ships the stacks that docs/control.md measures.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from exostab.control.controller import COMPONENTS, ControllerConfig
from exostab.control.hip_regulator import HIP_COMPONENTS, canonical_hips
from exostab.control.selection import select_components
from exostab.errors import ConfigError
from exostab.user_files import load_toml

_CHOICES = {"com_velocity": ("difference", "kinematic"), "start_stance": ("left", "right")}
"""String fields and the values they take."""
_NESTED = ("impact", "faults")
_SIGNED = ("phase_lock_lateral_inward_gain",)
"""Number fields that take either sign (the inward gain: > 0 a sooner narrow step, < 0 the
lateral wait); every other number is >= 0."""


def _gain_kinds() -> dict[str, str]:
    """Every settable field of :class:`ControllerConfig` → 'number', 'integer', 'pair' or 'string'."""
    kinds = {}
    for f in dataclasses.fields(ControllerConfig):
        if f.name in COMPONENTS or f.name in HIP_COMPONENTS or f.name in _NESTED:
            continue
        default = f.default
        if isinstance(default, bool):
            continue  # a switch outside the component lists (calibration_lean): not settable
        # (An optional number, ``float | None = None``, e.g. cop_alpha: by its annotation.)
        if f.type in ("float | None", float | None) or isinstance(default, float):
            kinds[f.name] = "number"
        elif isinstance(default, int):
            kinds[f.name] = "integer"
        elif isinstance(default, tuple):
            kinds[f.name] = "pair"
        elif isinstance(default, str):
            kinds[f.name] = "string"
    return kinds


GAIN_FIELDS = _gain_kinds()
"""The fields a controller file may set, by kind."""


@dataclass(frozen=True)
class ControllerFile:
    """A parsed controller file: ankle and hip components (None: not in the file) and the gain
    overrides of :class:`ControllerConfig`."""

    ankle: str | None
    hips: str | None
    overrides: dict[str, Any]

    def config(self, ankle: str | None = None, hips: str | None = None) -> ControllerConfig:
        """The controller, with ``ankle`` / ``hips`` (e.g. the command line's) in place of the
        file's when given."""
        return ControllerConfig.from_components(
            ankle if ankle is not None else self.ankle or "on",
            hips if hips is not None else self.hips or "off",
            **self.overrides,
        )


def _finite(value: Any) -> bool:
    number = isinstance(value, int | float) and not isinstance(value, bool)
    return number and math.isfinite(value)


def _non_negative(value: Any) -> bool:
    # Every gain, clip, time and tolerance of ControllerConfig is >= 0 but the _SIGNED ones.
    return _finite(value) and value >= 0


def _value(kind: str, key: str, value: Any, source: str) -> Any:
    def refuse(expected: str) -> ConfigError:
        return ConfigError(f"{source}: {key}: expected {expected}, got {value!r}")

    if kind == "number" and key in _SIGNED:
        if not _finite(value):
            raise refuse("a finite number")
        return float(value)
    if kind == "number":
        if not _non_negative(value):
            raise refuse("a finite number >= 0")
        return float(value)
    if kind == "integer":
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise refuse("a positive integer")
        return value
    if kind == "pair":
        if not isinstance(value, list) or len(value) != 2 or not all(_non_negative(x) for x in value):
            raise refuse("two finite numbers >= 0, e.g. [0.0, 0.08]")
        return (float(value[0]), float(value[1]))
    choices = _CHOICES.get(key)
    if not isinstance(value, str) or (choices is not None and value not in choices):
        raise refuse(" or ".join(repr(c) for c in choices) if choices else "a string")
    return value


def parse_controller_file(document: dict[str, Any], source: str) -> ControllerFile:
    """A :class:`ControllerFile` from a parsed TOML table (``source`` names it in errors)."""
    ankle = hips = None
    overrides: dict[str, Any] = {}
    for key, value in document.items():
        if key in ("ankle", "hips"):
            if not isinstance(value, str):
                raise ConfigError(f'{source}: {key}: expected a string such as "on", got {value!r}')
            try:
                if key == "ankle":
                    select_components(value, COMPONENTS, "ankle")
                    ankle = value
                else:
                    hips = canonical_hips(value)
            except ConfigError as error:
                raise ConfigError(f"{source}: {error}") from None
        elif key in COMPONENTS or key in HIP_COMPONENTS:
            where = "ankle" if key in COMPONENTS else "hips"
            raise ConfigError(f'{source}: {key}: a component; choose it in {where} = "..."')
        elif key in GAIN_FIELDS:
            overrides[key] = _value(GAIN_FIELDS[key], key, value, source)
        else:
            raise ConfigError(
                f"{source}: unknown field {key!r}; expected ankle, hips or one of {', '.join(GAIN_FIELDS)}"
            )
    result = ControllerFile(ankle, hips, overrides)
    try:
        result.config()  # ControllerConfig's own checks (e.g. a component that needs another)
    except (ConfigError, ValueError) as error:
        raise ConfigError(f"{source}: {error}") from None
    return result


def load_controller_file(path: str | Path) -> ControllerFile:
    """The controller file ``path`` (module docstring)."""
    return parse_controller_file(load_toml(path, "controller file"), str(path))
