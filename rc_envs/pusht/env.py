"""``rc_envs/PushT-v0``: push a T-shaped block onto a target pose, with four named reward terms."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from rc_envs.actions import clip_unit_action
from rc_envs.pusht import geometry, rewards
from rc_envs.pusht.render import render_frame
from rc_envs.pusht.world import PUSHER_RADIUS, TABLE, WALL_HI, WALL_LO, WALL_RADIUS, PushWorld
from rc_envs.spec import check_finite_terms, check_weight

DT = 0.1  # control step (s): PushT's 10 Hz
N_SUBSTEPS = 10  # physics steps of 0.01 s per control step (PushT's 100 Hz)
V_MAX = 100.0  # pusher speed per axis at |a_i| = 1 (units/s)
MAX_EPISODE_STEPS = 300  # PushT's evaluation horizon
TARGET_POSE = (256.0, 256.0, math.pi / 4)  # centroid at the table's centre, PushT's 45 degrees
BLOCK_START = (100.0, 400.0)  # PushT's range of the block's start x and y
PUSHER_START = (50.0, 450.0)  # PushT's range of the pusher's start x and y
START_CLEARANCE = 1.0  # least gap between pusher and block at the start
HALF = 0.5 * TABLE
N_OBS = 12


class PushTEnv(gym.Env):
    r"""
    ## Description
    A round pusher pushes a T-shaped block across a walled table until the block covers a fixed
    target T: PushT, the planar pushing task of Florence et al. ("Implicit Behavioral Cloning",
    CoRL 2021) as used by Chi et al. ("Diffusion Policy", RSS 2023). It keeps PushT's geometry (a
    512-unit table walled at 5 and 506, a pusher of radius 15, a T of a 120 x 30 bar and a 30 x 90
    stem), its 10 Hz control of a 100 Hz simulation, its quasi-static block (space damping 0: the
    block moves only while pushed; friction 0.5 between pusher and block) and its success test
    (coverage > 95 %), simulated with pymunk 7 (Chipmunk2D). Unlike PushT, the pusher is
    velocity-controlled (PushT servos it to a commanded position), poses refer to the T's centroid,
    and the reward is split into named terms. ``rc_envs.pusht.controller.ScriptedPusher`` solves
    99 % of the starts (990 of seeds 0-999).

    ## Action Space
    ``Box(-1, 1, (2,), float32)``: the pusher's velocity command, held for the control step. A
    force-limited servo makes the pusher track it, so walls (and a block wedged against a wall)
    stop it. Finite out-of-range actions are clipped; NaN/inf or a wrong shape raise
    ``ValueError``.

    | index | meaning                 | min | max | unit          |
    |-------|-------------------------|-----|-----|---------------|
    | 0     | pusher velocity along x | -1  | 1   | x 100 units/s |
    | 1     | pusher velocity along y | -1  | 1   | x 100 units/s |

    ## Observation Space
    ``Box(-1, 1, (12,), float32)``. Positions are table coordinates (origin at a corner, +y up)
    mapped by ``(p - 256) / 256``; theta is the angle of the T frame, whose +y axis points from the
    bar along the stem.

    | indices | content                                         | range   |
    |---------|-------------------------------------------------|---------|
    | 0-1     | pusher position (x, y)                          | [-1, 1] |
    | 2-3     | pusher velocity (vx, vy) / 100                  | [-1, 1] |
    | 4-5     | block centroid (x, y)                           | [-1, 1] |
    | 6-7     | block (cos theta, sin theta)                    | [-1, 1] |
    | 8-9     | target centroid (x, y): (0, 0), the table centre | [-1, 1] |
    | 10-11   | target (cos theta, sin theta): theta = pi / 4   | [-1, 1] |

    ## Rewards
    ``r = r_b + w_c r_c = task + 100 success + w_c (action + smoothness)``, returned as
    ``float(spec.term_vector(info["reward_terms"]) @ spec.weights())``; the unweighted terms are in
    ``info["reward_terms"]`` (Python floats), all computed after the transition:

    - ``task`` = coverage = area(block T ∩ target T) / area(T), exact: each T is two rectangles,
      intersected pairwise by polygon clipping (PushT's score before its rescaling by 1 / 0.95);
      [0, 1], and 0 while the two T's do not overlap. Base, weight 1.
    - ``success`` = 1 when coverage > ``success_coverage`` (0.95), else 0; the episode then
      terminates. {0, 1}. Base, weight 100: more than hovering just below the threshold is worth
      when truncation is bootstrapped (at most 0.95 / (1 - gamma) = 95 at gamma = 0.99).
    - ``action`` = -||a||_1 / 2 of the clipped action; [-1, 0]. Constraint, weight 1.
    - ``smoothness`` = -||a_t - a_{t-1}||_1 / 4 of the clipped actions, a_{-1} = 0 after every
      reset; [-1, 0]. Constraint, weight 1.

    ``env.unwrapped.reward_spec`` holds the grouping (``family="pusht"``); results are reported
    at ``w_c = 1`` (``report_w_c``): there the scripted pusher's episodes (seeds 0-49) average
    r_b = 153 and r_c = -84 per episode, so the costs matter and solving the task still pays.

    ## Starting State
    PushT's distribution: the block's centroid uniform in [100, 400]^2 and its angle uniform in
    [-pi, pi); the pusher at rest, uniform in [50, 450]^2 and redrawn until it clears the block by
    1 unit; a block drawn already beyond the success threshold is redrawn. Everything comes from
    ``self.np_random``. ``reset(options={"block": (x, y, theta), "pusher": (x, y)})`` sets either
    start instead (``ValueError`` if it leaves the table or they overlap).

    ## Episode End
    - Termination: coverage > ``success_coverage`` (``info["outcome"] == "goal"``,
      ``info["is_success"] = True``).
    - Truncation: after ``time_limit`` = 300 steps (30 s; PushT's evaluation horizon), outcome
      ``"timeout"``. The env enforces the limit itself, so the last step reports the outcome, and
      ``time_limit`` is the one place to change it: ``gym.make(ID, time_limit=N)`` adds a
      ``TimeLimit`` of ``N`` that coincides (``env.spec.max_episode_steps == N``). A
      ``max_episode_steps`` other than ``time_limit`` raises ``ValueError``.
      Otherwise ``info["outcome"]`` is ``None``.

    Control step dt = 0.1 s = 10 pymunk steps of 0.01 s. Each reset builds a fresh pymunk space,
    so the same seed and actions reproduce observations and rewards bit for bit, in any instance
    and process.

    ## Arguments
    | parameter             | type        | default | description                               |
    |-----------------------|-------------|---------|-------------------------------------------|
    | ``w_c``               | float       | 1.0     | constraint weight of the returned reward  |
    | ``render_mode``       | str or None | None    | "rgb_array": top-down frames (numpy only) |
    | ``success_coverage``  | float       | 0.95    | coverage that ends the episode, in (0, 1) |
    | ``time_limit``        | int         | 300     | steps before truncation ("timeout")       |
    | ``width``, ``height`` | int         | 512     | render size (pixels)                      |

    A negative or non-finite ``w_c`` and other invalid values raise ``ValueError``; unknown
    keyword arguments raise ``TypeError``.

    ## Version History
    - v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        w_c: float = 1.0,
        render_mode: str | None = None,
        success_coverage: float = rewards.SUCCESS_COVERAGE,
        time_limit: int = MAX_EPISODE_STEPS,
        width: int = 512,
        height: int = 512,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        for name, value in (("time_limit", time_limit), ("width", width), ("height", height)):
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"{name} must be a positive int, got {value!r}")
        if not (isinstance(success_coverage, (int, float)) and 0.0 < success_coverage < 1.0):
            raise ValueError(f"success_coverage must lie in (0, 1), got {success_coverage!r}")
        self.reward_spec = rewards.spec(check_weight("w_c", w_c))
        self._weights = self.reward_spec.weights()
        self.render_mode = render_mode
        self.success_coverage = float(success_coverage)
        self.time_limit = time_limit
        self._width, self._height = width, height
        self.observation_space = spaces.Box(-1.0, 1.0, shape=(N_OBS,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.target_pose = TARGET_POSE
        tx, ty, tth = TARGET_POSE
        self._obs = np.zeros(N_OBS, dtype=np.float32)
        self._obs[8:12] = ((tx - HALF) / HALF, (ty - HALF) / HALF, math.cos(tth), math.sin(tth))
        self.world: PushWorld | None = None
        self._prev = np.zeros(2)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options = options or {}
        block = options.get("block")
        block = self._draw_block() if block is None else _check_block(block)
        pusher = options.get("pusher")
        pusher = self._draw_pusher(block) if pusher is None else _check_pusher(pusher, block)
        self.world = PushWorld(pusher, block)
        self._prev = np.zeros(2)
        self._steps = 0
        return self._observe(), {}

    def _draw_block(self) -> tuple[float, float, float]:
        lo, hi = BLOCK_START
        while True:
            x, y = self.np_random.uniform(lo, hi, 2)
            block = (float(x), float(y), float(self.np_random.uniform(-math.pi, math.pi)))
            if geometry.coverage(block, TARGET_POSE) <= self.success_coverage:
                return block

    def _draw_pusher(self, block: tuple[float, float, float]) -> tuple[float, float]:
        lo, hi = PUSHER_START
        while True:
            x, y = self.np_random.uniform(lo, hi, 2)
            pusher = (float(x), float(y))
            if geometry.distance_to_t(block, pusher) >= PUSHER_RADIUS + START_CLEARANCE:
                return pusher

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.world is None:
            raise RuntimeError("call reset() before step()")
        a, _ = clip_unit_action(action, (2,))
        a = np.array(a, dtype=np.float64)  # a copy: the caller's array may change later
        self.world.step((float(a[0]) * V_MAX, float(a[1]) * V_MAX), DT / N_SUBSTEPS, N_SUBSTEPS)
        self._steps += 1
        cov = geometry.coverage(self.world.block_pose, TARGET_POSE)
        reached = cov > self.success_coverage
        terms = {
            "task": float(rewards.task_reward(cov)),
            "success": float(rewards.success_reward(cov, self.success_coverage)),
            "action": float(rewards.action_reward(a)),
            "smoothness": float(rewards.smoothness_reward(a, self._prev)),
        }
        check_finite_terms(terms)
        self._prev = a
        r = float(self.reward_spec.term_vector(terms) @ self._weights)
        truncated = not reached and self._steps >= self.time_limit
        outcome = "goal" if reached else "timeout" if truncated else None
        info = {"reward_terms": terms, "outcome": outcome, "is_success": reached}
        return self._observe(), r, reached, truncated, info

    def _observe(self) -> np.ndarray:
        x, y, vx, vy = self.world.pusher_state
        bx, by, bth = self.world.block_pose
        o = self._obs
        o[:8] = (
            (x - HALF) / HALF,
            (y - HALF) / HALF,
            vx / V_MAX,
            vy / V_MAX,
            (bx - HALF) / HALF,
            (by - HALF) / HALF,
            math.cos(bth),
            math.sin(bth),
        )
        # The servo may overshoot the command by a rounding error.
        np.clip(o, -1.0, 1.0, out=o)
        return o.copy()

    def render(self) -> np.ndarray | None:
        """A top-down RGB frame ``(height, width, 3) uint8`` (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            gym.logger.warn("render() without render_mode; use render_mode='rgb_array'")
            return None
        if self.world is None:
            raise RuntimeError("call reset() before render()")
        x, y, _, _ = self.world.pusher_state
        return render_frame(self._width, self._height, (x, y), self.world.block_pose, TARGET_POSE)

    def close(self) -> None:
        if self.world is not None:
            self.world.close()
            self.world = None


def _finite(name: str, value: Any, n: int) -> tuple[float, ...]:
    try:
        v = tuple(float(c) for c in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {n} finite numbers, got {value!r}") from None
    if len(v) != n or not all(math.isfinite(c) for c in v):
        raise ValueError(f"{name} must be {n} finite numbers, got {value!r}")
    return v


def _check_block(value: Any) -> tuple[float, float, float]:
    block = _finite("block", value, 3)
    lo, hi = WALL_LO + WALL_RADIUS, WALL_HI - WALL_RADIUS
    for part in geometry.t_polygons(block):
        if not all(lo <= c <= hi for p in part for c in p):
            raise ValueError(f"block {value!r} does not fit on the table")
    return block


def _check_pusher(value: Any, block: tuple[float, float, float]) -> tuple[float, float]:
    pusher = _finite("pusher", value, 2)
    lo, hi = WALL_LO + WALL_RADIUS + PUSHER_RADIUS, WALL_HI - WALL_RADIUS - PUSHER_RADIUS
    if not all(lo <= c <= hi for c in pusher):
        raise ValueError(f"pusher {value!r} does not fit on the table")
    if geometry.distance_to_t(block, pusher) < PUSHER_RADIUS:
        raise ValueError(f"pusher {value!r} overlaps the block {block!r}")
    return pusher
