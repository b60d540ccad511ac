"""exostab: stabilization of lower-limb exoskeletons through active ankle compensation.

Data flow of the package (one subpackage per stage):

- :mod:`exostab.model`: the ATALANTE + user description and the MuJoCo / URDF /
  Pinocchio / adam models generated from it;
- :mod:`exostab.experiments`: the paper's analyses and experiments;
- :mod:`exostab.cli`: the command-line edge (argument parsing, TOML loading, printing).
"""

from __future__ import annotations

import logging
import os

# Headless by default: MuJoCo picks its OpenGL backend when it is first imported, so this must
# happen before any exostab module imports mujoco (an explicit MUJOCO_GL is respected).
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

from exostab.errors import ConfigError, ExostabError, ModelError

__version__ = "0.1.0"

logger = logging.getLogger("exostab")
logger.addHandler(logging.NullHandler())

__all__ = ["ConfigError", "ExostabError", "ModelError", "__version__", "logger"]
