"""``exostab experiment NAME`` and ``exostab reproduce``: the paper's experiments.

``experiment`` runs one entry of :data:`exostab.experiments.catalog.EXPERIMENTS` (one subcommand
per entry) and prints its outcome beside the paper's claim; ``reproduce`` runs every entry (or
``--only`` some) and writes a report (Markdown + PNGs).
:func:`register` adds the commands to the ``exostab`` parser (:mod:`exostab.cli.main`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from exostab.cli.common import (
    HIP_CHOICES,
    MAX_SEED,
    MAX_WORKERS,
    add_controller_argument,
    add_json,
    add_model_arguments,
    bounded_int,
    emit_json,
    load_controller_argument,
    model_description,
    progress_bar,
)
from exostab.output_paths import check_output_dir


def _add_experiment_arguments(parser: argparse.ArgumentParser) -> None:
    add_model_arguments(parser)
    parser.add_argument(
        "--seed",
        type=bounded_int(0, MAX_SEED),
        default=0,
        help="seed of the random inputs (disturbances, gap)",
    )
    parser.add_argument("--quick", action="store_true", help="short version (fewer seeds, shorter runs)")
    parser.add_argument(
        "--workers",
        type=bounded_int(1, MAX_WORKERS),
        default=None,
        help="processes for the walks (default: all CPUs)",
    )
    parser.add_argument(
        "--hips",
        default=None,
        help="walking experiments: the compensated controller also runs these hip components (on, or a "
        f"comma list of {HIP_CHOICES}; default off; lateral-push: its hip variant, default "
        "hip_roll,hip_pitch,foot_placement). The pose experiments ignore it",
    )
    add_controller_argument(
        parser,
        "walking experiments: a controller TOML (exostab walk --controller) for the compensated "
        "controller: its hips (unless --hips is given) and gains",
    )


def _experiment_context(args: argparse.Namespace, out_dir: Path, progress=None):
    from exostab.control.hip_regulator import canonical_hips
    from exostab.errors import ConfigError
    from exostab.experiments.catalog import ExperimentContext

    loaded = load_controller_argument(args)
    if loaded.ankle not in (None, "on"):
        raise ConfigError(
            f'--controller {args.controller}: ankle: expected "on" (the experiments\' compensated '
            f"controller runs every ankle component), got {loaded.ankle!r}"
        )
    return ExperimentContext(
        description=model_description(args),
        out_dir=out_dir,
        seed=args.seed,
        quick=args.quick,
        workers=args.workers,
        progress=progress,
        hips=None if args.hips is None else canonical_hips(args.hips),
        controller=args.controller,
        overrides=tuple(loaded.overrides.items()),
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
    out_dir = check_output_dir(args.out or f"results/{name.replace('-', '_')}")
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
    out_dir = check_output_dir(args.out)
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


def register(commands: argparse._SubParsersAction) -> None:
    """Add ``experiment NAME`` and ``reproduce`` to the subparsers object ``commands`` of the main parser."""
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
