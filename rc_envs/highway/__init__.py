"""The highway family: highway-env driving tasks with their terms split into task vs constraint.

``rc_envs/highway-v0`` (highway-env's fast highway) and ``rc_envs/racetrack-v0`` (its
``racetrack-v1``), continuous control. Modules, one job each: ``rewards`` (the terms, pure
functions, and the RewardSpecs), ``config`` (highway-env's config for one env), ``observation``
(the bounds of its observation), ``sim`` (the highway-env names used), ``env`` (the shared
Gymnasium env around a highway-env env), ``highway`` and ``racetrack`` (the two IDs).
highway-env (``pip install 'reward-curriculum[highway]'``) is imported only by ``gym.make``.
"""

from __future__ import annotations

import gymnasium as gym

from rc_envs.time_limits import time_limit_wrapper

HIGHWAY_IDS = {
    "rc_envs/highway-v0": "rc_envs.highway.highway:HighwayEnv",
    "rc_envs/racetrack-v0": "rc_envs.highway.racetrack:RacetrackEnv",
}


def register_highway_envs() -> None:
    """Register ``HIGHWAY_IDS`` (a no-op for an ID already registered).

    As for PushT, the episode limit is the env's ``time_limit`` kwarg alone: ``gym.make`` adds
    ``TimeLimit(time_limit)``, so ``env.spec.max_episode_steps`` follows it, and a
    ``max_episode_steps`` other than ``time_limit`` raises ``ValueError``.
    """
    for env_id, entry_point in HIGHWAY_IDS.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point=entry_point,
                additional_wrappers=(time_limit_wrapper(exact=True),),
            )
