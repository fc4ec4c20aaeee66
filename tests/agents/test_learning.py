"""The agents' TD3 (and, in the slow suite, SAC) beat a random policy on cartpole-swingup.

These runs train on the task term alone (w_c = 0, curriculum off): they check the RL core, not the
curriculum, whose learning test is ``test_curriculum_learning.py``; the replay ratio is counted in
``test_replay_ratio.py``.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np
import pytest

from rc_agents import rc_sac, rc_td3
from rc_agents.runlog import read_metrics


def episode_returns(agent: ModuleType, tmp_path, seed: int = 1) -> list[float]:
    """Returns of the 15 episodes of a 15k-step run, w_c = 0 and no curriculum (plain TD3 / SAC).

    The paper's schedule (1000-step iterations, replay ratio 1); the 5 warm-up episodes act
    uniformly at random (a random policy scores ~10-45 here). Other seeds (docs/agents.md):
    ``python -c "import pathlib; from tests.agents.test_learning import episode_returns, rc_td3;
    print(episode_returns(rc_td3, pathlib.Path('/tmp/learn2'), seed=2))"``
    """
    args = agent.Args(
        env_id="rc_envs/cartpole-swingup-v0",
        w_c=0.0,
        curriculum="off",
        total_timesteps=15_000,
        learning_starts=5_000,
        eval_every=0,
        checkpoint_every=0,
        progress=False,
        seed=seed,
        runs_dir=str(tmp_path),
        run_name="learn",
    )
    agent.main(args)
    returns = [e["return"] for e in read_metrics(tmp_path / "learn", "episode")]
    assert len(returns) == 15
    return returns


def test_td3_beats_a_random_policy_on_cartpole_swingup(tmp_path):
    # Seeds 1-3 score 95-190 over episodes 11-15 (docs/agents.md).
    returns = episode_returns(rc_td3, tmp_path)
    random_policy, trained = np.mean(returns[:5]), np.mean(returns[-5:])
    assert random_policy < 50
    assert trained > 80 and trained > 2.5 * random_policy, returns


@pytest.mark.slow
def test_sac_beats_a_random_policy_on_cartpole_swingup(tmp_path):
    # SAC is noisier here: seeds 1 and 2 score 135 and 86 over episodes 11-15 against 25 and 14
    # for their random warm-up episodes.
    returns = episode_returns(rc_sac, tmp_path)
    random_policy, trained = np.mean(returns[:5]), np.mean(returns[-5:])
    assert trained > 50 and trained > 2.5 * random_policy, returns
