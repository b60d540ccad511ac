"""Gymnasium environments (needs the ``env`` extra: ``pip install "exostab[env]"``).

Importing this package registers:

- ``exostab/ExoWalk-v0``: one exoskeleton walking with its ankle-compensation controller, the
  ``exostab walk`` closed loop (:class:`~exostab.envs.exo_walk.ExoWalkEnv`); ``gymnasium.make``;
- its vector form, N robots stepped in one process
  (:class:`~exostab.envs.vector.ExoWalkVectorEnv`), the ``vector_entry_point`` that
  ``gymnasium.make_vec("exostab/ExoWalk-v0", num_envs=N)`` uses.

No ``max_episode_steps`` is registered: the env truncates itself at ``max_steps`` gait steps or
the walk's time limit (in simulated time, whatever the policy rate). See docs/envs.md.
"""

from __future__ import annotations

import gymnasium

from exostab.envs.config import ActionConfig, EnvConfig, PushSampling, RewardConfig, load_env_config
from exostab.envs.exo_walk import ExoWalkEnv
from exostab.envs.observation import ObservationLayout
from exostab.envs.vector import ExoWalkVectorEnv

ENV_ID = "exostab/ExoWalk-v0"
"""The registered id."""

__all__ = [
    "ENV_ID",
    "ActionConfig",
    "EnvConfig",
    "ExoWalkEnv",
    "ExoWalkVectorEnv",
    "ObservationLayout",
    "PushSampling",
    "RewardConfig",
    "load_env_config",
]

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="exostab.envs.exo_walk:ExoWalkEnv",
        vector_entry_point="exostab.envs.vector:ExoWalkVectorEnv",
    )
