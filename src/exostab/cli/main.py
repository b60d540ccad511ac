"""The ``exostab`` command line: argument parsing, file loading and printing only.

Every command that reports results takes ``--json`` and then prints one JSON object as its last
line of output.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from exostab import __version__
from exostab.errors import ExostabError

PATIENT_MODEL = "patient"


def _add_model_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--model",
        default="atalante_loaded",
        help="atalante_loaded (default), atalante_empty, patient (empty exo + de Leva manikin), "
        "or a model TOML file",
    )
    parser.add_argument(
        "--user-mass",
        type=float,
        default=65.8,
        help="user mass in kg for --model patient (default 65.8 = 145 lb)",
    )
    parser.add_argument(
        "--user-height", type=float, default=1.75, help="user stature in m for --model patient (default 1.75)"
    )


def _description(args: argparse.Namespace):
    from exostab.model.description import load_description

    if args.model == PATIENT_MODEL:
        from exostab.model.patient import Patient, patient_description

        return patient_description(Patient(mass=args.user_mass, height=args.user_height))
    return load_description(args.model)


def _emit_json(payload: dict[str, Any]) -> None:
    print(json.dumps(payload, sort_keys=True))


def _cmd_model_info(args: argparse.Namespace) -> int:
    import mujoco

    from exostab.model.mjcf import build_mujoco_model

    description = _description(args)
    model = build_mujoco_model(description)
    print(f"model {description.name}: {description.title}")
    print(
        f"  DOFs: nq={model.nq} nv={model.nv} (6 floating base + {model.nu} actuated), actuators={model.nu}"
    )
    print(f"  {'joint':<26}{'range [rad]':>20}{'torque [N·m]':>14}{'kp':>9}{'kd':>7}")
    for joint in description.joints:
        print(
            f"  {joint.name:<26}{joint.range[0]:>9.3f} .. {joint.range[1]:<7.3f}"
            f"{joint.torque_limit:>14.0f}{joint.kp:>9.0f}{joint.kd:>7.0f}"
        )
    print(f"  {'body':<26}{'mass [kg]':>10}")
    for body in description.bodies:
        print(f"  {body.name:<26}{body.inertial.mass:>10.4f}")
    print(f"  {'total':<26}{description.total_mass:>10.4f}")
    sensors = []
    for index in range(model.nsensor):
        sensor = model.sensor(index)
        sensors.append(
            {
                "name": sensor.name,
                "type": mujoco.mjtSensor(sensor.type[0]).name[len("mjSENS_") :].lower(),
                "dim": int(sensor.dim[0]),
            }
        )
    load_cells = [cell.name for foot in description.feet for cell in foot.load_cells]
    print(f"  sensors ({len(sensors)} MuJoCo + {len(load_cells)} derived 3-axis load cells):")
    for sensor in sensors:
        print(f"    {sensor['name']:<34}{sensor['type']:<16}dim {sensor['dim']}")
    for name in load_cells:
        print(f"    {name:<34}{'load cell':<16}dim 3 (from the sole force/torque, rigid-plate model)")
    if args.json:
        _emit_json(
            {
                "model": description.name,
                "nq": model.nq,
                "nv": model.nv,
                "nu": model.nu,
                "joints": list(description.joint_names),
                "masses": {body.name: body.inertial.mass for body in description.bodies},
                "total_mass": description.total_mass,
                "sensors": sensors,
                "load_cells": load_cells,
                "content_hash": description.content_hash(),
            }
        )
    return 0


def _cmd_model_export(args: argparse.Namespace) -> int:
    from exostab.model.mjcf import mjcf_string
    from exostab.model.urdf import urdf_string

    description = _description(args)
    text = mjcf_string(description) if args.format == "mjcf" else urdf_string(description)
    path = Path(args.path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(path.name + ".part")
    temporary.write_text(text)
    temporary.replace(path)
    print(f"wrote {args.format.upper()} of {description.name} to {path}")
    if args.format == "mjcf":
        print(f"  view it: python -m mujoco.viewer --mjcf={path}")
    if args.json:
        _emit_json({"model": description.name, "format": args.format, "path": str(path)})
    return 0


def _cmd_model_crosscheck(args: argparse.Namespace) -> int:
    from exostab.model.crosscheck import crosscheck_backends

    description = _description(args)
    report = crosscheck_backends(description, seeds=args.seeds)
    print(f"cross-check of {description.name}: MuJoCo vs Pinocchio vs adam at {report.seeds} random states")
    print(f"  {'quantity':<36}{'max relative error':>20}")
    for key, value in report.errors.items():
        print(f"  {key:<36}{value:>20.2e}")
    passed = report.worst < args.tolerance
    print(
        f"  worst {report.worst:.2e} ({'within' if passed else 'ABOVE'} tolerance {args.tolerance:.0e}), "
        f"{report.wall_time:.1f} s"
    )
    if args.json:
        _emit_json(
            {
                "model": description.name,
                "seeds": report.seeds,
                "errors": report.errors,
                "worst": report.worst,
                "passed": passed,
            }
        )
    return 0 if passed else 1


def _cmd_figure_impact_angle(args: argparse.Namespace) -> int:
    from exostab.experiments.impact_angle import write_impact_angle_figure

    description = _description(args)
    result = write_impact_angle_figure(description, Path(args.out), max_angle_deg=args.max_angle)
    geometry = result.geometry
    print(f"impact-angle analysis for {description.name}")
    print(
        f"  COMx (toe to COP-area centre) = {geometry.com_x:.4f} m, "
        f"COMz (standing COM height) = {geometry.com_z:.4f} m"
    )
    print(
        f"  V(+5°) = {result.velocity_at_plus_5deg:+.3f} m/s, "
        f"V(-5°) = {result.velocity_at_minus_5deg:+.3f} m/s (signed: + velocity gained, - lost)"
    )
    print(f"  wrote {result.png} and {result.csv}")
    if args.json:
        _emit_json(
            {
                "model": description.name,
                "com_x": geometry.com_x,
                "com_z": geometry.com_z,
                "v_plus_5deg": result.velocity_at_plus_5deg,
                "v_minus_5deg": result.velocity_at_minus_5deg,
                "png": str(result.png),
                "csv": str(result.csv),
            }
        )
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``exostab`` command."""
    parser = argparse.ArgumentParser(prog="exostab", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"exostab {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    commands = parser.add_subparsers(dest="command", required=True)

    model = commands.add_parser("model", help="inspect and export the exoskeleton model")
    model_commands = model.add_subparsers(dest="model_command", required=True)
    info = model_commands.add_parser("info", help="DOFs, masses per body, sensors")
    _add_model_arguments(info)
    info.add_argument("--json", action="store_true", help="print a JSON object as the last line")
    info.set_defaults(handler=_cmd_model_info)
    export = model_commands.add_parser("export", help="write the model as MJCF or URDF")
    _add_model_arguments(export)
    export.add_argument("--format", choices=("mjcf", "urdf"), required=True)
    export.add_argument("path", help="output file")
    export.add_argument("--json", action="store_true", help="print a JSON object as the last line")
    export.set_defaults(handler=_cmd_model_export)
    crosscheck = model_commands.add_parser(
        "crosscheck", help="MuJoCo vs Pinocchio vs adam agreement at random states (needs Pinocchio)"
    )
    _add_model_arguments(crosscheck)
    crosscheck.add_argument("--seeds", type=int, default=20, help="number of random states")
    crosscheck.add_argument("--tolerance", type=float, default=1e-9, help="pass threshold (relative)")
    crosscheck.add_argument("--json", action="store_true", help="print a JSON object as the last line")
    crosscheck.set_defaults(handler=_cmd_model_crosscheck)

    figure = commands.add_parser("figure", help="figures of the paper's analyses")
    figure_commands = figure.add_subparsers(dest="figure_command", required=True)
    impact = figure_commands.add_parser("impact-angle", help="COM velocity vs impact angle (Fig. 5)")
    _add_model_arguments(impact)
    impact.add_argument("--out", default="results/impact_angle", help="output directory")
    impact.add_argument("--max-angle", type=float, default=10.0, help="angle range ± in degrees")
    impact.add_argument("--json", action="store_true", help="print a JSON object as the last line")
    impact.set_defaults(handler=_cmd_figure_impact_angle)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``exostab`` command; returns the exit code."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s"
    )
    try:
        return args.handler(args)
    except ExostabError as error:
        print(f"exostab: error: {error}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into e.g. `head`: not an error of ours
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
