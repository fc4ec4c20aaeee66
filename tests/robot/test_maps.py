"""Property tests of the map generator over many seeds (no simulator needed)."""

import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rc_envs.robot import maps, planner

CONFIG = maps.MapConfig()
R = CONFIG.robot_radius


def _layout(seed: int, kind: str) -> maps.Layout:
    return maps.generate(CONFIG, np.random.default_rng(seed), kind)


@settings(max_examples=240, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(maps.KINDS))
def test_generated_maps_are_valid(seed, kind):
    lay = _layout(seed, kind)
    assert lay.kind == kind
    rects, circles = lay.static_obstacles()
    # Start and goal in free space, far enough apart, inside the map.
    for p in (lay.start, lay.goal):
        assert 0.0 < p[0] < lay.size and 0.0 < p[1] < lay.size
        assert planner.clearance(p, rects, circles) > R
    assert math.dist(lay.start, lay.goal) >= CONFIG.min_goal_distance
    # Reference path: from start to goal, clear of the permanent obstacles by the robot radius.
    np.testing.assert_allclose(lay.path[0], lay.start)
    np.testing.assert_allclose(lay.path[-1], lay.goal)
    assert planner.clearance(lay.path, lay.walls).min() >= R
    assert np.hypot(*np.diff(lay.path, axis=0).T).sum() <= CONFIG.max_path_length
    # Solvable around the static obstacles with the robot radius as clearance (independent check:
    # flood fill, not the generator's A*).
    res = CONFIG.resolution
    blocked = planner.occupancy(lay.size, res, rects, circles, inflate=R)
    shape = blocked.shape
    assert planner.reachable(
        blocked, planner.to_cell(lay.start, res, shape), planner.to_cell(lay.goal, res, shape)
    )
    # Obstacle counts and kinds: kinds 0 and 2 move, 1 and 3 do not.
    n_static, n_moving = CONFIG.counts(kind)
    assert len(lay.boxes) + len(lay.cylinders) == n_static
    assert len(lay.movers) == n_moving
    assert lay.dynamic == (kind in maps.DYNAMIC_KINDS)
    # Patrols keep clear of the walls and of the start.
    for m in lay.movers:
        seg = np.linspace(m[0:2], m[2:4], 20)
        assert planner.clearance(seg, lay.walls).min() >= m[4]
        assert planner.clearance(lay.start, np.empty((0, 4)), np.c_[seg, np.full(20, m[4])]) > R


def test_same_seed_same_map_and_different_seeds_differ():
    a, b, c = _layout(7, "rooms"), _layout(7, "rooms"), _layout(8, "rooms")
    for name in ("walls", "boxes", "cylinders", "movers", "start", "goal", "path"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.start, c.start)


def test_kinds_drawn_from_config():
    cfg = maps.MapConfig(kinds=("hall", "corridor"))
    rng = np.random.default_rng(0)
    kinds = {maps.generate(cfg, rng).kind for _ in range(30)}
    assert kinds == {"hall", "corridor"}


def test_movers_patrol_their_segment():
    m = np.array([[0.0, 0.0, 2.0, 0.0, 0.3, 0.5, 0.0]])
    pos = maps.mover_positions(m, np.array([0.0, 0.5, 1.0, 1.5, 2.0]).reshape(-1))
    assert pos.shape == (5, 2)
    m5 = np.repeat(m, 5, axis=0)
    pos = maps.mover_positions(m5, np.array([0.0, 0.5, 1.0, 1.5, 2.0]))
    np.testing.assert_allclose(pos[:, 0], [0.0, 1.0, 2.0, 1.0, 0.0])
    assert maps.mover_phase_rate(m)[0] == pytest.approx(0.25)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"min_goal_distance": 40.0}, "min_goal_distance"),
        ({"n_static": maps.MAX_STATIC + 1}, "n_static"),
        ({"n_moving": -1}, "n_moving"),
        ({"kinds": ("maze",)}, "maze"),
        ({"size": 8.0}, "too small"),
        ({"max_path_length": 3.0}, "max_path_length"),
    ],
)
def test_impossible_settings_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        maps.MapConfig(**kwargs)


def test_unsatisfiable_maps_fail_fast_and_say_why():
    # Start and goal must be 15 m apart: only far corners qualify, and the shelves lengthen the way.
    cfg = maps.MapConfig(size=12.0, kinds=("warehouse",), min_goal_distance=15.0, max_tries=5)
    t = time.perf_counter()
    with pytest.raises(ValueError, match="5 tries.*no start/goal pair at least 15.0 m apart"):
        maps.generate(cfg, np.random.default_rng(0))
    assert time.perf_counter() - t < 5.0


def test_custom_layout_plans_or_refuses():
    walls = np.array(
        [[5.0, 0.1, 5.0, 0.1], [5.0, 9.9, 5.0, 0.1], [0.1, 5.0, 0.1, 5.0], [9.9, 5.0, 0.1, 5.0]]
    )
    lay = maps.custom_layout(walls, [2.0, 5.0], [8.0, 5.0], size=10.0)
    assert planner.clearance(lay.path, walls).min() >= R
    closed = np.vstack([walls, [[5.0, 5.0, 0.1, 5.0]]])
    with pytest.raises(ValueError, match="no reference path"):
        maps.custom_layout(closed, [2.0, 5.0], [8.0, 5.0], size=10.0)
