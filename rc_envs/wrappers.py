"""Give any Gymnasium environment named reward terms and a RewardSpec.

>>> import gymnasium as gym
>>> from rc_envs.wrappers import ActionPenalty
>>> env = ActionPenalty(gym.make("Pendulum-v1"), w_c=0.5)
>>> obs, info = env.reset(seed=0)
>>> obs, r, terminated, truncated, info = env.step(env.action_space.sample())
>>> sorted(info["reward_terms"])
['action', 'task']
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from rc_envs.actions import clip_action
from rc_envs.spec import BoundsLike, RewardSpec, TermRange, check_finite_terms, check_weight
from rc_envs.terms import action_l1_penalty

# terms_fn(obs, action, reward, next_obs, info) -> {term name: unweighted value}
TermsFn = Callable[[Any, np.ndarray, float, Any, dict], Mapping[str, float]]


def _number(name: str, value: Any) -> float:
    """A term's value as a float, or ``ValueError`` naming the term when it is not one number."""
    if np.ndim(value) == 0:
        try:
            return float(value)
        except (TypeError, ValueError):
            pass
    shown = f"an array of shape {np.shape(value)}" if np.ndim(value) else repr(value)
    raise ValueError(f"terms_fn returned {shown} for term {name!r}, not one number")


class DecomposedReward(gym.Wrapper):
    """Replace an environment's reward by a weighted sum of named terms.

    ``terms_fn(obs, action, reward, next_obs, info)`` returns the unweighted terms of one transition;
    it sees the wrapped env's own reward, so that reward can be one of the terms. The wrapper returns
    ``r = terms @ spec.weights()`` and puts the terms, as Python floats, in ``info["reward_terms"]``.
    Box actions are checked (NaN/inf or a wrong shape raise ``ValueError``) and clipped to the Box
    before the wrapped env sees them; the terms see the clipped action. The terms are checked
    too: a key the spec does not name, a missing one, a value that is not one number (an array)
    or is NaN/inf raise ``ValueError`` naming the term, at the step that produced it.

    The spec is ``env.get_wrapper_attr("reward_spec")`` (``env.unwrapped`` is the wrapped env);
    give it a ``family`` (``RewardSpec(..., family="robot")``) to pick that family's agent defaults,
    and the terms' bounds, ``RewardSpec(..., bounds={"speed": (0, 1), "bonus": (0, 10, True)})``:
    ``(low, high)`` per step, or ``(low, high, True)`` for a term nonzero on at most one step of an
    episode. Bounds give ``VectorReward`` its ``reward_space``, the report its normalised scores
    and the agents a value scale (``RewardSpec.value_range``).
    """

    def __init__(self, env: gym.Env, terms_fn: TermsFn, spec: RewardSpec):
        super().__init__(env)
        if not isinstance(spec, RewardSpec):
            raise TypeError(f"spec must be a RewardSpec, got {type(spec).__name__}")
        self.reward_spec = spec
        self._terms_fn = terms_fn
        self._weights = spec.weights()
        self._box = env.action_space if isinstance(env.action_space, gym.spaces.Box) else None
        if self._box is not None:
            self._low = self._box.low.astype(np.float64)
            self._high = self._box.high.astype(np.float64)
        self._last_obs: Any = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._last_obs = obs
        return obs, info

    def step(self, action):
        if self._box is not None:
            action = clip_action(action, self._low, self._high).astype(self._box.dtype)
        obs, reward, terminated, truncated, info = self.env.step(action)
        terms = self._checked(self._terms_fn(self._last_obs, action, float(reward), obs, info))
        info = {**info, "reward_terms": terms}
        self._last_obs = obs
        return obs, self._reward(terms), terminated, truncated, info

    def _checked(self, terms: Mapping[str, Any]) -> dict[str, float]:
        """``terms_fn``'s values as Python floats in spec order, or ``ValueError`` naming the
        unknown, missing, non-scalar or non-finite term."""
        names = self.reward_spec.terms
        if terms.keys() != set(names):
            unknown = sorted(set(terms) - set(names))
            missing = [name for name in names if name not in terms]
            problems = [f"unknown term(s) {unknown}"] if unknown else []
            problems += [f"no value for {missing}"] if missing else []
            raise ValueError(
                f"terms_fn returned {' and '.join(problems)}; the spec's terms are {list(names)}"
            )
        out = {name: _number(name, terms[name]) for name in names}
        check_finite_terms(out)
        return out

    def _reward(self, terms: Mapping[str, float]) -> float:
        return float(self.reward_spec.term_vector(terms) @ self._weights)


class ActionPenalty(DecomposedReward):
    """Any Box-action env with the paper's action penalty: base = its own reward, constraint = -||a||_1/d.

    The action is first scaled by ``max(|low|, |high|)`` per dimension, so the ``action`` term lies
    in ``[-1, 0]`` for any finite Box (for ``[-1, 1]`` actions it is exactly ``-||a||_1 / d``).
    Spec: terms ``("task", "action")``, base ``{task: 1}``, constraint ``{action: 1}``, ``family``
    (default ``None``: no family's agent defaults) and bounds ``action`` [-1, 0] and ``task``
    ``task_bounds``, the range of the env's own reward (default ``None``: undeclared).
    """

    def __init__(
        self,
        env: gym.Env,
        w_c: float = 1.0,
        report_w_c: float = 1.0,
        family: str | None = None,
        task_bounds: BoundsLike | None = None,
    ):
        space = env.action_space
        if not isinstance(space, gym.spaces.Box) or not space.is_bounded():
            raise ValueError(f"ActionPenalty needs a bounded Box action space, got {space}")
        scale = np.maximum(np.abs(space.low), np.abs(space.high)).astype(np.float64)
        scale[scale == 0.0] = 1.0

        def terms_fn(obs, action, reward, next_obs, info):
            return {"task": reward, "action": action_l1_penalty(action / scale)}

        bounds: dict[str, BoundsLike] = {"action": TermRange(-1.0, 0.0)}
        if task_bounds is not None:
            bounds["task"] = task_bounds
        spec = RewardSpec(
            terms=("task", "action"),
            base={"task": 1.0},
            constraint={"action": 1.0},
            w_c=check_weight("w_c", w_c),
            report_w_c=report_w_c,
            family=family,
            bounds=bounds,
        )
        super().__init__(env, terms_fn, spec)
