"""Reference-path planning: occupancy grids, A*, line-of-sight shortcuts, rounding, resampling.

The reference path is planned over the *permanent* obstacles only (Freitag et al., Sec. IV-B: "a
reference path is computed using A*, considering only permanent obstacles"), on a grid whose
obstacles are inflated by the robot radius plus a margin, so the smoothed path keeps the robot clear
of every wall. Everything here is plain numpy/Python: no simulator.

Rectangles are axis-aligned, ``(cx, cy, hx, hy)`` (centre and half sizes, as MuJoCo box geoms);
circles are ``(x, y, r)``. Grid cell ``(i, j)`` (row ``i`` along y, column ``j`` along x) has its
centre at ``((j + 0.5) * res, (i + 0.5) * res)``.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

SQRT2 = math.sqrt(2.0)


def rect_distance(points: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """Euclidean distance from each point ``(..., 2)`` to each rectangle ``(n, 4)``: ``(..., n)``.

    Zero inside a rectangle.
    """
    p = np.asarray(points, dtype=np.float64)[..., None, :]
    r = np.asarray(rects, dtype=np.float64).reshape(-1, 4)
    dx = np.maximum(np.abs(p[..., 0] - r[:, 0]) - r[:, 2], 0.0)
    dy = np.maximum(np.abs(p[..., 1] - r[:, 1]) - r[:, 3], 0.0)
    return np.hypot(dx, dy)


def circle_distance(points: np.ndarray, circles: np.ndarray) -> np.ndarray:
    """Distance from each point ``(..., 2)`` to each circle ``(n, 3)``, 0 inside: ``(..., n)``."""
    p = np.asarray(points, dtype=np.float64)[..., None, :]
    c = np.asarray(circles, dtype=np.float64).reshape(-1, 3)
    d = np.hypot(p[..., 0] - c[:, 0], p[..., 1] - c[:, 1]) - c[:, 2]
    return np.maximum(d, 0.0)


def clearance(
    points: np.ndarray, rects: np.ndarray, circles: np.ndarray | None = None
) -> np.ndarray:
    """Distance from each point ``(..., 2)`` to the nearest rectangle or circle (inf if none)."""
    points = np.asarray(points, dtype=np.float64)
    out = np.full(points.shape[:-1], np.inf)
    if len(rects):
        out = np.minimum(out, rect_distance(points, rects).min(axis=-1))
    if circles is not None and len(circles):
        out = np.minimum(out, circle_distance(points, circles).min(axis=-1))
    return out


def cell_centers(size: float, res: float) -> np.ndarray:
    """Centres of the ``n x n`` grid cells covering ``[0, size]^2``, shape ``(n, n, 2)``."""
    n = int(math.ceil(size / res - 1e-9))
    c = (np.arange(n) + 0.5) * res
    xs, ys = np.meshgrid(c, c)
    return np.stack([xs, ys], axis=-1)


def occupancy(
    size: float,
    res: float,
    rects: np.ndarray,
    circles: np.ndarray | None = None,
    inflate: float = 0.0,
) -> np.ndarray:
    """Boolean grid, True where a cell centre lies within ``inflate`` of an obstacle."""
    return clearance(cell_centers(size, res), rects, circles) <= inflate


def to_cell(point: np.ndarray, res: float, shape: tuple[int, int]) -> tuple[int, int]:
    """The ``(row, col)`` cell containing ``point``, clamped to the grid."""
    j = min(max(int(point[0] // res), 0), shape[1] - 1)
    i = min(max(int(point[1] // res), 0), shape[0] - 1)
    return i, j


def astar(
    blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int]
) -> list[tuple[int, int]] | None:
    """Shortest 8-connected cell path from ``start`` to ``goal`` on a boolean ``blocked`` grid.

    Straight moves cost 1, diagonal moves sqrt(2); a diagonal move needs both cells it passes
    between to be free (no corner cutting). The octile heuristic is admissible and consistent, so
    the result is optimal (Hart et al., 1968). Ties break by insertion order: deterministic, no
    randomness. Returns the cells from start to goal inclusive, or ``None`` if unreachable.
    """
    h, w = blocked.shape
    stride = w + 2  # one blocked cell of padding on every side: no bounds checks in the loop
    pad = np.ones((h + 2, w + 2), dtype=bool)
    pad[1:-1, 1:-1] = blocked
    wall = pad.ravel().tolist()
    s = (start[0] + 1) * stride + start[1] + 1
    g = (goal[0] + 1) * stride + goal[1] + 1
    if wall[s] or wall[g]:
        return None
    gy, gx = divmod(g, stride)
    # (offset, cost, the two cells a diagonal passes between; a straight move names its own target)
    moves = (
        (1, 1.0, 1, 1),
        (-1, 1.0, -1, -1),
        (stride, 1.0, stride, stride),
        (-stride, 1.0, -stride, -stride),
        (stride + 1, SQRT2, stride, 1),
        (stride - 1, SQRT2, stride, -1),
        (-stride + 1, SQRT2, -stride, 1),
        (-stride - 1, SQRT2, -stride, -1),
    )
    inf = math.inf
    cost = [inf] * len(wall)
    parent = [-1] * len(wall)
    closed = bytearray(len(wall))
    cost[s] = 0.0
    k = SQRT2 - 2.0
    heap = [(0.0, 0, s)]
    push, pop = heapq.heappush, heapq.heappop
    count = 1
    while heap:
        _, _, u = pop(heap)
        if closed[u]:
            continue
        if u == g:
            break
        closed[u] = 1
        cu = cost[u]
        for step, move_cost, a, b in moves:
            v = u + step
            if wall[v] or closed[v] or wall[u + a] or wall[u + b]:
                continue
            c = cu + move_cost
            if c < cost[v]:
                cost[v] = c
                parent[v] = u
                vy, vx = divmod(v, stride)
                dx, dy = abs(vx - gx), abs(vy - gy)
                push(heap, (c + dx + dy + k * (dx if dx < dy else dy), count, v))
                count += 1
    if cost[g] == inf:
        return None
    cells = []
    u = g
    while u != -1:
        i, j = divmod(u, stride)
        cells.append((i - 1, j - 1))
        u = parent[u]
    return cells[::-1]


def path_cost(cells: list[tuple[int, int]]) -> float:
    """Length of a cell path in cells (1 per straight move, sqrt(2) per diagonal)."""
    a = np.asarray(cells, dtype=np.float64)
    return float(np.hypot(*np.diff(a, axis=0).T).sum()) if len(a) > 1 else 0.0


def reachable(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> bool:
    """Whether ``goal`` is 4-connected to ``start`` through free cells (vectorised flood fill).

    4-connectivity is the conservative choice: a 4-connected route never squeezes diagonally
    between two blocked cells.
    """
    free = ~blocked
    if not (free[start] and free[goal]):
        return False
    reach = np.zeros_like(free)
    reach[start] = True
    while True:
        grown = reach.copy()
        grown[1:] |= reach[:-1]
        grown[:-1] |= reach[1:]
        grown[:, 1:] |= reach[:, :-1]
        grown[:, :-1] |= reach[:, 1:]
        grown &= free
        if grown[goal]:
            return True
        if np.array_equal(grown, reach):
            return False
        reach = grown


def line_free(blocked: np.ndarray, res: float, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether segment ``a``-``b`` (world coordinates inside the grid) crosses only free cells."""
    n = max(int(math.ceil(math.dist(a, b) / (0.25 * res))), 1)
    t = np.arange(n + 1) * (1.0 / n)
    j = ((a[0] + t * (b[0] - a[0])) * (1.0 / res)).astype(np.intp)
    i = ((a[1] + t * (b[1] - a[1])) * (1.0 / res)).astype(np.intp)
    h, w = blocked.shape
    np.minimum(j, w - 1, out=j)
    np.minimum(i, h - 1, out=i)
    return not blocked[i, j].any()


def shortcut(blocked: np.ndarray, res: float, points: np.ndarray) -> np.ndarray:
    """Drop the vertices of a polyline that line of sight on ``blocked`` makes unnecessary."""
    if len(points) <= 2:
        return points
    keep = [0]
    anchor, j = 0, 2
    while j < len(points):
        if not line_free(blocked, res, points[anchor], points[j]):
            anchor = j - 1
            keep.append(anchor)
        j += 1
    keep.append(len(points) - 1)
    return points[keep]


def round_corners(points: np.ndarray, cut: float, n: int = 6) -> np.ndarray:
    """Replace each interior vertex by a quadratic Bezier arc from ``cut`` before to after it.

    The cut is at most 0.45 of each adjacent segment, so arcs never overlap. The arc stays inside
    the corner's triangle and deviates at most ``cut / 2`` from the polyline.
    """
    if len(points) <= 2 or cut <= 0.0:
        return points
    out = [points[0]]
    t = np.linspace(0.0, 1.0, n)[:, None]
    for k in range(1, len(points) - 1):
        p, v, q = points[k - 1], points[k], points[k + 1]
        u1, u2 = v - p, q - v
        l1, l2 = float(np.hypot(*u1)), float(np.hypot(*u2))
        c = min(cut, 0.45 * l1, 0.45 * l2)
        a, b = v - u1 / l1 * c, v + u2 / l2 * c
        out.extend((1 - t) ** 2 * a + 2 * (1 - t) * t * v + t**2 * b)
    out.append(points[-1])
    return np.asarray(out)


def resample(points: np.ndarray, spacing: float) -> np.ndarray:
    """Points evenly spaced by arc length along a polyline (the last point is kept exactly)."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-9])
    points, seg = points[keep], seg[seg > 1e-9]
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] == 0.0:
        return points[:1].copy()
    n = max(int(math.ceil(s[-1] / spacing)), 1)
    q = np.linspace(0.0, s[-1], n + 1)
    return np.stack([np.interp(q, s, points[:, 0]), np.interp(q, s, points[:, 1])], axis=1)


def plan_path(
    blocked: np.ndarray,
    res: float,
    start: np.ndarray,
    goal: np.ndarray,
    spacing: float = 0.25,
    corner_cut: float = 0.3,
) -> np.ndarray | None:
    """A smooth reference polyline from ``start`` to ``goal`` avoiding ``blocked``, or ``None``.

    A* on the grid, then line-of-sight shortcuts, rounded corners, and even resampling at
    ``spacing`` metres. ``blocked`` should already be inflated by the clearance the path needs
    plus ``corner_cut / 2 + res`` (rounding and discretisation eat into it).
    """
    start = np.asarray(start, dtype=np.float64)
    goal = np.asarray(goal, dtype=np.float64)
    cells = astar(blocked, to_cell(start, res, blocked.shape), to_cell(goal, res, blocked.shape))
    if cells is None:
        return None
    pts = cell_points(cells, res)
    pts[0], pts[-1] = start, goal
    return smooth(blocked, res, pts, spacing, corner_cut)


def cell_points(cells: list[tuple[int, int]], res: float) -> np.ndarray:
    """World coordinates ``(k, 2)`` of the centres of grid cells ``(row, col)``."""
    return (np.asarray(cells, dtype=np.float64)[:, ::-1] + 0.5) * res


def smooth(
    blocked: np.ndarray, res: float, points: np.ndarray, spacing: float, corner_cut: float
) -> np.ndarray:
    """Line-of-sight shortcuts, rounded corners and even resampling of a free polyline."""
    pts = shortcut(blocked, res, points)
    pts = round_corners(pts, corner_cut)
    return resample(pts, spacing)
