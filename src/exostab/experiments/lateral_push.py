"""Pushes during walking, ankle-only vs ankle + hips (issue 11, part 4).

Each trial walks the shipped gait (``ideal`` profile by default) with one half-sine push on the
pelvis (:class:`~exostab.sim.push.Push`, 0.2 s): direction lateral (left or right), forward or
backward; peak force uniform in [0, ``max_peak``]; start uniform in [2, 6] s, i.e. at a random
phase of the 2nd–6th step. The same pushes are walked by both variants. A trial survives when it
walks ``steps`` steps without a fall. Per direction and variant: survival against impulse, and the
impulse at which half the walks fall (:func:`half_fall_impulse`: the threshold that best separates
survivals below from falls above).
"""

from __future__ import annotations

import concurrent.futures
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from exostab.control.controller import ControllerConfig
from exostab.figures import pyplot, save_figure
from exostab.gait.library import EXPERIMENT_GAIT
from exostab.sim.push import Push

DIRECTIONS = {"left": math.pi / 2, "right": -math.pi / 2, "forward": 0.0, "backward": math.pi}
"""Push headings [rad] in the world (the robot walks along +x)."""
VARIANTS = ("ankle only", "ankle + hips")
"""The two variants: the ankle controller alone, and with the hip components of the run
(``hips`` of :func:`run_push_trials`, default :data:`ALL_HIPS`)."""
ALL_HIPS = "hip_roll,hip_pitch,foot_placement"
"""Every hip component: the hip regulator and the foot placement (``--hips on`` is the regulator
only; the pushes are where the placement shows, so the experiment takes both by default)."""
PUSH_DURATION = 0.2
"""[s]"""


@dataclass(frozen=True)
class PushTrial:
    """One push walked by one variant: direction name, impulse [N·s], start [s], steps, fell,
    and the walker's fall reason ('' if it walked on, or if not recorded)."""

    direction: str
    variant: str
    impulse: float
    start: float
    steps_walked: int
    fell: bool
    fall_reason: str = ""


FALL_KINDS = ("sagittal", "frontal", "contact", "low", "short")
"""How a walk fell (:func:`fall_kind`): the pelvis tilted past the limit, mostly in the
sagittal or the frontal plane; a body other than a sole touched the ground; the pelvis dropped
below the fall height; or the walk stopped short of its steps without falling (time limit)."""


def fall_kind(reason: str) -> str:
    """The :data:`FALL_KINDS` entry of a walker fall reason ('' for no fall, 'other' for a
    reason of none of these kinds, e.g. a diverged simulation)."""
    if not reason:
        return ""
    for marker, kind in (
        ("sagittal plane", "sagittal"),
        ("frontal plane", "frontal"),
        ("touched the ground", "contact"),
        ("pelvis below", "low"),
        ("stopped short", "short"),
    ):
        if marker in reason:
            return kind
    return "other"


def push_trial(
    direction: str,
    variant: str,
    config: ControllerConfig,
    push,
    profile: str,
    seed: int,
    steps: int,
    wrap_controller: Callable | None = None,
    gait: str | Path = EXPERIMENT_GAIT,
) -> PushTrial:
    """Walk ``steps`` steps of ``gait`` (a shipped gait's name, by default the paper
    reproduction's, or a gait file) with ``config`` under ``push`` (profile, seed);
    a walk that stops short of ``steps`` counts as a fall. ``wrap_controller``: as
    :func:`~exostab.sim.walker.simulate_walk`'s (a probe of a law from outside the controller);
    the walk then runs the readable reference controller, which is the one that can be patched."""
    from exostab.gait.gait_file import load_gait
    from exostab.gait.library import gait_path
    from exostab.model.description import load_description
    from exostab.sim.reality_gap import load_reality_gap, sample_gap
    from exostab.sim.walker import WalkSettings, simulate_walk

    description = load_description("atalante_loaded")
    trajectory = load_gait(gait_path(gait), description.joint_names)
    result = simulate_walk(
        description,
        trajectory,
        config,
        sample_gap(load_reality_gap(profile), seed),
        WalkSettings(steps=steps, pushes=(push,), compiled=wrap_controller is None),
        wrap_controller=wrap_controller,
    )
    fell = result.fell or result.steps_walked < steps
    reason = result.fall_reason if result.fell else ("stopped short of its steps" if fell else "")
    return PushTrial(direction, variant, push.impulse, push.start, result.steps_walked, fell, reason)


def _trial(arguments: tuple) -> PushTrial:
    direction, variant, push, profile, seed, steps, hips, gains = arguments
    if variant == VARIANTS[1]:
        config = ControllerConfig.from_components("on", hips=hips, **dict(gains))
    else:
        config = ControllerConfig.from_components("on")
    return push_trial(direction, variant, config, push, profile, seed, steps)


def plan_pushes(direction: str, count: int, max_peak: float, seed: int) -> list[Push]:
    """``count`` seeded pushes in ``direction`` (peak uniform in [0, max_peak] N)."""
    rng = np.random.default_rng([seed, sorted(DIRECTIONS).index(direction)])
    return [
        Push(
            peak_force=float(rng.uniform(0.0, max_peak)),
            direction=DIRECTIONS[direction],
            start=float(rng.uniform(2.0, 6.0)),
            duration=PUSH_DURATION,
        )
        for _ in range(count)
    ]


def run_push_trials(
    pushes_per_direction: int,
    max_peak: float = 300.0,
    steps: int = 10,
    profile: str = "ideal",
    seed: int = 0,
    directions: Sequence[str] = tuple(DIRECTIONS),
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    hips: str = ALL_HIPS,
    overrides: Sequence[tuple[str, Any]] = (),
) -> list[PushTrial]:
    """Every planned push of every direction, walked by both variants (``overrides``: the hip
    variant's gains of :class:`ControllerConfig` as (field, value) pairs; ``hips``: the hip
    components of the second)."""
    jobs = [
        (direction, variant, push, profile, seed, steps, hips, overrides)
        for direction in directions
        for push in plan_pushes(direction, pushes_per_direction, max_peak, seed)
        for variant in VARIANTS
    ]
    trials: list[PushTrial] = []
    workers = workers or os.cpu_count() or 1
    if workers == 1:
        for job in jobs:
            trials.append(_trial(job))
            if progress:
                progress(len(trials), len(jobs))
        return trials
    with concurrent.futures.ProcessPoolExecutor(max_workers=workers) as pool:
        for trial in pool.map(_trial, jobs):
            trials.append(trial)
            if progress:
                progress(len(trials), len(jobs))
    return trials


def half_fall_impulse(trials: Sequence[PushTrial]) -> float:
    """The impulse [N·s] that best separates survivals (below) from falls (above): the threshold
    with the fewest trials on the wrong side (survived above it or fell below it), taken at the
    midpoint between two tried impulses, the smallest on ties; the smallest tried impulse when
    every push topples the robot, inf when none does."""
    ordered = sorted(trials, key=lambda t: t.impulse)
    if not any(t.fell for t in ordered):
        return math.inf
    impulses = [t.impulse for t in ordered]
    # Candidate k: threshold between trial k-1 and k (k = 0: below all; k = n: above all).
    best, best_errors = 0, math.inf
    for k in range(len(ordered) + 1):
        errors = sum(t.fell for t in ordered[:k]) + sum(not t.fell for t in ordered[k:])
        if errors < best_errors:
            best, best_errors = k, errors
    if best == 0:
        return impulses[0]
    if best == len(ordered):
        return math.inf
    return 0.5 * (impulses[best - 1] + impulses[best])


def half_fall_logistic(trials: Sequence[PushTrial], ridge: float = 1e-3) -> float:
    """The impulse [N·s] at which the fitted probability of a fall is one half: a logistic
    regression of the outcome on the impulse, P(fall) = 1 / (1 + exp(−(a + b·J))), by Newton's
    method on the log-likelihood with a small ridge on (a, b) in standardised units (so that
    separable outcomes, every fall above every survival, give the boundary instead of an
    infinite slope). inf when no push topples the robot or the fit's slope is not positive (no
    impulse makes falls likelier); the smallest impulse when every push does.

    Unlike :func:`half_fall_impulse` (a threshold), every push moves the estimate a little, so
    one push swapped for another moves it less; both estimate the issue's "impulse at which half
    of the walks fall"."""
    impulses = np.array([t.impulse for t in trials], dtype=float)
    fell = np.array([t.fell for t in trials], dtype=float)
    if not fell.any():
        return math.inf
    if fell.all():
        return float(impulses.min())
    mean, scale = impulses.mean(), impulses.std() or 1.0
    x = np.column_stack((np.ones_like(impulses), (impulses - mean) / scale))
    theta = np.zeros(2)
    for _ in range(100):
        p = 1.0 / (1.0 + np.exp(-(x @ theta)))
        gradient = x.T @ (fell - p) - ridge * theta
        hessian = (x.T * (p * (1.0 - p))) @ x + ridge * np.eye(2)
        step = np.linalg.solve(hessian, gradient)
        theta = theta + step
        if np.abs(step).max() < 1e-10:
            break
    a, b = theta
    if not b > 0.0:
        return math.inf
    return float(mean - a / b * scale)


@dataclass(frozen=True)
class HalfFallInterval:
    """Bootstrap percentile intervals [N·s] of a variant's half-fall impulse and [-] of its
    ratio to the reference variant's, over resamples of the pushes (paired: each resample
    draws the same pushes for every variant). inf where a resample has no fall (a ratio of 1
    where neither variant falls in it)."""

    impulse: tuple[float, float]
    ratio: tuple[float, float]


def half_fall_intervals(
    trials: dict[str, Sequence[PushTrial]],
    reference: str,
    resamples: int = 1000,
    level: float = 0.95,
    seed: int = 0,
    estimator: Callable[[Sequence[PushTrial]], float] = half_fall_impulse,
) -> dict[str, HalfFallInterval]:
    """Per variant, the :class:`HalfFallInterval` of its ``estimator`` (:func:`half_fall_impulse`
    or :func:`half_fall_logistic`) against ``reference``'s. ``trials[variant]``: one direction's
    trials, the same pushes for every variant in any order (they are paired by start and
    impulse here). A threshold fitted to a dozen pushes
    moves by several N·s when one push is swapped for another (pushes of equal impulse at
    different phases of the step differ), so a ratio between variants needs an interval before
    it is read."""
    trials = {variant: sorted(group, key=lambda t: (t.start, t.impulse)) for variant, group in trials.items()}
    pushes = {tuple((t.start, t.impulse) for t in group) for group in trials.values()}
    if len(pushes) != 1 or reference not in trials:
        raise ValueError("trials: expected the same pushes for every variant, the reference among them")
    count = len(pushes.pop())
    rng = np.random.default_rng(seed)
    draws = {variant: [] for variant in trials}
    for _ in range(resamples):
        picked = rng.integers(0, count, count)
        for variant, group in trials.items():
            draws[variant].append(estimator([group[k] for k in picked]))
    low, high = (1.0 - level) / 2.0, (1.0 + level) / 2.0
    base = np.array(draws[reference])
    intervals = {}
    for variant, values in draws.items():
        values = np.array(values)
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = values / base
        ratio[np.isnan(ratio)] = 1.0  # inf / inf: neither variant fell in that resample
        intervals[variant] = HalfFallInterval(_percentiles(values, low, high), _percentiles(ratio, low, high))
    return intervals


def _percentiles(values: np.ndarray, low: float, high: float) -> tuple[float, float]:
    # The nearest draws outward, not interpolated (an interpolation between inf and inf is nan).
    return float(np.quantile(values, low, method="lower")), float(np.quantile(values, high, method="higher"))


def summarize_trials(trials: Sequence[PushTrial]) -> list[dict]:
    """Per (direction, variant): trials, survival rate, half-fall impulse [N·s]."""
    rows = []
    for direction in DIRECTIONS:
        for variant in VARIANTS:
            group = [t for t in trials if t.direction == direction and t.variant == variant]
            if not group:
                continue
            rows.append(
                {
                    "direction": direction,
                    "variant": variant,
                    "trials": len(group),
                    "survival": float(np.mean([not t.fell for t in group])),
                    "half_fall_impulse": half_fall_impulse(group),
                    "max_impulse": float(max(t.impulse for t in group)),
                }
            )
    return rows


def write_push_figure(trials: Sequence[PushTrial], path: Path) -> Path:
    """Outcome (survived 1 / fell 0) against impulse, one panel per direction, both variants."""
    plt = pyplot()
    figure, axes = plt.subplots(1, len(DIRECTIONS), figsize=(4 * len(DIRECTIONS), 3.4), sharey=True)
    for axis, direction in zip(np.atleast_1d(axes), DIRECTIONS, strict=True):
        for offset, (variant, colour) in zip(
            (-0.04, 0.04), zip(VARIANTS, ("tab:blue", "tab:green"), strict=True), strict=True
        ):
            group = sorted(
                (t for t in trials if t.direction == direction and t.variant == variant),
                key=lambda t: t.impulse,
            )
            if not group:
                continue
            impulses = [t.impulse for t in group]
            axis.scatter(
                impulses, [offset + (0 if t.fell else 1) for t in group], s=14, color=colour, label=variant
            )
            half = half_fall_impulse(group)
            if math.isfinite(half):
                axis.axvline(half, color=colour, linestyle=":", linewidth=1)
        axis.set_title(f"{direction} pushes")
        axis.set_xlabel("impulse [N·s] (dotted: half fall)")
        axis.set_yticks([0, 1], ["fell", "walked on"])
    np.atleast_1d(axes)[0].legend(fontsize=8, loc="center left")
    return save_figure(figure, path)
