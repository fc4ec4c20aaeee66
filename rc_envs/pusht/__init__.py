"""The PushT family: ``rc_envs/PushT-v0``, planar pushing of a T block simulated with pymunk.

Modules, one job each: ``geometry`` (the T and its exact overlap with the target), ``world`` (the
pymunk space), ``rewards`` (the four terms), ``render`` (numpy frames), ``env`` (the Gymnasium
env), ``controller`` (a scripted pusher that solves it on some starts).
"""

from __future__ import annotations

import gymnasium as gym

from rc_envs.time_limits import time_limit_wrapper

ENV_ID = "rc_envs/PushT-v0"


def register_pusht_envs() -> None:
    """Register ``rc_envs/PushT-v0`` (a no-op if it is already registered).

    As for the robot, the episode limit is the env's ``time_limit`` kwarg (300) alone: ``gym.make``
    adds ``TimeLimit(time_limit)``, so ``env.spec.max_episode_steps`` follows it, and a
    ``max_episode_steps`` other than ``time_limit`` raises ``ValueError``.
    """
    if ENV_ID in gym.registry:
        return
    gym.register(
        id=ENV_ID,
        entry_point="rc_envs.pusht.env:PushTEnv",
        additional_wrappers=(time_limit_wrapper(exact=True),),
    )
