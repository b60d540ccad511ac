"""The plain-text table of a gait check report (what ``exostab gait check`` prints)."""

from __future__ import annotations

import math

from exostab.gait.check.report import GaitCheckReport


def format_report(report: GaitCheckReport) -> str:
    """A plain-text table of the items (name, domain, value, limit, margin, margin as a % of
    the limit's scale, unit, whether the optimum presses the limit, ok)."""
    header = ("item", "domain", "value", "limit", "margin", "margin %", "unit", "active", "ok")
    rows = [
        (
            item.name,
            item.domain,
            f"{item.value:.4g}",
            f"{item.limit:.4g}",
            f"{item.margin:.3g}",
            f"{100 * item.relative_margin:.1f}" if math.isfinite(item.relative_margin) else "-",
            item.unit,
            {True: "yes", False: "no", None: "-"}[item.active],
            "ok" if item.passed else "FAIL",
        )
        for item in report.items
    ]
    widths = [max(len(row[column]) for row in (header, *rows)) for column in range(len(header))]
    lines = ["  ".join(cell.ljust(width) for cell, width in zip(header, widths, strict=True)).rstrip()]
    lines.append("  ".join("-" * width for width in widths))
    for row, item in zip(rows, report.items, strict=True):
        line = "  ".join(cell.ljust(width) for cell, width in zip(row, widths, strict=True)).rstrip()
        if not item.passed and item.detail:
            line += f"   ({item.detail})"
        lines.append(line)
    failed = sum(not item.passed for item in report.items)
    verdict = "PASSED" if report.passed else f"FAILED ({failed} of {len(report.items)} items)"
    lines.append("")
    lines.append(
        f"{verdict}; cycle-closing reset shifted the base by "
        f"({report.step_shift[0]:.4f}, {report.step_shift[1]:.4f}) m"
    )
    thin = report.thin_margins()
    lines.append(
        "inequalities not active at the optimum with under 5 % margin: "
        + (", ".join(f"{item.name} ({100 * item.relative_margin:.1f} %)" for item in thin) or "none")
    )
    if not report.model_matches:
        lines.append("note: the gait was made for a different model (content hash differs)")
    return "\n".join(lines)
