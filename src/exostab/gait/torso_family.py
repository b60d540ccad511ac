"""A torso-mass family of one gait: the gait's own NLP re-solved on the model with the user's
torso heavier, one gait per mass factor (ours, issue 11; not in the paper).

Why: on the ``hardware`` profile the walks that fall are mostly those of a heavy user torso. With
every other draw of the seed kept and the torso set to 1.2 × its mass, 22 % of the dev seeds walk
30 steps on the paper gait, and 82–88 % on the paper gait's problem re-solved for that torso; at
0.8 × the mass, 98 % walk on the paper gait itself (docs/control.md, "A gait for the user's
weight"). The standing calibration measures the weight the soles carry
(:attr:`~exostab.control.standing_calibration.StandingCalibration.weight_ratio`), so the walk can
pick the family member nearest to the user it measured (:func:`torso_mass_scale_estimate`,
:meth:`TorsoFamily.nearest`) before the first step, if the family covers it
(:meth:`TorsoFamily.covers`; otherwise it walks the gait itself). A clinic would solve such a family once per
gait (≈ 15 s per member here) and select from it at every fitting.

The problem of every member is the base gait's own: the constraints recorded in the gait file
and the transcription of its ``provenance`` (limits and cost terms that the record predates are
off: :data:`~exostab.gait.settings.LEGACY_UNCONSTRAINED`,
:data:`~exostab.gait.settings.LEGACY_TRANSCRIPTION`), on the base model with the ``torso`` body's
mass and inertia scaled (:meth:`~exostab.model.description.ExoDescription.with_body_mass_scaled`,
COM in place). Re-solved at factor 1 it gives the shipped paper gait back (the slow test checks
it); the member at factor 1 is the base gait itself, not a re-solve.

What it assumes: the user differs from the model by the torso alone (as the reality gap's mass
effect does). The calibration measures the weight, not where it is: a ``patient`` plant heavier in
the legs too reads as a heavier torso, and on its member walked far fewer steps than on the gait
itself. :meth:`TorsoFamily.covers` keeps such readings beyond the members on the gait; within them
the family gained nothing for that plant (docs/control.md).

The default factors are 1 to 1.2 only: lighter members, tried on ``hardware`` seeds 500–599, made
light users fall more than the base gait did (docs/control.md), so a family without them leaves a
lighter user on the base gait.

Layout: a directory with ``family.json`` (:data:`FAMILY_FORMAT`: the base gait's label, its
sha256, the model name, per member the mass factor, the gait file, its sha256 and the solver's
status) and one gait file per converged member; the index is rewritten atomically after every
member, so a stopped run leaves what it solved.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from exostab.atomic_io import write_text_atomic
from exostab.errors import ConfigError, ExostabError
from exostab.gait.gait_file import Gait, gait_json_text, load_gait, save_gait
from exostab.gait.provenance import gait_provenance, model_record
from exostab.gait.settings import (
    GaitConstraints,
    Transcription,
    constraints_from_dict,
    transcription_from_dict,
)
from exostab.model.description import ExoDescription
from exostab.output_paths import check_output_dir

logger = logging.getLogger(__name__)

TORSO_BODY = "torso"
"""The body whose mass the family varies: the user's pelvis, trunk, arms and head (the reality
gap's mass effect scales the same body)."""
FAMILY_FILE = "family.json"
FAMILY_FORMAT = "exostab-torso-family"
FAMILY_FORMAT_VERSION = 1
DEFAULT_SCALES = (1.0, 1.05, 1.1, 1.15, 1.2)
"""Torso mass factors [-] of a family by default (a member per 5 %, ≈ 2.6 kg on the 51 kg torso,
up to the ``hardware`` profile's heaviest draw)."""
SCALE_RANGE = (0.5, 2.0)
"""Accepted torso mass factors [-]."""


def torso_mass_scale_estimate(
    weight_ratio: float, description: ExoDescription, body: str = TORSO_BODY
) -> float:
    """The torso mass factor [-] that explains a measured weight: ``weight_ratio`` (the soles'
    load over the model's weight, from the standing calibration) with all of the difference put
    on ``body``: 1 + (w − 1) · M / m_torso. The exoskeleton's own mass is known; the user's legs
    are assumed as modelled."""
    return 1.0 + (weight_ratio - 1.0) * description.total_mass / description.body(body).inertial.mass


def torso_scaled(description: ExoDescription, scale: float) -> ExoDescription:
    """``description`` with the torso's mass and inertia × ``scale`` (COM in place): the model a
    family member is solved on (its gait records this model's hash)."""
    return description.with_body_mass_scaled(
        TORSO_BODY,
        scale,
        name=f"{description.name}-torso-x{scale:.4g}",
        title=f"{description.title} (torso mass ×{scale:.4g})",
    )


def gait_problem_settings(gait: Gait) -> tuple[GaitConstraints, Transcription]:
    """The constraints and transcription ``gait`` was solved with (its file's ``constraints`` and
    its provenance's ``transcription``). Raises :class:`ConfigError` when the gait does not record
    them (e.g. a gait imported from FROST)."""
    transcription = (gait.provenance or {}).get("transcription")
    if not gait.constraints or not isinstance(transcription, dict):
        raise ConfigError(
            "gait: expected the constraints and the provenance transcription it was solved with "
            "(a gait made by exostab gait optimize); this gait does not record them"
        )
    return constraints_from_dict(gait.constraints), transcription_from_dict(transcription)


def check_made_for(gait: Gait, description: ExoDescription) -> None:
    """Raises :class:`ConfigError` when ``gait`` records another model than ``description``: its
    own problem (:func:`gait_problem_settings`) is re-solved on the model it was made for."""
    if gait.model_hash and gait.model_hash != description.content_hash():
        raise ConfigError(
            f"gait: made for model {gait.model_name!r} (another content hash than "
            f"{description.name!r}); its problem is re-solved on the model it was made for"
        )


def file_sha256(path: Path) -> str:
    """SHA-256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


@dataclass(frozen=True)
class FamilyMember:
    """One member: torso_mass_scale [-]; file: its gait file name in the family directory (None
    when the solve failed); sha256 of that file; status: the solver's ('base' for the base
    gait); iterations, solve_time [s] of the solve (0 for the base)."""

    torso_mass_scale: float
    file: str | None
    sha256: str | None
    status: str
    iterations: int = 0
    solve_time: float = 0.0

    @property
    def usable(self) -> bool:
        """It has a gait file."""
        return self.file is not None

    def to_json(self) -> dict[str, Any]:
        return {
            "torso_mass_scale": self.torso_mass_scale,
            "file": self.file,
            "sha256": self.sha256,
            "status": self.status,
            "iterations": self.iterations,
            "solve_time": round(self.solve_time, 3),
        }


@dataclass(frozen=True)
class TorsoFamily:
    """A family on disk (:func:`load_torso_family`, :func:`solve_torso_family`): its directory,
    the base gait's label and sha256, the model's name, the members by increasing factor."""

    directory: Path
    base: str
    base_sha256: str
    model_name: str
    members: tuple[FamilyMember, ...]

    def nearest(self, torso_mass_scale: float) -> FamilyMember:
        """The usable member whose factor is nearest to ``torso_mass_scale`` (the lower one on a
        tie)."""
        usable = [member for member in self.members if member.usable]
        return min(usable, key=lambda m: (abs(m.torso_mass_scale - torso_mass_scale), m.torso_mass_scale))

    def covers(self, torso_mass_scale: float) -> bool:
        """``torso_mass_scale`` lies within the usable members' factors, give or take half the
        closest spacing between two of them. Beyond it (a heavier user whose weight is not all in
        the torso, e.g. a 90 kg patient who reads as a torso × 1.5–2.0) the walk keeps the base
        gait: there the × 1.2 member walked fewer steps than the gait itself (docs/control.md)."""
        scales = sorted(member.torso_mass_scale for member in self.members if member.usable)
        if len(scales) < 2:
            return torso_mass_scale == scales[0]
        margin = 0.5 * min(b - a for a, b in zip(scales[:-1], scales[1:], strict=True))
        return scales[0] - margin <= torso_mass_scale <= scales[-1] + margin

    def base_member(self) -> FamilyMember:
        """The member that is the base gait (factor 1)."""
        return next(member for member in self.members if member.status == "base")

    def is_base(self, gait: Gait) -> bool:
        """``gait`` is the family's base gait (its file's bytes, as :func:`save_gait` writes it)."""
        return hashlib.sha256(gait_json_text(gait).encode()).hexdigest() == self.base_sha256

    def gait(self, member: FamilyMember, joint_names: Sequence[str]) -> Gait:
        """``member``'s gait, after checking its file is the one the index recorded."""
        path = self.directory / str(member.file)
        if file_sha256(path) != member.sha256:
            raise ConfigError(f"{path}: its sha256 is not the one {FAMILY_FILE} recorded (changed since)")
        return load_gait(path, joint_names)

    def summary(self) -> dict[str, Any]:
        """JSON-ready index (the ``family.json`` document)."""
        return {
            "format": FAMILY_FORMAT,
            "format_version": FAMILY_FORMAT_VERSION,
            "base": self.base,
            "base_sha256": self.base_sha256,
            "model": self.model_name,
            "body": TORSO_BODY,
            "members": [member.to_json() for member in self.members],
        }


def _write_index(family: TorsoFamily) -> None:
    write_text_atomic(family.directory / FAMILY_FILE, json.dumps(family.summary(), indent=1) + "\n")


def check_scales(scales: Sequence[float]) -> tuple[float, ...]:
    """Sorted factors, each in :data:`SCALE_RANGE`, no duplicate, 1 among them (the base);
    :class:`ConfigError` otherwise."""
    low, high = SCALE_RANGE
    for scale in scales:
        if not (math.isfinite(scale) and low <= scale <= high):
            raise ConfigError(f"scales: expected torso mass factors in [{low}, {high}], got {scale!r}")
    ordered = tuple(sorted(float(scale) for scale in scales))
    if len(set(ordered)) != len(ordered):
        raise ConfigError(f"scales: expected distinct factors, got {list(ordered)}")
    if 1.0 not in ordered:
        raise ConfigError(f"scales: expected 1 among the factors (the base gait itself), got {list(ordered)}")
    return ordered


Solve = Callable[[ExoDescription, GaitConstraints, Transcription, Gait, dict], Any]
"""(description, constraints, transcription, warm start, provenance) → a result with
``success``, ``status``, ``iterations``, ``solve_time`` and ``gait``
(:func:`exostab.gait.collocation.optimize_gait`'s :class:`GaitResult`)."""


def _default_solve(description, constraints, transcription, warm_start, provenance):
    # Imported here: CasADi takes ≈ 1 s to load, and loading a family does not need it.
    from exostab.gait.collocation import optimize_gait

    return optimize_gait(description, constraints, transcription, warm_start, provenance)


def solve_torso_family(
    description: ExoDescription,
    base_gait: Gait,
    base_label: str,
    out_dir: str | Path,
    scales: Sequence[float] = DEFAULT_SCALES,
    *,
    command: str = "exostab gait torso-family",
    solve: Solve | None = None,
    progress: Callable[[FamilyMember], None] | None = None,
) -> TorsoFamily:
    """Solve ``base_gait``'s problem (:func:`gait_problem_settings`) on ``description`` with the
    torso scaled by each factor of ``scales`` and write the family to ``out_dir`` (see the module
    docstring). Members are solved outward from 1, each warm-started from the nearest member
    already solved; a failed solve is a member without a file, not the end of the run.
    ``progress(member)`` is called after each. Raises :class:`ConfigError` for bad factors, a gait
    without its settings or a gait of another model, and
    :class:`~exostab.errors.OutputError` for an ``out_dir`` that cannot be a results folder."""
    ordered = check_scales(scales)
    constraints, transcription = gait_problem_settings(base_gait)
    check_made_for(base_gait, description)
    out = check_output_dir(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    solve = solve or _default_solve
    base_file = "torso_1.00.json"
    save_gait(base_gait, out / base_file)
    base_sha = file_sha256(out / base_file)
    members = {1.0: FamilyMember(1.0, base_file, base_sha, "base")}
    gaits = {1.0: base_gait}
    family = TorsoFamily(out, base_label, base_sha, description.name, tuple(members.values()))
    _write_index(family)
    if progress is not None:
        progress(members[1.0])
    for scale in sorted((s for s in ordered if s != 1.0), key=lambda s: (abs(s - 1.0), s)):
        warm_scale = min(gaits, key=lambda s: (abs(s - scale), s))
        scaled = torso_scaled(description, scale)
        provenance = gait_provenance(
            model_record(scaled, f"{description.name} with the {TORSO_BODY} mass ×{scale:.4g}"),
            constraints,
            transcription,
            command,
            torso_family={"base": base_label, "base_sha256": base_sha, "torso_mass_scale": scale},
            warm_start=f"torso factor {warm_scale:.4g}",
        )
        started = time.perf_counter()
        try:
            result = solve(scaled, constraints, transcription, gaits[warm_scale], provenance)
        except ExostabError as error:
            logger.warning("torso factor %.4g: %s", scale, error)
            member = FamilyMember(scale, None, None, f"error: {error}", 0, time.perf_counter() - started)
        else:
            if result.success:
                name = f"torso_{scale:.2f}.json"
                save_gait(result.gait, out / name)
                gaits[scale] = result.gait
                member = FamilyMember(
                    scale, name, file_sha256(out / name), result.status, result.iterations, result.solve_time
                )
            else:
                member = FamilyMember(scale, None, None, result.status, result.iterations, result.solve_time)
        members[scale] = member
        family = TorsoFamily(
            out, base_label, base_sha, description.name, tuple(members[s] for s in sorted(members))
        )
        _write_index(family)
        logger.info("torso factor %.4g: %s", scale, member.status)
        if progress is not None:
            progress(member)
    return family


def _field(document: dict, key: str, kind: type | tuple[type, ...], where: str) -> Any:
    if key not in document:
        raise ConfigError(f"{where}.{key}: missing (required)")
    value = document[key]
    if not isinstance(value, kind) or isinstance(value, bool):
        raise ConfigError(f"{where}.{key}: expected {getattr(kind, '__name__', kind)}, got {value!r}")
    return value


def load_torso_family(path: str | Path) -> TorsoFamily:
    """The family in directory ``path`` (or its ``family.json``), checked: format and version,
    factors in :data:`SCALE_RANGE` and distinct, a base member at 1, every listed gait file
    present. Raises :class:`ConfigError` with one line naming the field otherwise."""
    path = Path(path)
    index = path if path.name == FAMILY_FILE else path / FAMILY_FILE
    if not index.is_file():
        raise ConfigError(f"torso family: expected a directory with {FAMILY_FILE}, got {str(path)!r}")
    try:
        document = json.loads(index.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ConfigError(f"{index}: not valid JSON ({error})") from None
    where = str(index)
    if not isinstance(document, dict) or document.get("format") != FAMILY_FORMAT:
        raise ConfigError(f"{where}.format: expected {FAMILY_FORMAT!r}")
    if document.get("format_version") != FAMILY_FORMAT_VERSION:
        raise ConfigError(
            f"{where}.format_version: expected {FAMILY_FORMAT_VERSION}, "
            f"got {document.get('format_version')!r}"
        )
    members = []
    for i, item in enumerate(_field(document, "members", list, where)):
        at = f"{where}.members[{i}]"
        if not isinstance(item, dict):
            raise ConfigError(f"{at}: expected an object, got {item!r}")
        scale = float(_field(item, "torso_mass_scale", (int, float), at))
        status = _field(item, "status", str, at)
        file = item.get("file")
        sha = item.get("sha256")
        if file is not None:
            if not isinstance(file, str) or Path(file).name != file:
                raise ConfigError(f"{at}.file: expected a file name in the family directory, got {file!r}")
            if not (index.parent / file).is_file():
                raise ConfigError(f"{at}.file: {index.parent / file} does not exist")
            if not isinstance(sha, str):
                raise ConfigError(f"{at}.sha256: expected the gait file's sha256, got {sha!r}")
        members.append(
            FamilyMember(
                scale,
                file,
                sha,
                status,
                int(item.get("iterations", 0)),
                float(item.get("solve_time", 0.0)),
            )
        )
    check_scales([member.torso_mass_scale for member in members])
    members.sort(key=lambda member: member.torso_mass_scale)
    base = [member for member in members if member.torso_mass_scale == 1.0][0]
    if base.status != "base" or not base.usable:
        raise ConfigError(f"{where}.members: expected the member at factor 1 to be the base gait ('base')")
    return TorsoFamily(
        index.parent,
        _field(document, "base", str, where),
        _field(document, "base_sha256", str, where),
        _field(document, "model", str, where),
        tuple(members),
    )
