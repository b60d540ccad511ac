"""``ExoWalk-v0``: the ``exostab walk`` closed loop as a Gymnasium environment.

One episode is one walk: at :meth:`ExoWalkEnv.reset` the reality gap is sampled and the model,
sensors, command delay and controller are built exactly as :func:`~exostab.sim.walker.simulate_walk`
builds them (:func:`~exostab.sim.walker.walk_rig`, :func:`~exostab.sim.walker.walk_controller`);
each :meth:`~ExoWalkEnv.step` runs ``1000 / policy_rate`` ticks of the same loop
(:class:`~exostab.sim.closed_loop.ClosedLoop`: sensors read, controller tick, torques through the
delay, physics at 1 ms), with the action combined into the controller's torques at every tick
(:class:`~exostab.envs.action.ActionMap`). Episodes end as the walk does: terminated on a fall
(:class:`~exostab.sim.walker.FallRule`), truncated at ``max_steps`` gait steps or the walk's time
limit. A zero action is the walk itself, tick for tick.

Observation: :mod:`exostab.envs.observation`; action and reward: :mod:`exostab.envs.config`.

Seeding: ``reset(seed=S)`` seeds ``np_random`` and walks the reality gap of ``exostab walk
--seed S`` (``sample_gap(gap, S)``); a reset without a seed draws the gap's seed from
``np_random``. Random pushes are drawn from ``np_random`` after it. ``options`` may give
``profile`` (a name, a TOML file or a :class:`~exostab.sim.reality_gap.RealityGap`), ``gap_seed``
(int) and ``pushes`` (a sequence of :class:`~exostab.sim.push.Push`, replacing the random ones).
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from exostab.control.controller import ControllerConfig
from exostab.control.sensors import ControlStatus, SensorReading
from exostab.envs.action import ActionMap
from exostab.envs.config import PHYSICS_RATE, EnvConfig, load_env_config
from exostab.envs.observation import ObservationLayout
from exostab.errors import ConfigError
from exostab.gait.gait_file import Gait, load_gait
from exostab.model.description import ExoDescription, load_description
from exostab.model.rotations import rpy_from_rotation
from exostab.model.side import SIDES, Side
from exostab.sim.closed_loop import ClosedLoop
from exostab.sim.push import Push
from exostab.sim.reality_gap import RealityGap, SampledGap, load_reality_gap, sample_gap
from exostab.sim.walker import FallRule, WalkSettings, walk_controller, walk_rig, walk_time_limit

logger = logging.getLogger(__name__)

SEED_BOUND = 2**31 - 1
"""Gap seeds drawn from ``np_random`` lie in [0, SEED_BOUND)."""

PELVIS_BODY = 1
"""MuJoCo body id of the pelvis (the floating base)."""


def env_description(config: EnvConfig) -> ExoDescription:
    """The model ``config.model`` names (``patient``: the de Leva manikin of ``user_mass`` [kg]
    and ``user_height`` [m] in the empty exoskeleton)."""
    if config.model == "patient":
        from exostab.model.patient import Patient, patient_description

        return patient_description(Patient(mass=config.user_mass, height=config.user_height))
    return load_description(config.model)


def env_gait(config: EnvConfig, description: ExoDescription) -> Gait:
    """The gait ``config.gait`` names (a shipped gait's name, e.g. ``default``, or a file)."""
    from exostab.gait.library import gait_path

    return load_gait(gait_path(config.gait), description.joint_names)


class ExoWalkEnv(gym.Env):
    """The walking exoskeleton with its ankle-compensation controller (module docstring).

    config: an :class:`~exostab.envs.config.EnvConfig`, a TOML file of one, or None (defaults);
    overrides: its fields as keywords (``gymnasium.make("exostab/ExoWalk-v0", profile="ideal",
    policy_rate=1000, action={"mode": "torques", "joints": "all"})``); render_mode: None or
    ``rgb_array`` (offscreen, ``width`` × ``height`` pixels, a camera tracking the pelvis).

    Attributes for inspection after :meth:`reset`: ``model``, ``data``, ``controller``,
    ``realisation`` (the sampled gap), ``observation_layout``, ``action_map``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(
        self,
        config: EnvConfig | str | Path | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        **overrides: Any,
    ) -> None:
        if isinstance(config, str | Path):
            config = load_env_config(config)
        config = config or EnvConfig()
        self.config = config.replace(**overrides) if overrides else config
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.width, self.height = width, height
        self.metadata = {**self.metadata, "render_fps": int(round(self.config.policy_rate))}
        self.description = env_description(self.config)
        self.gait = env_gait(self.config, self.description)
        self.controller_config = ControllerConfig.from_components(self.config.ankle, hips=self.config.hips)
        self._gaps: dict[str, RealityGap] = {}
        self.gap = self._gap(self.config.profile)
        joints = self.description.joints
        kp = np.array([j.kp for j in joints]) * self.controller_config.kp_scale
        self._torque_limit = np.array([j.torque_limit for j in joints])
        self.action_map = ActionMap(self.config.action, self.description.joint_names, kp, self._torque_limit)
        self.observation_layout = ObservationLayout(
            _sensor_layout(self.description), self.description.joint_names
        )
        low, high = self.observation_layout.bounds()
        self.observation_space = spaces.Box(low, high, dtype=np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self.action_map.size,), dtype=np.float32)
        self.dt = 1.0 / self.config.policy_rate
        """[s] simulated time per env step."""
        self.model: mujoco.MjModel | None = None
        self.data: mujoco.MjData | None = None
        self.controller = None
        self.realisation: SampledGap | None = None
        self._loop: ClosedLoop | None = None
        self._renderer: mujoco.Renderer | None = None
        self._camera = None
        self._needs_reset = True

    # ------------------------------------------------------------------ Gymnasium API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start a walk (module docstring for ``seed`` and ``options``)."""
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"profile", "gap_seed", "pushes"}
        if unknown:
            raise ConfigError(
                f"reset options: unknown {', '.join(sorted(unknown))} (profile, gap_seed, pushes)"
            )
        gap = self._gap(options["profile"]) if "profile" in options else self.gap
        if "gap_seed" in options:
            gap_seed = int(options["gap_seed"])
        elif seed is not None:
            gap_seed = int(seed)
        else:
            gap_seed = int(self.np_random.integers(SEED_BOUND))
        pushes = tuple(options["pushes"]) if "pushes" in options else self._random_pushes()
        if not all(isinstance(push, Push) for push in pushes):
            raise ConfigError("reset options: pushes must be exostab.sim.push.Push objects")
        config = self.config
        self.settings = WalkSettings(
            steps=config.max_steps,
            max_time=config.max_time,
            control_period=1.0 / PHYSICS_RATE,
            pushes=pushes,
            compiled=config.compiled,
        )
        self.realisation = sample_gap(gap, gap_seed)
        rig = walk_rig(self.description, self.gait, self.realisation, self.settings)
        self.model, self.data = rig.model, rig.data
        self.controller = walk_controller(self.description, self.gait, self.controller_config, self.settings)
        self.controller.reset(self.data.time)
        self._loop = ClosedLoop(rig)
        self._fall_rule = FallRule(self.model, self.description, self.settings)
        self._max_time = walk_time_limit(self.gait, self.settings)
        self._fall_reason = ""
        self._faults = 0
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        reading = self._sense_and_tick()
        if reading.layout != self.observation_layout.sensors:
            raise ConfigError(f"env: the sensors' layout {reading.layout} is not the observation's")
        self._needs_reset = False
        status = self.controller.status()
        return self._observation(status), self._info(status, {})

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Hold ``action`` for ``1000 / policy_rate`` control ticks (fewer if the walk ends)."""
        if self._needs_reset:
            raise gym.error.ResetNeeded("ExoWalk: call reset() before step() (and after an episode ends)")
        action = np.asarray(action, dtype=float)
        if action.shape != (self.action_map.size,):
            raise ConfigError(f"action: expected shape ({self.action_map.size},), got {action.shape}")
        if not np.all(np.isfinite(action)):
            raise ConfigError("action: non-finite value")
        data, controller, loop, action_map = self.data, self.controller, self._loop, self.action_map
        action_map.hold(action)
        x_start = float(data.qpos[0])
        time_start = float(data.time)
        torque_cost = 0.0
        ticks = 0
        fall_reason = ""
        truncated = False
        for tick in range(self.config.ticks_per_step):
            if tick:
                self._sense_and_tick()
            loop.actuate(action_map.torques(controller.torques))
            torque_cost += action_map.effort
            ticks += 1
            fall_reason = self._fall_rule.reason(data)
            if fall_reason:
                break
            if controller.steps >= self.settings.steps or data.time >= self._max_time:
                truncated = True
                break
        terminated = bool(fall_reason)
        self._fall_reason = fall_reason
        if math.isfinite(data.qpos[2]) and np.all(np.isfinite(data.qvel)):
            self._sense_and_tick()
        elapsed = float(data.time) - time_start
        reward_terms = self._reward_terms((float(data.qpos[0]) - x_start) / elapsed, torque_cost / ticks)
        weights = self.config.reward
        reward = elapsed * (
            weights.progress * reward_terms["progress"]
            + weights.tracking * reward_terms["tracking"]
            - weights.torque * reward_terms["torque"]
        )
        if terminated:
            reward -= weights.fall
        self._needs_reset = terminated or truncated
        status = self.controller.status()
        return (
            self._observation(status),
            float(reward),
            terminated,
            truncated,
            self._info(status, reward_terms),
        )

    def render(self) -> np.ndarray | None:
        """An (height, width, 3) uint8 frame of the current state (``rgb_array``), or None."""
        if self.render_mode != "rgb_array":
            return None
        if self.model is None:
            raise gym.error.ResetNeeded("ExoWalk: call reset() before render()")
        if self._renderer is None:
            from exostab.sim.video import tracking_camera

            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
            self._camera = tracking_camera()
        self._renderer.update_scene(self.data, self._camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        """Free the renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ internals

    def _gap(self, profile: str | Path | RealityGap) -> RealityGap:
        if isinstance(profile, RealityGap):
            return profile
        key = str(profile)
        if key not in self._gaps:
            self._gaps[key] = load_reality_gap(profile)
        return self._gaps[key]

    def _random_pushes(self) -> tuple[Push, ...]:
        sampling = self.config.pushes
        if sampling.probability <= 0.0 or self.np_random.random() >= sampling.probability:
            return ()
        rng = self.np_random
        return (
            Push(
                peak_force=float(rng.uniform(*sampling.force)),
                direction=float(rng.uniform(0.0, 2.0 * math.pi)),
                start=float(rng.uniform(*sampling.start)),
                duration=float(rng.uniform(*sampling.duration)),
            ),
        )

    def _sense_and_tick(self) -> SensorReading:
        """Read the sensors of the next tick and run the controller on them (its torques wait in
        ``controller.torques`` for the next :meth:`step`)."""
        reading = self._loop.sense()
        controller = self.controller
        controller.tick(reading)
        if controller.faults:
            self._faults += len(controller.faults)
        return reading

    def _observation(self, status: ControlStatus) -> np.ndarray:
        """The last reading without its time, then the controller's phase and stance."""
        buffer = self._loop.reading.buffer
        observation = np.empty(self.observation_layout.size)
        observation[: buffer.size - 1] = buffer[1:]
        observation[self.observation_layout.phase] = status.phase
        observation[self.observation_layout.stance] = 1.0 if status.stance == Side.LEFT else 0.0
        return observation

    def _reward_terms(self, forward_velocity: float, torque_cost: float) -> dict[str, float]:
        """Unweighted terms: progress v_x [m/s], tracking kernel in (0, 1], torque cost."""
        rpy = rpy_from_rotation(self.data.xmat[PELVIS_BODY].reshape(3, 3))
        desired = self.controller.desired_pelvis_rpy
        error2 = (rpy[0] - desired[0]) ** 2 + (rpy[1] - desired[1]) ** 2
        scale = self.config.reward.tracking_scale
        tracking = math.exp(-error2 / scale**2) if math.isfinite(error2) else 0.0
        return {"progress": forward_velocity, "tracking": tracking, "torque": torque_cost}

    def _info(self, status: ControlStatus, reward_terms: dict[str, float]) -> dict[str, Any]:
        data = self.data
        return {
            "time": float(data.time),
            "steps_walked": int(status.steps),
            "stance": Side(status.stance).value,
            "phase": float(status.phase),
            "fall_reason": self._fall_reason,
            # SB3's Monitor/EvalCallback convention: the walk reached max_steps without a fall.
            "is_success": bool(status.steps >= self.config.max_steps and not self._fall_reason),
            "faults": self._faults,
            "gap_seed": self.realisation.seed,
            "profile": self.realisation.gap.name,
            "pelvis_position_in_world": data.qpos[:3].copy(),
            "reward_terms": dict(reward_terms),
        }


def _sensor_layout(description: ExoDescription):
    """The layout of the readings the sensor model writes for ``description``."""
    from exostab.control.sensors import SensorLayout

    return SensorLayout(len(description.joint_names), tuple(imu.name for imu in description.imus), SIDES)
