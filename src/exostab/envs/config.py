"""Settings of the ``ExoWalk-v0`` environment (:mod:`exostab.envs.exo_walk`): frozen dataclasses,
read from TOML (:func:`load_env_config`) or given as keyword arguments to ``gymnasium.make``.

TOML layout (every key optional; the defaults are those below)::

    profile = "hardware"      # reality gap: ideal, hardware, ..., or a TOML file
    policy_rate = 100.0       # [Hz] env steps per simulated second
    max_steps = 20            # gait steps (impacts) before truncation

    [action]
    mode = "residual_targets"
    joints = "hips,ankles"

    [reward]
    progress = 1.0

    [pushes]
    probability = 0.5
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from exostab.config_tables import override_dataclass
from exostab.errors import ConfigError

ACTION_MODES = ("residual_targets", "residual_torques", "torques")
"""How an action in [-1, 1] becomes torques (:class:`ActionConfig`)."""

JOINT_GROUPS = ("hips", "knees", "ankles")
"""Joint groups an action can drive, by the joint names' ``Hip``/``Knee``/``Ankle``."""

PHYSICS_RATE = 1000.0
"""[Hz] the physics step and the controller's tick (``exostab walk``'s 1 ms)."""


@dataclass(frozen=True)
class ActionConfig:
    """mode: ``residual_targets`` (default): the action shifts the joint targets of the
    ``joints`` by ``scale`` [rad] per unit, realised as ``kp · Δq`` [N·m] added to the
    controller's torques (kp: the controller's joint gains; the controller itself is not
    changed); ``residual_torques``: adds ``scale`` × the torque limit per unit; ``torques``: the
    joints' torques are ``scale`` × the torque limit per unit, the controller's are discarded
    for them (it still runs: the observation's phase and stance are its estimate). The sum is
    clipped to the torque limits. joints: a comma list of ``hips`` (frontal, transverse,
    sagittal), ``knees``, ``ankles`` (sagittal, Henke), or ``all``. scale: None takes the mode's
    default, :data:`DEFAULT_SCALES`."""

    mode: str = "residual_targets"
    joints: str = "hips,ankles"
    scale: float | None = None

    def __post_init__(self) -> None:
        if self.mode not in ACTION_MODES:
            raise ConfigError(f"action.mode: expected one of {', '.join(ACTION_MODES)}, got {self.mode!r}")
        self.groups()  # validates joints
        if self.scale is not None and not (math.isfinite(self.scale) and self.scale > 0):
            raise ConfigError(f"action.scale: expected a number > 0, got {self.scale!r}")

    def groups(self) -> tuple[str, ...]:
        """The joint groups the action drives."""
        names = tuple(name.strip() for name in self.joints.split(",") if name.strip())
        if names == ("all",):
            return JOINT_GROUPS
        unknown = [name for name in names if name not in JOINT_GROUPS]
        if unknown or not names:
            raise ConfigError(
                f"action.joints: expected a comma list of {', '.join(JOINT_GROUPS)} or 'all', "
                f"got {self.joints!r}"
            )
        return names

    @property
    def resolved_scale(self) -> float:
        """``scale``, or the mode's default."""
        return self.scale if self.scale is not None else DEFAULT_SCALES[self.mode]


DEFAULT_SCALES = {"residual_targets": 0.02, "residual_torques": 0.1, "torques": 1.0}
"""Action scale per mode: 0.02 rad (1.1°) of target shift per unit, which at the shipped gains
(kp 2 500–41 000 N·m/rad) is 50–820 N·m: the ankles get a third to a half of their limits, the
hips reach theirs; 0.1 of the torque limit per unit for torque residuals; the full limit for raw
torques."""


@dataclass(frozen=True)
class RewardConfig:
    """Reward per env step of duration ``dt`` [s] (weights per second, so that the return does
    not depend on the policy rate)::

        r = dt · ( progress · v_x
                 + tracking · exp(−(e_roll² + e_pitch²) / tracking_scale²)
                 − torque · mean_j (τ_j / τ_max,j)² )
            − fall · [the step ended in a fall]

    v_x [m/s]: the pelvis's forward (world x) displacement over the step / dt; e_roll, e_pitch
    [rad]: the true pelvis orientation minus the gait's (the controller's desired), at the end of
    the step; τ [N·m]: the commanded torques, the mean over joints averaged over the step's ticks.
    Defaults: progress 1 per m/s (the shipped gait's 0.12 m steps in 1 s: 0.12 per second);
    tracking 0.5 with tracking_scale 0.1 rad (the kernel is 0.99 at the compensated walk's
    typical 0.01 rad of error, 0.37 at 0.1 rad, 0.02 at 0.2 rad); torque 0.05 (at
    20–30 % of the limits, 0.002–0.005 per second: a tie-breaker, not a goal); fall 0: a fall
    already forfeits the positive tracking term of every later step."""

    progress: float = 1.0
    tracking: float = 0.5
    tracking_scale: float = 0.1
    torque: float = 0.05
    fall: float = 0.0


@dataclass(frozen=True)
class PushSampling:
    """Random pushes drawn at each reset (``np_random``): with ``probability`` one half-sine push
    on the pelvis (:class:`~exostab.sim.push.Push`) of peak ``force`` [N], ``duration`` [s],
    ``start`` [s] (simulated time from the episode's start) drawn uniformly in their ranges and a
    heading uniform in [0, 2π). Defaults: the robustness campaign's ranges (configs/campaigns),
    probability 0 (no push unless asked)."""

    probability: float = 0.0
    force: tuple[float, float] = (0.0, 120.0)
    duration: tuple[float, float] = (0.1, 0.3)
    start: tuple[float, float] = (1.0, 12.0)

    def __post_init__(self) -> None:
        if not 0.0 <= self.probability <= 1.0:
            raise ConfigError(f"pushes.probability: expected a number in [0, 1], got {self.probability!r}")
        if self.duration[0] <= 0:
            raise ConfigError(f"pushes.duration: expected durations > 0 [s], got {self.duration!r}")


@dataclass(frozen=True)
class EnvConfig:
    """The environment: the closed loop of ``exostab walk`` with its arguments (gait, model,
    ankle and hip components, reality-gap profile), plus the env's own settings.

    gait: file or ``default``; model: as ``--model`` (``atalante_loaded``, ``atalante_empty``,
    ``patient`` with user_mass [kg] and user_height [m], or a TOML file); ankle, hips: the
    controller components (as ``walk --ankle/--hips``); profile: the reality gap sampled at each
    reset; policy_rate [Hz]: env steps per simulated second, 100–1000 and a divisor of the 1 kHz
    controller/physics rate (the action is held for ``1000 / policy_rate`` ticks); max_steps:
    truncation after this many gait steps; max_time [s]: truncation then (None: the walker's
    1.5 step durations per step + 2 s); compiled: the compiled controller (as the walk);
    action, reward, pushes: see their classes."""

    gait: str = "default"
    model: str = "atalante_loaded"
    user_mass: float = 65.8
    user_height: float = 1.75
    ankle: str = "on"
    hips: str = "off"
    profile: str = "hardware"
    policy_rate: float = 100.0
    max_steps: int = 20
    max_time: float | None = None
    compiled: bool = True
    action: ActionConfig = field(default_factory=ActionConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    pushes: PushSampling = field(default_factory=PushSampling)

    def __post_init__(self) -> None:
        ticks = PHYSICS_RATE / self.policy_rate if self.policy_rate > 0 else math.inf
        if not (100.0 <= self.policy_rate <= PHYSICS_RATE and abs(ticks - round(ticks)) < 1e-9):
            raise ConfigError(
                "policy_rate: expected a rate in [Hz] between 100 and 1000 that divides 1000 "
                f"(1000, 500, 333.33.., 250, 200, ..., 100), got {self.policy_rate!r}"
            )
        if self.max_steps < 1:
            raise ConfigError(f"max_steps: expected an integer ≥ 1, got {self.max_steps!r}")

    @property
    def ticks_per_step(self) -> int:
        """Controller (and physics) ticks per env step."""
        return int(round(PHYSICS_RATE / self.policy_rate))

    def replace(self, **changes: Any) -> EnvConfig:
        """A copy with ``changes``; ``action``, ``reward`` and ``pushes`` may be given as dicts of
        their fields (e.g. from ``gymnasium.make(..., action={"mode": "torques"})``)."""
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise ConfigError(f"env: unknown setting(s) {', '.join(sorted(unknown))}")
        for name in ("action", "reward", "pushes"):
            if isinstance(changes.get(name), dict):
                changes[name] = override_dataclass(getattr(self, name), _lists(changes[name]), name)
        return dataclasses.replace(self, **changes)


def _lists(table: dict[str, Any]) -> dict[str, Any]:
    """Tuples as TOML lists (what :func:`override_dataclass` parses)."""
    return {key: list(value) if isinstance(value, tuple) else value for key, value in table.items()}


def parse_env_config(data: dict[str, Any]) -> EnvConfig:
    """An :class:`EnvConfig` from a parsed TOML table (layout in the module docstring)."""
    config = EnvConfig()
    data = dict(data)
    nested = {name: data.pop(name) for name in ("action", "reward", "pushes") if name in data}
    top = override_dataclass(config, data, "env")
    return top.replace(**nested) if nested else top


def load_env_config(path: str | Path) -> EnvConfig:
    """:func:`parse_env_config` of a TOML file."""
    try:
        with open(path, "rb") as handle:
            data = tomllib.load(handle)
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise ConfigError(f"env config {path}: {error}") from error
    return parse_env_config(data)
