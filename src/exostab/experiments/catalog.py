"""The paper's experiments as one catalogue: each entry runs one experiment into a directory and
returns an :class:`ExperimentOutcome` (metrics, figures, the paper's claim, our verdict).

``exostab experiment NAME`` runs one entry, ``exostab reproduce`` runs them all and writes the
report (:mod:`.report`). Each entry has a full and a ``quick`` size; the verdicts are computed
from the measured metrics by the rule stated next to each (never written by hand).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from exostab.atomic_io import write_text_atomic
from exostab.model.description import ExoDescription

MATCH, PARTIAL, NO_MATCH = "matches", "partly matches", "does not match"


@dataclass(frozen=True)
class ExperimentContext:
    """What every experiment gets: the model, its output directory, seed, size (quick or
    full), worker processes for the walking ones (None: all CPUs), a progress callback
    ``progress(fraction done in [0, 1])``, and ``hips``: the stabilization beyond the ankles
    (:data:`~exostab.control.hip_regulator.HIP_COMPONENTS` selection) that the compensated
    controller of the walking experiments also runs (None: off; lateral-push: its hip variant,
    default every hip component). The pose experiments (one leg or the rig) have no hips to
    switch and ignore it."""

    description: ExoDescription
    out_dir: Path
    seed: int = 0
    quick: bool = False
    workers: int | None = None
    progress: Callable[[float], None] | None = None
    hips: str | None = None
    controller: str | None = None
    overrides: tuple[tuple[str, Any], ...] = ()

    @property
    def compensated(self) -> str | tuple[str, str]:
        """The walking experiments' compensated variant: 'on', or ('on', hips) (also with hips
        off when a controller file sets gains: :func:`~exostab.experiments.walking.compare_walks`
        gives them to its variants with hips)."""
        if self.hips in (None, "off") and not self.overrides:
            return "on"
        return ("on", self.hips or "off")

    def report(self, fraction: float) -> None:
        if self.progress is not None:
            self.progress(min(max(fraction, 0.0), 1.0))


@dataclass(frozen=True)
class ExperimentOutcome:
    """name; paper: figure/section reference; claim: the paper's statement; result: ours in
    one sentence with numbers; verdict: :data:`MATCH`, :data:`PARTIAL` or :data:`NO_MATCH`;
    verdict_rule: how the verdict follows from the metrics; metrics: JSON-ready numbers;
    figures: PNG paths; lines: console table; command: the CLI command that reruns it;
    wall_time [s]."""

    name: str
    paper: str
    claim: str
    result: str
    verdict: str
    verdict_rule: str
    metrics: dict[str, Any]
    figures: tuple[str, ...]
    lines: tuple[str, ...] = ()
    command: str = ""
    wall_time: float = 0.0
    files: tuple[str, ...] = field(default_factory=tuple)

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "paper": self.paper,
            "claim": self.claim,
            "result": self.result,
            "verdict": self.verdict,
            "verdict_rule": self.verdict_rule,
            "metrics": self.metrics,
            "figures": list(self.figures),
            "files": list(self.files),
            "command": self.command,
            "wall_time": self.wall_time,
        }


def _deg(value: float) -> float:
    return math.degrees(value)


# --------------------------------------------------------------------------- impact angle


def impact_angle(context: ExperimentContext) -> ExperimentOutcome:
    """Sec. III-A, Fig. 5: COM velocity error from an impact-angle error."""
    from exostab.experiments.impact_angle import write_impact_angle_figure

    result = write_impact_angle_figure(context.description, context.out_dir, max_angle_deg=10.0)
    geometry = result.geometry
    gained, lost = result.velocity_at_plus_5deg, result.velocity_at_minus_5deg
    # Rule: the paper's point is that a few degrees of impact-angle error give a velocity error
    # of the order of the walking speed (≈ 0.1–0.3 m/s); ≥ 0.5 m/s at ±5° supports it.
    verdict = MATCH if min(abs(gained), abs(lost)) >= 0.5 else NO_MATCH
    return ExperimentOutcome(
        name="impact-angle",
        paper="Sec. III-A, Fig. 5",
        claim="even small deviations in the impact angle give a large deviation of the forward velocity",
        result=(
            f"COMx {geometry.com_x:.3f} m, COMz {geometry.com_z:.3f} m: ±5° at impact changes the COM "
            f"velocity by {gained:+.2f} / {lost:+.2f} m/s (the gait walks at ≈ 0.2 m/s)"
        ),
        verdict=verdict,
        verdict_rule="matches if |ΔV| ≥ 0.5 m/s at both +5° and −5°",
        metrics={
            "com_x": geometry.com_x,
            "com_z": geometry.com_z,
            "v_plus_5deg": gained,
            "v_minus_5deg": lost,
        },
        figures=(str(result.png),),
        files=(str(result.csv),),
        lines=(
            f"COMx = {geometry.com_x:.4f} m, COMz = {geometry.com_z:.4f} m",
            f"V(+5°) = {gained:+.3f} m/s, V(−5°) = {lost:+.3f} m/s (signed: + gained, − lost)",
        ),
        command="exostab experiment impact-angle",
    )


# --------------------------------------------------------------------------- hanging leg


def hanging_leg(context: ExperimentContext) -> ExperimentOutcome:
    """Sec. III-B, Fig. 7: swing foot kept flat from the shank IMU while the leg is moved."""
    from exostab.experiments.hanging_leg import run_hanging_leg, write_hanging_leg_figure

    duration = 4.0 if context.quick else 10.0
    runs = []
    for index, mode in enumerate(("ik", "joint")):
        runs.append(run_hanging_leg(context.description, mode, context.seed, duration))
        context.report((index + 1) / 2)
    figure = write_hanging_leg_figure(runs, context.out_dir)
    ik, joint = runs
    foot_ik = max(ik.foot.roll_max, ik.foot.pitch_max)
    foot_joint = max(joint.foot.roll_max, joint.foot.pitch_max)
    shank_range = min(ik.shank.roll_range, ik.shank.pitch_range)
    # Rule: the shank must sweep > 10° in roll and pitch (the disturbance), the IK foot stay
    # within 1°, and without IK the foot must follow the shank (> 3°).
    ok = shank_range > math.radians(10.0) and foot_ik < math.radians(1.0) and foot_joint > math.radians(3.0)
    lines = [f"{'ankle':<22}{'foot roll max':>15}{'foot pitch max':>16}{'shank roll/pitch range':>25}"]
    for run in runs:
        label = "swing-foot IK" if run.mode == "ik" else "held at zero (no IK)"
        lines.append(
            f"{label:<22}{_deg(run.foot.roll_max):>14.2f}°{_deg(run.foot.pitch_max):>15.2f}°"
            f"{_deg(run.shank.roll_range):>15.1f}° / {_deg(run.shank.pitch_range):.1f}°"
        )
    return ExperimentOutcome(
        name="hanging-leg",
        paper="Sec. III-B, Fig. 7",
        claim="with the leg moved by hand while hanging, the foot stays parallel to the ground",
        result=(
            f"shank swept ≥ {_deg(shank_range):.0f}° in roll and pitch; foot stayed within "
            f"{_deg(foot_ik):.2f}° with the IK vs {_deg(foot_joint):.1f}° without"
        ),
        verdict=MATCH if ok else NO_MATCH,
        verdict_rule="matches if the shank sweeps > 10° in roll and pitch, the foot stays < 1° with the IK "
        "and moves > 3° without",
        metrics={
            run.mode: {"foot": run.foot.__dict__, "shank": run.shank.__dict__, "ik_failures": run.ik_failures}
            for run in runs
        }
        | {"duration": duration, "seed": context.seed},
        figures=(str(figure),),
        lines=tuple(lines),
        command=f"exostab experiment hanging-leg --seed {context.seed}"
        + (" --quick" if context.quick else ""),
    )


# --------------------------------------------------------------------------- balance pose


_BALANCE_POSES: dict[str, Any] = {}


def _balance_pose(context: ExperimentContext):
    """The balance pose of the context's model, solved once per process (``balance-pose``,
    ``push`` and ``tilting-platform`` all start from it; it is deterministic)."""
    from exostab.experiments.balance_pose import solve_balance_pose

    key = context.description.content_hash()
    if key not in _BALANCE_POSES:
        _BALANCE_POSES[key] = solve_balance_pose(context.description)
    return _BALANCE_POSES[key]


def balance_pose(context: ExperimentContext) -> ExperimentOutcome:
    """Sec. III-B, Fig. 8: the minimum-torque one-leg balance pose."""
    from exostab.experiments.balance_pose import BalanceSettings, write_balance_pose_outputs

    pose = _balance_pose(context)
    paths = write_balance_pose_outputs(context.description, pose, context.out_dir)
    settings = BalanceSettings()
    cop_mm = pose.cop_in_sole * 1e3
    torque_max = float(abs(pose.torques).max())
    ok = pose.success and pose.swing_height >= settings.swing_clearance - 1e-6
    return ExperimentOutcome(
        name="balance-pose",
        paper="Sec. III-B, Fig. 8",
        claim="an optimisation finds the pose with the right foot flat, the left foot above the ground and "
        "the COM over the stance foot, minimising the holding torques",
        result=(
            f"IPOPT {pose.status} in {pose.iterations} iterations; "
            f"COP ({cop_mm[0]:+.1f}, {cop_mm[1]:+.1f}) mm "
            f"in the sole frame, swing sole {pose.swing_height * 1e3:.0f} mm up, largest torque "
            f"{torque_max:.0f} N·m"
        ),
        verdict=MATCH if ok else NO_MATCH,
        verdict_rule="matches if IPOPT converges with every constraint met (swing clearance included)",
        metrics={
            "status": pose.status,
            "iterations": pose.iterations,
            "cop_in_sole": pose.cop_in_sole.tolist(),
            "com_in_sole": pose.com_in_sole.tolist(),
            "swing_height": pose.swing_height,
            "torques": pose.torques.tolist(),
        },
        figures=tuple(p for p in paths.values() if p.endswith(".png")),
        files=tuple(p for p in paths.values() if not p.endswith(".png")),
        lines=tuple(
            f"{name:<26}{angle:>+8.3f} rad{torque:>+9.1f} N·m"
            for name, angle, torque in zip(
                context.description.joint_names, pose.x[6:], pose.torques, strict=True
            )
        ),
        command="exostab experiment balance-pose",
    )


# --------------------------------------------------------------------------- push test


def push(context: ExperimentContext) -> ExperimentOutcome:
    """Sec. III-B, Fig. 9: pushes on the one-leg pose with and without the COP filter."""
    from exostab.experiments.push_recovery import run_push_test, summarize_trials, write_push_figures

    pose = _balance_pose(context)
    count = 3 if context.quick else 10
    result = run_push_test(
        context.description,
        pose,
        context.seed,
        count,
        progress=lambda done, total: context.report(done / total),
    )
    paths = write_push_figures(result, context.out_dir)
    lines = [
        f"{'stance ankle':<14}{'direction':<11}{'pushes':>7}{'lift-off':>10}{'fell':>7}{'lift if stood':>15}"
        f"{'largest impulse, foot flat':>28}{'smallest impulse, lift-off':>28}"
    ]
    for s in result.summaries:
        smallest = (
            "none lifted"
            if math.isnan(s.smallest_impulse_with_lift_off)
            else f"{s.smallest_impulse_with_lift_off:.1f} N·s"
        )
        lines.append(
            f"{s.mode:<14}{s.direction:<11}{s.pushes:>7}{s.lift_off_fraction:>10.0%}{s.fall_fraction:>7.0%}"
            f"{s.lift_off_when_standing:>15.0%}"
            f"{s.largest_impulse_without_lift_off:>24.1f} N·s{smallest:>28}"
        )

    # Both directions pooled, per mode.
    pooled = {p.mode: p for p in summarize_trials([replace(t, direction="both") for t in result.trials])}
    lift_pd, lift_filter = pooled["pd"].lift_off_when_standing, pooled["cop_filter"].lift_off_when_standing
    fall_pd, fall_filter = pooled["pd"].fall_fraction, pooled["cop_filter"].fall_fraction
    flat_pd = pooled["pd"].largest_impulse_without_lift_off
    flat_filter = pooled["cop_filter"].largest_impulse_without_lift_off
    # Rule: the paper shows the filter keeps the foot flat under (survivable) pushes that lift it
    # without. Compared over the pushes each mode survived (a falling robot rolls its foot
    # whatever the ankle does). Match: fewer lift-offs with the filter and no more falls;
    # partial: fewer lift-offs but more falls (the foot stays flat while the robot topples over
    # it); else no match.
    fewer_lifts = not math.isnan(lift_filter) and (math.isnan(lift_pd) or lift_filter < lift_pd)
    if fewer_lifts and fall_filter <= fall_pd:
        verdict = MATCH
    elif fewer_lifts:
        verdict = PARTIAL
    else:
        verdict = NO_MATCH
    return ExperimentOutcome(
        name="push",
        paper="Sec. III-B, Fig. 9",
        claim="pushed on the pelvis, the stance foot lifts off without the COP filter and stays flat with it",
        result=(
            f"{2 * count} seeded pushes per mode (50–350 N, 0.15–0.3 s): "
            f"of the pushes the robot stood, the foot lifted in {lift_pd:.0%} without the filter "
            f"vs {lift_filter:.0%} with it; but the robot fell in {fall_pd:.0%} vs {fall_filter:.0%}; "
            f"largest impulse with the foot flat {flat_pd:.1f} vs {flat_filter:.1f} N·s"
        ),
        verdict=verdict,
        verdict_rule="over the pushes each mode survived: matches if the filter lifts the foot in fewer and "
        "topples no more; partly if it lifts fewer but topples more",
        metrics={
            "summaries": [s.__dict__ for s in result.summaries],
            "trials": [
                {
                    "mode": t.mode,
                    "direction": t.direction,
                    "peak_force": t.push.peak_force,
                    "duration": t.push.duration,
                    "impulse": t.push.impulse,
                    "lifted": t.lift_off.lifted,
                    "edge": t.lift_off.edge,
                    "fell": t.fell,
                }
                for t in result.trials
            ],
            "seed": context.seed,
        },
        figures=(paths["example"], paths["outcomes"]),
        lines=tuple(lines),
        command=f"exostab experiment push --seed {context.seed}" + (" --quick" if context.quick else ""),
    )


# --------------------------------------------------------------------------- tilting platform


def tilting_platform(context: ExperimentContext) -> ExperimentOutcome:
    """Sec. III-B, Fig. 10-11: the pelvis loop keeps the pelvis level on a tilting platform."""
    from exostab.experiments.tilting_platform import (
        PlatformProfile,
        run_tilting_platform,
        write_tilting_figure,
    )

    pose = _balance_pose(context)
    profile = PlatformProfile(amplitude=math.radians(5.0), period=4.0, cycles=1 if context.quick else 2)
    runs = run_tilting_platform(
        context.description, pose, profile, progress=lambda d, t: context.report(d / t)
    )
    figure = write_tilting_figure(runs, profile, context.out_dir)
    loop, joint = runs["pelvis_loop"], runs["joint"]
    lines = [
        f"{'stance ankle':<14}{'pelvis Δ/amplitude':>20}{'RMS ratio':>11}"
        f"{'foot − platform max':>21}{'fell':>6}"
    ]
    for mode, tilt in runs.items():
        m = tilt.metrics
        lines.append(
            f"{mode:<14}{m.pelvis_ratio:>20.2f}{m.pelvis_rms_ratio:>11.2f}"
            f"{_deg(m.foot_to_platform_max):>20.2f}°{'yes' if tilt.run.fell else 'no':>6}"
        )
    # Rule: with the loop the pelvis must stay within 30 % of the platform amplitude, upright
    # for the whole motion, while the foot follows the platform (≤ 1°).
    ok = (
        not loop.run.fell
        and loop.metrics.pelvis_ratio < 0.3
        and loop.metrics.foot_to_platform_max < math.radians(1.0)
    )
    return ExperimentOutcome(
        name="tilting-platform",
        paper="Sec. III-B, Fig. 10-11",
        claim="on a pivoting platform the pelvis pitch stays fairly constant while the foot pitch changes "
        "drastically",
        result=(
            f"platform ±{_deg(profile.amplitude):.0f}° over {profile.period:.0f} s periods: pelvis deviation "
            f"{loop.metrics.pelvis_ratio:.2f} × the amplitude with the pelvis loop, foot within "
            f"{_deg(loop.metrics.foot_to_platform_max):.2f}° of the platform; without the loop "
            + (
                f"the robot turned with the platform and fell at {joint.run.fall_time:.1f} s"
                if joint.run.fell
                else f"the pelvis deviated {joint.metrics.pelvis_ratio:.2f} × the amplitude"
            )
        ),
        verdict=MATCH if ok else NO_MATCH,
        verdict_rule="matches if with the loop the pelvis deviates < 0.3 × the platform amplitude, the robot "
        "stays up and the foot follows the platform within 1°",
        metrics={
            mode: {
                **(tilt.metrics.__dict__ if tilt.metrics else {}),
                "fell": tilt.run.fell,
                "fall_time": tilt.run.fall_time,
            }
            for mode, tilt in runs.items()
        }
        | {"amplitude": profile.amplitude, "period": profile.period, "cycles": profile.cycles},
        figures=(figure,),
        lines=tuple(lines),
        command="exostab experiment tilting-platform" + (" --quick" if context.quick else ""),
    )


# --------------------------------------------------------------------------- walking


def _compare(context: ExperimentContext, profile: str, seeds: int, steps: int):
    from exostab.experiments.walking import compare_walks, write_compare_figures
    from exostab.gait.gait_file import load_gait
    from exostab.gait.library import EXPERIMENT_GAIT, shipped_gait_path
    from exostab.sim.reality_gap import load_reality_gap

    gait = load_gait(shipped_gait_path(EXPERIMENT_GAIT), context.description.joint_names)
    result = compare_walks(
        context.description,
        gait,
        load_reality_gap(profile),
        seeds,
        steps,
        context.workers,
        variants={"without compensation": "off", "with compensation": context.compensated},
        progress=lambda done, total: context.report(done / total),
        overrides=dict(context.overrides),
    )
    figures = write_compare_figures(result, context.out_dir)
    return result, figures


def _walk_metrics(result) -> dict[str, Any]:
    return {
        "profile": result.profile,
        "target_steps": result.target_steps,
        "variants": [s.__dict__ for s in result.summaries],
        "steps_walked": {name: [w.steps_walked for w in walks] for name, walks in result.walks.items()},
        "fall_reasons": {name: [w.fall_reason for w in walks] for name, walks in result.walks.items()},
    }


def _hips_flag(context: ExperimentContext) -> str:
    flag = "" if context.hips in (None, "off") else f" --hips {context.hips}"
    return flag + (f" --controller {context.controller}" if context.controller else "")


WALKING_PROFILE = "terrain"
"""The simulated scenario of the walking experiment (Fig. 13). With faithful contact the ideal
simulator lets joint PD walk on (40 of 40 steps); of the documented imperfections tried one at a
time (``exostab experiment imperfections``), mm-scale terrain is the one that makes it fall
within a few steps, so the paper's simulation comparison is run on it."""


def walking(context: ExperimentContext) -> ExperimentOutcome:
    """Sec. IV, Fig. 13: simulated walking with vs without compensation, on mm-scale terrain."""
    from exostab.experiments.walking import format_table

    seeds, steps = (2, 12) if context.quick else (10, 30)
    result, figures = _compare(context, WALKING_PROFILE, seeds, steps)
    off, on = result.summaries
    # Rule: the paper's simulation fell after 4 steps without and walked > 26 with. Match: the
    # uncompensated median falls within 8 steps and every compensated walk reaches the target
    # (≥ 27 steps in the full run); partial: compensation walks clearly further (2× the median).
    if off.steps_median <= 8 and off.fall_rate == 1.0 and on.success_rate == 1.0 and steps >= 27:
        verdict = MATCH
    elif on.steps_median >= 2 * max(off.steps_median, 1):
        verdict = PARTIAL
    else:
        verdict = NO_MATCH
    return ExperimentOutcome(
        name="walking",
        paper="Sec. IV, Fig. 13",
        claim="in simulation the gait falls after 4 steps without ankle compensation and walks more than 26 "
        "steps with it, with near perfect pelvis pitch and roll tracking",
        result=(
            f"'{WALKING_PROFILE}' scenario (ideal simulator on mm-scale tiles; on a flat floor joint PD "
            f"does not fall), {seeds} seeds × {steps} steps: "
            f"without compensation median {off.steps_median:.0f} "
            f"steps ({off.fall_rate:.0%} fell); with it median {on.steps_median:.0f}, {on.success_rate:.0%} "
            f"reached {steps}; pelvis RMS roll/pitch "
            f"{_deg(on.pelvis_roll_rms):.2f}°/{_deg(on.pelvis_pitch_rms):.2f}°"
        ),
        verdict=verdict,
        verdict_rule="matches if (full run) every uncompensated walk falls, with a median within 8 steps, "
        "and every compensated walk reaches ≥ 27; partly if compensation doubles the median",
        metrics=_walk_metrics(result),
        figures=tuple(str(f) for f in figures),
        lines=tuple(format_table(result).splitlines()),
        command="exostab experiment walking" + (" --quick" if context.quick else "") + _hips_flag(context),
    )


def hardware_comparison(context: ExperimentContext) -> ExperimentOutcome:
    """Sec. IV, Fig. 15: walking with the simulated reality gap (the hardware stand-in)."""
    from exostab.experiments.walking import format_table

    seeds, steps = (4, 10) if context.quick else (20, 30)
    result, figures = _compare(context, "hardware", seeds, steps)
    off, on = result.summaries
    compensated = result.walks["with compensation"]
    falls = [w.fall_reason for w in compensated if w.fell]
    frontal = sum("frontal" in reason for reason in falls)
    # Rule: the paper saw better sagittal (pitch) tracking with the controller but no frontal
    # stabilisation (an operator corrected the frontal plane). Match: pitch RMS lower with
    # compensation and at least half of the compensated walks' falls frontal; partial: the pitch
    # improves but there are no compensated falls to show the frontal weakness, or they are not
    # mostly frontal.
    pitch_better = on.pelvis_pitch_rms < off.pelvis_pitch_rms
    if pitch_better and falls and frontal >= len(falls) / 2:
        verdict = MATCH
    elif pitch_better:
        verdict = PARTIAL
    else:
        verdict = NO_MATCH
    return ExperimentOutcome(
        name="hardware-comparison",
        paper="Sec. IV, Fig. 15",
        claim="on hardware the controller improves pelvis pitch tracking (sagittal plane) but does not "
        "stabilise the frontal plane: the operator had to correct it",
        result=(
            f"hardware profile, {seeds} seeds × {steps} steps: "
            f"pelvis pitch RMS {_deg(on.pelvis_pitch_rms):.2f}° "
            f"with vs {_deg(off.pelvis_pitch_rms):.2f}° without; median steps {on.steps_median:.0f} vs "
            f"{off.steps_median:.0f}; {len(falls)} of {len(compensated)} compensated walks fell, "
            f"{frontal} of them in the frontal plane"
        ),
        verdict=verdict,
        verdict_rule="matches if pitch RMS is lower with compensation and the compensated walks fall, at "
        "least half of them in the frontal plane; partly if only the pitch improves",
        metrics=_walk_metrics(result) | {"compensated_falls": len(falls), "frontal_falls": frontal},
        figures=tuple(str(f) for f in figures),
        lines=tuple(format_table(result).splitlines()),
        command="exostab experiment hardware-comparison"
        + (" --quick" if context.quick else "")
        + _hips_flag(context),
    )


# --------------------------------------------------------------------------- beyond the defaults


def _scenario_outcome(context: ExperimentContext, scenarios, seeds: int, steps: int, title: str, stem: str):
    from exostab.experiments.scenarios import ScenarioReport, run_scenarios, write_scenario_figure

    results = run_scenarios(
        scenarios,
        seeds,
        steps,
        context.workers,
        progress=lambda done, total: context.report(done / total),
        hips=context.hips or "off",
        overrides=context.overrides,
    )
    figure = write_scenario_figure(results, steps, context.out_dir / f"{stem}.png", title)
    report = ScenarioReport(results, steps, seeds, [figure])
    write_text_atomic(context.out_dir / f"{stem}.json", json.dumps(report.summary(), indent=1) + "\n")
    return report


def imperfections(context: ExperimentContext) -> ExperimentOutcome:
    """Sec. IV: which documented imperfection makes plain joint PD fall, with faithful contact."""
    from exostab.experiments.scenarios import format_scenario_table, imperfection_scenarios

    seeds, steps = (2, 6) if context.quick else (10, 20)
    report = _scenario_outcome(
        context,
        imperfection_scenarios(),
        seeds,
        steps,
        "Imperfections: joint PD vs ankle compensation",
        "imperfections",
    )
    ran = [r for r in report.results if not r.error]
    pd_fails = [r for r in ran if sum(off < steps for off in r.steps_off) > seeds / 2]
    helps = [r for r in ran if r.on_at_least_off == seeds]
    # Rule: the paper's simulation fell after 4 steps with joint PD and walked > 26 with the
    # controller. Match if some single imperfection makes most PD walks fall within 8 steps
    # (median) while every compensated walk reaches the target; partly if compensation walks at
    # least as far on every seed of every scenario; otherwise it does not match.
    paper_like = [
        r
        for r in ran
        if float(np.median(r.steps_off)) <= 8 and min(r.steps_on) >= steps and r.scenario.group == "single"
    ]
    if paper_like:
        verdict = MATCH
    elif len(helps) == len(ran):
        verdict = PARTIAL
    else:
        verdict = NO_MATCH
    cases = "; ".join(
        f"{r.scenario.name}: PD median {np.median(r.steps_off):.0f}, ankle {np.median(r.steps_on):.0f}"
        for r in ran
    )
    return ExperimentOutcome(
        name="imperfections",
        paper="Sec. IV (simulation results)",
        claim="the simulated trajectory with no ankle compensation fell after only 4 steps; with the ankle "
        "controller it walked more than 26 steps",
        result=(
            f"{seeds} seeds × {steps} steps, faithful contact; joint PD falls in most seeds in "
            f"{len(pd_fails)} of {len(ran)} scenarios; compensation walks at least as far on every seed in "
            f"{len(helps)} of {len(ran)}. {cases}"
        ),
        verdict=verdict,
        verdict_rule="matches if one single imperfection gives a PD median ≤ 8 steps while every "
        "compensated walk reaches the target; partly if compensation is never worse on any seed; "
        "otherwise does not match",
        metrics=report.summary(),
        figures=tuple(str(f) for f in report.files),
        files=(str(context.out_dir / "imperfections.json"),),
        lines=tuple(format_scenario_table(report.results, steps).splitlines()),
        command="exostab experiment imperfections"
        + (" --quick" if context.quick else "")
        + _hips_flag(context),
    )


def held_out(context: ExperimentContext) -> ExperimentOutcome:
    """Beyond the paper: the controller on gaits (and users) it was not tuned on."""
    from exostab.experiments.scenarios import format_scenario_table, held_out_scenarios

    seeds, steps = (2, 6) if context.quick else (10, 15)
    gait_dir = Path("results/gaits")
    report = _scenario_outcome(
        context, held_out_scenarios(gait_dir), seeds, steps, "Held-out gaits and users", "held_out"
    )
    ran = [r for r in report.results if not r.error]
    never_worse = [r for r in ran if r.on_at_least_off == seeds]
    # Rule (issue 10): for every (gait, profile) pair, on every seed, compensation walks at least
    # as many steps as joint PD. Partly: on at least 80 % of the seeds over all pairs.
    total = sum(len(r.steps_off) for r in ran)
    at_least = sum(r.on_at_least_off for r in ran)
    if ran and len(never_worse) == len(ran):
        verdict = MATCH
    elif total and at_least >= 0.8 * total:
        verdict = PARTIAL
    else:
        verdict = NO_MATCH
    missing = [r.scenario.name for r in report.results if r.error]
    return ExperimentOutcome(
        name="held-out",
        paper="beyond the paper (issue 10)",
        claim="a controller helps gaits it was not tuned on: steps with compensation ≥ steps without, on "
        "every seed of every (gait, profile) pair",
        result=(
            f"{seeds} seeds × {steps} steps: compensation walked at least as far on {at_least} of {total} "
            f"seeds; on every seed in {len(never_worse)} of {len(ran)} pairs"
            + (
                f"; not run (gait missing: python benchmarks/build_gaits.py): {len(missing)}"
                if missing
                else ""
            )
        ),
        verdict=verdict,
        verdict_rule="matches if on ≥ off on every seed of every pair; partly if on ≥ off on ≥ 80 % of "
        "all seeds",
        metrics=report.summary(),
        figures=tuple(str(f) for f in report.files),
        files=(str(context.out_dir / "held_out.json"),),
        lines=tuple(format_scenario_table(report.results, steps).splitlines()),
        command="exostab experiment held-out" + (" --quick" if context.quick else "") + _hips_flag(context),
    )


def lateral_push(context: ExperimentContext) -> ExperimentOutcome:
    """Issue 11: pushes during walking, ankle-only vs ankle + hips (default: the hip regulator
    and the foot placement, what the experiment is about; ``--hips`` narrows it)."""
    from exostab.experiments.lateral_push import (
        ALL_HIPS,
        half_fall_intervals,
        half_fall_logistic,
        run_push_trials,
        summarize_trials,
        write_push_figure,
    )

    count, steps = (2, 6) if context.quick else (12, 10)
    hips = context.hips if context.hips not in (None, "off") else ALL_HIPS
    trials = run_push_trials(
        count,
        steps=steps,
        seed=context.seed,
        workers=context.workers,
        progress=lambda done, total: context.report(done / total),
        hips=hips,
        overrides=context.overrides,
    )
    rows = summarize_trials(trials)
    figure = write_push_figure(trials, context.out_dir / "push_survival.png")
    half = {(r["direction"], r["variant"]): r["half_fall_impulse"] for r in rows}
    directions = sorted({r["direction"] for r in rows})

    def ratio(ankle: float, hips: float) -> float:
        if math.isinf(ankle):
            return 1.0 if math.isinf(hips) else 0.0
        return math.inf if math.isinf(hips) else hips / ankle

    ratios = {d: ratio(half[(d, "ankle only")], half[(d, "ankle + hips")]) for d in directions}
    # The logistic fit's 50 % point and the paired bootstrap interval of its ratio: a threshold
    # over a dozen pushes moves by several N·s when one push is swapped for another.
    logistic, logistic_interval = {}, {}
    for direction in directions:
        groups = {
            variant: [t for t in trials if t.direction == direction and t.variant == variant]
            for variant in ("ankle only", "ankle + hips")
        }
        logistic[direction] = ratio(
            half_fall_logistic(groups["ankle only"]), half_fall_logistic(groups["ankle + hips"])
        )
        interval = half_fall_intervals(groups, "ankle only", estimator=half_fall_logistic)["ankle + hips"]
        logistic_interval[direction] = interval.ratio
    # Rule (issue 11's target): the half-fall impulse with the hips at least twice the ankle-only
    # one in every direction; partly if it is at least as large in every direction.
    if all(r >= 2.0 for r in ratios.values()):
        verdict = MATCH
    elif all(r >= 1.0 for r in ratios.values()):
        verdict = PARTIAL
    else:
        verdict = NO_MATCH
    lines = [f"{'direction':<10}{'variant':<14}{'trials':>7}{'survival':>10}{'half-fall impulse':>19}"]
    for r in rows:
        lines.append(
            f"{r['direction']:<10}{r['variant']:<14}{r['trials']:>7}{r['survival']:>10.0%}"
            f"{r['half_fall_impulse']:>15.1f} N·s"
        )
    return ExperimentOutcome(
        name="lateral-push",
        paper="beyond the paper (issue 11)",
        claim="closing the loop on the pelvis through the hips makes the walk survive at least twice the "
        "push impulse of the ankle controller alone, laterally and sagittally",
        result=(
            f"{count} pushes per direction (0–300 N, 0.2 s, at 2–6 s), {steps} steps, ideal profile: "
            "half-fall impulse with hips / ankle-only: "
            + ", ".join(f"{d} {ratios[d]:.2f}×" for d in directions)
            + "; logistic 50 % point, with hips / ankle-only (95 % interval over the pushes): "
            + ", ".join(
                f"{d} {logistic[d]:.2f}× ({logistic_interval[d][0]:.2f}–{logistic_interval[d][1]:.2f})"
                for d in directions
            )
        ),
        verdict=verdict,
        verdict_rule="matches if the hips double the half-fall impulse in every direction; partly if they "
        "never lower it",
        metrics={
            "rows": rows,
            "ratios": ratios,
            "logistic_ratios": logistic,
            "logistic_ratio_intervals": {d: list(v) for d, v in logistic_interval.items()},
        },
        figures=(str(figure),),
        lines=tuple(lines),
        command="exostab experiment lateral-push"
        + (" --quick" if context.quick else "")
        + f" --hips {hips}"
        + (f" --controller {context.controller}" if context.controller else ""),
    )


@dataclass(frozen=True)
class Experiment:
    """A catalogue entry: name, title, the function, and its rough full/quick duration [s] on
    one core (for the progress bar's weights)."""

    name: str
    title: str
    run: Callable[[ExperimentContext], ExperimentOutcome]
    cost: float
    quick_cost: float
    in_reproduce: bool = True


EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in (
        Experiment("impact-angle", "COM velocity vs impact angle (Fig. 5)", impact_angle, 2, 2),
        Experiment("hanging-leg", "swing foot kept flat while hanging (Fig. 7)", hanging_leg, 12, 5),
        Experiment("balance-pose", "static one-leg balance pose (Fig. 8)", balance_pose, 5, 5),
        Experiment("push", "pushes with vs without the COP filter (Fig. 9)", push, 25, 8),
        Experiment(
            "tilting-platform", "pelvis loop on a tilting platform (Fig. 10-11)", tilting_platform, 6, 4
        ),
        Experiment("walking", "walking with vs without compensation, ideal (Fig. 13)", walking, 60, 10),
        Experiment(
            "hardware-comparison", "walking under the reality gap (Fig. 15)", hardware_comparison, 150, 15
        ),
        Experiment(
            "imperfections", "which imperfection makes joint PD fall (Sec. IV)", imperfections, 400, 20
        ),
        Experiment(
            "held-out",
            "the controller on gaits and users it was not tuned on (beyond the paper)",
            held_out,
            1500,
            60,
            in_reproduce=False,
        ),
        Experiment(
            "lateral-push",
            "pushes while walking, ankle-only vs ankle + hips (issue 11)",
            lateral_push,
            600,
            30,
            in_reproduce=False,
        ),
    )
}
"""Every experiment, in the paper's order."""


def run_experiment(name: str, context: ExperimentContext) -> ExperimentOutcome:
    """Run catalogue entry ``name`` into ``context.out_dir``; the outcome carries its wall time."""
    from exostab.errors import ConfigError

    if name not in EXPERIMENTS:
        raise ConfigError(f"experiment: unknown name {name!r} (expected one of {', '.join(EXPERIMENTS)})")
    start = time.perf_counter()
    outcome = EXPERIMENTS[name].run(context)
    context.report(1.0)
    return replace(outcome, wall_time=time.perf_counter() - start)
