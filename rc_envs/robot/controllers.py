"""A scripted reference policy: pure pursuit of the reference path with lidar-based slow-down.

It reads only the observation, so it runs as a policy on any ``MobileRobot-v0`` instance::

    env = gym.make("rc_envs/MobileRobot-v0")
    policy = PurePursuit.for_env(env)
    obs, _ = env.reset(seed=0)
    obs, r, terminated, truncated, info = env.step(policy(obs))
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from rc_envs.robot import env as robot_env
from rc_envs.robot.rewards import V_REF


@dataclass
class PurePursuit:
    """Pure pursuit (Coulter, 1992) of the observed waypoints, with lidar slow-down and detours.

    The target is the first observed waypoint at least ``lookahead`` metres away (the goal if it is
    nearer). For the bearing of the target and each beam direction it measures how far a corridor
    ``2 half_width`` wide is free of lidar points; if the bearing is blocked within
    ``clear_distance``, it heads for the free beam direction closest to it instead (a detour in the
    spirit of vector field histograms). It follows the pure-pursuit arc ``2 sin(h) / lookahead``
    towards an unobstructed target and turns with ``turn_gain * h`` towards a detour heading
    ``h``; it slows from ``v_ref`` to ``v_min`` as the free range (along ``h`` and straight ahead)
    closes from ``slow_distance`` to ``stop_distance``, and it waits (slows to ``v_min``) while a
    lidar return within ``yield_distance`` and ``yield_cone`` radians of straight ahead comes closer
    by itself (a moving obstacle, found by comparing the observation's two lidar frames; set
    ``yield_distance=0`` to turn this off). Accelerations are proportional to the speed/turn-rate
    errors, saturated to [-1, 1].
    """

    map_size: float = 16.0
    n_beams: int = 64
    n_waypoints: int = 22
    lidar_range: float = 8.0
    lookahead: float = 1.2
    v_ref: float = V_REF
    v_min: float = 0.1
    clear_distance: float = 1.5
    slow_distance: float = 2.0
    stop_distance: float = 0.5
    half_width: float = 0.45
    stickiness: float = 1.0
    turn_gain: float = 2.5
    yield_distance: float = 2.5
    mover_tolerance: float = 0.03
    yield_cone: float = 0.5

    @classmethod
    def for_env(cls, env: gym.Env, **overrides: float) -> PurePursuit:
        """A controller matching ``env``'s observation layout (``overrides`` tune the gains)."""
        u = env.unwrapped
        return cls(
            map_size=u.map_config.size,
            n_beams=u.lidar_config.n_beams,
            n_waypoints=u.n_waypoints,
            lidar_range=u.lidar_config.max_range,
            **overrides,
        )

    def __post_init__(self) -> None:
        angles = 2.0 * np.pi * np.arange(self.n_beams) / self.n_beams
        self._angles = np.where(angles > np.pi, angles - 2.0 * np.pi, angles)
        self._dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        self._last: float | None = None

    def reset(self) -> None:
        """Forget the detour side chosen in the previous episode."""
        self._last = None

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The action ``[a_v, a_omega]`` in [-1, 1]^2 for one observation."""
        b, w = self.n_beams, self.n_waypoints
        obs = np.asarray(obs, dtype=np.float64)
        ranges = obs[:b] * self.lidar_range
        v = obs[2 * b + 2] * robot_env.rewards.V_MAX
        omega = obs[2 * b + 3] * robot_env.OMEGA_MAX
        wp = obs[2 * b + 4 : 2 * b + 4 + 2 * w].reshape(w, 2) * self.map_size
        goal = obs[2 * b + 4 + 2 * w : 2 * b + 6 + 2 * w] * self.map_size
        far = np.flatnonzero(np.hypot(wp[:, 0], wp[:, 1]) >= self.lookahead)
        target = wp[far[0]] if len(far) else goal
        if math.hypot(*goal) < math.hypot(*target):
            target = goal
        bearing = math.atan2(target[1], target[0])
        need = min(math.hypot(*target), self.clear_distance)

        # Free length of a robot-wide corridor along each beam direction and along the bearing:
        # the nearest lidar point ahead of it whose lateral offset is under half_width.
        heads = np.append(self._angles, bearing)
        rel = self._angles[None, :] - heads[:, None]
        ahead = ranges[None, :] * np.cos(rel)
        inside = (np.abs(ranges[None, :] * np.sin(rel)) < self.half_width) & (ahead > 0.0)
        free = np.where(inside, ahead, self.lidar_range).min(axis=1)
        if free[-1] >= need:
            heading, clear = bearing, float(free[-1])
        else:
            off = np.abs(np.angle(np.exp(1j * (self._angles - bearing))))
            if self._last is not None:  # hysteresis: keep passing an obstacle on the same side
                off += self.stickiness * np.abs(np.angle(np.exp(1j * (self._angles - self._last))))
            off[free[:-1] < need] = np.inf
            k = int(np.argmin(off)) if np.isfinite(off).any() else int(np.argmax(free[:-1]))
            heading, clear = float(self._angles[k]), float(free[k])

        # The chosen heading, expressed in the next step's robot frame.
        self._last = None if heading == bearing else heading - omega * robot_env.DT
        clear = min(clear, float(free[0]))  # the robot still moves along its current heading
        if self.yield_distance > 0.0:
            moving = self._moving(ranges, obs[b : 2 * b] * self.lidar_range, v, omega)
            if (moving & (np.abs(self._angles) < self.yield_cone)).any():
                clear = 0.0  # a moving obstacle ahead: let it pass
        scale = (clear - self.stop_distance) / (self.slow_distance - self.stop_distance)
        v_des = self.v_min + (self.v_ref - self.v_min) * min(max(scale, 0.0), 1.0)
        v_des *= max(math.cos(heading), 0.0)  # turn on the spot towards headings behind
        if heading == bearing:  # pure pursuit: the arc through the target
            omega_des = max(v, 0.5) * 2.0 * math.sin(heading) / self.lookahead
        else:  # detour: turn towards the free heading
            omega_des = self.turn_gain * heading
        if abs(heading) > 0.5 * math.pi:
            omega_des = math.copysign(robot_env.OMEGA_MAX, heading)
        omega_des = min(max(omega_des, -robot_env.OMEGA_MAX), robot_env.OMEGA_MAX)
        a_v = (v_des - v) / (robot_env.ACC_MAX * robot_env.DT)
        a_w = (omega_des - omega) / (robot_env.ALPHA_MAX * robot_env.DT)
        return np.clip(np.array([a_v, a_w]), -1.0, 1.0).astype(np.float32)

    def _moving(self, ranges: np.ndarray, prev: np.ndarray, v: float, omega: float) -> np.ndarray:
        """Beams within ``yield_distance`` that hit something closer than the last frame explains.

        The previous frame's returns are moved into the current robot frame with the step the
        robot just made (speed ``v`` along the step's midpoint heading, turn ``omega dt``; both are
        in the observation and exact), so static surfaces line up again. A current return more
        than ``mover_tolerance`` nearer than both previous returns around its direction belongs to
        something that came closer by itself. (Surfaces newly revealed behind an edge are farther,
        so they do not count.)
        """
        dt = robot_env.DT
        turn = omega * dt
        p = prev[:, None] * self._dirs - v * dt * np.array([math.cos(turn / 2), math.sin(turn / 2)])
        ang = np.arctan2(p[:, 1], p[:, 0]) - turn
        ang = np.mod(ang, 2.0 * np.pi)
        rng = np.hypot(p[:, 0], p[:, 1])
        order = np.argsort(ang)
        ang, rng = ang[order], rng[order]
        beam = np.mod(self._angles, 2.0 * np.pi)
        hi = np.searchsorted(ang, beam) % len(ang)
        expected = np.minimum(rng[hi], rng[hi - 1])  # hi - 1 wraps to the last at 0
        return (ranges < self.yield_distance) & (ranges < expected - self.mover_tolerance)
