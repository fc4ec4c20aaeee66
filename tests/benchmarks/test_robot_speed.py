"""Mobile-robot speed (make bench): env steps/s, reset time, and highway-env as a peer reference.

- steps: 300 steps per round of ``rc_envs/MobileRobot-v0`` in its default configuration (64-beam
  lidar, 178 observations) on dynamic maps (moving obstacles), through ``gym.make``'s wrappers;
  each round starts from a fresh map (reset in the untimed setup);
- reset: one ``reset`` with a new seed per round, map generation and A* included;
- highway-env ``highway-fast-v0`` steps, in the same run, for scale.

``test_robot_speed_targets`` (last) checks the targets on the fastest rounds: >= 5,000 steps/s on
one core and a reset <= 30 ms.
"""

import itertools

import gymnasium as gym
import numpy as np
import pytest

import rc_envs  # noqa: F401  (registers rc_envs/ IDs)
from tests.benchmarks.stepping import step_rate
from tests.benchmarks.targets import require, timed

pytestmark = pytest.mark.benchmark

ID = "rc_envs/MobileRobot-v0"
STEPS = 300
best: dict[str, float] = {}


def test_robot_steps(benchmark):
    env = gym.make(ID, map_kinds=("rooms", "hall"))
    rng = np.random.default_rng(0)
    actions = list(rng.uniform(-1.0, 1.0, (STEPS, 2)).astype(np.float32))
    actions = [np.array([0.4, a[1]], dtype=np.float32) for a in actions]  # mostly forward
    episodes = ((seed, actions) for seed in itertools.count())
    best["steps/s"] = step_rate(benchmark, env, episodes, rounds=30)
    assert env.unwrapped.layout.dynamic


def test_robot_reset(benchmark):
    env = gym.make(ID)
    seeds = itertools.count()
    env.reset(seed=next(seeds))
    benchmark.pedantic(lambda: env.reset(seed=next(seeds)), rounds=200, iterations=1)
    if not timed(benchmark):
        return
    best["reset_s"] = benchmark.stats.stats.min
    benchmark.extra_info["reset_ms_mean"] = 1e3 * benchmark.stats.stats.mean
    benchmark.extra_info["reset_ms_max"] = 1e3 * benchmark.stats.stats.max


def test_highway_fast_steps(benchmark):
    highway_env = pytest.importorskip("highway_env")
    assert highway_env
    env = gym.make("highway-fast-v0")
    env.reset(seed=0)
    n = 30

    def run():
        for _ in range(n):
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            if term or trunc:
                env.reset()

    benchmark.pedantic(run, rounds=3, iterations=1)
    if timed(benchmark):
        benchmark.extra_info["steps_per_s_mean"] = n / benchmark.stats.stats.mean


def test_robot_speed_targets():
    require(best, ["steps/s", "reset_s"], "run the whole file (make bench)")
    assert best["steps/s"] >= 5000, best
    assert best["reset_s"] <= 0.030, best
