"""A gait's own problem re-solved with some constraints changed: does another shape of the same
gait walk the ``hardware`` profile better? (issue 11)

Run: python benchmarks/gait_variants.py --out DIR [--gait paper] [--model atalante_loaded]
         --variant NAME:KEY=VALUE[;KEY=VALUE...] [--variant ...] [--json]

Each variant takes the constraints and transcription the gait was solved with
(:func:`exostab.gait.torso_family.gait_problem_settings`: the gait file's ``constraints`` table
and its provenance's ``transcription``, with the limits the record predates left off), changes
the fields it names (TOML values, checked like a gait TOML's ``[constraints]`` table, e.g.
``--variant 'sole:cop_center="sole"'`` or ``--variant dur09:step_duration=0.9``), solves it on
the gait's model warm-started from the gait, and writes ``DIR/NAME.json``. Prints per variant the
solver status, iterations, cost (∫‖u‖²dt [N²·m²·s]) and where the nominal COP runs on the stance
sole (x, y ranges [mm] in the sole frame: origin at the sole box's centre, +x forward, +y inward;
the ankle is at x = −60 mm); ``--json`` prints one JSON object as the last line. Walk them with
``python benchmarks/hip_stabilization.py --gaits DIR/NAME.json,...``.

A variant that changes nothing gives the gait back (the torso family's slow test checks the same
re-solve to 2e-10 in cost).
"""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from pathlib import Path

from exostab.errors import ExostabError
from exostab.gait.check.checker import nominal_cop_envelope
from exostab.gait.gait_file import load_gait, save_gait
from exostab.gait.library import gait_path
from exostab.gait.provenance import gait_provenance, model_record
from exostab.gait.settings import constraints_changed
from exostab.gait.torso_family import check_made_for, gait_problem_settings
from exostab.model.description import load_description
from exostab.output_paths import check_output_dir


def parse_variant(text: str) -> tuple[str, dict]:
    """'NAME:KEY=VALUE[;KEY=VALUE...]' → (name, {key: TOML value})."""
    name, _, rest = text.partition(":")
    if not name or not rest:
        raise SystemExit(f"--variant: expected NAME:KEY=VALUE[;KEY=VALUE...], got {text!r}")
    if not name.replace("_", "").replace("-", "").replace(".", "").isalnum() or name.startswith("."):
        raise SystemExit(
            f"--variant: NAME is the gait file's name: letters, digits, _ - . only, got {name!r}"
        )
    try:
        table = tomllib.loads("\n".join(item.strip() for item in rest.split(";") if item.strip()))
    except tomllib.TOMLDecodeError as error:
        raise SystemExit(f"--variant {name}: expected KEY=VALUE items in TOML syntax ({error})") from None
    return name, table


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--gait", default="paper", help="gait file or shipped name (default paper)")
    parser.add_argument("--model", default="atalante_loaded")
    parser.add_argument("--variant", action="append", required=True, help="NAME:KEY=VALUE[;KEY=VALUE...]")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    try:
        description = load_description(args.model)
        gait = load_gait(gait_path(args.gait), [joint.name for joint in description.joints])
        constraints, transcription = gait_problem_settings(gait)
        check_made_for(gait, description)
        variants = []
        for text in args.variant:
            name, table = parse_variant(text)
            if any(name == other for other, _, _ in variants):
                raise SystemExit(f"--variant: the name {name!r} is given twice (one gait file each)")
            changed = constraints_changed(constraints, table, f"--variant {name}")
            variants.append((name, table, changed))
        out = check_output_dir(args.out)
    except ExostabError as error:
        raise SystemExit(str(error)) from None
    # Imported here: CasADi takes ≈ 1 s to load, and a bad argument should not wait for it.
    from exostab.gait.collocation import optimize_gait

    out.mkdir(parents=True, exist_ok=True)
    envelope = nominal_cop_envelope(gait, description)
    rows = [
        {
            "variant": "(the gait)",
            "changed": {},
            "status": "given",
            "iterations": 0,
            "cost": None,
            "cop_x_mm": [1000 * v for v in envelope.x_range],
            "cop_y_mm": [1000 * v for v in envelope.y_range],
            "file": None,
        }
    ]
    for name, table, changed in variants:
        provenance = gait_provenance(
            model_record(description, description.name),
            changed,
            transcription,
            "python benchmarks/gait_variants.py",
            warm_start=str(args.gait),
            changed_constraints=table,
        )
        try:
            result = optimize_gait(description, changed, transcription, gait, provenance)
        except ExostabError as error:  # one variant's problem, not the end of the run
            rows.append(
                {
                    "variant": name,
                    "changed": table,
                    "status": f"error: {error}",
                    "iterations": 0,
                    "cost": None,
                    "file": None,
                }
            )
            print(f"{name}: {error}", file=sys.stderr)
            continue
        row = {
            "variant": name,
            "changed": table,
            "status": result.status,
            "iterations": result.iterations,
            "cost": result.cost,
            "solve_time": result.solve_time,
            "file": None,
        }
        if result.success:
            path = out / f"{name}.json"
            save_gait(result.gait, path)
            row["file"] = str(path)
            envelope = nominal_cop_envelope(result.gait, description)
            row["cop_x_mm"] = [1000 * v for v in envelope.x_range]
            row["cop_y_mm"] = [1000 * v for v in envelope.y_range]
        rows.append(row)
        print(f"{name}: {result.status}", file=sys.stderr)
    print(f"{'variant':<14}{'status':<18}{'iter':>5}{'cost':>12}  {'COP x [mm]':<16}{'COP y [mm]':<16}file")
    for row in rows:
        cost = "" if row["cost"] is None else f"{row['cost']:.1f}"
        x = "" if "cop_x_mm" not in row else "{:+.0f} … {:+.0f}".format(*row["cop_x_mm"])
        y = "" if "cop_y_mm" not in row else "{:+.0f} … {:+.0f}".format(*row["cop_y_mm"])
        file = row["file"] or ""
        status, iterations = row["status"], row["iterations"]
        print(f"{row['variant']:<14}{status:<18}{iterations:>5}{cost:>12}  {x:<16}{y:<16}{file}")
    if args.json:
        print(json.dumps({"gait": str(args.gait), "model": args.model, "rows": rows}))
    return 0 if all(row["file"] or row["status"] == "given" for row in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
