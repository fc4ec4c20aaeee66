"""Normalised returns ("0 worst, 1 best", as the paper reports them).

A run's episode return at the report weight is normalised by the lowest and highest return an
episode can have under its reward spec: each term declares its bounds (``RewardSpec.bounds``,
recorded in config.json's ``reward_spec``), and its weight at the report weight
``w_k = base[k] + report_w_c * constraint[k]`` scales them. A dense term is paid every step, so it
adds ``episode_steps * [min, max](w_k * low, w_k * high)``; a ``once`` term (the robot's goal,
PushT's success) is paid at most once and adds ``[min, max](w_k * low, w_k * high)``. Then

    normalised = (R - R_min) / (R_max - R_min)

- DM Control (report w_c 1, 1000 steps): task in [0, 1], action -|a|_1/d in [-1, 0], so
  ``(R + 1000) / 2000``.
- Mobile robot (report w_c 0.1, 300 steps or ``env_kwargs.time_limit``): goal 100 once, progress,
  velocity, action, path each in [-1, 1] per step at weights 0.25, 0.1, 0.1, 0.1, so
  ``R_min = -165``, ``R_max = 265`` (loose: no episode earns all of both at once).
- PushT (report w_c 1, 300 steps): task in [0, 1], success 1 once at weight 100, action and
  smoothness in [-1, 0], so ``R_min = -600``, ``R_max = 400``.

A record written before config.json held the bounds gets those of the env's registered spec
(:func:`registered_bounds`). A term of nonzero weight without bounds, or a family without an
episode length (``EPISODE_STEPS``; the highway family's two IDs differ) and no ``time_limit``,
leaves the run without a normalised value.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Mapping
from typing import Any

from rc_envs.spec import TermRange

EPISODE_STEPS: dict[str, int] = {"dmc": 1000, "robot": 300, "pusht": 300}
"""family -> steps of a full episode (a ``time_limit`` env kwarg overrides it)."""


def recorded_bounds(spec: Mapping[str, Any]) -> dict[str, TermRange] | None:
    """The term bounds a config.json's ``reward_spec`` records (``RewardSpec.to_json``); None for a
    record written before config.json held them."""
    if "bounds" not in spec:
        return None
    return {name: TermRange(**r) for name, r in spec["bounds"].items()}


def registered_bounds(env_id: str, env_kwargs: Mapping[str, Any]) -> dict[str, TermRange]:
    """The term bounds of the spec of ``gym.make(env_id, **env_kwargs)``, as the env declares them
    now; ``{}`` for an ID that is not registered (or whose module does not import). Cached per ID
    and kwargs."""
    return dict(_registered_bounds(env_id, json.dumps(dict(env_kwargs), sort_keys=True)))


@functools.cache
def _registered_bounds(env_id: str, env_kwargs: str) -> Mapping[str, TermRange]:
    import gymnasium as gym

    import rc_envs

    try:
        env = gym.make(env_id, **json.loads(env_kwargs))
    except (gym.error.UnregisteredEnv, ModuleNotFoundError):
        return {}
    try:
        return rc_envs.reward_spec_of(env).bounds
    finally:
        env.close()


def return_bounds(
    spec: Mapping[str, Any], bounds: Mapping[str, TermRange], episode_steps: int
) -> tuple[float, float] | None:
    """Lowest and highest return of an episode of ``episode_steps`` steps at the spec's
    ``report_w_c``, or None if a term of nonzero weight has no ``bounds`` (or the range is empty).

    ``spec`` is the ``reward_spec`` of a ``config.json``.
    """
    low = high = 0.0
    for term in spec["terms"]:
        weight = spec["base"].get(term, 0.0) + spec["report_w_c"] * spec["constraint"].get(
            term, 0.0
        )
        if weight == 0.0:
            continue
        r = bounds.get(term)
        if r is None:
            return None
        lo, hi = sorted((weight * r.low, weight * r.high))
        times = 1 if r.once else episode_steps
        low, high = low + times * lo, high + times * hi
    return (low, high) if high > low else None


def normalise(value: float, bounds: tuple[float, float]) -> float:
    """``value`` mapped affinely so that ``bounds`` become 0 and 1."""
    return (value - bounds[0]) / (bounds[1] - bounds[0])
