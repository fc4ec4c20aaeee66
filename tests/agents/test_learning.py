"""RC-TD3 (and, in the slow suite, RC-SAC) learn cartpole-swingup: a real margin over random."""

from __future__ import annotations

import numpy as np
import pytest

from rc_agents import rc_td3
from rc_agents.runlog import read_metrics


def test_td3_beats_a_random_policy_on_cartpole_swingup(tmp_path):
    # w_c = 0 and no curriculum: plain TD3 on the paper's schedule (1000-step iterations, replay
    # ratio 1). The 5 warm-up episodes act uniformly at random (a random policy scores ~10-45 here);
    # seeds 1-3 score 95-190 over episodes 11-15 (docs/agents.md).
    args = rc_td3.Args(
        env_id="rc_envs/cartpole-swingup-v0",
        w_c=0.0,
        curriculum="off",
        total_timesteps=15_000,
        learning_starts=5_000,
        eval_every=0,
        checkpoint_every=0,
        progress=False,
        seed=1,
        runs_dir=str(tmp_path),
        run_name="learn",
    )
    rc_td3.main(args)
    returns = [e["return"] for e in read_metrics(tmp_path / "learn", "episode")]
    assert len(returns) == 15
    random_policy, trained = np.mean(returns[:5]), np.mean(returns[-5:])
    assert random_policy < 50
    assert trained > 80 and trained > 2.5 * random_policy, returns


@pytest.mark.slow
def test_sac_beats_a_random_policy_on_cartpole_swingup(tmp_path):
    # Same schedule as the TD3 test; SAC is noisier here: seeds 1 and 2 score 135 and 86 over
    # episodes 11-15 against 25 and 14 for their random warm-up episodes.
    from rc_agents import rc_sac

    args = rc_sac.Args(
        env_id="rc_envs/cartpole-swingup-v0",
        w_c=0.0,
        curriculum="off",
        total_timesteps=15_000,
        learning_starts=5_000,
        eval_every=0,
        checkpoint_every=0,
        progress=False,
        seed=1,
        runs_dir=str(tmp_path),
        run_name="learn",
    )
    rc_sac.main(args)
    returns = [e["return"] for e in read_metrics(tmp_path / "learn", "episode")]
    random_policy, trained = np.mean(returns[:5]), np.mean(returns[-5:])
    assert trained > 50 and trained > 2.5 * random_policy, returns
