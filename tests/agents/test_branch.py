"""Branching (--keep-checkpoints, --branch-from): a branch is the run its flags give from scratch."""

from __future__ import annotations

import json

import pytest
import torch

from rc_agents import rc_sac, rc_td3
from rc_agents.branch import kept_checkpoint
from rc_agents.config import ConfigError
from rc_agents.experiments import grid, sweep, verify
from rc_agents.experiments.grouping import group_runs, load_run
from rc_agents.experiments.verify import rerun_flags
from rc_agents.runlog import read_metrics
from tests.agents.crashing import Crash, crash_after
from tests.agents.test_session import deterministic, tiny
from tests.agents.toy_envs import PENDULUM

ALGOS = {"td3": rc_td3, "sac": rc_sac}
# tiny(): six iterations of 150 steps, warm-up 150, switch after 3 checks below the threshold
STATIC_TRUNK = {"curriculum": "static", "switch_step": 750, "keep_checkpoints": (300, 450)}


def agent_tensors(run_dir):
    state = torch.load(run_dir / "checkpoint.pt", weights_only=True)
    return state["agent"], state["buffer"]


def assert_same_run(a, b):
    """Same log (but the wall clock), summary and final networks and buffer."""
    assert deterministic(read_metrics(a)) == deterministic(read_metrics(b))
    summary_a = json.loads((a / "summary.json").read_text())
    summary_b = json.loads((b / "summary.json").read_text())
    summary_a.pop("wall_seconds"), summary_b.pop("wall_seconds")
    assert summary_a == summary_b
    (agent_a, buffer_a), (agent_b, buffer_b) = agent_tensors(a), agent_tensors(b)
    for net in ("actor", "critic"):
        for name, tensor in agent_a[net].items():
            assert torch.equal(tensor, agent_b[net][name]), (net, name)
    assert torch.equal(buffer_a["obs"], buffer_b["obs"])


def branch(tmp_path, branch_from, module=rc_td3, name="b", **kw):
    """A tiny run ``name`` started with ``--branch-from branch_from``."""
    module.main(tiny(module, tmp_path, run_name=name, branch_from=str(branch_from), **kw))


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_a_static_branch_equals_the_static_run_from_scratch(algo, tmp_path):
    module = ALGOS[algo]
    module.main(tiny(module, tmp_path, run_name="trunk", **STATIC_TRUNK))
    assert kept_checkpoint(tmp_path / "trunk", 300).is_file()
    assert kept_checkpoint(tmp_path / "trunk", 450).is_file()
    branch_args = dict(curriculum="static", switch_step=400)
    module.main(tiny(module, tmp_path, run_name="scratch", **branch_args))
    branch(tmp_path, kept_checkpoint(tmp_path / "trunk", 300), module, "branch", **branch_args)
    switches = [r["step"] for r in read_metrics(tmp_path / "branch", "switch")]
    assert switches == [450]  # the first check at or after 400, after the branch point 300
    assert_same_run(tmp_path / "scratch", tmp_path / "branch")
    config = json.loads((tmp_path / "branch" / "config.json").read_text())
    assert config["branched_from"]["step"] == 300
    assert (config["curriculum"], config["switch_step"]) == ("static", 400)
    # the report takes a branch for the run of its flags: the same configuration and seed
    with pytest.raises(ValueError, match="seed.s. 3 more than once"):
        group_runs([load_run(tmp_path / "scratch"), load_run(tmp_path / "branch")])


def test_an_auto_branch_with_a_reset_equals_its_run_from_scratch(tmp_path):
    """The auto rule's count below the threshold is rebuilt from the trunk's fit losses: the
    branch switches at the third check after warm-up (step 600) as from scratch, and resets."""
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="trunk", **STATIC_TRUNK))
    reset = dict(curriculum="auto", reset_on_switch="buffer")
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="scratch", **reset))
    branch(tmp_path, tmp_path / "trunk", name="branch", **reset)  # the latest kept before 600
    config = json.loads((tmp_path / "branch" / "config.json").read_text())
    assert config["branched_from"]["step"] == 450
    switches = read_metrics(tmp_path / "branch", "switch")
    assert [(r["step"], r["reset_on_switch"]) for r in switches] == [(600, "buffer")]
    records = [r for r in read_metrics(tmp_path / "branch", "iteration") if r["step"] <= 450]
    assert [r["below"] for r in records] == [0, 1, 2]  # the auto rule's own count, not static's
    assert_same_run(tmp_path / "scratch", tmp_path / "branch")


def test_a_branch_that_would_have_switched_before_its_branch_point_is_refused(tmp_path):
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="trunk", **STATIC_TRUNK))
    late = kept_checkpoint(tmp_path / "trunk", 450)
    with pytest.raises(ConfigError, match=r"switches at step 300 \(static\), by the branch"):
        branch(tmp_path, late, curriculum="static", switch_step=300)
    with pytest.raises(ConfigError, match="off"):
        branch(tmp_path, late, curriculum="off")
    with pytest.raises(ConfigError, match="kept no checkpoint before step 300"):
        branch(tmp_path, tmp_path / "trunk", curriculum="static", switch_step=250)
    assert not (tmp_path / "b").exists()
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="bare", curriculum="static", switch_step=750))
    with pytest.raises(ConfigError, match="kept no checkpoints"):
        branch(tmp_path, tmp_path / "bare")


def test_a_branch_of_a_trunk_past_its_switch_is_refused(tmp_path):
    trunk = dict(curriculum="static", switch_step=300, keep_checkpoints=(450,))
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="trunk", **trunk))
    with pytest.raises(ConfigError, match="trunk was in phase 1 at step 300"):
        branch(tmp_path, kept_checkpoint(tmp_path / "trunk", 450), curriculum="static",
               switch_step=600)  # fmt: skip


def test_a_branch_may_change_only_the_curriculum_and_output_flags(tmp_path):
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="trunk", **STATIC_TRUNK))
    kept = kept_checkpoint(tmp_path / "trunk", 300)
    static = dict(curriculum="static", switch_step=600)
    with pytest.raises(ConfigError, match=r"--learning-rate 0\.001 \(the trunk's 0\.0003\)"):
        branch(tmp_path, kept, learning_rate=1e-3, **static)
    with pytest.raises(ConfigError, match="--total-timesteps"):
        branch(tmp_path, kept, total_timesteps=1200, **static)
    with pytest.raises(ConfigError, match="is rc_td3, not rc_sac"):
        branch(tmp_path, kept, module=rc_sac)
    with pytest.raises(ConfigError, match="no checkpoint there"):
        branch(tmp_path, tmp_path / "nope.pt")


@pytest.mark.parametrize("steps", [(100,), (900,), (0,), (1050,)])
def test_kept_checkpoints_lie_on_iteration_boundaries_inside_the_run(steps, tmp_path):
    with pytest.raises(ConfigError, match="--keep-checkpoints"):
        rc_td3.main(tiny(rc_td3, tmp_path, run_name="r", keep_checkpoints=steps))


def test_an_interrupted_branch_resumes_exactly_and_verify_reruns_it_from_scratch(
    tmp_path, monkeypatch
):
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="trunk", **STATIC_TRUNK))
    static = dict(curriculum="static", switch_step=400)
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="scratch", **static))
    crash_after(monkeypatch, 5)  # branched at iteration 2, checkpoint at 4, crash after 5
    with pytest.raises(Crash):
        branch(tmp_path, kept_checkpoint(tmp_path / "trunk", 300), checkpoint_every=2, **static)
    monkeypatch.undo()
    rc_td3.main(rc_td3.Args(resume=str(tmp_path / "b")))
    assert_same_run(tmp_path / "scratch", tmp_path / "b")
    config = json.loads((tmp_path / "b" / "config.json").read_text())
    assert rerun_flags(config, tmp_path / "rerun")["branch_from"] is None
    assert verify.verify(tmp_path / "b", steps=900, poll_s=0.05) is None


def test_a_sweep_of_branches_starts_each_from_its_seeds_trunk(tmp_path):
    tiny_flags = "--steps-per-iter 150 --learning-starts 150 --batch-size 32 --eval-every 0"
    common = dict(
        envs=[PENDULUM], seeds=[1, 2], total_timesteps=900, runs_dir=str(tmp_path), jobs=2,
        curricula=["static"],
    )  # fmt: skip
    trunks = grid.SweepArgs(
        **common, switch_fractions=[0.8], extra=f"{tiny_flags} --keep-checkpoints 300 450"
    )
    assert sweep.main(trunks) == 0
    template = str(tmp_path / "{algo}__{env}__static720__none__wc{wc}__s{seed}")
    branches = grid.SweepArgs(
        **common, switch_fractions=[0.5], extra=tiny_flags, branch_from=template
    )
    assert sweep.main(branches) == 0
    for seed in (1, 2):
        name = f"rc_td3__{PENDULUM}__static450__none__wc1__s{seed}"
        config = json.loads((tmp_path / name / "config.json").read_text())
        # the latest kept checkpoint before the branch's switch at 450, of its own seed's trunk
        assert config["branched_from"]["step"] == 300
        assert f"__s{seed}/checkpoints" in config["branched_from"]["checkpoint"]
