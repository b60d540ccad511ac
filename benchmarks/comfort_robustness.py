"""Which of the shipped gait's comfort limits cost robustness to terrain? (issue 11)

    python benchmarks/comfort_robustness.py [--profile configs/reality_gap/only_terrain.toml]
        [--seeds 300:320] [--steps 30] [--variant NAME=ANKLE/HIPS[/key=value,...]]...
        [--only NAME,...] [--out results/comfort_robustness] [--workers 2] [--json]

The shipped gait (``configs/default_gait.toml``) is optimised under five comfort limits that the
paper-reproduction gait (``paper``) was made without (:data:`LIMITS`: its values there, the
paper gait's here). This re-solves the gait for: the comfort config (``comfort``), all five
relaxed (``relaxed``: the paper gait's problem), each relaxed alone (``comfort-<limit>``) and
each kept alone with the other four relaxed (``relaxed+<limit>``) — 12 gaits of ≈ 16 s each,
through ``benchmarks/build_gaits.py`` (configs, gaits, IPOPT logs and check reports in
``--out``; a gait whose config is unchanged is not re-solved). Then each gait walks the seeds
on the profile with each controller variant (default: the ankle controller), as in
``benchmarks/hip_stabilization.py``. Prints per gait the share of seeds that walk every step and
the median steps; writes ``<out>/comfort_robustness.png``; with ``--json`` the last line is one
JSON object with every walk's steps.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import os
import re
import sys
import time
from pathlib import Path

import numpy as np
from build_gaits import REPO, GaitBuild, check, exostab_command, is_up_to_date, optimize
from hip_stabilization import parse_seeds, parse_variant, walk_job

LIMITS: dict[str, tuple[str, str, str]] = {
    "roll": ("pelvis_roll_max", "0.08726646259971647", "0.2617993877991494"),
    "jerk": ("jerk_weight", "0.05", "0.0"),
    "clearance": ("swing_sole_clearance", "0.03", "0.0"),
    "angular": ("impact_angular_speed_max", "0.1", "100.0"),
    "strike": ("impact_vertical_speed", "[-0.25, -0.05]", "[-0.8, -0.1]"),
}
"""Comfort limit → (setting, comfort value, the paper gait's value): pelvis roll ≤ 5° (15°), the
jerk cost weight, the swing-sole clearance profile [m] (none), the swing foot's angular speed at
impact [rad/s] (no limit: the bound's ceiling), the strike's vertical speed [m/s]."""

BASE_CONFIG = REPO / "configs" / "default_gait.toml"


def config_text(relaxed: set[str]) -> str:
    """The shipped gait's config with the limits in ``relaxed`` set to the paper gait's values."""
    text = BASE_CONFIG.read_text()
    for limit in relaxed:
        setting, comfort, paper = LIMITS[limit]
        pattern = rf"^{setting} = {re.escape(comfort)}(?=\s|$)"
        text, count = re.subn(pattern, f"{setting} = {paper}", text, flags=re.MULTILINE)
        if count != 1:
            raise SystemExit(f"{BASE_CONFIG}: expected one line '{setting} = {comfort}'")
    return text


def gait_configs() -> dict[str, set[str]]:
    """Gait name → the limits it relaxes (module docstring)."""
    names = list(LIMITS)
    configs = {"comfort": set(), "relaxed": set(names)}
    configs |= {f"comfort-{limit}": {limit} for limit in names}
    configs |= {f"relaxed+{limit}": set(names) - {limit} for limit in names}
    return configs


def build(name: str, relaxed: set[str], out: Path, exostab: str) -> tuple[Path | None, dict]:
    """Write the config, solve it unless up to date, check it: (gait file or None, the check's
    summary, :func:`build_gaits.check`)."""
    config = out / f"{name}.toml"
    text = config_text(relaxed)
    if not config.is_file() or config.read_text() != text:
        config.write_text(text)
    gait = GaitBuild(
        name=name,
        config=config.resolve(),
        gait=(out / f"{name}.json").resolve(),
        sidecar=(out / f"{name}.build.json").resolve(),
        log=(out / f"{name}.optimize.log").resolve(),
        check_log=(out / f"{name}.check.txt").resolve(),
        model_arguments=(),
        warm_start=None,
    )
    if is_up_to_date(gait):
        print(f"[{name}] up to date, not re-solved", file=sys.stderr, flush=True)
    else:
        optimize(gait, exostab)
    if not gait.gait.is_file():
        return None, {}
    return gait.gait, check(gait)


def plot(rows: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    variants = list(dict.fromkeys(row["variant"] for row in rows))
    gaits = list(dict.fromkeys(row["gait"] for row in rows))
    figure, axes = plt.subplots(figsize=(9, 4.5))
    width = 0.8 / len(variants)
    for k, variant in enumerate(variants):
        shares = [
            next(r["success_rate"] for r in rows if r["gait"] == g and r["variant"] == variant) for g in gaits
        ]
        axes.bar(np.arange(len(gaits)) + k * width, 100 * np.array(shares), width, label=variant)
    axes.set_xticks(np.arange(len(gaits)) + 0.4 - width / 2, gaits, rotation=35, ha="right")
    axes.set_ylabel("seeds that walk every step [%]")
    axes.set_ylim(0, 100)
    axes.set_title(title, fontsize=9)
    axes.legend(fontsize=8)
    figure.tight_layout()
    partial = path.with_suffix(".png.part")
    figure.savefig(partial, format="png", dpi=120)
    plt.close(figure)
    partial.replace(path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", default="configs/reality_gap/only_terrain.toml")
    parser.add_argument("--seeds", default="300:320")
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--variant", action="append", help="NAME=ANKLE/HIPS[/key=value,...] (repeatable)")
    parser.add_argument("--only", help="comma list of gait names (default: all 12)")
    parser.add_argument("--out", type=Path, default=REPO / "results" / "comfort_robustness")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    variants = args.variant or ["ankle=on/off"]
    names = [parse_variant(variant)[0] for variant in variants]
    seeds = parse_seeds(args.seeds)
    configs = gait_configs()
    if args.only:
        unknown = sorted(set(args.only.split(",")) - set(configs))
        if unknown:
            raise SystemExit(f"--only: unknown gait {unknown[0]!r} (expected one of {', '.join(configs)})")
        configs = {name: configs[name] for name in args.only.split(",")}
    exostab = exostab_command()
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    gaits: dict[str, Path] = {}
    checks: dict[str, dict] = {}
    for name, relaxed in configs.items():
        path, checked = build(name, relaxed, args.out, exostab)
        if path is None:
            print(f"[{name}] did not converge: not walked", file=sys.stderr)
            continue
        gaits[name], checks[name] = path, checked
    jobs = [
        (str(gaits[g]), variant, seed, args.profile, args.steps)
        for g in gaits
        for seed in seeds
        for variant in variants
    ]
    steps: dict[tuple[str, str, int], int] = {}
    with concurrent.futures.ProcessPoolExecutor(max_workers=args.workers) as pool:
        for done, (path, name, seed, walked, *_) in enumerate(pool.map(walk_job, jobs), start=1):
            steps[Path(path).stem, name, seed] = walked
            print(f"\r{done}/{len(jobs)} walks", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    print(
        f"profile {args.profile}, seeds {args.seeds}, {args.steps} steps, {time.perf_counter() - start:.0f} s"
    )
    print(
        f"{'gait':<20} {'relaxed limits':<34} {'check':>5} {'roll[deg]':>9} {'strike[m/s]':>11} "
        f"{'impulse[N·s]':>12} {'variant':<14} {'all steps':>9} {'median':>7}"
    )
    rows = []
    for gait in gaits:
        relaxed = ",".join(limit for limit in LIMITS if limit in configs[gait]) or "-"
        for name in names:
            walked = np.array([steps[gait, name, seed] for seed in seeds])
            checked = checks[gait]
            row = {
                "gait": gait,
                "relaxed": sorted(configs[gait]),
                "check_passed": bool(checked["passed"]),
                "max_abs_pelvis_roll_deg": float(np.degrees(checked["max_abs_pelvis_roll_rad"])),
                "impact_vertical_speed_mps": min(checked["impact_vertical_speed_mps"]),
                "impact_impulse_Ns": max(checked["impact_impulse_Ns"]),
                "variant": name,
                "success_rate": float(np.mean(walked >= args.steps)),
                "steps_median": float(np.median(walked)),
                "steps": {str(seed): int(steps[gait, name, seed]) for seed in seeds},
            }
            rows.append(row)
            print(
                f"{gait:<20} {relaxed:<34} {'ok' if row['check_passed'] else 'FAIL':>5} "
                f"{row['max_abs_pelvis_roll_deg']:>9.1f} {row['impact_vertical_speed_mps']:>11.2f} "
                f"{row['impact_impulse_Ns']:>12.1f} {name:<14} {row['success_rate']:>9.0%} "
                f"{row['steps_median']:>7.1f}"
            )
    figure = args.out / "comfort_robustness.png"
    plot(rows, figure, f"{Path(args.profile).stem}, seeds {args.seeds}, {args.steps} steps")
    print(f"figure: {figure}")
    if args.json:
        print(json.dumps({"profile": args.profile, "seeds": seeds, "steps": args.steps, "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
