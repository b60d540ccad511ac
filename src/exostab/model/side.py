"""The two sides of the body: one type for what used to be ``OTHER``/``PREFIX`` maps in a dozen
modules.

:class:`Side` is a :class:`~enum.StrEnum`, so ``Side.LEFT == "left"``, it hashes like the plain
string (dicts keyed by ``"left"``/``"right"`` accept it) and it prints and serialises as
``left``/``right``.
"""

from __future__ import annotations

from enum import StrEnum

from exostab.errors import ConfigError


class Side(StrEnum):
    """A body side; :attr:`other` the opposite one, :attr:`prefix` the capitalised prefix of the
    model's joint and body names (``LeftSagittalKneeJoint``)."""

    LEFT = "left"
    RIGHT = "right"

    @property
    def other(self) -> Side:
        """The opposite side."""
        return Side.RIGHT if self is Side.LEFT else Side.LEFT

    @property
    def prefix(self) -> str:
        """'Left' or 'Right'."""
        return "Left" if self is Side.LEFT else "Right"

    @classmethod
    def parse(cls, value: str, field: str = "side") -> Side:
        """``value`` as a side; :class:`~exostab.errors.ConfigError` naming ``field`` otherwise."""
        try:
            return cls(value)
        except ValueError:
            raise ConfigError(f"{field}: expected 'left' or 'right', got {value!r}") from None


SIDES = (Side.LEFT, Side.RIGHT)
"""Both sides, left first (the order of every per-side table)."""
