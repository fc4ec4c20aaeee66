"""A 2-D lidar: one fan of rays per control step with ``mujoco.mj_multiRay``.

Rangefinder sensors in the model would be evaluated on every physics substep; one ``mj_multiRay``
fan per control step, cast after the kinematics are current (mujoco#15), is the fast way
(Safety-Gymnasium-style lidar without a per-beam Python loop).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class LidarConfig:
    """Lidar settings.

    Args:
        n_beams: beams evenly spread over 360 degrees, beam 0 straight ahead, counter-clockwise.
        max_range: range in metres; readings are ``distance / max_range`` clipped to [0, 1], so 1
            means nothing within range. Distances are measured from the robot's centre.
    """

    n_beams: int = 64
    max_range: float = 8.0

    def __post_init__(self) -> None:
        if not (isinstance(self.n_beams, int) and self.n_beams >= 1):
            raise ValueError(f"n_beams must be a positive int, got {self.n_beams!r}")
        if not (np.isfinite(self.max_range) and self.max_range > 0.0):
            raise ValueError(f"max_range must be a positive finite number, got {self.max_range!r}")

    @property
    def angles(self) -> np.ndarray:
        """Beam angles in the robot frame (rad)."""
        return 2.0 * np.pi * np.arange(self.n_beams) / self.n_beams


class Lidar:
    """Casts the beams from a point, ignoring one body (the robot) and geoms outside ``group``."""

    def __init__(
        self, model: mujoco.MjModel, config: LidarConfig, exclude_body: int, group: int = 0
    ) -> None:
        self.config = config
        self._model = model
        self._exclude = int(exclude_body)
        self._groups = np.zeros(6, dtype=np.uint8)
        self._groups[group] = 1
        angles = config.angles
        self._dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        self._rot = np.zeros((2, 3))
        n = config.n_beams
        self._vec = np.zeros((n, 3))
        self._dist = np.zeros(n)
        self._geomid = np.zeros(n, dtype=np.int32)
        self._pnt = np.zeros(3)
        self.distances = np.zeros(n)  # metres, max_range where nothing was hit

    def scan(self, data: mujoco.MjData, x: float, y: float, z: float, yaw: float) -> np.ndarray:
        """Normalised readings in [0, 1] from ``(x, y, z)`` with heading ``yaw`` (a new array)."""
        c, s = math.cos(yaw), math.sin(yaw)
        rot = self._rot
        rot[0, 0], rot[0, 1], rot[1, 0], rot[1, 1] = c, s, -s, c
        np.matmul(self._dirs, rot, out=self._vec)  # world-frame beam directions, z = 0
        self._pnt[:] = (x, y, z)
        r = self.config.max_range
        mujoco.mj_multiRay(
            self._model,
            data,
            self._pnt,
            self._vec.reshape(-1),
            self._groups,
            1,
            self._exclude,
            self._geomid,
            self._dist,
            None,
            len(self._dist),
            r,
        )
        d = self.distances
        np.minimum(self._dist, r, out=d)
        np.copyto(d, r, where=self._geomid < 0)  # no hit: distance -1
        return d * (1.0 / r)
