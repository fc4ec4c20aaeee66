"""The reward terms in the conventions of multi-objective and constrained RL libraries.

- :class:`VectorReward` (MO-Gymnasium): ``step`` returns the unweighted term vector as the reward
  and the env has a ``reward_space`` / ``reward_dim``. MO-Gymnasium's
  ``mo_gymnasium.wrappers.LinearReward(env, weight=spec.weights(w_c))`` turns it back into the
  scalar ``r``.
- :class:`ConstraintCost` (Safety-Gymnasium / OmniSafe style): the reward becomes the task reward of
  the base group and ``info["cost"] = -r_c`` holds the constraint part.

>>> import gymnasium as gym, rc_envs
>>> env = VectorReward(gym.make("rc_envs/cartpole-swingup-v0"))
>>> env.reward_space
Box([ 0. -1.], [1. 0.], (2,), float32)
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from rc_envs.spec import RewardSpec, reward_spec_of


def reward_space_of(
    spec: RewardSpec,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    dtype: type = np.float32,
) -> gym.spaces.Box:
    """A Box with one entry per term in ``spec.terms`` order: the values the term takes in a step.

    Bounds come from ``bounds`` (term -> (low, high)), else from ``spec.bounds`` (a ``once``
    term's entry is ``[min(0, low), max(0, high)]``: it is 0 on every other step), else
    ``(-inf, inf)``.
    """
    unknown = set(bounds or {}) - set(spec.terms)
    if unknown:
        raise ValueError(f"bounds for unknown terms {sorted(unknown)}; terms: {list(spec.terms)}")
    known = {
        name: (min(0.0, r.low), max(0.0, r.high)) if r.once else (r.low, r.high)
        for name, r in spec.bounds.items()
    }
    known.update(bounds or {})
    low = np.array([known.get(name, (-np.inf, np.inf))[0] for name in spec.terms])
    high = np.array([known.get(name, (-np.inf, np.inf))[1] for name in spec.terms])
    return gym.spaces.Box(low.astype(dtype), high.astype(dtype), dtype=dtype)


class VectorReward(gym.Wrapper):
    """Return the unweighted reward terms as a vector reward, in MO-Gymnasium's convention.

    ``step`` returns ``spec.term_vector(info["reward_terms"])`` as a ``dtype`` array (float32 by
    default, as MO-Gymnasium's envs; ``np.float64`` keeps the terms exact, so that
    ``vector @ spec.weights()`` is bit for bit the scalar reward the env returns). ``reward_space``
    is a Box with one entry per term (see :func:`reward_space_of`) and ``reward_dim`` its size;
    MO-Gymnasium's wrappers read both from ``env.unwrapped``, so they are set there too. The terms
    stay in ``info["reward_terms"]``.

    Gymnasium's own ``SyncVectorEnv`` keeps one float per sub-env: vectorise with MO-Gymnasium's
    ``MOSyncVectorEnv``, or keep the scalar env and read ``spec.term_matrix(infos["reward_terms"])``.
    """

    def __init__(
        self,
        env: gym.Env,
        bounds: Mapping[str, tuple[float, float]] | None = None,
        dtype: type = np.float32,
    ):
        spec = reward_spec_of(env)
        super().__init__(env)
        self.reward_spec = spec
        self._dtype = np.dtype(dtype)
        self.reward_space = reward_space_of(spec, bounds, self._dtype.type)
        self.reward_dim = spec.n_terms
        base = env.unwrapped
        existing = getattr(base, "reward_space", None)
        if existing is not None and existing != self.reward_space:
            raise ValueError(
                f"{base} already has a different reward_space {existing}, not {self.reward_space}"
            )
        base.reward_space, base.reward_dim = self.reward_space, self.reward_dim

    def step(self, action: Any) -> tuple[Any, np.ndarray, bool, bool, dict[str, Any]]:
        obs, _, terminated, truncated, info = self.env.step(action)
        vector = self.reward_spec.term_vector(info["reward_terms"]).astype(self._dtype)
        return obs, vector, terminated, truncated, info


class ConstraintCost(gym.Wrapper):
    """Move the constraint part of the reward to ``info["cost"]``, Safety-Gymnasium style.

    With ``terms`` in ``spec.terms`` order, ``step`` returns

    - reward ``terms @ spec.weights(0)``: the base group only (``r_b`` without the
      ``base_constraints`` a curriculum may add);
    - ``info["cost"] = -(terms @ spec.constraint_weights())`` = ``-r_c``, before ``w_c``: the
      constrained-RL algorithm's multiplier plays the role of ``w_c``, and the env's reward is
      ``reward - w_c * cost``. The cost is non-negative wherever the constraint terms are
      penalties (DM Control's and PushT's); the robot's are bonuses in [-1, 1], so its cost lies
      in [-3, 3].

    This is Gymnasium's 5-tuple with the cost in ``info``, what Safety-Gymnasium's
    ``SafetyGymnasium2Gymnasium`` envs return and SB3-based constrained learners read; Safety-
    Gymnasium's ``Gymnasium2SafetyGymnasium`` wrapper turns it into its 6-tuple
    ``(obs, reward, cost, terminated, truncated, info)`` for OmniSafe.
    """

    def __init__(self, env: gym.Env):
        spec = reward_spec_of(env)
        super().__init__(env)
        self.reward_spec = spec
        self._w_task = spec.weights(0.0)
        self._w_constraint = spec.constraint_weights()

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, _, terminated, truncated, info = self.env.step(action)
        terms = self.reward_spec.term_vector(info["reward_terms"])
        cost = -float(terms @ self._w_constraint)
        return obs, float(terms @ self._w_task), terminated, truncated, {**info, "cost": cost}
