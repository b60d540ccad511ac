"""Patient-tailored gaits: a library of gaits over a grid of users × step lengths × durations.

:func:`solve_library` solves one gait per :class:`LibraryPoint` on the patient model of its
user (:func:`exostab.model.patient.patient_description`), with warm starts:

- per user, one problem is built and one :class:`~exostab.gait.collocation.GaitSolver` created;
  step length and duration are NLP parameters, so every (length, duration) of that user is a
  re-solve of the same solver, warm-started from the primal–dual solution of the nearest point of
  that user already solved (:func:`nearest`, distances in :data:`DISTANCE_SCALES`);
- the first point of a user starts from the initial guess of the nearest gait solved for an
  earlier user (or the seed gait, by default the shipped one, for the first user).

A failed solve is an entry with its status (and no file), not the end of the run. Each
converged gait is written atomically to ``<out>/<point.file_name>``; the index
``<out>/index.json`` (:data:`INDEX_FORMAT`) is rewritten atomically after every point, so a run
that is stopped leaves an index of what it has done. Each gait's ``provenance`` holds the
model and config hashes (:mod:`exostab.gait.provenance`).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from exostab.atomic_io import write_text_atomic
from exostab.errors import ConfigError, ExostabError
from exostab.gait.gait_file import Gait, save_gait
from exostab.gait.provenance import gait_provenance, model_record, settings_record
from exostab.gait.settings import BOUNDS, GaitConstraints, Transcription, config_hash
from exostab.model.description import ExoDescription
from exostab.model.patient import HEIGHT_RANGE, MASS_RANGE, Patient, patient_description

logger = logging.getLogger(__name__)

INDEX_FILE = "index.json"
INDEX_FORMAT = "exostab-gait-library"
INDEX_FORMAT_VERSION = 1

MAX_POINTS = 1000
"""Most grid points of one library (≈ 1–2 h of solves at a few seconds each)."""

DISTANCE_SCALES = {"user_mass": 10.0, "user_height": 0.10, "step_length": 0.02, "step_duration": 0.1}
"""Units of the distance between grid points [kg, m, m, s]: 10 kg of user mass counts as much as
10 cm of stature, 2 cm of step length or 0.1 s of step duration. An assumption (about one grid
step of a typical library each), not a measurement; it only chooses which solved neighbour a
solve starts from, and the optimum it converges to does not depend on it beyond IPOPT's
tolerance (barring another local optimum)."""


@dataclass(frozen=True)
class LibraryPoint:
    """One gait of the library: the user's mass [kg] and height [m], the step length [m] and
    duration [s] (the step width is the constraints')."""

    user_mass: float
    user_height: float
    step_length: float
    step_duration: float

    @property
    def user(self) -> tuple[float, float]:
        """(mass [kg], height [m])."""
        return (self.user_mass, self.user_height)

    @property
    def file_name(self) -> str:
        """The gait's file name in the library folder, e.g.
        ``patient_65.8kg_1.75m_L0.120m_T1.00s.json``."""
        return (
            f"patient_{self.user_mass:g}kg_{self.user_height:g}m_"
            f"L{self.step_length:.3f}m_T{self.step_duration:.2f}s.json"
        )

    def as_dict(self) -> dict[str, float]:
        """JSON-ready fields."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class LibraryGrid:
    """The grid: users as (mass [kg], height [m]) pairs, step lengths [m], step durations [s].

    Values are checked on construction (one-line :class:`ConfigError`): users within the
    patient model's ranges, lengths and durations within the optimiser config's
    :data:`~exostab.gait.settings.BOUNDS` (durations > 0), no repeated value, at most
    :data:`MAX_POINTS` points.
    """

    users: tuple[tuple[float, float], ...]
    step_lengths: tuple[float, ...]
    step_durations: tuple[float, ...]

    def __post_init__(self) -> None:
        for name in ("users", "step_lengths", "step_durations"):
            values = getattr(self, name)
            if not values:
                raise ConfigError(f"{name}: expected at least one value")
            if len(set(values)) != len(values):
                raise ConfigError(f"{name}: expected distinct values, got {list(values)}")
        for mass, height in self.users:
            for label, value, (low, high), unit in (
                ("mass", mass, MASS_RANGE, "kg"),
                ("height", height, HEIGHT_RANGE, "m"),
            ):
                if not (math.isfinite(value) and low <= value <= high):
                    raise ConfigError(
                        f"users: expected a {label} in [{low:g}, {high:g}] {unit}, got {value!r}"
                    )
        for name, values, key in (
            ("step_lengths", self.step_lengths, "step_length"),
            ("step_durations", self.step_durations, "step_duration"),
        ):
            low, high = BOUNDS[key]
            for value in values:
                if not (math.isfinite(value) and low <= value <= high) or (
                    key == "step_duration" and value <= 0
                ):
                    interval = f"(0, {high:g}] s" if key == "step_duration" else f"[{low:g}, {high:g}] m"
                    raise ConfigError(f"{name}: expected values in {interval}, got {value!r}")
        count = len(self.users) * len(self.step_lengths) * len(self.step_durations)
        if count > MAX_POINTS:
            raise ConfigError(f"grid: expected at most {MAX_POINTS} points, got {count}")
        names = [point.file_name for point in self.points()]
        if len(set(names)) != count:
            clash = next(name for name in names if names.count(name) > 1)
            raise ConfigError(
                f"grid: two points would share the file {clash} (values closer than the names' "
                "precision: mass and height to 6 digits, step length to 1 mm, duration to 10 ms)"
            )

    def points(self) -> list[LibraryPoint]:
        """Every point, user by user (in the given order), then by step length, then duration."""
        return [
            LibraryPoint(mass, height, length, duration)
            for mass, height in self.users
            for length in self.step_lengths
            for duration in self.step_durations
        ]


def distance(a: LibraryPoint, b: LibraryPoint) -> float:
    """Distance between two grid points in the units of :data:`DISTANCE_SCALES`."""
    return math.sqrt(
        sum(((getattr(a, key) - getattr(b, key)) / scale) ** 2 for key, scale in DISTANCE_SCALES.items())
    )


def nearest(point: LibraryPoint, candidates: Sequence[LibraryPoint]) -> LibraryPoint | None:
    """The candidate nearest to ``point`` (:func:`distance`; the first one on a tie), or None."""
    return min(candidates, key=lambda other: distance(point, other), default=None)


@dataclass(frozen=True)
class LibraryEntry:
    """The outcome of one grid point.

    status: IPOPT's return status (or ``error: <message>`` if the solve raised); success;
    file: the gait's file name in the library folder (None if not converged); iterations; cost
    (the NLP's, ∫‖u‖² dt + the pelvis term, by default [N²·m²·s]); max_violation; solve_time,
    build_time [s] (build_time: problem build + solver creation, counted on the first point
    of each user, 0 on the re-solves); warm_start: what the solve started from; model_name,
    model_hash, config_hash: the gait's provenance hashes.
    """

    point: LibraryPoint
    status: str
    success: bool
    file: str | None
    iterations: int
    cost: float
    max_violation: float
    solve_time: float
    build_time: float
    warm_start: str
    model_name: str
    model_hash: str
    config_hash: str
    check_passed: bool | None = None
    check_failing: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready fields (the point's fields inline; a non-finite number as None)."""
        row = {**self.point.as_dict(), **dataclasses.asdict(self)}
        del row["point"]
        row["check_failing"] = list(self.check_failing)
        for key, value in row.items():
            if isinstance(value, float) and not math.isfinite(value):
                row[key] = None
        return row


@dataclass(frozen=True)
class LibraryResult:
    """All entries (grid order), the index path, and the total wall time [s]."""

    entries: tuple[LibraryEntry, ...]
    index: Path
    total_time: float
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def solved(self) -> int:
        """Entries that converged."""
        return sum(entry.success for entry in self.entries)


def _describe(point: LibraryPoint) -> str:
    return (
        f"{point.user_mass:g} kg / {point.user_height:g} m, L {point.step_length:g} m, "
        f"T {point.step_duration:g} s"
    )


def write_index(out_dir: Path, entries: Sequence[LibraryEntry], metadata: dict[str, Any]) -> Path:
    """Write ``<out_dir>/index.json`` atomically: the metadata and one row per entry."""
    document = {
        "format": INDEX_FORMAT,
        "format_version": INDEX_FORMAT_VERSION,
        **metadata,
        "entries": [entry.as_dict() for entry in entries],
    }
    return write_text_atomic(out_dir / INDEX_FILE, json.dumps(document, indent=1, sort_keys=True) + "\n")


SolverFactory = Callable[..., Any]


def solve_library(
    grid: LibraryGrid,
    out_dir: str | Path,
    constraints: GaitConstraints | None = None,
    transcription: Transcription | None = None,
    seed_gait: Gait | None = None,
    *,
    command: str = "exostab gait library",
    config_file: str | None = None,
    seed_label: str | None = None,
    derivatives: str = "structured",
    progress: Callable[[int, int, LibraryEntry], None] | None = None,
    solver_factory: SolverFactory | None = None,
    check: bool = True,
) -> LibraryResult:
    """Solve every point of ``grid`` (see the module docstring) and write the gaits and the
    index into ``out_dir``.

    constraints, transcription: the settings (default: the defaults); each point replaces the
    step length and duration, and IPOPT is run silent (``print_level`` 0). seed_gait: the
    initial guess of the first user's first point (None: the kinematic guess; the CLI passes
    the shipped gait); seed_label names it in the index. progress(done, total, entry) after
    each point. solver_factory(description, constraints, transcription, warm_start_gait) → an
    object with ``solve(step_length=, step_duration=, warm=, provenance=)`` returning a
    :class:`~exostab.gait.collocation.GaitResult` and a ``build_time`` [s] attribute (default:
    build the problem and a :class:`~exostab.gait.collocation.GaitSolver`; tests pass a fake).
    check: run the independent check (:func:`exostab.gait.check.check_gait`, ≈ 5 s) on every
    converged gait and record its verdict (a gait that fails it is still written).
    """
    start = time.perf_counter()
    out_dir = Path(out_dir)
    constraints = constraints or GaitConstraints()
    transcription = dataclasses.replace(transcription or Transcription(), print_level=0)
    factory = solver_factory or _default_solver_factory(derivatives)
    points = grid.points()
    metadata = {
        "command": command,
        "config_file": config_file,
        "base_config_hash": config_hash(constraints, transcription),
        "constraints": settings_record(constraints),
        "transcription": settings_record(transcription),
        "grid": {
            "users": [list(user) for user in grid.users],
            "step_lengths": list(grid.step_lengths),
            "step_durations": list(grid.step_durations),
        },
        "seed_gait": seed_label,
    }
    entries: list[LibraryEntry] = []
    gaits: dict[LibraryPoint, Gait] = {}
    for user in grid.users:
        user_points = [point for point in points if point.user == user]
        description = patient_description(Patient(mass=user[0], height=user[1]))
        model = model_record(description, "patient", user_mass=user[0], user_height=user[1])
        # The first point starts from the nearest gait of an earlier user, or the seed gait.
        first = user_points[0]
        previous = nearest(first, list(gaits))
        start_gait = gaits[previous] if previous is not None else seed_gait
        start_label = (
            f"initial guess from the gait of {_describe(previous)}"
            if previous is not None
            else ("initial guess from the seed gait" if seed_gait is not None else "kinematic initial guess")
        )
        solver = None
        build_error = ""
        build_time = 0.0
        try:
            solver = factory(
                description,
                dataclasses.replace(
                    constraints, step_length=first.step_length, step_duration=first.step_duration
                ),
                transcription,
                start_gait,
            )
            build_time = float(getattr(solver, "build_time", 0.0))
        except (ExostabError, RuntimeError) as error:
            build_error = f"error: {error}"
            logger.warning("gait library: building the problem of %s failed: %s", _describe(first), error)
        results: dict[LibraryPoint, Any] = {}
        for index, point in enumerate(user_points):
            targets = dataclasses.replace(
                constraints, step_length=point.step_length, step_duration=point.step_duration
            )
            point_hash = config_hash(targets, transcription)
            neighbour = nearest(point, list(results))
            warm = results[neighbour] if neighbour is not None else None
            warm_label = f"warm start from {_describe(neighbour)}" if neighbour is not None else start_label
            provenance = gait_provenance(
                model,
                targets,
                transcription,
                command,
                config_file=config_file,
                library_point=point.as_dict(),
                warm_start=warm_label,
                derivatives=derivatives,
            )
            entry_build_time = build_time if index == 0 else 0.0
            if solver is None:
                entry = _failed_entry(point, build_error, warm_label, model, point_hash, entry_build_time)
            else:
                try:
                    result = solver.solve(
                        step_length=point.step_length,
                        step_duration=point.step_duration,
                        warm=warm,
                        provenance=provenance,
                    )
                except (ExostabError, RuntimeError) as error:
                    logger.warning("gait library: the solve of %s failed: %s", _describe(point), error)
                    entry = _failed_entry(
                        point, f"error: {error}", warm_label, model, point_hash, entry_build_time
                    )
                else:
                    file, verdict = None, (None, ())
                    if result.success:
                        save_gait(result.gait, out_dir / point.file_name)
                        file = point.file_name
                        results[point] = result
                        gaits[point] = result.gait
                        if check:
                            verdict = _check(result.gait, description)
                    entry = LibraryEntry(
                        point=point,
                        status=result.status,
                        success=result.success,
                        file=file,
                        iterations=result.iterations,
                        cost=result.cost,
                        max_violation=result.max_violation,
                        solve_time=result.solve_time,
                        build_time=entry_build_time,
                        warm_start=warm_label,
                        model_name=model["name"],
                        model_hash=model["content_hash"],
                        config_hash=point_hash,
                        check_passed=verdict[0],
                        check_failing=verdict[1],
                    )
            entries.append(entry)
            logger.info("gait library: %s: %s in %.1f s", _describe(point), entry.status, entry.solve_time)
            metadata["total_time_s"] = time.perf_counter() - start
            index_path = write_index(out_dir, entries, metadata)
            if progress is not None:
                progress(len(entries), len(points), entry)
        del solver  # its derivative functions hold hundreds of MB
    return LibraryResult(tuple(entries), index_path, time.perf_counter() - start, metadata)


def _check(gait: Gait, description: ExoDescription) -> tuple[bool, tuple[str, ...]]:
    """The independent check's verdict on ``gait`` and its failing items."""
    from exostab.gait.check import check_gait

    report = check_gait(gait, description)
    failing = tuple(
        f"{item.name}[{item.domain}]: {item.value:.4g} vs {item.limit:.4g} {item.unit}"
        if item.domain
        else f"{item.name}: {item.value:.4g} vs {item.limit:.4g} {item.unit}"
        for item in report.items
        if not item.passed
    )
    return report.passed, failing


def _failed_entry(
    point: LibraryPoint,
    status: str,
    warm_label: str,
    model: dict[str, Any],
    point_hash: str,
    build_time: float,
) -> LibraryEntry:
    return LibraryEntry(
        point=point,
        status=status,
        success=False,
        file=None,
        iterations=0,
        cost=math.nan,
        max_violation=math.nan,
        solve_time=0.0,
        build_time=build_time,
        warm_start=warm_label,
        model_name=model["name"],
        model_hash=model["content_hash"],
        config_hash=point_hash,
    )


class _ProblemSolver:
    """The default solver of a user: the built problem and its GaitSolver (created once)."""

    def __init__(
        self,
        description: ExoDescription,
        constraints: GaitConstraints,
        transcription: Transcription,
        warm_start: Gait | None,
        derivatives: str,
    ) -> None:
        from exostab.gait.collocation import GaitSolver, build_gait_problem

        if warm_start is not None and warm_start.hybrid_form != transcription.hybrid_form:
            warm_start = None  # a seed of the other hybrid form cannot seed this problem
        problem = build_gait_problem(description, constraints, transcription, warm_start)
        self.solver = GaitSolver(problem, derivatives=derivatives)
        self.build_time = problem.build_time + self.solver.creation_time

    def solve(self, **arguments: Any) -> Any:
        return self.solver.solve(**arguments)


def _default_solver_factory(derivatives: str) -> SolverFactory:
    def factory(
        description: ExoDescription,
        constraints: GaitConstraints,
        transcription: Transcription,
        warm_start: Gait | None,
    ) -> _ProblemSolver:
        return _ProblemSolver(description, constraints, transcription, warm_start, derivatives)

    return factory


def load_library_index(path: str | Path) -> dict[str, Any]:
    """Read a library's ``index.json`` (a folder is read as its index); raises
    :class:`ConfigError` if it is not one."""
    from exostab.user_files import load_json

    path = Path(path)
    if path.is_dir():
        path = path / INDEX_FILE
    document = load_json(path, "library index")
    if not isinstance(document, dict) or document.get("format") != INDEX_FORMAT:
        raise ConfigError(f"{path}: expected a gait library index (format {INDEX_FORMAT!r})")
    if not isinstance(document.get("entries"), list):
        raise ConfigError(f"{path}.entries: expected a list")
    return document
