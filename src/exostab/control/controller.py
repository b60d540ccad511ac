"""The walking controller with active ankle compensation (paper Fig. 12).

Per tick (:meth:`AnkleCompensationController.step`):

1. the fault monitor (:mod:`exostab.control.fault_monitor`) checks the reading: every fault is
   flagged on its tick and replaced by the last valid value; a fault that lasts enters a safe
   state (phase frozen, joint PD holding the pose), left when readings are valid again;
2. the step phase τ advances with time; an impact (summed swing-foot Fz above a threshold late
   in the step) swaps the legs and resets τ;
3. joint PD tracks the gait's joint trajectory, relabeled for the current stance leg;
4. the ankles are then replaced, each component switchable:
   - swing ankle (``swing_foot_ik``): PD to the angles that keep the swing foot flat in the
     world, solved by Newton–Raphson from the shank IMU;
   - stance ankle (``pelvis_loop``): PD on the pelvis roll/pitch error measured by the pelvis
     IMU, mapped to the ankle joints through the stance ankle axes, instead of on the ankle
     angles;
   - stance ankle (``cop_filter``): the torques are saturated so the COP implied by the measured
     corner forces stays inside the sole shrunk by α;
   - after a leg swap each ankle blends from its old to its new role over ``blend_time``;
5. in safe state the torques are those of joint PD holding the pose, blended back over
   ``resume_time`` afterwards; finally they are clipped to the actuator limits (non-finite
   values would become 0; the fault monitor makes that a last resort, and
   :attr:`ControlCommand.requested` keeps the command before it).

The controller knows nothing of MuJoCo: it reads a :class:`SensorReading` and returns a
:class:`ControlCommand`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from exostab.control.ankle_kinematics import SwingFootIK
from exostab.control.com_estimator import ComEstimator
from exostab.control.fault_monitor import FaultConfig, FaultMonitor, Mode
from exostab.control.feedforward import TorqueFeedforward
from exostab.control.fixed_order import apply3, times3
from exostab.control.foot_placement import HlipPlacement, com_reference, smoothstep
from exostab.control.heading import HeadingLoop
from exostab.control.hip_regulator import HipRegulator, hip_height_above_soles, parse_hip_components
from exostab.control.impact_detector import ImpactDetector, ImpactDetectorConfig
from exostab.control.leg_kinematics import SwingLegIK
from exostab.control.pelvis_loop import PelvisImu
from exostab.control.phase_lock import PhaseLock, PhaseLockGains
from exostab.control.posture_trim import PostureTrim, nominal_cop_table
from exostab.control.selection import select_components
from exostab.control.sensors import ControlCommand, ControlStatus, SensorReading
from exostab.control.stance_ankle import StanceAnkle
from exostab.control.standing_calibration import StandingCalibration
from exostab.control.trajectory import GaitTrajectory
from exostab.errors import ConfigError
from exostab.gait.cop_envelope import CopEnvelope
from exostab.gait.gait_file import Gait
from exostab.model.description import ExoDescription, quat_to_matrix
from exostab.model.load_cells import LoadCellArray
from exostab.model.side import SIDES, Side

COMPONENTS = ("swing_foot_ik", "pelvis_loop", "cop_filter")

COP_ALPHA_DEFAULT = 0.8
"""The COP filter's sole shrink factor α when the gait allows it. The paper determined its α
experimentally and does not give it; 0.8 is chosen (not tuned): a fifth of the sole kept as a
rim against load-cell error and contact-patch uncertainty."""
COP_WINDOW_MARGIN = 0.05
"""Margin [-, fraction of the sole's half extents] the filter's window keeps around the gait's
own nominal COP envelope (≈ 7 mm along, 3 mm across the sole): chosen, not tuned, so the filter
never clips the planned COP and only acts on deviations from it."""


@dataclass(frozen=True)
class ControllerConfig:
    """Controller settings.

    swing_foot_ik, pelvis_loop, cop_filter: the ankle components (all False = the paper's
    baseline, joint-level tracking everywhere); cop_alpha: sole shrink factor of the COP filter
    (None: :data:`COP_ALPHA_DEFAULT`, raised to the smallest value whose window contains the
    gait's nominal COP with :data:`COP_WINDOW_MARGIN` when the gait needs more; an explicit value
    too small for the gait is refused at construction);
    blend_time [s]: swing/stance blend after a leg swap; impact: the impact detector;
    kp_scale, kd_scale: factors on the model's PD gains; ik_tolerance, ik_max_iterations: the
    swing-foot Newton–Raphson; pelvis_kp_scale, pelvis_kd_scale: gains of the pelvis loop relative
    to the ankle joint gains. Derived, not tuned: 1.0 gives the stance ankle the same stiffness
    and damping against a pelvis error as the joint PD it replaces has against the ankle-angle
    error that the same pelvis error would be with the foot flat (the loop's map is that
    kinematic relation). Before the contact was made faithful (main 5c372e5) kp was 0.5, tuned on
    the old ``hardware`` profile's seeds 0–3; on the faithful contact 0.5 lets the frontal-plane
    error grow step by step in the ``ideal`` profile (roll RMS 1.6° vs 0.4° without the loop;
    1.0: 0.18°). blend_time 0.05 s: chosen (a tenth of the double-support-free step's impact
    transient), not tuned. start_stance: stance leg of the first step. hip_roll, hip_pitch,
    hip_roll_gain, hip_pitch_gain: the hip regulator on the pelvis orientation
    (:mod:`exostab.control.hip_regulator`, off by default so the paper's controller is unchanged).
    foot_placement, placement_gain, placement_max_offset, placement_ramp, placement_deadband [m],
    placement_max_inward [m] (the across clip towards the stance foot; None: as outward),
    placement_along_gain, placement_along_deadband [m] (the along axis's own; None: as across):
    the H-LIP foot placement (:mod:`exostab.control.foot_placement`, off by default; deadband 0).
    placement_gain: fraction of the deadbeat gain, 0.25, tuned (the only tuned value here) on
    the ``ideal`` profile seed 0 and the ``hardware`` profile seeds 0–7 (20 steps) among
    {0.25, 0.5, 1}: at 1 the step-to-step offsets grow on the nominal ideal walk (the stance
    leg's stiff PD already corrects what the LIP law assumes only a step can); 0.5 walked fewer
    hardware steps (median 3 vs 9.5).
    phase_lock, phase_lock_gain [1/s], phase_lock_bias_time [s], phase_lock_rate (low, high),
    phase_lock_deadband [τ]: the step's phase clock pulled towards the COM's progress over the
    stance sole (:mod:`exostab.control.phase_lock`, off by default; gain 1.0 chosen among
    {1, 2, 5} on ``hardware`` seeds 300–319 and pushes of push seed 1, docs/control.md "The
    phase clock"; deadband 0, the plain law). phase_lock_lateral_gain [1/m],
    phase_lock_lateral_deadband [m], phase_lock_lateral_inward_gain [1/m]: the lateral
    timing, the clock sped while the foot placement's law asks for an outward (or, with a
    positive inward gain, a narrower) step, and slowed down to a stop while it asks for a
    narrower one with a negative inward gain (the lateral wait) (the phase lock's module
    docstring; off by default; needs phase_lock and foot_placement); phase_lock_lateral_floor
    [-]: the lowest rate the wait slows the clock to (0, the default: down to a stop).
    com_velocity, com_velocity_time_constant [s]: the placement's COM velocity estimate,
    'difference' (default) or 'kinematic' (:class:`~exostab.control.com_estimator.ComEstimator`).
    posture_trim, trim_gain [-], trim_limit [rad]: the desired pelvis roll/pitch leaned from the
    load cells' COP (:mod:`exostab.control.posture_trim`; gain 0.5 tuned on ``hardware`` seeds
    0–5 between 0.5 and 1.0). feedforward: the gait's joint torques added to the PD
    (:mod:`exostab.control.feedforward`). swing_reach: past τ = 1 without an impact, the swing
    leg's joint targets go on at their τ = 1 velocities instead of holding
    (:meth:`~exostab.control.trajectory.GaitTrajectory.setpoint`), so a foot above a lower floor
    keeps descending until it strikes. standing_calibration: the walk runner stands the robot
    still before the walk and hands the controller a
    :class:`~exostab.control.standing_calibration.StandingCalibration` (the controller itself
    only applies one it is given: it reads its IMUs through the measured biases, and with
    calibration_lean also leans the desired pelvis by the measured COM offset, which walked fewer
    steps, see docs/control.md; with calibration_shift it steps under the measured lateral COM
    offset Δy instead: both legs turn about the pelvis x axis by θ = Δy / L, L the hips' height
    above the soles at zero joint angles, through the hip frontal joints (θ ramped in over the
    first step, θ·τ; :meth:`~exostab.control.hip_regulator.HipRegulator.correction`'s
    ``leg_roll``); with both, the lean keeps its pitch only. Without a calibration both do
    nothing. heading, heading_gain [rad/rad], heading_max_offset [rad]: the heading loop
    through the hip yaw joints (:mod:`exostab.control.heading`). swing_level,
    swing_level_gain (roll, pitch) [rad/rad], swing_level_ramp, swing_level_fade [τ]: the swing
    hip keeps the swing leg at the gait's world attitude against the pelvis's error until it
    lands (:class:`~exostab.control.hip_regulator.HipRegulator`; roll gain 0.5 chosen between
    0.5 and 1 on `hardware` seeds 400–419; pitch 0: 0.25 and 0.5 on seeds 300–349 gave nothing
    measurable, docs/control.md). swing_flat, swing_flat_window (start, end) [τ]: the swing-foot
    IK's target, the gait's own swing-foot tilt, faded to flat over the window, so that a foot
    that lands early or late lands flat (:func:`swing_flat_weight`;
    window (0.6, 0.85) chosen before any walk from the paper gait's tilt, which is still 2° in
    roll at τ = 0.975). forward_lean: with a standing calibration, calibration_lean's pitch
    (−Δx / h, clipped to ±3°) applied only when it leans forward, i.e. when the measured COM is
    behind the model's; a COM in front is left alone (no gain; one-sided because on the
    ``hardware`` profile the two-sided lean finished 83 % of the walks with a torso COM 2.5–5 cm
    behind, against 31 % without, and 45 % of those 2.5–5 cm in front, against 82 %:
    docs/control.md, "The lean, one-sided"). It cannot be combined with calibration_lean. All
    off by default.
    faults: the fault model's thresholds and timers (:class:`~exostab.control.fault_monitor.FaultConfig`).
    """

    swing_foot_ik: bool = True
    pelvis_loop: bool = True
    cop_filter: bool = True
    cop_alpha: float | None = None
    blend_time: float = 0.05
    impact: ImpactDetectorConfig = field(default_factory=ImpactDetectorConfig)
    kp_scale: float = 1.0
    kd_scale: float = 1.0
    ik_tolerance: float = 1e-10
    ik_max_iterations: int = 10
    pelvis_kp_scale: float = 1.0
    pelvis_kd_scale: float = 1.0
    start_stance: str = "right"
    hip_roll: bool = False
    hip_pitch: bool = False
    hip_roll_gain: float = 0.15
    hip_pitch_gain: float = 0.1
    foot_placement: bool = False
    placement_gain: float = 0.25
    placement_max_offset: tuple[float, float] = (0.08, 0.05)
    placement_max_inward: float | None = None
    placement_ramp: float = 0.5
    placement_deadband: float = 0.0
    placement_along_gain: float | None = None
    placement_along_deadband: float | None = None
    phase_lock: bool = False
    phase_lock_gain: float = 1.0
    phase_lock_bias_time: float = 2.0
    phase_lock_rate: tuple[float, float] = (0.5, 2.0)
    phase_lock_deadband: float = 0.0
    phase_lock_lateral_gain: float = 0.0
    phase_lock_lateral_deadband: float = 0.0
    phase_lock_lateral_inward_gain: float = 0.0
    phase_lock_lateral_floor: float = 0.0
    com_velocity: str = "difference"
    com_velocity_time_constant: float = 0.02
    posture_trim: bool = False
    feedforward: bool = False
    swing_reach: bool = False
    standing_calibration: bool = False
    calibration_lean: bool = False
    calibration_shift: bool = False
    trim_gain: float = 0.5
    trim_limit: float = math.radians(3.0)
    heading: bool = False
    heading_gain: float = 0.25
    heading_max_offset: float = math.radians(8.0)
    swing_level: bool = False
    swing_level_gain: tuple[float, float] = (0.5, 0.0)
    swing_level_ramp: float = 0.3
    swing_level_fade: float = 0.2
    swing_flat: bool = False
    swing_flat_window: tuple[float, float] = (0.6, 0.85)
    forward_lean: bool = False
    faults: FaultConfig = field(default_factory=FaultConfig)

    @classmethod
    def from_components(cls, components: str, hips: str = "off", **overrides) -> ControllerConfig:
        """Ankle components: 'on' (all three), 'off' (none) or a comma list of
        :data:`COMPONENTS`; hips: the same for :data:`~exostab.control.hip_regulator.HIP_COMPONENTS`."""
        overrides = {**parse_hip_components(hips), **overrides}
        chosen = select_components(components, COMPONENTS, "ankle")
        return cls(**{name: name in chosen for name in COMPONENTS}, **overrides)

    @property
    def ankle_compensation(self) -> bool:
        """Any ankle component is on."""
        return self.swing_foot_ik or self.pelvis_loop or self.cop_filter


def swing_flat_weight(phase: float, window: tuple[float, float]) -> float:
    """The factor on the gait's swing-foot tilt (``Setpoint.swing_up_in_swing_foot``) with
    ``swing_flat`` on: 1 up to τ = ``window[0]``, a smoothstep down to 0 at ``window[1]``, 0 after
    (the foot flat in the world). A gait lands its swing foot flat at τ = 1 but may tilt it until
    just before (the paper gait: 2° of roll at τ = 0.975, turning at ≈ 80°/s); on a floor higher
    or lower than planned the foot lands early or late, and then on an edge."""
    return 1.0 - smoothstep((phase - window[0]) / (window[1] - window[0]))


def check_swing_flat_window(window: tuple[float, float]) -> None:
    """Raise :class:`~exostab.errors.ConfigError` unless 0 <= start < end <= 1."""
    if len(window) != 2 or not 0.0 <= window[0] < window[1] <= 1.0:
        raise ConfigError(
            f"swing_flat_window: expected (start, end) with 0 <= start < end <= 1, got {tuple(window)}"
        )


def cop_alpha_for_gait(alpha: float | None, nominal_cop: CopEnvelope | None) -> float:
    """The COP filter's α for a gait whose nominal COP reaches ``nominal_cop`` (None: unknown).

    Raises :class:`~exostab.errors.ConfigError` when the gait and α are incompatible: the window
    α × sole must contain the nominal COP envelope with :data:`COP_WINDOW_MARGIN`.
    """
    if alpha is not None and not 0.0 < alpha <= 1.0:
        raise ConfigError(f"cop_alpha: expected 0 < alpha <= 1, got {alpha}")
    if nominal_cop is None:
        return COP_ALPHA_DEFAULT if alpha is None else alpha
    needed = nominal_cop.max_fraction + COP_WINDOW_MARGIN
    if needed > 1.0:
        raise ConfigError(
            f"cop_filter: the gait's nominal COP reaches {nominal_cop.max_fraction:.2f} of the sole's half "
            f"extent; no window alpha <= 1 keeps a {COP_WINDOW_MARGIN:.2f} margin around it (use --ankle "
            "without cop_filter for this gait)"
        )
    if alpha is None:
        return max(COP_ALPHA_DEFAULT, needed)
    if alpha < needed:
        raise ConfigError(
            f"cop_alpha: {alpha:g} would clip this gait's own COP (it reaches {nominal_cop.max_fraction:.2f} "
            f"of the sole's half extent); expected alpha >= {needed:.2f}"
        )
    return alpha


class AnkleCompensationController:
    """The paper's controller for one gait and model (see the module docstring).

    nominal_cop: the gait's nominal COP envelope
    (:func:`exostab.gait.check.nominal_cop_envelope`, computed by the caller: it needs the
    model's inverse dynamics), which sets or checks the COP filter's α; None leaves α unchecked.
    calibration: a standing calibration
    (:func:`exostab.control.standing_calibration.calibrate_standing`) to read the IMUs through
    and lean the desired pelvis by; None: the model's IMU mounts and the gait's pelvis.
    """

    def __init__(
        self,
        gait: Gait,
        description: ExoDescription,
        config: ControllerConfig | None = None,
        nominal_cop: CopEnvelope | None = None,
        calibration: StandingCalibration | None = None,
    ) -> None:
        self.config = config or ControllerConfig()
        if self.config.swing_flat:
            check_swing_flat_window(self.config.swing_flat_window)
        if self.config.forward_lean and self.config.calibration_lean:
            raise ConfigError(
                "forward_lean: it is calibration_lean's pitch made one-sided; expected one of "
                "forward_lean and calibration_lean, not both"
            )
        self.description = description
        self.trajectory = GaitTrajectory(gait, description)
        self.cop_alpha = (
            cop_alpha_for_gait(self.config.cop_alpha, nominal_cop)
            if self.config.cop_filter
            else (self.config.cop_alpha or COP_ALPHA_DEFAULT)
        )
        joints = description.joints
        self.kp = np.array([j.kp for j in joints]) * self.config.kp_scale
        self.kd = np.array([j.kd for j in joints]) * self.config.kd_scale
        self.torque_limit = np.array([j.torque_limit for j in joints])
        self.stance_ankle = {
            side: StanceAnkle(
                description,
                side,
                self.kp,
                self.kd,
                self.config.pelvis_loop,
                self.config.cop_filter,
                self.cop_alpha,
                self.config.pelvis_kp_scale,
                self.config.pelvis_kd_scale,
            )
            for side in SIDES
        }
        self.geometry = {side: self.stance_ankle[side].geometry for side in SIDES}
        self.kinematics = {side: self.stance_ankle[side].kinematics for side in SIDES}
        self.ik = {
            side: SwingFootIK(self.kinematics[side], self.config.ik_tolerance, self.config.ik_max_iterations)
            for side in SIDES
        }
        self.cop = {side: self.stance_ankle[side].cop for side in SIDES}
        self.impact_detector = ImpactDetector(self.config.impact)
        self.monitor = FaultMonitor(description, self.config.faults)
        self.pelvis_imu = PelvisImu(description)
        self.calibration = calibration
        if calibration is not None:
            self.pelvis_imu.correct_bias(calibration.imu_bias["pelvis_imu"])
            for side in SIDES:
                self.kinematics[side].correct_imu_bias(calibration.imu_bias[f"{side}_tibia_imu"])
            if self.config.calibration_lean:
                roll, pitch = calibration.lean_rpy
                # With the shift, the feet go under the lateral offset: a roll lean too would
                # correct it twice.
                self.trajectory.lean(0.0 if self.config.calibration_shift else roll, pitch)
            elif self.config.forward_lean:
                # Forward only (+pitch: the COM measured behind the model's). The gait's COP
                # runs near the heel and the backward falls are the ones left on the tiles, so a
                # COM in front costs margin that is there, and leaning back from it spends the
                # margin that is not.
                self.trajectory.lean(0.0, max(float(calibration.lean_rpy[1]), 0.0))
        self.leg_roll_shift = 0.0
        """[rad] θ of ``calibration_shift`` (0 without it or without a calibration)."""
        if calibration is not None and self.config.calibration_shift:
            self.leg_roll_shift = float(calibration.com_offset[1]) / hip_height_above_soles(description)
        self.hips = HipRegulator(
            description,
            self.config.hip_roll,
            self.config.hip_pitch,
            self.config.hip_roll_gain,
            self.config.hip_pitch_gain,
            level=self.config.swing_level,
            level_gains=self.config.swing_level_gain,
            level_ramp=self.config.swing_level_ramp,
            level_fade=self.config.swing_level_fade,
        )
        self.placement: HlipPlacement | None = None
        if self.config.foot_placement:
            self.placement = HlipPlacement(
                self.trajectory,
                description,
                self.config.placement_gain,
                self.config.placement_max_offset,
                self.config.placement_ramp,
                self.config.placement_deadband,
                reference=com_reference(gait, description),
                max_inward=self.config.placement_max_inward,
                along_gain=self.config.placement_along_gain,
                along_deadband=self.config.placement_along_deadband,
            )
            self.com_estimator = ComEstimator(
                description,
                self.config.com_velocity_time_constant,
                axes="stance_heading",
                heading_offset=self.placement.reference.toe_out,
                velocity=self.config.com_velocity,
            )
            self._walking_in_sole = {side: self.placement.walking_axes_in_sole(side) for side in SIDES}
            self.leg_ik = {side: SwingLegIK(description, side) for side in SIDES}
            self._legs = {side: self.leg_ik[side].kinematics for side in SIDES}
            self._leg_joints = {side: np.array(self._legs[side].joint_indices) for side in SIDES}
        self.feedforward = (
            TorqueFeedforward.shared_from_gait(gait, description) if self.config.feedforward else None
        )
        timed = self.config.phase_lock and self.placement is not None
        for name in ("phase_lock_lateral_gain", "phase_lock_lateral_inward_gain", "phase_lock_lateral_floor"):
            if getattr(self.config, name) != 0.0 and not timed:
                raise ConfigError(
                    f"{name}: expected 0 without phase_lock and foot_placement (the lateral timing "
                    "moves the phase lock's clock by the placement's law)"
                )
        self.phase_lock: PhaseLock | None = None
        if self.config.phase_lock:
            if self.placement is not None:
                reference = self.placement.reference
            else:
                reference = com_reference(gait, description)
            gains = PhaseLockGains(
                self.config.phase_lock_gain,
                self.config.phase_lock_bias_time,
                tuple(self.config.phase_lock_rate),
                self.config.phase_lock_deadband,
                self.config.phase_lock_lateral_gain,
                self.config.phase_lock_lateral_deadband,
                self.config.phase_lock_lateral_inward_gain,
                self.config.phase_lock_lateral_floor,
            )
            self.phase_lock = PhaseLock(reference, description, gains)
        self.trim: PostureTrim | None = None
        if self.config.posture_trim:
            nominal, height = nominal_cop_table(gait, description)
            self.trim = PostureTrim(nominal, height, self.config.trim_gain, self.config.trim_limit)
            self._cells = {side: LoadCellArray.from_foot(description.foot(side)) for side in SIDES}
        self.heading: HeadingLoop | None = None
        if self.config.heading:
            self.heading = HeadingLoop(description, self.config.heading_gain, self.config.heading_max_offset)
        self.reset()

    # ------------------------------------------------------------------ state

    def reset(self, time: float = 0.0) -> None:
        """Start a walk at ``time`` [s] on the configured stance leg."""
        self.stance = Side.parse(self.config.start_stance, "start_stance")
        self.step_start = time
        self.switch_time = -math.inf
        self.steps = 0
        self.monitor.reset(time)
        self._hold_positions = np.zeros(len(self.kp))
        self._frozen_phase = 0.0
        self._tick_cache: dict[str, object] = {}
        # Foot placement: the swing leg's IK offset from the gait (five joints) and the landing
        # offset the stance leg fades out; the last Δu [m] (along, across).
        self._swing_offset = np.zeros(5)
        self._stance_offset = np.zeros(5)
        self.placement_offset = np.zeros(2)
        self._landing_shift = np.zeros(3)
        # The lateral timing's e_out [m] (phase_lock's docstring), from the last tick's law.
        self._outward_error = 0.0
        if self.phase_lock is not None:
            self.phase_lock.reset()
        if self.placement is not None:
            self.com_estimator.reset()
        if self.trim is not None:
            self.trim.reset()
        self.hips.reset()
        if self.heading is not None:
            self.heading.reset()

    @property
    def swing(self) -> str:
        """The current swing side."""
        return self.stance.other

    # ------------------------------------------------------------------ ankle roles

    def _shank_rotation(self, reading: SensorReading, side: str) -> np.ndarray:
        # Memoised per tick: during a blend both ankle roles of a leg need it.
        if side not in self._tick_cache:
            imu = reading.imus[f"{side}_tibia_imu"]
            self._tick_cache[side] = self.kinematics[side].rotation_shank_from_imu(quat_to_matrix(imu.quat))
        return self._tick_cache[side]

    def _pelvis_state(self, reading: SensorReading) -> tuple[np.ndarray, np.ndarray]:
        """Pelvis (roll, pitch, yaw) [rad] and angular velocity in the world [rad/s], once per tick."""
        if "pelvis" not in self._tick_cache:
            self._tick_cache["pelvis"] = self.pelvis_imu.state(reading.imus["pelvis_imu"])
        return self._tick_cache["pelvis"]

    def _swing_torques(
        self,
        reading: SensorReading,
        side: str,
        q_desired: np.ndarray,
        v_desired: np.ndarray,
        target_up: np.ndarray,
    ) -> tuple[np.ndarray, bool, int]:
        geometry = self.geometry[side]
        index = (geometry.index_sagittal, geometry.index_henke)
        q = reading.joint_positions[list(index)]
        v = reading.joint_velocities[list(index)]
        if not self.config.swing_foot_ik:
            target, target_rate, converged, iterations = (
                q_desired[list(index)],
                v_desired[list(index)],
                True,
                0,
            )
        else:
            result = self.ik[side].solve(self._shank_rotation(reading, side), target_up)
            target, target_rate = np.array([result.q_sagittal, result.q_henke]), np.zeros(2)
            converged, iterations = result.converged, result.iterations
        kp, kd = self.kp[list(index)], self.kd[list(index)]
        return kp * (target - q) + kd * (target_rate - v), converged, iterations

    def _stance_torques(
        self,
        reading: SensorReading,
        side: str,
        q_desired: np.ndarray,
        v_desired: np.ndarray,
        setpoint_rpy: np.ndarray,
        setpoint_rate: np.ndarray,
        feedforward: np.ndarray | None = None,
    ) -> tuple[np.ndarray, bool]:
        ankle = self.stance_ankle[side]
        index = ankle.index

        def joint_pd() -> np.ndarray:
            q = reading.joint_positions[index]
            v = reading.joint_velocities[index]
            return self.kp[index] * (q_desired[index] - q) + self.kd[index] * (v_desired[index] - v)

        torques, result = ankle.torques(
            reading,
            joint_pd,
            lambda: self._shank_rotation(reading, side),
            lambda: self._pelvis_state(reading),
            setpoint_rpy,
            setpoint_rate,
            feedforward,
        )
        return torques, result is not None and result.saturated

    def _place_swing_foot(
        self, reading: SensorReading, phase: float, q_desired: np.ndarray, v_desired: np.ndarray
    ) -> tuple[np.ndarray, bool]:
        """Joint targets with the H-LIP landing offset on the swing leg and the fading landing
        offset on the stance leg (:mod:`exostab.control.foot_placement`)."""
        placement = self.placement
        # The law acts on the COM as it would be with the swing leg where the gait puts it: the
        # offset the law itself gives the swing leg (and its tracking lag) moves the whole-body
        # COM too (the legs are a third of the mass), which would feed back into the offset.
        joints = reading.joint_positions.copy()
        swing_joints = self._leg_joints[self.swing]
        joints[swing_joints] = q_desired[swing_joints]
        rates = reading.joint_velocities.copy()
        rates[swing_joints] = v_desired[swing_joints]
        imu = reading.imus["pelvis_imu"]
        state = self.com_estimator.update(reading.time, joints, imu.quat, self.stance, rates, imu.gyro)
        error = placement.error(self.stance, phase, state.position, state.velocity, self._landing_shift)
        # Walking axes, y to the left: a left stance's swing foot is on the right (−y).
        self._outward_error = float(-error[1] if self.stance == "left" else error[1])
        offset = placement.clip(self.stance, error)
        self.placement_offset = offset
        q = q_desired.copy()
        stance_ik = self.leg_ik[self.stance]
        q[stance_ik.indices] += placement.stance_weight(phase) * self._stance_offset
        weight = placement.swing_weight(phase)
        swing_ik = self.leg_ik[self.swing]
        if weight <= 0.0:
            self._swing_offset = np.zeros(5)
            return q, True
        # Target: the gait's swing sole moved by w·Δu along the stance sole's ground axes, both
        # taken at the gait's posture (stance sole flat), so sensor noise does not move the leg.
        stance_pose = self._legs[self.stance].pose(q_desired)
        swing_pose = self._legs[self.swing].pose(q_desired)
        # (Products in com_estimator's fixed order, as the compiled kernel does them.)
        shift = apply3(
            times3(stance_pose.rotation_foot, self._walking_in_sole[self.stance]),
            np.array([weight * offset[0], weight * offset[1], 0.0]),
        )
        # Tilt to keep: the gait's own swing-foot tilt at this posture (exact, so a zero offset
        # leaves the joints untouched).
        up_in_pelvis = stance_pose.rotation_foot[:, 2]
        target_up = apply3(swing_pose.rotation_foot.T, up_in_pelvis)[:2]
        result = swing_ik.solve(
            q_desired,
            swing_pose.sole + shift,
            up_in_pelvis,
            target_up,
            start=q_desired[swing_ik.indices] + self._swing_offset,
        )
        self._swing_offset = result.joint_positions[swing_ik.indices] - q_desired[swing_ik.indices]
        q[swing_ik.indices] = result.joint_positions[swing_ik.indices]
        return q, result.converged

    # ------------------------------------------------------------------ tick

    def tick(self, reading: SensorReading, dt: float | None = None) -> None:
        """:meth:`step` for a loop that reads the result from attributes (the interface of
        :class:`~exostab.control.compiled.CompiledController`): :attr:`torques`, :attr:`impact`,
        :attr:`faults`, :attr:`desired_pelvis_rpy`, :meth:`status`."""
        self._command = self.step(reading, dt)

    @property
    def torques(self) -> np.ndarray:
        """Torques [N·m] of the last :meth:`tick`."""
        return self._command.torques

    @property
    def impact(self) -> bool:
        """An impact was detected at the last :meth:`tick`."""
        return self._command.status.impact

    @property
    def faults(self) -> tuple[str, ...]:
        """Faults flagged at the last :meth:`tick`."""
        return self._command.status.faults

    @property
    def desired_pelvis_rpy(self) -> np.ndarray:
        """The gait's pelvis (roll, pitch, yaw) [rad] at the last :meth:`tick`."""
        return self._command.status.desired_pelvis_rpy

    def status(self) -> ControlStatus:
        """The last :meth:`tick`'s status."""
        return self._command.status

    def step(self, reading: SensorReading, dt: float | None = None) -> ControlCommand:
        """Torques for one control tick. ``dt`` [s]: the control period (None: the fault
        model's nominal ``period``), which the fault monitor checks the time stamps against; the
        computation reads ``reading.time``."""
        check = self.monitor.check(reading, self.config.faults.period if dt is None else dt)
        reading, faults, mode = check.reading, check.faults, check.mode
        self._tick_cache: dict[str, object] = {}
        time = reading.time
        duration = self.trajectory.step_duration[self.stance]
        if check.entered_safe:
            self._hold_positions = reading.joint_positions.copy()
            self._frozen_phase = (time - self.step_start) / duration
        if mode is Mode.SAFE:
            self.step_start = time - self._frozen_phase * duration
        phase = (time - self.step_start) / duration
        cells = reading.load_cells[self.swing]
        excluded = check.excluded_cells[self.swing]
        swing_force = float(cells[:, 2].sum()) if not excluded.any() else float(cells[~excluded, 2].sum())
        impact = mode is not Mode.SAFE and self.impact_detector.detect(phase, swing_force)
        if impact:
            if self.trim is not None:
                self.trim.end_step()
            self.hips.end_step()
            previous_swing = self.swing
            self.stance = previous_swing
            self.step_start = time
            self.switch_time = time
            self.steps += 1
            phase = 0.0
            new_swing = self.swing
            geometry = self.geometry[new_swing]
            self.ik[new_swing].reset(
                float(reading.joint_positions[geometry.index_sagittal]),
                float(reading.joint_positions[geometry.index_henke]),
            )
            # The leg that landed keeps its placement offset and fades it out.
            self._stance_offset, self._swing_offset = self._swing_offset, np.zeros(5)
            self._outward_error = 0.0
            if self.heading is not None:
                self.heading.end_step()
            if self.placement is not None:
                nominal = self.trajectory.setpoint(self.stance, 0.0).joint_positions
                landed = nominal.copy()
                landed[self.leg_ik[self.stance].indices] += self._stance_offset
                self._landing_shift = self.placement.landing_shift(self.stance, nominal, landed)
        setpoint = self.trajectory.setpoint(self.stance, phase, reach=self.config.swing_reach)
        q_desired, v_desired = setpoint.joint_positions, setpoint.joint_velocities
        if self.phase_lock is not None:
            if mode is Mode.SAFE:
                self.phase_lock.hold(time)
            else:
                rate, shift = self.phase_lock.update(
                    time,
                    self.stance,
                    self.swing,
                    phase,
                    reading.joint_positions,
                    q_desired,
                    reading.imus["pelvis_imu"].quat,
                    duration,
                    self._outward_error,
                )
                # The next tick's τ has advanced by rate·dt/T; the gait's velocities by the rate.
                self.step_start -= shift
                v_desired = v_desired * rate
        placement_converged = True
        if self.placement is not None:
            q_desired, placement_converged = self._place_swing_foot(reading, phase, q_desired, v_desired)
        pelvis_target = setpoint.pelvis_rpy
        if self.trim is not None:
            if time - self.switch_time >= self.config.blend_time:
                stance = self.stance
                self.trim.update(stance, phase, reading.load_cells[stance], self._cells[stance])
            trim = np.array([self.trim.roll, self.trim.pitch, 0.0])
            pelvis_target = np.asarray(pelvis_target, dtype=float) + trim
        if self.hips.enabled or self.leg_roll_shift != 0.0:
            error_roll = error_pitch = 0.0
            if self.hips.enabled:
                rpy, _ = self._pelvis_state(reading)
                error_roll = math.remainder(float(pelvis_target[0] - rpy[0]), math.tau)
                error_pitch = math.remainder(float(pelvis_target[1] - rpy[1]), math.tau)
            # The calibration's shift comes in over the first step (the walk starts with both
            # soles down, where a sudden leg turn would push the pelvis sideways at once).
            leg_roll = self.leg_roll_shift * (min(max(phase, 0.0), 1.0) if self.steps == 0 else 1.0)
            q_desired = self.hips.apply(
                q_desired, self.hips.correction(self.stance, phase, error_roll, error_pitch, leg_roll)
            )
        if self.heading is not None:
            rpy, _ = self._pelvis_state(reading)
            self.heading.update(float(rpy[2]), float(setpoint.pelvis_rpy[2]))
            q_desired = self.heading.apply(q_desired, self.stance, phase)
        torques = self.kp * (q_desired - reading.joint_positions) + self.kd * (
            v_desired - reading.joint_velocities
        )
        u_ff = None
        if self.feedforward is not None:
            u_ff = self.feedforward.at(self.stance, phase)
            torques = torques + u_ff

        converged, iterations, saturated = True, 0, False
        if self.config.ankle_compensation:
            blend = (
                smoothstep((time - self.switch_time) / self.config.blend_time)
                if self.config.blend_time > 0
                else 1.0
            )
            for side in SIDES:
                index = [self.geometry[side].index_sagittal, self.geometry[side].index_henke]
                is_stance = side == self.stance
                new = None
                old = None
                for role_stance in (is_stance,) if blend >= 1.0 else (is_stance, not is_stance):
                    if role_stance:
                        value, saturated_here = self._stance_torques(
                            reading,
                            side,
                            q_desired,
                            v_desired,
                            pelvis_target,
                            setpoint.pelvis_rpy_rate,
                            None if u_ff is None else u_ff[index],
                        )
                        saturated = saturated or (saturated_here and is_stance)
                    else:
                        # Past a leg swap, the new stance leg's blended-out swing role keeps the
                        # target of the step that just ended (its foot is flat at impact).
                        target_up = setpoint.swing_up_in_swing_foot if not is_stance else (0.0, 0.0)
                        if self.config.swing_flat and not is_stance:
                            target_up = target_up * swing_flat_weight(phase, self.config.swing_flat_window)
                        value, converged_here, iterations_here = self._swing_torques(
                            reading, side, q_desired, v_desired, target_up
                        )
                        if u_ff is not None:
                            value = value + u_ff[index]
                        if not is_stance:
                            converged, iterations = converged_here, iterations_here
                    if new is None:
                        new = value
                    else:
                        old = value
                torques[index] = new if old is None else blend * new + (1.0 - blend) * old

        weight = self.monitor.resume_weight(time)
        if weight < 1.0:
            hold = (
                self.kp * (self._hold_positions - reading.joint_positions)
                - self.kd * reading.joint_velocities
            )
            torques = weight * torques + (1.0 - weight) * hold
        requested = torques
        torques = np.where(np.isfinite(torques), torques, 0.0)
        torques = np.clip(torques, -self.torque_limit, self.torque_limit)
        status = ControlStatus(
            stance=self.stance,
            phase=phase,
            steps=self.steps,
            impact=impact,
            faults=tuple(faults),
            ik_converged=converged and placement_converged,
            ik_iterations=iterations,
            cop_saturated=saturated,
            desired_pelvis_rpy=setpoint.pelvis_rpy,
            mode=str(mode),
        )
        return ControlCommand(torques=torques, status=status, requested=requested)
