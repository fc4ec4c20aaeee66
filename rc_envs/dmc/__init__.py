"""The paper's 15 DeepMind Control tasks with an action penalty: ``rc_envs/<domain>-<task>-v0``."""

from __future__ import annotations

import gymnasium as gym

from rc_envs.dmc.env import DMControlEnv, dmc_reward_spec
from rc_envs.time_limits import time_limit_wrapper

# Freitag et al., Sec. VI-A, in the paper's order.
DMC_TASKS: tuple[tuple[str, str], ...] = (
    ("pendulum", "swingup"),
    ("fish", "upright"),
    ("fish", "swim"),
    ("reacher", "hard"),
    ("reacher", "easy"),
    ("finger", "turn_hard"),
    ("finger", "turn_easy"),
    ("finger", "spin"),
    ("ball_in_cup", "catch"),
    ("cartpole", "balance"),
    ("cartpole", "swingup"),
    ("cheetah", "run"),
    ("walker", "stand"),
    ("walker", "walk"),
    ("walker", "run"),
)

DMC_IDS: tuple[str, ...] = tuple(f"rc_envs/{domain}-{task}-v0" for domain, task in DMC_TASKS)
# dm_control's time limit over its control timestep, the same for all 15 tasks.
MAX_EPISODE_STEPS = 1000

__all__ = [
    "DMC_IDS",
    "DMC_TASKS",
    "MAX_EPISODE_STEPS",
    "DMControlEnv",
    "dmc_reward_spec",
    "register_dmc_envs",
]


def register_dmc_envs() -> None:
    """Register every ID in ``DMC_IDS``; IDs already registered are left as they are.

    ``max_episode_steps=1000`` is dm_control's own limit, which the env also enforces; a
    ``max_episode_steps`` passed to ``gym.make`` may shorten episodes but not lengthen them.
    """
    for env_id, (domain, task) in zip(DMC_IDS, DMC_TASKS, strict=True):
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point="rc_envs.dmc.env:DMControlEnv",
                kwargs={"domain": domain, "task": task},
                max_episode_steps=MAX_EPISODE_STEPS,
                additional_wrappers=(time_limit_wrapper(),),
            )
