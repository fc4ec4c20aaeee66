"""``--resume`` refuses an env that is not deterministic given its reset seed: replaying the current
episode must reproduce the checkpoint's observation bit for bit."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from rc_agents import rc_td3
from rc_agents.session import Session
from tests.agents.toy_envs import ReachGoal


class UnseededReachGoal(ReachGoal):
    """ReachGoal whose observations carry noise from a generator the reset seed does not seed."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._entropy = np.random.default_rng()  # fresh OS entropy in every instance
        self.observation_space = gym.spaces.Box(-3.0, 3.0, (2,), np.float32)

    def _obs(self):
        return super()._obs() + self._entropy.normal(0, 1e-3, 2).astype(np.float32)


if "UnseededReachGoal-v0" not in gym.registry:
    gym.register("UnseededReachGoal-v0", entry_point=UnseededReachGoal)
UNSEEDED = "tests.agents.test_resume_guard:UnseededReachGoal-v0"


class Crash(Exception):
    pass


def test_resume_refuses_a_non_deterministic_env(tmp_path, monkeypatch):
    args = rc_td3.Args(
        env_id=UNSEEDED, total_timesteps=500, steps_per_iter=100, learning_starts=100,
        batch_size=16, hidden=(16, 16), curriculum="off", eval_every=0, checkpoint_every=1,
        runs_dir=str(tmp_path), run_name="noisy", progress=False, seed=0,
    )  # fmt: skip
    original = Session.end_iteration

    def crashing(self, agent, metrics):
        original(self, agent, metrics)
        if self.iteration == 2:
            raise Crash

    monkeypatch.setattr(Session, "end_iteration", crashing)
    with pytest.raises(Crash):
        rc_td3.main(args)
    monkeypatch.setattr(Session, "end_iteration", original)
    with pytest.raises(RuntimeError, match="not deterministic and cannot be resumed exactly"):
        rc_td3.main(rc_td3.Args(resume=str(tmp_path / "noisy")))
    assert not (tmp_path / "noisy" / "summary.json").exists()
