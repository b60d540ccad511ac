"""Train a small residual policy on ExoWalk-v0 with stable-baselines3 (PPO), then compare it with
the controller alone (the zero residual) on held-out seeds.

Run: pip install ".[rl]"   (gymnasium + stable-baselines3; not part of CI)
     python examples/train_residual.py [--timesteps N] [--envs N] [--profile P] [--policy-rate HZ]
                                       [--eval-seeds N] [--out DIR] [--json]

The policy adds a residual to the controller's hip and ankle joint targets (the env's default
action, 0.02 rad per unit). It starts near zero: PPO's action head is initialised with gain 0.01
and the exploration noise at std e^-2 ≈ 0.14, so early episodes are the controller's walk with
small perturbations rather than random torques. Observations are normalised online
(VecNormalize: the load cells are hundreds of N, the quaternions order 1). Training: robot i's
first episode walks gap seed i, later ones seeds drawn from its ``np_random``; the evaluation
walks seeds 10 000, 10 001, ... (each in [0, 2^31): a training draw hits one with probability
~1e-9 per episode). The evaluation runs both the trained policy (deterministic) and the zero residual on
the same seeds and prints steps walked, falls and return for each.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium
import numpy as np

import exostab.envs  # noqa: F401  (registers the env)
from exostab.envs import ENV_ID

EVAL_SEED_START = 10_000
"""Evaluation seeds start here (training starts on seeds 0 .. envs − 1)."""


def evaluate(policy, normalizer, env_kwargs: dict, seeds: list[int]) -> dict:
    """Walk one episode per seed with ``policy(observation) -> action`` (None: zero action)."""
    env = gymnasium.make(ENV_ID, **env_kwargs)
    steps, falls, returns = [], 0, []
    for seed in seeds:
        observation, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            if policy is None:
                action = np.zeros(env.action_space.shape, dtype=np.float32)
            else:
                action = policy(normalizer.normalize_obs(observation[None])[0])
            observation, reward, terminated, truncated, info = env.step(action)
            total += reward
            done = terminated or truncated
        steps.append(info["steps_walked"])
        falls += int(terminated)
        returns.append(total)
    env.close()
    return {
        "steps_walked": steps,
        "median_steps": float(np.median(steps)),
        "falls": falls,
        "mean_return": float(np.mean(returns)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=200_000, help="env steps of training (all robots)")
    parser.add_argument("--envs", type=int, default=4, help="robots trained in parallel (one process)")
    parser.add_argument("--profile", default="hardware", help="reality gap (training and evaluation)")
    parser.add_argument("--policy-rate", type=float, default=100.0, help="[Hz] env steps per second")
    parser.add_argument("--max-steps", type=int, default=10, help="gait steps per episode")
    parser.add_argument("--eval-seeds", type=int, default=10, help="held-out seeds for the evaluation")
    parser.add_argument("--seed", type=int, default=0, help="PPO's seed")
    parser.add_argument("--out", default="results/residual", help="directory for the policy")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(1)
    env_kwargs = {"profile": args.profile, "policy_rate": args.policy_rate, "max_steps": args.max_steps}
    venv = make_vec_env(ENV_ID, n_envs=args.envs, seed=0, env_kwargs=env_kwargs)
    venv = VecNormalize(venv, norm_obs=True, norm_reward=True, clip_obs=10.0)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=512,
        batch_size=256,
        learning_rate=3e-4,
        gamma=0.99,
        policy_kwargs={"net_arch": [64, 64], "log_std_init": -2.0},
        seed=args.seed,
        verbose=0,
    )
    start = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    train_time = time.perf_counter() - start
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / "ppo_residual")
    venv.save(str(out / "vecnormalize.pkl"))
    venv.training = False

    seeds = list(range(EVAL_SEED_START, EVAL_SEED_START + args.eval_seeds))

    def policy(observation: np.ndarray) -> np.ndarray:
        return model.predict(observation, deterministic=True)[0]

    start = time.perf_counter()
    trained = evaluate(policy, venv, env_kwargs, seeds)
    baseline = evaluate(None, venv, env_kwargs, seeds)
    eval_time = time.perf_counter() - start
    print(
        f"train_residual: PPO, {args.timesteps} env steps on {args.envs} robots ({args.profile}, "
        f"{args.policy_rate:g} Hz, {args.max_steps} gait steps per episode) in {train_time:.0f} s; "
        f"evaluation on {len(seeds)} held-out seeds in {eval_time:.0f} s"
    )
    print(f"{'policy':<22}{'median steps':>14}{'falls':>8}{'mean return':>13}")
    for name, row in (("controller alone", baseline), ("controller + residual", trained)):
        print(f"{name:<22}{row['median_steps']:>14.1f}{row['falls']:>8}{row['mean_return']:>13.3f}")
    print(f"  wrote {out / 'ppo_residual.zip'} and {out / 'vecnormalize.pkl'}")
    if args.json:
        print(
            json.dumps(
                {
                    "timesteps": args.timesteps,
                    "envs": args.envs,
                    "profile": args.profile,
                    "train_time": train_time,
                    "eval_seeds": seeds,
                    "baseline": baseline,
                    "trained": trained,
                },
                sort_keys=True,
            )
        )


if __name__ == "__main__":
    main()
