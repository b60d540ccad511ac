"""Helpers shared by the command modules of the ``exostab`` command line.

The ``--json`` flag and its printer, progress bars, the ``--model`` arguments and the model
description they select, and the ``default``-or-file gait argument.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from exostab.control.controller_file import ControllerFile
    from exostab.gait.gait_file import Gait
    from exostab.model.description import ExoDescription

PATIENT_MODEL = "patient"
"""``--model`` value of the empty exoskeleton worn by the de Leva manikin."""


def bounded_int(low: int, high: int) -> Callable[[str], int]:
    """An argparse ``type``: an integer in ``low..high`` (else argparse's one-line usage error)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer in {low}..{high}, got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected an integer in {low}..{high}, got {text!r}")
        return value

    return parse


def bounded_float(low: float, high: float) -> Callable[[str], float]:
    """An argparse ``type``: a finite number in [``low``, ``high``]."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected a number in [{low:g}, {high:g}], got {text!r}"
            ) from None
        if not low <= value <= high:  # NaN fails too
            raise argparse.ArgumentTypeError(f"expected a number in [{low:g}, {high:g}], got {text!r}")
        return value

    return parse


HIP_CHOICES = (
    "hip_roll, hip_pitch, foot_placement, posture_trim, feedforward, swing_reach, standing_calibration, "
    "calibration_shift, phase_lock, heading, swing_level, swing_flat, forward_lean"
)
"""The ``--hips`` components for help texts (kept equal to
:data:`exostab.control.hip_regulator.HIP_COMPONENTS` by a test; spelled out so that building
the parser does not import the controller)."""
MAX_STEPS = 100_000
"""Most steps of one walk (≈ a day of walking)."""
MAX_SEED = 2**63 - 1
"""Largest seed."""
MAX_WORKERS = 1024
"""Most worker processes."""


def add_json(parser: argparse.ArgumentParser) -> None:
    """The ``--json`` flag: print one JSON object as the last line of output."""
    parser.add_argument("--json", action="store_true", help="print a JSON object as the last line")


def emit_json(payload: dict[str, Any]) -> None:
    """Print ``payload`` as one JSON line (keys sorted)."""
    print(json.dumps(payload, sort_keys=True))


def progress_bar(total: float, unit: str, description: str, initial: float = 0):
    """A tqdm bar on stderr (rate and ETA; hidden when stderr is not a terminal)."""
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        unit=unit,
        desc=description,
        leave=False,
        dynamic_ncols=True,
        disable=None,
    )


def add_controller_argument(parser: argparse.ArgumentParser, help: str) -> None:
    """``--controller FILE``: a controller TOML (:mod:`exostab.control.controller_file`)."""
    parser.add_argument("--controller", help=help)


def load_controller_argument(args: argparse.Namespace) -> ControllerFile:
    """The ``--controller`` file (an empty one without it); ``args.hips``, and ``args.ankle`` if
    the command has one, take the file's where the command line gave none (they stay None when
    neither did)."""
    from exostab.control.controller_file import ControllerFile, load_controller_file

    loaded = load_controller_file(args.controller) if args.controller else ControllerFile(None, None, {})
    if getattr(args, "ankle", "") is None:
        args.ankle = loaded.ankle
    if args.hips is None:
        args.hips = loaded.hips
    return loaded


def add_model_arguments(parser: argparse.ArgumentParser) -> None:
    """``--model``, ``--user-mass`` [kg] and ``--user-height`` [m]; read by :func:`model_description`."""
    parser.add_argument(
        "--model",
        default="atalante_loaded",
        help="atalante_loaded (default), atalante_empty, patient (empty exo + de Leva manikin), "
        "or a model TOML file",
    )
    parser.add_argument(
        "--user-mass",
        type=float,
        default=65.8,
        help="user mass in kg for --model patient (default 65.8 = 145 lb)",
    )
    parser.add_argument(
        "--user-height", type=float, default=1.75, help="user stature in m for --model patient (default 1.75)"
    )


def model_description(args: argparse.Namespace) -> ExoDescription:
    """The model selected by the arguments of :func:`add_model_arguments`."""
    from exostab.model.description import load_description

    if args.model == PATIENT_MODEL:
        from exostab.model.patient import Patient, patient_description

        return patient_description(Patient(mass=args.user_mass, height=args.user_height))
    return load_description(args.model)


def gait_path(name: str) -> Path:
    """A shipped gait's name (``default``, ``paper``) → its file; anything else is a path."""
    from exostab.gait.library import gait_path as resolve

    return resolve(name)


def load_gait_argument(name: str, description: ExoDescription) -> Gait:
    """The gait named by a gait argument (see :func:`gait_path`), for the joints of ``description``."""
    from exostab.gait.gait_file import load_gait

    return load_gait(gait_path(name), description.joint_names)
