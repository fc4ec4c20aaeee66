"""Terminal states stop the bootstrap, time limits do not: in both agents' TD targets and in what the
session stores (Gymnasium's ``terminated`` / ``truncated`` semantics)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

from rc_agents import rc_sac, rc_td3
from rc_agents.session import Session
from rc_envs import RewardSpec

ALGOS = {"td3": rc_td3, "sac": rc_sac}
OBS, ACT, B = 3, 2, 32


class EndsTwoWays(gym.Env):
    """obs = [t, kind]: an episode of kind 1 terminates at t = 3, one of kind 0 never terminates and
    is truncated by the 5-step time limit of its registration; the kind is drawn at reset."""

    def __init__(self):
        self.reward_spec = RewardSpec(
            terms=("task", "action"), base={"task": 1.0}, constraint={"action": 1.0}
        )
        self.observation_space = gym.spaces.Box(0.0, 10.0, (2,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t, self.kind = 0, int(self.np_random.integers(2))
        return np.array([0.0, self.kind], np.float32), {}

    def step(self, action):
        self.t += 1
        terms = {"task": 1.0, "action": -abs(float(np.asarray(action).reshape(-1)[0]))}
        reward = float(self.reward_spec.term_vector(terms) @ self.reward_spec.weights())
        obs = np.array([self.t, self.kind], np.float32)
        return obs, reward, self.kind == 1 and self.t == 3, False, {"reward_terms": terms}


if "EndsTwoWays-v0" not in gym.registry:
    gym.register("EndsTwoWays-v0", entry_point=EndsTwoWays, max_episode_steps=5)
ENDS_TWO_WAYS = "tests.agents.test_bootstrap:EndsTwoWays-v0"


def make_agent(algo: str):
    low, high = -np.ones(ACT, np.float32), np.ones(ACT, np.float32)
    if algo == "td3":
        return rc_td3.RCTD3(OBS, ACT, low, high, rc_td3.Args(gamma=0.9, hidden=(16, 16)))
    return rc_sac.RCSAC(OBS, ACT, low, high, rc_sac.Args(gamma=0.9, hidden=(16, 16)))


def td_target(agent, reward, terminated, next_obs):
    """The scalar critic's target of ``reward`` (one head, value weight 1)."""
    one = torch.ones(1)
    if isinstance(agent, rc_sac.RCSAC):
        alpha = agent.log_alpha.detach().exp()
        return agent.td_target(reward[:, None], terminated, next_obs, alpha, one)
    return agent.td_target(reward[:, None], terminated, next_obs, one)


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_td_target_is_the_reward_alone_after_a_terminal_state(algo):
    """y = r exactly where terminated = 1; elsewhere the target bootstraps (y != r)."""
    torch.manual_seed(0)
    agent = make_agent(algo)
    reward = torch.randn(B)
    next_obs = torch.randn(B, OBS)
    terminated = (torch.arange(B) % 2 == 0).float()
    y = td_target(agent, reward, terminated, next_obs)
    assert y.shape == (B, 1)
    done = terminated.bool()
    assert torch.equal(y[done, 0], reward[done])
    assert (y[~done, 0] - reward[~done]).abs().min() > 1e-4  # gamma * Q_next is not zero
    # and through update(): an all-terminal batch gives targets equal to the rewards
    seen = []
    original = agent.td_target
    agent.td_target = lambda *a: seen.append(original(*a)) or seen[-1]
    batch = {
        "obs": torch.randn(B, OBS),
        "actions": torch.rand(B, ACT) * 2 - 1,
        "terms": torch.randn(B, 2),
        "terminated": torch.ones(B),
        "next_obs": next_obs,
    }
    weights = torch.tensor([1.0, 0.5])
    agent.update(batch, weights)
    assert torch.equal(seen[0][:, 0], batch["terms"] @ weights)


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_session_stores_terminated_not_truncated(algo, tmp_path, monkeypatch):
    """A short run of each agent on EndsTwoWays: the buffer flags a true terminal transition
    ``terminated`` and a time-limit truncation not (so the agent bootstraps through it)."""
    module = ALGOS[algo]
    sessions = []
    finish = Session.finish

    def keep(self, agent):
        sessions.append(self)
        return finish(self, agent)

    monkeypatch.setattr(Session, "finish", keep)
    args = module.Args(
        env_id=ENDS_TWO_WAYS, total_timesteps=200, steps_per_iter=100, learning_starts=100,
        batch_size=16, hidden=(16, 16), curriculum="off", eval_every=0, checkpoint_every=0,
        runs_dir=str(tmp_path), run_name="ends", progress=False, seed=0,
    )  # fmt: skip
    module.main(args)
    buffer = sessions[0].buffer
    rows = np.flatnonzero(buffer.valid[: buffer.rows])
    next_obs = buffer.obs[(rows + 1) % buffer.capacity]
    terminal = (next_obs[:, 1] == 1) & (next_obs[:, 0] == 3)
    truncation = (next_obs[:, 1] == 0) & (next_obs[:, 0] == 5)
    assert terminal.sum() >= 5 and truncation.sum() >= 5  # both endings occurred
    np.testing.assert_array_equal(buffer.terminated[rows], terminal)
    assert not buffer.terminated[rows[truncation]].any()
