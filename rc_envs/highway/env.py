"""DrivingEnv: one highway-env env behind named reward terms, a flat observation, checked actions.

The highway-env env (``env.unwrapped.sim``) simulates the road; this class owns the Gymnasium
interface: it checks and clips the action, steps the simulation, flattens the observation, builds
the terms from the ego vehicle's state and returns ``r = terms @ spec.weights()``. highway-env's own
reward, its ``terminated``/``truncated`` and its info are not used.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from rc_envs.actions import clip_unit_action
from rc_envs.highway import rewards
from rc_envs.highway.config import merge_config
from rc_envs.highway.observation import observation_bounds
from rc_envs.highway.sim import AbstractEnv, Vehicle
from rc_envs.spec import RewardSpec, check_finite_terms, check_weight


class DrivingEnv(gym.Env):
    """The shared machinery of ``HighwayEnv`` and ``RacetrackEnv`` (see their docstrings).

    A subclass names the highway-env class (``SIM``), our config on top of its defaults
    (``CONFIG``), the speed at which ``progress`` is 1 (``V_REF``, m/s), the default episode
    length in steps (``TIME_LIMIT``), its RewardSpec (``make_spec``) and its lane term
    (``lane_terms``).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 5}
    SIM: ClassVar[type[AbstractEnv]]
    CONFIG: ClassVar[Mapping[str, Any]]
    V_REF: ClassVar[float]
    TIME_LIMIT: ClassVar[int]

    def __init__(
        self,
        w_c: float = 1.0,
        config: Mapping[str, Any] | None = None,
        time_limit: int | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        time_limit = self.TIME_LIMIT if time_limit is None else time_limit
        if not (
            isinstance(time_limit, int) and not isinstance(time_limit, bool) and time_limit > 0
        ):
            raise ValueError(f"time_limit must be a positive int, got {time_limit!r}")
        self.reward_spec = self.make_spec(check_weight("w_c", w_c))
        self._weights = self.reward_spec.weights()
        merged = merge_config(self.SIM.default_config(), self.CONFIG, config)
        # highway-env would truncate at the same step; this env counts the steps itself.
        merged["duration"] = time_limit / merged["policy_frequency"]
        self.sim = self.SIM(config=merged, render_mode=render_mode)
        if not isinstance(self.sim.observation_space, spaces.Box):
            self.sim.close()
            raise ValueError(
                f"config['observation'] must give a Box observation, got {self.sim.observation_space}"
            )
        self.render_mode = render_mode
        self.time_limit = time_limit
        self.dt = 1.0 / merged["policy_frequency"]
        self.metadata = {**self.metadata, "render_fps": merged["policy_frequency"]}
        self.action_space = spaces.Box(
            -1.0, 1.0, shape=self.sim.action_space.shape, dtype=np.float32
        )
        low, high = observation_bounds(self.sim.observation_type, self.sim.observation_space)
        self.observation_space = spaces.Box(
            low.reshape(-1).astype(np.float32), high.reshape(-1).astype(np.float32)
        )
        self._start()

    def make_spec(self, w_c: float) -> RewardSpec:
        """The RewardSpec of this env at constraint weight ``w_c``."""
        raise NotImplementedError

    def lane_terms(self, vehicle: Vehicle, lateral: float) -> dict[str, float]:
        """The ID's own lane term of the ego ``vehicle`` at ``lateral`` offset (m) from its lane."""
        raise NotImplementedError

    def _start(self) -> None:
        self._steps = 0
        self._previous_action = np.zeros(self.action_space.shape)
        self._lane = self.sim.vehicle.lane_index[2]

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if options:
            raise ValueError(
                f"reset options {sorted(options)} are not supported: the highway-env config is "
                "fixed at construction, gym.make(ID, config={...})"
            )
        super().reset(seed=seed)
        obs, _ = self.sim.reset(seed=seed)
        self._np_random = self.sim.np_random  # the one generator behind every random draw
        self._start()
        return self._flat(obs), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a, _ = clip_unit_action(action, self.action_space.shape)
        a = np.array(a, dtype=np.float64)  # a copy: the caller's array may change later
        start = self.sim.vehicle.position.copy()  # highway-env moves it in place
        obs, *_ = self.sim.step(a)
        vehicle = self.sim.vehicle
        lane = vehicle.lane
        end, lateral = lane.local_coordinates(vehicle.position)
        # Distance along the lane the vehicle ends in (its coordinates extend past its ends).
        distance = end - lane.local_coordinates(start)[0]
        on_road, crashed = bool(vehicle.on_road), bool(vehicle.crashed)
        lane_id = vehicle.lane_index[2]
        values = {
            "progress": float(rewards.progress_reward(distance, self.dt, self.V_REF, on_road)),
            "collision": float(rewards.collision_reward(crashed)),
            "offroad": float(rewards.offroad_reward(on_road)),
            "lane_change": float(rewards.lane_change_reward(lane_id, self._lane)),
            "action": float(rewards.action_reward(a)),
            "jerk": float(rewards.jerk_reward(a, self._previous_action)),
            **self.lane_terms(vehicle, float(lateral)),
        }
        terms = {name: values[name] for name in self.reward_spec.terms}
        check_finite_terms(terms)
        self._previous_action, self._lane = a, lane_id
        self._steps += 1
        r = float(self.reward_spec.term_vector(terms) @ self._weights)
        terminated = crashed or not on_road
        truncated = not terminated and self._steps >= self.time_limit
        if crashed:
            outcome = "collision"
        elif not on_road:
            outcome = "offroad"
        else:
            outcome = "timeout" if truncated else None
        info = {"reward_terms": terms, "outcome": outcome, "is_success": truncated}
        return self._flat(obs), r, terminated, truncated, info

    @staticmethod
    def _flat(obs: np.ndarray) -> np.ndarray:
        return np.array(obs, dtype=np.float32).reshape(-1)  # a copy, whatever the sim keeps

    def render(self) -> np.ndarray | None:
        """highway-env's frame, ``(height, width, 3) uint8`` (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            gym.logger.warn("render() without render_mode; use render_mode='rgb_array'")
            return None
        return self.sim.render()

    def close(self) -> None:
        self.sim.close()
