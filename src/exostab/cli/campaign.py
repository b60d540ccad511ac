"""``exostab campaign run|report``: robustness campaigns from the command line.

:func:`register` adds the commands to the ``exostab`` parser (:mod:`exostab.cli.main`).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from exostab.cli.common import add_json, emit_json, progress_bar
from exostab.output_paths import check_output_dir

INTERRUPTED = 130
"""Exit code after Ctrl-C (the finished rows are kept)."""


def _require_campaign_extra() -> None:
    """A one-line error instead of a traceback when pandas/pyarrow are missing."""
    import importlib.util

    from exostab.errors import ConfigError

    missing = [name for name in ("pandas", "pyarrow") if importlib.util.find_spec(name) is None]
    if missing:
        raise ConfigError(
            f"campaign: needs {' and '.join(missing)} (pip install 'exostab[campaign]', or '.[campaign]')"
        )


def _cmd_run(args: argparse.Namespace) -> int:
    _require_campaign_extra()
    from exostab.campaign.report import format_report, summarize_results
    from exostab.campaign.runner import run_campaign
    from exostab.campaign.spec import load_campaign_spec
    from exostab.campaign.store import read_manifest, read_results

    # The spec and the output folder are checked before anything is written.
    check_output_dir(args.out)
    spec = load_campaign_spec(args.spec)
    bar = None

    def progress(done: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            bar = progress_bar(total, "rollout", f"campaign {spec.name}", initial=done)
        else:
            bar.update(done - bar.n)

    try:
        summary = run_campaign(
            spec,
            args.out,
            workers=args.workers or os.cpu_count() or 1,
            backend=args.backend,
            address=args.address,
            flush_rows=args.flush_rows,
            retry_errors=args.retry_errors,
            progress=progress,
        )
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        print(f"campaign {spec.name}: interrupted; the finished rows are in {args.out}: rerun to resume")
        return INTERRUPTED
    if bar is not None:
        bar.close()
    print(
        f"campaign {spec.name} ({spec.short_hash}): {summary.already_done + summary.ran} of {summary.total} "
        f"rollouts done ({summary.already_done} before, {summary.ran} now, {summary.errors} errors) "
        f"in {summary.wall_time:.1f} s ({summary.rate:.2f} rollouts/s, {summary.backend}, "
        f"{summary.workers} workers)"
    )
    report = summarize_results(read_results(args.out), read_manifest(args.out))
    print(format_report(report))
    print(f"  results: {Path(args.out) / 'parts'}; plots: exostab campaign report {args.out}")
    if args.json:
        emit_json(
            {
                "name": spec.name,
                "spec_hash": spec.content_hash,
                "out": str(args.out),
                "total": summary.total,
                "already_done": summary.already_done,
                "ran": summary.ran,
                "errors": summary.errors,
                "wall_time": summary.wall_time,
                "rate": summary.rate,
                "backend": summary.backend,
                "workers": summary.workers,
                "complete": summary.complete,
            }
        )
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    _require_campaign_extra()
    from exostab.campaign.report import format_report, write_report

    if args.out:
        check_output_dir(args.out)
    report, paths = write_report(args.dir, args.out)
    print(format_report(report))
    for path in paths:
        print(f"  wrote {path}")
    if args.json:
        emit_json({**report.to_dict(), "files": [str(path) for path in paths]})
    return 0


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer ≥ 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer ≥ 1, got {text!r}")
    return value


def _add_commands(commands) -> None:
    run = commands.add_parser("run", help="run (or resume) a campaign: one Parquet row per rollout")
    run.add_argument("spec", help="campaign TOML file (see docs/campaigns.md)")
    run.add_argument("--out", required=True, help="results directory (rerun the same command to resume)")
    run.add_argument(
        "--workers", type=_positive_int, default=None, help="parallel rollouts (default: all CPUs)"
    )
    run.add_argument(
        "--backend",
        choices=("local", "threads", "ray"),
        default="local",
        help="local process pool, a thread pool in this process, or Ray",
    )
    run.add_argument("--address", help="Ray cluster address (default: start a local Ray instance)")
    run.add_argument(
        "--flush-rows", type=_positive_int, default=20, help="rows per part file (also flushed every 30 s)"
    )
    run.add_argument("--retry-errors", action="store_true", help="rerun rollouts whose row is an error")
    add_json(run)
    run.set_defaults(handler=_cmd_run)
    report = commands.add_parser("report", help="summary table per variant and plots of a results directory")
    report.add_argument("dir", help="results directory of `campaign run`")
    report.add_argument("--out", help="directory for plots and summaries (default DIR/report)")
    add_json(report)
    report.set_defaults(handler=_cmd_report)


def register(commands) -> None:
    """Add ``campaign run|report`` to the subparsers object ``commands`` of the main parser."""
    campaign = commands.add_parser("campaign", help="robustness campaigns: seeded Monte Carlo walks")
    campaign_commands = campaign.add_subparsers(dest="campaign_command", required=True)
    _add_commands(campaign_commands)
