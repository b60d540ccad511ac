"""The ATALANTE + user model: one description (TOML) → MJCF, URDF, Pinocchio, adam/CasADi.

Main entry points: :func:`load_description`, :func:`build_mujoco_model`, :func:`mjcf_string`,
:func:`urdf_string`; the free-flyer conventions are in :mod:`exostab.model.floating_base`.
"""

from exostab.model.description import BUILTIN_MODELS, ExoDescription, load_description
from exostab.model.mjcf import build_mujoco_model, mjcf_string
from exostab.model.urdf import urdf_string

__all__ = [
    "BUILTIN_MODELS",
    "ExoDescription",
    "build_mujoco_model",
    "load_description",
    "mjcf_string",
    "urdf_string",
]
