"""The ``exostab`` command line: argument parsing, file loading and printing only.

Every command that reports results takes ``--json`` and then prints one JSON object as its last
line of output.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

from exostab import __version__
from exostab.cli import gait, model, walk
from exostab.cli.common import (
    add_json,
    add_model_arguments,
    emit_json,
    model_description,
    progress_bar,
)
from exostab.cli.walk import PROFILE_CHOICES
from exostab.errors import ExostabError

__all__ = ["PROFILE_CHOICES", "build_parser", "main"]  # PROFILE_CHOICES: tests import it from here


def _add_experiment_arguments(parser: argparse.ArgumentParser) -> None:
    add_model_arguments(parser)
    parser.add_argument("--seed", type=int, default=0, help="seed of the random inputs (disturbances, gap)")
    parser.add_argument("--quick", action="store_true", help="short version (fewer seeds, shorter runs)")
    parser.add_argument(
        "--workers", type=int, default=None, help="processes for the walks (default: all CPUs)"
    )
    parser.add_argument(
        "--hips",
        default=None,
        help="walking experiments: the compensated controller also runs these hip components (on, or a "
        "comma list of hip_roll, hip_pitch, foot_placement; default off; lateral-push: its hip variant, "
        "default all three). The pose experiments ignore it",
    )


def _cmd_figure_impact_angle(args: argparse.Namespace) -> int:
    from exostab.experiments.impact_angle import write_impact_angle_figure

    description = model_description(args)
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
        emit_json(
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


def _experiment_context(args: argparse.Namespace, out_dir: Path, progress=None):
    from exostab.control.hip_regulator import canonical_hips
    from exostab.experiments.catalog import ExperimentContext

    return ExperimentContext(
        description=model_description(args),
        out_dir=out_dir,
        seed=args.seed,
        quick=args.quick,
        workers=args.workers,
        progress=progress,
        hips=None if args.hips is None else canonical_hips(args.hips),
    )


def _print_outcome(outcome) -> None:
    print(f"{outcome.name} ({outcome.paper}), {outcome.wall_time:.1f} s")
    for line in outcome.lines:
        print(f"  {line}")
    print(f"  paper: {outcome.claim}")
    print(f"  ours:  {outcome.result}")
    print(f"  verdict: {outcome.verdict} ({outcome.verdict_rule})")
    for path in (*outcome.figures, *outcome.files):
        print(f"  wrote {path}")


def _cmd_experiment(args: argparse.Namespace) -> int:
    from exostab.experiments.catalog import EXPERIMENTS, run_experiment

    name = args.experiment_command
    out_dir = Path(args.out or f"results/{name.replace('-', '_')}")
    bar = progress_bar(100, "%", f"{name}{' (quick)' if args.quick else ''}")

    def progress(fraction: float) -> None:
        bar.update(round(100 * fraction) - bar.n)

    outcome = run_experiment(name, _experiment_context(args, out_dir, progress))
    bar.close()
    _print_outcome(outcome)
    if args.json:
        emit_json(outcome.to_json() | {"title": EXPERIMENTS[name].title})
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    import time

    from exostab.errors import ConfigError
    from exostab.experiments.catalog import EXPERIMENTS, run_experiment
    from exostab.experiments.report import write_report

    names = [name for name, entry in EXPERIMENTS.items() if entry.in_reproduce]
    if args.only:
        names = [name.strip() for name in args.only.split(",") if name.strip()]
        unknown = [name for name in names if name not in EXPERIMENTS]
        if unknown:
            raise ConfigError(
                f"--only: unknown experiment {unknown[0]!r} (expected {', '.join(EXPERIMENTS)})"
            )
    out_dir = Path(args.out)
    costs = {name: EXPERIMENTS[name].quick_cost if args.quick else EXPERIMENTS[name].cost for name in names}
    total = sum(costs.values())
    bar = progress_bar(total, "s", "reproduce")
    outcomes = []
    start = time.perf_counter()
    done_before = 0.0
    for name in names:
        bar.set_description(f"reproduce: {name}")

        def progress(fraction: float, base=done_before, cost=costs[name]) -> None:
            bar.update(base + fraction * cost - bar.n)

        outcome = run_experiment(name, _experiment_context(args, out_dir / name.replace("-", "_"), progress))
        outcomes.append(outcome)
        done_before += costs[name]
        bar.update(done_before - bar.n)
    bar.close()
    command = (
        "exostab reproduce"
        + (" --quick" if args.quick else "")
        + (f" --only {args.only}" if args.only else "")
    )
    markdown, report_json = write_report(
        outcomes,
        out_dir,
        quick=args.quick,
        model=args.model,
        command=command,
        wall_time=time.perf_counter() - start,
    )
    header = f"{'experiment':<22}{'paper':<24}{'verdict':<17}{'time':>7}"
    print(header)
    print("-" * len(header))
    for outcome in outcomes:
        print(f"{outcome.name:<22}{outcome.paper:<24}{outcome.verdict:<17}{outcome.wall_time:>6.0f}s")
    print(f"wrote {markdown} and {report_json}")
    if args.json:
        emit_json(
            {
                "report": str(markdown),
                "report_json": str(report_json),
                "quick": args.quick,
                "verdicts": {o.name: o.verdict for o in outcomes},
                "experiments": [o.to_json() for o in outcomes],
            }
        )
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``exostab`` command."""
    parser = argparse.ArgumentParser(
        prog="exostab",
        description="Stabilization of exoskeletons through active ankle compensation (ATALANTE): model, HZD "
        "gaits, ankle controller and the paper's experiments in MuJoCo.",
    )
    parser.add_argument("--version", action="version", version=f"exostab {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    commands = parser.add_subparsers(dest="command", required=True)

    model.register(commands)

    gait.register(commands)

    walk.register(commands)

    experiment = commands.add_parser("experiment", help="the paper's experiments, one at a time")
    experiment_commands = experiment.add_subparsers(dest="experiment_command", required=True)
    from exostab.experiments.catalog import EXPERIMENTS

    for name, entry in EXPERIMENTS.items():
        sub = experiment_commands.add_parser(name, help=entry.title)
        _add_experiment_arguments(sub)
        sub.add_argument("--out", help=f"output directory (default results/{name.replace('-', '_')})")
        add_json(sub)
        sub.set_defaults(handler=_cmd_experiment)
    reproduce = commands.add_parser(
        "reproduce",
        help="run every experiment and write a report (Markdown + PNGs) beside the paper's claims",
    )
    _add_experiment_arguments(reproduce)
    reproduce.add_argument("--out", default="results/reproduce", help="report directory")
    reproduce.add_argument("--only", help="comma list of experiments (default: all)")
    add_json(reproduce)
    reproduce.set_defaults(handler=_cmd_reproduce)

    from exostab.cli import campaign

    campaign.register(commands)

    figure = commands.add_parser("figure", help="figures of the paper's analyses")
    figure_commands = figure.add_subparsers(dest="figure_command", required=True)
    impact = figure_commands.add_parser("impact-angle", help="COM velocity vs impact angle (Fig. 5)")
    add_model_arguments(impact)
    impact.add_argument("--out", default="results/impact_angle", help="output directory")
    impact.add_argument("--max-angle", type=float, default=10.0, help="angle range ± in degrees")
    add_json(impact)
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
