"""The one closed loop: controller at its rate, physics at ≤ 1 ms, sensors through the reality
gap's sensor model, commands through the command delay. Every rig runs it: the walker
(:mod:`exostab.sim.walker`), the single-support stand (:mod:`exostab.experiments.single_support`)
and the hanging-leg rig (:mod:`exostab.experiments.hanging_leg`).

Per control tick:

1. ``before_tick(data)`` (e.g. drive a platform joint);
2. ``mj_step1``; the sensors are read then (positions, velocities and orientations of
   ``data.time``; accelerometers and the sole wrenches one physics step old), into one reading
   rewritten in place;
3. ``control(reading) -> torques`` (the rig's controller; see :class:`Controller`);
4. the torques go through the command delay into ``data.ctrl``; pushes and ``external(data)``
   (e.g. a hoist) set ``data.xfrc_applied``;
5. ``mj_step2``, then the remaining physics substeps of the control period;
6. the sole wrenches are captured for the next reading; ``after_tick(reading)`` returns True to
   stop.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import mujoco
import numpy as np

from exostab.control.sensors import SensorReading
from exostab.model.description import ExoDescription
from exostab.sim.foot_sensors import FootForceReader
from exostab.sim.push import Push, apply_pushes
from exostab.sim.reality_gap import CommandDelay
from exostab.sim.reality_gap.sensor_model import SensorModel


class Controller(Protocol):
    """What a closed loop runs: a plain class that knows nothing of the simulator. ``step``
    returns a command with ``torques`` (n,) [N·m] (and whatever status the controller reports)."""

    def reset(self, time: float = 0.0) -> None: ...

    def step(self, reading: SensorReading, dt: float = 0.001) -> Any: ...


@dataclass
class Rig:
    """The simulated side of a closed loop: model and data, the plant's description (what the
    sensors are read from), the sensor model, the foot-force reader, the command delay, pushes
    and the control period [s]."""

    model: mujoco.MjModel
    data: mujoco.MjData
    plant: ExoDescription
    sensors: SensorModel
    foot_reader: FootForceReader
    control_period: float
    delay: CommandDelay | None = None
    pushes: tuple[Push, ...] = ()

    @property
    def substeps(self) -> int:
        """Physics steps per control tick."""
        return max(1, int(round(self.control_period / self.model.opt.timestep)))


class ClosedLoop:
    """The loop of :func:`run_closed_loop` one control tick at a time, for a caller that owns the
    iteration (the Gymnasium environment, :mod:`exostab.envs`): :meth:`sense` is steps 1–2 of a
    tick, :meth:`actuate` steps 4–6 without ``after_tick``; the caller computes the torques (step
    3) in between. ``sense`` then ``actuate``, alternately: each ``sense`` draws the sensor
    model's noise once."""

    def __init__(
        self,
        rig: Rig,
        before_tick: Callable[[mujoco.MjData], None] | None = None,
        external: Callable[[mujoco.MjData], None] | None = None,
    ) -> None:
        self.rig = rig
        self.before_tick = before_tick
        self.external = external
        self.reading: SensorReading | None = None
        """The last :meth:`sense`'s reading (one buffer, rewritten in place every tick)."""
        self.ticks = 0
        """Ticks actuated."""
        self._substeps = rig.substeps
        # ``data.ctrl`` once (MuJoCo builds a new array at every attribute access); it stays
        # valid while ``rig.data`` lives, which is as long as this loop.
        self._ctrl = rig.data.ctrl
        # A delay of 0 ticks passes the command through: skip the call.
        self._delay = rig.delay if rig.delay is not None and rig.delay.ticks > 0 else None
        # The per-tick calls' targets, looked up once (a tick is ≈ 40 µs; each lookup ≈ 0.03).
        self._model, self._data = rig.model, rig.data
        self._read = rig.sensors.read
        self._read_args = (rig.model, rig.data, rig.plant, rig.foot_reader)
        self._capture = rig.foot_reader.capture

    def sense(self) -> SensorReading:
        """``before_tick``, ``mj_step1`` and the sensor read of the next tick."""
        if self.before_tick is not None:
            self.before_tick(self._data)
        mujoco.mj_step1(self._model, self._data)
        self.reading = self._read(*self._read_args, out=self.reading)
        return self.reading

    def actuate(self, torques: np.ndarray) -> None:
        """The tick's torques [N·m] through the delay, pushes and ``external``, ``mj_step2``, the
        remaining substeps, the sole wrenches captured."""
        model, data, delay, external = self._model, self._data, self._delay, self.external
        pushes = self.rig.pushes  # read per tick: a caller may set pushes between ticks
        self._ctrl[:] = delay.push(torques) if delay is not None else torques
        if pushes:
            apply_pushes(model, data, pushes)
        if external is not None:
            external(data)
        mujoco.mj_step2(model, data)
        if self._substeps > 1:
            for _ in range(self._substeps - 1):
                if pushes:
                    apply_pushes(model, data, pushes)
                if external is not None:
                    external(data)
                mujoco.mj_step(model, data)
        self._capture(data)
        self.ticks += 1


def run_closed_loop(
    rig: Rig,
    control: Callable[[SensorReading], np.ndarray],
    after_tick: Callable[[SensorReading], bool],
    max_ticks: int,
    before_tick: Callable[[mujoco.MjData], None] | None = None,
    external: Callable[[mujoco.MjData], None] | None = None,
) -> int:
    """Run at most ``max_ticks`` control ticks (see the module docstring); returns the ticks run."""
    loop = ClosedLoop(rig, before_tick, external)
    sense, actuate = loop.sense, loop.actuate
    while loop.ticks < max_ticks:
        reading = sense()
        actuate(control(reading))
        if after_tick(reading):
            break
    return loop.ticks
