"""Switchable controller parts named on the command line: ``on``, ``off`` or a comma list."""

from __future__ import annotations

from collections.abc import Sequence

from exostab.errors import ConfigError


def select_components(
    text: str, names: Sequence[str], field: str, on: Sequence[str] | None = None
) -> set[str]:
    """The chosen names among ``names``: ``on`` (default: all of them) for 'on', none for 'off',
    else the comma list.

    Raises :class:`~exostab.errors.ConfigError` naming ``field`` for an unknown name.
    """
    if text == "on":
        return set(names if on is None else on)
    if text == "off":
        return set()
    chosen = {name.strip() for name in text.split(",") if name.strip()}
    unknown = sorted(chosen - set(names))
    if unknown:
        raise ConfigError(
            f"{field}: unknown component {unknown[0]!r} (expected on, off or a comma list of "
            f"{', '.join(names)})"
        )
    return chosen
