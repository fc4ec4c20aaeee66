"""The MuJoCo mobile robot family: ``rc_envs/MobileRobot-v0``.

Modules, one job each: ``maps`` (random layouts), ``planner`` (A* reference path), ``path``
(arc-length projection), ``model`` (the MjSpec world), ``lidar`` (mj_multiRay fan), ``rewards``
(the five terms), ``env`` (the Gymnasium env), ``controllers`` (a pure-pursuit baseline),
``demo`` (``python -m rc_envs.robot.demo``).
"""

from __future__ import annotations

import gymnasium as gym

from rc_envs.time_limits import time_limit_wrapper

ENV_ID = "rc_envs/MobileRobot-v0"


def register_robot_envs() -> None:
    """Register ``rc_envs/MobileRobot-v0`` (a no-op if it is already registered).

    The episode limit is the env's ``time_limit`` kwarg alone: no ``max_episode_steps`` is
    registered, and ``gym.make`` adds ``TimeLimit(time_limit)``, so ``env.spec.max_episode_steps``
    follows it; a ``max_episode_steps`` other than ``time_limit`` raises ``ValueError``.
    """
    if ENV_ID in gym.registry:
        return
    gym.register(
        id=ENV_ID,
        entry_point="rc_envs.robot.env:MobileRobotEnv",
        additional_wrappers=(time_limit_wrapper(exact=True),),
    )
