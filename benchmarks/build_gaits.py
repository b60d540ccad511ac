"""Build the held-out gaits of configs/gaits/ and check each one independently.

The ankle controller was tuned on the shipped default gait only; these gaits change one thing
each (hybrid form, step length, duration, width, FROST-like COP and clearance, patient model).

Run: python benchmarks/build_gaits.py [--configs DIR] [--out DIR] [--only NAME ...] [--force]

For every ``<name>.toml`` in ``--configs`` (default configs/gaits/), one at a time:

1. ``exostab gait optimize --config <name>.toml --out <out>/<name>.json --quiet --json`` plus the
   gait's entry in :data:`MODEL_ARGUMENTS` / :data:`WARM_STARTS` (a gait config cannot name a
   model or a warm start, so those are command-line arguments kept here). IPOPT's log goes to
   ``<out>/<name>.optimize.log``.
2. A sidecar ``<out>/<name>.build.json`` records the sha256 of the config text plus those extra
   arguments (``build_key``), the command, IPOPT's summary and the sha256 of the written gait.
   A gait whose sidecar has the same ``build_key`` (and whose gait file is unchanged, or which
   failed to converge last time) is not re-optimised; ``--force`` re-optimises anyway.
3. ``exostab gait check`` (the same :func:`exostab.gait.check.check_gait`, run in-process to read
   the achieved step from its items), on the model the gait was optimised for; its table goes to
   ``<out>/<name>.check.txt``.

Prints a table (gait, converged, iterations, solve time, check passed, failing items, achieved
step length / width per domain, step duration, max |pelvis roll|, whether the COP stays on the
physical sole box) and one JSON object with the same data as the last line.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]

MODEL_ARGUMENTS: dict[str, tuple[str, ...]] = {
    "patient": ("--model", "patient", "--user-mass", "65.8", "--user-height", "1.75"),
}
"""Extra ``--model`` arguments of ``gait optimize`` and ``gait check`` per gait name (default:
the CLI's atalante_loaded)."""

WARM_STARTS: dict[str, str] = {}
"""``--warm-start`` per gait name, for gaits that do not converge from the kinematic guess."""


@dataclass(frozen=True)
class GaitBuild:
    """One config: name, config path, gait path, sidecar path and the optimize command."""

    name: str
    config: Path
    gait: Path
    sidecar: Path
    log: Path
    check_log: Path
    model_arguments: tuple[str, ...]
    warm_start: str | None

    def optimize_command(self, exostab: str) -> list[str]:
        command = [exostab, "gait", "optimize", *self.model_arguments, "--config", str(self.config)]
        command += ["--out", str(self.gait), "--quiet", "--json"]
        if self.warm_start:
            command += ["--warm-start", self.warm_start]
        return command

    def check_command(self) -> list[str]:
        return ["exostab", "gait", "check", relative(self.gait), *self.model_arguments, "--json"]

    def build_key(self) -> str:
        """sha256 of the config text and the extra arguments (everything the result depends on
        besides the code)."""
        payload = json.dumps(
            {
                "config_text": self.config.read_text(),
                "model_arguments": list(self.model_arguments),
                "warm_start": self.warm_start,
            },
            sort_keys=True,
        )
        return hashlib.sha256(payload.encode()).hexdigest()


def file_sha256(path: Path) -> str | None:
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None


def relative(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(REPO))
    except ValueError:
        return str(path)


def is_up_to_date(build: GaitBuild) -> bool:
    """The sidecar matches the config, and the gait on disk is the one it recorded (or the last
    attempt with this config did not converge and wrote none)."""
    if not build.sidecar.is_file():
        return False
    record = json.loads(build.sidecar.read_text())
    if record.get("build_key") != build.build_key():
        return False
    if record.get("optimize", {}).get("success"):
        return record.get("gait_sha256") == file_sha256(build.gait)
    return not build.gait.exists()


def optimize(build: GaitBuild, exostab: str) -> dict:
    """Run ``exostab gait optimize`` for one config; write the log and the sidecar."""
    command = build.optimize_command(exostab)
    shown = shlex.join(
        ["exostab", *[relative(Path(a)) if a.endswith((".toml", ".json")) else a for a in command[1:]]]
    )
    print(f"[{build.name}] {shown}", flush=True)
    if build.gait.exists():
        build.gait.unlink()  # a failed re-solve must not leave the previous gait behind
    completed = subprocess.run(command, cwd=REPO, capture_output=True, text=True, check=False)
    build.log.write_text(completed.stdout + completed.stderr)
    lines = [line for line in completed.stdout.splitlines() if line.startswith("{")]
    summary = json.loads(lines[-1]) if lines else {"success": False, "status": f"exit {completed.returncode}"}
    record = {
        "config_file": relative(build.config),
        "config_sha256": hashlib.sha256(build.config.read_bytes()).hexdigest(),
        "build_key": build.build_key(),
        "command": shown,
        "returncode": completed.returncode,
        "optimize": summary,
        "gait_sha256": file_sha256(build.gait),
        "log": relative(build.log),
    }
    build.sidecar.write_text(json.dumps(record, indent=1) + "\n")
    return record


def model_description(model_arguments: tuple[str, ...]):
    """The model ``exostab ... <model_arguments>`` selects (the CLI's ``--model`` rule)."""
    from exostab.model.description import load_description
    from exostab.model.patient import Patient, patient_description

    options = dict(zip(model_arguments[::2], model_arguments[1::2], strict=True))
    model = options.get("--model", "atalante_loaded")
    if model == "patient":
        patient = Patient(
            mass=float(options.get("--user-mass", 65.8)), height=float(options.get("--user-height", 1.75))
        )
        return patient_description(patient)
    return load_description(model)


ACHIEVED = {
    "step_length": re.compile(r"Δx=(-?[0-9.]+)"),
    "step_width": re.compile(r"y_left − y_right=(-?[0-9.]+)"),
}


def check(build: GaitBuild) -> dict:
    """The independent gait check of a built gait, and what it achieved."""
    from exostab.gait.check import check_gait, format_report
    from exostab.gait.gait_file import load_gait

    description = model_description(build.model_arguments)
    gait = load_gait(build.gait, description.joint_names)
    report = check_gait(gait, description)
    build.check_log.write_text(f"{shlex.join(build.check_command())}\n{format_report(report)}\n")
    achieved: dict[str, list[float]] = {key: [] for key in ACHIEVED}
    for item in report.items:
        if item.name in ACHIEVED:
            match = ACHIEVED[item.name].search(item.detail)
            achieved[item.name].append(float(match.group(1)) if match else float("nan"))
    roll = max(item.value for item in report.items if item.name == "pelvis_roll")
    # COP on the physical sole box (the check's cop_x/cop_y items use the configured rectangle).
    cops = [s.cop_in_sole[s.wrench_in_sole[:, 2] > 0] for s in report.domains]
    cop = np.concatenate(cops)
    cop_inside_sole = bool(np.all(np.abs(cop) <= report.sole_half_extent))
    return {
        "passed": report.passed,
        "failing": [f"{i.name}[{i.domain}]" if i.domain else i.name for i in report.items if not i.passed],
        "model": description.name,
        "model_matches": report.model_matches,
        "step_length_m": achieved["step_length"],
        "step_width_m": achieved["step_width"],
        "step_duration_s": [domain.step_duration for domain in gait.domains],
        "max_abs_pelvis_roll_rad": roll,
        "impact_vertical_speed_mps": [i.value for i in report.items if i.name == "impact_vertical_speed"],
        "impact_impulse_Ns": [i.value for i in report.items if i.name == "impact_impulse"],
        "cop_x_in_sole_range_m": [float(cop[:, 0].min()), float(cop[:, 0].max())],
        "cop_y_in_sole_range_m": [float(cop[:, 1].min()), float(cop[:, 1].max())],
        "cop_inside_sole_box": cop_inside_sole,
        "check_command": shlex.join(build.check_command()),
    }


def solver_summary(build: GaitBuild) -> dict:
    """Converged, iterations and times: from the gait file's solver block if there is a gait,
    else from the sidecar (a failed solve writes no gait)."""
    record = json.loads(build.sidecar.read_text())
    if build.gait.is_file():
        solver = json.loads(build.gait.read_text())["solver"]
        return {
            "converged": bool(solver["success"]),
            "status": solver["status"],
            "iterations": solver["iterations"],
            "solve_time_s": solver["solve_time_s"],
            "build_time_s": solver["build_time_s"],
            "optimize_command": record["command"],
        }
    summary = record["optimize"]
    return {
        "converged": False,
        "status": summary.get("status"),
        "iterations": summary.get("iterations"),
        "solve_time_s": summary.get("solve_time"),
        "build_time_s": summary.get("build_time"),
        "optimize_command": record["command"],
    }


def _per_domain(values: list[float], digits: int) -> str:
    """One number per domain, joined by '/'."""
    return "/".join(f"{value:.{digits}f}" for value in values) if values else "-"


def print_table(rows: list[dict]) -> None:
    header = (
        f"{'gait':<12}{'conv':>5}{'iter':>5}{'solve[s]':>9}{'cached':>7}{'check':>6}"
        f"{'L[m]':>15}{'W[m]':>15}{'T[s]':>11}{'roll[deg]':>10}{'COP on sole':>12}  failing items"
    )
    print(header)
    print("-" * len(header))
    for row in rows:
        checked = row.get("check") or {}
        solve = row["solve_time_s"]
        roll = np.degrees(checked["max_abs_pelvis_roll_rad"]) if checked else float("nan")
        verdict = ("ok" if checked["passed"] else "FAIL") if checked else "-"
        on_sole = ("yes" if checked["cop_inside_sole_box"] else "NO") if checked else "-"
        print(
            f"{row['gait']:<12}{'yes' if row['converged'] else 'NO':>5}{row['iterations'] or 0:>5}"
            f"{solve if solve is not None else float('nan'):>9.1f}{'yes' if row['cached'] else 'no':>7}"
            f"{verdict:>6}{_per_domain(checked.get('step_length_m', []), 4):>15}"
            f"{_per_domain(checked.get('step_width_m', []), 4):>15}"
            f"{_per_domain(checked.get('step_duration_s', []), 2):>11}{roll:>10.2f}{on_sole:>12}"
            f"  {', '.join(checked.get('failing', [])) or '-'}"
        )


def exostab_command() -> str:
    """The ``exostab`` script of this interpreter's environment, else the one on PATH."""
    exostab = str(Path(sys.executable).with_name("exostab"))
    if not Path(exostab).is_file():
        exostab = shutil.which("exostab") or sys.exit("exostab: command not found (activate the venv)")
    return exostab


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--configs", type=Path, default=REPO / "configs" / "gaits", help="folder of gait TOMLs"
    )
    parser.add_argument(
        "--out", type=Path, default=REPO / "results" / "gaits", help="folder of the built gaits"
    )
    parser.add_argument("--only", nargs="*", default=None, help="gait names to build (default: all)")
    parser.add_argument("--force", action="store_true", help="re-optimise even if the config is unchanged")
    args = parser.parse_args()
    exostab = exostab_command()
    args.out.mkdir(parents=True, exist_ok=True)
    configs = sorted(args.configs.glob("*.toml"))
    if args.only:
        configs = [c for c in configs if c.stem in args.only]
    rows = []
    for config in configs:
        name = config.stem
        build = GaitBuild(
            name=name,
            config=config.resolve(),
            gait=(args.out / f"{name}.json").resolve(),
            sidecar=(args.out / f"{name}.build.json").resolve(),
            log=(args.out / f"{name}.optimize.log").resolve(),
            check_log=(args.out / f"{name}.check.txt").resolve(),
            model_arguments=MODEL_ARGUMENTS.get(name, ()),
            warm_start=WARM_STARTS.get(name),
        )
        cached = not args.force and is_up_to_date(build)
        if cached:
            print(f"[{name}] up to date ({relative(build.sidecar)}), not re-optimised", flush=True)
        else:
            optimize(build, exostab)
        row = {"gait": name, "config": relative(config), "cached": cached, **solver_summary(build)}
        row["gait_file"] = relative(build.gait) if build.gait.is_file() else None
        row["check"] = check(build) if build.gait.is_file() else None
        if row["check"]:
            print(f"[{name}] check {'passed' if row['check']['passed'] else 'FAILED'}", flush=True)
        rows.append(row)
    print()
    print_table(rows)
    print(json.dumps({"gaits": rows}, sort_keys=True))


if __name__ == "__main__":
    main()
