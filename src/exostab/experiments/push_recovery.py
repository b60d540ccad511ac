"""Stance foot in rigid contact under pushes (paper Sec. III-B, Fig. 9).

The exoskeleton holds the one-leg balance pose on the stand (:mod:`.single_support`) and is
pushed on the pelvis, forward or backward, by a human-like half-sine force
(:class:`~exostab.sim.push.Push`): peak and duration seeded, uniform in
:data:`PEAK_FORCE_RANGE` and :data:`DURATION_RANGE`, after :data:`SETTLE_TIME` of quiet
standing. Each push is run twice: stance ankle under joint PD (``pd``) and with the COP filter
(``cop_filter``).

Lift-off (:func:`detect_lift_off`) is read from the stance foot's four load cells, as on the
hardware: the heel pair or the toe pair carrying less than ``force_threshold`` for
``min_duration`` means that edge left the ground; a change of the foot's world roll or pitch
above ``tilt_threshold`` also counts (a foot rolling over an edge). Metrics per mode and
direction: the largest push impulse with no lift-off, the smallest with one, the fraction of
pushes that lift the foot, and the fraction that topple the robot.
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
from exostab.sim.push import Push

PEAK_FORCE_RANGE = (50.0, 350.0)
"""Peak push force in [N], uniform (a firm shove by an operator is 100–300 N)."""
DURATION_RANGE = (0.15, 0.3)
"""Push duration in [s], uniform."""
SETTLE_TIME = 2.0
"""Quiet standing before the push in [s]."""
AFTER_PUSH = 2.0
"""Simulated time after the push's start in [s]."""
MODES = {"pd": PoseHoldConfig(), "cop_filter": PoseHoldConfig(cop_filter=True)}
"""Stance-ankle modes compared: joint PD only, and with the COP filter."""
DIRECTIONS = {"forward": 0.0, "backward": math.pi}


@dataclass(frozen=True)
class LiftOff:
    """Result of :func:`detect_lift_off`: lifted; edge ('heel', 'toe', 'tilt' or ''); time [s]
    of detection (NaN if none); heel_min, toe_min [N]: smallest summed pair Fz after the start;
    tilt_change [rad]: largest change of foot roll/pitch from its value at the start."""

    lifted: bool
    edge: str
    time: float
    heel_min: float
    toe_min: float
    tilt_change: float


def detect_lift_off(
    time: np.ndarray,
    corner_forces: np.ndarray,
    foot_roll_pitch: np.ndarray,
    start_time: float,
    force_threshold: float = 20.0,
    min_duration: float = 0.005,
    tilt_threshold: float = math.radians(1.0),
) -> LiftOff:
    """Lift-off of a stance foot after ``start_time`` [s].

    time (N,) [s]; corner_forces (N, 4, 3) [N], cells ordered front left, front right, rear
    left, rear right; foot_roll_pitch (N, 2) [rad] in the world; force_threshold [N];
    min_duration [s]; tilt_threshold [rad].
    """
    time = np.asarray(time, dtype=float)
    forces = np.asarray(corner_forces, dtype=float)
    if forces.ndim != 3 or forces.shape[1:] != (4, 3) or len(time) != len(forces):
        raise ValueError(f"corner_forces: expected shape ({len(time)}, 4, 3), got {forces.shape}")
    after = time >= start_time
    if not after.any():
        raise ValueError(f"start_time: {start_time} s is after the last sample ({time[-1]} s)")
    toe = forces[after, :2, 2].sum(axis=1)
    heel = forces[after, 2:, 2].sum(axis=1)
    angles = np.asarray(foot_roll_pitch, dtype=float)[after]
    tilt = np.abs(angles - angles[0]).max(axis=1)
    t = time[after]
    dt = float(np.median(np.diff(time))) if len(time) > 1 else 0.0
    needed = max(1, int(math.ceil(min_duration / dt - 1e-9))) if dt > 0 else 1
    candidates = []
    for edge, below in (("heel", heel < force_threshold), ("toe", toe < force_threshold)):
        index = _first_run(below, needed)
        if index is not None:
            candidates.append((t[index], edge))
    tilted = np.flatnonzero(tilt > tilt_threshold)
    if tilted.size:
        candidates.append((t[tilted[0]], "tilt"))
    first = min(candidates) if candidates else (math.nan, "")
    return LiftOff(
        lifted=bool(candidates),
        edge=first[1],
        time=float(first[0]),
        heel_min=float(heel.min()),
        toe_min=float(toe.min()),
        tilt_change=float(tilt.max()),
    )


def _first_run(mask: np.ndarray, length: int) -> int | None:
    """Index where ``mask`` first starts a run of ``length`` consecutive True (None if never)."""
    run = 0
    for index, value in enumerate(mask):
        run = run + 1 if value else 0
        if run >= length:
            return index - length + 1
    return None


@dataclass(frozen=True)
class PushTrial:
    """One push in one mode: direction name, the push, lift-off, fell and fall time [s]."""

    mode: str
    direction: str
    push: Push
    lift_off: LiftOff
    fell: bool
    fall_time: float


@dataclass(frozen=True)
class PushSummary:
    """Per mode and direction: pushes; largest impulse [N·s] with no lift-off (0 if all lift);
    smallest impulse [N·s] with lift-off (NaN if none lifts); lift_off_fraction,
    fall_fraction [-]; lift_off_when_standing: fraction of the pushes the robot survived in
    which the foot still lifted [-] (NaN if it survived none): a falling robot rolls its foot
    whatever the ankle does, so this is the paper's comparison."""

    mode: str
    direction: str
    pushes: int
    largest_impulse_without_lift_off: float
    smallest_impulse_with_lift_off: float
    lift_off_fraction: float
    fall_fraction: float
    lift_off_when_standing: float


@dataclass(frozen=True)
class PushTestResult:
    """All trials, their summaries, and the example runs (mode → run) of the figure's push."""

    trials: tuple[PushTrial, ...]
    summaries: tuple[PushSummary, ...]
    example_push: Push
    example_runs: dict[str, SingleSupportRun]


def sample_pushes(seed: int, count: int) -> list[tuple[str, Push]]:
    """``count`` pushes per direction, seeded: (direction name, push), start at SETTLE_TIME."""
    rng = np.random.default_rng([seed, 9])
    pushes = []
    for name, heading in DIRECTIONS.items():
        for _ in range(count):
            pushes.append(
                (
                    name,
                    Push(
                        peak_force=float(rng.uniform(*PEAK_FORCE_RANGE)),
                        direction=heading,
                        start=SETTLE_TIME,
                        duration=float(rng.uniform(*DURATION_RANGE)),
                    ),
                )
            )
    return pushes


def summarize_trials(trials: list[PushTrial]) -> tuple[PushSummary, ...]:
    """One :class:`PushSummary` per (mode, direction) present in ``trials``."""
    summaries = []
    keys = sorted({(t.mode, t.direction) for t in trials}, key=lambda k: (list(MODES).index(k[0]), k[1]))
    for mode, direction in keys:
        group = [t for t in trials if t.mode == mode and t.direction == direction]
        kept = [t.push.impulse for t in group if not t.lift_off.lifted]
        lifted = [t.push.impulse for t in group if t.lift_off.lifted]
        standing = [t for t in group if not t.fell]
        summaries.append(
            PushSummary(
                mode=mode,
                direction=direction,
                pushes=len(group),
                largest_impulse_without_lift_off=max(kept, default=0.0),
                smallest_impulse_with_lift_off=min(lifted, default=math.nan),
                lift_off_fraction=len(lifted) / len(group),
                fall_fraction=float(np.mean([t.fell for t in group])),
                lift_off_when_standing=(
                    float(np.mean([t.lift_off.lifted for t in standing])) if standing else math.nan
                ),
            )
        )
    return tuple(summaries)


def run_push_test(
    description: ExoDescription,
    pose: BalancePose,
    seed: int = 0,
    count: int = 8,
    example_peak_force: float = 200.0,
    progress: Callable[[int, int], None] | None = None,
) -> PushTestResult:
    """Run ``count`` seeded pushes per direction in each mode, plus the figure's example push
    (``example_peak_force`` [N] forward, 0.2 s); ``progress(done, total)`` after each run."""
    pushes = sample_pushes(seed, count)
    example = Push(peak_force=example_peak_force, direction=0.0, start=SETTLE_TIME, duration=0.2)
    total = len(pushes) * len(MODES) + len(MODES)
    done = 0
    trials = []
    for mode, config in MODES.items():
        for direction, push in pushes:
            run = run_single_support(description, pose, config, SETTLE_TIME + AFTER_PUSH, (push,), seed=seed)
            trials.append(
                PushTrial(
                    mode=mode,
                    direction=direction,
                    push=push,
                    lift_off=detect_lift_off(run.time, run.corner_forces, run.foot_rpy[:, :2], push.start),
                    fell=run.fell,
                    fall_time=run.fall_time,
                )
            )
            done += 1
            if progress is not None:
                progress(done, total)
    examples = {}
    for mode, config in MODES.items():
        examples[mode] = run_single_support(description, pose, config, SETTLE_TIME + AFTER_PUSH, (example,))
        done += 1
        if progress is not None:
            progress(done, total)
    return PushTestResult(tuple(trials), summarize_trials(trials), example, examples)


def write_push_figures(result: PushTestResult, out_dir) -> dict[str, str]:
    """``push_example.png`` (heel/toe load, COP x, foot pitch over time, per mode, for the
    example push) and ``push_outcomes.png`` (lift-off and falls vs push impulse); returns paths."""
    from pathlib import Path

    from exostab.figures import pyplot, save_figure

    plt = pyplot()

    out_dir = Path(out_dir)
    titles = {"pd": "stance ankle: joint PD (no filter)", "cop_filter": "stance ankle: COP filter"}
    figure, axes = plt.subplots(3, len(result.example_runs), figsize=(11, 8), sharex=True, sharey="row")
    push = result.example_push
    for column, (mode, run) in enumerate(result.example_runs.items()):
        t = run.time
        toe = run.corner_forces[:, :2, 2].sum(axis=1)
        heel = run.corner_forces[:, 2:, 2].sum(axis=1)
        axes[0, column].plot(t, toe, label="toe cells (front pair)")
        axes[0, column].plot(t, heel, label="heel cells (rear pair)")
        axes[0, column].axhline(0.0, color="k", lw=0.6)
        axes[0, column].set_ylabel("summed Fz [N]")
        axes[0, column].legend(fontsize=8)
        lift = detect_lift_off(t, run.corner_forces, run.foot_rpy[:, :2], push.start)
        verdict = f"lift-off ({lift.edge}) at {lift.time:.2f} s" if lift.lifted else "no lift-off"
        if run.fell:
            verdict += f", fell at {run.fall_time:.2f} s"
        axes[0, column].set_title(f"{titles.get(mode, mode)}\n{verdict}", fontsize=9)
        axes[1, column].plot(t, run.cop[:, 0] * 1e3, color="tab:purple")
        axes[1, column].set_ylabel("COP x in sole [mm]")
        axes[2, column].plot(t, np.degrees(run.foot_rpy[:, 1]), color="tab:red")
        axes[2, column].set_ylabel("foot pitch [deg]")
        axes[2, column].set_xlabel("time [s]")
        for row in range(3):
            axes[row, column].axvspan(push.start, push.start + push.duration, color="0.85", zorder=0)
            axes[row, column].grid(alpha=0.3)
    figure.suptitle(
        f"Push on the pelvis, {push.peak_force:.0f} N peak forward for {push.duration:.2f} s "
        f"({push.impulse:.1f} N·s), one-leg balance pose (paper Fig. 9)"
    )
    example_path = save_figure(figure, out_dir / "push_example.png", dpi=120)

    figure, axes = plt.subplots(1, len(MODES), figsize=(11, 3.8), sharey=True)
    for column, mode in enumerate(MODES):
        axis = axes[column]
        for offset, direction in ((1.0, "forward"), (-1.0, "backward")):
            group = [t for t in result.trials if t.mode == mode and t.direction == direction]
            impulses = np.array([t.push.impulse for t in group])
            lifted = np.array([t.lift_off.lifted for t in group])
            fell = np.array([t.fell for t in group])
            y = np.full(len(group), offset)
            axis.scatter(impulses[~lifted], y[~lifted], marker="o", color="tab:green", label="foot flat")
            axis.scatter(
                impulses[lifted & ~fell], y[lifted & ~fell], marker="^", color="tab:orange", label="lift-off"
            )
            axis.scatter(impulses[fell], y[fell], marker="x", color="tab:red", label="fell")
        axis.set_yticks([-1, 1], ["backward", "forward"])
        axis.set_ylim(-2, 2)
        axis.set_xlabel("push impulse [N·s]")
        axis.set_title(titles.get(mode, mode), fontsize=9)
        axis.grid(alpha=0.3)
        handles, labels = axis.get_legend_handles_labels()
        unique = dict(zip(labels, handles, strict=True))
        axis.legend(unique.values(), unique.keys(), fontsize=8, loc="upper left")
    figure.suptitle("Push outcomes vs impulse (seeded pushes)")
    outcomes_path = save_figure(figure, out_dir / "push_outcomes.png", dpi=120)
    return {"example": str(example_path), "outcomes": str(outcomes_path)}
