"""The reproduction report: one Markdown file next to the experiments' PNGs, with the paper's
claim, our figure, our numbers and the verdict for each experiment, plus ``report.json``."""

from __future__ import annotations

import datetime
import json
import os
from pathlib import Path

from exostab import __version__
from exostab.atomic_io import write_text_atomic
from exostab.experiments.catalog import MATCH, NO_MATCH, PARTIAL, ExperimentOutcome

_BADGE = {MATCH: "✅ matches", PARTIAL: "🟡 partly matches", NO_MATCH: "❌ does not match"}


def _relative(path: str, root: Path) -> str:
    return os.path.relpath(Path(path).resolve(), root.resolve()).replace(os.sep, "/")


def write_report(
    outcomes: list[ExperimentOutcome],
    out_dir: Path,
    *,
    quick: bool,
    model: str,
    command: str,
    wall_time: float,
) -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.json`` into ``out_dir``; returns both paths.

    wall_time: total duration [s]; command: the command line that produced the report.
    """
    counts = {verdict: sum(o.verdict == verdict for o in outcomes) for verdict in (MATCH, PARTIAL, NO_MATCH)}
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        "# Reproduction report: Stabilization of Exoskeletons through Active Ankle Compensation",
        "",
        f"Generated {stamp} by exostab {__version__} with `{command}` "
        f"({'quick size' if quick else 'full size'}, model `{model}`, {wall_time / 60:.1f} min).",
        "Everything here is simulation (MuJoCo); the paper's hardware results are compared against the "
        "`hardware` reality-gap profile. Each verdict follows from the numbers by the rule stated under it.",
        "",
        f"**{counts[MATCH]} match, {counts[PARTIAL]} partly match, {counts[NO_MATCH]} do not match** "
        f"(of {len(outcomes)} experiments).",
        "",
        "| experiment | paper | the paper says | we measured | verdict |",
        "|---|---|---|---|---|",
    ]
    for o in outcomes:
        badge = _BADGE.get(o.verdict, o.verdict)
        lines.append(f"| [{o.name}](#{o.name}) | {o.paper} | {o.claim} | {o.result} | {badge} |")
    for o in outcomes:
        lines += [
            "",
            f"## {o.name}",
            "",
            f"*{o.paper}.* **The paper:** {o.claim}.",
            "",
            f"**We measured:** {o.result}.",
            "",
            f"**Verdict: {_BADGE.get(o.verdict, o.verdict)}** — rule: {o.verdict_rule}.",
            "",
        ]
        if o.lines:
            lines += ["```", *o.lines, "```", ""]
        for figure in o.figures:
            lines.append(f"![{o.name}]({_relative(figure, out_dir)})")
            lines.append("")
        for extra in o.files:
            lines.append(f"Data: [`{Path(extra).name}`]({_relative(extra, out_dir)})")
            lines.append("")
        lines.append(f"Rerun: `{o.command}` ({o.wall_time:.0f} s here).")
    markdown = out_dir / "report.md"
    write_text_atomic(markdown, "\n".join(lines) + "\n")
    payload = {
        "exostab": __version__,
        "generated": stamp,
        "command": command,
        "quick": quick,
        "model": model,
        "wall_time": wall_time,
        "counts": counts,
        "experiments": [o.to_json() for o in outcomes],
    }
    report_json = out_dir / "report.json"
    write_text_atomic(report_json, json.dumps(payload, indent=1, sort_keys=True, default=float) + "\n")
    return markdown, report_json
