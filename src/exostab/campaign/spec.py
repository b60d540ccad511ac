"""Campaign specs: what to run, read from TOML and validated field by field.

A spec names the controller variants, the gait, the model, the reality-gap profile, the ranges
of the parameters sampled per seed (:data:`PARAMETERS`), the number of seeds and the horizon.
Every rollout is then fully determined by (spec, index): see :mod:`exostab.campaign.sampling`.

Example (``configs/campaigns/default.toml`` is the shipped one)::

    name = "ankle-off-vs-on"
    seeds = 50               # seeds per variant; rollouts = seeds × variants
    horizon_steps = 20       # a rollout succeeds when it walks this many steps
    profile = "hardware"     # ideal, hardware, hardware_legacy or a reality-gap TOML (relative to this file)

    [[variants]]
    name = "off"
    components = "off"       # on, off or a comma list of swing_foot_ik, pelvis_loop, cop_filter
    hips = "off"             # optional: on, off or hip_roll, hip_pitch, foot_placement
    # torso_family = "family" # optional: a folder of `exostab gait torso-family` (relative to
    #                         # this file) of the spec's gait; needs standing_calibration in hips
    # controller = "c.toml"   # optional: a controller file (`exostab walk --controller`, relative
    #                         # to this file): its gains, and its ankle / hips where the variant
    #                         # gives none (components is then optional)

    [sample]                 # [min, max] (uniform) or a number (fixed)
    push_peak_force = [0.0, 100.0]

A malformed spec raises a one-line :class:`~exostab.errors.ConfigError` naming the field
(``variants[1].components: ...``, ``sample.push_duration: ...``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from exostab.config_tables import is_finite_number
from exostab.control.controller import COMPONENTS, ControllerConfig
from exostab.control.hip_regulator import HIP_COMPONENTS, canonical_hips
from exostab.errors import ConfigError
from exostab.sim.reality_gap import BUILTIN_GAPS, RealityGap, load_reality_gap
from exostab.user_files import load_toml

DEFAULT_GAIT = "default"
"""The ``gait`` value that selects the shipped gait."""

ROW_FORMAT = 2
"""Version of the result rows (columns and how metrics are computed), part of the spec hash:
bump it when they change, so that a results directory of older rows is not resumed with new
ones."""


@dataclass(frozen=True)
class Parameter:
    """A parameter a campaign can sample: unit (for tables and plots), label, stream (the
    index of its own random stream, fixed forever so that adding a parameter does not change
    the others' draws), bounds (``signed``: may be negative; ``positive``: must be > 0; ``limit``:
    |value| ≤ limit, in ``unit``)."""

    name: str
    unit: str
    label: str
    stream: int
    signed: bool = False
    positive: bool = False
    limit: float = math.inf


PARAMETERS: dict[str, Parameter] = {
    p.name: p
    for p in (
        Parameter("push_peak_force", "N", "push peak force", 0, limit=1.0e4),
        Parameter(
            "push_direction_deg",
            "deg",
            "push direction (0 = forward, 90 = left)",
            1,
            signed=True,
            limit=360.0,
        ),
        Parameter("push_start", "s", "push start time", 2, limit=1.0e4),
        Parameter("push_duration", "s", "push duration", 3, positive=True, limit=100.0),
        Parameter("push_height", "m", "push height above the pelvis origin", 4, signed=True, limit=2.0),
        Parameter("ground_height_std", "m", "ground roughness (tile height std)", 5, limit=0.1),
        Parameter("ground_tilt_max_deg", "deg", "ground tilt (max tile tilt)", 6, limit=45.0),
        Parameter("torso_mass_scale", "-", "user torso mass scale", 7, positive=True, limit=3.0),
        Parameter("torso_com_offset_x", "m", "user COM offset x (forward)", 8, signed=True, limit=0.5),
        Parameter("torso_com_offset_y", "m", "user COM offset y (left)", 9, signed=True, limit=0.5),
        Parameter(
            "flex_stiffness_scale", "-", "joint flexibility stiffness scale", 10, positive=True, limit=100.0
        ),
        Parameter("sensor_noise_scale", "-", "sensor noise and bias scale", 11, limit=100.0),
    )
}
"""Every parameter a ``[sample]`` table may set, in a fixed order (see docs/campaigns.md for
how each one is realised in the simulation)."""

PUSH_PARAMETERS = ("push_peak_force", "push_direction_deg", "push_start", "push_duration", "push_height")


@dataclass(frozen=True)
class Variant:
    """A controller variant: name (unique in the spec), components (``on``, ``off`` or a
    comma list of :data:`~exostab.control.controller.COMPONENTS` in their canonical order) and
    hips (the same for :data:`~exostab.control.hip_regulator.HIP_COMPONENTS`; default ``off``);
    torso_family: the folder of a :mod:`~exostab.gait.torso_family` family of the spec's gait
    ('' for none) and torso_family_sha256, its ``family.json``'s sha256; controller: a
    controller file's path ('' for none) and overrides, its gains as (field, value) pairs in
    the file's order (:mod:`~exostab.control.controller_file`)."""

    name: str
    components: str
    hips: str = "off"
    torso_family: str = ""
    torso_family_sha256: str = ""
    controller: str = ""
    overrides: tuple[tuple[str, Any], ...] = ()

    def canonical(self) -> dict[str, Any]:
        """As hashed: ``hips`` only when on, the torso family (by its index's content) and the
        gains (by their values, sorted by name, not the file's text) only when set, so specs
        without them keep their hash."""
        data: dict[str, Any] = {"name": self.name, "components": self.components}
        if self.hips != "off":
            data["hips"] = self.hips
        if self.torso_family:
            data["torso_family"] = self.torso_family_sha256
        if self.overrides:
            data["controller"] = {
                key: list(v) if isinstance(v, tuple) else v for key, v in sorted(self.overrides)
            }
        return data

    def config(self) -> ControllerConfig:
        """The variant's controller."""
        return ControllerConfig.from_components(self.components, hips=self.hips, **dict(self.overrides))


@dataclass(frozen=True)
class ParameterRange:
    """A sampled parameter: uniform in [low, high] in the parameter's unit (low == high: fixed)."""

    name: str
    low: float
    high: float


@dataclass(frozen=True)
class CampaignSpec:
    """A parsed campaign.

    seed: campaign seed (all rollouts derive from it); seeds: seeds per variant; horizon_steps:
    steps that count as success; max_time [s]: simulated-time cap per rollout (None: the
    walker's default, 1.5 step durations per step + 2 s); model, gait, profile: as written in
    the file; model_source, gait_path: resolved (builtin name or absolute path); gap: the
    loaded reality-gap profile; sample: the sampled ranges in :data:`PARAMETERS` order;
    content_hash: see :func:`spec_hash`.
    """

    name: str
    description: str
    seed: int
    seeds: int
    horizon_steps: int
    max_time: float | None
    model: str
    gait: str
    profile: str
    variants: tuple[Variant, ...]
    sample: tuple[ParameterRange, ...]
    gap: RealityGap
    model_source: str
    gait_path: str
    content_hash: str = ""

    @property
    def rollouts(self) -> int:
        """Total rollouts: seeds × variants."""
        return self.seeds * len(self.variants)

    @property
    def short_hash(self) -> str:
        """The first 12 hex digits of :attr:`content_hash`."""
        return self.content_hash[:12]

    def sampled(self, name: str) -> ParameterRange | None:
        """The range of parameter ``name``, or None when the spec does not sample it."""
        return next((r for r in self.sample if r.name == name), None)

    def canonical(self) -> dict[str, Any]:
        """The parsed spec as plain data, without file locations (what the hash covers besides
        the content of the gait and model files)."""
        return {
            "name": self.name,
            "description": self.description,
            "seed": self.seed,
            "seeds": self.seeds,
            "horizon_steps": self.horizon_steps,
            "max_time": self.max_time,
            "variants": [v.canonical() for v in self.variants],
            "sample": [dataclasses.asdict(r) for r in self.sample],
            "gap": dataclasses.asdict(self.gap),
        }


# --------------------------------------------------------------------------- parsing

_TOP_LEVEL = (
    "name",
    "description",
    "seed",
    "seeds",
    "horizon_steps",
    "max_time",
    "model",
    "gait",
    "profile",
    "variants",
    "sample",
)


MAX_SEEDS = 10_000_000
"""Most seeds per variant, and most rollouts in all (a row per rollout; 10⁷ rollouts of a few
seconds each is already years of CPU time)."""
MAX_HORIZON_STEPS = 100_000
"""Longest horizon [steps] (≈ a day of walking at 1 s per step)."""
MAX_TIME = 1.0e5
"""Longest simulated time per rollout [s]."""
MAX_SEED = 2**63 - 1
"""Largest campaign seed (stored in int64 columns)."""


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _integer(value: Any, where: str, minimum: int, maximum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not minimum <= value <= maximum:
        raise ConfigError(f"{where}: expected an integer in {minimum}..{maximum}, got {_shown(value)}")
    return value


def _string(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(f"{where}: expected a non-empty string, got {value!r}")
    return value.strip()


def parse_components(value: Any, where: str) -> str:
    """``on``, ``off`` or a comma list of components, returned in canonical form."""
    text = _string(value, where)
    if text in ("on", "off"):
        return text
    chosen = [part.strip() for part in text.split(",") if part.strip()]
    unknown = [part for part in chosen if part not in COMPONENTS]
    if unknown or not chosen:
        raise ConfigError(
            f"{where}: expected on, off or a comma list of {', '.join(COMPONENTS)}, got {value!r}"
        )
    return ",".join(name for name in COMPONENTS if name in chosen)


def _hips(value: Any, where: str) -> str:
    """``on``, ``off`` or a comma list of hip components, in canonical form."""
    text = _string(value, where)
    try:
        return canonical_hips(text)
    except ConfigError:
        raise ConfigError(
            f"{where}: expected on, off or a comma list of {', '.join(HIP_COMPONENTS)}, got {value!r}"
        ) from None


def _torso_family(value: Any, base_dir: Path, where: str) -> tuple[str, str]:
    """A torso family's folder resolved against the spec's folder, and its index's sha256."""
    from exostab.gait.torso_family import FAMILY_FILE, file_sha256, load_torso_family

    path = Path(_string(value, where)).expanduser()
    if not path.is_absolute():
        path = base_dir / path
    try:
        family = load_torso_family(path)
    except ConfigError as error:
        raise ConfigError(f"{where}: {error}") from None
    return str(family.directory.resolve()), file_sha256(family.directory / FAMILY_FILE)


def _controller(value: Any, base_dir: Path, where: str):
    """A controller file resolved against the spec's folder, loaded (its errors named ``where``)."""
    from exostab.control.controller_file import load_controller_file

    path = Path(_string(value, where)).expanduser()
    if not path.is_absolute():
        path = base_dir / path
    try:
        return str(path.resolve()), load_controller_file(path)
    except ConfigError as error:
        raise ConfigError(f"{where}: {error}") from None


def _variants(value: Any, base_dir: Path = Path(".")) -> tuple[Variant, ...]:
    if not isinstance(value, list) or not value:
        raise ConfigError(f"variants: expected one or more [[variants]] tables, got {value!r}")
    variants: list[Variant] = []
    for position, table in enumerate(value):
        where = f"variants[{position}]"
        if not isinstance(table, dict):
            raise ConfigError(f"{where}: expected a table with name and components, got {table!r}")
        for key in table:
            if key not in ("name", "components", "hips", "torso_family", "controller"):
                raise ConfigError(
                    f"{where}.{key}: unknown setting (expected name, components, hips, torso_family, "
                    "controller)"
                )
        controller, loaded = (
            _controller(table["controller"], base_dir, f"{where}.controller")
            if "controller" in table
            else ("", None)
        )
        for key in ("name", "components"):
            if key not in table and not (key == "components" and loaded is not None):
                raise ConfigError(f"{where}.{key}: missing (required)")
        name = _string(table["name"], f"{where}.name")
        if any(v.name == name for v in variants):
            raise ConfigError(f"{where}.name: duplicate variant name {name!r}")
        family, family_sha = (
            _torso_family(table["torso_family"], base_dir, f"{where}.torso_family")
            if "torso_family" in table
            else ("", "")
        )
        # The variant's own components and hips win over the controller file's, as the
        # command line's do.
        file_ankle, file_hips = (loaded.ankle, loaded.hips) if loaded is not None else (None, None)
        components = table.get("components", file_ankle or "on")
        hips = table.get("hips", file_hips or "off")
        variant = Variant(
            name=name,
            components=parse_components(components, f"{where}.components"),
            hips=_hips(hips, f"{where}.hips"),
            torso_family=family,
            torso_family_sha256=family_sha,
            controller=controller,
            overrides=tuple(loaded.overrides.items()) if loaded is not None else (),
        )
        try:
            variant.config()
        except ConfigError as error:
            raise ConfigError(f"{where}: {error}") from None
        variants.append(variant)
    return tuple(variants)


def _sample(value: Any) -> tuple[ParameterRange, ...]:
    if not isinstance(value, dict):
        raise ConfigError(f"sample: expected a table of parameter ranges, got {value!r}")
    ranges = {}
    for key, raw in value.items():
        where = f"sample.{key}"
        if key not in PARAMETERS:
            raise ConfigError(f"{where}: unknown parameter (expected one of {', '.join(PARAMETERS)})")
        parameter = PARAMETERS[key]
        if is_finite_number(raw):
            low = high = float(raw)
        elif isinstance(raw, list) and len(raw) == 2 and all(is_finite_number(v) for v in raw):
            low, high = float(raw[0]), float(raw[1])
        else:
            raise ConfigError(f"{where}: expected [min, max] or a number in [{parameter.unit}], got {raw!r}")
        if low > high:
            raise ConfigError(f"{where}: expected [min, max] with min <= max, got {raw!r}")
        if parameter.positive and low <= 0:
            raise ConfigError(f"{where}: expected positive numbers in [{parameter.unit}], got {raw!r}")
        if not parameter.signed and low < 0:
            raise ConfigError(f"{where}: expected non-negative numbers in [{parameter.unit}], got {raw!r}")
        if max(abs(low), abs(high)) > parameter.limit:
            raise ConfigError(
                f"{where}: expected values within ±{parameter.limit:g} {parameter.unit}, got {_shown(raw)}"
            )
        ranges[key] = ParameterRange(name=key, low=low, high=high)
    if any(name in ranges for name in PUSH_PARAMETERS) and "push_peak_force" not in ranges:
        raise ConfigError("sample.push_peak_force: missing (required when any other push_* parameter is set)")
    return tuple(ranges[name] for name in PARAMETERS if name in ranges)


def _resolve(value: str, base_dir: Path, builtins: tuple[str, ...], where: str) -> str:
    """A builtin name as is; a file path resolved against the spec's folder (must exist)."""
    if value in builtins:
        return value
    path = Path(value).expanduser()
    if not path.is_absolute():
        path = base_dir / path
    if not path.is_file():
        raise ConfigError(
            f"{where}: expected one of {', '.join(builtins)} or an existing file, got {value!r}"
        )
    return str(path.resolve())


def parse_campaign_spec(data: dict[str, Any], base_dir: Path | str = ".") -> CampaignSpec:
    """A :class:`CampaignSpec` from parsed TOML; relative file names are resolved against
    ``base_dir``. Loads the model, gait and profile to validate them and to hash their content.
    Raises a one-line :class:`ConfigError` naming the field."""
    from exostab.gait.gait_file import load_gait
    from exostab.gait.library import SHIPPED_GAITS, shipped_gait_path
    from exostab.model.description import BUILTIN_MODELS, load_description

    base_dir = Path(base_dir)
    for key in data:
        if key not in _TOP_LEVEL:
            raise ConfigError(f"{key}: unknown setting (expected one of {', '.join(_TOP_LEVEL)})")
    for key in ("name", "seeds", "horizon_steps", "variants"):
        if key not in data:
            raise ConfigError(f"{key}: missing (required)")
    name = _string(data["name"], "name")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(f"description: expected a string, got {description!r}")
    seed = _integer(data.get("seed", 0), "seed", 0, MAX_SEED)
    seeds = _integer(data["seeds"], "seeds", 1, MAX_SEEDS)
    horizon = _integer(data["horizon_steps"], "horizon_steps", 1, MAX_HORIZON_STEPS)
    max_time = data.get("max_time")
    if max_time is not None and not (is_finite_number(max_time) and 0 < max_time <= MAX_TIME):
        raise ConfigError(
            f"max_time: expected a positive number of at most {MAX_TIME:g} s, got {_shown(max_time)}"
        )
    variants = _variants(data["variants"], base_dir)
    if seeds * len(variants) > MAX_SEEDS:
        raise ConfigError(
            f"seeds: expected seeds × variants ≤ {MAX_SEEDS} rollouts, got {seeds} × {len(variants)}"
        )
    sample = _sample(data.get("sample", {}))

    model = _string(data.get("model", "atalante_loaded"), "model")
    model_source = _resolve(model, base_dir, tuple(BUILTIN_MODELS), "model")
    try:
        exo = load_description(model_source)
    except ConfigError as error:
        raise ConfigError(f"model: {error}") from None
    gait = _string(data.get("gait", DEFAULT_GAIT), "gait")
    gait_path = (
        str(shipped_gait_path(gait))
        if gait in SHIPPED_GAITS
        else _resolve(gait, base_dir, tuple(SHIPPED_GAITS), "gait")
    )
    try:
        load_gait(gait_path, exo.joint_names)
    except ConfigError as error:
        raise ConfigError(f"gait: {error}") from None
    profile = _string(data.get("profile", "hardware"), "profile")
    profile_source = _resolve(profile, base_dir, BUILTIN_GAPS, "profile")
    try:
        gap = load_reality_gap(profile_source)
    except ConfigError as error:
        raise ConfigError(f"profile: {error}") from None

    spec = CampaignSpec(
        name=name,
        description=description,
        seed=seed,
        seeds=seeds,
        horizon_steps=horizon,
        max_time=float(max_time) if max_time is not None else None,
        model=model,
        gait=gait,
        profile=profile,
        variants=variants,
        sample=sample,
        gap=gap,
        model_source=model_source,
        gait_path=gait_path,
    )
    return dataclasses.replace(spec, content_hash=spec_hash(spec, exo.content_hash()))


def load_campaign_spec(path: str | Path) -> CampaignSpec:
    """Read and validate a campaign TOML file (see the module docstring)."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"spec: expected a campaign TOML file, got {str(path)!r} (no such file)")
    return parse_campaign_spec(load_toml(path, "spec"), base_dir=path.parent)


def spec_hash(spec: CampaignSpec, description_hash: str) -> str:
    """SHA-256 of the canonical JSON of the parsed spec (incl. the full reality-gap profile),
    the gait file's bytes, the model description's content hash and :data:`ROW_FORMAT`: two
    specs with the same hash produce the same rows (with the same simulator code)."""
    gait_digest = hashlib.sha256(Path(spec.gait_path).read_bytes()).hexdigest()
    document = {
        "spec": spec.canonical(),
        "gait_sha256": gait_digest,
        "model_hash": description_hash,
        "row_format": ROW_FORMAT,
    }
    canonical = json.dumps(document, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()
