"""The pure-pursuit baseline reaches the goal on most static maps.

Measured: static maps (corridor, warehouse) seeds 0-199: 196/200 = 98 % goal (4 timeouts,
0 collisions); seeds 0-49: 50/50; seeds 0-19: 20/20. Dynamic maps (rooms, hall) seeds 0-199:
57/200 = 28.5 % goal, 117 collisions, 26 timeouts (it waits for obstacles approaching from ahead but
does not predict their paths); seeds 0-49: 14/50.
"""

import collections

import gymnasium as gym
import numpy as np
import pytest

import rc_envs  # noqa: F401  (registers the IDs)
from rc_envs.episodes import rollout
from rc_envs.robot import maps
from rc_envs.robot.controllers import PurePursuit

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
    assert dynamic >= 0.15, d_out  # measured 0.28 (14/50)


def test_moving_obstacles_are_told_from_static_ones():
    size, t = 12.0, 0.2
    walls = np.array(
        [
            [6.0, t / 2, 6.0, t / 2],
            [6.0, size - t / 2, 6.0, t / 2],
            [t / 2, 6.0, t / 2, 6.0],
            [size - t / 2, 6.0, t / 2, 6.0],
        ]
    )
    # A cylinder patrolling towards the robot along its line of sight, starting 2.5 m ahead.
    mover = np.array([[5.5, 6.0, 4.0, 6.0, 0.3, 0.6, 0.0]])
    layout = maps.custom_layout(walls, [3.0, 6.0], [3.0, 10.0], size=size, movers=mover)
    env = gym.make(ID, map_size=size)
    policy = PurePursuit.for_env(env)
    obs, _ = env.reset(seed=0, options={"layout": layout})
    b = policy.n_beams
    for _ in range(10):
        obs, *_ = env.step(np.zeros(2))
        moving = policy._moving(obs[:b] * 8.0, obs[b : 2 * b] * 8.0, 0.0, 0.0)
        near = obs[:b] * 8.0 < policy.yield_distance
        assert not (moving & ~near).any()
    assert moving[0]  # straight ahead, 1.6 m away, closing at 0.6 m/s
    assert moving.sum() <= 5  # only the beams on the cylinder; walls did not move
    # Static surfaces seen while the robot drives and turns do not count as moving.
    env.reset(
        seed=0, options={"layout": maps.custom_layout(walls, [3.0, 6.0], [3.0, 10.0], size=size)}
    )
    obs, *_ = env.step(np.array([1.0, 0.5]))
    obs, *_ = env.step(np.array([0.0, 0.0]))
    moving = policy._moving(
        obs[:b] * 8.0, obs[b : 2 * b] * 8.0, obs[2 * b + 2] * 1.5, obs[2 * b + 3] * 1.5
    )
    assert not moving.any()


def test_controller_follows_the_env_layout():
    env = gym.make(ID, n_beams=32, n_waypoints=10)
    policy = PurePursuit.for_env(env)
    obs, _ = env.reset(seed=0)
    a = policy(obs)
    assert a.shape == (2,) and env.action_space.contains(a)
