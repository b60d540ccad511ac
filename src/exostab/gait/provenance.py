"""The ``provenance`` block of a gait file made by the optimiser: what it was made from.

Every gait the package writes (``exostab gait optimize``, ``exostab gait library``) records the
model it was made for and the settings it was made with, each by a hash and in full:

- ``model``: ``source`` (the ``--model`` value: a built-in name, ``patient`` or a file), the
  patient's ``user_mass`` [kg] and ``user_height`` [m] for ``patient``, the description's
  ``name`` and ``content_hash`` (:meth:`~exostab.model.description.ExoDescription.content_hash`);
- ``model_hash``: that content hash again, at the top, beside
- ``config_hash``: :func:`~exostab.gait.settings.config_hash` of the resolved constraints
  (the step targets of the gait included) and transcription;
- ``constraints``, ``transcription``: the resolved settings themselves.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

from exostab import __version__
from exostab.gait.settings import GaitConstraints, Transcription, config_hash, constraints_record
from exostab.model.description import ExoDescription


def model_record(
    description: ExoDescription,
    source: str,
    user_mass: float | None = None,
    user_height: float | None = None,
) -> dict[str, Any]:
    """The ``model`` entry: ``source`` as given on the command line, the patient's mass [kg] and
    height [m] (only when ``source`` is ``patient``), the description's name and content hash."""
    record: dict[str, Any] = {"source": source}
    if user_mass is not None:
        record["user_mass"] = user_mass
    if user_height is not None:
        record["user_height"] = user_height
    record.update(name=description.name, content_hash=description.content_hash())
    return record


def settings_record(value: Any) -> dict[str, Any]:
    """A settings dataclass as a JSON-ready table (tuples become lists)."""
    return {key: list(item) if isinstance(item, tuple) else item for key, item in asdict(value).items()}


def gait_provenance(
    model: dict[str, Any],
    constraints: GaitConstraints,
    transcription: Transcription,
    command: str,
    **extra: Any,
) -> dict[str, Any]:
    """The provenance block (see the module docstring) for a gait of ``model``
    (:func:`model_record`) made with these settings by ``command``; ``extra`` entries are added
    as they are (config file, warm start, ...)."""
    return {
        "command": command,
        "model": model,
        "model_hash": model["content_hash"],
        "config_hash": config_hash(constraints, transcription),
        "constraints": constraints_record(constraints),
        "transcription": settings_record(transcription),
        **extra,
        "exostab_version": __version__,
    }
