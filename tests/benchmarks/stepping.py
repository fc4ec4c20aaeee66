"""The step-rate benchmark the env families share: rounds of env steps, each from a fresh seed."""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import gymnasium as gym
import numpy as np

from tests.benchmarks.targets import timed


def step_rate(
    benchmark,
    env: gym.Env,
    episodes: Iterator[tuple[int, Sequence[np.ndarray]]],
    rounds: int,
    warmup_rounds: int = 2,
    reset_on_end: bool = False,
) -> float | None:
    """Time ``rounds`` rounds of stepping ``env``; returns the best round's env steps/s (None when
    ``--benchmark-disable`` ran one untimed round).

    Each round takes the next ``(seed, actions)`` of ``episodes``, resets with that seed in the
    untimed setup and steps through the actions. With ``reset_on_end`` an episode end resets
    (timed); otherwise the env steps on past it, which costs the same as a new episode here. The
    best and mean rates go to the benchmark's ``extra_info``.
    """
    state: dict[str, Sequence[np.ndarray]] = {}

    def setup():
        seed, state["actions"] = next(episodes)
        env.reset(seed=seed)
        return (), {}

    def run():
        for a in state["actions"]:
            _, _, term, trunc, _ = env.step(a)
            if reset_on_end and (term or trunc):
                env.reset()

    benchmark.pedantic(run, setup=setup, rounds=rounds, iterations=1, warmup_rounds=warmup_rounds)
    if not timed(benchmark):
        return None
    steps = len(state["actions"])
    benchmark.extra_info["steps_per_s_best"] = steps / benchmark.stats.stats.min
    benchmark.extra_info["steps_per_s_mean"] = steps / benchmark.stats.stats.mean
    return steps / benchmark.stats.stats.min
