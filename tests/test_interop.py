"""rc_envs.interop: the reward terms as MO-Gymnasium vector rewards and Safety-Gymnasium costs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rc_envs
from rc_envs import ActionPenalty, ConstraintCost, RewardSpec, VectorReward
from rc_envs.interop import reward_space_of

CARTPOLE = "rc_envs/cartpole-swingup-v0"


def rollout(env: gym.Env, twin: gym.Env, steps: int, seed: int = 0):
    """Step ``env`` and an identically seeded unwrapped ``twin`` with the same random actions;
    yields (wrapped step, twin step)."""
    env.reset(seed=seed)
    twin.reset(seed=seed)
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    for _ in range(steps):
        action = rng.uniform(low, high).astype(env.action_space.dtype)
        yield env.step(action), twin.step(action)


@pytest.mark.parametrize(
    "env_id, kwargs",
    [(CARTPOLE, {"w_c": 0.5}), ("rc_envs/MobileRobot-v0", {"time_limit": 20})],
)
def test_vector_reward_is_the_term_vector(env_id, kwargs):
    env = VectorReward(gym.make(env_id, **kwargs))
    exact = VectorReward(gym.make(env_id, **kwargs), dtype=np.float64)
    spec = rc_envs.reward_spec_of(env)
    assert env.reward_space.shape == (spec.n_terms,) and env.reward_dim == spec.n_terms
    assert env.reward_space.dtype == np.float32
    # MO-Gymnasium's wrappers read the space from the unwrapped env.
    assert env.unwrapped.reward_space == env.reward_space
    assert env.unwrapped.reward_dim == spec.n_terms
    twin = gym.make(env_id, **kwargs)
    for ((_, vec, *_, info), (_, r, *_)), ((_, vec64, *_), _) in zip(
        rollout(env, twin, 20), rollout(exact, gym.make(env_id, **kwargs), 20), strict=True
    ):
        terms = spec.term_vector(info["reward_terms"])
        assert vec.dtype == np.float32 and vec.shape == (spec.n_terms,)
        np.testing.assert_array_equal(vec, terms.astype(np.float32))
        assert env.reward_space.contains(vec)
        # float64 keeps the terms exactly: the same dot product as the env's own reward.
        assert vec64.dtype == np.float64
        assert vec64 @ spec.weights() == r
        assert float(vec @ spec.weights()) == pytest.approx(r, rel=1e-6, abs=1e-6)


def test_vector_reward_space_bounds():
    dmc = VectorReward(gym.make(CARTPOLE)).reward_space
    np.testing.assert_array_equal(dmc.low, [0.0, -1.0])
    np.testing.assert_array_equal(dmc.high, [1.0, 0.0])
    # A once-term's entry is its range on any step: 0 on all but one.
    robot = VectorReward(gym.make("rc_envs/MobileRobot-v0")).reward_space
    np.testing.assert_array_equal(robot.low, [0.0, -1.0, -1.0, -1.0, -1.0])
    np.testing.assert_array_equal(robot.high, [100.0, 1.0, 1.0, 1.0, 1.0])
    spec = RewardSpec(("a", "b"), {"a": 1.0}, {"b": 1.0}, bounds={"a": (2.0, 5.0, True)})
    space = reward_space_of(spec)
    np.testing.assert_array_equal(space.low, [0.0, -np.inf])
    np.testing.assert_array_equal(space.high, [5.0, np.inf])
    # ActionPenalty declares its action term only: the env's own reward is unbounded unless given;
    # bounds= overrides the spec's.
    pendulum = ActionPenalty(gym.make("Pendulum-v1"))
    np.testing.assert_array_equal(VectorReward(pendulum).reward_space.low, [-np.inf, -1.0])
    space = reward_space_of(pendulum.reward_spec, bounds={"task": (-17.0, 0.0), "action": (-2, 0)})
    np.testing.assert_array_equal(space.low, [-17.0, -2.0])
    np.testing.assert_array_equal(space.high, [0.0, 0.0])
    with pytest.raises(ValueError, match="unknown terms"):
        reward_space_of(rc_envs.reward_spec_of(pendulum), bounds={"speed": (0.0, 1.0)})


def test_vector_reward_refuses_a_conflicting_reward_space():
    env = gym.make(CARTPOLE)
    VectorReward(env)
    VectorReward(env)  # the same space again is fine
    with pytest.raises(ValueError, match="different reward_space"):
        VectorReward(env, dtype=np.float64)


def test_vector_reward_with_mo_gymnasium():
    mo_gym = pytest.importorskip("mo_gymnasium")
    spec = rc_envs.reward_spec_of(gym.make(CARTPOLE))
    env = mo_gym.wrappers.LinearReward(
        VectorReward(gym.make(CARTPOLE), dtype=np.float64), weight=spec.weights()
    )
    for (_, r, *_), (_, r_env, *_) in rollout(env, gym.make(CARTPOLE), 10):
        assert r == r_env
    vec = mo_gym.wrappers.vector.MOSyncVectorEnv([lambda: VectorReward(gym.make(CARTPOLE))] * 2)
    vec.reset(seed=0)
    _, rewards, *_, infos = vec.step(vec.action_space.sample())
    np.testing.assert_array_equal(
        rewards, spec.term_matrix(infos["reward_terms"]).astype(np.float32)
    )


@pytest.mark.parametrize("w_c", [0.0, 1.0, 2.5])
def test_cost_is_the_negated_constraint_reward(w_c):
    env = ConstraintCost(gym.make(CARTPOLE, w_c=w_c))
    spec = rc_envs.reward_spec_of(env)
    for (_, reward, *_, info), (_, r, *_) in rollout(env, gym.make(CARTPOLE, w_c=w_c), 30):
        terms = spec.term_vector(info["reward_terms"])
        assert info["cost"] == -(terms @ spec.constraint_weights())
        assert info["cost"] >= 0.0  # DMC's action penalty is never positive
        assert reward == terms @ spec.base_weights()  # the task reward alone
        # The env's reward is the task reward minus w_c times the cost.
        assert reward - w_c * info["cost"] == pytest.approx(r, abs=1e-12)


def test_cost_ignores_the_base_constraints_of_a_curriculum():
    env = ConstraintCost(gym.make("rc_envs/MobileRobot-v0", time_limit=20, base_terms="gpv"))
    spec = rc_envs.reward_spec_of(env)
    assert spec.base_constraints == ("velocity",)
    for (_, reward, *_, info), _ in rollout(
        env, gym.make("rc_envs/MobileRobot-v0", time_limit=20), 10
    ):
        terms = spec.term_vector(info["reward_terms"])
        assert reward == terms @ spec.weights(0.0)  # goal + 0.25 progress, no velocity
        assert info["cost"] == -(terms @ spec.constraint_weights())


def test_wrappers_work_through_gym_make_wrappers_and_sync_vector_env():
    # Gymnasium wrappers outside and inside: the spec is found through any of them.
    inner = gym.wrappers.ClipAction(gym.make(CARTPOLE, max_episode_steps=5))
    env = gym.wrappers.RecordEpisodeStatistics(ConstraintCost(inner))
    env.reset(seed=1)
    for _ in range(5):
        *_, terminated, truncated, info = env.step(env.action_space.sample())
    assert truncated and not terminated and "episode" in info and info["cost"] >= 0.0
    vector = VectorReward(gym.wrappers.TimeAwareObservation(gym.make(CARTPOLE)))
    vector.reset(seed=1)
    assert vector.step(vector.action_space.sample())[1].shape == (2,)

    envs = gym.vector.SyncVectorEnv([lambda: ConstraintCost(gym.make(CARTPOLE))] * 3)
    envs.reset(seed=2)
    spec = rc_envs.reward_spec_of(envs.envs[0])
    _, rewards, _, _, infos = envs.step(envs.action_space.sample())
    terms = spec.term_matrix(infos["reward_terms"])
    np.testing.assert_array_equal(infos["cost"], -(terms @ spec.constraint_weights()))
    assert (infos["cost"] >= 0.0).all()
    np.testing.assert_allclose(rewards, terms @ spec.base_weights(), rtol=0, atol=1e-12)


@pytest.mark.parametrize("wrapper", [VectorReward, ConstraintCost])
def test_an_env_without_reward_spec_is_a_type_error(wrapper):
    with pytest.raises(TypeError, match="no RewardSpec"):
        wrapper(gym.make("Pendulum-v1"))
    with pytest.raises(TypeError, match="no RewardSpec"):
        wrapper("rc_envs/cartpole-swingup-v0")


def test_a_custom_spec_without_bounds_has_unbounded_terms():
    spec = RewardSpec(terms=("a", "b"), base={"a": 1.0}, constraint={"b": 2.0})
    space = reward_space_of(spec)
    assert space.shape == (2,) and not space.is_bounded()
