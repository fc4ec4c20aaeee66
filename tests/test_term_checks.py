"""Reward terms are checked where they are made: ``DecomposedReward`` names an unknown, missing,
array-valued or non-finite term, and every rc_envs family stops the step that makes a NaN/inf term."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from rc_envs import DecomposedReward, RewardSpec
from rc_envs.spec import check_finite_terms

SPEC = RewardSpec(terms=("task", "action"), base={"task": 1.0}, constraint={"action": 1.0})


def wrapped(terms_fn) -> gym.Env:
    env = DecomposedReward(gym.make("Pendulum-v1"), terms_fn, SPEC)
    env.reset(seed=0)
    return env


@pytest.mark.parametrize(
    "terms, match",
    [
        (
            {"task": 1.0, "acton": 0.0},
            r"unknown term\(s\) \['acton'\] and no value for \['action'\]; "
            r"the spec's terms are \['task', 'action'\]",
        ),
        ({"task": 1.0, "action": 0.0, "bonus": 2.0}, r"unknown term\(s\) \['bonus'\];"),
        ({"task": 1.0}, r"no value for \['action'\]; the spec's terms are"),
        ({"task": np.ones(3), "action": 0.0}, r"an array of shape \(3,\) for term 'task'"),
        ({"task": 1.0, "action": np.zeros(1)}, r"an array of shape \(1,\) for term 'action'"),
        ({"task": None, "action": 0.0}, "returned None for term 'task', not one number"),
    ],
    ids=["misspelled", "extra", "missing", "array", "one-element-array", "none"],
)
def test_decomposed_reward_names_the_bad_key_or_value(terms, match):
    env = wrapped(lambda *_: terms)
    with pytest.raises(ValueError, match=match):
        env.step(env.action_space.sample())


def test_numpy_scalars_are_terms():
    env = wrapped(lambda *_: {"task": np.float32(0.5), "action": np.array(-0.25)})
    _, reward, *_, info = env.step(env.action_space.sample())
    assert info["reward_terms"] == {"task": 0.5, "action": -0.25} and reward == 0.25
    assert all(type(v) is float for v in info["reward_terms"].values())


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_decomposed_reward_stops_the_step_that_makes_a_non_finite_term(bad):
    steps = []

    def terms_fn(*_):
        steps.append(1)
        return {"task": bad if len(steps) == 3 else 1.0, "action": 0.0}

    env = wrapped(terms_fn)
    for _ in range(2):
        env.step(env.action_space.sample())
    with pytest.raises(ValueError, match=f"reward term 'task' is {bad}"):
        env.step(env.action_space.sample())


def test_check_finite_terms_names_the_first_bad_term():
    check_finite_terms({"a": 1.0, "b": -2.5})
    with pytest.raises(ValueError, match="reward term 'b' is nan: every reward term must be"):
        check_finite_terms({"a": 1.0, "b": float("nan"), "c": float("inf")})


def nan(*_args, **_kwargs) -> float:
    return float("nan")


# family ID, the module whose term function is replaced by one returning NaN, its name, the term
FAMILIES = [
    ("rc_envs/MobileRobot-v0", "rc_envs.robot.rewards", "path_reward", "path"),
    ("rc_envs/highway-v0", "rc_envs.highway.rewards", "jerk_reward", "jerk"),
    ("rc_envs/PushT-v0", "rc_envs.pusht.rewards", "smoothness_reward", "smoothness"),
]


@pytest.mark.parametrize(
    "env_id, module, function, term", FAMILIES, ids=["robot", "highway", "pusht"]
)
def test_every_family_refuses_a_non_finite_term_in_its_step(
    env_id, module, function, term, monkeypatch
):
    env = gym.make(env_id)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    monkeypatch.setattr(f"{module}.{function}", nan)
    with pytest.raises(ValueError, match=f"reward term '{term}' is nan"):
        env.step(env.action_space.sample())
    env.close()


def test_dmc_refuses_a_non_finite_task_reward(monkeypatch):
    env = gym.make("rc_envs/cartpole-balance-v0")
    env.reset(seed=0)
    inner = env.unwrapped
    simulate = inner._simulate
    monkeypatch.setattr(inner, "_simulate", lambda a: (float("nan"), *simulate(a)[1:]))
    with pytest.raises(ValueError, match="reward term 'task' is nan"):
        env.step(env.action_space.sample())
    env.close()
