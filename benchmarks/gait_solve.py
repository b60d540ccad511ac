"""Gait optimisation timings: cold solve of the default problem and warm re-solve after a small
change of the step length.

Run: python benchmarks/gait_solve.py [--expand] [--json]
Prints a table (build = problem construction, create = CasADi/IPOPT solver creation including
derivative generation, solve = IPOPT) and, with --json, one JSON object as the last line.
Goal on a 2-core machine: cold <= 30 s, warm <= 5 s.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

from exostab.gait.collocation import GaitSolver, build_gait_problem
from exostab.gait.settings import GaitConstraints, Transcription
from exostab.model.description import load_description


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--expand", action="store_true", help="expand the NLP to scalar expressions")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    description = load_description()
    transcription = dataclasses.replace(Transcription(), print_level=0, expand=args.expand)
    start = time.perf_counter()
    problem = build_gait_problem(description, GaitConstraints(), transcription)
    build = time.perf_counter() - start
    solver = GaitSolver(problem)
    create = solver.creation_time
    cold = solver.solve()
    rows = [("cold (default problem)", build, create, cold.solve_time, cold.iterations, cold.status)]
    creation_before = solver.creation_time
    for step_length in (0.125, 0.13):
        warm = solver.solve(step_length=step_length, warm=cold)
        rows.append(
            (
                f"warm, step length {step_length} m",
                0.0,
                solver.creation_time - creation_before,
                warm.solve_time,
                warm.iterations,
                warm.status,
            )
        )
        creation_before = solver.creation_time
    header = f"{'case':<30}{'build [s]':>10}{'create [s]':>11}{'solve [s]':>10}{'total [s]':>10}{'iter':>6}"
    print(header + "  status")
    for name, b, c, s, iterations, status in rows:
        print(f"{name:<30}{b:>10.2f}{c:>11.2f}{s:>10.2f}{b + c + s:>10.2f}{iterations:>6}  {status}")
    print(f"NLP: {problem.x0.size} variables, {problem.lbg.size} constraints, expand={args.expand}")
    if args.json:
        print(
            json.dumps(
                {
                    "expand": args.expand,
                    "rows": [
                        {
                            "case": r[0],
                            "build_s": r[1],
                            "create_s": r[2],
                            "solve_s": r[3],
                            "iterations": r[4],
                            "status": r[5],
                        }
                        for r in rows
                    ],
                }
            )
        )


if __name__ == "__main__":
    main()
