"""Small envs with a RewardSpec for the agent tests; ``gym.make("tests.agents.toy_envs:<ID>")``.

They carry no ``reward_family``, so the agents' per-family defaults are not used for them.
"""

from __future__ import annotations

import gymnasium as gym

from rc_envs import ActionPenalty


def pendulum_terms(w_c: float = 1.0, max_episode_steps: int = 200) -> gym.Env:
    """Pendulum-v1 with terms task/action (Pendulum truncates after 200 steps, never terminates)."""
    return ActionPenalty(gym.make("Pendulum-v1", max_episode_steps=max_episode_steps), w_c=w_c)


if "PendulumTerms-v0" not in gym.registry:
    gym.register(id="PendulumTerms-v0", entry_point=pendulum_terms)
