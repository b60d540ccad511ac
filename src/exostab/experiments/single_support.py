"""The single-support test stand shared by the push test (Fig. 9) and the tilting platform
(Fig. 10-11).

The exoskeleton starts in the static one-leg balance pose (:mod:`.balance_pose`), right sole
flat on the ground, and is held there by :class:`~exostab.control.pose_hold.PoseHoldController`.
Optionally the right foot stands on a platform pivoting about the world's y axis through the
right ankle's ground projection; its pitch follows a prescribed profile (the platform is
kinematically driven: its angle and rate are set at every physics step, so contact forces do not
move it). Pushes (:class:`~exostab.sim.push.Push`) act on the pelvis.

The stand's ground contact is the reference model's (``CONTACT_TIMECONST`` = its 0.02 s). An
earlier version used a stiffer 0.005 s floor because the then 2× too soft contact let the robot
rock by ±2° on one foot; with the faithful contact the push and tilting-platform outcomes are the
same at 0.005 s and 0.02 s (quick runs, seed 0), so no departure is kept.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from exostab.control.pose_hold import PoseHoldConfig, PoseHoldController
from exostab.experiments.balance_pose import STANCE, BalancePose
from exostab.model.description import ExoDescription
from exostab.model.mjcf import actuated_addresses, mjcf_string
from exostab.model.rotations import rpy_from_rotation
from exostab.model.sim_options import ContactSettings, SimulationOptions
from exostab.sim.closed_loop import Rig, run_closed_loop
from exostab.sim.foot_sensors import FootForceReader
from exostab.sim.ground_contact import GroundContactCheck
from exostab.sim.push import Push
from exostab.sim.reality_gap import load_reality_gap, sample_gap

CONTACT_TIMECONST = 0.02
"""Ground contact time constant of the stand in [s]: the reference model's (module docstring)."""
PLATFORM_THICKNESS = 0.03
"""Platform thickness in [m]: its top surface is this high above the floor at zero pitch."""
PLATFORM_HALF_SIZE = (0.25, 0.15)
"""Platform half length and width in [m]."""


@dataclass(frozen=True)
class SingleSupportRun:
    """Logs of one stand run, sampled at every 1 ms tick.

    time (N,) [s]; corner_forces (N, 4, 3) [N]: stance load cells in the sole frame (front left,
    front right, rear left, rear right); cop (N, 2) [m] in the sole frame (NaN when unloaded);
    foot_rpy, pelvis_rpy (N, 3) [rad] in the world; platform_pitch (N,) [rad] (zeros without a
    platform); cop_saturated (N,) bool; fell: the pelvis dropped 0.25 m below its start or
    tilted over 30°, or a non-sole body touched the ground, at ``fall_time`` [s] (NaN if not).
    """

    time: np.ndarray
    corner_forces: np.ndarray
    cop: np.ndarray
    foot_rpy: np.ndarray
    pelvis_rpy: np.ndarray
    platform_pitch: np.ndarray
    cop_saturated: np.ndarray
    fell: bool
    fall_time: float


def build_stand_model(description: ExoDescription, platform: bool = False) -> mujoco.MjModel:
    """The model on the stand's stiff floor, with a pivoting platform body under the right foot
    if ``platform`` (hinge ``platform_pitch`` about y through the world origin at the platform's
    top surface: the pose's right sole sits at the origin)."""
    options = SimulationOptions(
        contact=ContactSettings(solref_timeconst=CONTACT_TIMECONST), collision_links=True
    )
    spec = mujoco.MjSpec.from_string(mjcf_string(description, options=options))
    if platform:
        floor = spec.geom("floor")
        body = spec.worldbody.add_body(name="platform", pos=[0.0, 0.0, PLATFORM_THICKNESS])
        # Kinematically driven; the large armature keeps the solver from moving it within a step.
        body.add_joint(name="platform_pitch", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0], armature=1e4)
        body.add_geom(
            name="platform_top",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[PLATFORM_HALF_SIZE[0], PLATFORM_HALF_SIZE[1], PLATFORM_THICKNESS / 2],
            pos=[0.0, 0.0, -PLATFORM_THICKNESS / 2],
            mass=20.0,
            contype=0,
            conaffinity=floor.conaffinity,
            solref=floor.solref,
            solimp=floor.solimp,
            friction=floor.friction,
            condim=floor.condim,
            rgba=[0.55, 0.45, 0.35, 1.0],
        )
    return spec.compile()


def run_single_support(
    description: ExoDescription,
    pose: BalancePose,
    config: PoseHoldConfig,
    duration: float,
    pushes: tuple[Push, ...] = (),
    platform_pitch: Callable[[float], tuple[float, float]] | None = None,
    seed: int = 0,
) -> SingleSupportRun:
    """Hold ``pose`` for ``duration`` [s] under ``config``; ``platform_pitch(t) -> (angle [rad],
    rate [rad/s])`` drives the platform (none if None). Sensors are exact (``ideal`` profile);
    ``seed`` only seeds the sensor model, for interface symmetry with the walks."""
    if config.stance != STANCE:
        raise ValueError(
            f"config.stance: the balance pose stands on the {STANCE} foot, got {config.stance!r}"
        )
    model = build_stand_model(description, platform=platform_pitch is not None)
    data = mujoco.MjData(model)
    qpos_address, _ = actuated_addresses(model, description)
    data.qpos[:7] = pose.qpos[:7]
    data.qpos[qpos_address] = pose.qpos[7:]
    # Start with the sole 1 mm into the contact (≈ its static sink on one foot) so it does not drop.
    data.qpos[2] += (PLATFORM_THICKNESS if platform_pitch is not None else 0.0) - 0.001
    platform_joint = model.joint("platform_pitch") if platform_pitch is not None else None
    mujoco.mj_forward(model, data)
    pelvis_rpy_target = rpy_from_rotation(data.xmat[1].reshape(3, 3))
    controller = PoseHoldController(description, pose.qpos[7:], pelvis_rpy_target, config)
    sensors = sample_gap(load_reality_gap("ideal"), seed).sensor_model()
    reader = FootForceReader(model, description)
    reader.capture(data)
    cell_array = reader.arrays[STANCE]
    foot_site = model.site(f"{STANCE}_sole").id
    ground_contact = GroundContactCheck(model, description, ("platform_top",) if platform_joint else ())
    start_height = float(data.qpos[2])
    steps = int(round(duration / model.opt.timestep))
    logs: dict[str, list] = {key: [] for key in ("time", "cells", "cop", "foot", "pelvis", "platform", "sat")}
    fall_time = math.nan
    command = None

    def drive_platform(data: mujoco.MjData) -> None:
        angle, rate = platform_pitch(data.time)
        data.qpos[platform_joint.qposadr[0]] = angle
        data.qvel[platform_joint.dofadr[0]] = rate

    def control(reading) -> np.ndarray:
        nonlocal command
        command = controller.step(reading, model.opt.timestep)
        return command.torques

    def after_tick(reading) -> bool:
        nonlocal fall_time
        cells = reading.load_cells[STANCE].copy()  # the reading is rewritten at the next tick
        logs["time"].append(reading.time)
        logs["cells"].append(cells)
        logs["cop"].append(cell_array.center_of_pressure(cells, min_normal_force=10.0))
        logs["foot"].append(rpy_from_rotation(data.site_xmat[foot_site].reshape(3, 3)))
        logs["pelvis"].append(rpy_from_rotation(data.xmat[1].reshape(3, 3)))
        logs["platform"].append(data.qpos[platform_joint.qposadr[0]] if platform_joint is not None else 0.0)
        logs["sat"].append(command.cop_saturated)
        tilt = math.acos(min(1.0, data.xmat[1][8]))
        if (
            data.qpos[2] < start_height - 0.25
            or tilt > math.radians(30.0)
            or ground_contact.touching_body(model, data) is not None
        ):
            fall_time = float(data.time)
            return True
        return False

    rig = Rig(model, data, description, sensors, reader, model.opt.timestep, pushes=pushes)
    run_closed_loop(
        rig, control, after_tick, steps, before_tick=drive_platform if platform_joint is not None else None
    )
    return SingleSupportRun(
        time=np.asarray(logs["time"]),
        corner_forces=np.asarray(logs["cells"]),
        cop=np.asarray(logs["cop"], dtype=float),
        foot_rpy=np.asarray(logs["foot"]),
        pelvis_rpy=np.asarray(logs["pelvis"]),
        platform_pitch=np.asarray(logs["platform"], dtype=float),
        cop_saturated=np.asarray(logs["sat"], dtype=bool),
        fell=not math.isnan(fall_time),
        fall_time=fall_time,
    )
