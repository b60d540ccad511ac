"""Walking scenarios with and without ankle compensation: held-out gaits and imperfections.

A :class:`Scenario` names everything that is walked: the gait file, the model the gait and the
controller were made for, the body that is simulated (``plant``: another user, or the same),
the reality-gap profile, and the impact logic (event-based, the paper's, or time-based phase
switching). :func:`run_scenarios` walks each scenario with plain joint PD (``off``) and with the
ankle controller (``on``) on the same seeds, in parallel processes, and
:class:`ScenarioResult` compares them per seed.

Two sets are defined here:

- :func:`held_out_scenarios`: the gaits the controller was not tuned on (the controller's only
  tuned gain was tuned on the shipped default gait; it is now derived, see
  :class:`~exostab.control.controller.ControllerConfig`) in the ``ideal`` and ``hardware``
  profiles, and gaits walked by another user than they were made for;
- :func:`imperfection_scenarios`: the documented imperfections that could make plain PD fail
  with faithful contact, one at a time, then combined (paper Sec. IV: a gait made for the model,
  walked by the manikin; mm-scale terrain; sensing delay; time-based phase switching; joint
  flexibility).

``exostab experiment held-out`` and ``exostab experiment imperfections`` run them (table, figure,
JSON). Nothing here is tuned to match the paper: the verdicts state what was measured.
"""

from __future__ import annotations

import concurrent.futures
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from exostab.control.controller import ControllerConfig
from exostab.control.impact_detector import ImpactDetectorConfig
from exostab.errors import ConfigError
from exostab.figures import pyplot, save_figure
from exostab.gait.library import EXPERIMENT_GAIT
from exostab.sim.reality_gap import FIXED_ONE_TICK_DELAY, RealityGap, ideal_with, load_reality_gap, sample_gap

HELD_OUT_GAITS = ("two_domain", "long_step", "short_step", "slow", "fast", "narrow", "frost_like", "patient")
"""Gaits built by ``python benchmarks/build_gaits.py`` into ``results/gaits/<name>.json``."""
PATIENT_MODEL = "patient"
"""The de Leva manikin model (65.8 kg = the paper's 145 lb, 1.75 m)."""
TIME_BASED_SWITCHING = ImpactDetectorConfig(threshold=math.inf, min_phase=1.0, max_phase=1.0)
"""Legs swap at τ = 1 whatever the load cells say (the gait commanded as a function of time)."""


@dataclass(frozen=True)
class Scenario:
    """One walking situation.

    gait: gait file path or a shipped gait's name (default :data:`EXPERIMENT_GAIT`);
    model: the model the gait and the controller are for;
    plant: the simulated model (None: ``model``); profile: reality gap (built-in name, TOML
    path or a :class:`~exostab.sim.reality_gap.RealityGap`); time_switching: legs swap at τ = 1
    (no load-cell impact detection), for both variants; group: the table section.
    """

    name: str
    gait: str = EXPERIMENT_GAIT
    model: str = "atalante_loaded"
    plant: str | None = None
    profile: str | RealityGap = "ideal"
    time_switching: bool = False
    group: str = ""


@dataclass(frozen=True)
class ScenarioResult:
    """Steps walked per seed without (``off``) and with (``on``) compensation, fall reasons,
    median pelvis roll/pitch RMS [rad]; or ``error`` when the scenario could not run (e.g. a
    gait that was not built, or one whose COP the controller cannot filter)."""

    scenario: Scenario
    seeds: tuple[int, ...]
    steps_off: tuple[int, ...] = ()
    steps_on: tuple[int, ...] = ()
    falls_off: tuple[str, ...] = ()
    falls_on: tuple[str, ...] = ()
    roll_rms_off: float = math.nan
    roll_rms_on: float = math.nan
    pitch_rms_off: float = math.nan
    pitch_rms_on: float = math.nan
    error: str = ""

    @property
    def on_at_least_off(self) -> int:
        """Seeds on which compensation walked at least as far as plain PD."""
        return int(sum(on >= off for on, off in zip(self.steps_on, self.steps_off, strict=True)))

    def summary(self) -> dict:
        """JSON-ready."""
        row = {
            "name": self.scenario.name,
            "group": self.scenario.group,
            "gait": self.scenario.gait,
            "model": self.scenario.model,
            "plant": self.scenario.plant or self.scenario.model,
            "profile": _profile_name(self.scenario.profile),
            "time_switching": self.scenario.time_switching,
            "seeds": list(self.seeds),
            "error": self.error,
        }
        if not self.error:
            row.update(
                steps_off=list(self.steps_off),
                steps_on=list(self.steps_on),
                median_off=float(np.median(self.steps_off)),
                median_on=float(np.median(self.steps_on)),
                on_at_least_off=self.on_at_least_off,
                falls_off=list(self.falls_off),
                falls_on=list(self.falls_on),
                roll_rms_deg_off=math.degrees(self.roll_rms_off),
                roll_rms_deg_on=math.degrees(self.roll_rms_on),
                pitch_rms_deg_off=math.degrees(self.pitch_rms_off),
                pitch_rms_deg_on=math.degrees(self.pitch_rms_on),
            )
        return row


def held_out_scenarios(gait_dir: Path, profiles: Sequence[str] = ("ideal", "hardware")) -> list[Scenario]:
    """The gait the controller was tuned on (``paper``), the comfort default and every held-out
    gait in ``gait_dir`` under ``profiles``, then the cross-user pairs (the paper gait walked by
    the patient, and the patient's gait walked by the loaded model)."""
    scenarios = []
    for profile in profiles:
        scenarios.append(Scenario(f"paper (tuned on) / {profile}", profile=profile, group=profile))
        # The comfort default gait (issue 14) is held out too: the controller predates it.
        scenarios.append(
            Scenario(f"comfort default / {profile}", gait="default", profile=profile, group=profile)
        )
        for name in HELD_OUT_GAITS:
            model = PATIENT_MODEL if name == "patient" else "atalante_loaded"
            path = str(gait_dir / f"{name}.json")
            scenarios.append(
                Scenario(f"{name} / {profile}", gait=path, model=model, profile=profile, group=profile)
            )
        scenarios.append(
            Scenario(
                f"paper gait on patient / {profile}", plant=PATIENT_MODEL, profile=profile, group="other user"
            )
        )
        scenarios.append(
            Scenario(
                f"patient gait on loaded / {profile}",
                gait=str(gait_dir / "patient.json"),
                model=PATIENT_MODEL,
                plant="atalante_loaded",
                profile=profile,
                group="other user",
            )
        )
    return scenarios


def _profile_name(profile: str | RealityGap) -> str:
    return profile.name if isinstance(profile, RealityGap) else str(profile)


def imperfection_scenarios() -> list[Scenario]:
    """The candidate imperfections one at a time on the default gait, then combined."""
    delay = ideal_with("delay_1tick", "ideal + a fixed 1 ms command delay", delay=FIXED_ONE_TICK_DELAY)
    flexibility = ideal_with(
        "flexibility", "ideal + the hardware profile's joint flexibility", flexibility={}
    )
    return [
        Scenario("none (ideal)", group="single"),
        Scenario(
            "other user (gait for the model, walked by the manikin)", plant=PATIENT_MODEL, group="single"
        ),
        Scenario("mm-scale terrain", profile="terrain", group="single"),
        Scenario("sensing delay (1 ms)", profile=delay, group="single"),
        Scenario("time-based phase switching", time_switching=True, group="single"),
        Scenario("joint flexibility", profile=flexibility, group="single"),
        Scenario(
            "combined: the paper's situation (user, terrain, delay, flexibility)",
            plant=PATIENT_MODEL,
            profile="imperfections",
            group="combined",
        ),
        Scenario(
            "combined + time-based switching",
            plant=PATIENT_MODEL,
            profile="imperfections",
            time_switching=True,
            group="combined",
        ),
    ]


# --------------------------------------------------------------------------- running

_LOADED: dict[tuple[str, str], object] = {}


def _model(name: str):
    from exostab.model.description import load_description
    from exostab.model.patient import Patient, patient_description

    return patient_description(Patient()) if name == PATIENT_MODEL else load_description(name)


def _load(scenario: Scenario):
    from exostab.gait.gait_file import load_gait
    from exostab.gait.library import gait_path

    key = (scenario.gait, scenario.model, scenario.plant or "", _profile_name(scenario.profile))
    if key not in _LOADED:
        description = _model(scenario.model)
        plant = _model(scenario.plant) if scenario.plant else None
        path = gait_path(scenario.gait)
        if not path.is_file():
            raise ConfigError(f"gait: {path} does not exist (build it: python benchmarks/build_gaits.py)")
        gait = load_gait(path, description.joint_names)
        gap = (
            scenario.profile
            if isinstance(scenario.profile, RealityGap)
            else load_reality_gap(scenario.profile)
        )
        _LOADED[key] = (description, plant, gait, gap)
    return _LOADED[key]


def _walk(arguments: tuple[Scenario, str, int, int, str]) -> tuple[int, bool, str, float, float]:
    from exostab.sim.walker import WalkSettings, simulate_walk

    scenario, components, seed, steps, hips, gains = arguments
    description, plant, gait, gap = _load(scenario)
    overrides = dict(gains) | ({"impact": TIME_BASED_SWITCHING} if scenario.time_switching else {})
    config = ControllerConfig.from_components(components, hips=hips, **overrides)
    result = simulate_walk(
        description, gait, config, sample_gap(gap, seed), WalkSettings(steps=steps), plant=plant
    )
    return (
        result.steps_walked,
        result.fell,
        result.fall_reason,
        result.pelvis_roll_rms,
        result.pelvis_pitch_rms,
    )


def _fall_kind(reason: str) -> str:
    return reason.split(" (", 1)[0] if reason else ""


def run_scenarios(
    scenarios: Sequence[Scenario],
    seeds: int,
    steps: int,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    hips: str = "off",
    overrides: Sequence[tuple[str, Any]] = (),
) -> list[ScenarioResult]:
    """Walk every scenario off and on, seeds 0 … seeds−1, up to ``steps`` steps each; ``hips``:
    the hip components the compensated (``on``) controller also runs, ``overrides``: its gains
    of :class:`ControllerConfig` as (field, value) pairs (a controller file's)."""
    usable, results = [], {}
    for scenario in scenarios:
        try:
            _load(scenario)
            usable.append(scenario)
        except (ConfigError, OSError) as error:
            results[scenario.name] = ScenarioResult(scenario, tuple(range(seeds)), error=str(error))
    jobs = [
        (s, components, seed, steps, *((hips, overrides) if components == "on" else ("off", ())))
        for s in usable
        for components in ("off", "on")
        for seed in range(seeds)
    ]
    outcomes: dict[tuple[str, str, int], tuple | Exception] = {}
    workers = workers or os.cpu_count() or 1
    done = 0
    if workers == 1:
        for job in jobs:
            try:
                outcomes[(job[0].name, job[1], job[2])] = _walk(job)
            except ConfigError as error:
                outcomes[(job[0].name, job[1], job[2])] = error
            done += 1
            if progress:
                progress(done, len(jobs))
    else:
        with concurrent.futures.ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(_walk, job): (job[0].name, job[1], job[2]) for job in jobs}
            for future in concurrent.futures.as_completed(futures):
                try:
                    outcomes[futures[future]] = future.result()
                except ConfigError as error:
                    outcomes[futures[future]] = error
                done += 1
                if progress:
                    progress(done, len(jobs))
    for scenario in usable:
        per = {c: [outcomes[(scenario.name, c, seed)] for seed in range(seeds)] for c in ("off", "on")}
        errors = [o for rows in per.values() for o in rows if isinstance(o, Exception)]
        if errors:
            results[scenario.name] = ScenarioResult(scenario, tuple(range(seeds)), error=str(errors[0]))
            continue
        results[scenario.name] = ScenarioResult(
            scenario,
            tuple(range(seeds)),
            steps_off=tuple(o[0] for o in per["off"]),
            steps_on=tuple(o[0] for o in per["on"]),
            falls_off=tuple(_fall_kind(o[2]) for o in per["off"]),
            falls_on=tuple(_fall_kind(o[2]) for o in per["on"]),
            roll_rms_off=float(np.median([o[3] for o in per["off"]])),
            roll_rms_on=float(np.median([o[3] for o in per["on"]])),
            pitch_rms_off=float(np.median([o[4] for o in per["off"]])),
            pitch_rms_on=float(np.median([o[4] for o in per["on"]])),
        )
    return [results[s.name] for s in scenarios]


# --------------------------------------------------------------------------- output


def format_scenario_table(results: Sequence[ScenarioResult], steps: int) -> str:
    """One row per scenario: steps (median / min) off and on, seeds with on ≥ off, pelvis RMS."""
    header = (
        f"{'scenario':<58}{'off med/min':>12}{'on med/min':>12}{'on>=off':>9}"
        f"{'reached ' + str(steps) + ' off/on':>18}{'roll off/on':>14}{'pitch off/on':>14}"
    )
    lines = [header, "-" * len(header)]
    for r in results:
        if r.error:
            lines.append(f"{r.scenario.name:<58}  not run: {r.error}")
            continue
        off, on = np.array(r.steps_off), np.array(r.steps_on)
        lines.append(
            f"{r.scenario.name:<58}{f'{np.median(off):.0f}/{off.min()}':>12}{f'{np.median(on):.0f}/{on.min()}':>12}"
            f"{f'{r.on_at_least_off}/{len(off)}':>9}"
            f"{f'{np.sum(off >= steps)}/{np.sum(on >= steps)}':>18}"
            f"{f'{math.degrees(r.roll_rms_off):.2f}/{math.degrees(r.roll_rms_on):.2f}°':>14}"
            f"{f'{math.degrees(r.pitch_rms_off):.2f}/{math.degrees(r.pitch_rms_on):.2f}°':>14}"
        )
    return "\n".join(lines)


def write_scenario_figure(results: Sequence[ScenarioResult], steps: int, path: Path, title: str) -> Path:
    """Steps walked per scenario, every seed as a dot, off vs on, the median as a bar."""
    plt = pyplot()
    ran = [r for r in results if not r.error]
    figure, axis = plt.subplots(figsize=(10, 0.45 * max(len(ran), 4) + 1.2))
    rng = np.random.default_rng(0)
    for row, r in enumerate(ran):
        for offset, values, colour, label in (
            (-0.18, r.steps_off, "tab:red", "joint PD (off)"),
            (0.18, r.steps_on, "tab:blue", "ankle compensation (on)"),
        ):
            y = row + offset
            axis.barh(
                y, np.median(values), height=0.34, color=colour, alpha=0.35, label=label if row == 0 else None
            )
            axis.scatter(values, y + rng.uniform(-0.1, 0.1, len(values)), s=9, color=colour)
    axis.set_yticks(range(len(ran)), [r.scenario.name for r in ran], fontsize=7)
    axis.invert_yaxis()
    axis.axvline(steps, color="k", linestyle=":", linewidth=1)
    axis.set_xlabel(f"steps walked (of {steps}; dots: seeds, bars: median)")
    axis.set_title(title)
    axis.legend(loc="lower right", fontsize=8)
    return save_figure(figure, path)


@dataclass(frozen=True)
class ScenarioReport:
    """A run of scenarios: results, steps per walk, and what was written."""

    results: list[ScenarioResult]
    steps: int
    seeds: int
    files: list[Path] = field(default_factory=list)

    def summary(self) -> dict:
        """JSON-ready."""
        return {
            "steps": self.steps,
            "seeds": self.seeds,
            "scenarios": [r.summary() for r in self.results],
            "files": [str(p) for p in self.files],
        }
