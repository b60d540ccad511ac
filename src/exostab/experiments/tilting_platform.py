"""Pelvis loop on a tilting platform (paper Sec. III-B, Fig. 10-11).

The exoskeleton holds the one-leg balance pose with its stance foot on a platform pivoting
about the world's y axis through the stance sole centre (:mod:`.single_support`). After
:data:`SETTLE_TIME` the platform pitch follows ``amplitude · sin(2π (t − t₀) / period)``,
faded in and out over the first and last quarter period with a smoothstep so the motion starts
and ends at rest, for ``cycles`` periods. Two modes, both with the COP filter (it keeps the
foot flat on the moving platform, as on the hardware):

- ``joint``: stance ankle PD-held at its pose angles: the whole robot turns with the platform;
- ``pelvis_loop``: stance ankle closing the pelvis roll/pitch from the pelvis IMU.

Metric: the pelvis pitch deviation (max |pitch − pitch at t₀|) divided by the platform
amplitude, and its RMS counterpart; and how far the foot's pitch stays from the platform's
(the foot must follow the platform: it stays flat on it).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from exostab.control.pose_hold import PoseHoldConfig
from exostab.experiments.balance_pose import BalancePose
from exostab.experiments.single_support import SingleSupportRun, run_single_support
from exostab.model.description import ExoDescription

SETTLE_TIME = 1.5
"""Quiet standing before the platform moves, in [s]."""
MODES = {
    "joint": PoseHoldConfig(cop_filter=True),
    "pelvis_loop": PoseHoldConfig(cop_filter=True, pelvis_loop=True),
}


@dataclass(frozen=True)
class PlatformProfile:
    """amplitude [rad]; period [s]; cycles [-]; start [s]."""

    amplitude: float = math.radians(5.0)
    period: float = 4.0
    cycles: int = 2
    start: float = SETTLE_TIME

    @property
    def end(self) -> float:
        """Time the platform is back at rest, in [s]."""
        return self.start + self.cycles * self.period

    @property
    def peak_rate(self) -> float:
        """Largest platform rate of the unfaded sine, in [rad/s]."""
        return 2 * math.pi * self.amplitude / self.period

    def __call__(self, time: float) -> tuple[float, float]:
        """Platform (pitch [rad], pitch rate [rad/s]) at ``time`` [s]."""
        elapsed = time - self.start
        duration = self.cycles * self.period
        if elapsed <= 0.0 or elapsed >= duration:
            return 0.0, 0.0
        ramp_time = self.period / 4
        omega = 2 * math.pi / self.period
        envelope, envelope_rate = _envelope(elapsed, duration, ramp_time)
        sine, cosine = math.sin(omega * elapsed), math.cos(omega * elapsed)
        angle = self.amplitude * envelope * sine
        rate = self.amplitude * (envelope_rate * sine + envelope * omega * cosine)
        return angle, rate


def _envelope(elapsed: float, duration: float, ramp_time: float) -> tuple[float, float]:
    """Smoothstep fade-in/out: value in [0, 1] and its time derivative [1/s]."""
    if elapsed < ramp_time:
        x, sign = elapsed / ramp_time, 1.0
    elif elapsed > duration - ramp_time:
        x, sign = (duration - elapsed) / ramp_time, -1.0
    else:
        return 1.0, 0.0
    return x * x * (3 - 2 * x), sign * 6 * x * (1 - x) / ramp_time


@dataclass(frozen=True)
class TiltMetrics:
    """pelvis_ratio: max |Δ pelvis pitch| / amplitude [-]; pelvis_rms_ratio: RMS Δ pelvis pitch
    / RMS platform pitch [-]; pelvis_deviation_max [rad]; foot_to_platform_max [rad]: max |foot
    pitch − platform pitch|; platform_range [rad]: peak-to-peak platform pitch."""

    pelvis_ratio: float
    pelvis_rms_ratio: float
    pelvis_deviation_max: float
    foot_to_platform_max: float
    platform_range: float


def tilt_metrics(
    time: np.ndarray,
    pelvis_pitch: np.ndarray,
    foot_pitch: np.ndarray,
    platform_pitch: np.ndarray,
    start: float,
) -> TiltMetrics:
    """Metrics of series (N,) in [rad] sampled at ``time`` [s], from ``start`` [s] on (the
    pelvis deviation is measured from its pitch at ``start``)."""
    time = np.asarray(time, dtype=float)
    after = time >= start
    if not after.any():
        raise ValueError(f"start: {start} s is after the last sample")
    pelvis = np.asarray(pelvis_pitch, dtype=float)[after]
    platform = np.asarray(platform_pitch, dtype=float)[after]
    foot = np.asarray(foot_pitch, dtype=float)[after]
    deviation = pelvis - pelvis[0]
    amplitude = float(np.abs(platform).max())
    platform_rms = float(np.sqrt(np.mean(platform**2)))
    if amplitude <= 0.0:
        raise ValueError("platform_pitch: the platform does not move after start")
    return TiltMetrics(
        pelvis_ratio=float(np.abs(deviation).max() / amplitude),
        pelvis_rms_ratio=float(np.sqrt(np.mean(deviation**2)) / platform_rms),
        pelvis_deviation_max=float(np.abs(deviation).max()),
        foot_to_platform_max=float(np.abs(foot - platform - (foot[0] - platform[0])).max()),
        platform_range=float(np.ptp(platform)),
    )


@dataclass(frozen=True)
class TiltRun:
    """One mode: the stand run, its metrics (None if it fell before the platform moved)."""

    mode: str
    run: SingleSupportRun
    metrics: TiltMetrics | None


def run_tilting_platform(
    description: ExoDescription,
    pose: BalancePose,
    profile: PlatformProfile | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, TiltRun]:
    """Both modes on the moving platform (deterministic: no random input)."""
    profile = profile or PlatformProfile()
    runs = {}
    for done, (mode, config) in enumerate(MODES.items(), start=1):
        run = run_single_support(description, pose, config, profile.end + 1.0, platform_pitch=profile)
        moved = run.time >= profile.start
        metrics = (
            tilt_metrics(
                run.time, run.pelvis_rpy[:, 1], run.foot_rpy[:, 1], run.platform_pitch, profile.start
            )
            if moved.any() and np.abs(run.platform_pitch[moved]).max() > 0
            else None
        )
        runs[mode] = TiltRun(mode, run, metrics)
        if progress is not None:
            progress(done, len(MODES))
    return runs


def write_tilting_figure(runs: dict[str, TiltRun], profile: PlatformProfile, out_dir) -> str:
    """``tilting_platform.png``: pelvis pitch vs foot and platform pitch over time per mode."""
    from pathlib import Path

    from exostab.figures import pyplot, save_figure

    plt = pyplot()

    out_dir = Path(out_dir)
    titles = {
        "joint": "stance ankle PD-held (no pelvis loop)",
        "pelvis_loop": "pelvis loop through the ankle",
    }
    figure, axes = plt.subplots(1, len(runs), figsize=(11, 3.8), sharey=True, squeeze=False)
    for column, (mode, tilt) in enumerate(runs.items()):
        axis = axes[0, column]
        run = tilt.run
        axis.plot(run.time, np.degrees(run.platform_pitch), color="0.55", lw=2.5, label="platform")
        axis.plot(run.time, np.degrees(run.foot_rpy[:, 1]), color="tab:red", lw=1.0, label="stance foot")
        axis.plot(run.time, np.degrees(run.pelvis_rpy[:, 1]), color="tab:blue", label="pelvis")
        text = f"pelvis Δ/amplitude {tilt.metrics.pelvis_ratio:.2f}" if tilt.metrics else "no platform motion"
        if run.fell:
            text += f"; fell at {run.fall_time:.1f} s"
        axis.set_title(f"{titles.get(mode, mode)}\n{text}", fontsize=9)
        axis.set_xlabel("time [s]")
        axis.grid(alpha=0.3)
        axis.legend(fontsize=8)
    axes[0, 0].set_ylabel("pitch in the world [deg]")
    figure.suptitle(
        f"Tilting platform: ±{math.degrees(profile.amplitude):.1f}°, period {profile.period:.1f} s "
        "(paper Fig. 10-11)"
    )
    path = save_figure(figure, out_dir / "tilting_platform.png", dpi=120)
    return str(path)
