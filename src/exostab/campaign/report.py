"""Campaign report: per-variant summary, paired comparison, plots.

Per-rollout quantities (steps, RMS errors, COP metrics) are summarised by their median over
the variant's rollouts.

Success means the rollout walked the spec's horizon without falling. Rows with status
``error`` are counted apart and left out of every rate. Confidence intervals are Wilson score
intervals at 95 % (sound for small counts and for rates near 0 or 1, where the normal
approximation is not).

Figures (:func:`write_report`):

- ``survival.png``: fraction of rollouts still walking after s completed steps, per variant;
- ``success_vs_parameters.png``: success rate (with its interval) per bin of each sampled
  parameter and of the push impulse, per variant;
- ``variant_vs_variant.png``: steps walked by each variant against the first variant's, seed
  by seed (the variants see the same disturbances for the same seed index).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from exostab.atomic_io import write_text_atomic
from exostab.campaign.rollout import STATUS_OK
from exostab.campaign.spec import PARAMETERS
from exostab.campaign.store import read_manifest, read_results

Z_95 = 1.959963984540054
"""Standard normal quantile of the two-sided 95 % interval."""


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval (low, high) of a binomial rate; (0, 1) without trials."""
    if trials == 0:
        return 0.0, 1.0
    p = successes / trials
    denominator = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class VariantStats:
    """One variant: rollouts with a row, errors, successes, success rate and its 95 % Wilson
    interval [-], steps walked median / min, falls, fall reasons (kind → count), medians of
    time to fall [s] (falls only), pelvis roll/pitch RMS [deg], single-support COP excursion
    max and 95th percentile [-] and time with the COP at the sole's edge [s]."""

    variant: str
    components: str
    rollouts: int
    errors: int
    successes: int
    success_rate: float
    success_low: float
    success_high: float
    steps_median: float
    steps_min: int
    falls: int
    fall_kinds: dict[str, int]
    time_to_fall_median: float
    pelvis_roll_rms_deg: float
    pelvis_pitch_rms_deg: float
    max_cop_excursion: float
    cop_excursion_p95: float
    cop_edge_time: float


@dataclass(frozen=True)
class PairedStats:
    """``variant`` against ``baseline`` on the seeds where both have a valid row: pairs;
    success in both / only the variant / only the baseline / neither; seeds where the variant
    walked more / fewer / as many steps; median step difference (variant − baseline)."""

    baseline: str
    variant: str
    pairs: int
    both: int
    only_variant: int
    only_baseline: int
    neither: int
    more_steps: int
    fewer_steps: int
    same_steps: int
    median_step_difference: float


@dataclass(frozen=True)
class CampaignReport:
    """The report of a results directory."""

    name: str
    spec_hash: str
    horizon_steps: int
    rollouts_expected: int
    rows: int
    variants: tuple[VariantStats, ...]
    paired: tuple[PairedStats, ...]
    parameters: tuple[str, ...] = field(default_factory=tuple)

    @property
    def complete(self) -> bool:
        """Every rollout has a row."""
        return self.rows >= self.rollouts_expected

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (NaN → None)."""

        def clean(value: Any) -> Any:
            if isinstance(value, float) and not math.isfinite(value):
                return None
            if isinstance(value, dict):
                return {k: clean(v) for k, v in value.items()}
            if isinstance(value, list | tuple):
                return [clean(v) for v in value]
            return value

        return clean({**asdict(self), "complete": self.complete})


def _median(values) -> float:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return float(np.median(values)) if values.size else math.nan


def summarize_results(frame, manifest: dict[str, Any]) -> CampaignReport:
    """The report of the rows in ``frame`` (from :func:`~exostab.campaign.store.read_results`)."""
    variants_order = list(manifest["variants"])
    components = {v["name"]: v["components"] for v in manifest["spec"]["variants"]}
    stats = []
    for name in variants_order:
        rows = frame[frame["variant"] == name]
        valid = rows[rows["status"] == STATUS_OK]
        successes = int(valid["reached_horizon"].sum())
        low, high = wilson_interval(successes, len(valid))
        falls = valid[valid["fell"]]
        stats.append(
            VariantStats(
                variant=name,
                components=components.get(name, ""),
                rollouts=len(rows),
                errors=int((rows["status"] != STATUS_OK).sum()),
                successes=successes,
                success_rate=successes / len(valid) if len(valid) else math.nan,
                success_low=low,
                success_high=high,
                steps_median=_median(valid["steps_walked"]),
                steps_min=int(valid["steps_walked"].min()) if len(valid) else -1,
                falls=len(falls),
                fall_kinds={str(k): int(v) for k, v in falls["fall_kind"].value_counts().items()},
                time_to_fall_median=_median(falls["time_to_fall"]),
                pelvis_roll_rms_deg=_median(valid["pelvis_roll_rms_deg"]),
                pelvis_pitch_rms_deg=_median(valid["pelvis_pitch_rms_deg"]),
                max_cop_excursion=_median(valid["max_cop_excursion"]),
                cop_excursion_p95=_median(valid["cop_excursion_p95"]),
                cop_edge_time=_median(valid["cop_edge_time"]),
            )
        )
    paired = []
    valid = frame[frame["status"] == STATUS_OK]
    by_variant = {name: valid[valid["variant"] == name].set_index("seed_index") for name in variants_order}
    baseline = variants_order[0]
    for name in variants_order[1:]:
        a, b = by_variant[baseline], by_variant[name]
        seeds = a.index.intersection(b.index)
        sa, sb = (
            a.loc[seeds, "reached_horizon"].to_numpy(bool),
            b.loc[seeds, "reached_horizon"].to_numpy(bool),
        )
        steps_a, steps_b = a.loc[seeds, "steps_walked"].to_numpy(), b.loc[seeds, "steps_walked"].to_numpy()
        paired.append(
            PairedStats(
                baseline=baseline,
                variant=name,
                pairs=len(seeds),
                both=int(np.sum(sa & sb)),
                only_variant=int(np.sum(sb & ~sa)),
                only_baseline=int(np.sum(sa & ~sb)),
                neither=int(np.sum(~sa & ~sb)),
                more_steps=int(np.sum(steps_b > steps_a)),
                fewer_steps=int(np.sum(steps_b < steps_a)),
                same_steps=int(np.sum(steps_b == steps_a)),
                median_step_difference=_median(steps_b - steps_a),
            )
        )
    return CampaignReport(
        name=manifest["name"],
        spec_hash=manifest["spec_hash"],
        horizon_steps=int(manifest["horizon_steps"]),
        rollouts_expected=int(manifest["rollouts"]),
        rows=len(frame),
        variants=tuple(stats),
        paired=tuple(paired),
        parameters=tuple(manifest["parameters"]),
    )


def format_report(report: CampaignReport) -> str:
    """The summary as a Markdown table per variant, the fall reasons and the paired counts."""
    status = (
        "complete" if report.complete else f"INCOMPLETE: {report.rows} of {report.rollouts_expected} rows"
    )
    lines = [
        f"campaign {report.name} ({report.spec_hash[:12]}), horizon {report.horizon_steps} steps, {status}",
        "",
        "| variant | rollouts | errors | success (95 % CI) | steps median / min | falls "
        "| median time to fall | pelvis roll / pitch RMS | COP excursion max / p95 | COP at edge |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in report.variants:
        ttf = f"{s.time_to_fall_median:.1f} s" if math.isfinite(s.time_to_fall_median) else "–"
        rate = f"{s.success_rate:.0%}" if math.isfinite(s.success_rate) else "–"
        lines.append(
            f"| {s.variant} | {s.rollouts} | {s.errors} | {rate} ({s.success_low:.0%}–{s.success_high:.0%}) "
            f"| {s.steps_median:.0f} / {s.steps_min} | {s.falls} | {ttf} "
            f"| {s.pelvis_roll_rms_deg:.2f}° / {s.pelvis_pitch_rms_deg:.2f}° "
            f"| {s.max_cop_excursion:.2f} / {s.cop_excursion_p95:.2f} | {s.cop_edge_time:.2f} s |"
        )
    lines.append("")
    for s in report.variants:
        kinds = ", ".join(f"{count} × {kind}" for kind, count in s.fall_kinds.items()) or "none"
        lines.append(f"fall reasons, {s.variant}: {kinds}")
    for p in report.paired:
        lines.append(
            f"paired by seed, {p.variant} vs {p.baseline} ({p.pairs} seeds): success in both {p.both}, "
            f"only {p.variant} {p.only_variant}, only {p.baseline} {p.only_baseline}, neither {p.neither}; "
            f"{p.variant} walked more steps on {p.more_steps}, fewer on {p.fewer_steps}, as many on "
            f"{p.same_steps} (median difference {p.median_step_difference:+.0f})"
        )
    return "\n".join(lines)


def _parameter_columns(frame, report: CampaignReport) -> list[tuple[str, str]]:
    """(column, axis label) of the parameters that vary, plus the push impulse."""
    columns = []
    for name in report.parameters:
        values = frame[name].to_numpy(float)
        if np.nanmax(values) > np.nanmin(values):
            parameter = PARAMETERS[name]
            columns.append((name, f"{parameter.label} [{parameter.unit}]"))
    if "push_impulse" in frame.columns and frame["push_impulse"].nunique() > 1:
        columns.insert(0, ("push_impulse", "push impulse [N·s]"))
    return columns


def write_figures(frame, report: CampaignReport, out_dir: Path) -> list[Path]:
    """Write the figures (see the module docstring); returns their paths."""
    from exostab.figures import pyplot, save_figure

    plt = pyplot()

    valid = frame[frame["status"] == STATUS_OK]
    names = [s.variant for s in report.variants]
    colours = dict(zip(names, plt.rcParams["axes.prop_cycle"].by_key()["color"] * 4, strict=False))
    paths = []

    figure, axis = plt.subplots(figsize=(6.5, 4))
    steps = np.arange(report.horizon_steps + 1)
    for name in names:
        rows = valid[valid["variant"] == name]
        if rows.empty:
            continue
        walked, fell = rows["steps_walked"].to_numpy(), rows["fell"].to_numpy(bool)
        # A rollout that stopped without falling (horizon or time cap) still walks: censored.
        alive = [np.mean((walked >= s) | ~fell) for s in steps]
        axis.step(steps, alive, where="post", color=colours[name], label=f"{name} (n = {len(rows)})")
    axis.set_xlabel("steps completed")
    axis.set_ylabel("fraction still walking")
    axis.xaxis.get_major_locator().set_params(integer=True)
    axis.set_ylim(-0.02, 1.02)
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    axis.set_title(f"Survival ({report.name})")
    paths.append(save_figure(figure, out_dir / "survival.png", dpi=130))

    columns = _parameter_columns(valid, report)
    if columns:
        ncols = min(3, len(columns))
        nrows = math.ceil(len(columns) / ncols)
        figure, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.2 * nrows), squeeze=False)
        bins = int(np.clip(len(valid) // (8 * max(len(names), 1)), 2, 6))
        offsets = np.linspace(-0.15, 0.15, len(names)) if len(names) > 1 else [0.0]
        for axis, (column, label) in zip(axes.flat, columns, strict=False):
            values = valid[column].to_numpy(float)
            edges = np.linspace(np.nanmin(values), np.nanmax(values), bins + 1)
            centres = 0.5 * (edges[:-1] + edges[1:])
            width = edges[1] - edges[0]
            for offset, name in zip(offsets, names, strict=True):
                rows = valid[valid["variant"] == name]
                which = np.clip(np.digitize(rows[column].to_numpy(float), edges[1:-1]), 0, bins - 1)
                success = rows["reached_horizon"].to_numpy(bool)
                rates, lows, highs, xs = [], [], [], []
                for b in range(bins):
                    n = int(np.sum(which == b))
                    if n == 0:
                        continue
                    k = int(np.sum(success[which == b]))
                    low, high = wilson_interval(k, n)
                    rates.append(k / n)
                    # max(0, ·): the interval's bound can miss the rate by rounding at k = 0 or n.
                    lows.append(max(0.0, k / n - low))
                    highs.append(max(0.0, high - k / n))
                    xs.append(centres[b] + offset * width)
                axis.errorbar(
                    xs, rates, yerr=[lows, highs], fmt="o-", ms=4, capsize=2, color=colours[name], label=name
                )
            axis.set_xlabel(label, fontsize=8)
            axis.set_ylabel("success rate")
            axis.set_ylim(-0.05, 1.05)
            axis.grid(alpha=0.3)
        for axis in list(axes.flat)[len(columns) :]:
            axis.set_visible(False)
        axes.flat[0].legend(fontsize=7)
        figure.suptitle(f"Success (reached {report.horizon_steps} steps) vs sampled parameters, 95 % CI")
        paths.append(save_figure(figure, out_dir / "success_vs_parameters.png", dpi=130))

    if len(names) > 1:
        others = names[1:]
        figure, axes = plt.subplots(1, len(others), figsize=(4.5 * len(others), 4.2), squeeze=False)
        baseline = valid[valid["variant"] == names[0]].set_index("seed_index")
        jitter_rng = np.random.default_rng(0)
        for axis, name, paired in zip(axes.flat, others, report.paired, strict=True):
            rows = valid[valid["variant"] == name].set_index("seed_index")
            seeds = baseline.index.intersection(rows.index)
            x = baseline.loc[seeds, "steps_walked"].to_numpy(float)
            y = rows.loc[seeds, "steps_walked"].to_numpy(float)
            # Steps are integers: a little jitter shows how many seeds share a point.
            x = x + jitter_rng.uniform(-0.2, 0.2, x.size)
            y = y + jitter_rng.uniform(-0.2, 0.2, y.size)
            axis.scatter(x, y, s=14, alpha=0.6, color=colours[name])
            axis.plot([0, report.horizon_steps], [0, report.horizon_steps], "k--", lw=0.8)
            axis.set_xlim(-0.5, report.horizon_steps + 0.5)
            axis.set_ylim(-0.5, report.horizon_steps + 0.5)
            axis.set_xlabel(f"steps walked, {names[0]}")
            axis.set_ylabel(f"steps walked, {name}")
            axis.set_title(
                f"{name} vs {names[0]}: more steps on {paired.more_steps}/{paired.pairs} seeds", fontsize=9
            )
            axis.grid(alpha=0.3)
        paths.append(save_figure(figure, out_dir / "variant_vs_variant.png", dpi=130))
    return paths


def write_report(
    results_dir: Path | str, out_dir: Path | str | None = None
) -> tuple[CampaignReport, list[Path]]:
    """Read ``results_dir``, write the figures, ``summary.json`` and ``summary.md`` into
    ``out_dir`` (default ``results_dir/report``); returns the report and the written paths."""
    results_dir = Path(results_dir)
    out_dir = Path(out_dir) if out_dir is not None else results_dir / "report"
    manifest = read_manifest(results_dir)
    frame = read_results(results_dir)
    report = summarize_results(frame, manifest)
    paths = write_figures(frame, report, out_dir) if len(frame) else []
    paths.append(write_text_atomic(out_dir / "summary.json", json.dumps(report.to_dict(), indent=2) + "\n"))
    paths.append(write_text_atomic(out_dir / "summary.md", format_report(report) + "\n"))
    return report, paths
