"""``rc_envs/MobileRobot-v0``: goal reaching on random maps with five named reward terms."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from rc_envs.actions import clip_action
from rc_envs.robot import maps, rewards
from rc_envs.robot.lidar import Lidar, LidarConfig
from rc_envs.robot.model import ROBOT_Z, RobotWorld
from rc_envs.robot.path import ReferencePath
from rc_envs.spec import check_finite_terms, check_weight

DT = 0.1  # control step (s)
N_SUBSTEPS = 5  # physics steps of 0.02 s per control step
ACC_MAX = 1.5  # translational acceleration at |a_0| = 1 (m/s^2): 0 -> v_max in 1 s
ALPHA_MAX = 3.0  # angular acceleration at |a_1| = 1 (rad/s^2)
OMEGA_MAX = 1.5  # turn-rate limit (rad/s)
MAX_EPISODE_STEPS = 300  # paper Sec. IV-C
WAYPOINT_BOUND = 1.5  # robot-frame offsets / map size lie in [-sqrt(2), sqrt(2)]


class MobileRobotEnv(gym.Env):
    r"""
    ## Description
    A round mobile robot drives to a goal on a randomized map, the robot benchmark of
    "Curriculum Reinforcement Learning for Complex Reward Functions" (Freitag et al.), Sec. IV-B.
    Each reset draws a 16 m x 16 m map of one of four kinds (``rooms`` and ``hall`` with moving
    obstacles, ``corridor`` and ``warehouse`` with static ones only; paper Fig. "maps"): permanent
    walls, corridors, pillars or shelves, plus temporary static boxes/cylinders (a fifth to a third
    of them block the reference path) and cylinders that patrol across it. The reference path is
    planned with A* over the permanent obstacles only, so the robot must leave it to pass temporary
    ones. The world is a MuJoCo model built with ``mujoco.MjSpec``; the robot senses with a 64-beam
    lidar.

    ## Action Space
    ``Box(-1, 1, (2,), float32)``: accelerations. Speed and turn rate are integrated and limited.
    Finite out-of-range actions are clipped; NaN/inf or a wrong shape raise ``ValueError``.

    | index | meaning                          | min | max | unit                       |
    |-------|----------------------------------|-----|-----|----------------------------|
    | 0     | translational acceleration       | -1  | 1   | x 1.5 m/s^2, v in [0, 1.5] |
    | 1     | angular acceleration             | -1  | 1   | x 3 rad/s^2, w in [-1.5, 1.5] |

    ## Observation Space
    ``Box(float32)`` of ``2 B + 4 + 2 W + 2`` values (178 for B = 64 beams, W = 22 waypoints):

    | indices       | content                                                 | range       |
    |---------------|---------------------------------------------------------|-------------|
    | 0-63 (B)      | lidar now: distance / max_range, beam 0 ahead, CCW      | [0, 1]      |
    | 64-127 (B)    | lidar one step earlier (equal to "now" after reset)     | [0, 1]      |
    | 128-129       | position (x, y) relative to the map centre / (size / 2) | [-1, 1]     |
    | 130           | speed v / v_max                                         | [0, 1]      |
    | 131           | turn rate w / w_max                                     | [-1, 1]     |
    | 132-175 (2 W) | next W waypoints (x0, y0, x1, ...), robot frame / size  | [-1.5, 1.5] |
    | 176-177       | goal (x, y) in the robot frame / size                   | [-1.5, 1.5] |

    Waypoints are spaced ``waypoint_spacing`` along the reference path, starting at the vertex after
    the robot's projection on it; past the path's end the last point repeats.

    ## Rewards
    ``r = r_b + w_c r_c = r_g + 0.25 r_p + w_c (r_v + r_a + r_x)`` (paper Eq. "true_reward"),
    returned as ``float(spec.term_vector(info["reward_terms"]) @ spec.weights())``; the unweighted
    terms are in ``info["reward_terms"]`` (Python floats), all computed after the transition:

    - ``goal`` r_g = 100 on reaching the goal, else 0; no collision penalty. Base, weight 1.
    - ``progress`` r_p = (p_path(s') - p_path(s)) / (v_max dt), the arc-length progress of the
      projection on the reference path (searched in a window around the last projection, so it
      cannot jump across the path), clipped to [-1, 1]. Base, weight 0.25.
    - ``velocity`` r_v = 1 - 2 l(v - v_ref) / max(l(-v_ref), l(v_max - v_ref)),
      l(x) = kappa x^2 (x > 0) or (1 - kappa) x^2, kappa = 0.942, v_ref = 1.2, v_max = 1.5; [-1, 1].
      Constraint, weight 1.
    - ``action`` r_a = 1 - sum |a_i| in [-1, 1]. Constraint, weight 1.
    - ``path`` r_x = 1 - 2 clip(|d_track| / 5, 0, 1) in [-1, 1], d_track the distance to the
      reference path. (The paper prints clip(|d|/d_max, -1, 1), which rewards leaving the path; we
      use the sign and range its text and figure describe.) Constraint, weight 1.

    ``base_terms`` adds constraint terms to the base reward r_b at their full-reward weight w_c
    (paper appendix; ``reward_spec.base_constraints``), so r is the same for every subset and r_b
    stays a sub-sum of it: ``gp`` (default), ``gpv`` (+velocity), ``gpa`` (+action), ``gpx``
    (+path), ``full``.
    ``env.unwrapped.reward_spec`` holds the grouping; results are reported at ``w_c = 0.1``.

    ## Starting State
    At the map's start (free space, at least ``min_goal_distance`` from the goal), at rest, heading
    along the reference path +- 0.5 rad. The map, start, goal, obstacle sizes, patrol routes,
    speeds and phases are drawn from ``self.np_random``. ``reset(options={"kind": "hall"})`` fixes
    the map kind; ``reset(options={"layout": maps.custom_layout(...)})`` loads a hand-made map.

    ## Episode End
    - Termination: the robot's centre within ``goal_radius`` of the goal (``info["outcome"] ==
      "goal"``, ``info["is_success"] = True``), or a MuJoCo contact between the robot and a wall or
      obstacle (``"collision"``; a contact on the goal step counts as collision).
    - Truncation: after ``time_limit`` = 300 steps (paper Sec. IV-C), outcome ``"timeout"``. The
      env enforces the limit itself, so the last step reports the outcome exactly, and
      ``time_limit`` is the one place to change it: ``gym.make(ID, time_limit=N)`` adds a
      ``TimeLimit`` of ``N`` that coincides (``env.spec.max_episode_steps == N``). A
      ``max_episode_steps`` other than ``time_limit`` raises ``ValueError``.
      Otherwise ``info["outcome"]`` is ``None``.

    Control step dt = 0.1 s = 5 physics steps of 0.02 s (velocity servos hold the integrated
    unicycle velocity; contact forces are not simulated since the first contact ends the episode).

    ## Arguments
    | parameter           | type        | default | description                                    |
    |---------------------|-------------|---------|------------------------------------------------|
    | ``w_c``             | float       | 0.1     | constraint weight of the returned reward       |
    | ``base_terms``      | str         | "gp"    | base group: gp, gpv, gpa, gpx, full            |
    | ``render_mode``     | str or None | None    | "rgb_array": top-down frames                   |
    | ``map_kinds``       | tuple[str]  | all 4   | kinds drawn uniformly at reset                 |
    | ``map_size``        | float       | 16.0    | side of the square map (m)                     |
    | ``min_goal_distance`` | float     | 5.0     | start-goal straight-line distance (m)          |
    | ``n_static``        | int or None | None    | static obstacles per map (None: kind default)  |
    | ``n_moving``        | int or None | None    | moving obstacles per map (None: kind default)  |
    | ``n_beams``         | int         | 64      | lidar beams over 360 degrees                   |
    | ``lidar_range``     | float       | 8.0     | lidar range (m)                                |
    | ``n_waypoints``     | int         | 22      | reference waypoints in the observation         |
    | ``waypoint_spacing``| float       | 0.5     | their spacing (m, a multiple of 0.25)          |
    | ``goal_radius``     | float       | 0.5     | success radius (m)                             |
    | ``time_limit``      | int         | 300     | steps before truncation ("timeout")            |
    | ``width``, ``height`` | int       | 480     | render size (pixels)                           |

    ## Version History
    - v0: initial version.
    """

    # "reward_family" is deprecated (removed in the next release): use reward_spec.family.
    metadata = {"render_modes": ["rgb_array"], "render_fps": 10, "reward_family": "robot"}

    def __init__(
        self,
        w_c: float = rewards.REPORT_W_C,
        base_terms: str = "gp",
        render_mode: str | None = None,
        map_kinds: tuple[str, ...] = maps.KINDS,
        map_size: float = 16.0,
        min_goal_distance: float = 5.0,
        n_static: int | None = None,
        n_moving: int | None = None,
        n_beams: int = 64,
        lidar_range: float = 8.0,
        n_waypoints: int = 22,
        waypoint_spacing: float = 0.5,
        goal_radius: float = 0.5,
        time_limit: int = MAX_EPISODE_STEPS,
        width: int = 480,
        height: int = 480,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.reward_spec = rewards.spec(check_weight("w_c", w_c), base_terms)
        self._weights = self.reward_spec.weights()
        self.render_mode = render_mode
        self.map_config = maps.MapConfig(
            size=map_size,
            kinds=map_kinds,
            min_goal_distance=min_goal_distance,
            n_static=n_static,
            n_moving=n_moving,
        )
        self.lidar_config = LidarConfig(n_beams=n_beams, max_range=lidar_range)
        for name, value in (
            ("n_waypoints", n_waypoints),
            ("time_limit", time_limit),
            ("width", width),
            ("height", height),
        ):
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"{name} must be a positive int, got {value!r}")
        if not (math.isfinite(goal_radius) and goal_radius > 0.0):
            raise ValueError(f"goal_radius must be a positive finite number, got {goal_radius!r}")
        spacing = self.map_config.path_spacing
        stride = round(float(waypoint_spacing) / spacing) if math.isfinite(waypoint_spacing) else 0
        if stride < 1 or not math.isclose(stride * spacing, waypoint_spacing):
            raise ValueError(
                f"waypoint_spacing must be a positive multiple of {spacing} m, got {waypoint_spacing!r}"
            )
        self._stride = stride
        self.goal_radius = float(goal_radius)
        self.time_limit = time_limit
        self.n_waypoints = n_waypoints
        self._width, self._height = width, height

        self.world = RobotWorld(self.map_config.size, self.map_config.robot_radius, DT / N_SUBSTEPS)
        self.lidar = Lidar(self.world.model, self.lidar_config, self.world.robot_body)

        b = n_beams
        self._i_pos = 2 * b
        self._i_wp = 2 * b + 4
        self._i_goal = self._i_wp + 2 * n_waypoints
        n_obs = self._i_goal + 2
        low = np.full(n_obs, -WAYPOINT_BOUND, dtype=np.float32)
        high = np.full(n_obs, WAYPOINT_BOUND, dtype=np.float32)
        low[: 2 * b], high[: 2 * b] = 0.0, 1.0
        low[self._i_pos : self._i_wp] = (-1.0, -1.0, 0.0, -1.0)
        high[self._i_pos : self._i_wp] = 1.0
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._a_low = self.action_space.low.astype(np.float64)
        self._a_high = self.action_space.high.astype(np.float64)
        self._obs = np.zeros(n_obs, dtype=np.float32)
        self._o_low, self._o_high = low, high

        self.layout: maps.Layout | None = None
        self.path: ReferencePath | None = None
        self._renderer: mujoco.Renderer | None = None

    # --- state readers -------------------------------------------------------------------------

    @property
    def pose(self) -> np.ndarray:
        """Robot ``(x, y, yaw)`` (a copy)."""
        return self.world.data.qpos[:3].copy()

    @property
    def speed(self) -> tuple[float, float]:
        """Commanded ``(v, omega)`` (the servos track it exactly)."""
        return self._v, self._w

    # --- Gymnasium API -------------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options = options or {}
        layout = options.get("layout")
        if layout is None:
            layout = maps.generate(self.map_config, self.np_random, kind=options.get("kind"))
        self.world.load(layout)
        self.layout = layout
        self.path = ReferencePath(layout.path)
        end = np.repeat(layout.path[-1:], self.n_waypoints * self._stride + 1, axis=0)
        self._waypoints = np.concatenate([layout.path, end])
        self._movers = layout.movers
        self._phase = layout.movers[:, 6].copy()
        self._phase_rate = maps.mover_phase_rate(layout.movers) * DT
        if len(self._movers):
            self.world.set_movers(maps.mover_positions(self._movers, self._phase))
        self.world.forward()
        if self.world.in_contact():
            raise ValueError(f"the start {layout.start.tolist()} touches a wall or obstacle")
        self._v = self._w = 0.0
        self._steps = 0
        x, y, yaw = self.world.data.qpos[:3]
        self._s = self.path.reset(np.array([x, y]))
        self._scan = self.lidar.scan(self.world.data, x, y, ROBOT_Z, yaw)
        info = {"map_kind": layout.kind, "path_length": self.path.length}
        return self._observe(self._scan, x, y, yaw), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.path is None:
            raise RuntimeError("call reset() before step()")
        a = clip_action(action, self._a_low, self._a_high)
        v = min(max(self._v + a[0] * (ACC_MAX * DT), 0.0), rewards.V_MAX)
        w = min(max(self._w + a[1] * (ALPHA_MAX * DT), -OMEGA_MAX), OMEGA_MAX)
        yaw_mid = self.world.data.qpos[2] + 0.5 * w * DT  # midpoint heading of the step
        self._v, self._w = v, w
        if len(self._movers):
            self._phase += self._phase_rate
            self.world.set_movers(maps.mover_positions(self._movers, self._phase))
        collided = self.world.step((v * math.cos(yaw_mid), v * math.sin(yaw_mid), w), N_SUBSTEPS)
        self._steps += 1

        x, y, yaw = self.world.data.qpos[:3]
        pos = np.array([x, y])
        prev = self._scan
        self._scan = self.lidar.scan(self.world.data, x, y, ROBOT_Z, yaw)
        s_new, d_track = self.path.project(pos)
        goal = self.layout.goal
        reached = not collided and math.hypot(goal[0] - x, goal[1] - y) <= self.goal_radius
        terms = {
            "goal": float(rewards.goal_reward(reached)),
            "progress": float(rewards.progress_reward(s_new, self._s, rewards.V_MAX, DT)),
            "velocity": float(rewards.velocity_reward(v)),
            "action": float(rewards.action_reward(a)),
            "path": float(rewards.path_reward(d_track)),
        }
        check_finite_terms(terms)
        self._s = s_new
        r = float(self.reward_spec.term_vector(terms) @ self._weights)
        terminated = collided or reached
        truncated = not terminated and self._steps >= self.time_limit
        outcome = (
            "collision" if collided else "goal" if reached else "timeout" if truncated else None
        )
        info = {"reward_terms": terms, "outcome": outcome, "is_success": reached}
        obs = self._observe(prev, x, y, yaw)
        return obs, r, terminated, truncated, info

    def _observe(self, prev: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
        o, b, size = self._obs, self.lidar_config.n_beams, self.map_config.size
        o[:b] = self._scan
        o[b : 2 * b] = prev
        half = 0.5 * size
        i = self._i_pos
        o[i : i + 4] = (
            (x - half) / half,
            (y - half) / half,
            self._v / rewards.V_MAX,
            self._w / OMEGA_MAX,
        )
        k = self.path.segment + 1
        wp = self._waypoints[k : k + self.n_waypoints * self._stride : self._stride]
        c, s = math.cos(yaw) / size, math.sin(yaw) / size
        dx, dy = wp[:, 0] - x, wp[:, 1] - y
        j = self._i_wp
        o[j : self._i_goal : 2] = c * dx + s * dy
        o[j + 1 : self._i_goal : 2] = c * dy - s * dx
        gx, gy = self.layout.goal[0] - x, self.layout.goal[1] - y
        o[self._i_goal] = c * gx + s * gy
        o[self._i_goal + 1] = c * gy - s * gx
        # Keeps the Box bounds even on a hand-made map without outer walls.
        np.minimum(np.maximum(o, self._o_low, out=o), self._o_high, out=o)
        return o.copy()

    # --- rendering -----------------------------------------------------------------------------

    def render(self) -> np.ndarray | None:
        """A top-down RGB frame ``(height, width, 3) uint8``: walls, obstacles, reference path,
        goal, robot and lidar beams (``render_mode="rgb_array"``; ``None`` otherwise)."""
        if self.render_mode is None:
            gym.logger.warn("render() without render_mode; use render_mode='rgb_array'")
            return None
        if self.layout is None:
            raise RuntimeError("call reset() before render()")
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.world.model, self._height, self._width)
        r = self._renderer
        r.update_scene(self.world.data, camera="top")
        scn = r.scene
        z = 0.02
        pts = self.layout.path
        for a, b in zip(pts[:-1:2], pts[2::2], strict=False):
            _add_line(scn, (a[0], a[1], z), (b[0], b[1], z), 0.05, (0.1, 0.7, 0.2, 1.0))
        x, y, yaw = self.world.data.qpos[:3]
        ang = yaw + self.lidar_config.angles
        d = self.lidar.distances
        for k in range(len(d)):
            end = (x + d[k] * math.cos(ang[k]), y + d[k] * math.sin(ang[k]), ROBOT_Z)
            _add_line(scn, (x, y, ROBOT_Z), end, 0.015, (1.0, 0.8, 0.0, 0.6))
        g = self.layout.goal
        _add_geom(
            scn,
            mujoco.mjtGeom.mjGEOM_CYLINDER,
            (self.goal_radius, 0.01, 0.0),
            (g[0], g[1], z),
            (0.1, 0.8, 0.2, 0.5),
        )
        return r.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _add_geom(scn: mujoco.MjvScene, gtype: int, size, pos, rgba) -> mujoco.MjvGeom | None:
    if scn.ngeom >= scn.maxgeom:
        return None
    g = scn.geoms[scn.ngeom]
    mujoco.mjv_initGeom(
        g,
        gtype,
        np.asarray(size, dtype=np.float64),
        np.asarray(pos, dtype=np.float64),
        np.eye(3).ravel(),
        np.asarray(rgba, dtype=np.float32),
    )
    scn.ngeom += 1
    return g


def _add_line(scn: mujoco.MjvScene, a, b, width: float, rgba) -> None:
    g = _add_geom(scn, mujoco.mjtGeom.mjGEOM_CAPSULE, (width, 0.0, 0.0), a, rgba)
    if g is not None:
        mujoco.mjv_connector(
            g,
            mujoco.mjtGeom.mjGEOM_CAPSULE,
            width,
            np.asarray(a, dtype=np.float64),
            np.asarray(b, dtype=np.float64),
        )
