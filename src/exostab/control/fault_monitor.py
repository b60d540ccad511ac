"""The walking controller's sensor fault model: detect every fault on the tick it arrives, hold
the last valid value for a bounded time, then reach a safe state, and recover (issue 13).

Follows what exoskeleton safety practice asks for (IEC 80601-2-78, ISO 13482: detect the
fault, reach a safe state, tell the operator). :class:`FaultMonitor` checks each reading before
the controller uses it and returns a cleaned copy plus the flags, so the controller never sees
a non-finite, out-of-range or implausible value. The rules (thresholds in :class:`FaultConfig`;
``docs/faults.md`` has the full table: fault → detection → action → flag, with the margins
measured on clean walks):

- non-finite or out-of-range value (``nan:``/``spike:<channel>``): the last valid value is held;
- quaternion norm outside [0.9, 1.1] (``quat_norm:imus.<name>``): the last valid one is held;
- encoder jump beyond the speed limit times the time since the encoder's value was last
  accepted, plus a margin, e.g. a sign flip (``jump:joint_positions``): held (so a persistent
  flip of q is caught for (2|q| − margin) / speed limit, 10 ms at 0.3 rad; on the hip and knee
  joints the IMU/encoder check below catches it for as long as it lasts);
- load cells: a foot pulled down more than friction on the sole's sides can explain,
  ΣFz < −(50 N + 1.5 |ΣF_xy|) (``negative_load:<side>``), or ΣFz above 18 kN
  (``implausible_load:<side>``), a cell pulling more than the foot's load and shear can explain
  (``negative_cell:<side>[i]``), an axis at full scale (10 kN) (``saturated_cell:<side>[i]``), an
  all-zero cell on a loaded foot (``dead_cell:<side>[i]``): held (a dead cell stays 0), and left
  out of the impact detector's sum;
- the tibia IMU's orientation relative to the pelvis IMU against the hip and knee encoders'
  kinematics (``disagree:<side>_leg``): that leg's hip/knee encoders and tibia IMU are held;
- time stamp non-finite, backwards, repeated or jumping more than 5 periods
  (``time:nonfinite``/``backwards``/``repeated``/``jump``): the time becomes last + dt (and a
  backwards or repeated packet's values are replaced by the last valid ones); two consecutive
  stamps consistent with each other after a jump re-anchor the controller's clock to the
  sensor's (:attr:`FaultMonitor.clock_offset`), which stays continuous;
- ``dt`` non-finite or outside [0.1, 20] ms (``dt``): the nominal period is used;
- a stale reading, every measured value bit-identical to the last while time advanced
  (``stale``).

Modes (:class:`Mode`): ``normal``; a fault run (consecutive faulty ticks) longer than
``hold_time`` enters ``safe``: the step phase freezes and joint PD holds the pose measured on
entry (no ankle compensation, no impact detection); after ``recover_time`` of valid readings the
controller ``resuming``: the phase runs on from where it froze and the torques blend from the
hold back to the walking controller's over ``resume_time``; then ``normal`` again. The flags of a
tick are all raised on that tick (never later), and the mode is reported with them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from exostab.control.ankle_kinematics import axis_rotation, skew
from exostab.control.sensors import SensorLayout, SensorReading
from exostab.errors import ConfigError
from exostab.model.description import ExoDescription, quat_to_matrix
from exostab.model.side import SIDES

USED_IMUS = ("pelvis_imu", "left_tibia_imu", "right_tibia_imu")
"""The IMUs the controller reads (the others are passed through unchecked)."""


class Mode(StrEnum):
    """The controller's fault mode (module docstring)."""

    NORMAL = "normal"
    SAFE = "safe"
    RESUMING = "resuming"


@dataclass(frozen=True)
class FaultConfig:
    """Thresholds and times of the fault model (module docstring).

    period [s]: nominal control period (the time step used when ``dt`` or the time stamp is
    invalid); dt_range [s]; max_time_gap_periods: a time stamp more than this many periods after
    the last is a jump; joint_position_limit [rad], joint_speed_limit [rad/s], gyro_limit
    [rad/s], accel_limit [m/s²]: plausible ranges; joint_jump_margin [rad]: encoder jump beyond
    ``joint_speed_limit · Δt``; quat_norm_range: accepted |q|; cell_full_scale [N]: a load-cell
    axis at or above it is saturated; cell_negative [N], shear_friction [-]: a foot's summed Fz
    below −(cell_negative + shear_friction · |ΣF_xy|) is a fault (friction on a side face of the
    sole can pull it down; 1.5 is above the highest floor friction of the profiles, 1.4), and
    so is a cell's Fz below −(cell_negative + cell_tension · (|ΣFz| + |ΣF_xy|));
    foot_load_limit [N]: a foot's summed Fz above it is implausible (about 14 × the loaded
    exoskeleton's weight); dead_cell_load [N]: a foot loaded above it with an all-zero cell has a dead cell;
    imu_encoder_angle [rad]: tibia IMU vs encoder kinematics; hold_time, recover_time,
    resume_time [s]: the modes' timers.

    Calibration (``benchmarks/fault_margins.py``, 108 clean walks: 9 gaits and users × 4
    profiles × 3 seeds): cell_full_scale, foot_load_limit and cell_tension are ≈ 1.5× the
    largest clean value (MuJoCo's impact peaks reach 6.7 kN on a cell and 11.9 kN on a foot; a
    cell's pull needs 2.3 × (|ΣFz| + |ΣF_xy|) while a robot falls); the margins of every rule
    are in ``docs/faults.md``.
    """

    period: float = 0.001
    dt_range: tuple[float, float] = (1e-4, 0.02)
    max_time_gap_periods: float = 5.0
    joint_position_limit: float = 10.0
    joint_speed_limit: float = 50.0
    gyro_limit: float = 50.0
    accel_limit: float = 500.0
    joint_jump_margin: float = 0.05
    quat_norm_range: tuple[float, float] = (0.9, 1.1)
    cell_full_scale: float = 10000.0
    cell_negative: float = 50.0
    cell_tension: float = 4.0
    shear_friction: float = 1.5
    foot_load_limit: float = 18000.0
    dead_cell_load: float = 200.0
    imu_encoder_angle: float = 0.25
    hold_time: float = 0.05
    recover_time: float = 0.1
    resume_time: float = 0.3

    def __post_init__(self) -> None:
        for name in (
            "period",
            "max_time_gap_periods",
            "joint_position_limit",
            "joint_speed_limit",
            "gyro_limit",
            "accel_limit",
            "cell_full_scale",
            "imu_encoder_angle",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f"faults.{name}: expected a finite number > 0, got {value!r}")
        for name in (
            "joint_jump_margin",
            "cell_negative",
            "cell_tension",
            "shear_friction",
            "foot_load_limit",
            "dead_cell_load",
            "hold_time",
            "recover_time",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"faults.{name}: expected a finite number >= 0, got {value!r}")
        if not (math.isfinite(self.resume_time) and self.resume_time > 0.0):
            raise ConfigError(f"faults.resume_time: expected a finite number > 0, got {self.resume_time!r}")
        low, high = self.quat_norm_range
        if not 0.0 < low < 1.0 < high:
            raise ConfigError(
                f"faults.quat_norm_range: expected 0 < low < 1 < high, got {self.quat_norm_range}"
            )
        low, high = self.dt_range
        if not 0.0 < low <= self.period <= high:
            raise ConfigError(f"faults.dt_range: expected 0 < low <= period <= high, got {self.dt_range}")


class ImuEncoderCheck:
    """The tibia IMUs' orientation relative to the pelvis IMU, predicted from the hip and knee
    encoders (the chain pelvis → tibia of the model), against the measured one."""

    def __init__(self, description: ExoDescription) -> None:
        imus = {imu.name: imu for imu in description.imus}
        missing = [name for name in USED_IMUS if name not in imus]
        if missing:
            raise ConfigError(f"model: no {', '.join(missing)} (the controller reads {', '.join(USED_IMUS)})")
        pelvis = imus["pelvis_imu"]
        if pelvis.body != description.root.name:
            raise ConfigError("model: pelvis_imu must be on the pelvis body")
        self._pelvis_mount_t = quat_to_matrix(pelvis.quat).T
        names = description.joint_names
        # Per side, pelvis → tibia: (fixed rotation, unit axis, joint index, [axis]×, [axis]×²).
        self.chains: dict[str, list[tuple[np.ndarray, np.ndarray, int, np.ndarray, np.ndarray]]] = {}
        self._tibia_mount: dict[str, np.ndarray] = {}
        self.joint_indices: dict[str, tuple[int, ...]] = {}
        for side in SIDES:
            imu = imus[f"{side}_tibia_imu"]
            chain = []
            name = imu.body
            while name != description.root.name:
                body = description.body(name)
                if body.joint is None:
                    raise ConfigError(f"model: body {name} between the pelvis and {imu.name} has no joint")
                axis = np.asarray(body.joint.axis, dtype=float)
                axis = axis / np.linalg.norm(axis)
                axis_skew = skew(axis)
                chain.append(
                    (
                        quat_to_matrix(body.quat),
                        axis,
                        names.index(body.joint.name),
                        axis_skew,
                        axis_skew @ axis_skew,
                    )
                )
                name = body.parent
            self.chains[side] = chain[::-1]
            self._tibia_mount[side] = quat_to_matrix(imu.quat)
            self.joint_indices[side] = tuple(link[2] for link in self.chains[side])

    def predicted(self, side: str, joint_positions: np.ndarray) -> np.ndarray:
        """Rotation tibia IMU → pelvis IMU from the encoders."""
        rotation = self._pelvis_mount_t.copy()
        for fixed, _, index, axis_skew, axis_skew2 in self.chains[side]:
            rotation = rotation @ fixed @ axis_rotation(axis_skew, axis_skew2, float(joint_positions[index]))
        return rotation @ self._tibia_mount[side]

    def angle(self, side: str, reading: SensorReading) -> float:
        """The angle [rad] between the measured and the predicted relative orientation."""
        measured = quat_to_matrix(reading.imus["pelvis_imu"].quat).T @ quat_to_matrix(
            reading.imus[f"{side}_tibia_imu"].quat
        )
        error = measured.T @ self.predicted(side, reading.joint_positions)
        return math.acos(min(1.0, max(-1.0, (float(np.trace(error)) - 1.0) / 2.0)))


@dataclass
class FaultCheck:
    """One tick's check: the cleaned reading (every value valid, the time corrected), the flags,
    the mode after this tick, whether safe state was entered on this tick, and the load cells
    that the impact detector must ignore, per side ((4,) bool)."""

    reading: SensorReading
    faults: tuple[str, ...]
    mode: Mode
    entered_safe: bool = False
    excluded_cells: dict[str, np.ndarray] = field(default_factory=dict)


class FaultMonitor:
    """Checks each reading against the last valid one (module docstring)."""

    def __init__(self, description: ExoDescription, config: FaultConfig | None = None) -> None:
        self.config = config or FaultConfig()
        self.imu_encoder = ImuEncoderCheck(description)
        self._joint_count = len(description.joint_names)
        self.reset()

    def reset(self, time: float = 0.0) -> None:
        """Forget the last reading; ``time`` [s] is used if the first time stamp is invalid."""
        self.last: SensorReading | None = None
        self._reset_time = time
        self.mode = Mode.NORMAL
        self.fault_since: float | None = None
        self.valid_since: float | None = None
        self.resume_start = -math.inf
        self.clock_offset = 0.0
        self._jumped_stamp: float | None = None
        # When each encoder's value was last accepted [s] (controller clock).
        self._positions_time = np.full(self._joint_count, -math.inf)
        self._accepted_all = False
        self._limits_layout: SensorLayout | None = None
        self._limits = np.zeros(0)

    def _range_limits(self, layout: SensorLayout) -> np.ndarray:
        """Per entry of ``layout``'s buffer, the bound of the range checks (``ranged`` in
        :meth:`check`) on its absolute value; +inf for the entries they do not check."""
        if layout is not self._limits_layout and layout != self._limits_layout:
            config = self.config
            limits = np.full(layout.size, math.inf)
            n = layout.joint_count
            limits[layout.positions : layout.positions + n] = config.joint_position_limit
            limits[layout.velocities : layout.velocities + n] = config.joint_speed_limit
            for name in USED_IMUS:
                if name in layout.imu_names:
                    start = layout.imu(name)
                    limits[start : start + 4] = 10.0
                    limits[start + 4 : start + 7] = config.gyro_limit
                    limits[start + 7 : start + 10] = config.accel_limit
            self._limits_layout, self._limits = layout, limits
        return self._limits

    def accept(self, last: SensorReading) -> None:
        """Record a reading that passed every check in normal mode, checked elsewhere (the
        compiled controller's fast path: its kernel checked it and copied it into ``last``)."""
        self.last = last
        self.fault_since = None
        self._jumped_stamp = None
        self._accepted_all = True  # every encoder's value accepted at last.time (set lazily)

    def resume_weight(self, time: float) -> float:
        """Weight of the walking controller's torques against the hold's: 0 in safe state,
        rising smoothly to 1 over ``resume_time`` after it."""
        if self.mode is Mode.SAFE:
            return 0.0
        if self.mode is Mode.NORMAL:
            return 1.0
        x = min(max((time - self.resume_start) / self.config.resume_time, 0.0), 1.0)
        return x * x * (3.0 - 2.0 * x)

    # ------------------------------------------------------------------ the check

    def check(self, reading: SensorReading, dt: float) -> FaultCheck:
        """Check ``reading`` (not modified) with the control period ``dt`` [s]."""
        config = self.config
        faults: list[str] = []
        last = self.last
        if self._accepted_all:
            self._positions_time[:] = last.time
            self._accepted_all = False
        clean = reading.copy()
        buffer = clean.buffer

        if not (math.isfinite(dt) and config.dt_range[0] <= dt <= config.dt_range[1]):
            faults.append("dt")
            dt = config.period
        # The controller's clock is the sensor's time stamp plus an offset that is 0 until the
        # sensor's clock is seen to jump for good: a jump is flagged and the clock advanced by dt;
        # a second stamp consistent with the jumped one re-anchors the offset, so the controller's
        # clock stays continuous either way.
        stamp = reading.time
        time = stamp + self.clock_offset
        # The stamp of the tick before if it jumped (the re-anchoring needs two in a row).
        jumped, self._jumped_stamp = self._jumped_stamp, None
        reject = False
        if not math.isfinite(time):
            faults.append("time:nonfinite")
            time = (last.time + dt) if last is not None else self._reset_time
        elif last is not None:
            gap = config.max_time_gap_periods * dt
            if not 0.0 < time - last.time <= gap:
                if time < last.time:
                    faults.append("time:backwards")
                elif time == last.time:
                    faults.append("time:repeated")
                else:
                    faults.append("time:jump")
                resync = jumped is not None and 0.0 < stamp - jumped <= gap
                if resync:
                    self.clock_offset = last.time + dt - stamp
                # An old or repeated packet keeps the last valid values (a fresh one after a
                # clock reset does not).
                reject = time <= last.time and not resync
                self._jumped_stamp = stamp
                time = last.time + dt
        buffer[0] = time
        if reject:
            # An old or repeated packet: keep every value of the last valid reading.
            buffer[1:] = last.buffer[1:]
        elif last is not None and np.array_equal(reading.buffer[1:], last.buffer[1:]):
            faults.append("stale")

        def hold(
            name: str, value: np.ndarray, previous: np.ndarray | None, bad: np.ndarray, kind: str
        ) -> None:
            if bad.any():
                faults.append(f"{kind}:{name}")
                value[bad] = previous[bad] if previous is not None else 0.0

        def ranged(name: str, value: np.ndarray, previous: np.ndarray | None, limit: float) -> None:
            finite = np.isfinite(value)
            hold(name, value, previous, ~finite, "nan")
            hold(name, value, previous, finite & (np.abs(value) > limit), "spike")

        # Every checked value finite and inside its range (NaN fails the comparison): the range
        # checks below would flag and hold nothing, so they are skipped (one comparison instead
        # of eleven pairs of them; the same outcome).
        in_range = bool(np.all(np.abs(buffer) <= self._range_limits(clean.layout)))
        if not in_range:
            ranged(
                "joint_positions",
                clean.joint_positions,
                last and last.joint_positions,
                config.joint_position_limit,
            )
            ranged(
                "joint_velocities",
                clean.joint_velocities,
                last and last.joint_velocities,
                config.joint_speed_limit,
            )
        positions_ok = np.isfinite(reading.joint_positions) & (
            np.abs(reading.joint_positions) <= config.joint_position_limit
        )
        if last is not None and not reject:
            # Each encoder may have moved at most the speed limit times the time since its value
            # was last accepted (so a hold does not turn the motion meanwhile into a jump).
            allowed = config.joint_speed_limit * (time - self._positions_time) + config.joint_jump_margin
            jump = positions_ok & (np.abs(clean.joint_positions - last.joint_positions) > allowed)
            hold("joint_positions", clean.joint_positions, last.joint_positions, jump, "jump")
            positions_ok &= ~jump
        for name in USED_IMUS:
            imu = clean.imus[name]
            previous = last.imus[name] if last is not None else None
            if not in_range:
                ranged(f"imus.{name}.quat", imu.quat, previous.quat if previous else None, 10.0)
                ranged(f"imus.{name}.gyro", imu.gyro, previous.gyro if previous else None, config.gyro_limit)
                ranged(
                    f"imus.{name}.accel", imu.accel, previous.accel if previous else None, config.accel_limit
                )
            w, x, y, z = (float(value) for value in imu.quat)
            norm = math.sqrt(w * w + x * x + y * y + z * z)
            if not config.quat_norm_range[0] <= norm <= config.quat_norm_range[1]:
                faults.append(f"quat_norm:imus.{name}")
                imu.quat[:] = previous.quat if previous else (1.0, 0.0, 0.0, 0.0)
        excluded = {}
        for side in SIDES:
            forces = clean.load_cells[side]
            previous = last.load_cells[side] if last is not None else None
            bad = np.zeros(4, dtype=bool)
            finite = np.isfinite(forces)
            if not finite.all():
                faults.append(f"nan:load_cells.{side}")
            saturated = finite & (np.abs(forces) >= config.cell_full_scale)
            # The cells carry tension too (the plate is bolted on: with the COP near an edge or
            # a large shear the far cells pull), and the foot's sum can be negative when the sole
            # is pushed sideways (a toe stubbed on a tile's edge: the friction there points down
            # the sole): only more pull than the foot's load and shear explain is a fault.
            clean_forces = np.where(finite, forces, 0.0)
            total = float(clean_forces[:, 2].sum())
            shear = math.hypot(float(clean_forces[:, 0].sum()), float(clean_forces[:, 1].sum()))
            floor = -config.cell_negative - config.cell_tension * (abs(total) + shear)
            negative = finite[:, 2] & (forces[:, 2] < floor)
            for index in range(4):
                if saturated[index].any():
                    faults.append(f"saturated_cell:{side}[{index}]")
                if negative[index]:
                    faults.append(f"negative_cell:{side}[{index}]")
            foot_bad = False
            if total < -config.cell_negative - config.shear_friction * shear:
                faults.append(f"negative_load:{side}")
                foot_bad = True
            elif total > config.foot_load_limit:
                faults.append(f"implausible_load:{side}")
                foot_bad = True
            bad = ~finite.all(axis=1) | saturated.any(axis=1) | negative | foot_bad
            if bad.any():
                forces[bad] = previous[bad] if previous is not None else 0.0
            if forces[:, 2].sum() > config.dead_cell_load:
                for index in range(4):
                    if not bad[index] and not forces[index].any():
                        faults.append(f"dead_cell:{side}[{index}]")
                        bad[index] = True
            excluded[side] = bad
        if not reject:
            for side in SIDES:
                if self.imu_encoder.angle(side, clean) > config.imu_encoder_angle:
                    faults.append(f"disagree:{side}_leg")
                    if last is not None:
                        index = list(self.imu_encoder.joint_indices[side])
                        clean.joint_positions[index] = last.joint_positions[index]
                        clean.imus[f"{side}_tibia_imu"].quat[:] = last.imus[f"{side}_tibia_imu"].quat
                        positions_ok[index] = False
        # The accelerometers of the used IMUs and every unused channel pass through; the values
        # the next tick compares against are this tick's clean ones.
        self.last = clean
        if reject:
            positions_ok[:] = False
        self._positions_time[positions_ok] = time
        entered = self._advance(time, bool(faults))
        return FaultCheck(clean, tuple(faults), self.mode, entered, excluded)

    def _advance(self, time: float, faulty: bool) -> bool:
        config = self.config
        if faulty:
            self.valid_since = None
            if self.fault_since is None:
                self.fault_since = time
            if self.mode is not Mode.SAFE and time - self.fault_since >= config.hold_time:
                self.mode = Mode.SAFE
                return True
            return False
        self.fault_since = None
        if self.mode is Mode.SAFE:
            if self.valid_since is None:
                self.valid_since = time
            if time - self.valid_since >= config.recover_time:
                self.mode = Mode.RESUMING
                self.resume_start = time
        elif self.mode is Mode.RESUMING and time - self.resume_start >= config.resume_time:
            self.mode = Mode.NORMAL
        return False
