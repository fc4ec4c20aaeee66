"""A scripted pusher for ``PushT-v0``: greedy point pushes chosen from the block's motion model.

It reads only the observation, so it runs as a policy on any ``PushT-v0`` instance::

    env = gym.make("rc_envs/PushT-v0")
    policy = ScriptedPusher()
    obs, _ = env.reset(seed=0)
    obs, r, terminated, truncated, info = env.step(policy(obs))
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rc_envs.pusht import geometry
from rc_envs.pusht.env import DT, HALF, V_MAX
from rc_envs.pusht.geometry import Point, Pose
from rc_envs.pusht.world import BLOCK_MASS, BLOCK_MOMENT, PUSHER_RADIUS, WALL_HI, WALL_LO

# Radius of gyration of the block: a push at r along u moves it with the twist (u, (r x u) / RHO)
# in (velocity, RHO * angular velocity) units, since the block is quasi-static (space damping 0).
RHO = math.sqrt(BLOCK_MOMENT / BLOCK_MASS)


def _contact_candidates(spacing: float) -> list[tuple[float, float, float, float]]:
    """Points ``(x, y, nx, ny)`` on the T's outline (T frame) that the pusher can touch, with
    their outward normals, about ``spacing`` apart."""
    out = []
    pts = geometry.OUTLINE
    for (ax, ay), (bx, by) in zip(pts, pts[1:] + pts[:1], strict=True):
        length = math.hypot(bx - ax, by - ay)
        nx, ny = (by - ay) / length, (ax - bx) / length
        n = max(int(length // spacing), 1)
        for k in range(n):
            t = (k + 0.5) / n
            x, y = ax + t * (bx - ax), ay + t * (by - ay)
            pusher = (x + nx * PUSHER_RADIUS, y + ny * PUSHER_RADIUS)
            if geometry.distance_to_t((0.0, 0.0, 0.0), pusher) >= PUSHER_RADIUS - 1e-9:
                out.append((x, y, nx, ny))
    return out


@dataclass
class ScriptedPusher:
    """Pushes the block towards the target pose, one face point at a time.

    Each step it takes the pose error as a desired twist ``(dx, dy, rho * rotation_gain * dtheta)``
    and picks, among points on the T's outline, the one whose push (along the inward normal)
    moves the block most nearly that way (largest cosine; the current point is kept unless another
    beats it by ``hysteresis``). It then drives to just outside that point, orbiting the block at
    a safe radius when the straight way is blocked, and pushes with a speed proportional to the
    error (``push_gain``, at least ``min_speed``) towards a point just inside the contact, so it
    stays on it as the block turns.

    Contact points lie ``spacing`` apart; the pusher approaches to ``approach_gap`` off the face
    and starts pushing within ``approach_tolerance`` of that spot; the orbit keeps
    ``orbit_margin`` outside the block's bounding circle and advances at most ``orbit_step`` rad
    per step. With the defaults it reaches coverage > 0.95 within 300 steps from 990 of the starts
    of seeds 0-999.
    """

    spacing: float = 5.0
    rotation_gain: float = 1.5
    hysteresis: float = 0.3
    push_gain: float = 3.0
    min_speed: float = 3.0
    approach_gap: float = 3.0
    approach_tolerance: float = 4.0
    orbit_margin: float = 15.0
    orbit_step: float = 0.6

    def __post_init__(self) -> None:
        self._candidates = _contact_candidates(self.spacing)
        self._current: int | None = None
        self._pushing = False

    def reset(self) -> None:
        """Forget the contact point of the previous episode."""
        self._current = None
        self._pushing = False

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The action (velocity command in [-1, 1]^2) for one observation."""
        o = np.asarray(obs, dtype=np.float64) * HALF
        p = (o[0] + HALF, o[1] + HALF)
        block = (o[4] + HALF, o[5] + HALF, math.atan2(o[7], o[6]))
        target = (o[8] + HALF, o[9] + HALF, math.atan2(o[11], o[10]))
        ex, ey = target[0] - block[0], target[1] - block[1]
        eth = math.remainder(target[2] - block[2], 2.0 * math.pi)
        want = (ex, ey, RHO * self.rotation_gain * eth)
        size = math.sqrt(want[0] ** 2 + want[1] ** 2 + want[2] ** 2)

        c, s = math.cos(block[2]), math.sin(block[2])
        scores = []
        for lx, ly, nx, ny in self._candidates:
            rx, ry = c * lx - s * ly, s * lx + c * ly
            ux, uy = -(c * nx - s * ny), -(s * nx + c * ny)
            w = (rx * uy - ry * ux) / RHO
            dot = ux * want[0] + uy * want[1] + w * want[2]
            scores.append(dot / (math.sqrt(1.0 + w * w) * max(size, 1e-9)))
        best = int(np.argmax(scores))
        if self._current is None or scores[best] - scores[self._current] > self.hysteresis:
            if best != self._current:
                self._pushing = False
            self._current = best

        lx, ly, nx, ny = self._candidates[self._current]
        cx, cy = geometry.to_world(block, [(lx, ly)])[0]
        wnx, wny = c * nx - s * ny, s * nx + c * ny
        ax = cx + wnx * (PUSHER_RADIUS + self.approach_gap)
        ay = cy + wny * (PUSHER_RADIUS + self.approach_gap)
        if not self._pushing and math.hypot(ax - p[0], ay - p[1]) < self.approach_tolerance:
            self._pushing = True
        if self._pushing:
            speed = max(self.push_gain * size, self.min_speed)
            gx, gy = cx - wnx * PUSHER_RADIUS, cy - wny * PUSHER_RADIUS
            return self._velocity(gx - p[0], gy - p[1], speed)
        if self._clear(block, p, (ax, ay)):
            return self._velocity(ax - p[0], ay - p[1], V_MAX)
        return self._orbit(block, p, (ax, ay))

    @staticmethod
    def _clear(block: Pose, p: Point, goal: Point) -> bool:
        """Whether the straight way from ``p`` to ``goal`` keeps the pusher 1 unit off the block
        (checked every 4 units)."""
        n = max(int(math.hypot(goal[0] - p[0], goal[1] - p[1]) // 4.0), 1)
        for k in range(1, n + 1):
            t = k / n
            q = (p[0] + t * (goal[0] - p[0]), p[1] + t * (goal[1] - p[1]))
            if geometry.distance_to_t(block, q) < PUSHER_RADIUS + 1.0:
                return False
        return True

    def _orbit(self, block: Pose, p: Point, goal: Point) -> np.ndarray:
        """Head around the block, ``orbit_margin`` outside its bounding circle, towards the
        bearing of ``goal`` (at most ``orbit_step`` radians ahead, kept 3 units off the walls)."""
        radius = geometry.RADIUS + PUSHER_RADIUS + self.orbit_margin
        phi = math.atan2(p[1] - block[1], p[0] - block[0])
        phi_goal = math.atan2(goal[1] - block[1], goal[0] - block[0])
        turn = math.remainder(phi_goal - phi, 2.0 * math.pi)
        phi += math.copysign(min(abs(turn), self.orbit_step), turn)
        lo, hi = WALL_LO + PUSHER_RADIUS + 3.0, WALL_HI - PUSHER_RADIUS - 3.0
        wx = min(max(block[0] + radius * math.cos(phi), lo), hi)
        wy = min(max(block[1] + radius * math.sin(phi), lo), hi)
        return self._velocity(wx - p[0], wy - p[1], V_MAX)

    @staticmethod
    def _velocity(dx: float, dy: float, speed: float) -> np.ndarray:
        """The action moving by ``(dx, dy)`` within one step at most ``speed``, per-axis clipped."""
        d = math.hypot(dx, dy)
        if d == 0.0:
            return np.zeros(2, dtype=np.float32)
        v = min(speed, d / DT) / d
        return np.clip(np.array([dx * v, dy * v]) / V_MAX, -1.0, 1.0).astype(np.float32)
