"""The shared typed-override mechanism for settings files."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from exostab.config_tables import override_dataclass
from exostab.errors import ConfigError


@dataclass(frozen=True)
class Example:
    enabled: bool = False
    name: str = "a"
    count: int = 1
    gain: float = 1.0
    offset: float = 0.0
    limits: tuple[float, float] = (0.0, 1.0)


def test_overrides_keep_types_and_leave_the_rest():
    result = override_dataclass(Example(), {"gain": 2, "limits": [0.5, 0.7], "enabled": True}, "example")
    assert result == Example(enabled=True, gain=2.0, limits=(0.5, 0.7))
    assert isinstance(result.gain, float)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"gian": 1.0}, "example.gian: unknown setting"),
        ({"gain": "high"}, "example.gain: expected a finite number"),
        ({"gain": True}, "example.gain: expected a finite number"),
        ({"gain": -1.0}, "example.gain: expected a non-negative number"),
        ({"count": 1.5}, "example.count: expected a non-negative integer"),
        ({"enabled": 1}, "example.enabled: expected true or false"),
        ({"limits": [1.0, 0.0]}, "example.limits: expected [min, max]"),
        ({"limits": [0.0]}, "example.limits: expected a list of 2 numbers"),
        ({"gain": 0.0}, "example.gain: expected a positive number"),
    ],
)
def test_bad_values_name_the_field(table, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        override_dataclass(Example(), table, "example", positive={"gain"})


def test_signed_fields_may_be_negative():
    assert override_dataclass(Example(), {"offset": -0.2}, "example", signed={"offset"}).offset == -0.2
