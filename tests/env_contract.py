"""Checks of the env contract that every family's tests share (DESIGN.md: invalid input fails
loudly, finite out-of-range actions are clipped to the Box)."""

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
