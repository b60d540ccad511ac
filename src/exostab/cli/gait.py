"""``exostab gait optimize|check|import-frost|export-frost``: HZD gaits and FROST interop.

``optimize`` solves the full-order HZD collocation problem and writes a gait file; ``check``
verifies a gait independently (MuJoCo inverse dynamics); ``import-frost`` and ``export-frost``
convert between gait files and FROST Bezier YAML (AMBER layout).
:func:`register` adds the commands to the ``exostab`` parser (:mod:`exostab.cli.main`).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from exostab import __version__
from exostab.cli.common import (
    add_json,
    add_model_arguments,
    bounded_int,
    emit_json,
    gait_path,
    load_gait_argument,
    model_description,
)
from exostab.output_paths import check_output_dir, check_output_file


def _cmd_gait_optimize(args: argparse.Namespace) -> int:
    from dataclasses import asdict

    from exostab.gait.gait_file import save_gait
    from exostab.gait.settings import load_gait_config

    check_output_file(args.out)
    description = model_description(args)
    constraints, transcription = load_gait_config(args.config)
    if args.quiet:
        from dataclasses import replace

        transcription = replace(transcription, print_level=0)
    warm_start = load_gait_argument(args.warm_start, description) if args.warm_start else None
    provenance = {
        "command": "exostab " + " ".join(sys.argv[1:])
        if sys.argv and sys.argv[0].endswith("exostab")
        else "exostab gait optimize",
        "config_file": str(args.config) if args.config else None,
        "constraints": {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(constraints).items()},
        "transcription": asdict(transcription),
        "warm_start": args.warm_start,
        "derivatives": args.derivatives,
        "exostab_version": __version__,
    }
    # Imported once every input is valid (CasADi and SciPy take ≈ 1 s to load).
    from exostab.gait.collocation import optimize_gait

    result = optimize_gait(
        description, constraints, transcription, warm_start, provenance, derivatives=args.derivatives
    )
    print(f"gait optimisation: {result.status} after {result.iterations} iterations")
    violation = result.max_violation
    print(f"  cost {result.cost:.6g} ({transcription.cost}), max constraint violation {violation:.2e}")
    print(f"  build {result.build_time:.2f} s, solve {result.solve_time:.2f} s")
    if result.success or args.save_failed:
        path = save_gait(result.gait, args.out)
        print(f"  wrote {path}")
    else:
        print("  not written (solver did not converge; --save-failed writes it anyway)")
    if args.json:
        emit_json(
            {
                "status": result.status,
                "success": result.success,
                "iterations": result.iterations,
                "cost": result.cost,
                "max_violation": result.max_violation,
                "build_time": result.build_time,
                "solve_time": result.solve_time,
                "out": str(args.out) if (result.success or args.save_failed) else None,
            }
        )
    return 0 if result.success else 1


def _cmd_gait_check(args: argparse.Namespace) -> int:
    from exostab.gait.check import check_gait, format_report, plot_gait_check

    if args.plot:
        check_output_dir(args.plot, "--plot")
    description = model_description(args)
    gait = load_gait_argument(args.gait, description)
    report = check_gait(gait, description, samples=args.samples)
    print(f"gait check of {gait_path(args.gait)} on {description.name} ({args.samples} samples per step)")
    print(format_report(report))
    figures = plot_gait_check(report, Path(args.plot)) if args.plot else []
    for figure in figures:
        print(f"  wrote {figure}")
    if args.json:
        emit_json(
            {
                "gait": str(gait_path(args.gait)),
                "passed": report.passed,
                "items": [
                    {
                        "name": i.name,
                        "domain": i.domain,
                        "value": i.value,
                        "limit": i.limit,
                        "margin": i.margin,
                        "relative_margin": i.relative_margin if math.isfinite(i.relative_margin) else None,
                        "active": i.active,
                        "passed": i.passed,
                        "unit": i.unit,
                    }
                    for i in report.items
                ],
                "thin_margins": [i.name for i in report.thin_margins()],
                "figures": [str(f) for f in figures],
            }
        )
    return 0 if report.passed else 1


def _cmd_gait_import_frost(args: argparse.Namespace) -> int:
    from exostab.gait.frost import load_frost_yaml
    from exostab.gait.gait_file import save_gait

    check_output_file(args.out)
    description = model_description(args)
    gait = load_frost_yaml(args.yaml, description)
    path = save_gait(gait, args.out)
    print(
        f"imported FROST gait {args.yaml} (step {gait.step_length:.3f} m x {gait.step_width:.3f} m, "
        f"{gait.domains[0].step_duration:.3f} s) → {path}"
    )
    if args.json:
        emit_json({"out": str(path), "step_length": gait.step_length, "step_width": gait.step_width})
    return 0


def _cmd_gait_export_frost(args: argparse.Namespace) -> int:
    from exostab.gait.frost import save_frost_yaml

    check_output_file(args.out)
    description = model_description(args)
    gait = load_gait_argument(args.gait, description)
    path = save_frost_yaml(gait, args.out, description)
    print(f"exported {gait_path(args.gait)} as FROST Bezier YAML → {path}")
    if args.json:
        emit_json({"out": str(path)})
    return 0


def register(commands: argparse._SubParsersAction) -> None:
    """Add ``gait optimize|check|import-frost|export-frost`` to the subparsers object ``commands``."""
    gait = commands.add_parser("gait", help="HZD gait optimisation, checking and FROST interop")
    gait_commands = gait.add_subparsers(dest="gait_command", required=True)
    optimize = gait_commands.add_parser("optimize", help="solve the full-order HZD collocation problem")
    add_model_arguments(optimize)
    optimize.add_argument("--config", help="TOML file with [constraints] and [transcription] tables")
    optimize.add_argument("--out", required=True, help="gait file to write (JSON)")
    optimize.add_argument("--warm-start", help="gait file (or 'default') to start from")
    optimize.add_argument("--quiet", action="store_true", help="hide IPOPT's iteration log")
    optimize.add_argument("--save-failed", action="store_true", help="write the gait even if IPOPT fails")
    optimize.add_argument(
        "--derivatives",
        choices=("structured", "casadi"),
        default="structured",
        help="NLP derivatives: structured (assembled per point, cached on disk; default) or casadi "
        "(CasADi's own, slower); the same NLP",
    )
    add_json(optimize)
    optimize.set_defaults(handler=_cmd_gait_optimize)
    check = gait_commands.add_parser("check", help="verify a gait independently (MuJoCo inverse dynamics)")
    add_model_arguments(check)
    check.add_argument("gait", help="gait file, or 'default' for the shipped gait")
    check.add_argument("--samples", type=bounded_int(2, 100_000), default=200, help="samples per step")
    check.add_argument("--plot", help="directory for figures")
    add_json(check)
    check.set_defaults(handler=_cmd_gait_check)
    frost_in = gait_commands.add_parser("import-frost", help="FROST Bezier YAML (AMBER layout) → gait file")
    add_model_arguments(frost_in)
    frost_in.add_argument("yaml", help="FROST YAML file")
    frost_in.add_argument("--out", required=True, help="gait file to write")
    add_json(frost_in)
    frost_in.set_defaults(handler=_cmd_gait_import_frost)
    frost_out = gait_commands.add_parser("export-frost", help="gait file → FROST Bezier YAML (AMBER layout)")
    add_model_arguments(frost_out)
    frost_out.add_argument("gait", help="gait file, or 'default'")
    frost_out.add_argument("--out", required=True, help="YAML file to write")
    add_json(frost_out)
    frost_out.set_defaults(handler=_cmd_gait_export_frost)
