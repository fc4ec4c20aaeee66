"""A* against brute force, the flood fill, and the path post-processing."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rc_envs.robot import planner

SQRT2 = math.sqrt(2.0)


def brute_force_length(blocked: np.ndarray, start, goal) -> float:
    """Bellman-Ford relaxation over every cell until nothing changes (same moves as A*)."""
    h, w = blocked.shape
    dist = np.full((h, w), np.inf)
    dist[start] = 0.0
    moves = [(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)]
    changed = True
    while changed:
        changed = False
        for i in range(h):
            for j in range(w):
                if blocked[i, j] or dist[i, j] == np.inf:
                    continue
                for di, dj in moves:
                    a, b = i + di, j + dj
                    if not (0 <= a < h and 0 <= b < w) or blocked[a, b]:
                        continue
                    if di and dj and (blocked[i + di, j] or blocked[i, j + dj]):
                        continue
                    c = dist[i, j] + (SQRT2 if di and dj else 1.0)
                    if c < dist[a, b] - 1e-12:
                        dist[a, b] = c
                        changed = True
    return dist[goal]


grids = st.integers(2, 9).flatmap(
    lambda n: st.tuples(
        st.lists(st.booleans(), min_size=n * n, max_size=n * n).map(
            lambda v, n=n: np.array(v, dtype=bool).reshape(n, n)
        ),
        st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)),
        st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)),
    )
)


@settings(max_examples=300, deadline=None)
@given(grids)
def test_astar_is_optimal_on_tiny_grids(case):
    blocked, start, goal = case
    blocked[start] = blocked[goal] = False
    best = brute_force_length(blocked, start, goal)
    cells = planner.astar(blocked, start, goal)
    if best == np.inf:
        assert cells is None
        return
    assert cells is not None and cells[0] == start and cells[-1] == goal
    steps = np.abs(np.diff(np.array(cells), axis=0))
    assert steps.size == 0 or steps.max() <= 1  # neighbours only
    for (i, j), (a, b) in zip(cells[:-1], cells[1:], strict=True):
        assert not blocked[a, b]
        if a != i and b != j:  # no corner cutting
            assert not blocked[a, j] and not blocked[i, b]
    assert planner.path_cost(cells) == np.float64(best) or math.isclose(
        planner.path_cost(cells), best, rel_tol=1e-9
    )


@settings(max_examples=200, deadline=None)
@given(grids)
def test_flood_fill_agrees_with_4_connected_search(case):
    blocked, start, goal = case
    blocked[start] = False
    # 4-connected reachability by plain BFS.
    seen, todo = {start}, [start]
    h, w = blocked.shape
    while todo:
        i, j = todo.pop()
        for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if 0 <= a < h and 0 <= b < w and not blocked[a, b] and (a, b) not in seen:
                seen.add((a, b))
                todo.append((a, b))
    assert planner.reachable(blocked, start, goal) == (goal in seen)


def test_astar_goes_around_a_wall():
    blocked = np.zeros((5, 5), dtype=bool)
    blocked[1:5, 2] = True
    cells = planner.astar(blocked, (4, 0), (4, 4))
    assert cells is not None
    assert all(not blocked[c] for c in cells)
    assert min(i for i, _ in cells) == 0  # over the top of the wall
    blocked[0, 2] = True
    assert planner.astar(blocked, (4, 0), (4, 4)) is None


def test_plan_path_is_smooth_even_and_clear():
    size, res = 10.0, 0.25
    walls = np.array([[5.0, 4.0, 0.1, 4.0]])  # a wall from y=0 to y=8 at x=5
    blocked = planner.occupancy(size, res, walls, inflate=0.65)
    start, goal = np.array([2.0, 2.0]), np.array([8.0, 2.0])
    path = planner.plan_path(blocked, res, start, goal, spacing=0.25)
    assert path is not None
    np.testing.assert_allclose(path[0], start)
    np.testing.assert_allclose(path[-1], goal)
    seg = np.hypot(*np.diff(path, axis=0).T)
    assert seg.max() <= 0.25 + 1e-9 and seg.min() > 0.9 * 0.25  # even in arc length
    assert planner.clearance(path, walls).min() >= 0.25
    assert path[:, 1].max() > 8.0  # around the wall's end


def test_rect_and_circle_distance():
    rect = np.array([[0.0, 0.0, 1.0, 0.5]])
    pts = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.5]])
    np.testing.assert_allclose(planner.rect_distance(pts, rect)[:, 0], [0.0, 1.0, math.sqrt(2)])
    circ = np.array([[0.0, 0.0, 1.0]])
    np.testing.assert_allclose(
        planner.circle_distance(pts, circ)[:, 0], [0.0, 1.0, math.hypot(2, 1.5) - 1]
    )
