"""ExoWalk-v0 throughput: env steps per second for N robots in one process (the vector env of
``gymnasium.make_vec``).

Run: python benchmarks/env_steps.py [--envs 1 8 64] [--seconds S] [--policy-rate HZ]
                                    [--profile P] [--action zero|random] [--json]
For each N: ``make_vec("exostab/ExoWalk-v0", num_envs=N)``, ``reset(seed=0)`` (timed apart:
it builds N models and controllers), then ``--seconds`` of simulated time per robot
(``seconds × policy_rate`` vector steps) with the zero action (the controller's own walk) or
uniform random actions (seeded), autoresets included. env steps/s = N × vector steps / wall time;
the real-time factor is simulated robot-seconds per wall second. The first N pays numba's cache
load; a warm-up reset runs before any timing. Prints a table and, with --json, one JSON object as
the last line.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import gymnasium
import numpy as np

import exostab.envs  # noqa: F401  (registers the env)
from exostab.envs import ENV_ID


def measure(num_envs: int, seconds: float, policy_rate: float, profile: str, action: str) -> dict:
    """One row: reset time [s], vector steps, env steps/s, real-time factor, episodes ended."""
    envs = gymnasium.make_vec(ENV_ID, num_envs=num_envs, policy_rate=policy_rate, profile=profile)
    start = time.perf_counter()
    envs.reset(seed=0)
    reset_time = time.perf_counter() - start
    rng = np.random.default_rng(0)
    shape = envs.action_space.shape
    zeros = np.zeros(shape, dtype=np.float32)
    vector_steps = int(round(seconds * policy_rate))
    ended = 0
    start = time.perf_counter()
    for _ in range(vector_steps):
        actions = zeros if action == "zero" else rng.uniform(-1.0, 1.0, shape).astype(np.float32)
        _, _, terminated, truncated, _ = envs.step(actions)
        ended += int(np.sum(terminated | truncated))
    wall = time.perf_counter() - start
    envs.close()
    return {
        "num_envs": num_envs,
        "reset_time": reset_time,
        "vector_steps": vector_steps,
        "env_steps": num_envs * vector_steps,
        "wall_time": wall,
        "env_steps_per_s": num_envs * vector_steps / wall,
        "real_time_factor": num_envs * vector_steps / policy_rate / wall,
        "episodes_ended": ended,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, nargs="+", default=[1, 8, 64], help="robots per vector env")
    parser.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per robot")
    parser.add_argument("--policy-rate", type=float, default=100.0, help="env steps per simulated second")
    parser.add_argument("--profile", default="hardware", help="reality gap profile")
    parser.add_argument("--action", choices=["zero", "random"], default="zero")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    warm = gymnasium.make(ENV_ID, profile=args.profile)
    warm.reset(seed=0)  # numba's cache and the gait's nominal COP, outside the timings
    warm.close()
    rows = [measure(n, args.seconds, args.policy_rate, args.profile, args.action) for n in args.envs]
    print(
        f"ExoWalk-v0 env steps: profile {args.profile}, policy {args.policy_rate:g} Hz "
        f"(controller and physics 1 kHz), {args.action} action, {args.seconds:g} s per robot, "
        f"{os.cpu_count()} CPUs, one process"
    )
    print(
        f"{'N':>4}{'reset [s]':>11}{'env steps':>11}{'wall [s]':>10}{'env steps/s':>13}"
        f"{'real time':>11}{'episodes ended':>16}"
    )
    for row in rows:
        print(
            f"{row['num_envs']:>4}{row['reset_time']:>11.2f}{row['env_steps']:>11}{row['wall_time']:>10.2f}"
            f"{row['env_steps_per_s']:>13.0f}{row['real_time_factor']:>10.1f}x{row['episodes_ended']:>16}"
        )
    if args.json:
        print(
            json.dumps(
                {
                    "profile": args.profile,
                    "policy_rate": args.policy_rate,
                    "action": args.action,
                    "seconds": args.seconds,
                    "cpus": os.cpu_count(),
                    "rows": rows,
                },
                sort_keys=True,
            )
        )


if __name__ == "__main__":
    main()
