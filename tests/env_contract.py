"""Checks of the env contract that every family's tests share (DESIGN.md: invalid input fails
loudly, finite out-of-range actions are clipped to the Box, the same seed and actions give the same
trajectory)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest


def assert_out_of_range_actions_are_clipped(
    env_id: str, outside: list[float], inside: list[float], steps: int = 5, seed: int = 2
) -> None:
    """Stepping with ``outside`` gives exactly what stepping with its clipped ``inside`` gives."""
    a, b = gym.make(env_id), gym.make(env_id)
    a.reset(seed=seed)
    b.reset(seed=seed)
    for _ in range(steps):
        oa, ra, *_ = a.step(outside)
        ob, rb, *_ = b.step(inside)
        np.testing.assert_array_equal(oa, ob)
        assert ra == rb
    a.close()
    b.close()


def assert_bad_actions_and_weights_fail_loudly(env_id: str) -> None:
    """NaN/inf actions, wrong shapes and negative or non-finite ``w_c`` raise ``ValueError``."""
    env = gym.make(env_id)
    env.reset(seed=0)
    for bad in ([np.nan, 0.0], [0.0, np.inf], [0.0], [[0.0, 0.0]], [0.0, 0.0, 0.0]):
        with pytest.raises(ValueError, match="action"):
            env.step(np.array(bad))
    with pytest.raises(ValueError, match="nan"):
        env.step([math.nan, 0.0])
    env.close()
    for w_c in (-1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="w_c"):
            gym.make(env_id, w_c=w_c)


def trajectory(env: gym.Env, seed: int, n: int, scale: float = 1.0, actions_seed: int = 7) -> list:
    """``n`` steps of uniform actions in ``[-scale, scale]`` from ``reset(seed=seed)``, resetting
    (unseeded) at episode ends: the observations and ``(obs, r, terminated, truncated,
    reward_terms, outcome)`` of every step, in order."""
    rng = np.random.default_rng(actions_seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(rng.uniform(-scale, scale, env.action_space.shape))
        out.append((obs, r, term, trunc, info["reward_terms"], info["outcome"]))
        if term or trunc:
            out.append(env.reset()[0])
    return out


def assert_same_trajectory(a: list, b: list) -> None:
    """Two :func:`trajectory` results are identical, bit for bit."""
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y)
        else:
            np.testing.assert_array_equal(x[0], y[0])
            assert x[1:] == y[1:]
