"""The walking controller through the compiled kernel (:mod:`exostab.control.kernel`).

:class:`CompiledController` has the interface of
:class:`~exostab.control.controller.AnkleCompensationController` (``reset``,
``step(reading, dt) -> ControlCommand``) and gives the same torques (bit-equal on recorded
walks; the tests allow 1e-9 N·m): it builds the reference controller, copies everything per gait and
model into flat tables once, and runs each tick in the kernel on the reading's flat buffer.
The kernel's fast check passes only readings that certainly pass every rule of the fault
monitor (:mod:`exostab.control.fault_monitor`); any other reading, and every tick outside the
normal mode, goes through the monitor in Python first (it is rare, and a fault is not a hot
path), then the kernel runs on the clean copy and the safe state's hold is blended in here, in
the reference's order of operations. Every component is compiled, the phase lock, the
H-LIP foot placement (its swing-leg IK and either COM velocity included) and the posture
trim too.

For a loop that must not allocate, :meth:`CompiledController.tick` writes the torques into
:attr:`~CompiledController.torques` and the status into plain attributes instead of building a
:class:`~exostab.control.sensors.ControlCommand`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exostab.control import com_estimator, cop_filter, kernel, pelvis_loop
from exostab.control.com_estimator import ComEstimator
from exostab.control.controller import AnkleCompensationController, ControllerConfig
from exostab.control.fault_monitor import USED_IMUS, Mode
from exostab.control.foot_placement import ComReference
from exostab.control.sensors import ControlCommand, ControlStatus, SensorLayout, SensorReading
from exostab.control.standing_calibration import StandingCalibration
from exostab.errors import ConfigError
from exostab.gait.cop_envelope import CopEnvelope
from exostab.gait.gait_file import Gait
from exostab.model.description import ExoDescription
from exostab.model.side import SIDES

_NORMAL = Mode.NORMAL
_TICK_OK = kernel.TICK_OK
_controller_tick = kernel.controller_tick


class CompiledController:
    """:class:`~exostab.control.controller.AnkleCompensationController` compiled (module
    docstring); same arguments. Raises :class:`~exostab.errors.ConfigError` for a model or a
    gait the kernel's tables cannot hold."""

    def __init__(
        self,
        gait: Gait,
        description: ExoDescription,
        config: ControllerConfig | None = None,
        nominal_cop: CopEnvelope | None = None,
        calibration: StandingCalibration | None = None,
    ) -> None:
        copies = (kernel.COP_SINGULAR, kernel.PELVIS_SINGULAR, kernel.COM_VELOCITY_STEP)
        if copies != (cop_filter.SINGULAR, pelvis_loop.SINGULAR, com_estimator.VELOCITY_STEP):
            # The kernel's own copies (numba freezes a module's globals into its disk cache).
            raise ConfigError("controller: the kernel's thresholds or steps differ from the controller's")
        reference = AnkleCompensationController(gait, description, config, nominal_cop, calibration)
        self.reference = reference
        self.config = reference.config
        self.description = description
        config = reference.config
        trajectory = reference.trajectory
        n = len(description.joint_names)
        geometry = [reference.geometry[side] for side in SIDES]
        kinematics = [reference.kinematics[side] for side in SIDES]
        cops = [reference.cop[side] for side in SIDES]
        for side, cop, g in zip(SIDES, cops, geometry, strict=True):
            if np.any(cop._axis_sagittal != g.axis_sagittal) or np.any(cop._axis_henke != g.axis_henke):
                raise ConfigError(f"controller: the {side} COP filter's axes differ from the ankle's")
        hips = reference.hips
        left_polynomials, right_polynomials = (trajectory.polynomials(side) for side in SIDES)
        polynomial_tables = (
            kernel.T_JOINTS,
            kernel.T_JOINT_RATES,
            kernel.T_PELVIS,
            kernel.T_PELVIS_RATES,
            kernel.T_SWING_UP,
        )
        tables: dict[int, np.ndarray] = {}
        for table, left, right in zip(polynomial_tables, left_polynomials, right_polynomials, strict=True):
            if left.shape != right.shape:
                # Padding would change the BLAS call, hence the rounding: not bit-equal then.
                raise ConfigError("controller: the two stance legs' polynomials differ in degree")
            tables[table] = np.array([left, right])
        degree1 = max(t.shape[2] for t in tables.values())
        impact = config.impact
        faults = config.faults
        params = np.zeros(kernel.N_PARAMS)
        for index, value in (
            (kernel.P_SWING_IK, config.swing_foot_ik),
            (kernel.P_PELVIS_LOOP, config.pelvis_loop),
            (kernel.P_COP_FILTER, config.cop_filter),
            (kernel.P_BLEND_TIME, config.blend_time),
            (kernel.P_IMPACT_THRESHOLD, impact.threshold),
            (kernel.P_IMPACT_MIN_PHASE, impact.min_phase),
            (kernel.P_IMPACT_MAX_PHASE, impact.max_phase),
            (kernel.P_IK_TOLERANCE, config.ik_tolerance),
            (kernel.P_IK_MAX_ITERATIONS, config.ik_max_iterations),
            (kernel.P_PELVIS_KP, config.pelvis_kp_scale),
            (kernel.P_PELVIS_KD, config.pelvis_kd_scale),
            (kernel.P_HIP_ROLL, config.hip_roll),
            (kernel.P_HIP_PITCH, config.hip_pitch),
            (kernel.P_HIP_ROLL_GAIN, config.hip_roll_gain),
            (kernel.P_HIP_PITCH_GAIN, config.hip_pitch_gain),
            (kernel.P_TIME_GAP, faults.max_time_gap_periods),
            (kernel.P_Q_LIMIT, faults.joint_position_limit),
            (kernel.P_SPEED_LIMIT, faults.joint_speed_limit),
            (kernel.P_GYRO_LIMIT, faults.gyro_limit),
            (kernel.P_ACCEL_LIMIT, faults.accel_limit),
            (kernel.P_JUMP_MARGIN, faults.joint_jump_margin),
            (kernel.P_QUAT_LOW, faults.quat_norm_range[0]),
            (kernel.P_QUAT_HIGH, faults.quat_norm_range[1]),
            (kernel.P_CELL_FULL_SCALE, faults.cell_full_scale),
            (kernel.P_CELL_NEGATIVE, faults.cell_negative),
            (kernel.P_CELL_TENSION, faults.cell_tension),
            (kernel.P_SHEAR_FRICTION, faults.shear_friction),
            (kernel.P_FOOT_LIMIT, faults.foot_load_limit),
            (kernel.P_DEAD_LOAD, faults.dead_cell_load),
            (kernel.P_COS_IMU_ENCODER, math.cos(0.9 * faults.imu_encoder_angle)),
            (kernel.P_FEEDFORWARD, config.feedforward),
            (kernel.P_SWING_REACH, config.swing_reach),
            (kernel.P_LEG_ROLL_SHIFT, reference.leg_roll_shift),
            (kernel.P_SWING_LEVEL, config.swing_level),
            (kernel.P_LEVEL_ROLL_GAIN, reference.hips.level_gains[0]),
            (kernel.P_LEVEL_PITCH_GAIN, reference.hips.level_gains[1]),
            (kernel.P_LEVEL_RAMP, reference.hips.level_ramp),
            (kernel.P_LEVEL_FADE, reference.hips.level_fade),
            (kernel.P_SWING_FLAT, config.swing_flat),
            (kernel.P_FLAT_START, config.swing_flat_window[0]),
            (kernel.P_FLAT_END, config.swing_flat_window[1]),
        ):
            params[index] = value
        tables |= {
            kernel.T_PARAMS: params,
            kernel.T_DURATIONS: np.array([trajectory.step_duration[side] for side in SIDES]),
            kernel.T_KP: reference.kp,
            kernel.T_KD: reference.kd,
            kernel.T_TORQUE_LIMIT: reference.torque_limit,
            kernel.T_IMU_TO_SHANK: np.array([k._imu_to_shank for k in kinematics]),
            kernel.T_MOUNT: np.array([g.rotation_mount for g in geometry]),
            kernel.T_AXIS_SAGITTAL: np.array([g.axis_sagittal for g in geometry]),
            kernel.T_AXIS_HENKE: np.array([g.axis_henke for g in geometry]),
            kernel.T_SKEW_SAGITTAL: np.array([k._skew_sa for k in kinematics]),
            kernel.T_SKEW_SAGITTAL2: np.array([k._skew_sa2 for k in kinematics]),
            kernel.T_ANKLE_RANGES: np.array([[g.range_sagittal, g.range_henke] for g in geometry]),
            kernel.T_COP: np.array([[*c.x_range, *c.y_range, c.z_sole, c.min_normal_force] for c in cops]),
            kernel.T_COP_SKEW_HENKE: np.array([c._skew_h for c in cops]),
            kernel.T_COP_SKEW_HENKE2: np.array([c._skew_h2 for c in cops]),
            kernel.T_IMU_TO_PELVIS: reference.pelvis_imu._rotation_imu_to_pelvis,
            kernel.T_HIP_RATE: np.array([hips._rate[side] for side in SIDES]),
            kernel.T_HIP_RANGE: np.array([[hips._range[i] for i in hips._index[side]] for side in SIDES]),
        }
        feedforward = reference.feedforward
        if feedforward is not None:
            tables[kernel.T_FF_TAU] = feedforward.tau
            tables[kernel.T_FEEDFORWARD] = np.array([feedforward.torques[side] for side in SIDES])
        else:
            # Read only when the feedforward is on; the packing needs an array.
            tables[kernel.T_FF_TAU] = np.array([0.0, 1.0])
            tables[kernel.T_FEEDFORWARD] = np.zeros((2, 2, n))
        # Per stance side (SIDES order), the swing reach's time [s] at the swing leg's joints
        # (GaitTrajectory.reach_time; the kernel reaches the rows where it is > 0), 0 elsewhere.
        reach_time = np.zeros((2, n))
        for k, side in enumerate(SIDES):
            reach_time[k, trajectory.swing_joints[side]] = trajectory.reach_time[side]
        tables[kernel.T_SWING_REACH_TIME] = reach_time[None]
        chains = reference.monitor.imu_encoder
        lengths = {len(chains.chains[side]) for side in SIDES}
        if len(lengths) != 1 or max(lengths) > kernel.MAX_CHAIN:
            raise ConfigError(
                f"controller: the pelvis → tibia chains must have the same length <= {kernel.MAX_CHAIN}, "
                f"got {sorted(len(chains.chains[side]) for side in SIDES)}"
            )
        tables |= {
            kernel.T_CHAIN_FIXED: np.array([link[0] for side in SIDES for link in chains.chains[side]]),
            kernel.T_CHAIN_AXIS: np.array([[link[1] for link in chains.chains[side]] for side in SIDES]),
            kernel.T_IMU_MOUNTS: np.array(
                [chains._pelvis_mount_t, *(chains._tibia_mount[side] for side in SIDES)]
            ),
        }
        lock = reference.phase_lock
        placement = reference.placement
        if lock is not None:
            bodies = _body_tables(lock._estimator, lock._leg_joints, lock.reference, n)
        elif placement is not None:
            bodies = _body_tables(reference.com_estimator, reference._leg_joints, placement.reference, n)
        else:
            bodies = _no_body_tables(n)
        tables |= bodies.tables
        legs = _placement_tables(reference, n)
        tables |= legs.tables
        trim = reference.trim
        tables |= _trim_tables(reference)
        if placement is not None:
            for index, value in (
                (kernel.P_PLACEMENT, 1.0),
                (kernel.P_PLACE_GAIN, placement.gain),
                (kernel.P_PLACE_MAX_ALONG, placement.max_offset[0]),
                (kernel.P_PLACE_MAX_ACROSS, placement.max_offset[1]),
                (kernel.P_PLACE_MAX_INWARD, placement.max_inward),
                (kernel.P_PLACE_RAMP, placement.ramp),
                (kernel.P_PLACE_DEADBAND, placement.deadband),
                (kernel.P_PLACE_ALONG_GAIN, placement.along_gain),
                (kernel.P_PLACE_ALONG_DEADBAND, placement.along_deadband),
                (kernel.P_PLACE_VELOCITY_GAIN, placement.gains.velocity_gain),
                (kernel.P_COM_TIME_CONSTANT, reference.com_estimator.time_constant),
                (kernel.P_COM_KINEMATIC, float(reference.com_estimator.velocity_mode == "kinematic")),
                (kernel.P_LEG_IK_TOLERANCE, reference.leg_ik["left"].tolerance),
                (kernel.P_LEG_IK_MAX_ITERATIONS, reference.leg_ik["left"].max_iterations),
            ):
                params[index] = value
        if trim is not None:
            for index, value in (
                (kernel.P_TRIM, 1.0),
                (kernel.P_TRIM_GAIN, trim.gain),
                (kernel.P_TRIM_LIMIT, trim.limit),
                (kernel.P_TRIM_HEIGHT, trim.height),
                (kernel.P_TRIM_MIN_FORCE, trim.min_normal_force),
            ):
                params[index] = value
        if lock is not None:
            gains = lock.gains
            for index, value in (
                (kernel.P_PHASE_LOCK, 1.0),
                (kernel.P_LOCK_GAIN, gains.gain),
                (kernel.P_LOCK_BIAS_TIME, gains.bias_time),
                (kernel.P_LOCK_RATE_LOW, gains.rate[0]),
                (kernel.P_LOCK_RATE_HIGH, gains.rate[1]),
                (kernel.P_LOCK_DEADBAND, gains.deadband),
                (kernel.P_LOCK_LATERAL_GAIN, gains.lateral_gain),
                (kernel.P_LOCK_LATERAL_DEADBAND, gains.lateral_deadband),
                (kernel.P_LOCK_LATERAL_INWARD_GAIN, gains.lateral_inward_gain),
                (kernel.P_LOCK_LATERAL_FLOOR, gains.lateral_floor),
            ):
                params[index] = value
        if lock is not None or placement is not None:
            estimator = lock._estimator if lock is not None else reference.com_estimator
            params[kernel.P_TOTAL_MASS] = estimator.kinematics.total_mass
        heading = reference.heading
        if heading is not None:
            params[kernel.P_HEADING] = 1.0
            params[kernel.P_HEADING_GAIN] = heading.gain
            params[kernel.P_HEADING_MAX] = heading.max_offset
            params[kernel.P_YAW_RANGE : kernel.P_YAW_RANGE + 4] = [
                bound for side in SIDES for bound in heading.range[side]
            ]
        self._floats, self._ints = _pack(tables)
        self._ints[kernel.I_BODY_COUNT] = bodies.count
        self._ints[kernel.I_BODY_PARENT : kernel.I_BODY_PARENT + bodies.count] = bodies.parents
        self._ints[kernel.I_BODY_JOINT : kernel.I_BODY_JOINT + bodies.count] = bodies.joints
        self._ints[kernel.I_FOOT_BODY : kernel.I_FOOT_BODY + 2] = bodies.feet
        self._ints[kernel.I_LEG_LENGTH] = legs.length
        for k in range(2):
            start = kernel.I_LEG_JOINT + k * kernel.MAX_LEG
            self._ints[start : start + legs.length] = legs.chain_joints[k]
            self._ints[kernel.I_LEG_IK + 5 * k : kernel.I_LEG_IK + 5 * k + 5] = legs.ik_joints[k]
            self._ints[kernel.I_LEG_COLUMN + 5 * k : kernel.I_LEG_COLUMN + 5 * k + 5] = legs.ik_columns[k]
        if placement is not None and n > kernel.MAX_PLACE_JOINTS:
            raise ConfigError(
                f"controller: the kernel's foot placement holds at most {kernel.MAX_PLACE_JOINTS} joints"
            )
        # None without the phase lock and the placement (the COM estimate's only users): the
        # kernel is then compiled without the estimate's code.
        self._lock_work = (
            np.zeros(15 * bodies.count + n + kernel.LOCK_SCRATCH)
            if lock is not None or placement is not None
            else None
        )
        # None without the placement: the kernel is then compiled without its code.
        self._place_work = np.zeros(kernel.PLACE_SCRATCH) if placement is not None else None
        self._ints[kernel.I_ANKLE_INDEX : kernel.I_ANKLE_INDEX + 4] = [
            index for g in geometry for index in (g.index_sagittal, g.index_henke)
        ]
        self._ints[kernel.I_HIP_INDEX : kernel.I_HIP_INDEX + 4] = [
            index for side in SIDES for index in hips._index[side]
        ]
        if heading is not None:
            self._ints[kernel.I_YAW_INDEX : kernel.I_YAW_INDEX + 2] = [heading.index[side] for side in SIDES]
        self._ints[kernel.I_CHAIN_LENGTH] = lengths.pop()
        for k, side in enumerate(SIDES):
            indices = chains.joint_indices[side]
            start = kernel.I_CHAIN_INDEX + k * kernel.MAX_CHAIN
            self._ints[start : start + len(indices)] = indices
        if 3 * n + 8 + kernel.WORK_SCRATCH > kernel.WORK_POWERS:
            raise ConfigError(
                "controller: the kernel's scratch holds at most "
                f"{(kernel.WORK_POWERS - 8 - kernel.WORK_SCRATCH) // 3} joints"
            )
        # Every float array the kernel reads or writes, in one arena, and every int in one
        # array (kernel.controller_tick): the attributes below are views on them.
        sizes = [
            self._floats.size,
            kernel.N_STATE,
            kernel.WORK_POWERS + degree1,
            4 * 3 * 3,
            n,
            n,
            kernel.N_STATUS,
        ]
        starts = np.concatenate([[0], np.cumsum(sizes)])
        self._arena = np.zeros(starts[-1])
        segments = [self._arena[a:b] for a, b in zip(starts[:-1], starts[1:], strict=True)]
        segments[0][:] = self._floats
        self._floats, self._state, self._work = segments[0], segments[1], segments[2]
        self._matrices = segments[3].reshape((4, 3, 3))
        self.torques = segments[4]
        """Torques [N·m] of the last :meth:`tick` (rewritten in place)."""
        self.requested = segments[5]
        """The last tick's command before the final guard and clip [N·m] (rewritten in place)."""
        self._status = segments[6]
        self._packed = np.zeros(kernel.N_PACKED_INTS, dtype=np.int64)
        self._packed[: kernel.N_INTS] = self._ints
        self._packed[kernel.I_SEGMENTS : kernel.I_OFFSETS] = starts
        self._ints = self._packed[: kernel.N_INTS]
        self._offsets = self._packed[kernel.I_OFFSETS : kernel.I_OFFSETS + kernel.N_OFFSETS]
        self.monitor = reference.monitor
        self._period = faults.period
        self._dt_range = faults.dt_range
        self._hold_positions = np.zeros(n)
        self._frozen_phase = 0.0
        self._desired_rpy = self._status[kernel.ST_RPY : kernel.ST_RPY + 3]
        self._layout: SensorLayout | None = None
        self._last: SensorReading | None = None
        self.faults: tuple[str, ...] = ()
        """Faults flagged at the last tick."""
        self.reset()

    def reset(self, time: float = 0.0) -> None:
        """Start a walk at ``time`` [s] on the configured stance leg (the swing-foot IK keeps its
        warm start, as the reference's does)."""
        self._state[kernel.S_STANCE] = SIDES.index(self.config.start_stance)
        self._state[kernel.S_STEP_START] = time
        self._state[kernel.S_SWITCH_TIME] = -math.inf
        self._state[kernel.S_STEPS] = 0
        self._state[kernel.S_IMPACT_OFF :] = 0.0
        self._state[kernel.S_LOCK_RATE] = 1.0
        self.monitor.reset(time)
        self.faults = ()

    def _bind(self, layout: SensorLayout) -> None:
        if layout.joint_count != self.torques.size or set(layout.sides) != set(SIDES):
            raise ConfigError(
                f"reading: expected {self.torques.size} joints and feet {SIDES}, got "
                f"{layout.joint_count} joints and feet {layout.sides}"
            )
        for name in ("pelvis_imu", *USED_IMUS):
            if name not in layout.imu_names:
                raise ConfigError(f"reading: no {name} (the controller reads {', '.join(USED_IMUS)})")
        offsets = [layout.positions, layout.velocities, layout.imu("pelvis_imu")]
        offsets += [layout.imu(f"{side}_tibia_imu") for side in SIDES]
        offsets += [layout.cells(side) for side in SIDES]
        self._offsets[:] = offsets
        self._layout = layout
        self._last = SensorReading.on_buffer(layout)
        # The kernel's arguments before and after (check, has_last, dt), gathered once: the
        # fast path then looks up no attribute per argument.
        self._head = (self._arena, self._packed)
        self._tail = (self._last.buffer, self._lock_work, self._place_work)
        if self.monitor.last is not None:
            # A reading of another layout: its values cannot be compared with the last one's.
            self.monitor.reset(self.monitor.last.time)

    def _run(self, buffer: np.ndarray, check: bool, dt: float) -> int:
        has_last = self.monitor.last is not None
        return kernel.controller_tick(buffer, *self._head, check, has_last, dt, *self._tail)

    def tick(self, reading: SensorReading, dt: float | None = None) -> None:
        """One control tick (``dt`` [s]: the control period, None: the fault model's nominal
        period): :attr:`torques` and the status attributes are rewritten."""
        if reading.layout is not self._layout and reading.layout != self._layout:
            self._bind(reading.layout)
        monitor = self.monitor
        if dt is None:
            dt = self._period
        low, high = self._dt_range
        if (
            monitor.mode is _NORMAL
            and monitor.clock_offset == 0.0  # the kernel reads the time stamp as it is
            and low <= dt <= high
            and _controller_tick(reading.buffer, *self._head, True, monitor.last is not None, dt, *self._tail)
            == _TICK_OK
        ):
            # The kernel checked the reading and copied it into the monitor's last reading.
            monitor.accept(self._last)
            if self.faults:
                self.faults = ()
            return
        check = monitor.check(reading, dt)
        clean = check.reading
        self._last.buffer[:] = clean.buffer
        monitor.last = self._last
        self.faults = check.faults
        state = self._state
        time = clean.time
        stance = int(state[kernel.S_STANCE])
        duration = self.reference.trajectory.step_duration[SIDES[stance]]
        if check.entered_safe:
            self._hold_positions[:] = clean.joint_positions
            self._frozen_phase = (time - state[kernel.S_STEP_START]) / duration
        safe = check.mode is Mode.SAFE
        if safe:
            state[kernel.S_STEP_START] = time - self._frozen_phase * duration
        state[kernel.S_IMPACT_OFF] = 1.0 if safe else 0.0
        for k, side in enumerate(SIDES):
            state[kernel.S_EXCLUDED + 4 * k : kernel.S_EXCLUDED + 4 * k + 4] = check.excluded_cells[side]
        code = self._run(clean.buffer, False, dt)
        assert code == kernel.TICK_OK
        weight = monitor.resume_weight(time)
        if weight < 1.0:
            # The reference's order: blend the unclipped command, then guard and clip.
            hold = self.reference.kp * (self._hold_positions - clean.joint_positions) - (
                self.reference.kd * clean.joint_velocities
            )
            requested = weight * self.requested + (1.0 - weight) * hold
            self.requested[:] = requested
            limit = self.reference.torque_limit
            self.torques[:] = np.clip(np.where(np.isfinite(requested), requested, 0.0), -limit, limit)

    # ------------------------------------------------------------------ status

    @property
    def stance(self) -> str:
        """The current stance side."""
        return SIDES[int(self._state[kernel.S_STANCE])]

    @property
    def swing(self) -> str:
        """The current swing side."""
        return SIDES[1 - int(self._state[kernel.S_STANCE])]

    @property
    def steps(self) -> int:
        """Impacts detected since :meth:`reset`."""
        return int(self._state[kernel.S_STEPS])

    @property
    def impact(self) -> bool:
        """An impact was detected at the last tick."""
        return bool(self._status[kernel.ST_IMPACT])

    @property
    def phase(self) -> float:
        """τ of the current step at the last tick."""
        return float(self._status[kernel.ST_PHASE])

    @property
    def desired_pelvis_rpy(self) -> np.ndarray:
        """The gait's pelvis (roll, pitch, yaw) [rad] at the last tick (a view, the same array
        at every tick)."""
        return self._desired_rpy

    def status(self) -> ControlStatus:
        """The last tick's status as the reference reports it."""
        values = self._status
        return ControlStatus(
            stance=self.stance,
            phase=float(values[kernel.ST_PHASE]),
            steps=self.steps,
            impact=bool(values[kernel.ST_IMPACT]),
            faults=self.faults,
            ik_converged=bool(values[kernel.ST_CONVERGED]),
            ik_iterations=int(values[kernel.ST_ITERATIONS]),
            cop_saturated=bool(values[kernel.ST_SATURATED]),
            desired_pelvis_rpy=values[kernel.ST_RPY : kernel.ST_RPY + 3].copy(),
            mode=str(self.monitor.mode),
        )

    @property
    def mode(self) -> str:
        """The fault mode after the last tick ('normal', 'safe', 'resuming')."""
        return str(self.monitor.mode)

    def step(self, reading: SensorReading, dt: float | None = None) -> ControlCommand:
        """Torques for one control tick (the reference's interface)."""
        self.tick(reading, dt)
        return ControlCommand(
            torques=self.torques.copy(), status=self.status(), requested=self.requested.copy()
        )


def _pack(tables: dict[int, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """All tables in one float64 array, and the int array of their (offset, d0, d1, d2)
    descriptors (shapes left-padded with 1 to three dimensions)."""
    floats, ints, offset = [], np.zeros(kernel.N_INTS, dtype=np.int64), 0
    for table in range(kernel.N_TABLES):
        array = np.ascontiguousarray(tables[table], dtype=float)
        shape = (1,) * (3 - array.ndim) + array.shape
        ints[4 * table : 4 * table + 4] = (offset, *shape)
        floats.append(array.ravel())
        offset += array.size
    return np.concatenate(floats), ints


@dataclass(frozen=True)
class _BodyTables:
    """The phase lock's tables (kernel ``T_BODY_*`` … ``T_LEG_MASK``) and integer rows."""

    tables: dict[int, np.ndarray]
    count: int
    parents: list[int]
    joints: list[int]
    feet: list[int]


def _body_tables(
    estimator: ComEstimator, leg_joints: dict[str, np.ndarray], reference: ComReference, n: int
) -> _BodyTables:
    """The COM estimator's body kinematics (the phase lock's or the foot placement's: the
    same), the legs' joints and the gait's COM as tables."""
    kinematics = estimator.kinematics
    links = kinematics._bodies
    count = len(links) + 1
    if count > kernel.MAX_BODIES:
        raise ConfigError(
            f"controller: the COM estimate's kernel holds at most {kernel.MAX_BODIES} bodies, got {count}"
        )
    leg_mask = np.zeros((2, n))
    for k, side in enumerate(SIDES):
        leg_mask[k, leg_joints[side]] = 1.0
    tables = {
        kernel.T_BODY_FIXED: np.array([link[1] for link in links]),
        kernel.T_BODY_OFFSET: np.array([link[2] for link in links])[None],
        kernel.T_BODY_SKEW: np.array([link[3] for link in links]),
        kernel.T_BODY_SKEW2: np.array([link[4] for link in links]),
        kernel.T_BODY_MASS: kinematics.masses,
        kernel.T_BODY_COM: kinematics.coms_in_body[None],
        kernel.T_SOLE: np.array([estimator._feet[side][1] for side in SIDES])[None],
        kernel.T_LOCK_IMU: estimator._rotation_imu_in_pelvis,
        kernel.T_LOCK_X: np.array([reference.position[side][:, 0] for side in SIDES])[None],
        kernel.T_LOCK_TAU: reference.tau,
        kernel.T_TOE_OUT: np.array([estimator.heading_offset.get(side, 0.0) for side in SIDES]),
        kernel.T_LEG_MASK: leg_mask[None],
    }
    parents = [0] + [link[0] for link in links]
    joints = [-1] + [-1 if link[5] is None else link[5] for link in links]
    feet = [estimator._feet[side][0] for side in SIDES]
    return _BodyTables(tables, count, parents, joints, feet)


def _no_body_tables(n: int) -> _BodyTables:
    """Placeholders of the COM estimate's tables (never read when neither the phase lock nor
    the foot placement is on; the packing needs arrays)."""
    tables = {
        table: np.zeros(shape)
        for table, shape in (
            (kernel.T_BODY_FIXED, (1, 3, 3)),
            (kernel.T_BODY_OFFSET, (1, 1, 3)),
            (kernel.T_BODY_SKEW, (1, 3, 3)),
            (kernel.T_BODY_SKEW2, (1, 3, 3)),
            (kernel.T_BODY_MASS, (1, 1, 1)),
            (kernel.T_BODY_COM, (1, 1, 3)),
            (kernel.T_SOLE, (1, 2, 3)),
            (kernel.T_LOCK_IMU, (1, 3, 3)),
            (kernel.T_LOCK_X, (1, 2, 2)),
            (kernel.T_LOCK_TAU, (1, 1, 2)),
            (kernel.T_TOE_OUT, (1, 1, 2)),
            (kernel.T_LEG_MASK, (1, 2, n)),
        )
    }
    return _BodyTables(tables, 1, [0], [-1], [0, 0])


@dataclass(frozen=True)
class _LegTables:
    """The foot placement's tables (kernel ``T_LEG_*`` … ``T_SOLE_IN_WALK``) and integer rows:
    the chain length and, per leg (SIDES order), the chain's joints and the IK's five joints
    and their places in the chain."""

    tables: dict[int, np.ndarray]
    length: int
    chain_joints: list[list[int]]
    ik_joints: list[list[int]]
    ik_columns: list[list[int]]


def _placement_tables(reference: AnkleCompensationController, n: int) -> _LegTables:
    """The reference's foot placement (legs, IK, gait COM) as tables; placeholders without it."""
    placement = reference.placement
    if placement is None:
        shapes = {
            kernel.T_LEG_FIXED: (1, 3, 3),
            kernel.T_LEG_OFFSET: (1, 1, 3),
            kernel.T_LEG_AXIS: (1, 1, 3),
            kernel.T_LEG_SKEW: (1, 3, 3),
            kernel.T_LEG_SKEW2: (1, 3, 3),
            kernel.T_LEG_SOLE: (1, 2, 3),
            kernel.T_LEG_RANGE: (2, 5, 2),
            kernel.T_PLACE_POSITION: (2, 2, 3),
            kernel.T_PLACE_VELOCITY: (2, 2, 3),
            kernel.T_WALK_IN_SOLE: (2, 3, 3),
            kernel.T_SOLE_IN_WALK: (2, 3, 3),
        }
        return _LegTables(
            {table: np.zeros(shape) for table, shape in shapes.items()},
            0,
            [[], []],
            [[0] * 5] * 2,
            [[0] * 5] * 2,
        )
    legs = [reference.leg_ik[side] for side in SIDES]
    chains = [leg.kinematics._chain for leg in legs]
    lengths = {len(chain) for chain in chains}
    if len(lengths) != 1 or max(lengths) > kernel.MAX_LEG:
        raise ConfigError(
            f"controller: the legs' chains must have the same length <= {kernel.MAX_LEG}, got "
            f"{[len(chain) for chain in chains]}"
        )
    if len({(leg.tolerance, leg.max_iterations) for leg in legs}) != 1:
        raise ConfigError("controller: the two swing-leg IKs' tolerances differ")
    tables = {
        kernel.T_LEG_FIXED: np.array([link[1] for chain in chains for link in chain]),
        kernel.T_LEG_OFFSET: np.array([[link[0] for link in chain] for chain in chains]),
        kernel.T_LEG_AXIS: np.array([[link[2] for link in chain] for chain in chains]),
        kernel.T_LEG_SKEW: np.array([link[3] for chain in chains for link in chain]),
        kernel.T_LEG_SKEW2: np.array([link[4] for chain in chains for link in chain]),
        kernel.T_LEG_SOLE: np.array([leg.kinematics.sole_in_foot for leg in legs])[None],
        kernel.T_LEG_RANGE: np.array([np.stack((leg.lower, leg.upper), axis=1) for leg in legs]),
        kernel.T_PLACE_POSITION: np.array([placement.reference.position[side] for side in SIDES]),
        kernel.T_PLACE_VELOCITY: np.array([placement.reference.velocity[side] for side in SIDES]),
        kernel.T_WALK_IN_SOLE: np.array([reference._walking_in_sole[side] for side in SIDES]),
        kernel.T_SOLE_IN_WALK: np.array([placement.reference.toe_out_rotation(side) for side in SIDES]),
    }
    return _LegTables(
        tables,
        lengths.pop(),
        [[link[5] for link in chain] for chain in chains],
        [[int(i) for i in leg.indices] for leg in legs],
        [[int(c) for c in leg._columns] for leg in legs],
    )


def _trim_tables(reference: AnkleCompensationController) -> dict[int, np.ndarray]:
    """The reference's posture trim (the nominal COP over τ, the cells) as tables; placeholders
    without it."""
    trim = reference.trim
    if trim is None:
        return {
            kernel.T_TRIM_TAU: np.array([0.0, 1.0]),
            kernel.T_TRIM_COP: np.zeros((2, 2)),
            kernel.T_TRIM_CELLS: np.zeros((2, 4, 3)),
        }
    tau = trim.nominal.tau
    if not np.all(np.diff(tau) > 0.0):
        # The kernel's interpolation assumes it (np.interp does not need it).
        raise ConfigError("posture_trim: the nominal COP table's τ is not strictly increasing")
    return {
        kernel.T_TRIM_TAU: tau,
        kernel.T_TRIM_COP: np.ascontiguousarray(trim.nominal.cop.T),
        kernel.T_TRIM_CELLS: np.array([reference._cells[side].position_cells_in_sole for side in SIDES]),
    }


def make_controller(
    gait: Gait,
    description: ExoDescription,
    config: ControllerConfig | None = None,
    nominal_cop: CopEnvelope | None = None,
    compiled: bool = True,
    calibration: StandingCalibration | None = None,
) -> CompiledController | AnkleCompensationController:
    """The compiled controller, or the reference when ``compiled`` is False."""
    config = config or ControllerConfig()
    if compiled:
        return CompiledController(gait, description, config, nominal_cop, calibration)
    return AnkleCompensationController(gait, description, config, nominal_cop, calibration)
