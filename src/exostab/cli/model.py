"""``exostab model info|export|crosscheck``: inspect and export the exoskeleton model.

``info`` prints the DOFs, joint limits and gains, masses per body and sensors; ``export`` writes
the model as MJCF or URDF; ``crosscheck`` compares MuJoCo, Pinocchio and adam at random states.
:func:`register` adds the commands to the ``exostab`` parser (:mod:`exostab.cli.main`).
"""

from __future__ import annotations

import argparse

from exostab.atomic_io import write_text_atomic
from exostab.cli.common import add_json, add_model_arguments, bounded_int, emit_json, model_description
from exostab.output_paths import check_output_file


def _cmd_model_info(args: argparse.Namespace) -> int:
    import mujoco

    from exostab.model.mjcf import build_mujoco_model

    description = model_description(args)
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
        emit_json(
            {
                "model": description.name,
                "nq": model.nq,
                "nv": model.nv,
                "nu": model.nu,
                "joints": list(description.joint_names),
                # Per joint, in model order: range [rad], torque limit [N·m], PD gains kp
                # [N·m/rad] and kd [N·m·s/rad], velocity limit [rad/s].
                "joint_limits": {
                    joint.name: {
                        "range": list(joint.range),
                        "torque_limit": joint.torque_limit,
                        "kp": joint.kp,
                        "kd": joint.kd,
                        "velocity_limit": joint.velocity_limit,
                    }
                    for joint in description.joints
                },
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

    check_output_file(args.path, "path")
    description = model_description(args)
    text = mjcf_string(description) if args.format == "mjcf" else urdf_string(description)
    path = write_text_atomic(args.path, text)
    print(f"wrote {args.format.upper()} of {description.name} to {path}")
    if args.format == "mjcf":
        print(f"  view it: python -m mujoco.viewer --mjcf={path}")
    if args.json:
        emit_json({"model": description.name, "format": args.format, "path": str(path)})
    return 0


def _cmd_model_crosscheck(args: argparse.Namespace) -> int:
    from exostab.model.crosscheck import crosscheck_backends

    description = model_description(args)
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
        emit_json(
            {
                "model": description.name,
                "seeds": report.seeds,
                "errors": report.errors,
                "worst": report.worst,
                "passed": passed,
            }
        )
    return 0 if passed else 1


def register(commands: argparse._SubParsersAction) -> None:
    """Add ``model info|export|crosscheck`` to the subparsers object ``commands`` of the main parser."""
    model = commands.add_parser("model", help="inspect and export the exoskeleton model")
    model_commands = model.add_subparsers(dest="model_command", required=True)
    info = model_commands.add_parser("info", help="DOFs, masses per body, sensors")
    add_model_arguments(info)
    add_json(info)
    info.set_defaults(handler=_cmd_model_info)
    export = model_commands.add_parser("export", help="write the model as MJCF or URDF")
    add_model_arguments(export)
    export.add_argument("--format", choices=("mjcf", "urdf"), required=True)
    export.add_argument("path", help="output file")
    add_json(export)
    export.set_defaults(handler=_cmd_model_export)
    crosscheck = model_commands.add_parser(
        "crosscheck", help="MuJoCo vs Pinocchio vs adam agreement at random states (needs Pinocchio)"
    )
    add_model_arguments(crosscheck)
    crosscheck.add_argument(
        "--seeds", type=bounded_int(1, 100_000), default=20, help="number of random states"
    )
    crosscheck.add_argument("--tolerance", type=float, default=1e-9, help="pass threshold (relative)")
    add_json(crosscheck)
    crosscheck.set_defaults(handler=_cmd_model_crosscheck)
