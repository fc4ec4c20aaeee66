"""The T block's shape and the exact overlap of two T poses, in plain Python floats.

The T is PushT's (Florence et al., "Implicit Behavioral Cloning", 2021; Chi et al., "Diffusion
Policy", 2023) with ``SCALE = 30``: a bar of 4 x 1 and a stem of 1 x 3 scale units, in a frame whose
origin is the T's centroid (PushT's frame has it at the bar's edge) and whose +y axis runs from the
bar along the stem. A pose is ``(x, y, theta)`` of that frame on the table.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

Point = tuple[float, float]
Pose = Sequence[float]

SCALE = 30.0
# Centroid height above the bar's outer edge: (4 * 1/2 + 3 * 5/2) / 7 scale units.
CENTROID_Y = 9.5 * SCALE / 7.0
# The two rectangles, counter-clockwise, in the T frame.
BAR: tuple[Point, ...] = (
    (-2.0 * SCALE, -CENTROID_Y),
    (2.0 * SCALE, -CENTROID_Y),
    (2.0 * SCALE, SCALE - CENTROID_Y),
    (-2.0 * SCALE, SCALE - CENTROID_Y),
)
STEM: tuple[Point, ...] = (
    (-0.5 * SCALE, SCALE - CENTROID_Y),
    (0.5 * SCALE, SCALE - CENTROID_Y),
    (0.5 * SCALE, 4.0 * SCALE - CENTROID_Y),
    (-0.5 * SCALE, 4.0 * SCALE - CENTROID_Y),
)
PARTS: tuple[tuple[Point, ...], ...] = (BAR, STEM)
# The outline of their union, counter-clockwise from the bar's outer left corner.
OUTLINE: tuple[Point, ...] = (
    BAR[0],
    BAR[1],
    BAR[2],
    STEM[1],
    STEM[2],
    STEM[3],
    STEM[0],
    BAR[3],
)
AREA = 7.0 * SCALE * SCALE
# Farthest boundary point from the centroid (a corner of the stem's end).
RADIUS = math.hypot(0.5 * SCALE, 4.0 * SCALE - CENTROID_Y)
# Boxes (centre x, centre y, half width, half height) of the two parts, for distance queries.
_BOXES = tuple(
    (
        0.5 * (p[0][0] + p[2][0]),
        0.5 * (p[0][1] + p[2][1]),
        0.5 * (p[2][0] - p[0][0]),
        0.5 * (p[2][1] - p[0][1]),
    )
    for p in PARTS
)
# Bounding radius of each part about its own centre, for a quick overlap rejection.
_PART_RADII = tuple(math.hypot(hx, hy) for _, _, hx, hy in _BOXES)


def to_world(pose: Pose, points: Sequence[Point]) -> list[Point]:
    """``points`` of the T frame in table coordinates for the T at ``pose``."""
    x, y, theta = pose
    c, s = math.cos(theta), math.sin(theta)
    return [(x + c * px - s * py, y + s * px + c * py) for px, py in points]


def to_local(pose: Pose, point: Point) -> Point:
    """A table point in the frame of the T at ``pose``."""
    x, y, theta = pose
    c, s = math.cos(theta), math.sin(theta)
    dx, dy = point[0] - x, point[1] - y
    return (c * dx + s * dy, c * dy - s * dx)


def t_polygons(pose: Pose) -> tuple[list[Point], list[Point]]:
    """The bar and the stem of the T at ``pose`` as counter-clockwise table-coordinate quads."""
    return to_world(pose, BAR), to_world(pose, STEM)


def distance_to_t(pose: Pose, point: Point) -> float:
    """Euclidean distance from ``point`` to the T at ``pose`` (0 inside it)."""
    lx, ly = to_local(pose, point)
    d = math.inf
    for cx, cy, hx, hy in _BOXES:
        dx = max(abs(lx - cx) - hx, 0.0)
        dy = max(abs(ly - cy) - hy, 0.0)
        d = min(d, math.hypot(dx, dy))
    return d


def polygon_area(poly: Sequence[Point]) -> float:
    """Signed area (shoelace formula; positive for counter-clockwise vertices)."""
    n = len(poly)
    return 0.5 * sum(
        poly[i][0] * poly[(i + 1) % n][1] - poly[(i + 1) % n][0] * poly[i][1] for i in range(n)
    )


def clip_convex(subject: Sequence[Point], clip: Sequence[Point]) -> list[Point]:
    """``subject`` intersected with the convex counter-clockwise polygon ``clip``.

    Sutherland-Hodgman: ``subject`` is cut by the half-plane left of each edge of ``clip`` in
    turn; the result is convex when ``subject`` is (empty when they do not overlap).
    """
    out = list(subject)
    n = len(clip)
    for i in range(n):
        if not out:
            break
        ax, ay = clip[i]
        bx, by = clip[(i + 1) % n]
        ex, ey = bx - ax, by - ay
        inp, out = out, []
        px, py = inp[-1]
        p_side = ex * (py - ay) - ey * (px - ax)
        for qx, qy in inp:
            q_side = ex * (qy - ay) - ey * (qx - ax)
            if q_side >= 0.0:
                if p_side < 0.0:
                    t = p_side / (p_side - q_side)
                    out.append((px + t * (qx - px), py + t * (qy - py)))
                out.append((qx, qy))
            elif p_side >= 0.0:
                t = p_side / (p_side - q_side)
                out.append((px + t * (qx - px), py + t * (qy - py)))
            px, py, p_side = qx, qy, q_side
    return out


def overlap_area(block: Sequence[Sequence[Point]], target: Sequence[Sequence[Point]]) -> float:
    """Area of the intersection of two unions of convex parts with disjoint interiors.

    The pairwise intersections of such parts have disjoint interiors too, so their areas add up.
    """
    total = 0.0
    for b, rb in zip(block, _PART_RADII, strict=True):
        bcx = 0.25 * (b[0][0] + b[1][0] + b[2][0] + b[3][0])
        bcy = 0.25 * (b[0][1] + b[1][1] + b[2][1] + b[3][1])
        for t, rt in zip(target, _PART_RADII, strict=True):
            tcx = 0.25 * (t[0][0] + t[1][0] + t[2][0] + t[3][0])
            tcy = 0.25 * (t[0][1] + t[1][1] + t[2][1] + t[3][1])
            if (bcx - tcx) ** 2 + (bcy - tcy) ** 2 >= (rb + rt) ** 2:
                continue
            piece = clip_convex(b, t)
            if len(piece) >= 3:
                total += polygon_area(piece)
    return total


def coverage(block_pose: Pose, target_pose: Pose) -> float:
    """Fraction of the target T's area that the block T covers, exactly (in [0, 1]).

    PushT's score before its ``/ 0.95`` rescaling: ``area(block ∩ target) / area(target)``.
    """
    area = overlap_area(t_polygons(block_pose), t_polygons(target_pose))
    return min(max(area / AREA, 0.0), 1.0)
