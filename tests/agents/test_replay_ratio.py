"""Replay ratio 1: one gradient step per env step collected, from the iteration that reaches
``learning_starts`` on (Algorithm 1), counted in a short run of each agent."""

from __future__ import annotations

import pytest

from rc_agents import rc_sac, rc_td3
from rc_agents.runlog import read_metrics
from tests.agents.toy_envs import REACH

ALGOS = {"td3": rc_td3, "sac": rc_sac}


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_one_gradient_step_per_env_step(algo, tmp_path, monkeypatch):
    module = ALGOS[algo]
    agent_cls = module.RCTD3 if module is rc_td3 else module.RCSAC
    calls = []
    update = agent_cls.update
    monkeypatch.setattr(agent_cls, "update", lambda self, *a: calls.append(1) or update(self, *a))
    args = module.Args(
        env_id=REACH, total_timesteps=500, steps_per_iter=100, learning_starts=200,
        batch_size=16, hidden=(16, 16), curriculum="off", eval_every=0, checkpoint_every=0,
        runs_dir=str(tmp_path), run_name="ratio", progress=False, seed=0,
    )  # fmt: skip
    module.main(args)
    iterations = read_metrics(tmp_path / "ratio", "iteration")
    assert [it["step"] for it in iterations] == [100, 200, 300, 400, 500]
    # The iteration ending at step 100 is warm-up; each later one makes 100 updates.
    assert [it["updates"] for it in iterations] == [0, 100, 200, 300, 400]
    assert len(calls) == 400
