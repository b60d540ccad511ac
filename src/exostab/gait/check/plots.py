"""PNG figures of a gait check report: joints, torques, COP, swing height, ground reaction."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from exostab.gait.check.report import GaitCheckReport


def plot_gait_check(report: GaitCheckReport, out_dir: str | Path) -> list[Path]:
    """Write PNG figures of the check to ``out_dir``: joints, torques, COP, swing height,
    ground reaction forces. Returns the paths. Uses matplotlib's Agg canvas (no display)."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    from exostab.atomic_io import save_figure_atomic

    out_dir = Path(out_dir)
    tau = report.tau
    names = report.joint_names
    paths: list[Path] = []

    def save(figure: Figure, filename: str) -> None:
        paths.append(save_figure_atomic(figure, out_dir / filename, dpi=110))

    def per_joint(
        values: np.ndarray, bounds: np.ndarray, colors: tuple[str, str], unit: str, title: str
    ) -> Figure:
        # One column per leg (model order: left leg first), hip to ankle downwards; values
        # (N, 12), bounds (12, k): dashed horizontal lines per joint.
        figure = Figure(figsize=(11, 12), layout="constrained")
        axes = figure.subplots(6, 2, sharex=True).T.ravel()
        for index, axis in enumerate(axes):
            axis.plot(tau, values[:, index], color=colors[0])
            for bound in bounds[index]:
                axis.axhline(bound, color=colors[1], linestyle="--", linewidth=0.8)
            axis.set_title(names[index], fontsize=9)
            axis.set_ylabel(unit)
        for axis in axes[5::6]:
            axis.set_xlabel("phase τ")
        figure.suptitle(title)
        return figure

    save(
        per_joint(
            np.degrees(report.joint_positions),
            np.degrees(report.joint_ranges),
            ("C0", "k"),
            "deg",
            "Joint trajectories (dashed: joint limits)",
        ),
        "gait_check_joints.png",
    )
    limits = report.torque_limits[:, None]
    save(
        per_joint(
            report.torques,
            np.hstack([limits, -limits]),
            ("C1", "r"),
            "N·m",
            "Joint torques from MuJoCo inverse dynamics (dashed: limits)",
        ),
        "gait_check_torques.png",
    )

    figure = Figure(figsize=(5, 8), layout="constrained")
    axis = figure.subplots()
    half = report.sole_half_extent
    axis.add_patch(
        Rectangle((-half[1], -half[0]), 2 * half[1], 2 * half[0], fill=False, color="k", label="sole outline")
    )
    width, length = report.constraints.cop_width, report.constraints.cop_length
    centre = report.cop_centre
    axis.add_patch(
        Rectangle(
            (centre[1] - width / 2, centre[0] - length / 2),
            width,
            length,
            fill=True,
            alpha=0.2,
            color="g",
            label="allowed COP area",
        )
    )
    for samples in report.domains:
        axis.plot(
            samples.cop_in_sole[:, 1],
            samples.cop_in_sole[:, 0],
            marker=".",
            markersize=2,
            label=f"COP ({samples.name})",
        )
    axis.plot(centre[1], centre[0], "k+", label=f"COP area centre ({report.constraints.cop_center})")
    axis.set_xlabel("y in the stance sole frame [m]")
    axis.set_ylabel("x in the stance sole frame [m] (toe up)")
    axis.set_aspect("equal")
    margin = 0.02
    axis.set_xlim(-half[1] - margin, half[1] + margin)
    axis.set_ylim(-half[0] - margin, half[0] + margin)
    axis.legend(fontsize=8, loc="lower right")
    axis.set_title("Centre of pressure")
    save(figure, "gait_check_cop.png")

    figure = Figure(figsize=(8, 4.5), layout="constrained")
    axis = figure.subplots()
    axis.axhspan(
        report.constraints.clearance_min,
        report.constraints.clearance_max,
        color="g",
        alpha=0.15,
        label="clearance band (max height)",
    )
    axis.axhline(0.0, color="k", linewidth=0.8)
    axis.plot(tau, report.swing_height, label="swing sole origin")
    axis.plot(tau, report._stack("swing_lowest"), linestyle="--", label="lowest point of the sole box")
    if report.constraints.swing_sole_clearance > 0:
        phase = tau % 1.0  # cycle phase → τ of each step
        floor = report.constraints.swing_sole_clearance * 4 * phase * (1 - phase)
        axis.plot(tau, floor, color="0.4", linewidth=0.8, linestyle=":", label="sole-corner floor")
    axis.set_xlabel("phase τ")
    axis.set_ylabel("height [m]")
    axis.legend(fontsize=8)
    axis.set_title("Swing foot height")
    save(figure, "gait_check_swing_height.png")

    figure = Figure(figsize=(8, 7), layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    wrench = report.wrench_in_sole
    for column, label in enumerate(("Fx", "Fy", "Fz")):
        top.plot(tau, wrench[:, column], label=label)
    top.axhline(
        report.constraints.min_normal_force,
        color="r",
        linestyle="--",
        linewidth=0.8,
        label="min normal force",
    )
    top.set_ylabel("N (stance sole frame)")
    top.legend(fontsize=8)
    top.set_title("Ground reaction force on the stance foot")
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.hypot(wrench[:, 0], wrench[:, 1]) / wrench[:, 2]
    bottom.plot(tau, np.where(wrench[:, 2] > 0, ratio, np.nan), label="|F_t| / F_z")
    bottom.axhline(report.constraints.friction_coefficient, color="r", linestyle="--", label="μ")
    bottom.set_xlabel("phase τ")
    bottom.set_ylabel("-")
    bottom.legend(fontsize=8)
    save(figure, "gait_check_ground_reaction.png")
    return paths
