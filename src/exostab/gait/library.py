"""Gaits shipped with exostab."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

DEFAULT_GAIT_FILE = "atalante_default.json"
"""The default gait: made by the package's own optimiser for ``atalante_loaded`` with
``configs/default_gait.toml`` (the exact command is in the file's ``provenance``)."""


def default_gait_path() -> Path:
    """Path of the shipped default gait file."""
    return Path(str(resources.files("exostab.gait").joinpath("data", DEFAULT_GAIT_FILE)))
