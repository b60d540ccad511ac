"""Settings of the gait optimisation: the paper's constraints (Sec. II-B) and the transcription.

Both are frozen dataclasses with the issue's defaults; :func:`load_gait_config` reads them from
a TOML file with ``[constraints]`` and ``[transcription]`` tables (any field may be omitted).
The same :class:`GaitConstraints` are what ``exostab gait check`` verifies a gait against.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from exostab.config_tables import canonical_hash, override_dataclass
from exostab.errors import ConfigError
from exostab.user_files import load_toml

if TYPE_CHECKING:
    from exostab.model.description import Foot


@dataclass(frozen=True)
class GaitConstraints:
    """Physical constraints and targets of a walking gait.

    step_duration [s]; step_length, step_width [m] (stance-to-swing sole origin at impact,
    along and across the walking direction); friction_coefficient μ [-] (Fx² + Fy² ≤ μ² Fz²);
    min_normal_force [N] (Fz ≥ it: the paper's Fz > 0 with a margin);
    cop_length, cop_width [m]: the COP rectangle, centred at ``cop_center``: 'ankle' (under the
    ankle, paper Fig. 4; the default) or 'sole' (the sole box's centre, e.g. FROST's "within 80 %
    of the sole"), see :func:`cop_centre_in_sole`;
    yaw_moment_ratio [m]: |Mz| ≤ ratio · Fz;
    clearance_min, clearance_max [m]: swing-sole height at mid-step ≥ min, everywhere ≤ max;
    swing_sole_clearance [m]: every bottom corner of the swing sole ≥ this × 4τ(1 − τ) (the
    whole sole clears the floor, by half this at τ = 0.15 and 0.85);
    impact_vertical_speed [m/s]: (min, max) of the swing sole's vertical velocity at impact;
    impact_horizontal_speed_max [m/s]; impact_angular_speed_max [rad/s]: the swing foot's
    angular speed just before impact (the paper's "healthier for the device" strike; 0.25 m/s
    and 0.1 rad/s are what FROST gaits of this robot land with);
    liftoff_vertical_speed [m/s]: (min, max) at τ = 0;
    liftoff_horizontal_speed_max [m/s]; pelvis_roll_max, pelvis_pitch_max, pelvis_yaw_max [rad];
    joint_range_margin [rad]: kept from the model's joint limits.
    """

    step_duration: float = 1.0
    step_length: float = 0.12
    step_width: float = 0.29
    friction_coefficient: float = 0.6
    min_normal_force: float = 50.0
    cop_length: float = 0.096
    cop_width: float = 0.036
    yaw_moment_ratio: float = 0.02
    clearance_min: float = 0.065
    clearance_max: float = 0.10
    swing_sole_clearance: float = 0.03
    impact_vertical_speed: tuple[float, float] = (-0.25, -0.05)
    impact_horizontal_speed_max: float = 0.1
    impact_angular_speed_max: float = 0.1
    liftoff_vertical_speed: tuple[float, float] = (0.0, 0.8)
    liftoff_horizontal_speed_max: float = 0.2
    pelvis_roll_max: float = 0.08726646259971647  # 5°
    pelvis_pitch_max: float = 0.3490658503988659  # 20°
    pelvis_yaw_max: float = 0.2617993877991494  # 15°
    joint_range_margin: float = 0.01
    cop_center: str = "ankle"

    def __post_init__(self) -> None:
        if self.cop_center not in COP_CENTERS:
            raise ConfigError(
                f"constraints.cop_center: expected one of {', '.join(COP_CENTERS)}, got {self.cop_center!r}"
            )


COP_CENTERS = ("ankle", "sole")
"""Where the COP rectangle of :class:`GaitConstraints` is centred (:func:`cop_centre_in_sole`)."""


def cop_centre_in_sole(constraints: GaitConstraints, foot: Foot) -> np.ndarray:
    """Centre (x, y) [m] of the COP rectangle in ``foot``'s sole frame: the ankle
    (``foot.position_ankle_in_sole``) or the sole box's centre (the sole frame's origin)."""
    if constraints.cop_center == "sole":
        return np.zeros(2)
    return np.asarray(foot.position_ankle_in_sole[:2], dtype=float).copy()


COSTS = ("torque_squared", "normalized_torque_squared", "joint_acceleration_squared")
COLLOCATIONS = ("hermite_simpson", "trapezoidal")
HESSIANS = ("exact", "limited-memory")
HYBRID_FORMS = ("symmetric_one_domain", "two_domain")


@dataclass(frozen=True)
class Transcription:
    """How the gait problem is transcribed and solved.

    intervals: collocation intervals per domain; collocation: 'hermite_simpson' or
    'trapezoidal'; bezier_degree of the outputs; cost: one of :data:`COSTS`; hessian: IPOPT's
    'exact' or 'limited-memory'; max_iterations, tolerance: IPOPT's; print_level: IPOPT's
    (0 silent … 5 one line per iteration); hybrid_form: 'symmetric_one_domain' or 'two_domain';
    base_orientation_weight [N²·m²/rad²]: adds ``weight · ∫ (roll² + pitch² + yaw²) dt`` to the
    cost, so the optimiser does not buy torque savings with a swaying pelvis (the ankle
    controller tracks the pelvis orientation of the gait); jerk_weight [N²·m²·s⁶/rad²]: adds
    ``weight · ∫ ‖d³q/dt³‖² dt`` over the 12 joints (smooth joint motion for the user and the
    drives; the joints are Bezier polynomials, so their jerk is exact); constraint_backoff [-]: fraction by
    which inequality limits are tightened at the collocation points, so that they still hold
    between points (``exostab gait check`` verifies the nominal limits on a dense resampling);
    expand: let CasADi expand the NLP to scalar expressions: iterations about 5× faster, but
    about 25 s more to create the solver (worth it for many re-solves of one problem).
    """

    intervals: int = 12
    collocation: str = "hermite_simpson"
    bezier_degree: int = 7
    cost: str = "torque_squared"
    hessian: str = "exact"
    max_iterations: int = 1000
    tolerance: float = 1e-6
    print_level: int = 5
    hybrid_form: str = "symmetric_one_domain"
    base_orientation_weight: float = 1.0e5
    jerk_weight: float = 0.05
    constraint_backoff: float = 0.05
    expand: bool = False

    def __post_init__(self) -> None:
        for name, allowed in (
            ("collocation", COLLOCATIONS),
            ("cost", COSTS),
            ("hessian", HESSIANS),
            ("hybrid_form", HYBRID_FORMS),
        ):
            value = getattr(self, name)
            if value not in allowed:
                raise ConfigError(
                    f"transcription.{name}: expected one of {', '.join(allowed)}, got {value!r}"
                )
        if not 2 <= self.intervals <= 200:
            raise ConfigError(f"transcription.intervals: expected 2..200, got {self.intervals!r}")
        if not 0.0 <= self.constraint_backoff < 0.5:
            value = self.constraint_backoff
            raise ConfigError(f"transcription.constraint_backoff: expected 0 <= value < 0.5, got {value!r}")
        if not 3 <= self.bezier_degree <= 15:
            raise ConfigError(f"transcription.bezier_degree: expected 3..15, got {self.bezier_degree!r}")


_SIGNED = {"step_length", "impact_vertical_speed", "liftoff_vertical_speed"}
_POSITIVE = {"step_duration", "step_width", "friction_coefficient", "cop_length", "cop_width", "tolerance"}

_HALF_TURN = math.pi / 2
BOUNDS: dict[str, tuple[float, float]] = {
    # GaitConstraints: a walking step of a person-sized exoskeleton. Human steps last 0.5–1.5 s,
    # are < 1 m long and wide; the sole is ≈ 0.28 × 0.12 m; friction coefficients of real floors
    # are < 2; a 100 kg robot weighs ≈ 1000 N.
    "step_duration": (0.0, 10.0),
    "step_length": (-1.0, 1.0),
    "step_width": (0.0, 1.0),
    "friction_coefficient": (0.0, 5.0),
    "min_normal_force": (0.0, 1.0e4),
    "cop_length": (0.0, 0.5),
    "cop_width": (0.0, 0.5),
    "yaw_moment_ratio": (0.0, 1.0),
    "clearance_min": (0.0, 0.5),
    "clearance_max": (0.0, 1.0),
    "swing_sole_clearance": (0.0, 0.5),
    "impact_vertical_speed": (-10.0, 10.0),
    "impact_horizontal_speed_max": (0.0, 10.0),
    "impact_angular_speed_max": (0.0, 100.0),
    "liftoff_vertical_speed": (-10.0, 10.0),
    "liftoff_horizontal_speed_max": (0.0, 10.0),
    "pelvis_roll_max": (0.0, _HALF_TURN),
    "pelvis_pitch_max": (0.0, _HALF_TURN),
    "pelvis_yaw_max": (0.0, _HALF_TURN),
    "joint_range_margin": (0.0, 0.5),
    # Transcription (intervals, bezier_degree and constraint_backoff are checked by the class).
    "max_iterations": (1, 100_000),
    "tolerance": (0.0, 1.0),
    "print_level": (0, 12),
    "base_orientation_weight": (0.0, 1.0e12),
    "jerk_weight": (0.0, 1.0e12),
}
"""Inclusive bounds of the settings a TOML file may give (``step_duration`` must also be > 0:
a zero-length step reached CasADi as a division by zero)."""


def _coerce(cls: type, table: dict[str, Any], section: str) -> Any:
    return _override(cls(), table, section)


def constraints_changed(constraints: GaitConstraints, table: dict[str, Any], section: str) -> GaitConstraints:
    """``constraints`` with the fields of ``table`` replaced, checked as a TOML file's
    ``[constraints]`` table is (one-line :class:`ConfigError` naming ``section.field``)."""
    return _override(constraints, table, section)


def _override(instance: Any, table: dict[str, Any], section: str) -> Any:
    settings = override_dataclass(instance, table, section, signed=_SIGNED, positive=_POSITIVE, bounds=BOUNDS)
    if isinstance(settings, GaitConstraints) and settings.clearance_min > settings.clearance_max:
        raise ConfigError(
            f"{section}.clearance_min: expected at most clearance_max ({settings.clearance_max!r} m), "
            f"got {settings.clearance_min!r}"
        )
    return settings


def backed_off(constraints: GaitConstraints, fraction: float) -> GaitConstraints:
    """``constraints`` with every inequality limit tightened by ``fraction`` (targets kept)."""
    keep = 1.0 - fraction
    low, high = constraints.impact_vertical_speed
    span = high - low
    lift_low, lift_high = constraints.liftoff_vertical_speed
    lift_span = lift_high - lift_low
    clearance_span = constraints.clearance_max - constraints.clearance_min
    return dataclasses.replace(
        constraints,
        friction_coefficient=constraints.friction_coefficient * keep,
        min_normal_force=constraints.min_normal_force / keep,
        cop_length=constraints.cop_length * keep,
        cop_width=constraints.cop_width * keep,
        yaw_moment_ratio=constraints.yaw_moment_ratio * keep,
        clearance_min=constraints.clearance_min + fraction * clearance_span / 2,
        clearance_max=constraints.clearance_max - fraction * clearance_span / 2,
        impact_vertical_speed=(low + fraction * span / 2, high - fraction * span / 2),
        impact_horizontal_speed_max=constraints.impact_horizontal_speed_max * keep,
        impact_angular_speed_max=constraints.impact_angular_speed_max * keep,
        liftoff_vertical_speed=(lift_low + fraction * lift_span / 2, lift_high - fraction * lift_span / 2),
        liftoff_horizontal_speed_max=constraints.liftoff_horizontal_speed_max * keep,
        pelvis_roll_max=constraints.pelvis_roll_max * keep,
        pelvis_pitch_max=constraints.pelvis_pitch_max * keep,
        pelvis_yaw_max=constraints.pelvis_yaw_max * keep,
    )


LEGACY_UNCONSTRAINED: dict[str, float] = {"impact_angular_speed_max": math.inf, "swing_sole_clearance": 0.0}
"""Limits added after gait files were first written: a gait file's ``constraints`` table
without them was solved without them, so reading it back leaves them unconstrained (checking
such a gait against today's default would report a limit it was never asked to meet)."""


def constraints_from_dict(table: dict[str, Any]) -> GaitConstraints:
    """:class:`GaitConstraints` from a gait file's ``constraints`` table (limits the table
    predates: :data:`LEGACY_UNCONSTRAINED`)."""
    constraints = _coerce(GaitConstraints, table, "constraints")
    missing = {name: value for name, value in LEGACY_UNCONSTRAINED.items() if name not in table}
    return dataclasses.replace(constraints, **missing) if missing else constraints


def constraints_record(constraints: GaitConstraints) -> dict[str, Any]:
    """``constraints`` as a gait file's JSON table (tuples as lists), the inverse of
    :func:`constraints_from_dict`: a limit at its :data:`LEGACY_UNCONSTRAINED` value (off) is left
    out, which reads back as off; JSON has no infinity to write it with."""
    return {
        key: list(value) if isinstance(value, tuple) else value
        for key, value in dataclasses.asdict(constraints).items()
        if not (key in LEGACY_UNCONSTRAINED and value == LEGACY_UNCONSTRAINED[key])
    }


LEGACY_TRANSCRIPTION: dict[str, float] = {"jerk_weight": 0.0}
"""Cost terms added after gait files were first written: a recorded ``transcription`` without
them was solved without them (its problem re-solved with today's default would be another)."""


def transcription_from_dict(table: dict[str, Any]) -> Transcription:
    """:class:`Transcription` from a gait's recorded ``transcription`` table (its provenance):
    cost terms the table predates are off (:data:`LEGACY_TRANSCRIPTION`)."""
    return _coerce(Transcription, {**LEGACY_TRANSCRIPTION, **table}, "transcription")


def load_gait_config(path: str | Path | None) -> tuple[GaitConstraints, Transcription]:
    """Read ``[constraints]`` and ``[transcription]`` from a TOML file (None → defaults)."""
    if path is None:
        return GaitConstraints(), Transcription()
    path = Path(path)
    data = load_toml(path, "config")
    unknown = sorted(set(data) - {"constraints", "transcription"})
    if unknown:
        raise ConfigError(f"{path}: unknown table [{unknown[0]}] (expected [constraints], [transcription])")
    return (
        _coerce(GaitConstraints, data.get("constraints", {}), "constraints"),
        _coerce(Transcription, data.get("transcription", {}), "transcription"),
    )


HASH_OMITTED_AT: dict[str, Any] = {"cop_center": "ankle"}
"""Settings left out of :func:`config_hash` when they have this value: options added after
gaits were made, whose value here leaves the problem as it was (so the hash stays too)."""

HASH_IGNORED = ("print_level",)
"""Transcription settings that do not shape the gait (IPOPT's log verbosity)."""


def config_hash(constraints: GaitConstraints, transcription: Transcription) -> str:
    """SHA-256 of the resolved settings: :func:`~exostab.config_tables.canonical_hash` (as the
    model's content hash) of every constraint and transcription field, without
    :data:`HASH_IGNORED` and the :data:`HASH_OMITTED_AT` values. Two gaits with the same config
    hash and model hash were made from the same problem."""
    document = {
        section: {
            key: value
            for key, value in dataclasses.asdict(settings).items()
            if key not in HASH_IGNORED and not (key in HASH_OMITTED_AT and value == HASH_OMITTED_AT[key])
        }
        for section, settings in (("constraints", constraints), ("transcription", transcription))
    }
    return canonical_hash(document)
