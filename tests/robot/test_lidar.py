"""Lidar readings against analytic ray distances on a hand-made map."""

import math

import gymnasium as gym
import numpy as np
import pytest

import rc_envs  # noqa: F401  (registers the IDs)
from rc_envs.robot import maps

SIZE = 12.0
WALLS = np.array(maps.outer_walls(SIZE))  # an empty 12 m room


def _ray_rects(p, d, rects):
    best = math.inf
    for cx, cy, hx, hy in rects:
        lo, hi = np.array([cx - hx, cy - hy]), np.array([cx + hx, cy + hy])
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (lo - p) / d, (hi - p) / d
        tmin = np.nanmax(np.minimum(t1, t2))
        tmax = np.nanmin(np.maximum(t1, t2))
        if tmax >= max(tmin, 0.0):
            best = min(best, max(tmin, 0.0))
    return best


def _ray_circles(p, d, circles):
    best = math.inf
    for x, y, r in circles:
        f = p - np.array([x, y])
        b, c = f @ d, f @ f - r * r
        if b * b - c >= 0.0 and -b - math.sqrt(b * b - c) >= 0.0:
            best = min(best, -b - math.sqrt(b * b - c))
    return best


def test_lidar_matches_analytic_distances():
    boxes = np.array([[9.0, 6.0, 0.5, 1.0]])
    cylinders = np.array([[4.0, 9.0, 0.6]])
    yaw = 0.3
    layout = maps.custom_layout(
        WALLS, [5.0, 5.0], [10.0, 10.0], size=SIZE, start_yaw=yaw, boxes=boxes, cylinders=cylinders
    )
    env = gym.make("rc_envs/MobileRobot-v0", map_size=SIZE, lidar_range=6.0, n_beams=90)
    obs, _ = env.reset(seed=0, options={"layout": layout})
    u = env.unwrapped
    p = np.array([5.0, 5.0])
    expected = []
    for a in u.lidar_config.angles:
        d = np.array([math.cos(yaw + a), math.sin(yaw + a)])
        t = min(_ray_rects(p, d, np.vstack([WALLS, boxes])), _ray_circles(p, d, cylinders), 6.0)
        expected.append(t)
    expected = np.array(expected)
    np.testing.assert_allclose(u.lidar.distances, expected, atol=1e-9)
    np.testing.assert_allclose(obs[:90], expected / 6.0, atol=1e-6)  # float32 observation
    assert (expected < 6.0).any() and (expected == 6.0).any()  # both hits and misses tested
    np.testing.assert_array_equal(obs[:90], obs[90:180])  # both frames equal after reset


def test_lidar_sees_moving_obstacles_where_they_are_now():
    mover = np.array([[8.0, 3.0, 8.0, 9.0, 0.4, 0.6, 0.5]])  # at (8, 6) after reset
    layout = maps.custom_layout(WALLS, [5.0, 6.0], [10.0, 10.0], size=SIZE, movers=mover)
    env = gym.make("rc_envs/MobileRobot-v0", map_size=SIZE)
    env.reset(seed=0, options={"layout": layout})
    u = env.unwrapped
    assert u.lidar.distances[0] == pytest.approx(8.0 - 0.4 - 5.0)
    env.step(np.zeros(2))  # the mover advances 0.06 m along y: beam 0 hits it a bit farther
    x, y = 8.0, 6.0 + 0.06
    assert u.lidar.distances[0] == pytest.approx(x - math.sqrt(0.4**2 - (y - 6.0) ** 2) - 5.0)
