"""Does a patient's tailored gait walk that patient better than the shipped gait? (issue 14, part 2)

Run: python benchmarks/tailored_gaits.py [--library DIR] [--seeds N] [--steps N]
         [--profile hardware,ideal] [--variants default,tailored] [--workers 1] [--out DIR] [--json]

For every user of the gait library (``exostab gait library --out results/gait_library``, by
default 50 kg / 1.60 m, 65.8 kg / 1.75 m and 90 kg / 1.90 m), the library's gait at the shipped
gait's targets (step 0.12 m, 1.0 s; ``--step-length``, ``--duration``) is the user's
*tailored* gait. The patient plant (``patient_description(Patient(mass, height))``, the
exoskeleton with that user's de Leva manikin) then walks, with the ankle controller on (the
paper's controller, hips off), for seeds 0..N-1 of each reality-gap profile:

- (a) *default*: the shipped gait, with the controller built on the model it was made for
  (``atalante_loaded``: what a user gets without tailoring), the patient as the plant;
- (b) *tailored*: the user's gait, with the controller built on the patient model (the gait's
  own model), the patient as the plant.

``--variants`` may add ``default_patient_ctrl`` (the shipped gait, controller on the patient
model) and ``tailored_loaded_ctrl`` (the tailored gait, controller on ``atalante_loaded``): they
change the controller's model alone, to tell the gait's effect from the model's.
All variants see the same reality-gap draw per seed (``sample_gap(profile, seed)``). Per walk: steps
walked, pelvis roll/pitch tracking RMS (against each gait's own references), and the applied
joint torques (MuJoCo's actuator forces at every control tick): RMS over the walk
(√(∫‖u‖²dt / t)), peak max_i |u_i| / limit_i and its 99th percentile over the ticks, and
∫‖u‖²dt per step walked [N²·m²·s]. Prints one
table per profile and user (medians over the seeds, % of walks reaching N steps, and the
number of seeds on which the tailored gait walks at least as many steps as the default one),
writes ``<out>/tailored_gaits.png`` and ``<out>/tailored_gaits.json`` (atomically), and with
--json prints one JSON object as the last line.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
VARIANTS = {
    "default": ("default", "atalante_loaded"),
    "tailored": ("tailored", "patient"),
    "default_patient_ctrl": ("default", "patient"),
    "tailored_loaded_ctrl": ("tailored", "atalante_loaded"),
}
"""Variant → (gait, model the controller is built on). The first two are the comparison; the
other two swap the controller's model only, to tell the gait's effect from the model's."""


class TorqueMeter:
    """A walk's ``frame_callback``: ∫‖u‖²dt [N²·m²·s] of the applied actuator forces, the walk's
    duration and max_i |u_i| / limit_i at every control tick (period [s])."""

    def __init__(self, period: float) -> None:
        self.period = period
        self.squared_integral = 0.0
        self.duration = 0.0
        self.ratios: list[float] = []
        self._limits: np.ndarray | None = None

    @property
    def peak_ratio(self) -> float:
        """Largest max_i |u_i| / limit_i of the walk."""
        return max(self.ratios, default=math.nan)

    @property
    def p99_ratio(self) -> float:
        """99th percentile over the ticks of max_i |u_i| / limit_i (the peak without the few
        ticks of impacts and of the start, where the torques saturate)."""
        return float(np.percentile(self.ratios, 99)) if self.ratios else math.nan

    def __call__(self, model: Any, data: Any) -> None:
        if self._limits is None:
            self._limits = np.abs(model.actuator_ctrlrange[:, 1]).copy()
        force = data.actuator_force
        self.squared_integral += float(force @ force) * self.period
        self.duration += self.period
        self.ratios.append(float(np.max(np.abs(force) / self._limits)))


def walk_one(job: dict[str, Any]) -> dict[str, Any]:
    """One walk of a job (user, variant, profile, seed, gait path, steps); a row of numbers."""
    from exostab.control.controller import ControllerConfig
    from exostab.errors import ExostabError
    from exostab.gait.gait_file import load_gait
    from exostab.model.description import load_description
    from exostab.model.patient import Patient, patient_description
    from exostab.sim.reality_gap import load_reality_gap, sample_gap
    from exostab.sim.walker import WalkSettings, simulate_walk

    plant = patient_description(Patient(mass=job["user_mass"], height=job["user_height"]))
    controller_model = plant if VARIANTS[job["variant"]][1] == "patient" else load_description()
    gait = load_gait(job["gait"], controller_model.joint_names)
    settings = WalkSettings(steps=job["steps"])
    meter = TorqueMeter(settings.control_period)
    identity = {key: job[key] for key in ("user_mass", "user_height", "variant", "profile", "seed")}
    try:
        walk = simulate_walk(
            controller_model,
            gait,
            ControllerConfig(),
            sample_gap(load_reality_gap(job["profile"]), job["seed"]),
            settings,
            frame_callback=meter,
            plant=plant,
        )
    except ExostabError as error:  # e.g. the controller refuses a gait whose COP leaves the sole
        return {**identity, "not_run": str(error)}
    return {
        **identity,
        "steps_walked": walk.steps_walked,
        "fell": walk.fell,
        "fall_reason": walk.fall_reason,
        "pelvis_roll_rms": walk.pelvis_roll_rms,
        "pelvis_pitch_rms": walk.pelvis_pitch_rms,
        "torque_rms": math.sqrt(meter.squared_integral / meter.duration) if meter.duration else math.nan,
        "torque_peak_ratio": meter.peak_ratio,
        "torque_p99_ratio": meter.p99_ratio,
        "torque_squared_per_step": meter.squared_integral / max(walk.steps_walked, 1),
        "wall_time": walk.wall_time,
    }


def summarize(rows: list[dict[str, Any]], target_steps: int) -> dict[str, Any]:
    """One user on one profile: per variant the medians over seeds and the share reaching
    ``target_steps``; paired by seed, how often tailored walks ≥ default steps."""
    summary: dict[str, Any] = {"variants": {}}
    by_seed: dict[str, dict[int, int]] = {variant: {} for variant in VARIANTS}
    summary["not_run"] = {}
    for variant in VARIANTS:
        refused = [row for row in rows if row["variant"] == variant and "not_run" in row]
        if refused:
            summary["not_run"][variant] = f"{len(refused)} walks: {refused[0]['not_run']}"
        walks = [row for row in rows if row["variant"] == variant and "not_run" not in row]
        if not walks:
            continue
        steps = np.array([row["steps_walked"] for row in walks])
        summary["variants"][variant] = {
            "seeds": len(walks),
            "steps_median": float(np.median(steps)),
            "steps_min": int(steps.min()),
            "reached": float(np.mean(steps >= target_steps)),
            **{
                key: float(np.median([row[key] for row in walks]))
                for key in (
                    "pelvis_roll_rms",
                    "pelvis_pitch_rms",
                    "torque_rms",
                    "torque_peak_ratio",
                    "torque_p99_ratio",
                    "torque_squared_per_step",
                )
            },
        }
        by_seed[variant] = {row["seed"]: row["steps_walked"] for row in walks}
    paired = sorted(set(by_seed["default"]) & set(by_seed["tailored"]))
    summary["paired_seeds"] = len(paired)
    summary["tailored_at_least_default"] = sum(
        by_seed["tailored"][s] >= by_seed["default"][s] for s in paired
    )
    summary["tailored_more"] = sum(by_seed["tailored"][s] > by_seed["default"][s] for s in paired)
    return summary


def format_table(title: str, summary: dict[str, Any], target_steps: int) -> str:
    """The table of one user on one profile (:func:`summarize`)."""
    header = (
        f"{'variant':<21}{'seeds':>6}{'steps med/min':>14}{'reached ' + str(target_steps):>11}"
        f"{'roll RMS':>10}{'pitch RMS':>10}{'|u| RMS':>9}{'peak/lim':>9}{'p99/lim':>8}{'∫‖u‖²dt/step':>14}"
    )
    lines = [title, header, "-" * len(header)]
    for variant, s in summary["variants"].items():
        lines.append(
            f"{variant:<21}{s['seeds']:>6}{s['steps_median']:>9.1f} / {s['steps_min']:<2d}"
            f"{s['reached']:>11.0%}{math.degrees(s['pelvis_roll_rms']):>9.2f}°"
            f"{math.degrees(s['pelvis_pitch_rms']):>9.2f}°{s['torque_rms']:>9.1f}"
            f"{s['torque_peak_ratio']:>9.2f}{s['torque_p99_ratio']:>8.2f}{s['torque_squared_per_step']:>14.0f}"
        )
    for variant, reason in summary.get("not_run", {}).items():
        lines.append(f"{variant:<21} not run: {reason}")
    lines.append(
        f"seeds with tailored steps >= default: {summary['tailored_at_least_default']}/"
        f"{summary['paired_seeds']} (more: {summary['tailored_more']})"
    )
    return "\n".join(lines)


def write_figure(summaries: dict[str, dict[str, Any]], rows: list[dict], target: int, path: Path) -> Path:
    """Per profile (rows of panels): steps walked per seed, pelvis roll RMS and ∫‖u‖²dt per
    step, default vs tailored, grouped by user; PNG written atomically."""
    from exostab.figures import pyplot, save_figure

    plt = pyplot()
    profiles = sorted({row["profile"] for row in rows}, key=lambda p: (p != "hardware", p))
    users = sorted({(row["user_mass"], row["user_height"]) for row in rows})
    figure, axes = plt.subplots(len(profiles), 3, figsize=(13, 3.6 * len(profiles)), squeeze=False)
    colours = {
        "default": "tab:grey",
        "tailored": "tab:green",
        "default_patient_ctrl": "tab:blue",
        "tailored_loaded_ctrl": "tab:orange",
    }
    shown = [variant for variant in colours if any(row["variant"] == variant for row in rows)]
    offsets = np.linspace(-0.3, 0.3, len(shown)) if len(shown) > 1 else np.zeros(1)
    width = 0.6 / max(len(shown), 2)
    for row_index, profile in enumerate(profiles):
        for column, (key, label, scale) in enumerate(
            (
                ("steps_walked", f"steps walked (of {target})", 1.0),
                ("pelvis_roll_rms", "pelvis roll tracking RMS [°]", 180 / math.pi),
                ("torque_squared_per_step", "∫‖u‖²dt per step [N²m²s]", 1.0),
            )
        ):
            axis = axes[row_index][column]
            for user_index, user in enumerate(users):
                for offset, variant in zip(offsets, shown, strict=True):
                    values = [
                        row[key] * scale
                        for row in rows
                        if row["profile"] == profile
                        and (row["user_mass"], row["user_height"]) == user
                        and row["variant"] == variant
                        and "not_run" not in row
                    ]
                    if not values:
                        continue
                    x = user_index + offset
                    jitter = np.linspace(-width / 3, width / 3, len(values))
                    axis.scatter(x + jitter, values, s=12, color=colours[variant], alpha=0.7)
                    axis.hlines(np.median(values), x - width / 2, x + width / 2, color="k")
            axis.set_xticks(range(len(users)), [f"{m:g} kg\n{h:g} m" for m, h in users])
            axis.set_title(f"{profile}: {label}", fontsize=9)
    for variant in shown:
        axes[0][0].scatter([], [], color=colours[variant], label=variant)
    axes[0][0].legend(fontsize=8, loc="lower left")
    return save_figure(figure, path)


def tailored_gaits(library: Path, step_length: float, duration: float) -> dict[tuple[float, float], Path]:
    """(mass, height) → the library's converged gait file at these targets."""
    from exostab.gait.tailoring import load_library_index

    index = load_library_index(library)
    gaits = {}
    for entry in index["entries"]:
        if (
            entry.get("success")
            and entry.get("file")
            and math.isclose(entry["step_length"], step_length, abs_tol=1e-9)
            and math.isclose(entry["step_duration"], duration, abs_tol=1e-9)
        ):
            gaits[(entry["user_mass"], entry["user_height"])] = library / entry["file"]
    return gaits


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--library", type=Path, default=REPO / "results" / "gait_library")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--profile", default="hardware,ideal", help="comma-separated reality-gap profiles")
    parser.add_argument("--step-length", type=float, default=0.12, help="the tailored gaits' step [m]")
    parser.add_argument("--duration", type=float, default=1.0, help="the tailored gaits' step duration [s]")
    parser.add_argument(
        "--variants", default="default,tailored", help=f"comma-separated, among {', '.join(VARIANTS)}"
    )
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", type=Path, default=REPO / "results" / "tailored_gaits")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.seeds < 1 or args.steps < 1 or args.workers < 1:
        parser.error("--seeds, --steps and --workers must be at least 1")
    from exostab.errors import ExostabError
    from exostab.gait.library import default_gait_path
    from exostab.output_paths import check_output_dir

    check_output_dir(args.out)
    try:
        gaits = tailored_gaits(args.library, args.step_length, args.duration)
    except ExostabError as error:
        parser.error(f"--library: {error} (build it with: exostab gait library --out {args.library})")
    if not gaits:
        parser.error(
            f"no converged gait at L={args.step_length} m, T={args.duration} s in {args.library}; "
            f"build it with: exostab gait library --out {args.library}"
        )
    profiles = [name.strip() for name in args.profile.split(",") if name.strip()]
    from exostab.sim.reality_gap import load_reality_gap

    for profile in profiles:  # a bad name is one line here, not a traceback from a worker
        try:
            load_reality_gap(profile)
        except (ExostabError, OSError) as error:
            parser.error(f"--profile: {error}")
    variants = [name.strip() for name in args.variants.split(",") if name.strip()]
    if not set(variants) <= set(VARIANTS):
        parser.error(f"--variants: expected names among {', '.join(VARIANTS)}, got {args.variants!r}")
    jobs = [
        {
            "user_mass": mass,
            "user_height": height,
            "variant": variant,
            "profile": profile,
            "seed": seed,
            "steps": args.steps,
            "gait": str(default_gait_path() if VARIANTS[variant][0] == "default" else path),
        }
        for profile in profiles
        for (mass, height), path in sorted(gaits.items())
        for variant in variants
        for seed in range(args.seeds)
    ]
    start = time.perf_counter()
    rows = []
    if args.workers == 1:
        for number, job in enumerate(jobs, 1):
            rows.append(walk_one(job))
            print(
                f"  [{number}/{len(jobs)}] {job['profile']} {job['user_mass']:g} kg {job['variant']:<8} "
                f"seed {job['seed']}: {rows[-1].get('steps_walked', 'not run')} steps",
                flush=True,
            )
    else:
        with concurrent.futures.ProcessPoolExecutor(max_workers=args.workers) as pool:
            rows = list(pool.map(walk_one, jobs))
    wall = time.perf_counter() - start
    summaries: dict[str, dict[str, Any]] = {}
    print()
    for profile in profiles:
        for mass, height in sorted(gaits):
            user_rows = [
                row
                for row in rows
                if row["profile"] == profile and (row["user_mass"], row["user_height"]) == (mass, height)
            ]
            key = f"{profile}/{mass:g}kg_{height:g}m"
            summaries[key] = summarize(user_rows, args.steps)
            title = (
                f"{profile} profile, user {mass:g} kg / {height:g} m, {args.seeds} seeds x "
                f"{args.steps} steps, ankle compensation on (tailored gait {gaits[(mass, height)].name})"
            )
            print(format_table(title, summaries[key], args.steps))
            print()
    figure = write_figure(summaries, rows, args.steps, args.out / "tailored_gaits.png")
    from exostab.atomic_io import write_text_atomic

    payload = {
        "profiles": profiles,
        "seeds": args.seeds,
        "steps": args.steps,
        "step_length": args.step_length,
        "step_duration": args.duration,
        "tailored_gaits": {f"{m:g}kg_{h:g}m": str(p) for (m, h), p in sorted(gaits.items())},
        "summaries": summaries,
        "rows": rows,
        "wall_time_s": wall,
        "figure": str(figure),
    }
    write_text_atomic(args.out / "tailored_gaits.json", json.dumps(payload, indent=1) + "\n")
    print(f"wrote {figure} and {args.out / 'tailored_gaits.json'} ({wall:.0f} s of walks)")
    if args.json:
        print(json.dumps(payload, sort_keys=True))


if __name__ == "__main__":
    main()
