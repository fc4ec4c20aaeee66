"""Top-down frames of PushT drawn with numpy alone (no display, no extra dependency)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rc_envs.pusht import geometry
from rc_envs.pusht.world import PUSHER_RADIUS, TABLE, WALL_HI, WALL_LO, WALL_RADIUS

TABLE_RGB = (255, 255, 255)
WALL_RGB = (200, 200, 200)
TARGET_RGB = (144, 238, 144)  # PushT's LightGreen
BLOCK_RGB = (119, 136, 153)  # PushT's LightSlateGray
PUSHER_RGB = (65, 105, 225)  # PushT's RoyalBlue


def _pixel_box(
    xs: Sequence[float],
    ys: Sequence[float],
    scale_x: float,
    scale_y: float,
    width: int,
    height: int,
) -> tuple[slice, slice]:
    """Rows and columns of the pixels whose centres may lie in the table box ``xs`` x ``ys``."""
    c0 = max(int(min(xs) * scale_x), 0)
    c1 = min(int(max(xs) * scale_x) + 2, width)
    r0 = max(int((TABLE - max(ys)) * scale_y), 0)
    r1 = min(int((TABLE - min(ys)) * scale_y) + 2, height)
    return slice(r0, r1), slice(c0, c1)


def render_frame(
    width: int,
    height: int,
    pusher: tuple[float, float],
    block_pose: Sequence[float],
    target_pose: Sequence[float],
) -> np.ndarray:
    """An ``(height, width, 3) uint8`` frame, +y up: walls, target T, block T, pusher on top."""
    frame = np.empty((height, width, 3), dtype=np.uint8)
    frame[:] = WALL_RGB
    sx, sy = width / TABLE, height / TABLE
    # Table coordinates of the pixel centres.
    px = (np.arange(width) + 0.5) / sx
    py = TABLE - (np.arange(height) + 0.5) / sy
    lo, hi = WALL_LO + WALL_RADIUS, WALL_HI - WALL_RADIUS
    rows, cols = _pixel_box((lo, hi), (lo, hi), sx, sy, width, height)
    inner = (px[cols] >= lo) & (px[cols] <= hi)
    inner = ((py[rows] >= lo) & (py[rows] <= hi))[:, None] & inner[None, :]
    frame[rows, cols][inner] = TABLE_RGB  # basic slices: a view of the frame

    for pose, rgb in ((target_pose, TARGET_RGB), (block_pose, BLOCK_RGB)):
        for quad in geometry.t_polygons(pose):
            xs, ys = [p[0] for p in quad], [p[1] for p in quad]
            rows, cols = _pixel_box(xs, ys, sx, sy, width, height)
            gx, gy = px[cols][None, :], py[rows][:, None]
            inside = np.ones((len(gy), gx.shape[1]), dtype=bool)
            for (ax, ay), (bx, by) in zip(quad, quad[1:] + quad[:1], strict=True):
                inside &= (bx - ax) * (gy - ay) - (by - ay) * (gx - ax) >= 0.0
            frame[rows, cols][inside] = rgb

    x, y = pusher
    r = PUSHER_RADIUS
    rows, cols = _pixel_box((x - r, x + r), (y - r, y + r), sx, sy, width, height)
    inside = (px[cols][None, :] - x) ** 2 + (py[rows][:, None] - y) ** 2 <= r * r
    frame[rows, cols][inside] = PUSHER_RGB
    return frame
