"""Stable-Baselines3 trains on the highway family unchanged (a tiny TD3 smoke run)."""

import gymnasium as gym
import numpy as np
import pytest

import rc_envs  # noqa: F401  (registers the IDs)

pytest.importorskip("highway_env")
sb3 = pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")


@pytest.fixture(autouse=True)
def one_torch_thread():
    # Two busy cores: several torch threads per process only contend (5-10x slower updates).
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def test_td3_trains_a_few_steps():
    """SB3's TD3 as is: 100 gradient steps after its 100-step warm-up move the actor, and its
    buffer holds the env's rewards, finite."""
    env = gym.make("rc_envs/highway-v0", time_limit=50)
    model = sb3.TD3(
        "MlpPolicy",
        env,
        learning_starts=100,
        batch_size=32,
        policy_kwargs={"net_arch": [32, 32]},
        seed=0,
        device="cpu",
    )
    before = [p.detach().clone() for p in model.actor.parameters()]
    model.learn(200)
    assert model.num_timesteps == 200 and model._n_updates == 100
    assert not all(map(torch.equal, before, model.actor.parameters()))
    rewards = model.replay_buffer.rewards[:200, 0]
    assert np.isfinite(rewards).all() and rewards.std() > 0
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (2,) and np.isfinite(action).all()
