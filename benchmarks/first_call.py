"""What the first walk after an install costs: numba's compile of the kernels, then its disk cache.

Run: python benchmarks/first_call.py [--json]

Two fresh processes share an empty numba cache directory (``NUMBA_CACHE_DIR``, a temporary
directory; the installed package's own cache is not touched). Each times its imports, then a
1-step hardware-profile walk (default gait, compensation on) twice:
- first process: the first walk compiles every kernel and writes the cache;
- second process: the first walk loads the machine code from the cache.
The first process also records numba's compile events, so the table lists the kernels whose
compile (each with the functions it calls) took longest.
Prints a table and, with --json, one JSON object as the last line.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time


def child() -> dict:
    """One process: import, two 1-step hardware walks, and the compile times per kernel [s]."""
    start = time.perf_counter()
    from numba.core import event

    recorder = event.RecordingListener()
    event.register("numba:compile", recorder)
    from exostab.control.controller import ControllerConfig
    from exostab.gait.gait_file import load_gait
    from exostab.gait.library import gait_path
    from exostab.model.description import load_description
    from exostab.sim.reality_gap import load_reality_gap, sample_gap
    from exostab.sim.walker import WalkSettings, simulate_walk

    description = load_description("atalante_loaded")
    gait = load_gait(gait_path("default"), description.joint_names)
    realisation = sample_gap(load_reality_gap("hardware"), 0)
    imports = time.perf_counter() - start
    walks = []
    for _ in range(2):
        start = time.perf_counter()
        simulate_walk(description, gait, ControllerConfig(), realisation, WalkSettings(steps=1))
        walks.append(time.perf_counter() - start)
    # Top-level compiles only (the events nest: a kernel's compile includes its callees').
    kernels: dict[str, float] = {}
    depth, opened = 0, 0.0
    for stamp, entry in recorder.buffer:
        if entry.is_start:
            if depth == 0:
                opened = stamp
            depth += 1
        else:
            depth -= 1
            if depth == 0:
                name = entry.data["dispatcher"].py_func.__qualname__
                kernels[name] = kernels.get(name, 0.0) + stamp - opened
    return {"imports_s": imports, "first_walk_s": walks[0], "second_walk_s": walks[1], "compile_s": kernels}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child()))
        return 0
    runs = []
    with tempfile.TemporaryDirectory(prefix="exostab-numba-") as cache:
        environment = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for _ in range(2):
            process = subprocess.run(
                [sys.executable, __file__, "--child"], env=environment, capture_output=True, text=True
            )
            if process.returncode != 0:
                sys.exit(f"first_call: the measuring process failed:\n{process.stderr}")
            runs.append(json.loads(process.stdout.strip().splitlines()[-1]))
    cold, warm = runs
    print("first call                         first process  second process  [s]")
    for key, label in (
        ("imports_s", "imports"),
        ("first_walk_s", "first 1-step walk"),
        ("second_walk_s", "next 1-step walk"),
    ):
        print(f"{label:34s} {cold[key]:13.2f} {warm[key]:15.2f}")
    print("compile in the first process, per kernel (with its callees)  [s]")
    for name, seconds in sorted(cold["compile_s"].items(), key=lambda item: -item[1])[:8]:
        print(f"  {name:32s} {seconds:8.2f}")
    print(f"  {'all kernels':32s} {sum(cold['compile_s'].values()):8.2f}")
    if args.json:
        print(json.dumps({"first_process": cold, "second_process": warm}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
