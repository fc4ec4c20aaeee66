"""The pure-pursuit baseline reaches the goal on most static maps.

Measured: static maps (corridor, warehouse) seeds 0-199: 195/200 = 97.5 % goal (5 timeouts,
0 collisions); seeds 0-49: 50/50; seeds 0-19: 20/20. Dynamic maps (rooms, hall) seeds 0-199:
49/200 = 24.5 % goal, 135 collisions (it does not predict the moving obstacles); seeds 0-49: 10/50.
"""

import collections

import gymnasium as gym
import pytest

import rc_envs  # noqa: F401  (registers the IDs)
from rc_envs.robot.controllers import PurePursuit, rollout

ID = "rc_envs/MobileRobot-v0"


def success_rate(kinds: tuple[str, ...], seeds: range) -> tuple[float, collections.Counter]:
    env = gym.make(ID, map_kinds=kinds)
    policy = PurePursuit.for_env(env)
    outcomes = collections.Counter(rollout(env, policy, seed)[0] for seed in seeds)
    return outcomes["goal"] / len(seeds), outcomes


def test_pure_pursuit_reaches_most_static_goals():
    rate, outcomes = success_rate(("corridor", "warehouse"), range(20))
    assert rate >= 0.85, outcomes  # measured 1.00 (20/20)


@pytest.mark.slow
def test_pure_pursuit_success_rates_over_50_seeds():
    static, s_out = success_rate(("corridor", "warehouse"), range(50))
    dynamic, d_out = success_rate(("rooms", "hall"), range(50))
    assert static >= 0.9, s_out  # measured 1.00 (50/50)
    assert s_out["collision"] <= 2, s_out  # measured 0
    assert dynamic >= 0.1, d_out  # measured 0.20 (10/50)


def test_controller_follows_the_env_layout():
    env = gym.make(ID, n_beams=32, n_waypoints=10)
    policy = PurePursuit.for_env(env)
    obs, _ = env.reset(seed=0)
    a = policy(obs)
    assert a.shape == (2,) and env.action_space.contains(a)
