"""Step-to-step foot placement by the H-LIP law (issue 11, part 2).

The law (X. Xiong and A. D. Ames, "3-D Underactuated Bipedal Walking via H-LIP Based Gait
Synthesis and Stepping Stabilization", IEEE Transactions on Robotics 38(4), 2022):

    u = u* + K (x − x*),    K = [1, T_DSP + coth(λ T_SSP) / λ],    λ = √(g / z0),

per horizontal axis (sagittal: step length; frontal: step width), where ``x`` is the COM position
and velocity relative to the stance foot before impact and ``K`` the deadbeat gain of the
Hybrid-LIP. Here:

- ``x`` is estimated at every tick from the encoders and the pelvis IMU
  (:class:`~exostab.control.com_estimator.ComEstimator`, in walking axes: the stance sole's
  heading less its toe-out), and
  ``x*`` is the gait's own COM state at the same phase τ, precomputed from the joint trajectory
  with the stance sole flat. The offset ``Δu = gain · K (x(τ) − x*(τ))`` is therefore the law
  with the current error as the estimate of the pre-impact error; at τ = 1 it is the law. The
  H-LIP papers predict the pre-impact state by the LIP's closed form instead; on this robot the
  stance ankle is actuated and the joints are held by stiff PD, so the passive-LIP prediction
  over a 1 s step (cosh(λT) ≈ 15) would amplify errors the controller is already correcting.
- ``T_DSP = 0`` (the gait has no double support), ``T_SSP`` the step duration and ``z0`` the
  gait's mean COM height above the stance sole.
- The offset is clipped (``max_offset``: 8 cm along, 5 cm across by default, chosen so the
  feet cannot cross or reach the leg's range; not tuned) and reaches the swing sole's target in
  the stance sole frame, weighted by ``smoothstep(τ / ramp)`` so the swing leg's joint trajectory
  leaves the gait smoothly; the swing-leg Newton–Raphson IK
  (:class:`~exostab.control.leg_kinematics.SwingLegIK`) turns the target into hip frontal, hip
  sagittal, knee and ankle targets with the foot's tilt kept.
- After the impact the new stance leg keeps its landing offset and fades it out over the same
  ramp, so its joint targets stay continuous at the leg swap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exostab.control.com_estimator import BodyKinematics
from exostab.control.fixed_order import apply3
from exostab.control.leg_kinematics import LegKinematics
from exostab.control.trajectory import GaitTrajectory
from exostab.errors import ConfigError
from exostab.gait.derived import derived
from exostab.gait.gait_file import Gait
from exostab.model.description import ExoDescription
from exostab.model.rotations import rotation_from_rpy

TABLE_SAMPLES = 401
"""τ samples of the gait's COM reference per stance leg (linear interpolation between them)."""


@dataclass(frozen=True)
class HlipGains:
    """The law's constants for one gait: λ [1/s], z0 [m], T_SSP [s], and the deadbeat gain's
    velocity term ``T_DSP + coth(λ T_SSP)/λ`` [s] (its position term is 1)."""

    z0: float
    step_duration: float
    lam: float
    velocity_gain: float


def hlip_gains(z0: float, step_duration: float, gravity: float, double_support: float = 0.0) -> HlipGains:
    """Deadbeat H-LIP gain for COM height ``z0`` [m], single support ``step_duration`` [s]."""
    lam = math.sqrt(gravity / z0)
    return HlipGains(z0, step_duration, lam, double_support + 1.0 / (math.tanh(lam * step_duration) * lam))


class ComReference:
    """The gait's COM position [m] and velocity [m/s] relative to the stance sole as functions
    of τ, per stance leg, in walking axes: the sole frame (sole flat) turned about z by the
    sole's toe-out ``toe_out[stance]`` [rad] (its yaw from the gait's walking direction; ±8° on
    ATALANTE), so x is forward for either foot."""

    def __init__(self, trajectory: GaitTrajectory, description: ExoDescription) -> None:
        body = BodyKinematics(description)
        legs = {foot.side: LegKinematics(description, foot.side) for foot in description.feet}
        self._body, self._legs = body, legs
        self.tau = np.linspace(0.0, 1.0, TABLE_SAMPLES)
        self.position: dict[str, np.ndarray] = {}
        self.velocity: dict[str, np.ndarray] = {}
        self.toe_out: dict[str, float] = {}
        for stance, duration in trajectory.step_duration.items():
            # The stance sole's yaw from the walking direction (the gait's world x), at τ = 0.
            start = trajectory.setpoint(stance, 0.0)
            rotation_sole = (
                rotation_from_rpy(start.pelvis_rpy) @ legs[stance].pose(start.joint_positions).rotation_foot
            )
            self.toe_out[stance] = math.atan2(rotation_sole[1, 0], rotation_sole[0, 0])
            position = np.array(
                [
                    self.com_in_stance_sole(stance, trajectory.setpoint(stance, float(tau)).joint_positions)
                    for tau in self.tau
                ]
            )
            self.position[stance] = position
            self.velocity[stance] = np.gradient(position, self.tau, axis=0) / duration

        for table in (self.tau, *self.position.values(), *self.velocity.values()):
            # Shared between controllers (com_reference): nobody may write into it.
            table.flags.writeable = False
        self._sealed = True

    def __setattr__(self, name: str, value: object) -> None:
        # Shared per process by content (com_reference): a table swapped on one controller's
        # reference would be every later controller's (a test did, and broke the next module's).
        if getattr(self, "_sealed", False):
            raise AttributeError(f"ComReference is shared and read-only: cannot set {name!r}")
        super().__setattr__(name, value)

    def com_in_stance_sole(self, stance: str, joint_positions: np.ndarray) -> np.ndarray:
        """COM − stance sole origin [m] in the walking axes (the stance sole's frame turned by
        its toe-out, sole flat) at ``joint_positions``."""
        rotations, positions = self._body.poses(joint_positions)
        pose = self._legs[stance].pose(joint_positions)
        # apply3: com_estimator's fixed order (as the compiled kernel computes it).
        in_sole = apply3(pose.rotation_foot.T, self._body.com_in_pelvis(rotations, positions) - pose.sole)
        return apply3(self.toe_out_rotation(stance), in_sole)

    def toe_out_rotation(self, stance: str) -> np.ndarray:
        """Rotation from the stance sole frame to the walking axes (about z by the toe-out)."""
        return rotation_from_rpy((0.0, 0.0, self.toe_out.get(stance, 0.0)))

    def at(self, stance: str, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), velocity (3,)) at τ (clamped to [0, 1])."""
        x = min(max(tau, 0.0), 1.0) * (TABLE_SAMPLES - 1)
        k = min(int(x), TABLE_SAMPLES - 2)
        w = x - k
        position, velocity = self.position[stance], self.velocity[stance]
        return (1 - w) * position[k] + w * position[k + 1], (1 - w) * velocity[k] + w * velocity[k + 1]


def smoothstep(x: float) -> float:
    """3x² − 2x³ on [0, 1], clamped outside."""
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def com_reference(gait: Gait, description: ExoDescription) -> ComReference:
    """``ComReference(GaitTrajectory(gait, description), description)``, built once per process
    for each gait and model by content (:mod:`exostab.gait.derived`; its tables, 401 samples × 2
    stances of the 13-body kinematics, cost ≈ 0.3 s). The tables are read-only."""

    def build() -> ComReference:
        return ComReference(GaitTrajectory(gait, description), description)

    return derived("com_reference", gait, description, build)


class HlipPlacement:
    """The landing-target offset Δu [m] (stance sole heading axes) at each tick (module doc).

    gain: fraction of the deadbeat gain (1 = H-LIP's deadbeat); max_offset [m]: (along, across)
    clip; max_inward [m]: the across clip towards the stance foot (a narrower step), None: the
    same as outward; ramp: τ over which the offset is blended into the swing leg (and out of the stance
    leg after the impact); deadband [m]: per axis, the part of the law's error
    ``(x − x*) + K_v (v − v*)`` within ±deadband is ignored and only the excess is acted on
    (0: the law as published). A deadband leaves the walk alone where the error is the
    estimate's own (the model-based COM misses the reality gap's mass error by ≈ 2 cm on
    ``hardware``) and still steps against a push, whose velocity error exceeds it within a tick.
    along_gain, along_deadband: the along axis's own gain and deadband (None: ``gain``,
    ``deadband``), e.g. a large banded gain for a shorter step after a backward push beside a
    small plain one across.
    """

    def __init__(
        self,
        trajectory: GaitTrajectory,
        description: ExoDescription,
        gain: float = 1.0,
        max_offset: tuple[float, float] = (0.08, 0.05),
        ramp: float = 0.5,
        deadband: float = 0.0,
        reference: ComReference | None = None,
        max_inward: float | None = None,
        along_gain: float | None = None,
        along_deadband: float | None = None,
    ) -> None:
        if gain < 0:
            raise ConfigError(f"placement_gain: expected >= 0, got {gain}")
        if along_gain is not None and not along_gain >= 0:
            raise ConfigError(f"placement_along_gain: expected >= 0 or None, got {along_gain}")
        if along_deadband is not None and not along_deadband >= 0:
            raise ConfigError(f"placement_along_deadband: expected >= 0 [m] or None, got {along_deadband}")
        if not 0.0 < ramp <= 1.0:
            raise ConfigError(f"placement_ramp: expected 0 < ramp <= 1, got {ramp}")
        if min(max_offset) < 0:
            raise ConfigError(f"placement_max_offset: expected non-negative values, got {max_offset}")
        if not deadband >= 0:
            raise ConfigError(f"placement_deadband: expected >= 0 [m], got {deadband}")
        if max_inward is not None and not max_inward >= 0:
            raise ConfigError(f"placement_max_inward: expected >= 0 [m] or None, got {max_inward}")
        # ``reference``: the trajectory's own (com_reference), or None to build it here.
        self.reference = reference if reference is not None else ComReference(trajectory, description)
        z0 = float(np.mean([position[:, 2].mean() for position in self.reference.position.values()]))
        duration = float(np.mean(list(trajectory.step_duration.values())))
        self.gains = hlip_gains(z0, duration, description.gravity)
        self.gain = gain
        """The across gain (and the along one unless ``along_gain``)."""
        self.along_gain = float(gain if along_gain is None else along_gain)
        self.max_offset = np.asarray(max_offset, dtype=float)
        inward = float(self.max_offset[1] if max_inward is None else max_inward)
        self.max_inward = inward
        # Walking axes, y to the left: the swing foot of a left stance is on the right, so its
        # inward offset is +y; a right stance's is −y.
        along, across = self.max_offset
        self._clip = {
            "left": (np.array([-along, -across]), np.array([along, inward])),
            "right": (np.array([-along, -inward]), np.array([along, across])),
        }
        self.ramp = ramp
        self.deadband = float(deadband)
        self.along_deadband = float(deadband if along_deadband is None else along_deadband)
        # Per axis (along, across), built once: the law runs at every tick.
        self._axis_gains = np.array([self.along_gain, self.gain])
        self._axis_bands = np.array([self.along_deadband, self.deadband])
        self._durations = dict(trajectory.step_duration)

    def walking_axes_in_sole(self, stance: str) -> np.ndarray:
        """Rotation from walking axes to the stance sole frame (sole flat)."""
        return rotation_from_rpy((0.0, 0.0, -self.reference.toe_out[stance]))

    def landing_shift(self, stance: str, nominal: np.ndarray, landed: np.ndarray) -> np.ndarray:
        """How much the COM relative to the new ``stance`` sole [m, sole frame] is moved by the
        leg landing with joints ``landed`` instead of the gait's ``nominal`` (the offset the
        stance leg then fades out: intended, so it is not an error for the law)."""
        return self.reference.com_in_stance_sole(stance, landed) - self.reference.com_in_stance_sole(
            stance, nominal
        )

    def offset(
        self,
        stance: str,
        tau: float,
        position: np.ndarray,
        velocity: np.ndarray,
        landing_shift: np.ndarray | None = None,
    ) -> np.ndarray:
        """Δu (along, across) [m] from the estimated COM state relative to the stance sole; the
        reference is the gait's, moved by the fading ``landing_shift`` of this step."""
        return self.clip(stance, self.error(stance, tau, position, velocity, landing_shift))

    def clip(self, stance: str, error: np.ndarray) -> np.ndarray:
        """Δu [m] from the law's ``error`` (:meth:`error`): gain times it, clipped."""
        low, high = self._clip[stance]
        return np.clip(self._axis_gains * error, low, high)

    def error(
        self,
        stance: str,
        tau: float,
        position: np.ndarray,
        velocity: np.ndarray,
        landing_shift: np.ndarray | None = None,
    ) -> np.ndarray:
        """The law's (x − x*) + K_v (v − v*) (along, across) [m] beyond the deadband, before the
        gain and the clip (:meth:`offset`'s arguments)."""
        reference_position, reference_velocity = self.reference.at(stance, tau)
        if landing_shift is not None:
            weight, rate = self.stance_weight(tau), self.stance_weight_rate(tau) / self._durations[stance]
            reference_position = reference_position + weight * landing_shift
            reference_velocity = reference_velocity + rate * landing_shift
        error = (position[:2] - reference_position[:2]) + self.gains.velocity_gain * (
            velocity[:2] - reference_velocity[:2]
        )
        band = self._axis_bands
        if band.any():
            error = np.where(band > 0.0, np.sign(error) * np.maximum(np.abs(error) - band, 0.0), error)
        return error

    def swing_weight(self, tau: float) -> float:
        """Weight of the offset on the swing leg at τ."""
        return smoothstep(tau / self.ramp)

    def stance_weight(self, tau: float) -> float:
        """Weight of the landing offset kept by the stance leg at τ after its impact."""
        return 1.0 - smoothstep(tau / self.ramp)

    def stance_weight_rate(self, tau: float) -> float:
        """d(stance weight)/dτ."""
        x = tau / self.ramp
        return 0.0 if not 0.0 < x < 1.0 else -6.0 * x * (1.0 - x) / self.ramp
