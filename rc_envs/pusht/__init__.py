"""The PushT family: ``rc_envs/PushT-v0``, planar pushing of a T block simulated with pymunk.

Modules, one job each: ``geometry`` (the T and its exact overlap with the target), ``world`` (the
pymunk space), ``rewards`` (the four terms), ``render`` (numpy frames), ``env`` (the Gymnasium
env), ``controller`` (a scripted pusher that solves it on some starts).
"""

from __future__ import annotations

import gymnasium as gym

ENV_ID = "rc_envs/PushT-v0"


def register_pusht_envs() -> None:
    """Register ``rc_envs/PushT-v0`` (a no-op if it is already registered)."""
    if ENV_ID in gym.registry:
        return
    gym.register(
        id=ENV_ID,
        entry_point="rc_envs.pusht.env:PushTEnv",
        max_episode_steps=300,
    )
