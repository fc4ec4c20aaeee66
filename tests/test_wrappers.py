"""DecomposedReward and ActionPenalty on a classic-control env and a Gymnasium MuJoCo v5 env."""

import gymnasium as gym
import numpy as np
import pytest

import rc_envs
from rc_envs import ActionPenalty, DecomposedReward, RewardSpec


@pytest.mark.parametrize("env_id", ["Pendulum-v1", "HalfCheetah-v5"])
def test_action_penalty_splits_reward_exactly(env_id):
    env = ActionPenalty(gym.make(env_id), w_c=0.5)
    spec = rc_envs.reward_spec_of(env)
    assert spec.terms == ("task", "action") and spec.w_c == 0.5
    scale = np.maximum(np.abs(env.action_space.low), np.abs(env.action_space.high))
    reference = gym.make(env_id)
    env.reset(seed=3)
    reference.reset(seed=3)
    env.action_space.seed(3)
    for _ in range(50):
        action = env.action_space.sample()
        _, r, terminated, truncated, info = env.step(action)
        _, own_reward, *_ = reference.step(action)
        terms = info["reward_terms"]
        assert all(type(v) is float for v in terms.values())
        assert terms["task"] == float(own_reward)
        assert terms["action"] == pytest.approx(-np.mean(np.abs(action / scale)), rel=1e-6)
        assert -1.0 <= terms["action"] <= 0.0
        assert r == spec.term_vector(terms) @ spec.weights(0.5)
        if terminated or truncated:
            break


def test_decomposed_reward_with_custom_terms_and_clipping():
    spec = RewardSpec(("own", "height"), base={"own": 1.0}, constraint={"height": 2.0}, w_c=0.25)
    seen_actions = []

    def terms_fn(obs, action, reward, next_obs, info):
        seen_actions.append(action)
        return {"own": reward, "height": next_obs[0]}

    env = DecomposedReward(gym.make("MountainCarContinuous-v0"), terms_fn, spec)
    obs, _ = env.reset(seed=0)
    next_obs, r, *_, info = env.step(np.array([5.0], dtype=np.float32))
    np.testing.assert_array_equal(seen_actions[-1], [1.0])  # clipped to the Box
    assert info["reward_terms"]["height"] == float(next_obs[0])
    assert r == spec.term_vector(info["reward_terms"]) @ spec.weights()
    assert rc_envs.reward_spec_of(env) is spec


@pytest.mark.parametrize("bad", [np.array([np.nan]), np.array([np.inf]), np.zeros(2)])
def test_wrapper_rejects_bad_actions(bad):
    env = ActionPenalty(gym.make("Pendulum-v1"))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must"):
        env.step(bad)


def test_action_penalty_needs_a_bounded_box():
    with pytest.raises(ValueError, match="bounded Box"):
        ActionPenalty(gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match="-2"):
        ActionPenalty(gym.make("Pendulum-v1"), w_c=-2.0)


def test_reward_spec_of_rejects_plain_envs():
    with pytest.raises(TypeError, match="no RewardSpec"):
        rc_envs.reward_spec_of(gym.make("Pendulum-v1"))


def test_family_reaches_the_agents_through_the_spec():
    from rc_agents.envs import reward_family

    assert rc_envs.reward_spec_of(ActionPenalty(gym.make("Pendulum-v1"))).family is None
    env = ActionPenalty(gym.make("Pendulum-v1"), family="robot")
    assert rc_envs.reward_spec_of(env).family == "robot"
    assert reward_family(env) == "robot"
    assert reward_family(ActionPenalty(gym.make("Pendulum-v1"))) is None
    assert reward_family(gym.make("Pendulum-v1")) is None  # no RewardSpec at all
    assert reward_family(gym.make("rc_envs/finger-spin-v0")) == "dmc"
    assert reward_family(gym.make("rc_envs/MobileRobot-v0")) == "robot"
