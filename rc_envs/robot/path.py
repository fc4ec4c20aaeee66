"""The reference path at run time: arc-length projection and tracking distance."""

from __future__ import annotations

import numpy as np


class ReferencePath:
    """A polyline with the queries the robot needs every step, vectorised over its segments.

    The arc-length projection ``p_path(s)`` of the progress term searches only a window of
    segments around the previous projection (``back`` behind, ``ahead`` in front), so where the
    path folds back on itself (a U-turn around a wall) the projection cannot jump across the gap to
    a later part of the path; it can only slide along it. The tracking distance ``d_track`` of the
    path term is the true distance to the whole polyline.

    Args:
        points: ``(k, 2)`` vertices, ``k >= 2``, evenly spaced (see ``planner.resample``).
        back, ahead: the projection window in segments.
    """

    def __init__(self, points: np.ndarray, back: int = 4, ahead: int = 8) -> None:
        points = np.asarray(points, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2:
            raise ValueError(f"a path needs at least 2 points of shape (k, 2), got {points.shape}")
        self.points = points
        self._a = points[:-1]
        self._d = np.diff(points, axis=0)
        dd = (self._d**2).sum(axis=1)
        self._dd = np.where(dd > 0.0, dd, 1.0)
        self._len = np.sqrt(dd)
        self.s = np.concatenate([[0.0], np.cumsum(self._len)])
        self.length = float(self.s[-1])
        self._back, self._ahead = back, ahead
        self.segment = 0

    def reset(self, point: np.ndarray) -> float:
        """Project ``point`` onto the whole path (the start of an episode); returns arc length."""
        return self._query(point, 0, len(self._a))[0]

    def project(self, point: np.ndarray) -> tuple[float, float]:
        """``(arc length of the windowed projection, distance to the whole path)`` of ``point``."""
        lo = max(self.segment - self._back, 0)
        return self._query(point, lo, min(self.segment + self._ahead + 1, len(self._a)))

    def _query(self, point: np.ndarray, lo: int, hi: int) -> tuple[float, float]:
        t = ((point - self._a) * self._d).sum(axis=1)
        t /= self._dd
        np.minimum(np.maximum(t, 0.0, out=t), 1.0, out=t)  # np.clip costs ~5x more on small arrays
        diff = self._a + t[:, None] * self._d - point
        d2 = np.einsum("ij,ij->i", diff, diff)
        j = lo + int(np.argmin(d2[lo:hi]))
        self.segment = j
        return float(self.s[j] + t[j] * self._len[j]), float(np.sqrt(d2.min()))

    def distance(self, point: np.ndarray) -> float:
        """Distance from ``point`` to the polyline (no window)."""
        t = ((point - self._a) * self._d).sum(axis=1) / self._dd
        np.clip(t, 0.0, 1.0, out=t)
        diff = self._a + t[:, None] * self._d - point
        return float(np.sqrt((diff**2).sum(axis=1).min()))
