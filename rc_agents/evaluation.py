"""Deterministic evaluation episodes on a separate env instance."""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np

from rc_agents.envs import EpisodeTracker, checked_terms
from rc_envs import reward_spec_of


def evaluate(
    env: gym.Env, act: Callable[[np.ndarray], np.ndarray], episodes: int, seed: int
) -> dict[str, float]:
    """Mean episode record of ``episodes`` episodes of the deterministic policy ``act``.

    Episode ``i`` is reset with seed ``seed + i``, so evaluations draw nothing from the training
    RNGs and a resumed run evaluates exactly as an uninterrupted one. A missing or non-finite
    term raises ``ValueError`` naming it.
    """
    tracker = EpisodeTracker(reward_spec_of(env))
    spec = tracker.spec
    records = []
    for i in range(episodes):
        obs, info = env.reset(seed=seed + i)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(act(obs))
            tracker.add(checked_terms(spec, info))
            done = terminated or truncated
        records.append(tracker.finish(info))
    out: dict[str, float] = {}
    for key, value in records[0].items():
        if isinstance(value, (bool, int, float)):
            out[key] = float(np.mean([r[key] for r in records]))
    return out
