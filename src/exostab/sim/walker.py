"""Closed-loop walking in MuJoCo: the controller at its own rate, physics at ≤ 1 ms, the
reality gap, fall detection, step counting and logs.

This adapter is the only place that couples :mod:`exostab.control` to MuJoCo: it turns MuJoCo
sensors into a :class:`~exostab.control.sensors.SensorReading` (through the reality gap's sensor
model: noise, bias, quantisation), delays the commands, applies them, and judges the outcome from
the true state.
"""

from __future__ import annotations

import collections
import logging
import math
import sys
import time as wallclock
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from exostab.control.compiled import make_controller
from exostab.control.controller import COMPONENTS, ControllerConfig
from exostab.control.hip_regulator import HIP_COMPONENTS
from exostab.control.pose_hold import PoseHoldConfig, PoseHoldController
from exostab.control.sensors import ImuReading, SensorReading
from exostab.control.standing_calibration import StandingCalibration, calibrate_standing
from exostab.errors import ConfigError
from exostab.gait.check import nominal_cop_envelope
from exostab.gait.derived import derived
from exostab.gait.dynamics import qpos_from_coordinates, qvel_from_coordinates
from exostab.gait.gait_file import Gait
from exostab.gait.torso_family import TorsoFamily, torso_mass_scale_estimate
from exostab.jit import njit
from exostab.model.description import ExoDescription
from exostab.model.mjcf import actuated_addresses, build_mujoco_model
from exostab.model.rotations import rpy_from_rotation
from exostab.model.side import Side
from exostab.model.sim_options import Terrain
from exostab.sim.closed_loop import Rig, run_closed_loop
from exostab.sim.foot_sensors import FootForceReader
from exostab.sim.ground_contact import GroundContactCheck, first_touching
from exostab.sim.push import Push
from exostab.sim.reality_gap import CommandDelay, SampledGap, load_reality_gap, sample_gap

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class WalkSettings:
    """steps: stop after this many steps (impacts); max_time [s]: stop then (None: 1.5 step
    durations per step + 2 s); control_period [s]; fall_height [m]: pelvis below it is a fall;
    fall_tilt [rad]: pelvis tilt above it is a fall; initial_sink [m]: the start state is lowered
    by this much so the contact starts near equilibrium (0.5 mm: the soles' static sink in double
    support on the reference-equivalent contact, measured with the standing pose; it was 2 mm on
    the old, 2x softer contact); log: keep per-tick arrays;
    pushes: forces on the pelvis (:class:`~exostab.sim.push.Push`, times from the walk's start);
    compiled: run the controller through its compiled kernel
    (:class:`~exostab.control.compiled.CompiledController`, the same torques to the bit on
    recorded walks; every configuration is compiled), False: the
    readable reference :class:`~exostab.control.controller.AnkleCompensationController`.
    torso_family: walk the member of this :class:`~exostab.gait.torso_family.TorsoFamily` of the
    walked gait nearest to the torso mass the standing calibration measured instead of the gait
    itself (needs ``standing_calibration``; None: the gait)."""

    steps: int = 20
    max_time: float | None = None
    control_period: float = 0.001
    fall_height: float = 0.6
    fall_tilt: float = math.radians(35.0)
    initial_sink: float = 0.0005
    log: bool = False
    pushes: tuple[Push, ...] = ()
    compiled: bool = True
    torso_family: TorsoFamily | None = None


@dataclass(frozen=True)
class StepRecord:
    """One completed step: index, stance side, duration [s], RMS pelvis roll/pitch tracking
    error over the step [rad], swing-sole roll/pitch in the world at its impact [rad], and where
    that sole landed (its centre's world x, y [m] at the impact)."""

    index: int
    stance: str
    duration: float
    pelvis_roll_rms: float
    pelvis_pitch_rms: float
    impact_foot_roll: float
    impact_foot_pitch: float
    landing_x: float = 0.0
    landing_y: float = 0.0


@dataclass(frozen=True)
class WalkResult:
    """Outcome of one walk.

    steps_walked: impacts detected; fell and fall_reason ('' if it did not fall); time: simulated
    [s]; wall_time [s]; pelvis_roll_rms, pelvis_pitch_rms [rad] over the whole walk; steps: per-step
    records; faults: count of sensor faults flagged; gap: the sampled reality gap (parameters);
    log: per-tick arrays (see :func:`simulate_walk`) or None; calibration: the standing
    calibration's summary or None; torso_family: the torso mass factor the calibration implied and
    the family member walked (``settings.torso_family``), or None.
    """

    steps_walked: int
    fell: bool
    fall_reason: str
    time: float
    wall_time: float
    pelvis_roll_rms: float
    pelvis_pitch_rms: float
    steps: tuple[StepRecord, ...]
    faults: int
    seed: int
    profile: str
    components: tuple[str, ...]
    gap: dict = field(default_factory=dict)
    log: dict[str, np.ndarray] | None = None
    calibration: dict | None = None
    torso_family: dict | None = None

    def summary(self) -> dict:
        """JSON-ready summary (no log arrays)."""
        return {
            "steps_walked": self.steps_walked,
            "fell": self.fell,
            "fall_reason": self.fall_reason,
            "time": self.time,
            "wall_time": self.wall_time,
            "pelvis_roll_rms": self.pelvis_roll_rms,
            "pelvis_pitch_rms": self.pelvis_pitch_rms,
            "faults": self.faults,
            "seed": self.seed,
            "profile": self.profile,
            "components": list(self.components),
            "per_step": [record.__dict__ for record in self.steps],
            **({"calibration": self.calibration} if self.calibration is not None else {}),
            **({"torso_family": self.torso_family} if self.torso_family is not None else {}),
        }


def _components(config: ControllerConfig) -> tuple[str, ...]:
    return tuple(name for name in COMPONENTS + HIP_COMPONENTS if getattr(config, name))


def walk_rig(
    description: ExoDescription,
    gait: Gait,
    realisation: SampledGap,
    settings: WalkSettings | None = None,
    plant: ExoDescription | None = None,
) -> Rig:
    """The simulated side of a walk (:func:`simulate_walk`): the realised model (``plant`` or
    ``description``, perturbed by the gap) with link collisions, in the gait's start state lowered
    by ``settings.initial_sink``, forwarded, its sole wrenches captured; the gap's sensor model,
    command delay, and the settings' pushes and control period."""
    settings = settings or WalkSettings()
    if not isinstance(realisation, SampledGap):
        raise ConfigError(
            f"realisation: expected a SampledGap (sample_gap(gap, seed)), got {type(realisation).__name__}"
        )
    if plant is not None and tuple(plant.joint_names) != tuple(description.joint_names):
        raise ConfigError("plant: its joints are not the controller model's (names or order differ)")
    simulated = realisation.description(plant if plant is not None else description)
    # Link collisions make "any non-sole body touching the ground" detectable.
    model = build_mujoco_model(simulated, options=realisation.simulation_options(collision_links=True))
    data = mujoco.MjData(model)
    foot_reader = FootForceReader(model, simulated)
    actuated_qpos, actuated_dof = actuated_addresses(model, simulated)
    qpos = qpos_from_coordinates(gait.initial_x)
    qvel = qvel_from_coordinates(gait.initial_x, gait.initial_xd)
    data.qpos[:7] = qpos[:7]
    data.qpos[actuated_qpos] = qpos[7:]
    data.qvel[:6] = qvel[:6]
    data.qvel[actuated_dof] = qvel[6:]
    data.qpos[2] -= settings.initial_sink
    mujoco.mj_forward(model, data)
    foot_reader.capture(data)
    return Rig(
        model,
        data,
        simulated,
        realisation.sensor_model(),
        foot_reader,
        settings.control_period,
        CommandDelay(realisation.control_delay_ticks),
        settings.pushes,
    )


def simulate_walk(
    description: ExoDescription,
    gait: Gait,
    controller_config: ControllerConfig,
    realisation: SampledGap,
    settings: WalkSettings | None = None,
    progress: Callable[[float, int], None] | None = None,
    frame_callback: Callable[[mujoco.MjModel, mujoco.MjData], None] | None = None,
    plant: ExoDescription | None = None,
    inject: Callable[[int, SensorReading], None] | None = None,
    wrap_controller: Callable | None = None,
) -> WalkResult:
    """Walk ``gait`` with the controller in MuJoCo under one realised reality gap
    (``sample_gap(gap, seed)``, or a campaign's chosen values).

    The controller is built from the nominal ``description`` (it does not know the gap); the
    simulated model is the sampled one. ``progress(time, steps)`` is called about 20 times per
    simulated second; ``frame_callback(model, data)`` at every control tick (for video, or cheap
    per-tick metrics; it must not step or forward the physics: the fall rule that follows it
    judges the contacts the tick's capture read; a callback with a ``bind_foot_reader(reader)``
    method is given the walk's
    :class:`~exostab.sim.foot_sensors.FootForceReader`, whose ``captured`` wrenches are then
    those of the tick just simulated). ``plant``: the exoskeleton + user that is simulated, if it
    is not the one the gait and the controller were made for (e.g. the gait of
    ``atalante_loaded`` walked by a ``patient`` user); the reality gap perturbs it. The
    controller keeps ``description``. ``inject(tick, reading)``: sensor-fault injection, called at
    every control tick (from 0) with the reading before the controller sees it, to corrupt it in
    place (the sensor model rewrites every value at the next tick). ``wrap_controller(controller)``
    returns the controller the walk runs instead (same interface: ``reset``, ``tick``,
    ``torques``, ``impact``, ``steps``, ``stance``, ``faults``, ``desired_pelvis_rpy``,
    ``status``): to observe the controller during a walk, or to probe a law from outside it
    before it is built in.
    Log arrays (``settings.log``): time, qpos, qvel, joint positions/velocities as measured,
    IMU quaternions/gyros/accelerations, load cells, torques, stance (0 right, 1 left), phase,
    impact, ik_converged, cop_saturated, fault_mode (0 normal, 1 safe, 2 resuming), desired and
    actual pelvis rpy, swing-sole rpy.
    """
    settings = settings or WalkSettings()
    calibration = (
        walk_calibration(description, gait, realisation, settings, plant)
        if controller_config.standing_calibration
        else None
    )
    family_choice = None
    if settings.torso_family is not None:
        gait, family_choice = _family_gait(settings.torso_family, gait, description, calibration)
    rig = walk_rig(description, gait, realisation, settings, plant)
    model, data, sampled, foot_reader = rig.model, rig.data, realisation, rig.foot_reader
    controller = walk_controller(description, gait, controller_config, settings, calibration)
    if wrap_controller is not None:
        controller = wrap_controller(controller)
    controller.reset(data.time)
    if frame_callback is not None and hasattr(frame_callback, "bind_foot_reader"):
        frame_callback.bind_foot_reader(foot_reader)

    fall_rule = FallRule(model, description, settings)
    sole_sites = {foot.side: model.site(foot.sole_frame_name).id for foot in description.feet}
    max_time = walk_time_limit(gait, settings)

    records: list[StepRecord] = []
    # Pelvis (roll, pitch) errors per tick, in an array grown by doubling (no per-tick objects).
    errors = np.zeros((4096, 2))
    n_errors = step_first = 0
    rpy = np.zeros(3)
    step_start_time = data.time
    faults = 0
    fall_reason = ""
    logs: dict[str, list] = collections.defaultdict(list) if settings.log else {}
    next_progress = 0.0
    steps_walked = 0
    max_steps = settings.steps
    # The pelvis's row-major rotation in the world: one view for the walk (data outlives it).
    rotation_pelvis_in_world = data.xmat[1]
    period = rig.control_period
    tick = 0

    def control(reading: SensorReading) -> np.ndarray:
        nonlocal faults, steps_walked, step_first, step_start_time, errors, n_errors, tick
        if inject is not None:
            inject(tick, reading)
        tick += 1
        controller.tick(reading, period)
        if controller.faults:
            faults += len(controller.faults)
        if controller.impact:  # the only tick at which the controller's step count changes
            steps_walked = controller.steps
            swing_before = controller.stance  # the foot that just struck is the new stance foot
            swing_rpy = rpy_from_rotation(data.site_xmat[sole_sites[swing_before]].reshape(3, 3))
            step = errors[step_first:n_errors] if n_errors > step_first else np.zeros((1, 2))
            records.append(
                StepRecord(
                    index=len(records) + 1,
                    stance=Side(swing_before).other,
                    duration=data.time - step_start_time,
                    pelvis_roll_rms=float(np.sqrt(np.mean(step[:, 0] ** 2))),
                    pelvis_pitch_rms=float(np.sqrt(np.mean(step[:, 1] ** 2))),
                    impact_foot_roll=float(swing_rpy[0]),
                    impact_foot_pitch=float(swing_rpy[1]),
                    landing_x=float(data.site_xpos[sole_sites[swing_before], 0]),
                    landing_y=float(data.site_xpos[sole_sites[swing_before], 1]),
                )
            )
            step_first = n_errors
            step_start_time = data.time
        if n_errors == len(errors):
            errors = np.concatenate([errors, np.zeros_like(errors)])
        _pelvis_error_into(rotation_pelvis_in_world, controller.desired_pelvis_rpy, rpy, errors, n_errors)
        n_errors += 1
        if settings.log:
            _log_tick(logs, data, reading, controller, rpy, sole_sites)
        return controller.torques

    def after_tick(_reading: SensorReading) -> bool:
        nonlocal fall_reason, next_progress
        if frame_callback is not None:
            frame_callback(model, data)
        # The loop captured the sole wrenches of this state just before: its contact pairs.
        fall_reason = fall_rule.reason(data, foot_reader.contact_pairs)
        now = data.time
        if fall_reason or steps_walked >= max_steps or now >= max_time:
            return True
        if progress is not None and now >= next_progress:
            progress(now, steps_walked)
            next_progress += 0.05
        return False

    start = wallclock.perf_counter()
    run_closed_loop(rig, control, after_tick, max_ticks=sys.maxsize)
    errors = errors[:n_errors] if n_errors else np.zeros((1, 2))
    log = {key: np.asarray(value) for key, value in logs.items()} if settings.log else None
    return WalkResult(
        steps_walked=steps_walked,
        fell=bool(fall_reason),
        fall_reason=fall_reason,
        time=float(data.time),
        wall_time=wallclock.perf_counter() - start,
        pelvis_roll_rms=float(np.sqrt(np.mean(errors[:, 0] ** 2))),
        pelvis_pitch_rms=float(np.sqrt(np.mean(errors[:, 1] ** 2))),
        steps=tuple(records),
        faults=faults,
        seed=sampled.seed,
        profile=sampled.gap.name,
        components=_components(controller_config),
        gap=sampled.summary(),
        calibration=calibration.summary() if calibration is not None else None,
        log=log,
        torso_family=family_choice,
    )


def _family_gait(
    family: TorsoFamily, gait: Gait, description: ExoDescription, calibration: StandingCalibration | None
) -> tuple[Gait, dict]:
    """The member of ``family`` a calibrated walk of ``gait`` walks, and what was chosen (the
    torso mass factor the calibration implies, the member's factor, whether the family covers
    the estimate: when it does not, the base gait)."""
    if calibration is None:
        raise ConfigError(
            "torso_family: expected the standing calibration on (--hips standing_calibration,...): "
            "the member is chosen from the weight it measures"
        )
    if not family.is_base(gait):
        raise ConfigError(f"torso_family: {family.directory} was solved from another gait than this one")
    estimate = torso_mass_scale_estimate(calibration.weight_ratio, description)
    covered = family.covers(estimate)
    member = family.nearest(estimate) if covered else family.base_member()
    if not covered:
        logger.warning(
            "torso family %s: the calibration reads a torso mass x %.3f, outside its members; walking the "
            "gait itself",
            family.directory,
            estimate,
        )
    chosen = gait if member.status == "base" else family.gait(member, description.joint_names)
    return chosen, {
        "torso_mass_scale_estimate": round(estimate, 4),
        "member": member.torso_mass_scale,
        "covered": covered,
    }


def first_landing_off_terrain(terrain: Terrain | None, steps: Sequence[StepRecord]) -> tuple[int | None, str]:
    """(step, how): the first step whose landing sole's centre is off the tiles' bounding box,
    "side" (beyond their width) or "end" (past their far end), or (None, "") when every landing
    was on them or there are no tiles. What a walk does after it is on the flat floor."""
    extent = terrain.extent() if terrain is not None else None
    if extent is None:
        return None, ""
    _, x_high, y_low, y_high = extent
    for record in steps:
        if not y_low <= record.landing_y <= y_high:
            return record.index, "side"
        if record.landing_x > x_high:
            return record.index, "end"
    return None, ""


def walk_controller(
    description: ExoDescription,
    gait: Gait,
    controller_config: ControllerConfig,
    settings: WalkSettings,
    calibration: StandingCalibration | None = None,
):
    """The walk's controller (:func:`~exostab.control.compiled.make_controller`, compiled unless
    ``settings.compiled`` is False), built from the nominal ``description`` and the standing
    ``calibration`` if any; not yet reset."""
    # The gait's own COP sets (or checks) the COP filter's window: computed on the nominal model,
    # which is all the controller knows, and only when there is a filter to set.
    nominal_cop = _nominal_cop(gait, description) if controller_config.cop_filter else None
    return make_controller(
        gait,
        description,
        controller_config,
        nominal_cop=nominal_cop,
        compiled=settings.compiled,
        calibration=calibration,
    )


STAND_TIME = 3.0
"""[s] the robot stands still before a calibrated walk (chosen: the PD-held stance of the paper
gait's start pose still drifts by a few mm of COP after 1.5 s on the ``ideal`` profile, and by
≈ 1 mm after 3 s)."""
STAND_KEPT = 1.0
"""[s] the last part of the stand whose readings the calibration averages."""


def walk_calibration(
    description: ExoDescription,
    gait: Gait,
    realisation: SampledGap,
    settings: WalkSettings | None = None,
    plant: ExoDescription | None = None,
) -> StandingCalibration:
    """The standing calibration before a walk: the realised robot's stand
    (:func:`standing_readings`) against the same stand of the nominal robot on the ``ideal``
    profile (what a robot exactly as modelled reads there)."""
    settings = settings or WalkSettings()
    # The nominal stand depends only on the model, the start pose and the loop's timing: run it
    # once per process for each (a campaign calibrates every walk against the same one).
    key = (
        description.content_hash(),
        gait.initial_x.tobytes(),
        settings.control_period,
        settings.initial_sink,
    )
    reference = _NOMINAL_STANDS.get(key)
    if reference is None:
        nominal = sample_gap(load_reality_gap("ideal"), 0)
        reference = calibrate_standing(standing_readings(description, gait, nominal, settings), description)
        _NOMINAL_STANDS[key] = reference
    readings = standing_readings(description, gait, realisation, settings, plant)
    return calibrate_standing(readings, description, reference)


_NOMINAL_STANDS: dict[tuple, StandingCalibration] = {}
""":func:`walk_calibration`'s nominal stands, per (model hash, start state, control period,
initial sink)."""


def standing_readings(
    description: ExoDescription,
    gait: Gait,
    realisation: SampledGap,
    settings: WalkSettings | None = None,
    plant: ExoDescription | None = None,
    duration: float = STAND_TIME,
    kept: float = STAND_KEPT,
) -> list[SensorReading]:
    """The readings of the realised robot standing still on the walk's flat start zone before a
    walk: the walk's model, sensors (the same biases) and command delay, in the gait's start
    configuration at rest (both soles down), its joints held by the model's joint PD for
    ``duration`` [s]; the readings of the last ``kept`` [s] (copies). Pushes are not applied."""
    settings = settings or WalkSettings()
    if not 0.0 < kept <= duration:
        raise ConfigError(f"kept: expected 0 < kept <= duration ({duration} s), got {kept}")
    rig = walk_rig(description, gait, realisation, settings, plant)
    rig.pushes = ()
    rig.data.qvel[:] = 0.0
    mujoco.mj_forward(rig.model, rig.data)
    rig.foot_reader.capture(rig.data)
    # Joint PD on every joint at the start pose (a pose hold with both ankle components off).
    hold = PoseHoldController(
        description,
        qpos_from_coordinates(gait.initial_x)[7:],
        np.zeros(3),
        PoseHoldConfig(stance=gait.domains[0].stance),
    )
    ticks = int(round(duration / rig.control_period))
    first_kept = ticks - int(round(kept / rig.control_period))
    readings: list[SensorReading] = []
    tick = 0

    def keep(reading: SensorReading) -> bool:
        nonlocal tick
        if tick >= first_kept:
            readings.append(reading.copy())
        tick += 1
        return False

    run_closed_loop(rig, lambda reading: hold.step(reading, rig.control_period).torques, keep, ticks)
    return readings


def walk_time_limit(gait: Gait, settings: WalkSettings) -> float:
    """A walk's simulated time limit [s]: ``settings.max_time``, or 1.5 step durations per step
    + 2 s."""
    if settings.max_time is not None:
        return settings.max_time
    return settings.steps * 1.5 * gait.domains[0].step_duration + 2.0


class FallRule:
    """The walk's fall rule, judged on the true state after each control tick: a non-finite
    state, the pelvis below ``settings.fall_height`` [m] or tilted (its z axis from the world's)
    over ``settings.fall_tilt`` [rad], or a non-sole body touching the ground."""

    def __init__(self, model: mujoco.MjModel, description: ExoDescription, settings: WalkSettings) -> None:
        self.model = model
        self.settings = settings
        self._ground_contact = GroundContactCheck(model, description)
        self._cos_fall_tilt = math.cos(settings.fall_tilt)
        # Views of the last data judged (MuJoCo builds a new array at every attribute access):
        # qpos and the pelvis's row-major rotation in the world.
        self._data: mujoco.MjData | None = None
        self._qpos = np.zeros(0)
        self._rotation_pelvis_in_world = np.zeros(9)

    def reason(self, data: mujoco.MjData, contact_pairs: np.ndarray | None = None) -> str:
        """Why the robot fell, or '' if it has not. ``contact_pairs``: ``data.contact.geom`` of
        this state if the caller holds it already (the loop's
        :attr:`~exostab.sim.foot_sensors.FootForceReader.contact_pairs` after its capture)."""
        if data is not self._data:
            self._data, self._qpos, self._rotation_pelvis_in_world = data, data.qpos, data.xmat[1]
        settings = self.settings
        pairs = data.contact.geom if contact_pairs is None else contact_pairs
        verdict = _fall_verdict(
            self._qpos,
            self._rotation_pelvis_in_world,
            settings.fall_height,
            self._cos_fall_tilt,
            pairs,
            self._ground_contact.geom_kinds,
        )
        if verdict == _STANDING:
            return ""
        if verdict == _DIVERGED:
            return "simulation diverged (non-finite state)"
        if verdict == _BELOW:
            return f"pelvis below {settings.fall_height:.2f} m"
        if verdict == _TILTED:
            roll, pitch, _ = rpy_from_rotation(self._rotation_pelvis_in_world.reshape(3, 3))
            plane = "frontal" if abs(roll) > abs(pitch) else "sagittal"
            return (
                f"pelvis tilted over {math.degrees(settings.fall_tilt):.0f} deg, {plane} plane "
                f"(roll {math.degrees(roll):+.0f}, pitch {math.degrees(pitch):+.0f} deg)"
            )
        return f"{self._ground_contact.body_touching(self.model, pairs[verdict])} touched the ground"


_STANDING, _DIVERGED, _BELOW, _TILTED = -1, -2, -3, -4
"""The verdicts of :func:`_fall_verdict` that are not a contact's index."""


@njit
def _fall_verdict(qpos, rotation_pelvis_in_world, fall_height, cos_fall_tilt, pairs, geom_kinds):
    """FallRule's tests in its order, in one compiled call: ``_DIVERGED`` (non-finite qpos),
    ``_BELOW`` (pelvis height under ``fall_height`` [m]), ``_TILTED`` (the pelvis z axis's world
    z component, ``rotation_pelvis_in_world`` (9,) row-major, under ``cos_fall_tilt``), the index
    of the first contact of ``pairs`` (``data.contact.geom``) with a non-sole body on the
    ground, or ``_STANDING``."""
    if not _finite(qpos):
        return _DIVERGED
    if qpos[2] < fall_height:
        return _BELOW
    if rotation_pelvis_in_world[8] < cos_fall_tilt:
        return _TILTED
    first = first_touching(pairs, geom_kinds)
    return first if first >= 0 else _STANDING


def logged_readings(log: dict[str, np.ndarray], description: ExoDescription) -> list[SensorReading]:
    """The readings a walk's controller saw, from its log (``WalkSettings(log=True)``), one
    :class:`~exostab.control.sensors.SensorReading` per tick (to replay them through a
    controller)."""
    names = [imu.name for imu in description.imus]
    return [
        SensorReading(
            float(log["time"][k]),
            log["joint_positions"][k],
            log["joint_velocities"][k],
            {n: ImuReading(log[f"{n}_quat"][k], log[f"{n}_gyro"][k], log[f"{n}_accel"][k]) for n in names},
            {side: log[f"load_cells_{side}"][k] for side in ("left", "right")},
        )
        for k in range(log["time"].size)
    ]


FAULT_MODES = ("normal", "safe", "resuming")
"""The log's ``fault_mode`` codes (:class:`exostab.control.fault_monitor.Mode`)."""


def _nominal_cop(gait: Gait, description: ExoDescription):
    """nominal_cop_envelope, once per process for each gait and model content
    (:mod:`exostab.gait.derived`: a campaign worker walks the same gait hundreds of times, from
    freshly loaded files; the envelope costs ≈ 0.1 s of inverse dynamics). It is immutable."""
    return derived("nominal_cop", gait, description, lambda: nominal_cop_envelope(gait, description))


@njit
def _pelvis_error_into(rotation_pelvis_in_world, desired_rpy, rpy, errors, row):
    """The pelvis's (roll, pitch, yaw) [rad] from its row-major rotation in the world (9,)
    into ``rpy`` (rpy_from_rotation, bit-equal), and its (roll, pitch) error from
    ``desired_rpy`` into ``errors[row]``."""
    rpy[0] = math.atan2(rotation_pelvis_in_world[7], rotation_pelvis_in_world[8])
    rpy[1] = math.atan2(
        -rotation_pelvis_in_world[6], math.hypot(rotation_pelvis_in_world[0], rotation_pelvis_in_world[3])
    )
    rpy[2] = math.atan2(rotation_pelvis_in_world[3], rotation_pelvis_in_world[0])
    errors[row, 0] = rpy[0] - desired_rpy[0]
    errors[row, 1] = rpy[1] - desired_rpy[1]


@njit
def _finite(values):
    for value in values:  # noqa: SIM110 - an explicit loop compiles to an early exit
        if not math.isfinite(value):
            return False
    return True


def _log_tick(logs: dict, data: mujoco.MjData, reading: SensorReading, controller, rpy, sole_sites) -> None:
    """Append this tick's values to the walk's logs (copies: the reading's buffer and the
    controller's torques are rewritten at the next tick)."""
    status = controller.status()
    swing_site = sole_sites[Side(status.stance).other]
    logs["time"].append(data.time)
    logs["qpos"].append(data.qpos.copy())
    logs["qvel"].append(data.qvel.copy())
    logs["joint_positions"].append(reading.joint_positions.copy())
    logs["joint_velocities"].append(reading.joint_velocities.copy())
    for name, imu in reading.imus.items():
        logs[f"{name}_quat"].append(imu.quat.copy())
        logs[f"{name}_gyro"].append(imu.gyro.copy())
        logs[f"{name}_accel"].append(imu.accel.copy())
    for side, cells in reading.load_cells.items():
        logs[f"load_cells_{side}"].append(cells.copy())
    logs["torques"].append(controller.torques.copy())
    logs["stance"].append(0 if status.stance == "right" else 1)
    logs["phase"].append(status.phase)
    logs["impact"].append(status.impact)
    logs["ik_converged"].append(status.ik_converged)
    logs["cop_saturated"].append(status.cop_saturated)
    logs["fault_mode"].append(FAULT_MODES.index(status.mode))
    logs["desired_pelvis_rpy"].append(status.desired_pelvis_rpy)
    logs["pelvis_rpy"].append(rpy.copy())
    logs["swing_sole_rpy"].append(rpy_from_rotation(data.site_xmat[swing_site].reshape(3, 3)))
