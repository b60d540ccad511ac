"""``exostab figure impact-angle``: figures of the paper's analyses.

``impact-angle`` plots the COM velocity gained or lost against the foot's impact angle (Fig. 5 of
the paper) and writes the PNG and CSV.
:func:`register` adds the commands to the ``exostab`` parser (:mod:`exostab.cli.main`).
"""

from __future__ import annotations

import argparse
import math

from exostab.cli.common import add_json, add_model_arguments, emit_json, model_description
from exostab.errors import ConfigError
from exostab.output_paths import check_output_dir


def _cmd_figure_impact_angle(args: argparse.Namespace) -> int:
    from exostab.experiments.impact_angle import write_impact_angle_figure

    out_dir = check_output_dir(args.out)
    if not (math.isfinite(args.max_angle) and 0 < args.max_angle <= 80):
        raise ConfigError(f"--max-angle: expected a number of degrees in (0, 80], got {args.max_angle!r}")
    description = model_description(args)
    result = write_impact_angle_figure(description, out_dir, max_angle_deg=args.max_angle)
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


def register(commands: argparse._SubParsersAction) -> None:
    """Add ``figure impact-angle`` to the subparsers object ``commands`` of the main parser."""
    figure = commands.add_parser("figure", help="figures of the paper's analyses")
    figure_commands = figure.add_subparsers(dest="figure_command", required=True)
    impact = figure_commands.add_parser("impact-angle", help="COM velocity vs impact angle (Fig. 5)")
    add_model_arguments(impact)
    impact.add_argument("--out", default="results/impact_angle", help="output directory")
    impact.add_argument("--max-angle", type=float, default=10.0, help="angle range ± in degrees")
    add_json(impact)
    impact.set_defaults(handler=_cmd_figure_impact_angle)
