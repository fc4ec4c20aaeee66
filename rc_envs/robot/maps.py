"""Seeded random maps: permanent walls and corridors, temporary static and moving obstacles.

Four layout kinds follow the paper's example maps (Freitag et al., Fig. "maps"): kinds 0 and 2
(``rooms``, ``hall``) have moving obstacles, kinds 1 and 3 (``corridor``, ``warehouse``) only static
ones. A map holds

- permanent structure: outer walls and interior walls/pillars/shelves (axis-aligned boxes),
- temporary static obstacles: boxes and cylinders, about half of them dropped near the reference
  path (20-36 % of all, depending on the kind, end up blocking it, so the robot must leave it),
- moving obstacles: cylinders patrolling back and forth across the reference path,
- a start pose and a goal at least ``min_goal_distance`` apart, both in free space,
- the reference path (A* over the permanent obstacles only, see ``planner``).

Every map is solvable: on a grid of the permanent *and* static obstacles inflated by the robot
radius plus ``SOLVE_MARGIN``, A* finds a way from start to goal at most ``MAX_DETOUR`` times the
reference path (+ 2 m) long (moving obstacles are not counted: they move out of the way). All
randomness comes from the ``numpy.random.Generator`` passed in, so the same seed gives the same map.
Generation retries a bounded number of times and raises ``ValueError`` saying what failed, never
hangs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rc_envs.robot import planner

KINDS: tuple[str, ...] = ("rooms", "corridor", "hall", "warehouse")
DYNAMIC_KINDS: frozenset[str] = frozenset({"rooms", "hall"})
# (static obstacles, moving obstacles) of each kind when the config does not override them.
DEFAULT_COUNTS: dict[str, tuple[int, int]] = {
    "rooms": (2, 3),
    "corridor": (4, 0),
    "hall": (2, 4),
    "warehouse": (5, 0),
}
# Capacities of the MuJoCo model's geom pools (model.py builds this many of each, once).
MAX_WALLS = 16
MAX_STATIC = 12
MAX_MOVING = 8
# Extra inflation of the planning grid beyond the robot radius: corner rounding may deviate by
# corner_cut / 2 and grid discretisation by res / sqrt(2), so the path keeps >= robot_radius.
PATH_MARGIN = 0.4
CORNER_CUT = 0.3
# Temporary static obstacles must leave a way at least 2 * (robot_radius + SOLVE_MARGIN) wide.
SOLVE_MARGIN = 0.25
MAX_DETOUR = 1.3  # ... and a way at most 1.3 x the reference path + 2 m long
DOOR = 2.0  # door and gap widths in metres: wider than 2 * (robot_radius + PATH_MARGIN) + res


@dataclass(frozen=True)
class MapConfig:
    """Settings of the map generator.

    Args:
        size: side of the square map in metres (outer walls included).
        kinds: layout kinds to draw from uniformly, a subset of ``KINDS``.
        min_goal_distance: minimum straight-line distance between start and goal (m).
        max_path_length: longest accepted reference path (m); 300 steps at v_ref = 1.2 m/s and
            dt = 0.1 s cover 36 m.
        robot_radius: the robot's radius (m); the path and the solvability check keep this
            clearance.
        n_static, n_moving: obstacle counts on every kind; ``None`` uses ``DEFAULT_COUNTS``.
        resolution: planning grid cell size (m).
        path_spacing: spacing of the resampled reference path (m).
        wall_thickness: thickness of every wall (m).
        max_tries: how many maps to try before giving up with ``ValueError``.
    """

    size: float = 16.0
    kinds: tuple[str, ...] = KINDS
    min_goal_distance: float = 5.0
    max_path_length: float = 30.0
    robot_radius: float = 0.25
    n_static: int | None = None
    n_moving: int | None = None
    resolution: float = 0.25
    path_spacing: float = 0.25
    wall_thickness: float = 0.2
    max_tries: int = 30

    def __post_init__(self) -> None:
        kinds = (self.kinds,) if isinstance(self.kinds, str) else tuple(self.kinds)
        unknown = [k for k in kinds if k not in KINDS]
        if not kinds or unknown:
            raise ValueError(f"unknown map kinds {unknown or kinds!r}; known: {list(KINDS)}")
        object.__setattr__(self, "kinds", kinds)
        for name in ("size", "robot_radius", "resolution", "path_spacing", "wall_thickness"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")
        if self.size < 12.0:
            raise ValueError(f"size={self.size} m is too small: the layouts need at least 12 m")
        inner = self.size - 2.0 * (self.wall_thickness + self.robot_radius)
        if not 0.0 <= self.min_goal_distance < inner * math.sqrt(2.0):
            raise ValueError(
                f"min_goal_distance={self.min_goal_distance} m cannot fit: the free part of a "
                f"{self.size} m map has a diagonal of {inner * math.sqrt(2.0):.1f} m"
            )
        if self.max_path_length < self.min_goal_distance:
            raise ValueError(
                f"max_path_length={self.max_path_length} m is shorter than "
                f"min_goal_distance={self.min_goal_distance} m"
            )
        for name, cap in (("n_static", MAX_STATIC), ("n_moving", MAX_MOVING)):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, int) and 0 <= value <= cap):
                raise ValueError(
                    f"{name} must be an int in [0, {cap}] (model capacity), got {value!r}"
                )
        if not (isinstance(self.max_tries, int) and self.max_tries >= 1):
            raise ValueError(f"max_tries must be a positive int, got {self.max_tries!r}")

    def counts(self, kind: str) -> tuple[int, int]:
        """``(n_static, n_moving)`` for ``kind``."""
        n_static, n_moving = DEFAULT_COUNTS[kind]
        return (
            n_static if self.n_static is None else self.n_static,
            n_moving if self.n_moving is None else self.n_moving,
        )


def _empty(cols: int) -> np.ndarray:
    return np.zeros((0, cols))


@dataclass(frozen=True)
class Layout:
    """One map. Rectangles are ``(cx, cy, hx, hy)``, cylinders ``(x, y, r)``.

    ``movers`` rows are ``(ax, ay, bx, by, radius, speed, phase)``: a cylinder patrolling segment
    A-B at ``speed`` m/s; ``phase`` in [0, 2) is where it starts (0 at A, 1 at B, back to A at 2).
    """

    kind: str
    size: float
    walls: np.ndarray
    start: np.ndarray
    start_yaw: float
    goal: np.ndarray
    path: np.ndarray
    boxes: np.ndarray = field(default_factory=lambda: _empty(4))
    cylinders: np.ndarray = field(default_factory=lambda: _empty(3))
    movers: np.ndarray = field(default_factory=lambda: _empty(7))

    @property
    def dynamic(self) -> bool:
        """Whether the map has moving obstacles."""
        return len(self.movers) > 0

    def static_obstacles(self) -> tuple[np.ndarray, np.ndarray]:
        """All static rectangles (walls and boxes) and circles (cylinders)."""
        return np.concatenate([self.walls, self.boxes]), self.cylinders


def mover_positions(movers: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """Positions ``(n, 2)`` of patrolling obstacles at ``phase`` (a triangle wave over A-B)."""
    u = 1.0 - np.abs(np.mod(phase, 2.0) - 1.0)  # 0 at A (phase 0), 1 at B (phase 1)
    return movers[:, 0:2] + u[:, None] * (movers[:, 2:4] - movers[:, 0:2])


def mover_phase_rate(movers: np.ndarray) -> np.ndarray:
    """Phase advance per second of each mover: ``speed / |B - A|``."""
    length = np.hypot(movers[:, 2] - movers[:, 0], movers[:, 3] - movers[:, 1])
    return movers[:, 5] / np.maximum(length, 1e-9)


# --- permanent structure -------------------------------------------------------------------------


def outer_walls(size: float, thickness: float = 0.2) -> list[tuple[float, float, float, float]]:
    """The four boundary walls of a ``size`` x ``size`` m map as ``(cx, cy, hx, hy)`` boxes (centre,
    half extents), the first walls of every generated map and a start for ``custom_layout``."""
    h, t = size / 2.0, thickness
    return [
        (h, t / 2, h, t / 2),
        (h, size - t / 2, h, t / 2),
        (t / 2, h, t / 2, h),
        (size - t / 2, h, t / 2, h),
    ]


def _wall(
    vertical: bool, at: float, lo: float, hi: float, doors: list[float], t: float
) -> list[tuple[float, float, float, float]]:
    """A straight wall from ``lo`` to ``hi`` at ``at``, with DOOR-wide gaps centred at ``doors``."""
    edges = [lo]
    for c in sorted(doors):
        edges += [c - DOOR / 2, c + DOOR / 2]
    edges.append(hi)
    out = []
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        if b - a > 1e-6:
            m, h = (a + b) / 2, (b - a) / 2
            out.append((at, m, t / 2, h) if vertical else (m, at, h, t / 2))
    return out


def _uniform(rng: np.random.Generator, lo: float, hi: float, what: str) -> float:
    if hi < lo:
        raise ValueError(f"the map is too small for {what}")
    return float(rng.uniform(lo, hi))


def _rooms(size: float, t: float, rng: np.random.Generator) -> list:
    """Four rooms: a cross of walls, two doors in each wall."""
    xv = size / 2 + rng.uniform(-1.5, 1.5)
    yh = size / 2 + rng.uniform(-1.5, 1.5)
    m = t + 1.0 + DOOR / 2  # keep doors away from the corners

    def doors(split: float) -> list[float]:
        return [
            _uniform(rng, m, split - m, "rooms doors"),
            _uniform(rng, split + m, size - m, "rooms doors"),
        ]

    walls = outer_walls(size, t)
    walls += _wall(True, xv, t, size - t, doors(yh), t)
    walls += _wall(False, yh, t, size - t, doors(xv), t)
    return walls


def _corridor(size: float, t: float, rng: np.random.Generator) -> list:
    """A serpentine: two long walls with their gaps at opposite ends."""
    walls = outer_walls(size, t)
    left_first = bool(rng.integers(2))
    gap = DOOR + 0.4
    for k, frac in enumerate((1 / 3, 2 / 3)):
        y = size * frac + rng.uniform(-0.7, 0.7)
        left = left_first == (k == 0)
        centre = t + gap / 2 if left else size - t - gap / 2
        walls += [w for w in _wall(False, y, t, size - t, [centre], t)]
    return walls


def _hall(size: float, t: float, rng: np.random.Generator) -> list:
    """An open hall with a jittered 3x3 grid of pillars, some missing."""
    walls = outer_walls(size, t)
    for i in range(3):
        for j in range(3):
            if rng.uniform() < 0.25:
                continue
            x = size * (i + 1) / 4 + rng.uniform(-0.8, 0.8)
            y = size * (j + 1) / 4 + rng.uniform(-0.8, 0.8)
            walls.append((x, y, rng.uniform(0.3, 0.6), rng.uniform(0.3, 0.6)))
    return walls


def _warehouse(size: float, t: float, rng: np.random.Generator) -> list:
    """Three rows of shelves with a cross aisle each."""
    walls = outer_walls(size, t)
    end = t + DOOR  # aisle between shelf ends and the outer walls
    for i in range(3):
        x = size * (i + 1) / 4 + rng.uniform(-0.4, 0.4)
        gap = _uniform(rng, end + 2.0, size - end - 2.0, "warehouse aisles")
        walls += _wall(True, x, end, size - end, [gap], 0.7)
    return walls


_BUILDERS = {"rooms": _rooms, "corridor": _corridor, "hall": _hall, "warehouse": _warehouse}


# --- generation ----------------------------------------------------------------------------------


class _Failure(Exception):
    """One try failed; the message says why (reported if every try fails)."""


def generate(config: MapConfig, rng: np.random.Generator, kind: str | None = None) -> Layout:
    """A random solvable map of ``kind`` (default: drawn uniformly from ``config.kinds``)."""
    if kind is not None and kind not in KINDS:
        raise ValueError(f"unknown map kind {kind!r}; known: {list(KINDS)}")
    reasons: list[str] = []
    for _ in range(config.max_tries):
        k = kind if kind is not None else config.kinds[int(rng.integers(len(config.kinds)))]
        try:
            return _try_generate(config, rng, k)
        except _Failure as e:
            reasons.append(f"{k}: {e}")
    summary = "; ".join(sorted(set(reasons)))
    raise ValueError(f"could not generate a map in {config.max_tries} tries ({summary})")


def _try_generate(config: MapConfig, rng: np.random.Generator, kind: str) -> Layout:
    size, res, r = config.size, config.resolution, config.robot_radius
    walls = np.asarray(_BUILDERS[kind](size, config.wall_thickness, rng), dtype=np.float64)
    centers = planner.cell_centers(size, res)
    wall_clear = planner.clearance(centers, walls)
    blocked = wall_clear <= r + PATH_MARGIN
    start, goal, path = _start_goal(config, rng, centers, blocked)
    d = path[min(4, len(path) - 1)] - path[0]
    start_yaw = float(np.arctan2(d[1], d[0]) + rng.uniform(-0.5, 0.5))
    n_static, n_moving = config.counts(kind)
    boxes, cylinders = _place_static(
        config, rng, n_static, walls, centers, wall_clear, start, goal, path
    )
    movers = _place_moving(
        config, rng, n_moving, walls, centers, blocked, start, goal, path, boxes, cylinders
    )
    return Layout(
        kind=kind,
        size=size,
        walls=walls,
        start=start,
        start_yaw=start_yaw,
        goal=goal,
        path=path,
        boxes=boxes,
        cylinders=cylinders,
        movers=movers,
    )


def _jitter(rng: np.random.Generator, center: np.ndarray, res: float) -> np.ndarray:
    return center + rng.uniform(-0.4 * res, 0.4 * res, size=2)


def _start_goal(
    config: MapConfig, rng: np.random.Generator, centers: np.ndarray, blocked: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    free = centers[~blocked]
    if len(free) < 2:
        raise _Failure("no free space for start and goal")
    # Bias goals to straight-line distances that usually give paths under max_path_length.
    far = max(config.min_goal_distance + 1.0, 0.6 * config.max_path_length)
    res, shape = config.resolution, blocked.shape
    for _ in range(20):
        start = _jitter(rng, free[int(rng.integers(len(free)))], res)
        dist = np.hypot(*(free - start).T)
        ok = np.flatnonzero((dist >= config.min_goal_distance + 0.5) & (dist <= far))
        if len(ok) == 0:
            continue
        goal = _jitter(rng, free[ok[int(rng.integers(len(ok)))]], res)
        cells = planner.astar(
            blocked, planner.to_cell(start, res, shape), planner.to_cell(goal, res, shape)
        )
        if cells is None:
            continue
        pts = planner.cell_points(cells, res)
        pts[0], pts[-1] = start, goal
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        if s[-1] > config.max_path_length:
            # Too long: move the goal back along the path. A prefix of a shortest path is a
            # shortest path, so no new search is needed.
            fits = np.flatnonzero(
                (s <= config.max_path_length)
                & (np.hypot(*(pts - start).T) >= config.min_goal_distance)
            )
            if len(fits) == 0:
                continue
            k = int(fits[-1])
            goal = _jitter(rng, (np.asarray(cells[k][::-1], dtype=np.float64) + 0.5) * res, res)
            pts = pts[: k + 1].copy()
            pts[-1] = goal
            if math.dist(start, goal) < config.min_goal_distance:
                continue
        path = planner.smooth(blocked, res, pts, config.path_spacing, CORNER_CUT)
        if len(path) >= 2:
            return start, goal, path
    raise _Failure(
        f"no start/goal pair at least {config.min_goal_distance} m apart joined by a path of at "
        f"most {config.max_path_length} m"
    )


def _path_point(rng: np.random.Generator, path: np.ndarray, lo: float, hi_from_end: float):
    """A random point on ``path``, ``lo`` m or more from its start and ``hi_from_end`` from its end,
    with the path's unit tangent there; ``None`` if the path is too short."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    if s[-1] - hi_from_end <= lo:
        return None
    q = rng.uniform(lo, s[-1] - hi_from_end)
    k = min(int(np.searchsorted(s, q)), len(path) - 1)
    k = max(k, 1)
    tangent = path[k] - path[k - 1]
    p = path[k - 1] + tangent * (q - s[k - 1]) / max(s[k] - s[k - 1], 1e-9)
    return p, tangent / max(float(np.hypot(*tangent)), 1e-9)


def _place_static(
    config: MapConfig,
    rng: np.random.Generator,
    n: int,
    walls: np.ndarray,
    centers: np.ndarray,
    wall_clear: np.ndarray,
    start: np.ndarray,
    goal: np.ndarray,
    path: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    if n == 0:
        return _empty(4), _empty(3)
    r, res = config.robot_radius, config.resolution
    length = float(np.hypot(*np.diff(path, axis=0).T).sum())
    # Room for an obstacle of bounding radius <= 0.71 m and a way around it (see below).
    spots = centers[wall_clear > 0.75 + 2.0 * (r + SOLVE_MARGIN)]
    if len(spots) == 0:
        raise _Failure("no free space for static obstacles")
    for _ in range(10):
        boxes: list[tuple] = []
        cylinders: list[tuple] = []
        placed: list[tuple[float, float, float]] = []  # bounding circles
        for _ in range(n):
            for _ in range(30):
                is_box = bool(rng.integers(2))
                hx, hy = rng.uniform(0.25, 0.5, size=2)
                radius = float(rng.uniform(0.2, 0.4))
                extent = float(np.hypot(hx, hy)) if is_box else radius
                on_path = rng.uniform() < 0.5 and _path_point(rng, path, 2.0, 2.0)
                if on_path:
                    p, tangent = on_path
                    p = p + np.array([-tangent[1], tangent[0]]) * rng.uniform(-0.6, 0.6)
                else:
                    p = _jitter(rng, spots[int(rng.integers(len(spots)))], res)
                if (
                    math.dist(p, start) < extent + r + 0.6
                    or math.dist(p, goal) < extent + r + 0.6
                    # A robot-wide way around it on every side, so no single obstacle plugs a
                    # door or corridor (pairs still can: the A* check below catches those).
                    or planner.rect_distance(p, walls).min() < extent + 2.0 * (r + SOLVE_MARGIN)
                    or any(math.dist(p, q[:2]) < extent + q[2] + 0.1 for q in placed)
                ):
                    continue
                placed.append((p[0], p[1], extent))
                if is_box:
                    boxes.append((p[0], p[1], hx, hy))
                else:
                    cylinders.append((p[0], p[1], radius))
                break
        if len(placed) < n:
            raise _Failure(f"could place only {len(placed)} of {n} static obstacles")
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        c = np.asarray(cylinders, dtype=np.float64).reshape(-1, 3)
        # Solvable with the robot's radius plus SOLVE_MARGIN as clearance (gaps of at least
        # 2 (r + margin)), and without a long detour: the temporary obstacles should make the robot
        # leave the path locally, not send it through another part of the map.
        blocked = (wall_clear <= r + SOLVE_MARGIN) | (
            planner.clearance(centers, b, c) <= r + SOLVE_MARGIN
        )
        shape = blocked.shape
        cells = planner.astar(
            blocked, planner.to_cell(start, res, shape), planner.to_cell(goal, res, shape)
        )
        if cells is not None and planner.path_cost(cells) * res <= MAX_DETOUR * length + 2.0:
            return b, c
    raise _Failure(
        f"every placement of {n} static obstacles blocked the way to the goal or forced a detour"
    )


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    d = b - a
    t = float(np.clip(np.dot(p - a, d) / max(float(np.dot(d, d)), 1e-12), 0.0, 1.0))
    return math.dist(p, a + t * d)


def _place_moving(
    config: MapConfig,
    rng: np.random.Generator,
    n: int,
    walls: np.ndarray,
    centers: np.ndarray,
    blocked: np.ndarray,
    start: np.ndarray,
    goal: np.ndarray,
    path: np.ndarray,
    boxes: np.ndarray,
    cylinders: np.ndarray,
) -> np.ndarray:
    if n == 0:
        return _empty(7)
    r = config.robot_radius
    free = centers[~blocked]
    others = [(b[0], b[1], float(np.hypot(b[2], b[3]))) for b in boxes]
    others += [tuple(c) for c in cylinders]
    movers: list[tuple] = []
    for _ in range(n * 20):
        if len(movers) == n:
            break
        radius = float(rng.uniform(0.25, 0.4))
        speed = float(rng.uniform(0.3, 0.8))
        spot = _path_point(rng, path, 3.0, 1.5)
        if spot:  # patrol across the reference path
            c, tangent = spot
            normal = np.array([-tangent[1], tangent[0]])
            ang = rng.uniform(-0.6, 0.6)
            u = np.array(
                [
                    normal[0] * math.cos(ang) - normal[1] * math.sin(ang),
                    normal[0] * math.sin(ang) + normal[1] * math.cos(ang),
                ]
            )
        else:
            c = _jitter(rng, free[int(rng.integers(len(free)))], config.resolution)
            ang = rng.uniform(0.0, 2.0 * math.pi)
            u = np.array([math.cos(ang), math.sin(ang)])
        half = float(rng.uniform(1.0, 3.0))
        # Shrink the patrol to the part around c that keeps clear of the permanent walls.
        ts = np.linspace(-half, half, 41)
        ok = planner.rect_distance(c + ts[:, None] * u, walls).min(axis=1) >= radius + 0.05
        mid = 20
        if not ok[mid]:
            continue
        lo = mid
        while lo > 0 and ok[lo - 1]:
            lo -= 1
        hi = mid
        while hi < 40 and ok[hi + 1]:
            hi += 1
        a, b = c + ts[lo] * u, c + ts[hi] * u
        if math.dist(a, b) < 1.0:
            continue
        if (
            _segment_distance(start, a, b) < radius + r + 1.0
            or _segment_distance(goal, a, b) < radius + r + 0.5
            or any(
                _segment_distance(np.asarray(q[:2]), a, b) < radius + q[2] + 0.05 for q in others
            )
        ):
            continue
        movers.append((a[0], a[1], b[0], b[1], radius, speed, float(rng.uniform(0.0, 2.0))))
    if len(movers) < n:
        raise _Failure(f"could place only {len(movers)} of {n} moving obstacles")
    return np.asarray(movers, dtype=np.float64)


def custom_layout(
    walls: np.ndarray,
    start: np.ndarray,
    goal: np.ndarray,
    *,
    size: float,
    start_yaw: float = 0.0,
    boxes: np.ndarray | None = None,
    cylinders: np.ndarray | None = None,
    movers: np.ndarray | None = None,
    robot_radius: float = 0.25,
    resolution: float = 0.25,
    path_spacing: float = 0.25,
    kind: str = "custom",
) -> Layout:
    """A hand-made map with its reference path planned here (``ValueError`` if there is none)."""
    walls = np.asarray(walls, dtype=np.float64).reshape(-1, 4)
    if len(walls) > MAX_WALLS:
        raise ValueError(f"{len(walls)} walls exceed the model capacity {MAX_WALLS}")
    start = np.asarray(start, dtype=np.float64)
    goal = np.asarray(goal, dtype=np.float64)
    blocked = planner.occupancy(size, resolution, walls, inflate=robot_radius + PATH_MARGIN)
    path = planner.plan_path(blocked, resolution, start, goal, path_spacing, CORNER_CUT)
    if path is None:
        raise ValueError(f"no reference path from {start.tolist()} to {goal.tolist()}")
    if len(path) < 2:
        path = np.stack([start, goal])
    return Layout(
        kind=kind,
        size=float(size),
        walls=walls,
        start=start,
        start_yaw=float(start_yaw),
        goal=goal,
        path=path,
        boxes=_empty(4) if boxes is None else np.asarray(boxes, dtype=np.float64).reshape(-1, 4),
        cylinders=_empty(3) if cylinders is None else np.asarray(cylinders, float).reshape(-1, 3),
        movers=_empty(7) if movers is None else np.asarray(movers, dtype=np.float64).reshape(-1, 7),
    )
