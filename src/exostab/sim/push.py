"""Human-like pushes on the pelvis: a horizontal force with a half-sine time profile.

A hand push on a standing person rises and falls smoothly over 0.1–0.3 s with a peak of a few
hundred newtons (push-recovery studies use 0.1–0.2 s and up to ≈ 300 N for adults); a half sine
``F(t) = peak · sin(π (t − start) / duration)`` captures that shape with two numbers and a
closed-form impulse ``2 · peak · duration / π``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from exostab.errors import ConfigError


@dataclass(frozen=True)
class Push:
    """peak_force [N] (≥ 0); direction [rad]: heading of the force in the world's horizontal
    plane (0 pushes towards +x, i.e. forward; π/2 towards +y, the robot's left); start [s];
    duration [s] (> 0); height [m]: point of application above the pelvis frame origin, in the
    world's z (0: at the pelvis origin)."""

    peak_force: float
    direction: float = 0.0
    start: float = 1.0
    duration: float = 0.2
    height: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.peak_force) and self.peak_force >= 0.0):
            raise ConfigError(f"push.peak_force: expected a number ≥ 0 in [N], got {self.peak_force!r}")
        if not (math.isfinite(self.duration) and self.duration > 0.0):
            raise ConfigError(f"push.duration: expected a number > 0 in [s], got {self.duration!r}")
        if not math.isfinite(self.start):
            raise ConfigError(f"push.start: expected a finite time in [s], got {self.start!r}")

    @property
    def impulse(self) -> float:
        """∫F dt in [N·s]."""
        return 2.0 * self.peak_force * self.duration / math.pi

    def force_at(self, time: float) -> np.ndarray:
        """World force (3,) in [N] at ``time`` [s]."""
        elapsed = time - self.start
        if elapsed < 0.0 or elapsed > self.duration:
            return np.zeros(3)
        magnitude = self.peak_force * math.sin(math.pi * elapsed / self.duration)
        return magnitude * np.array([math.cos(self.direction), math.sin(self.direction), 0.0])


def apply_pushes(model: mujoco.MjModel, data: mujoco.MjData, pushes: tuple[Push, ...], body: int = 1) -> None:
    """Write the pushes active at ``data.time`` into ``data.xfrc_applied[body]``; clears the row
    when none is. MuJoCo applies that wrench at the body's COM, so the moment of a force applied
    ``height`` above the body origin is added."""
    time = data.time
    # Most ticks have no push in its window: then only clear the row.
    # The test is force_at's own (a force of zero at the window's edges changes nothing).
    for push in pushes:
        elapsed = time - push.start
        if not (elapsed < 0.0 or elapsed > push.duration):
            break
    else:
        data.xfrc_applied[body] = 0.0
        return
    force = np.zeros(3)
    torque = np.zeros(3)
    for push in pushes:
        f = push.force_at(data.time)
        if not f.any():
            continue
        position_point_in_world = data.xpos[body] + np.array([0.0, 0.0, push.height])
        force += f
        torque += np.cross(position_point_in_world - data.xipos[body], f)
    data.xfrc_applied[body, :3] = force
    data.xfrc_applied[body, 3:] = torque
