"""Runs in-process: exact resume, reset ablations, per-family defaults, bad flags, run files."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import torch

from rc_agents import rc_sac, rc_td3
from rc_agents.config import ConfigError
from rc_agents.envs import EnvError
from rc_agents.runlog import WALL_CLOCK_KEYS, read_metrics
from rc_agents.session import Session
from tests.agents.crashing import Crash, crash_after
from tests.agents.toy_envs import PENDULUM, PENDULUM_COSTS, REACH, REACH_ROBOT

ALGOS = {"td3": rc_td3, "sac": rc_sac}


def tiny(module, tmp_path, **kw):
    """Args of a run of six 150-step iterations (not a multiple of the 200-step episodes)."""
    base = dict(
        env_id=PENDULUM,
        total_timesteps=900,
        steps_per_iter=150,
        learning_starts=150,
        batch_size=32,
        curriculum="auto",
        switch_threshold=1e9,  # every check is below: switches after `patience` checks
        switch_patience=3,
        eval_every=2,
        eval_episodes=1,
        checkpoint_every=0,
        runs_dir=str(tmp_path),
        progress=False,
        seed=3,
    )
    return module.Args(**{**base, **kw})


def deterministic(records):
    return [{k: v for k, v in r.items() if k not in WALL_CLOCK_KEYS} for r in records]


@pytest.mark.parametrize(
    "algo, env_id",
    [
        ("td3", PENDULUM),
        ("sac", PENDULUM),
        ("td3", "rc_envs/cartpole-swingup-v0"),
        ("sac", "rc_envs/MobileRobot-v0"),
    ],
    ids=["td3-pendulum", "sac-pendulum", "td3-dmc", "sac-robot"],
)
def test_checkpoint_then_resume_equals_an_uninterrupted_run(algo, env_id, tmp_path, monkeypatch):
    module = ALGOS[algo]
    module.main(tiny(module, tmp_path, run_name="full", checkpoint_every=3, env_id=env_id))
    full = read_metrics(tmp_path / "full")
    assert any(r["kind"] == "switch" for r in full)  # the curriculum state matters after resume
    assert any(r["kind"] == "eval" for r in full)
    if env_id == PENDULUM:  # 200-step episodes: iteration boundaries fall mid-episode
        assert sum(r["kind"] == "episode" for r in full) == 4

    # Crash after iteration 5: the checkpoint is from iteration 3 (mid-episode: step 450 of a 200-
    # or 1000-step episode),
    # so iterations 4-5 were logged but must be dropped and redone on resume.
    crash_after(monkeypatch, 5)
    with pytest.raises(Crash):
        module.main(tiny(module, tmp_path, run_name="part", checkpoint_every=3, env_id=env_id))
    partial = read_metrics(tmp_path / "part")
    assert deterministic(partial) == deterministic(full[: len(partial)])  # same seed, same metrics
    monkeypatch.undo()

    module.main(module.Args(resume=str(tmp_path / "part")))
    resumed = read_metrics(tmp_path / "part")
    assert deterministic(resumed) == deterministic(full)
    a = torch.load(tmp_path / "full" / "checkpoint.pt", weights_only=True)
    b = torch.load(tmp_path / "part" / "checkpoint.pt", weights_only=True)
    for name, tensor in a["agent"]["actor"].items():
        assert torch.equal(tensor, b["agent"]["actor"][name]), name
    assert torch.equal(a["buffer"]["obs"], b["buffer"]["obs"])
    summary_a = json.loads((tmp_path / "full" / "summary.json").read_text())
    summary_b = json.loads((tmp_path / "part" / "summary.json").read_text())
    assert summary_a["return_report_last"] == summary_b["return_report_last"]
    assert summary_a["switch_step"] == summary_b["switch_step"] == 600


def crash_then_resume(module, tmp_path, monkeypatch, run_name, after_iteration, **kw):
    """Run ``tiny(**kw)`` as ``run_name``, crash it after ``after_iteration``, resume it."""
    crash_after(monkeypatch, after_iteration)
    with pytest.raises(Crash):
        module.main(tiny(module, tmp_path, run_name=run_name, **kw))
    monkeypatch.undo()
    module.main(module.Args(resume=str(tmp_path / run_name)))


def test_resume_mid_ramp_equals_an_uninterrupted_run(tmp_path, monkeypatch):
    """The ramp's weights depend on the switch step and the step: a checkpoint mid-ramp resumes
    onto the same blend (switch at 600, ramp over 450 steps, checkpoint at 750, crash at 1050)."""
    kw = {"total_timesteps": 1200, "checkpoint_every": 5, "transition": "ramp", "ramp_steps": 450}
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="full", **kw))
    full = read_metrics(tmp_path / "full")
    ramp = [(r["step"], r["transition"]) for r in full if r["kind"] == "iteration"]
    assert ramp[3:] == [(600, 0.0), (750, pytest.approx(1 / 3)), (900, pytest.approx(2 / 3)),
                        (1050, 1.0), (1200, 1.0)]  # fmt: skip
    crash_then_resume(rc_td3, tmp_path, monkeypatch, "part", after_iteration=7, **kw)
    assert deterministic(read_metrics(tmp_path / "part")) == deterministic(full)
    config = json.loads((tmp_path / "part" / "config.json").read_text())
    assert (config["transition"], config["ramp_steps"]) == ("ramp", 450)


def test_a_deadline_switches_a_rule_that_never_fires_and_the_run_says_why(tmp_path):
    """Gamma far below any fit loss: only the deadline (450) can switch; the switch record,
    summary.json and config.json say so."""
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="d", switch_threshold=-1e9, switch_deadline=450))
    switches = read_metrics(tmp_path / "d", "switch")
    assert [(r["step"], r["cause"]) for r in switches] == [(450, "deadline")]
    summary = json.loads((tmp_path / "d" / "summary.json").read_text())
    assert (summary["switch_step"], summary["switch_cause"]) == (450, "deadline")
    config = json.loads((tmp_path / "d" / "config.json").read_text())
    assert config["switch_deadline"] == 450


@pytest.mark.parametrize("module", [rc_td3, rc_sac], ids=["td3", "sac"])
def test_auto_without_a_paper_threshold_takes_the_headroom_rule_from_the_bounds(module, tmp_path):
    """A user's own DecomposedReward with bounds and no family: `auto` needs no Gamma; the rule,
    fraction, floor and value range reach config.json, the per-check Gamma the metrics: J must
    come down 5 % of the way from its highest value to -V+ = 0 (every term is a cost)."""
    module.main(tiny(module, tmp_path, env_id=PENDULUM_COSTS, switch_threshold=None, run_name="s"))
    config = json.loads((tmp_path / "s" / "config.json").read_text())
    v_min = -(np.pi**2 + 0.1 * 64.0) / (1 - 0.99)  # angle and velocity at their worst, forever
    assert config["switch_rule"] == "headroom" and config["switch_threshold"] is None
    assert config["switch_fraction"] == 0.05 and config["fit_loss_floor"] == 0.0
    assert config["base_value_range"] == pytest.approx([v_min, 0.0])
    assert "switch_margin" not in config
    checks = [r for r in read_metrics(tmp_path / "s", "iteration") if r["fit_loss"] is not None]
    highest = [max(r["fit_loss"] for r in checks[: i + 1]) for i in range(len(checks))]
    assert min(highest) > 0  # J = -Q of a cost is positive
    assert [r["threshold"] for r in checks] == pytest.approx([0.95 * h for h in highest])


def test_the_scale_free_rule_keeps_its_margin_on_the_whole_value_range(tmp_path):
    kw = {"env_id": PENDULUM_COSTS, "switch_threshold": None, "switch_rule": "scale-free"}
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="s", **kw))
    config = json.loads((tmp_path / "s" / "config.json").read_text())
    v_min = -(np.pi**2 + 0.1 * 64.0) / (1 - 0.99)
    assert config["switch_margin"] == pytest.approx(0.05 * -v_min)
    checks = [r for r in read_metrics(tmp_path / "s", "iteration") if r["fit_loss"] is not None]
    highest = [max(r["fit_loss"] for r in checks[: i + 1]) for i in range(len(checks))]
    assert [r["threshold"] for r in checks] == pytest.approx(
        [h - config["switch_margin"] for h in highest]
    )


@pytest.mark.parametrize("rule", ["scale-free", "headroom"])
def test_resume_keeps_the_relative_rules_reference(rule, tmp_path, monkeypatch):
    """The highest fit loss so far is curriculum state: a resumed run checks against the same
    Gamma (checkpoint at 750 after the reference was set, crash at 1050)."""
    kw = {"env_id": PENDULUM_COSTS, "switch_threshold": None, "switch_fraction": 1e-4,
          "switch_rule": rule, "total_timesteps": 1200, "checkpoint_every": 5}  # fmt: skip
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="full", **kw))
    full = read_metrics(tmp_path / "full")
    thresholds = [r["threshold"] for r in full if r["kind"] == "iteration"]
    assert thresholds[0] is None and len({t for t in thresholds if t is not None}) > 1
    crash_then_resume(rc_td3, tmp_path, monkeypatch, "part", after_iteration=7, **kw)
    assert deterministic(read_metrics(tmp_path / "part")) == deterministic(full)


def run_to_switch(module, tmp_path, reset: str):
    """A session stepped to just before a static switch at step 450, and its agent."""
    args = tiny(
        module,
        tmp_path,
        curriculum="static",
        switch_step=450,
        switch_threshold=None,
        reset_on_switch=reset,
        run_name=f"reset-{reset}",
    )
    run = Session.start(
        args, module.__name__.rsplit(".", 1)[-1], module.DEFAULTS, module.check_args
    )
    agent_cls = module.RCTD3 if module is rc_td3 else module.RCSAC
    agent = agent_cls(run.obs_dim, run.action_dim, run.low, run.high, run.args)
    run.restore(agent)
    explore = (lambda o: agent.explore(o, 0.1, run.rng)) if module is rc_td3 else agent.explore
    for _ in range(2):
        run.collect(explore)
        run.check_curriculum(agent)
        for _ in range(run.updates_due()):
            agent.update(run.sample(), run.curriculum.weights())
        run.end_iteration(agent, agent.end_iteration())
    run.collect(explore)
    return run, agent


def steps_taken(optimizer: torch.optim.Optimizer) -> int:
    return max((int(state["step"]) for state in optimizer.state.values()), default=0)


def snapshot(agent):
    return {k: v.clone() for k, v in agent.actor.state_dict().items()} | {
        "c." + k: v.clone() for k, v in agent.critic.state_dict().items()
    }


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_reset_weights_on_switch_resets_networks_and_optimizers_only(algo, tmp_path):
    module = ALGOS[algo]
    run, agent = run_to_switch(module, tmp_path, "weights")
    before, n_buffer = snapshot(agent), len(run.buffer)
    assert steps_taken(agent.critic_opt) > 0  # trained
    assert run.check_curriculum(agent)
    after = snapshot(agent)
    assert all(not torch.equal(before[k], after[k]) for k in before if "weight" in k)
    assert steps_taken(agent.critic_opt) == steps_taken(agent.actor_opt) == 0  # fresh optimizers
    for k, v in agent.critic_target.state_dict().items():
        assert torch.equal(v, agent.critic.state_dict()[k])
    if algo == "sac":
        assert agent.alpha == pytest.approx(1.0)
    assert len(run.buffer) == n_buffer == 450  # the buffer is kept


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_reset_buffer_on_switch_empties_the_buffer_only(algo, tmp_path):
    module = ALGOS[algo]
    run, agent = run_to_switch(module, tmp_path, "buffer")
    before = snapshot(agent)
    assert run.check_curriculum(agent)
    assert len(run.buffer) == 0 and run.updates_due() == 0
    assert all(torch.equal(v, snapshot(agent)[k]) for k, v in before.items())
    run.collect(agent.act)  # collection continues into the emptied buffer
    assert len(run.buffer) > 0


def test_per_family_defaults_are_resolved_and_written_to_config(tmp_path):
    dmc = dict(env_id="rc_envs/cartpole-swingup-v0", total_timesteps=1, learning_starts=0)
    cases = [
        (rc_td3, dmc, {"gamma": 0.999, "switch_threshold": -50.0, "exploration_noise_start": None}),
        (rc_sac, dmc, {"gamma": 0.99, "switch_threshold": -50.0}),
        (
            rc_td3,
            {"env_id": REACH_ROBOT},
            {"gamma": 0.99, "switch_threshold": -6.0, "exploration_noise_start": 0.9},
        ),
        (rc_sac, {"env_id": REACH_ROBOT}, {"gamma": 0.99, "switch_threshold": -20.0}),
        (
            rc_td3,
            {"env_id": REACH_ROBOT, "gamma": 0.5, "switch_threshold": -1.0},
            {"gamma": 0.5, "switch_threshold": -1.0},
        ),  # flags win over family defaults
    ]
    for i, (module, kw, expected) in enumerate(cases):
        kw = {**kw, "switch_threshold": kw.get("switch_threshold")}
        args = tiny(module, tmp_path, run_name=f"cfg{i}", **kw)
        run = Session.start(args, "x", module.DEFAULTS, module.check_args)
        for key, value in expected.items():
            assert getattr(run.args, key) == value, (i, key)
        run.open()
        config = json.loads((tmp_path / f"cfg{i}" / "config.json").read_text())
        assert {k: config[k] for k in expected} == expected
        assert config["reward_spec"] == run.spec.to_json()  # bounds and family included
        run.bar.close()
        run.logger.close()
        run.env.close()


def test_robot_family_anneals_td3_exploration_noise(tmp_path):
    rc_td3.main(
        tiny(
            rc_td3,
            tmp_path,
            env_id=REACH_ROBOT,
            switch_threshold=None,
            total_timesteps=1200,
            steps_per_iter=300,
            run_name="anneal",
            eval_every=0,
        )
    )
    noise = [r["exploration_noise"] for r in read_metrics(tmp_path / "anneal", "iteration")]
    assert noise == pytest.approx(
        [0.9 - 0.8 * s / 600 if s < 600 else 0.1 for s in (300, 600, 900, 1200)]
    )
    episodes = read_metrics(tmp_path / "anneal", "episode")
    assert {"outcome", "is_success", "term/goal", "term/progress", "term/action"} <= set(
        episodes[0]
    )


@pytest.mark.parametrize(
    "kw, error, match",
    [
        ({"env_id": "rc_envs/no-such-task-v0"}, EnvError, "cannot make env"),
        ({"env_id": "Pendulum-v1"}, EnvError, "no RewardSpec"),
        ({"total_timesteps": -5}, ConfigError, "--total-timesteps must be positive"),
        ({"steps_per_iter": 0}, ConfigError, "--steps-per-iter"),
        ({"gamma": 1.5}, ConfigError, "--gamma"),
        ({"curriculum": "static", "switch_threshold": None}, ConfigError, "--switch-step"),
        ({"switch_threshold": None}, ConfigError, "declare no bounds.*--switch-threshold"),
        ({"switch_rule": "paper", "switch_threshold": None}, ConfigError, "paper gives no Gamma"),
        ({"switch_rule": "scale-free"}, ConfigError, "--switch-threshold is the paper rule"),
        ({"switch_fraction": 0.1}, ConfigError, "--switch-fraction is used only"),
        (
            {"switch_rule": "scale-free", "switch_threshold": None, "switch_fraction": 0.0},
            ConfigError,
            "--switch-fraction must be in",
        ),  # fmt: skip
        (
            {"curriculum": "static", "switch_step": 5, "switch_rule": "paper"},
            ConfigError,
            "--switch-rule is used only with --curriculum auto",
        ),  # fmt: skip
        ({"curriculum": "off", "transition": "ramp"}, ConfigError, "--transition ramp needs"),
        ({"transition": "ramp", "ramp_steps": -1}, ConfigError, "--ramp-steps must be non-neg"),
        ({"ramp_steps": 1000}, ConfigError, "--ramp-steps is used only"),
        ({"switch_deadline": -1}, ConfigError, "--switch-deadline must be a non-negative"),
        (
            {"curriculum": "off", "switch_deadline": 300},
            ConfigError,
            "--switch-deadline is used only with --curriculum auto",
        ),  # fmt: skip
        ({"curriculum": "off", "reset_on_switch": "weights"}, ConfigError, "--reset-on-switch"),
        ({"w_c": -1.0}, ConfigError, "--w-c"),
        ({"policy_delay": 0}, ConfigError, "--policy-delay"),
        ({"hidden": ()}, ConfigError, "--hidden"),
        ({"hidden": (64, 0)}, ConfigError, "--hidden"),
        ({"env_kwargs": ("base_terms",)}, ConfigError, "KEY=VALUE"),
        ({"env_kwargs": ("w_c=2",)}, ConfigError, "--w-c"),
        ({"env_kwargs": ("max_steps=5", "max_steps=6")}, ConfigError, "twice"),
        ({"env_kwargs": ("no_such_kwarg=1",)}, EnvError, "no_such_kwarg"),
    ],
)
def test_bad_flags_fail_before_any_work(kw, error, match, tmp_path):
    with pytest.raises(error, match=match):
        rc_td3.main(tiny(rc_td3, tmp_path, run_name="bad", **kw))
    assert not (tmp_path / "bad").exists()


def test_resume_rejects_other_flags_and_missing_checkpoints(tmp_path):
    with pytest.raises(ConfigError, match="no checkpoint"):
        rc_td3.main(rc_td3.Args(resume=str(tmp_path / "nothing")))
    with pytest.raises(ConfigError, match="drop --seed"):
        rc_td3.main(rc_td3.Args(resume=str(tmp_path / "nothing"), seed=7))
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="done", total_timesteps=300))
    with pytest.raises(ConfigError, match="rc_td3, not rc_sac"):
        rc_sac.main(rc_sac.Args(resume=str(tmp_path / "done")))
    with pytest.raises(ConfigError, match="already holds a run"):
        rc_td3.main(tiny(rc_td3, tmp_path, run_name="done", total_timesteps=300))
    shutil.rmtree(tmp_path / "done")


def test_run_directory_contents_and_summary(tmp_path):
    summary = rc_sac.main(
        tiny(
            rc_sac,
            tmp_path,
            env_id=REACH,
            run_name="files",
            total_timesteps=900,
            summary_window=600,
        )
    )
    run_dir = tmp_path / "files"
    names = {p.name for p in run_dir.iterdir()}
    assert {"config.json", "metrics.jsonl", "checkpoint.pt", "summary.json"} <= names
    assert any(n.startswith("events.out.tfevents") for n in names)
    episodes = read_metrics(run_dir, "episode")
    last = [e["return_report"] for e in episodes if e["step"] > 300]
    assert summary["return_report_last"] == pytest.approx(sum(last) / len(last))
    assert summary["episodes_in_window"] == len(last)
    for e in episodes:  # every term logged every episode; returns are the weighted term sums
        assert e["return_base"] == pytest.approx(e["term/goal"] + 0.25 * e["term/progress"])
        assert e["return_report"] == pytest.approx(e["return_base"] + 0.1 * e["term/action"])
    iterations = read_metrics(run_dir, "iteration")
    assert {"phase", "fit_loss", "below", "switch_step", "critic_loss", "alpha", "sps"} <= set(
        iterations[-1]
    )


def test_hidden_sizes_env_kwargs_and_device_reach_the_run(tmp_path):
    args = tiny(
        rc_sac, tmp_path, env_id=REACH, run_name="flags", hidden=(32, 16), switch_threshold=-1.0,
        env_kwargs=("max_steps=25",), total_timesteps=300, device="auto",
    )  # fmt: skip
    rc_sac.main(args)
    config = json.loads((tmp_path / "flags" / "config.json").read_text())
    assert config["hidden"] == [32, 16] and config["env_kwargs"] == {"max_steps": 25}
    assert config["device"] == ("cuda" if torch.cuda.is_available() else "cpu")  # auto, resolved
    assert {e["length"] for e in read_metrics(tmp_path / "flags", "episode")} <= set(range(1, 26))
    state = torch.load(tmp_path / "flags" / "checkpoint.pt", weights_only=True)
    assert state["format"] == 2
    assert state["agent"]["actor"]["net.0.weight"].shape == (32, 2)
    assert state["agent"]["critic"]["weights.1"].shape == (2, 32, 16)


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks the error without CUDA")
def test_device_cuda_without_cuda_fails_clearly(tmp_path):
    with pytest.raises(ConfigError, match="no CUDA device"):
        rc_td3.main(tiny(rc_td3, tmp_path, run_name="gpu", device="cuda"))
    assert not (tmp_path / "gpu").exists()


def test_old_checkpoint_format_is_refused(tmp_path):
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="old", total_timesteps=300))
    path = tmp_path / "old" / "checkpoint.pt"
    state = torch.load(path, weights_only=True)
    torch.save({**state, "format": 1}, path)
    with pytest.raises(ConfigError, match="format 1"):
        rc_td3.main(rc_td3.Args(resume=str(tmp_path / "old")))


@pytest.mark.parametrize("env_id", ["rc_envs/PushT-v0", "rc_envs/racetrack-v0"])
def test_auto_runs_on_families_without_a_paper_threshold(env_id, tmp_path):
    """No Gamma was ever calibrated for these: `auto` takes the headroom rule from the bounds."""
    rc_td3.main(
        tiny(rc_td3, tmp_path, env_id=env_id, switch_threshold=None, total_timesteps=300,
             steps_per_iter=100, learning_starts=100, eval_every=0, run_name="u")
    )  # fmt: skip
    config = json.loads((tmp_path / "u" / "config.json").read_text())
    assert config["switch_rule"] == "headroom" and config["switch_fraction"] == 0.05
    low, high = config["base_value_range"]
    assert config["fit_loss_floor"] == -high and high > 0


def test_a_fresh_start_in_the_folder_of_a_run_without_checkpoint_starts_clean(tmp_path, capsys):
    """A run that ended before its first checkpoint leaves config, metrics and TensorBoard files;
    a fresh run of that name removes them (no appended metrics, no stale events) and says so; a
    finished run's folder is refused."""
    old = tmp_path / "again"
    old.mkdir()
    (old / "config.json").write_text("{}")
    (old / "metrics.jsonl").write_text('{"kind": "episode", "step": 1}\n')
    (old / "events.out.tfevents.1.stale").write_bytes(b"tb")
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="again"))
    assert "removed, starting afresh" in capsys.readouterr().err
    assert not (old / "events.out.tfevents.1.stale").exists()
    assert read_metrics(old)[0]["step"] > 1  # the stale record is gone
    (old / "checkpoint.pt").unlink()
    with pytest.raises(ConfigError, match="holds a finished run"):
        rc_td3.main(tiny(rc_td3, tmp_path, run_name="again"))
