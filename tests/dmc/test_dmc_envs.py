"""The 15 action-penalised DM Control tasks: API conformance, fidelity to dm_control and Shimmy."""

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
import shimmy  # noqa: F401  (registers Shimmy's dm_control/ IDs, the reference)
from dm_control import suite
from dm_control.rl.control import PhysicsError
from gymnasium.utils.env_checker import check_env

import rc_envs
from rc_envs.dmc import DMC_IDS, DMControlEnv, register_dmc_envs
from rc_envs.terms import action_l1_penalty

# Gymnasium warns about unbounded Box observations, which dm_control's observations are.
EXPECTED_WARNINGS = ("minimum value is -infinity", "maximum value is infinity")
FIDELITY_TASKS = ["cheetah-run", "walker-walk", "finger-spin", "cartpole-swingup", "fish-swim"]


def random_actions(env_id: str, n: int, seed: int) -> np.ndarray:
    space = gym.make(env_id).action_space
    # Overshoot the box so the clipping path is exercised too.
    return np.random.default_rng(seed).uniform(-1.3, 1.3, (n, *space.shape))


def test_all_fifteen_ids_registered_and_registration_idempotent():
    assert len(DMC_IDS) == 15
    assert all(env_id in gym.registry for env_id in DMC_IDS)
    register_dmc_envs()  # a second registration is a no-op, not an error or a warning
    assert all(env_id in gym.registry for env_id in DMC_IDS)


@pytest.mark.parametrize("env_id", DMC_IDS)
def test_check_env(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    unexpected = [
        str(w.message)
        for w in caught
        if not any(text in str(w.message) for text in EXPECTED_WARNINGS)
        and "settotalmass" not in str(w.message)
    ]
    assert unexpected == []
    spec = env.unwrapped.reward_spec
    assert spec.terms == ("task", "action")
    assert spec.base == {"task": 1.0} and spec.constraint == {"action": 1.0}
    assert spec.w_c == 1.0 and spec.report_w_c == 1.0 and spec.family == "dmc"
    assert env.unwrapped.metadata["reward_family"] == "dmc"  # deprecated, kept for one release
    assert env.spec.max_episode_steps == gym.spec(env_id).max_episode_steps == 1000
    assert env.unwrapped.time_limit == 1000


FIDELITY_CASES = [(env_id.split("/")[1][:-3], 0) for env_id in DMC_IDS] + [
    (name, 7) for name in FIDELITY_TASKS
]


@pytest.mark.parametrize(("name", "seed"), FIDELITY_CASES)
def test_task_term_matches_raw_dm_control_and_shimmy(name, seed):
    domain, task = name.split("-")
    w_c = 0.3
    env = gym.make(f"rc_envs/{name}-v0", w_c=w_c)
    raw = suite.load(domain, task, task_kwargs={"random": seed})
    shimmy_env = gym.make(f"dm_control/{name}-v0")
    obs, _ = env.reset(seed=seed)
    raw_step = raw.reset()
    shimmy_obs, _ = shimmy_env.reset(seed=seed)
    keys = [key for key, _, _ in env.unwrapped.observation_keys]
    np.testing.assert_array_equal(obs, flatten(raw_step.observation, keys))
    spec = env.unwrapped.reward_spec
    for action in random_actions(env.spec.id, 150, seed):
        obs, r, terminated, truncated, info = env.step(action)
        clipped = np.clip(action, -1.0, 1.0)
        raw_step = raw.step(clipped)
        shimmy_obs, shimmy_r, *_ = shimmy_env.step(clipped)
        terms = info["reward_terms"]
        assert terms["task"] == raw_step.reward == shimmy_r
        assert terms["action"] == action_l1_penalty(clipped)
        assert terms["action"] == pytest.approx(-np.abs(clipped).sum() / clipped.size, abs=1e-15)
        assert r == spec.term_vector(terms) @ spec.weights(w_c)
        np.testing.assert_array_equal(obs, flatten(raw_step.observation, keys))
        for key, start, stop in env.unwrapped.observation_keys:
            np.testing.assert_array_equal(
                obs[start:stop], np.ravel(shimmy_obs[key]).astype(np.float32)
            )
        assert not terminated and not truncated


def test_diverged_physics_raises_like_dm_control():
    env = gym.make("rc_envs/walker-walk-v0")
    env.reset(seed=0)
    raw = suite.load("walker", "walk", task_kwargs={"random": 0})
    raw.reset()
    for physics in (env.unwrapped._physics, raw.physics):
        physics.data.qvel[:] = 1e12  # MuJoCo flags a bad qacc/qvel and resets the state
    with pytest.raises(PhysicsError, match="Warning"):
        env.step(np.zeros(6))
    with pytest.raises(PhysicsError, match="Warning"):
        raw.step(np.zeros(6))


def flatten(observation: dict, keys: list[str]) -> np.ndarray:
    return np.concatenate([np.ravel(observation[key]) for key in keys]).astype(np.float32)


def rollout(env_id: str, seed: int, actions: np.ndarray):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for action in actions:
        obs, r, *_ = env.step(action)
        observations.append(obs)
        rewards.append(r)
    return np.array(observations), np.array(rewards)


@pytest.mark.parametrize("env_id", ["rc_envs/walker-run-v0", "rc_envs/ball_in_cup-catch-v0"])
def test_same_seed_same_actions_is_bit_identical(env_id):
    actions = random_actions(env_id, 100, seed=1)
    first = rollout(env_id, 5, actions)
    second = rollout(env_id, 5, actions)
    np.testing.assert_array_equal(first[0], second[0])
    np.testing.assert_array_equal(first[1], second[1])
    other = rollout(env_id, 6, actions)
    assert not np.array_equal(first[0][0], other[0][0])


def test_unseeded_resets_continue_one_stream():
    env = gym.make("rc_envs/reacher-easy-v0")
    env.reset(seed=2)
    starts = [env.reset()[0] for _ in range(3)]
    assert not np.array_equal(starts[0], starts[1])
    env.reset(seed=2)
    again = [env.reset()[0] for _ in range(3)]
    np.testing.assert_array_equal(np.array(starts), np.array(again))


def test_truncates_at_step_1000_without_termination():
    env = gym.make("rc_envs/cartpole-balance-v0")
    assert env.spec.max_episode_steps == 1000
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for step in range(1, 1001):
        _, _, terminated, truncated, _ = env.step(zero)
        assert not terminated
        assert truncated == (step == 1000)
    # The env's own limit, without the TimeLimit wrapper, ends the episode at the same step.
    core = env.unwrapped
    core.reset(seed=0)
    ends = [core.step(zero)[3] for _ in range(1000)]
    assert ends.index(True) == 999


def test_max_episode_steps_may_shorten_but_not_lengthen_episodes():
    env = gym.make("rc_envs/finger-spin-v0", max_episode_steps=5)
    assert env.spec.max_episode_steps == 5
    env.reset(seed=0)
    assert [env.step(np.zeros(2))[3] for _ in range(5)] == [False] * 4 + [True]
    # No TimeLimit asked for: the env's own limit is still the spec's.
    assert gym.make("rc_envs/finger-spin-v0", max_episode_steps=-1).spec.max_episode_steps == 1000
    assert gym.make(env.spec).spec.max_episode_steps == 5  # re-made from its spec
    with pytest.raises(ValueError, match="max_episode_steps=1001 cannot lengthen"):
        gym.make("rc_envs/finger-spin-v0", max_episode_steps=1001)
    with pytest.raises(ValueError, match="cannot lengthen"):
        gym.make_vec("rc_envs/finger-spin-v0", num_envs=2, max_episode_steps=2000)


def test_sync_vector_env_carries_terms_as_arrays():
    envs = gym.make_vec("rc_envs/finger-spin-v0", num_envs=2, vectorization_mode="sync", w_c=0.5)
    envs.reset(seed=[0, 1])
    obs, rewards, *_, infos = envs.step(envs.action_space.sample())
    spec = envs.envs[0].unwrapped.reward_spec
    matrix = spec.term_matrix(infos["reward_terms"])
    assert obs.shape == (2, 9) and matrix.shape == (2, 2)
    assert infos["reward_terms"]["task"].dtype == np.float64
    np.testing.assert_array_equal(rewards, matrix @ spec.weights())


def test_record_episode_statistics_and_render():
    env = gym.wrappers.RecordEpisodeStatistics(
        gym.make("rc_envs/pendulum-swingup-v0", render_mode="rgb_array", width=64, height=48)
    )
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.any()
    total, done = 0.0, False
    while not done:
        _, r, terminated, truncated, info = env.step(env.action_space.sample())
        total += r
        done = terminated or truncated
    assert info["episode"]["l"] == 1000
    assert info["episode"]["r"] == pytest.approx(total)


def test_close_frees_the_physics_and_is_idempotent():
    env = gym.make("rc_envs/pendulum-swingup-v0", render_mode="rgb_array", width=32, height=24)
    env.reset(seed=0)
    env.render()
    physics = env.unwrapped._physics
    assert physics._contexts is not None  # the renderer's GL and MuJoCo contexts
    env.close()
    assert physics._contexts is None and not hasattr(physics, "_data")
    env.close()  # closing twice is fine
    for call in (env.render, lambda: env.step(np.zeros(1)), lambda: env.reset(seed=0)):
        with pytest.raises(RuntimeError, match="closed"):
            call()
    never_rendered = gym.make("rc_envs/pendulum-swingup-v0")
    never_rendered.close()
    never_rendered.close()


def test_env_pickles_and_keeps_its_state():
    env = gym.make("rc_envs/cheetah-run-v0").unwrapped
    env.reset(seed=4)
    copy = pickle.loads(pickle.dumps(env))
    action = np.full(6, 0.5)
    np.testing.assert_array_equal(env.step(action)[0], copy.step(action)[0])


@pytest.mark.parametrize(
    ("action", "error"),
    [
        (np.array([np.nan, 0.0]), "finite"),
        (np.array([np.inf, 0.0]), "finite"),
        (np.array([-np.inf, 0.0]), "finite"),
        (np.zeros(3), "shape"),
        (np.zeros((1, 2)), "shape"),
    ],
)
def test_bad_actions_raise_value_error(action, error):
    env = gym.make("rc_envs/finger-spin-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=error):
        env.step(action)


@pytest.mark.parametrize("w_c", [-0.5, float("nan"), float("inf"), "heavy"])
def test_bad_w_c_raises_value_error_naming_it(w_c):
    with pytest.raises(ValueError, match="w_c"):
        gym.make("rc_envs/finger-spin-v0", w_c=w_c)


def test_unknown_kwargs_and_render_modes_fail_loudly():
    with pytest.raises(TypeError, match="colour"):
        gym.make("rc_envs/finger-spin-v0", colour="red")
    with pytest.raises(ValueError, match="human"):
        DMControlEnv("finger", "spin", render_mode="human")
    with pytest.raises(ValueError, match="finger-fly"):
        DMControlEnv("finger", "fly")


def test_w_c_scales_only_the_constraint():
    for w_c in (0.0, 0.5, 2.0):
        env = gym.make("rc_envs/walker-stand-v0", w_c=w_c)
        env.reset(seed=0)
        _, r, *_, info = env.step(np.full(6, 0.4))
        terms = info["reward_terms"]
        assert r == pytest.approx(terms["task"] + w_c * terms["action"], abs=1e-12)
        assert terms["action"] == pytest.approx(-0.4)


def test_stable_baselines3_td3_trains_unchanged():
    """SB3's TD3 on an rc_envs ID as is: it stores the full reward r = task + w_c action (negative
    where the action cost outweighs the task, which alone is >= 0) and takes its gradient steps."""
    import torch
    from stable_baselines3 import TD3

    env = gym.make("rc_envs/cartpole-swingup-v0", w_c=0.5)
    small = {"batch_size": 64, "policy_kwargs": {"net_arch": [64, 64]}}
    model = TD3("MlpPolicy", env, learning_starts=500, seed=0, verbose=0, **small)
    before = [p.detach().clone() for p in model.actor.parameters()]
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # several threads only contend on a busy CPU
    try:
        model.learn(1000)
    finally:
        torch.set_num_threads(threads)
    assert model.num_timesteps == 1000 and model._n_updates == 500
    assert not all(map(torch.equal, before, model.actor.parameters()))
    rewards = model.replay_buffer.rewards[:1000, 0]
    assert rewards.min() < 0 and rewards.min() >= -0.5 - 1e-6 and rewards.max() <= 1.0
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert env.action_space.contains(action)


def test_reward_spec_is_reachable_through_wrappers():
    env = gym.wrappers.RecordEpisodeStatistics(gym.make("rc_envs/fish-upright-v0", w_c=0.2))
    assert rc_envs.reward_spec_of(env).w_c == 0.2
