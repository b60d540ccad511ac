"""The step's phase clock locked to the COM's progress over the stance foot (issue 11).

The paper commands its gait "as a function of time": τ = (t − t_step) / T. After a push the
body is ahead of or behind that schedule, and the joint PD and the stance ankle's pelvis loop
drive it back onto the schedule. On the ``ideal`` profile a 31 N·s forward push in early stance
is reversed this way: the stance ankle pitches the whole body back, the COM ends the step
moving backward, the next step lands where the schedule puts it, too far ahead, and the robot
falls backward a step later with the stance COP held at the heel edge (``exostab`` walk logs,
docs/control.md "The phase clock").

HZD practice parametrises the outputs by a *state-based* phase instead (e.g. the hip's
progress over the stance foot; E. R. Westervelt, J. W. Grizzle, C. Chevallereau, J. H. Choi,
B. Morris, *Feedback Control of Dynamic Bipedal Robot Locomotion*, CRC Press 2007), which
makes the gait wait for a slow body and hurry for a fast one. Here the clock stays a clock
(the kernel's time-based tables, the impact detector's τ windows and the feedforward all read
τ), and its rate is pulled towards the state:

    τ_state = x*⁻¹(x̂),   e = τ_state − τ − b,   r = clip(1 + k T e, r_min, r_max),

(``deadband`` d > 0 replaces e by sign(e)·max(|e| − d, 0): the clock then moves only when the
state is far off the schedule, as after a push, and not on the estimate's noise),

where x̂ is the estimated COM position along the walking direction relative to the stance sole
(:class:`~exostab.control.com_estimator.ComEstimator`, the swing leg taken at the gait's posture
as in the foot placement), x*(τ) the gait's own (monotone over a step: ``ComReference``), T the
step duration, k [1/s] the gain and b a slow average of τ_state − τ (time constant
``bias_time``), which removes the estimate's own offset on a robot whose masses differ from the
model's (≈ 2 cm of COM on ``hardware``: 0.17 of a step's τ). The desired joint velocities are
scaled by r. The clock moves by shifting the step's start time, so τ is continuous.

The lateral timing (``lateral_gain`` k_y [1/m] > 0, with the foot placement on) also runs the
clock faster while the placement's law asks for a step outwards, towards the swing foot's side:

    r ← max(min(r + k_y · max(e_out − d_y, 0) + k_in · max(−e_out − d_y, 0), r_max), min(r, r_f)),

where e_out [m] is the across component of the law's error (x − x*) + K_v (v − v*)
(:meth:`~exostab.control.foot_placement.HlipPlacement.error`) at the last tick, signed positive
towards the swing foot, 0 at a step's first tick, d_y the ``lateral_deadband`` [m] and k_in
the ``lateral_inward_gain`` [1/m], for a law that asks for a narrower step (0 by default), and
r_f the ``lateral_floor`` [-] (0 by default: the wait can stop the clock).
A body pushed towards its swing foot is caught by a step that lands sooner, wherever
the clip or the gain leave the landing point: on ``ideal`` lateral pushes it holds 1.36–1.56×
the ankle controller's impulse on three push seeds where the placement alone holds 1.1–1.2×
(1.8–1.9× for pushes towards the swing foot), and it costs ``hardware`` walks, whose law error
fluctuates by 1–2 cm on every step (docs/control.md, "The lateral timing, built in").

The lateral wait (k_in < 0). A push towards the stance foot is barely helped by a sooner
step (1.0–1.3× with k_in ≥ 0): the stance ankle stops the body over its foot, and a swing
foot that lands then, at the gait's width, meets a body that is not moving towards it; the
walk then swings from side to side with the stance COP at the sole's outer edge, wider at
every step, until it falls (the walks' logs, docs/control.md, "The lateral wait"). With k_in
< 0 the clock slows instead, down to a stop (r ≥ 0: it never runs backwards), while the law
says the body lags on the stance foot's side, so the foot lands once the stance ankle has
sent the body back towards it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exostab.control.com_estimator import ComEstimator
from exostab.control.foot_placement import ComReference
from exostab.control.leg_kinematics import LegKinematics
from exostab.errors import ConfigError
from exostab.model.description import ExoDescription
from exostab.model.side import SIDES, Side


@dataclass(frozen=True)
class PhaseLockGains:
    """gain [1/s]: k; bias_time [s]: the bias average's time constant; rate: (r_min, r_max);
    deadband [-, of a step's τ]: only the error beyond it moves the clock (0: the plain law);
    lateral_gain [1/m]: k_y of the lateral timing (0: off); lateral_deadband [m]: d_y;
    lateral_inward_gain [1/m]: k_in; lateral_floor [-]: r_f, the lowest rate the wait slows the
    clock to (0: down to a stop)."""

    gain: float = 1.0
    bias_time: float = 2.0
    rate: tuple[float, float] = (0.5, 2.0)
    deadband: float = 0.0
    lateral_gain: float = 0.0
    lateral_deadband: float = 0.0
    lateral_inward_gain: float = 0.0
    lateral_floor: float = 0.0

    def __post_init__(self) -> None:
        if not self.gain >= 0:
            raise ConfigError(f"phase_lock_gain: expected >= 0 [1/s], got {self.gain}")
        if not self.bias_time > 0:
            raise ConfigError(f"phase_lock_bias_time: expected > 0 [s], got {self.bias_time}")
        low, high = self.rate
        if not 0 < low <= 1.0 <= high:
            raise ConfigError(f"phase_lock_rate: expected 0 < low <= 1 <= high, got {self.rate}")
        if not 0 <= self.deadband < 1:
            raise ConfigError(f"phase_lock_deadband: expected 0 <= deadband < 1 [τ], got {self.deadband}")
        if not self.lateral_gain >= 0:
            raise ConfigError(f"phase_lock_lateral_gain: expected >= 0 [1/m], got {self.lateral_gain}")
        if not math.isfinite(self.lateral_inward_gain):
            raise ConfigError(
                "phase_lock_lateral_inward_gain: expected a finite number [1/m] (< 0: the lateral "
                f"wait), got {self.lateral_inward_gain}"
            )
        if not self.lateral_deadband >= 0:
            raise ConfigError(f"phase_lock_lateral_deadband: expected >= 0 [m], got {self.lateral_deadband}")
        if not 0 <= self.lateral_floor <= 1:
            raise ConfigError(
                f"phase_lock_lateral_floor: expected 0 <= floor <= 1 [-, a rate], got {self.lateral_floor}"
            )


class PhaseLock:
    """The phase clock's rate at each tick (module docstring); :meth:`reset` at a walk's start."""

    def __init__(self, reference: ComReference, description: ExoDescription, gains: PhaseLockGains) -> None:
        for stance, position in reference.position.items():
            # τ_state is x*⁻¹: defined only where the gait's COM moves forward over the whole step
            # (the compiled kernel's interpolation assumes it too).
            if not np.all(np.diff(position[:, 0]) > 0.0):
                raise ConfigError(
                    f"phase_lock: the gait's COM does not move forward monotonically over the "
                    f"{Side.parse(stance).value} stance sole, so the state phase is undefined"
                )
        self.reference = reference
        self.gains = gains
        self._estimator = ComEstimator(description, axes="stance_heading", heading_offset=reference.toe_out)
        self._leg_joints = {side: np.array(LegKinematics(description, side).joint_indices) for side in SIDES}
        self.reset()

    def reset(self) -> None:
        self.rate = 1.0
        """The last rate [-]."""
        self.error = 0.0
        """The last τ_state − τ − b [-]."""
        self.difference = 0.0
        """The last τ_state − τ [-]."""
        self._bias: float | None = None
        self._last_time: float | None = None

    def state_phase(self, stance: str, joint_positions: np.ndarray, quat_pelvis_imu: np.ndarray) -> float:
        """τ at which the gait's COM is where the estimate puts it (clamped to [0, 1])."""
        x = float(self._estimator.position(joint_positions, quat_pelvis_imu, stance)[0])
        return float(np.interp(x, self.reference.position[stance][:, 0], self.reference.tau))

    def update(
        self,
        time: float,
        stance: str,
        swing: str,
        phase: float,
        joint_positions: np.ndarray,
        q_desired: np.ndarray,
        quat_pelvis_imu: np.ndarray,
        duration: float,
        outward: float = 0.0,
    ) -> tuple[float, float]:
        """(rate r [-], how far [s] to move the step's start back so that the next tick's τ has
        advanced by r·dt/T). ``joint_positions`` [rad] as measured; the swing leg's are replaced
        by ``q_desired``'s (the gait's posture), so the clock does not chase its own swing leg.
        ``outward`` [m]: e_out of the lateral timing (module docstring; read only when on)."""
        joints = joint_positions.copy()
        joints[self._leg_joints[swing]] = q_desired[self._leg_joints[swing]]
        difference = self.state_phase(stance, joints, quat_pelvis_imu) - min(max(phase, 0.0), 1.0)
        self.difference = difference
        dt = 0.0 if self._last_time is None else max(time - self._last_time, 0.0)
        self._last_time = time
        if self._bias is None:
            self._bias = difference
        else:
            self._bias += dt / (self.gains.bias_time + dt) * (difference - self._bias)
        error = difference - self._bias
        # A deadband of 0 leaves the error as it is (the same floats as without the band).
        band = self.gains.deadband
        self.error = error if band == 0.0 else math.copysign(max(abs(error) - band, 0.0), error)
        gains = self.gains
        low, high = gains.rate
        rate = min(max(1.0 + gains.gain * duration * self.error, low), high)
        if gains.lateral_gain > 0.0 or gains.lateral_inward_gain != 0.0:
            beyond = max(outward - gains.lateral_deadband, 0.0)
            within = max(-outward - gains.lateral_deadband, 0.0)
            # The floor only binds with the wait (k_in < 0): the clock slows down to r_f (0: a
            # stop), never below where the plain lock put it, and never runs back.
            floor = min(rate, gains.lateral_floor)
            rate = rate + gains.lateral_gain * beyond + gains.lateral_inward_gain * within
            rate = max(min(rate, high), floor)
        self.rate = rate
        return self.rate, (self.rate - 1.0) * dt

    def hold(self, time: float) -> None:
        """A tick without a phase (the fault model's safe state): only the clock's time moves."""
        self._last_time = time
