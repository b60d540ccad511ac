"""The walking experiment (paper Sec. IV, Fig. 13 and 15): with vs without ankle compensation
over many seeds of a reality-gap profile.

:func:`compare_walks` runs every (variant, seed) pair, in parallel processes, and
:func:`write_compare_figures` draws:

- ``pelvis_tracking.png``: desired vs actual pelvis pitch and roll over one left + one right
  step (the 2nd and 3rd of seed 0, or all of a shorter walk), with and without compensation
  (paper Fig. 13 in simulation, Fig. 15 on hardware);
- ``impact_foot_angles.png``: swing-foot roll and pitch at impact, per variant;
- ``steps_walked.png``: steps walked per seed, per variant.
"""

from __future__ import annotations

import concurrent.futures
import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from exostab.control.controller import ControllerConfig
from exostab.gait.gait_file import Gait
from exostab.gait.torso_family import TorsoFamily
from exostab.model.description import ExoDescription
from exostab.sim.reality_gap import RealityGap, sample_gap
from exostab.sim.walker import WalkResult, WalkSettings, simulate_walk

VARIANTS = {"without compensation": "off", "with compensation": "on"}


@dataclass(frozen=True)
class VariantSummary:
    """Statistics of one controller variant over the seeds: steps median/min [-], fall rate
    [-], success rate (reached the target steps) [-], pelvis roll/pitch RMS median [rad]."""

    name: str
    components: str
    seeds: int
    steps_median: float
    steps_min: int
    fall_rate: float
    success_rate: float
    pelvis_roll_rms: float
    pelvis_pitch_rms: float


@dataclass(frozen=True)
class CompareResult:
    """All walks (by variant name) and their summaries; target_steps [-]; profile name."""

    walks: dict[str, list[WalkResult]]
    summaries: tuple[VariantSummary, ...]
    target_steps: int
    profile: str


def _config(
    components: str | tuple[str, str], overrides: Mapping[str, Any] | None = None
) -> ControllerConfig:
    """A variant's controller: ankle components, or (ankle components, hip components), with
    the gain ``overrides`` of :class:`ControllerConfig`."""
    if isinstance(components, tuple):
        return ControllerConfig.from_components(components[0], hips=components[1], **(overrides or {}))
    return ControllerConfig.from_components(components, **(overrides or {}))


def _run(arguments: tuple) -> WalkResult:
    description, gait, components, gap, seed, settings, overrides = arguments
    return simulate_walk(description, gait, _config(components, overrides), sample_gap(gap, seed), settings)


def summarize(
    name: str, components: str | tuple[str, str], walks: list[WalkResult], target_steps: int
) -> VariantSummary:
    """Statistics of ``walks`` (one variant)."""
    steps = np.array([walk.steps_walked for walk in walks])
    return VariantSummary(
        name=name,
        components=components if isinstance(components, str) else f"{components[0]} + hips {components[1]}",
        seeds=len(walks),
        steps_median=float(np.median(steps)),
        steps_min=int(steps.min()),
        fall_rate=float(np.mean([walk.fell for walk in walks])),
        success_rate=float(np.mean(steps >= target_steps)),
        pelvis_roll_rms=float(np.median([walk.pelvis_roll_rms for walk in walks])),
        pelvis_pitch_rms=float(np.median([walk.pelvis_pitch_rms for walk in walks])),
    )


def compare_walks(
    description: ExoDescription,
    gait: Gait,
    gap: RealityGap,
    seeds: int,
    steps: int,
    workers: int | None = None,
    variants: dict[str, str | tuple[str, str]] | None = None,
    progress: Callable[[int, int], None] | None = None,
    torso_family: TorsoFamily | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> CompareResult:
    """Walk every variant on seeds 0 … seeds−1 for up to ``steps`` steps. Seed 0 of each variant
    keeps its per-tick log (for the figures). ``workers`` processes (default: CPU count).
    ``torso_family``: the variants with hips walk its member for the torso the standing
    calibration measures (:class:`~exostab.sim.walker.WalkSettings`); the others walk ``gait``.
    ``overrides``: gains of :class:`ControllerConfig` for the variants with hips (a controller
    file's, ``--controller``), as the family; the others stay the paper's controllers."""
    variants = variants or VARIANTS
    jobs = []
    for name, components in variants.items():
        family = torso_family if isinstance(components, tuple) else None
        gains = overrides if isinstance(components, tuple) else None
        for seed in range(seeds):
            settings = WalkSettings(steps=steps, log=seed == 0, torso_family=family)
            jobs.append((name, (description, gait, components, gap, seed, settings, gains)))
    walks: dict[str, list[WalkResult]] = {name: [None] * seeds for name in variants}
    workers = workers or os.cpu_count() or 1
    done = 0
    if workers == 1:
        for name, arguments in jobs:
            walks[name][arguments[4]] = _run(arguments)
            done += 1
            if progress:
                progress(done, len(jobs))
    else:
        with concurrent.futures.ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(_run, arguments): (name, arguments[4]) for name, arguments in jobs}
            for future in concurrent.futures.as_completed(futures):
                name, seed = futures[future]
                walks[name][seed] = future.result()
                done += 1
                if progress:
                    progress(done, len(jobs))
    summaries = tuple(summarize(name, variants[name], walks[name], steps) for name in variants)
    return CompareResult(walks=walks, summaries=summaries, target_steps=steps, profile=gap.name)


def format_table(result: CompareResult) -> str:
    """The comparison table (one row per variant)."""
    header = (
        f"{'variant':<24}{'seeds':>6}{'steps med':>10}{'steps min':>10}{'fall rate':>10}"
        f"{'reached ' + str(result.target_steps):>12}{'roll RMS':>10}{'pitch RMS':>10}"
    )
    lines = [header, "-" * len(header)]
    for s in result.summaries:
        lines.append(
            f"{s.name:<24}{s.seeds:>6}{s.steps_median:>10.1f}{s.steps_min:>10d}{s.fall_rate:>10.0%}"
            f"{s.success_rate:>12.0%}{math.degrees(s.pelvis_roll_rms):>9.2f}°"
            f"{math.degrees(s.pelvis_pitch_rms):>9.2f}°"
        )
    return "\n".join(lines)


def _two_steps(log: dict[str, np.ndarray]) -> slice:
    """Ticks of a representative left + right step: the 2nd and 3rd steps of the walk (the
    first starts from the gait's initial state), or as much as there is of a shorter walk."""
    impacts = np.flatnonzero(log["impact"])
    if impacts.size >= 3:
        return slice(impacts[0], impacts[2])
    return slice(0, log["time"].size)


def write_compare_figures(result: CompareResult, out_dir: Path) -> list[Path]:
    """Write the comparison figures (see the module docstring); returns their paths."""
    from exostab.figures import pyplot, save_figure

    plt = pyplot()

    paths = []
    colours = {"without compensation": "tab:red", "with compensation": "tab:blue"}

    figure, axes = plt.subplots(
        2, len(result.walks), figsize=(5.5 * len(result.walks), 5.5), squeeze=False, sharey="row"
    )
    for column, (name, walks) in enumerate(result.walks.items()):
        log = walks[0].log
        if log is None:
            continue
        window = _two_steps(log)
        time = log["time"][window] - log["time"][window][0]
        for row, (index, label) in enumerate(((1, "pitch"), (0, "roll"))):
            axis = axes[row, column]
            axis.plot(time, np.degrees(log["desired_pelvis_rpy"][window, index]), "k--", label="desired")
            axis.plot(
                time,
                np.degrees(log["pelvis_rpy"][window, index]),
                color=colours.get(name, "tab:green"),
                label="actual",
            )
            axis.set_ylabel(f"pelvis {label} [deg]")
            axis.grid(alpha=0.3)
            if row == 0:
                axis.set_title(f"{name} (seed 0, {walks[0].steps_walked} steps)")
            if row == 1:
                axis.set_xlabel("time over a left + right step [s]")
            axis.legend(fontsize=8)
    figure.suptitle(f"Pelvis orientation tracking ({result.profile} profile)")
    paths.append(save_figure(figure, out_dir / "pelvis_tracking.png", dpi=130))

    figure, axes = plt.subplots(1, 2, figsize=(9, 4))
    for position, (name, walks) in enumerate(result.walks.items()):
        rolls = [math.degrees(r.impact_foot_roll) for w in walks for r in w.steps]
        pitches = [math.degrees(r.impact_foot_pitch) for w in walks for r in w.steps]
        for axis, values in zip(axes, (rolls, pitches), strict=True):
            if values:
                axis.boxplot([values], positions=[position], widths=0.5)
                jitter = np.random.default_rng(0).uniform(-0.15, 0.15, len(values))
                axis.scatter(position + jitter, values, s=6, alpha=0.4, color=colours.get(name, "tab:green"))
    for axis, label in zip(axes, ("roll", "pitch"), strict=True):
        axis.set_xticks(range(len(result.walks)), list(result.walks), fontsize=8)
        axis.set_ylabel(f"swing-foot {label} at impact [deg]")
        axis.axhline(0.0, color="0.5", lw=0.8)
        axis.grid(alpha=0.3)
    figure.suptitle("Swing-foot orientation at impact (all steps, all seeds)")
    paths.append(save_figure(figure, out_dir / "impact_foot_angles.png", dpi=130))

    figure, axis = plt.subplots(figsize=(7, 3.5))
    width = 0.8 / max(len(result.walks), 1)
    for position, (name, walks) in enumerate(result.walks.items()):
        seeds = np.arange(len(walks))
        axis.bar(
            seeds + position * width,
            [w.steps_walked for w in walks],
            width=width,
            label=name,
            color=colours.get(name, "tab:green"),
        )
    axis.axhline(result.target_steps, color="k", lw=0.8, ls="--", label=f"target {result.target_steps}")
    axis.set_xlabel("seed")
    axis.set_ylabel("steps walked")
    axis.legend(fontsize=8)
    axis.set_title(f"Steps walked per seed ({result.profile} profile)")
    paths.append(save_figure(figure, out_dir / "steps_walked.png", dpi=130))
    return paths
