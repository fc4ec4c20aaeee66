"""Episode limits: ``env.spec.max_episode_steps`` of an rc_envs ID is the step it truncates at.

An env that truncates by itself after ``env.unwrapped.time_limit`` steps (DM Control: dm_control's
own 1000; the robot: its ``time_limit`` kwarg, so the last step reports its outcome) registers
:func:`apply_time_limit` as an ``additional_wrappers`` entry (:func:`time_limit_wrapper`). It runs
at the end of ``gym.make``, after the ``TimeLimit`` of ``max_episode_steps`` (registered or
passed), and makes that wrapper agree with the env.
"""

from __future__ import annotations

import gymnasium as gym
from gymnasium.envs.registration import WrapperSpec


def apply_time_limit(env: gym.Env, exact: bool = False) -> gym.Env:
    """Add ``TimeLimit(env.unwrapped.time_limit)``, or check the one ``gym.make`` already added.

    A ``TimeLimit`` of ``N`` steps from ``max_episode_steps=N`` must not outlast the env
    (``N > time_limit`` raises ``ValueError``); a shorter one truncates earlier, as in Gymnasium,
    unless ``exact`` (then any ``N != time_limit`` raises: pass ``time_limit=N`` instead). Without
    one (``max_episode_steps=-1`` or none registered) the env's own limit is added, so
    ``env.spec.max_episode_steps == env.unwrapped.time_limit``.
    """
    limit = env.unwrapped.time_limit
    steps = env.spec.max_episode_steps
    if steps is None:
        return gym.wrappers.TimeLimit(env, limit)
    if exact and steps != limit:
        env.close()
        raise ValueError(
            f"{env.spec.id} truncates at time_limit={limit}, which max_episode_steps={steps} "
            f"would contradict: set the episode limit with time_limit alone"
        )
    if steps > limit:
        env.close()
        raise ValueError(
            f"{env.spec.id} ends every episode after {limit} steps: max_episode_steps={steps} "
            f"cannot lengthen it (a shorter limit is allowed)"
        )
    return env


def time_limit_wrapper(exact: bool = False) -> WrapperSpec:
    """The ``additional_wrappers`` entry that registers :func:`apply_time_limit` for an ID."""
    return WrapperSpec(
        "rc_envs.time_limits", "rc_envs.time_limits:apply_time_limit", {"exact": exact}
    )
