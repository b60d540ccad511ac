"""Gaits shipped with exostab, and the names that select them (``--gait default``)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

DEFAULT_GAIT_FILE = "atalante_default.json"
"""The default gait: made by the package's own optimiser for ``atalante_loaded`` with
``configs/default_gait.toml``, comfort limits included (soft flat strike, pelvis roll within
±5°, joint jerk in the cost, the whole sole clearing the floor; the exact command is in the
file's ``provenance``)."""

SHIPPED_GAITS: dict[str, str] = {
    "default": DEFAULT_GAIT_FILE,
    # The default gait before the comfort limits (issue 14): lands at −0.56 m/s with 1.9 rad/s
    # of foot rotation and rolls the pelvis to 12.6°. The ankle controller was tuned on it, and
    # the paper-reproduction numbers in docs/ were measured on it: kept to reproduce them.
    "paper": "atalante_paper.json",
}
"""Gait names a ``--gait`` option accepts besides a file path, and their files."""

EXPERIMENT_GAIT = "paper"
"""The gait of the paper reproduction (``exostab experiment``): the one the ankle controller
was tuned on and docs/experiments.md was measured with; the comfort default is one of the
held-out gaits of ``exostab experiment held-out``."""


def default_gait_path() -> Path:
    """Path of the shipped default gait file."""
    return shipped_gait_path("default")


def shipped_gait_path(name: str) -> Path:
    """Path of the shipped gait called ``name`` (a key of :data:`SHIPPED_GAITS`)."""
    return Path(str(resources.files("exostab.gait").joinpath("data", SHIPPED_GAITS[name])))


def gait_path(name: str | Path) -> Path:
    """A shipped gait's name (``default``, ``paper``) → its file; anything else is a path."""
    if isinstance(name, str) and name in SHIPPED_GAITS:
        return shipped_gait_path(name)
    return Path(name)
