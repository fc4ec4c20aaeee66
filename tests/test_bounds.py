"""Term bounds: TermRange, RewardSpec.value_range / to_json / from_json, and a property test that holds
every registered ID to the bounds its spec declares under random and scripted policies."""

from __future__ import annotations

import importlib.util
import json
import math
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import pytest

import rc_envs
from rc_envs import RewardSpec, TermRange
from rc_envs.dmc import dmc_reward_spec
from rc_envs.highway import rewards as highway_rewards
from rc_envs.pusht import rewards as pusht_rewards
from rc_envs.robot import rewards as robot_rewards

IDS = [env_id for env_id in gym.registry if env_id.startswith("rc_envs/")]
HIGHWAY = {"rc_envs/highway-v0", "rc_envs/racetrack-v0"}
# Steps per policy: enough for several episodes where they are short, few where stepping is slow.
STEPS = {"rc_envs/MobileRobot-v0": 300, "rc_envs/PushT-v0": 300} | dict.fromkeys(HIGHWAY, 60)
# The once-terms some policy of the test reaches (the robot's goal and PushT's success by their
# scripted controllers; a full-throttle car rear-ends the traffic; any steady steering leaves the
# racetrack).
REACHED = {
    "rc_envs/MobileRobot-v0": {"goal"},
    "rc_envs/PushT-v0": {"success"},
    "rc_envs/highway-v0": {"collision", "offroad"},
    "rc_envs/racetrack-v0": {"offroad"},
}

Policy = Callable[[np.ndarray], np.ndarray]


def generic_policies(env: gym.Env, rng: np.random.Generator) -> dict[str, Callable[[], Policy]]:
    """Policy name -> a factory of a fresh policy for each episode."""
    space = env.action_space
    low, high = space.low.astype(np.float64), space.high.astype(np.float64)

    def constant(value: np.ndarray) -> Callable[[], Policy]:
        return lambda: lambda obs: value

    def alternating() -> Policy:
        steps = iter(range(10**9))
        return lambda obs: high if next(steps) % 2 == 0 else low

    return {
        "uniform": lambda: lambda obs: rng.uniform(low, high),
        "corners": lambda: lambda obs: np.where(rng.random(low.shape) < 0.5, low, high),
        "high": constant(high),
        "low": constant(low),
        "alternating": alternating,
    }


def scripted_policies(env_id: str, env: gym.Env) -> dict[str, Callable[[], Policy]]:
    if env_id == "rc_envs/MobileRobot-v0":
        from rc_envs.robot.controllers import PurePursuit

        return {"pure_pursuit": lambda: PurePursuit.for_env(env)}
    if env_id == "rc_envs/PushT-v0":
        from rc_envs.pusht.controller import ScriptedPusher

        return {"scripted_pusher": ScriptedPusher}
    if env_id == "rc_envs/highway-v0":
        return {"full_throttle": lambda: lambda obs: np.array([1.0, 0.0])}
    return {}


def rollout_values(env: gym.Env, make_policy: Callable[[], Policy], steps: int, seed: int):
    """``steps`` steps of fresh policies from ``reset(seed=seed)``, resetting at episode ends;
    yields ``(episode, reward_terms)`` of every step."""
    obs, _ = env.reset(seed=seed)
    policy, episode = make_policy(), 0
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(policy(obs))
        yield episode, info["reward_terms"]
        if terminated or truncated:
            obs, _ = env.reset()
            policy, episode = make_policy(), episode + 1


@pytest.mark.parametrize("env_id", IDS)
def test_no_term_leaves_its_declared_bounds(env_id):
    if env_id in HIGHWAY and importlib.util.find_spec("highway_env") is None:
        pytest.skip("needs highway-env")
    env = gym.make(env_id)
    spec = rc_envs.reward_spec_of(env)
    assert list(spec.bounds) == list(spec.terms), f"{env_id} leaves terms without bounds"
    rng = np.random.default_rng(0)
    policies = generic_policies(env, rng) | scripted_policies(env_id, env)
    once_fired = dict.fromkeys(spec.terms, 0)
    for name, make_policy in policies.items():
        fired: dict[tuple[int, str], int] = {}
        for episode, terms in rollout_values(env, make_policy, STEPS.get(env_id, 150), seed=1):
            for term, value in terms.items():
                r = spec.bounds[term]
                low, high = (min(0.0, r.low), max(0.0, r.high)) if r.once else (r.low, r.high)
                assert low <= value <= high, (env_id, name, episode, term, value, r)
                if r.once and value != 0.0:
                    fired[episode, term] = fired.get((episode, term), 0) + 1
                    assert fired[episode, term] == 1, (env_id, name, episode, term, "twice")
                    once_fired[term] += 1
    env.close()
    assert {term for term, n in once_fired.items() if n} >= REACHED.get(env_id, set()), once_fired


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((1.0, 0.0), "low=1.0, high=0.0"),
        ((0.0, math.inf), "high=inf"),
        ((math.nan, 1.0), "low=nan"),
        (("a", 1.0), "low='a'"),
        ((0.0, 1.0, 1), "once must be a bool"),
    ],
)
def test_term_range_rejects_bad_values(args, message):
    with pytest.raises(ValueError, match=message):
        TermRange(*args)


def test_spec_normalises_bounds_and_names_the_term_of_a_bad_one():
    spec = RewardSpec(
        ("a", "b", "c"), {"a": 1, "b": 1}, {"c": 1}, bounds={"c": (-1, 0), "a": (0, 2, True)}
    )
    assert spec.bounds == {"a": TermRange(0.0, 2.0, once=True), "c": TermRange(-1.0, 0.0)}
    assert list(spec.bounds) == ["a", "c"]  # terms order
    assert RewardSpec(("a",), {"a": 1}, {}).bounds == {}
    assert spec.with_w_c(0.5).bounds == spec.bounds
    assert spec.with_base_terms(["c"]).bounds == spec.bounds
    assert "bounds" not in repr(spec)  # the repr stays as documented
    for bounds, message in [
        ({"a": (2.0, 1.0)}, "bounds of term 'a': needs finite low <= high, got low=2.0, high=1.0"),
        ({"a": 3.0}, "bounds of term 'a' must be a TermRange, \\(low, high\\)"),
        ({"a": (0.0, 1.0, False, 4)}, "bounds of term 'a' must be"),
        ({"z": (0.0, 1.0)}, "bounds for unknown terms \\['z'\\]"),
    ]:
        with pytest.raises(ValueError, match=message):
            RewardSpec(("a",), {"a": 1}, {}, bounds=bounds)


def test_value_range_by_hand():
    dmc = dmc_reward_spec()
    assert dmc.value_range(dmc.base_weights(), 0.999) == pytest.approx((0.0, 1000.0))
    assert dmc.value_range(dmc.weights(), 0.999) == pytest.approx((-1000.0, 1000.0))
    assert dmc.value_range(dmc.weights(0.5), 0.99) == pytest.approx((-50.0, 100.0))
    robot = robot_rewards.spec()
    # goal 100 once + 0.25 progress in [-1, 1] over 1 / (1 - 0.99) = 100 steps
    assert robot.value_range(robot.base_weights(), 0.99) == pytest.approx((-25.0, 125.0))
    gpv = robot_rewards.spec(0.5, "gpv")  # velocity enters r_b at weight w_c = 0.5
    assert gpv.value_range(gpv.base_weights(), 0.99) == pytest.approx((-75.0, 175.0))
    assert robot.value_range(robot.base_weights(), 0.0) == pytest.approx((-0.25, 100.25))
    pusht = pusht_rewards.spec()
    assert pusht.value_range(pusht.base_weights(), 0.99) == pytest.approx((0.0, 200.0))
    highway = highway_rewards.highway_spec()
    # the terminal penalties count once, progress per step
    assert highway.value_range(highway.base_weights(), 0.9) == pytest.approx((-2.0, 10.0))
    # a negative weight flips a term's range
    assert dmc.value_range(np.array([-2.0, 0.0]), 0.5) == pytest.approx((-4.0, 0.0))


def test_value_range_rejects_bad_input():
    spec = RewardSpec(("a", "b", "c"), {"a": 1.0, "b": 1.0}, {"c": 1.0}, bounds={"a": (0, 1)})
    assert spec.value_range(np.array([2.0, 0.0, 0.0]), 0.5) == (
        0.0,
        4.0,
    )  # zero weight: no bounds needed
    with pytest.raises(
        ValueError,
        match=r"term\(s\) \['b', 'c'\] declare no bounds: pass bounds= to RewardSpec / "
        "DecomposedReward",
    ):
        spec.value_range(np.ones(3), 0.9)
    for gamma in (1.0, -0.1, math.nan):
        with pytest.raises(ValueError, match="gamma must lie in \\[0, 1\\)"):
            spec.value_range(spec.base_weights(), gamma)
    with pytest.raises(ValueError, match="shape \\(3,\\)"):
        spec.value_range(np.ones(2), 0.9)


@pytest.mark.parametrize(
    "spec",
    [
        dmc_reward_spec(0.5),
        robot_rewards.spec(0.5, "gpa"),
        pusht_rewards.spec(),
        highway_rewards.racetrack_spec(2.0),
        RewardSpec(("a",), {"a": 1.0}, {}),
    ],
    ids=["dmc", "robot-gpa", "pusht", "racetrack", "no-bounds"],
)
def test_json_round_trip(spec):
    record = json.loads(json.dumps(spec.to_json()))
    assert record == spec.to_json()
    assert RewardSpec.from_json(record) == spec


def test_json_record_format_and_old_records():
    record = robot_rewards.spec(0.5, "gpv").to_json()
    assert list(record) == [
        "terms", "base", "constraint", "w_c", "report_w_c", "base_constraints", "family", "bounds",
    ]  # fmt: skip
    assert record["base_constraints"] == ["velocity"] and record["family"] == "robot"
    assert record["bounds"]["goal"] == {"low": 0.0, "high": 100.0, "once": True}
    # a config.json written before family and bounds were recorded
    old = {k: record[k] for k in ("terms", "base", "constraint", "w_c", "report_w_c")}
    spec = RewardSpec.from_json(old)
    assert spec.family is None and spec.bounds == {} and spec.base_constraints == ()
    bad = {**record, "bounds": {"goal": {"low": 1.0, "high": 0.0, "once": True}}}
    with pytest.raises(ValueError, match="bounds of term 'goal'"):
        RewardSpec.from_json(bad)


def test_decomposed_reward_and_action_penalty_carry_bounds():
    spec = RewardSpec(("x",), {"x": 1.0}, {}, bounds={"x": (-2.0, 2.0)})
    env = rc_envs.DecomposedReward(gym.make("Pendulum-v1"), lambda *a: {"x": 0.0}, spec)
    assert rc_envs.reward_spec_of(env).bounds == {"x": TermRange(-2.0, 2.0)}
    plain = rc_envs.ActionPenalty(gym.make("Pendulum-v1"))
    assert plain.reward_spec.bounds == {"action": TermRange(-1.0, 0.0)}
    pendulum = rc_envs.ActionPenalty(gym.make("Pendulum-v1"), task_bounds=(-16.3, 0.0))
    assert pendulum.reward_spec.bounds["task"] == TermRange(-16.3, 0.0)
    assert pendulum.reward_spec.value_range(np.array([1.0, 1.0]), 0.9) == pytest.approx(
        (-173.0, 0.0)
    )
