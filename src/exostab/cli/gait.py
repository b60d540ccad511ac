"""``exostab gait optimize|check|library|torso-family|import-frost|export-frost``: HZD gaits and
FROST interop.

``optimize`` solves the full-order HZD collocation problem and writes a gait file; ``check``
verifies a gait independently (MuJoCo inverse dynamics); ``library`` solves patient-tailored
gaits over a grid (:mod:`exostab.gait.tailoring`); ``torso-family`` re-solves one gait for
heavier user torsos (:mod:`exostab.gait.torso_family`); ``import-frost`` and ``export-frost``
convert between gait files and FROST Bezier YAML (AMBER layout).
:func:`register` adds the commands to the ``exostab`` parser (:mod:`exostab.cli.main`).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from exostab.cli.common import (
    PATIENT_MODEL,
    add_json,
    add_model_arguments,
    bounded_int,
    emit_json,
    gait_path,
    load_gait_argument,
    model_description,
    progress_bar,
)
from exostab.output_paths import check_output_dir, check_output_file

if TYPE_CHECKING:
    from exostab.model.description import ExoDescription


def _command_line(command: str) -> str:
    """The command as typed (``exostab gait ...``), or ``exostab gait <command>`` when run
    otherwise (``python -m``, tests)."""
    if sys.argv and sys.argv[0].endswith("exostab"):
        return "exostab " + " ".join(sys.argv[1:])
    return f"exostab gait {command}"


def command_model_record(args: argparse.Namespace, description: ExoDescription) -> dict[str, Any]:
    """The provenance ``model`` entry of the model the ``--model`` arguments selected."""
    from exostab.gait.provenance import model_record

    if args.model == PATIENT_MODEL:
        return model_record(description, args.model, user_mass=args.user_mass, user_height=args.user_height)
    return model_record(description, args.model)


def _cmd_gait_optimize(args: argparse.Namespace) -> int:
    from exostab.gait.gait_file import save_gait
    from exostab.gait.provenance import gait_provenance
    from exostab.gait.settings import load_gait_config

    check_output_file(args.out)
    description = model_description(args)
    constraints, transcription = load_gait_config(args.config)
    if args.quiet:
        from dataclasses import replace

        transcription = replace(transcription, print_level=0)
    warm_start = load_gait_argument(args.warm_start, description) if args.warm_start else None
    provenance = gait_provenance(
        command_model_record(args, description),
        constraints,
        transcription,
        _command_line("optimize"),
        config_file=str(args.config) if args.config else None,
        warm_start=args.warm_start,
        derivatives=args.derivatives,
    )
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


DEFAULT_LIBRARY_USERS = "50:1.60,65.8:1.75,90:1.90"
"""``gait library --users`` default: a light, the reference (145 lb) and a heavy user."""


def _number_list(text: str, what: str) -> list[float]:
    values = []
    for item in text.split(","):
        try:
            value = float(item)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {item.strip()!r} in {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"expected {what}, got {item.strip()!r} in {text!r}")
        values.append(value)
    return values


def user_list(text: str) -> tuple[tuple[float, float], ...]:
    """An argparse ``type``: ``MASS:HEIGHT[,MASS:HEIGHT...]`` in [kg] and [m], each within the
    patient model's ranges, no user twice."""
    from exostab.model.patient import HEIGHT_RANGE, MASS_RANGE

    what = "MASS:HEIGHT pairs (kg:m) separated by commas, e.g. 50:1.60,90:1.90"
    users = []
    for item in text.split(","):
        parts = item.split(":")
        if len(parts) != 2:
            raise argparse.ArgumentTypeError(f"expected {what}, got {item.strip()!r}")
        mass, height = _number_list(f"{parts[0]},{parts[1]}", what)
        for label, value, (low, high), unit in (
            ("mass", mass, MASS_RANGE, "kg"),
            ("height", height, HEIGHT_RANGE, "m"),
        ):
            if not low <= value <= high:
                raise argparse.ArgumentTypeError(
                    f"expected a user {label} in [{low:g}, {high:g}] {unit}, "
                    f"got {value:g} in {item.strip()!r}"
                )
        users.append((mass, height))
    if len(set(users)) != len(users):
        raise argparse.ArgumentTypeError(f"expected distinct users, got {text!r}")
    return tuple(users)


def _bounded_list(key: str, unit: str) -> Callable[[str], tuple[float, ...]]:
    """An argparse ``type``: comma-separated distinct numbers within the optimiser config's
    bounds of ``key`` (:data:`exostab.gait.settings.BOUNDS`; a duration must be > 0)."""

    def parse(text: str) -> tuple[float, ...]:
        from exostab.gait.settings import BOUNDS

        low, high = BOUNDS[key]
        positive = key == "step_duration"
        interval = f"(0, {high:g}]" if positive else f"[{low:g}, {high:g}]"
        values = _number_list(text, f"numbers in {interval} {unit} separated by commas")
        for value in values:
            if not low <= value <= high or (positive and value <= 0):
                raise argparse.ArgumentTypeError(f"expected numbers in {interval} {unit}, got {value:g}")
        if len(set(values)) != len(values):
            raise argparse.ArgumentTypeError(f"expected distinct numbers, got {text!r}")
        return tuple(values)

    return parse


def format_library_table(rows: list[dict[str, Any]]) -> str:
    """The library's table: one row per grid point (the index's entries)."""
    header = (
        f"{'user [kg/m]':>12}{'L [m]':>8}{'T [s]':>7}  {'status':<24}{'iter':>5}{'cost':>11}"
        f"{'build [s]':>10}{'solve [s]':>10}{'check':>7}  file"
    )
    lines = [header, "-" * len(header)]
    for row in rows:
        cost = f"{row['cost']:.5g}" if row["cost"] is not None else "-"
        verdict = {True: "ok", False: "FAIL", None: "-"}[row["check_passed"]]
        lines.append(
            f"{row['user_mass']:>6g}/{row['user_height']:<5g}{row['step_length']:>8.3f}"
            f"{row['step_duration']:>7.2f}  {row['status'][:23]:<24}{row['iterations']:>5}{cost:>11}"
            f"{row['build_time']:>10.1f}{row['solve_time']:>10.1f}{verdict:>7}  {row['file'] or '-'}"
        )
        for failing in row["check_failing"]:
            lines.append(f"{'':>12}  check fails: {failing}")
    return "\n".join(lines)


def _cmd_gait_library(args: argparse.Namespace) -> int:
    from exostab.gait.settings import load_gait_config
    from exostab.gait.tailoring import LibraryGrid

    out_dir = check_output_dir(args.out)
    constraints, transcription = load_gait_config(args.config)
    grid = LibraryGrid(users=args.users, step_lengths=args.step_lengths, step_durations=args.durations)
    seed = None
    if args.warm_start != "none":
        from exostab.gait.gait_file import load_gait
        from exostab.model.description import load_description

        # Any gait of the 12-joint exoskeleton seeds the first solve (a patient model has the
        # same joints as atalante_loaded).
        seed = load_gait(gait_path(args.warm_start), load_description().joint_names)
    points = grid.points()
    print(
        f"gait library: {len(grid.users)} users x {len(grid.step_lengths)} step lengths x "
        f"{len(grid.step_durations)} durations = {len(points)} gaits on the patient model -> {out_dir}"
    )
    bar = progress_bar(len(points), "gait", "gait library")

    def progress(done: int, _total: int, _entry: Any) -> None:
        bar.update(done - bar.n)

    # Imported once every input is valid (CasADi and SciPy take ≈ 1 s to load).
    from exostab.gait.tailoring import solve_library

    result = solve_library(
        grid,
        out_dir,
        constraints,
        transcription,
        seed,
        command=_command_line("library"),
        config_file=str(args.config) if args.config else None,
        seed_label=None if seed is None else str(gait_path(args.warm_start)),
        derivatives=args.derivatives,
        progress=progress,
        check=not args.no_check,
    )
    bar.close()
    rows = [entry.as_dict() for entry in result.entries]
    print(format_library_table(rows))
    failed = len(rows) - result.solved
    unchecked = sum(row["check_passed"] is False for row in rows)
    print(
        f"  {result.solved} of {len(rows)} converged ({failed} failed), {unchecked} converged but fail the "
        f"independent check, in {result.total_time:.1f} s; wrote {result.index}"
    )
    if args.json:
        emit_json(
            {
                "out": str(out_dir),
                "index": str(result.index),
                "solved": result.solved,
                "failed": failed,
                "check_failed": unchecked,
                "total_time_s": result.total_time,
                "entries": rows,
            }
        )
    return 0 if failed == 0 else 1


def _cmd_gait_torso_family(args: argparse.Namespace) -> int:
    from exostab.gait.torso_family import DEFAULT_SCALES, check_scales, gait_problem_settings

    out_dir = check_output_dir(args.out)
    description = model_description(args)
    gait = load_gait_argument(args.gait, description)
    scales = check_scales(args.scales if args.scales is not None else DEFAULT_SCALES)
    gait_problem_settings(gait)  # a gait without its settings stops here, before CasADi loads
    print(
        f"torso family: {args.gait} re-solved for torso mass x {', '.join(f'{s:g}' for s in scales)} "
        f"on {description.name} -> {out_dir}"
    )
    bar = progress_bar(len(scales), "gait", "torso family")
    from exostab.gait.torso_family import solve_torso_family

    family = solve_torso_family(
        description,
        gait,
        str(args.gait),
        out_dir,
        scales,
        command=_command_line("torso-family"),
        progress=lambda _member: bar.update(1),
    )
    bar.close()
    print(f"{'torso mass x':>12}  {'status':<22} {'iterations':>10} {'solve s':>8}  file")
    for member in family.members:
        print(
            f"{member.torso_mass_scale:>12g}  {member.status:<22} {member.iterations:>10} "
            f"{member.solve_time:>8.1f}  {member.file or '-'}"
        )
    failed = sum(not member.usable for member in family.members)
    usable = len(family.members) - failed
    print(f"  {usable} of {len(family.members)} usable; wrote {out_dir / 'family.json'}")
    if args.json:
        emit_json({"out": str(out_dir), "failed": failed, **family.summary()})
    return 0 if failed == 0 else 1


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
    """Add ``gait optimize|check|library|torso-family|import-frost|export-frost`` to the subparsers
    object ``commands``."""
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
        choices=("structured", "compiled", "casadi"),
        default="structured",
        help="NLP derivatives: structured (assembled per point, cached on disk; default), compiled "
        "(the same compiled to C once per problem, ~2 min the first time, then 2-3.5x faster per "
        "iteration; needs a C compiler, else structured) or casadi (CasADi's own, slower); the same NLP",
    )
    add_json(optimize)
    optimize.set_defaults(handler=_cmd_gait_optimize)
    check = gait_commands.add_parser("check", help="verify a gait independently (MuJoCo inverse dynamics)")
    add_model_arguments(check)
    check.add_argument("gait", help="gait file, or 'default' for the shipped gait")
    check.add_argument("--samples", type=bounded_int(2, 100_000), default=200, help="samples per step")
    check.add_argument("--plot", "--out", dest="plot", help="directory for figures (PNG)")
    add_json(check)
    check.set_defaults(handler=_cmd_gait_check)
    library = gait_commands.add_parser(
        "library", help="patient-tailored gaits over a grid of users x step lengths x durations"
    )
    library.add_argument("--out", required=True, help="folder of the gait files and index.json")
    library.add_argument("--config", help="TOML file with [constraints] and [transcription] tables")
    library.add_argument(
        "--users",
        type=user_list,
        default=user_list(DEFAULT_LIBRARY_USERS),
        help=f"MASS:HEIGHT pairs in kg:m (patient model; default {DEFAULT_LIBRARY_USERS})",
    )
    library.add_argument(
        "--step-lengths",
        type=_bounded_list("step_length", "m"),
        default=(0.12,),
        help="step lengths in m, comma-separated (default 0.12)",
    )
    library.add_argument(
        "--durations",
        type=_bounded_list("step_duration", "s"),
        default=(1.0,),
        help="step durations in s, comma-separated (default 1.0)",
    )
    library.add_argument(
        "--warm-start",
        default="default",
        help="gait file seeding the first solve ('default': the shipped gait; 'none': the kinematic guess)",
    )
    library.add_argument(
        "--derivatives",
        choices=("structured", "compiled", "casadi"),
        default="structured",
        help="as for optimize",
    )
    library.add_argument(
        "--no-check", action="store_true", help="skip the independent check of each gait (≈ 5 s each)"
    )
    add_json(library)
    library.set_defaults(handler=_cmd_gait_library)
    family = gait_commands.add_parser(
        "torso-family",
        help="re-solve a gait's own problem for heavier user torsos (walk it with --torso-family)",
    )
    add_model_arguments(family)
    family.add_argument(
        "--gait", default="paper", help="gait file, 'default' or 'paper' (default: paper) to re-solve"
    )
    family.add_argument("--out", required=True, help="folder of the gait files and family.json")
    family.add_argument(
        "--scales",
        type=lambda text: _number_list(text, "torso mass factors separated by commas"),
        default=None,  # torso_family.DEFAULT_SCALES, imported with the command
        help="torso mass factors, comma-separated, 1 among them (default 1,1.05,1.1,1.15,1.2)",
    )
    add_json(family)
    family.set_defaults(handler=_cmd_gait_torso_family)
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
