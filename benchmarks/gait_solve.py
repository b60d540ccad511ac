"""Gait optimisation timings: cold solves of the default problem (without and with the disk cache
of the structured derivatives, and with CasADi's own derivatives for reference) and warm
re-solves after a small change of the step length.

Run: python benchmarks/gait_solve.py [--skip-casadi] [--skip-compiled] [--json]
Every cold case runs in a fresh Python process (so nothing is shared but the disk cache; import
time is not counted). "no cache" uses an empty temporary cache directory; "cached" then reuses
it. Prints a table (build = problem construction, create = solver creation including getting
the derivatives, solve = IPOPT, total = the three; "compiled, no cache" includes compiling the
point derivatives' C, the one-time cost of that mode) and, with --json, one JSON object as the
last line. The machine's load average is printed too: on shared cores it moves every number.
Goal (issue 14) on a 2-core machine: cold (cached) <= 5 s, warm <= 1 s.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time

CASES = ("structured", "compiled", "casadi")


def run_case(derivatives: str) -> dict:
    """Build, create and solve cold, then two warm re-solves (this process only)."""
    from exostab.gait.collocation import GaitSolver, build_gait_problem
    from exostab.gait.settings import GaitConstraints, Transcription
    from exostab.model.description import load_description

    description = load_description()
    transcription = dataclasses.replace(Transcription(), print_level=0)
    start = time.perf_counter()
    problem = build_gait_problem(description, GaitConstraints(), transcription)
    build = time.perf_counter() - start
    solver = GaitSolver(problem, derivatives=derivatives)
    create = solver.creation_time
    cold = solver.solve()
    record = solver.derivative_record
    rows = [
        {
            "case": "cold",
            "build_s": build,
            "create_s": create,
            "solve_s": cold.solve_time,
            "iterations": cold.iterations,
            "cost": cold.cost,
            "max_violation": cold.max_violation,
            "status": cold.status,
            "derivatives_origin": record.origin if record else "casadi",
            "derivatives_s": record.seconds if record else None,
        }
    ]
    for step_length in (0.125, 0.13):
        creation_before = solver.creation_time
        warm = solver.solve(step_length=step_length, warm=cold)
        rows.append(
            {
                "case": f"warm, step length {step_length} m",
                "build_s": 0.0,
                "create_s": solver.creation_time - creation_before,
                "solve_s": warm.solve_time,
                "iterations": warm.iterations,
                "cost": warm.cost,
                "max_violation": warm.max_violation,
                "status": warm.status,
            }
        )
    return {
        "derivatives": derivatives,
        "variables": int(problem.x0.size),
        "constraints": int(problem.lbg.size),
        "rows": rows,
    }


def _subprocess(derivatives: str, cache: str) -> dict:
    environment = {**os.environ, "EXOSTAB_CACHE_DIR": cache}
    output = subprocess.run(
        [sys.executable, __file__, "--case", derivatives],
        env=environment,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(output.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-casadi", action="store_true", help="skip the CasADi-derivatives reference")
    parser.add_argument(
        "--skip-compiled", action="store_true", help="skip the compiled derivatives (~2 min to compile)"
    )
    parser.add_argument("--case", choices=CASES, help=argparse.SUPPRESS)  # one run, in this process
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.case:
        print(json.dumps(run_case(args.case)))
        return
    load_before = os.getloadavg()
    runs = []
    with tempfile.TemporaryDirectory(prefix="exostab-cache-") as cache:
        kinds = ("structured",) if args.skip_compiled else ("structured", "compiled")
        for derivatives in kinds:
            for label in ("no cache", "cached"):
                run = _subprocess(derivatives, cache)
                run["label"] = f"{derivatives}, {label}"
                runs.append(run)
        if not args.skip_casadi:
            run = _subprocess("casadi", cache)
            run["label"] = "casadi derivatives (before)"
            runs.append(run)
    load_after = os.getloadavg()
    header = (
        f"{'case':<52}{'build [s]':>10}{'create [s]':>11}{'solve [s]':>10}{'total [s]':>10}{'iter':>6}"
        f"{'cost':>14}"
    )
    print(header + "  status")
    for run in runs:
        for row in run["rows"]:
            name = f"{run['label']}: {row['case']}"
            total = row["build_s"] + row["create_s"] + row["solve_s"]
            print(
                f"{name:<52}{row['build_s']:>10.2f}{row['create_s']:>11.2f}{row['solve_s']:>10.2f}"
                f"{total:>10.2f}{row['iterations']:>6}{row['cost']:>14.8g}  {row['status']}"
            )
    print(
        f"NLP: {runs[0]['variables']} variables, {runs[0]['constraints']} constraints; "
        f"load average (1 min) {load_before[0]:.2f} before, {load_after[0]:.2f} after"
    )
    if args.json:
        print(json.dumps({"runs": runs, "load_average": [load_before, load_after]}))


if __name__ == "__main__":
    main()
