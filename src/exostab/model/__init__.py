"""The ATALANTE + user model: one description (TOML) → MJCF, URDF, Pinocchio, adam/CasADi.

Main entry points: :func:`load_description`, :func:`build_mujoco_model`, :func:`mjcf_string`,
:func:`urdf_string`; the free-flyer conventions are in :mod:`exostab.model.floating_base`.

The MuJoCo- and URDF-side names are resolved lazily (PEP 562), so that importing the
description (as the controller does) never loads MuJoCo.
"""

from typing import Any

from exostab.model.description import BUILTIN_MODELS, ExoDescription, load_description

_LAZY = {
    "build_mujoco_model": "exostab.model.mjcf",
    "mjcf_string": "exostab.model.mjcf",
    "urdf_string": "exostab.model.urdf",
}

__all__ = [
    "BUILTIN_MODELS",
    "ExoDescription",
    "build_mujoco_model",
    "load_description",
    "mjcf_string",
    "urdf_string",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'exostab.model' has no attribute {name!r}")
