"""One episode of a scripted policy: the loop the families' reference controllers share."""

from __future__ import annotations

from typing import Protocol

import gymnasium as gym
import numpy as np


class ScriptedPolicy(Protocol):
    """A stateful controller: ``reset()`` at each episode start, then ``policy(obs) -> action``."""

    def reset(self) -> None: ...

    def __call__(self, obs: np.ndarray) -> np.ndarray: ...


def rollout(
    env: gym.Env, policy: ScriptedPolicy, seed: int, options: dict | None = None
) -> tuple[str | None, float, int]:
    """Run one episode from ``env.reset(seed=seed, options=options)`` to its end; returns
    ``(info["outcome"], return, steps)``."""
    obs, _ = env.reset(seed=seed, options=options)
    policy.reset()
    total, steps = 0.0, 0
    while True:
        obs, r, terminated, truncated, info = env.step(policy(obs))
        total += float(r)
        steps += 1
        if terminated or truncated:
            return info.get("outcome"), total, steps
