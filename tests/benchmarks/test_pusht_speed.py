"""PushT speed (make bench): env steps/s and reset time on one core.

- steps: 300 steps per round of ``rc_envs/PushT-v0`` through ``gym.make``'s wrappers with
  uniform random actions; each round starts from a fresh seed (reset in the untimed setup);
- contact: 300 steps per round replaying the actions the scripted pusher chose from the same seed
  (recorded untimed), the contact-heavy case: it pushes the block most of the time and goes on
  pushing after a success;
- reset: one ``reset`` with a new seed per round (a fresh pymunk space).

``test_pusht_speed_targets`` (last) checks the target on the fastest rounds of both step
benchmarks: >= 3,000 env steps/s on one core.
"""

import itertools

import gymnasium as gym
import numpy as np
import pytest

import rc_envs  # noqa: F401  (registers rc_envs/ IDs)
from rc_envs.pusht.controller import ScriptedPusher
from tests.benchmarks.stepping import step_rate
from tests.benchmarks.targets import require, timed

pytestmark = pytest.mark.benchmark

ID = "rc_envs/PushT-v0"
STEPS = 300
best: dict[str, float] = {}


def test_pusht_steps(benchmark):
    rng = np.random.default_rng(0)
    actions = list(rng.uniform(-1.0, 1.0, (STEPS, 2)).astype(np.float32))
    episodes = ((seed, actions) for seed in itertools.count())
    best["steps/s"] = step_rate(benchmark, gym.make(ID), episodes, rounds=30)


def test_pusht_contact_steps(benchmark):
    env = gym.make(ID)
    policy = ScriptedPusher()
    episodes = []
    for seed in range(10):  # record the scripted pusher's actions (untimed)
        obs, _ = env.reset(seed=seed)
        policy.reset()
        actions = []
        for _ in range(STEPS):
            actions.append(policy(obs))
            obs, *_ = env.step(actions[-1])
        episodes.append((seed, actions))
    # replaying a recorded episode from its seed repeats it bit for bit
    best["contact steps/s"] = step_rate(benchmark, env, itertools.cycle(episodes), rounds=30)


def test_pusht_reset(benchmark):
    env = gym.make(ID)
    seeds = itertools.count()
    env.reset(seed=next(seeds))
    benchmark.pedantic(lambda: env.reset(seed=next(seeds)), rounds=200, iterations=1)
    if timed(benchmark):
        benchmark.extra_info["reset_ms_mean"] = 1e3 * benchmark.stats.stats.mean


def test_pusht_speed_targets():
    require(best, ["steps/s", "contact steps/s"], "run the whole file (make bench)")
    assert min(best.values()) >= 3000, best
