"""Environment construction and per-episode bookkeeping for the agents.

Agents see an environment only through Gymnasium, its ``RewardSpec`` and the info schema:
``info["reward_terms"]`` on every step, ``info["outcome"]`` / ``info["is_success"]`` where the env
reports them, and ``env.unwrapped.metadata["reward_family"]`` ("dmc", "robot", or absent).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

import rc_envs  # noqa: F401  (registers the rc_envs/* IDs)
from rc_envs import RewardSpec, reward_spec_of
from rc_envs.spec import check_finite_terms


class EnvError(ValueError):
    """An env ID or env that the agents cannot train on; the message says why."""


def make_env(env_id: str, w_c: float | None = None, kwargs: dict | None = None) -> gym.Env:
    """``gym.make(env_id, **kwargs)`` (with ``w_c`` if given) checked for a RewardSpec and Box
    spaces.

    Raises ``EnvError`` with a clear message for an unknown ID, a ``module:ID`` whose module does
    not import, bad keyword arguments, an env without a RewardSpec or non-Box spaces.
    """
    kwargs = {**(kwargs or {}), **({} if w_c is None else {"w_c": w_c})}
    try:
        env = gym.make(env_id, **kwargs)
    except gym.error.Error as e:  # NameNotFound, VersionNotFound, NamespaceNotFound, ...
        raise EnvError(f"cannot make env {env_id!r}: {e}") from None
    except ImportError as e:  # "module:ID" whose module (or what it imports) does not import
        raise EnvError(f"cannot make env {env_id!r}: {str(e).splitlines()[0]}") from None
    except (TypeError, ValueError) as e:  # e.g. w_c given to an env that takes none, or invalid
        raise EnvError(f"cannot make env {env_id!r} with {kwargs}: {e}") from None
    try:
        reward_spec_of(env)
    except TypeError as e:
        env.close()
        raise EnvError(f"env {env_id!r} has no RewardSpec ({e})") from None
    for name in ("observation_space", "action_space"):
        space = getattr(env, name)
        if not isinstance(space, gym.spaces.Box):
            env.close()
            raise EnvError(f"env {env_id!r}: {name} must be a Box, got {space}")
    if not env.action_space.is_bounded():
        env.close()
        raise EnvError(f"env {env_id!r}: the action space must be bounded, got {env.action_space}")
    return env


def probe_first_step(env_id: str, w_c: float | None = None, kwargs: dict | None = None) -> None:
    """Reset a fresh copy of the env and take one step at the middle of the action space, so that
    an error in the reward terms (a ``terms_fn`` typo, a missing or non-finite term) stops a run
    before it writes anything. The copy is closed again; the run's own env is not touched, so its
    random streams are the same with or without the probe.

    Raises ``EnvError`` naming the env and what its first step raised.
    """
    env = make_env(env_id, w_c, kwargs)
    try:
        env.reset(seed=0)
        space = env.action_space
        middle = ((space.low + space.high) / 2).astype(space.dtype)
        *_, info = env.step(middle)
        checked_terms(reward_spec_of(env), info)
    except Exception as e:  # whatever the user's reward code raises, said in one line
        raise EnvError(f"env {env_id!r}: its first step failed: {type(e).__name__}: {e}") from None
    finally:
        env.close()


def checked_terms(spec: RewardSpec, info: dict[str, Any]) -> np.ndarray:
    """One step's ``info["reward_terms"]`` as the term vector (float64, spec order).

    Raises ``ValueError`` naming a missing or non-finite term, before the step is used.
    """
    if "reward_terms" not in info:
        raise ValueError("the step's info has no 'reward_terms'")
    try:
        terms = spec.term_vector(info["reward_terms"])
    except KeyError as e:
        raise ValueError(
            f"info['reward_terms'] has no term {e}; the spec's terms are {list(spec.terms)}"
        ) from None
    if not np.isfinite(terms).all():  # one vector check per step; the helper names the term
        check_finite_terms(dict(zip(spec.terms, terms.tolist(), strict=True)))
    return terms


def reward_family(env: gym.Env) -> str | None:
    """The env family that picks per-family defaults: "dmc", "robot", or None for other envs.

    ``RewardSpec.family`` when set, else the deprecated ``metadata["reward_family"]``.
    """
    try:
        family = reward_spec_of(env).family
    except TypeError:  # no RewardSpec
        family = None
    return family if family is not None else env.unwrapped.metadata.get("reward_family")


class EpisodeTracker:
    """Sums the term vector over an episode and turns it into the logged episode record.

    Every term is logged every episode, whatever its weight in the current phase.
    """

    def __init__(self, spec: RewardSpec):
        self.spec = spec
        self._w_train = spec.weights()
        self._w_report = spec.weights(spec.report_w_c)
        self._w_base = spec.base_weights()
        self.sums = np.zeros(spec.n_terms)
        self.length = 0

    def add(self, terms: np.ndarray) -> None:
        """Account one step's term vector (float64, spec order)."""
        self.sums += terms
        self.length += 1

    def finish(self, info: dict[str, Any]) -> dict[str, Any]:
        """The record of the episode that just ended (``info`` of its last step); then start anew."""
        # products summed exactly (math.fsum), not by a BLAS dot whose rounding depends on the
        # CPU's kernel: the returns are then the same bits on every machine the sums are
        record: dict[str, Any] = {
            "length": self.length,
            "return": math.fsum(self.sums * self._w_train),
            "return_report": math.fsum(self.sums * self._w_report),
            "return_base": math.fsum(self.sums * self._w_base),
        }
        for name, value in zip(self.spec.terms, self.sums, strict=True):
            record[f"term/{name}"] = float(value)
        if "outcome" in info:
            record["outcome"] = None if info["outcome"] is None else str(info["outcome"])
        if "is_success" in info:
            record["is_success"] = bool(info["is_success"])
        self.sums = np.zeros(self.spec.n_terms)
        self.length = 0
        return record

    def state_dict(self) -> dict:
        """The running sums, for checkpoints."""
        return {"sums": self.sums.tolist(), "length": self.length}

    def load_state_dict(self, state: dict) -> None:
        """Restore from ``state_dict()``."""
        self.sums = np.array(state["sums"], dtype=np.float64)
        self.length = int(state["length"])
