"""Small envs with a RewardSpec for the agent tests; ``gym.make("tests.agents.toy_envs:<ID>")``.

- ``PendulumActionPenalty-v0``: Pendulum-v1 with terms task/action, no ``reward_family`` (so no per-family
  defaults), truncation only.
- ``PendulumCosts-v0``: Pendulum-v1's own cost split into named terms with declared bounds, as a
  new user would write it with ``DecomposedReward``: base ``angle`` (-theta^2) and ``velocity``
  (-0.1 theta_dot^2), constraint ``effort`` (-0.001 u^2); every term <= 0, no family.
- ``ReachGoal-v0``: a 1-D point driven to a random goal with robot-like terms (goal, progress,
  action), true termination at the goal, ``info["outcome"]`` / ``info["is_success"]``; the kwarg
  ``family`` sets ``metadata["reward_family"]`` (e.g. "robot" to exercise the robot defaults).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from rc_envs import ActionPenalty, DecomposedReward, RewardSpec


def pendulum_terms(w_c: float = 1.0, max_episode_steps: int = 200) -> gym.Env:
    """Pendulum-v1 with terms task/action (Pendulum truncates after 200 steps, never terminates)."""
    return ActionPenalty(gym.make("Pendulum-v1", max_episode_steps=max_episode_steps), w_c=w_c)


PENDULUM_COSTS_SPEC = RewardSpec(
    terms=("angle", "velocity", "effort"),
    base={"angle": 1.0, "velocity": 0.1},
    constraint={"effort": 0.001},
    bounds={"angle": (-(np.pi**2), 0.0), "velocity": (-64.0, 0.0), "effort": (-4.0, 0.0)},
)


def pendulum_cost_terms(obs, action, reward, next_obs, info) -> dict[str, float]:
    """Pendulum's cost -(theta^2 + 0.1 theta_dot^2 + 0.001 u^2) as three unweighted terms."""
    cos, sin, theta_dot = obs
    theta = float(np.arctan2(sin, cos))
    return {
        "angle": -(theta**2),
        "velocity": -(float(theta_dot) ** 2),
        "effort": -(float(action[0]) ** 2),
    }


def pendulum_costs() -> gym.Env:
    """Pendulum-v1 whose own cost is split into bounded terms (``PENDULUM_COSTS_SPEC``)."""
    return DecomposedReward(gym.make("Pendulum-v1"), pendulum_cost_terms, PENDULUM_COSTS_SPEC)


class ReachGoal(gym.Env):
    """Drive a point on [-1, 1] to a goal; reward ``goal + 0.25 progress + w_c action``."""

    metadata = {"render_modes": []}

    def __init__(self, w_c: float = 0.1, family: str | None = None, max_steps: int = 40):
        self.metadata = {**self.metadata, "reward_family": family} if family else self.metadata
        self.reward_spec = RewardSpec(
            terms=("goal", "progress", "action"),
            base={"goal": 1.0, "progress": 0.25},
            constraint={"action": 1.0},
            w_c=w_c,
            report_w_c=0.1,
        )
        self.observation_space = gym.spaces.Box(-2.0, 2.0, (2,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self._max_steps = max_steps

    def _obs(self) -> np.ndarray:
        return np.array([self._pos, self._goal], dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._pos = float(self.np_random.uniform(-1, 1))
        self._goal = float(self.np_random.uniform(-1, 1))
        self._t = 0
        return self._obs(), {}

    def step(self, action):
        a = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -1, 1))
        before = abs(self._goal - self._pos)
        self._pos = float(np.clip(self._pos + 0.1 * a + self.np_random.normal(0, 0.01), -1, 1))
        after = abs(self._goal - self._pos)
        self._t += 1
        reached = after < 0.05
        terms = {
            "goal": 100.0 if reached else 0.0,
            "progress": (before - after) / 0.1,
            "action": 1.0 - abs(a),
        }
        truncated = not reached and self._t >= self._max_steps
        outcome = "goal" if reached else ("timeout" if truncated else None)
        info = {"reward_terms": terms, "outcome": outcome, "is_success": reached}
        reward = float(self.reward_spec.term_vector(terms) @ self.reward_spec.weights())
        return self._obs(), reward, reached, truncated, info


for _id, _entry, _kwargs in (
    ("PendulumActionPenalty-v0", pendulum_terms, {}),
    ("PendulumCosts-v0", pendulum_costs, {}),
    ("ReachGoal-v0", ReachGoal, {}),
    ("ReachGoalRobot-v0", ReachGoal, {"family": "robot"}),
):
    if _id not in gym.registry:
        gym.register(id=_id, entry_point=_entry, kwargs=_kwargs)

PENDULUM = "tests.agents.toy_envs:PendulumActionPenalty-v0"
PENDULUM_COSTS = "tests.agents.toy_envs:PendulumCosts-v0"
REACH = "tests.agents.toy_envs:ReachGoal-v0"
REACH_ROBOT = "tests.agents.toy_envs:ReachGoalRobot-v0"
