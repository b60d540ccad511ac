"""N ``ExoWalk-v0`` robots stepped in one process: the vector env behind
``gymnasium.make_vec("exostab/ExoWalk-v0", num_envs=N)``.

Each robot is its own :class:`~exostab.envs.exo_walk.ExoWalkEnv` (its own sampled reality gap,
hence its own MuJoCo model: the gap changes masses, joints and terrain, so the robots cannot
share one model or one batched step). They are stepped one after the other by Gymnasium's
:class:`~gymnasium.vector.SyncVectorEnv`, without the per-env checker and order wrappers that
``make_vec(..., vectorization_mode="sync")`` adds. Autoreset: Gymnasium's default ``next_step``
(the step after an episode ends resets that robot and returns its first observation with reward
0), or ``same_step`` (reset at once; the final observation in ``info["final_obs"]``).
``reset(seed=S)`` seeds robot i with S + i (robot i walks the gap of ``exostab walk --seed
S+i``).
"""

from __future__ import annotations

from functools import partial
from typing import Any

from gymnasium.vector import AutoresetMode, SyncVectorEnv

from exostab.envs.exo_walk import ExoWalkEnv


class ExoWalkVectorEnv(SyncVectorEnv):
    """num_envs robots; every other keyword goes to each :class:`ExoWalkEnv` (``config``,
    ``render_mode``, the :class:`~exostab.envs.config.EnvConfig` fields); autoreset_mode:
    ``next_step`` or ``same_step``."""

    def __init__(
        self, num_envs: int = 1, autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP, **kwargs: Any
    ) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs: expected ≥ 1, got {num_envs}")
        super().__init__(
            [partial(ExoWalkEnv, **kwargs) for _ in range(num_envs)], copy=True, autoreset_mode=autoreset_mode
        )
