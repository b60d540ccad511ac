"""Hanging-leg test of the swing-foot controller (paper Sec. III-B, Fig. 7).

The exoskeleton hangs from a hoist: a stiff spring-damper holds the pelvis at a fixed pose
(1.3 m high, feet clear of the ground). The left hip and knee are driven through a seeded random
smooth motion (a sum of sinusoids) so that the shank's roll and pitch vary by more than 10°.
The ankle is either

- ``ik``: PD-tracked to the swing-foot Newton–Raphson solution computed from the shank IMU
  (the controller's :class:`~exostab.control.ankle_kinematics.SwingFootIK`), or
- ``joint``: PD-held at zero, so the foot follows the shank.

Metric: max and RMS of the foot's roll and pitch in the world, with and without the IK, next to
the shank's roll/pitch ranges. :func:`write_hanging_leg_figure` plots shank vs foot angles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from exostab.control.hanging_leg import MODES, HangingLegController
from exostab.model.description import ExoDescription
from exostab.model.mjcf import build_mujoco_model
from exostab.model.rotations import rpy_from_rotation
from exostab.model.side import Side
from exostab.sim.closed_loop import Rig, run_closed_loop
from exostab.sim.foot_sensors import FootForceReader
from exostab.sim.reality_gap import load_reality_gap, sample_gap

HOIST_HEIGHT = 1.3
"""Pelvis height of the hoist in [m] (the soles hang about 35 cm above the ground)."""
HOIST_STIFFNESS = (2.0e5, 2.0e4)
"""Hoist spring, linear [N/m] and angular [N·m/rad]; critically damped for the 133 kg exo."""


@dataclass(frozen=True)
class AngleStatistics:
    """Max |angle| and RMS angle in [rad] of a roll and a pitch series, and their ranges."""

    roll_max: float
    roll_rms: float
    pitch_max: float
    pitch_rms: float
    roll_range: float
    pitch_range: float


def angle_statistics(roll: np.ndarray, pitch: np.ndarray) -> AngleStatistics:
    """Statistics of roll/pitch series in [rad] (max of the absolute value, RMS about zero,
    max − min)."""
    roll, pitch = np.asarray(roll, dtype=float), np.asarray(pitch, dtype=float)
    return AngleStatistics(
        roll_max=float(np.abs(roll).max()),
        roll_rms=float(np.sqrt(np.mean(roll**2))),
        pitch_max=float(np.abs(pitch).max()),
        pitch_rms=float(np.sqrt(np.mean(pitch**2))),
        roll_range=float(np.ptp(roll)),
        pitch_range=float(np.ptp(pitch)),
    )


@dataclass(frozen=True)
class HangingLegRun:
    """One run: mode ('ik' or 'joint'); time (N,) [s]; shank and foot roll/pitch (N, 2) [rad]
    in the world; statistics of the foot and of the shank; ik_failures: ticks where the IK did
    not converge."""

    mode: str
    time: np.ndarray
    shank_roll_pitch: np.ndarray
    foot_roll_pitch: np.ndarray
    foot: AngleStatistics
    shank: AngleStatistics
    ik_failures: int


def _disturbance(rng: np.random.Generator, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random smooth targets for (frontal hip, sagittal hip, knee): amplitudes [rad], frequencies
    [Hz] and phases of three sinusoids each."""
    # Sized so the shank sweeps more than 10° in roll and pitch (the paper's disturbance) while
    # a flat foot stays reachable within the ankle ranges (sagittal −0.3 … 0.2 rad, Henke ±0.3).
    amplitudes = np.array([[0.07, 0.04, 0.02], [0.06, 0.03, 0.02], [0.04, 0.02, 0.01]])
    frequencies = rng.uniform(0.2, 0.8, (3, 3))
    phases = rng.uniform(0.0, 2 * math.pi, (3, 3))
    return amplitudes, frequencies, phases


def run_hanging_leg(
    description: ExoDescription, mode: str, seed: int = 0, duration: float = 10.0, side: str = "left"
) -> HangingLegRun:
    """Simulate the hanging-leg test for ``duration`` [s] with the ankle in ``mode``."""
    if mode not in MODES:
        raise ValueError(f"mode: expected 'ik' or 'joint', got {mode!r}")
    model = build_mujoco_model(description)
    data = mujoco.MjData(model)
    data.qpos[2] = HOIST_HEIGHT
    mujoco.mj_forward(model, data)
    sensors = sample_gap(load_reality_gap("ideal"), seed).sensor_model()
    reader = FootForceReader(model, description)
    reader.capture(data)
    amplitudes, frequencies, phases = _disturbance(np.random.default_rng(seed), duration)
    offsets = np.array([0.0, -0.35, 0.35])  # hip flexed, knee bent, shank about vertical: mid-swing
    controller = HangingLegController(description, mode, side, offsets, amplitudes, frequencies, phases)
    total_mass = float(model.body_subtreemass[1])
    k_linear, k_angular = HOIST_STIFFNESS
    d_linear = 2 * math.sqrt(k_linear * total_mass)
    d_angular = 2 * math.sqrt(k_angular * 10.0)
    shank_body = model.body(f"{Side.parse(side).prefix}SagittalKneeLink").id
    foot_site = model.site(f"{side}_sole").id
    time, shank, foot = [], [], []
    failures = 0

    def control(reading) -> np.ndarray:
        nonlocal failures
        command = controller.step(reading, model.opt.timestep)
        failures += not command.ik_converged
        return command.torques

    def hoist(data: mujoco.MjData) -> None:
        # A spring-damper pulling the pelvis to its pose (position and orientation).
        rotation = data.xmat[1].reshape(3, 3)
        error_rotation = 0.5 * np.array(
            [
                rotation[2, 1] - rotation[1, 2],
                rotation[0, 2] - rotation[2, 0],
                rotation[1, 0] - rotation[0, 1],
            ]
        )
        data.xfrc_applied[1, :3] = (
            k_linear * (np.array([0.0, 0.0, HOIST_HEIGHT]) - data.xpos[1]) - d_linear * data.qvel[:3]
        )
        data.xfrc_applied[1, 3:] = -k_angular * error_rotation - d_angular * (rotation @ data.qvel[3:6])

    def after_tick(reading) -> bool:
        time.append(reading.time)
        shank.append(rpy_from_rotation(data.xmat[shank_body].reshape(3, 3))[:2])
        foot.append(rpy_from_rotation(data.site_xmat[foot_site].reshape(3, 3))[:2])
        return False

    rig = Rig(model, data, description, sensors, reader, model.opt.timestep)
    run_closed_loop(rig, control, after_tick, int(round(duration / model.opt.timestep)), external=hoist)
    shank_array, foot_array = np.array(shank), np.array(foot)
    settled = np.asarray(time) >= 1.0  # skip the first second (the hoist settles, the IK locks on)
    return HangingLegRun(
        mode=mode,
        time=np.asarray(time),
        shank_roll_pitch=shank_array,
        foot_roll_pitch=foot_array,
        foot=angle_statistics(foot_array[settled, 0], foot_array[settled, 1]),
        shank=angle_statistics(shank_array[settled, 0], shank_array[settled, 1]),
        ik_failures=failures,
    )


def write_hanging_leg_figure(runs: list[HangingLegRun], out_dir: Path) -> Path:
    """Shank vs foot roll and pitch over time, one column per run; returns the PNG path."""
    from exostab.figures import pyplot, save_figure

    plt = pyplot()

    figure, axes = plt.subplots(2, len(runs), figsize=(5.5 * len(runs), 5.5), squeeze=False, sharey="row")
    for column, run in enumerate(runs):
        for row, label in enumerate(("roll", "pitch")):
            axis = axes[row, column]
            axis.plot(run.time, np.degrees(run.shank_roll_pitch[:, row]), color="0.5", label="shank")
            axis.plot(run.time, np.degrees(run.foot_roll_pitch[:, row]), color="tab:blue", label="foot")
            axis.set_ylabel(f"{label} in the world [deg]")
            axis.grid(alpha=0.3)
            axis.legend(fontsize=8)
        title = "with swing-foot IK" if run.mode == "ik" else "ankle held at zero (no IK)"
        axes[0, column].set_title(
            f"{title}: foot max |roll| {math.degrees(run.foot.roll_max):.2f}°, "
            f"|pitch| {math.degrees(run.foot.pitch_max):.2f}°",
            fontsize=9,
        )
        axes[1, column].set_xlabel("time [s]")
    figure.suptitle("Hanging-leg test: swing foot kept flat from the shank IMU (paper Fig. 7)")
    path = save_figure(figure, out_dir / "hanging_leg.png", dpi=130)
    return path
