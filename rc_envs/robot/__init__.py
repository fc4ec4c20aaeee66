"""The MuJoCo mobile robot family: ``rc_envs/MobileRobot-v0``.

Modules, one job each: ``maps`` (random layouts), ``planner`` (A* reference path), ``path``
(arc-length projection), ``model`` (the MjSpec world), ``lidar`` (mj_multiRay fan), ``rewards``
(the five terms), ``env`` (the Gymnasium env), ``controllers`` (a pure-pursuit baseline),
``demo`` (``python -m rc_envs.robot.demo``).
"""

from __future__ import annotations

import gymnasium as gym

ENV_ID = "rc_envs/MobileRobot-v0"


def register_robot_envs() -> None:
    """Register ``rc_envs/MobileRobot-v0`` (a no-op if it is already registered)."""
    if ENV_ID in gym.registry:
        return
    gym.register(
        id=ENV_ID,
        entry_point="rc_envs.robot.env:MobileRobotEnv",
        max_episode_steps=300,
    )
