"""Runs that say what they are doing and refuse what they cannot do in one line (issue 20, item 2):
status lines under --no-progress, a finished run resumed, the device on resume, checkpoints of
another code version, one meaning per loss key, published configs, budgets without gradient steps,
env modules that do not import, and non-finite reward terms."""

from __future__ import annotations

import json
import re

import gymnasium as gym
import numpy as np
import pytest
import torch

from rc_agents import rc_sac, rc_td3
from rc_agents.config import ConfigError, check_common, resolve_device
from rc_agents.envs import EnvError
from rc_agents.experiments import grouping, publish
from rc_agents.runlog import METRICS_FORMAT, WALL_CLOCK_KEYS, read_metrics
from rc_agents.session import Session, code_version
from rc_envs import DecomposedReward, RewardSpec
from tests.agents.crashing import Crash, crash_after
from tests.agents.toy_envs import PENDULUM


def tiny(module, tmp_path, **kw):
    """Args of a run of six 150-step iterations on the Pendulum toy."""
    base = dict(
        env_id=PENDULUM, total_timesteps=900, steps_per_iter=150, learning_starts=150,
        batch_size=32, hidden=(32, 32), curriculum="off", eval_every=0, checkpoint_every=0,
        runs_dir=str(tmp_path), progress=False, seed=3,
    )  # fmt: skip
    return module.Args(**{**base, **kw})


def deterministic(run_dir):
    return [{k: v for k, v in r.items() if k not in WALL_CLOCK_KEYS} for r in read_metrics(run_dir)]


# ---------------------------------------------------------------------------- status lines
LINE = re.compile(r"step=(\d+)/900 phase=1 return=(-|-?\d+\.\d) fit_loss=(-|\S+) sps=\d+")


def test_no_progress_prints_a_status_line_every_n_iterations(tmp_path, capsys):
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="quiet", print_every=2, learning_starts=300))
    lines = capsys.readouterr().out.splitlines()
    matches = [LINE.fullmatch(line) for line in lines]
    assert all(matches), lines
    assert [int(m.group(1)) for m in matches] == [300, 600, 900]
    assert matches[0].group(3) == "-"  # no actor update before the first check
    assert matches[-1].group(2) != "-" and matches[-1].group(3) != "-"


def test_status_lines_only_without_the_bar_and_never_with_print_every_0(tmp_path, capsys):
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="never", print_every=0))
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="bar", print_every=1, progress=True))
    assert "step=" not in capsys.readouterr().out


def test_every_run_ends_with_a_line_naming_its_folder_and_summary(tmp_path, capsys):
    kw = dict(print_every=0, curriculum="static", switch_step=450)
    summary = rc_td3.main(tiny(rc_td3, tmp_path, run_name="silent", **kw))
    err = capsys.readouterr().err.splitlines()
    ret = f"{summary['return_report_last']:.1f}"
    assert err[-1] == (
        f"finished 900 steps: {tmp_path / 'silent'} (summary.json: return {ret} at the report w_c "
        f"over the last 50000 steps, switched at step 450)"
    )
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="off", print_every=0))
    assert capsys.readouterr().err.splitlines()[-1].endswith("over the last 50000 steps)")


# ---------------------------------------------------------------------------- finished runs
def test_resuming_a_finished_run_says_it_finished_and_at_which_step(tmp_path, capsys):
    first = rc_td3.main(tiny(rc_td3, tmp_path, run_name="done"))
    summary = (tmp_path / "done" / "summary.json").read_bytes()
    metrics = (tmp_path / "done" / "metrics.jsonl").read_bytes()
    capsys.readouterr()
    again = rc_td3.main(rc_td3.Args(resume=str(tmp_path / "done")))
    out = capsys.readouterr().out
    assert f"{tmp_path / 'done'} finished at step 900" in out and "nothing to resume" in out
    assert again == first
    assert (tmp_path / "done" / "summary.json").read_bytes() == summary
    assert (tmp_path / "done" / "metrics.jsonl").read_bytes() == metrics


# ---------------------------------------------------------------------------- the device
def test_device_may_be_given_next_to_resume(tmp_path, monkeypatch, capsys):
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="full", checkpoint_every=2))
    crash_after(monkeypatch, 3)
    with pytest.raises(Crash):
        rc_td3.main(tiny(rc_td3, tmp_path, run_name="part", checkpoint_every=2))
    monkeypatch.undo()
    rc_td3.main(rc_td3.Args(resume=str(tmp_path / "part"), device="cpu"))
    assert deterministic(tmp_path / "part") == deterministic(tmp_path / "full")  # same device
    assert "not bit-identical" not in capsys.readouterr().err


@pytest.mark.skipif(torch.cuda.is_available(), reason="a CUDA run resumed where CUDA is missing")
def test_a_cuda_run_resumes_on_the_cpu_with_device_cpu(tmp_path, monkeypatch, capsys):
    crash_after(monkeypatch, 3)
    with pytest.raises(Crash):
        rc_td3.main(tiny(rc_td3, tmp_path, run_name="gpu", checkpoint_every=2))
    monkeypatch.undo()
    path = tmp_path / "gpu" / "checkpoint.pt"
    state = torch.load(path, weights_only=True)
    state["args"]["device"] = "cuda"  # as a run trained with --device cuda writes it
    state["rng"]["cuda"] = [torch.zeros(16, dtype=torch.uint8)]
    torch.save(state, path)
    with pytest.raises(ConfigError, match="no CUDA device.*add --device cpu"):
        rc_td3.main(rc_td3.Args(resume=str(tmp_path / "gpu")))
    rc_td3.main(rc_td3.Args(resume=str(tmp_path / "gpu"), device="cpu"))
    assert "trained on cuda and continues on cpu" in capsys.readouterr().err
    assert json.loads((tmp_path / "gpu" / "summary.json").read_text())["total_steps"] == 900
    assert torch.load(path, weights_only=True)["args"]["device"] == "cpu"


def test_device_names_are_validated():
    assert resolve_device("cpu") == torch.device("cpu")
    for bad in ("gpu", "cuda:x", "cuda:-1", "cuda1"):
        with pytest.raises(ConfigError, match="--device must be auto, cpu, cuda or cuda:N"):
            resolve_device(bad)
        with pytest.raises(ConfigError, match="--device must be"):
            check_common(rc_td3.Args(device=bad))
    count = torch.cuda.device_count() if torch.cuda.is_available() else 0
    if count:
        assert resolve_device(f"cuda:{count - 1}") == torch.device(f"cuda:{count - 1}")
        with pytest.raises(ConfigError, match=f"has {count} CUDA device"):
            resolve_device(f"cuda:{count}")
    else:
        with pytest.raises(ConfigError, match="no CUDA device"):
            resolve_device("cuda:0")


# ---------------------------------------------------------------------------- code versions
@pytest.fixture
def checkpointed(tmp_path, monkeypatch):
    """A run interrupted after iteration 3 with a checkpoint from iteration 2."""
    crash_after(monkeypatch, 3)
    with pytest.raises(Crash):
        rc_td3.main(tiny(rc_td3, tmp_path, run_name="old", checkpoint_every=2))
    monkeypatch.undo()
    return tmp_path / "old"


def rewrite(run_dir, edit) -> None:
    path = run_dir / "checkpoint.pt"
    state = torch.load(path, weights_only=True)
    edit(state)
    torch.save(state, path)


@pytest.mark.parametrize(
    "edit, cause",
    [
        (lambda s: s["args"].update(future_flag=1), "flags unknown here: future_flag"),
        (lambda s: s["agent"].pop("last_fit"), "KeyError: 'last_fit'"),
        (lambda s: s.pop("curriculum"), "KeyError: 'curriculum'"),
        (lambda s: s["agent"]["actor"].pop("net.0.weight"), "RuntimeError: Error"),
    ],
    ids=["unknown-flag", "missing-agent-key", "missing-state-key", "other-network"],
)
def test_a_checkpoint_of_another_code_version_is_refused_in_one_line(checkpointed, edit, cause):
    def edited(state):
        edit(state)
        state["code_version"] = "0.0.1+g0123456789ab"

    rewrite(checkpointed, edited)
    with pytest.raises(ConfigError) as error:
        rc_td3.main(rc_td3.Args(resume=str(checkpointed)))
    message = str(error.value)
    assert "\n" not in message and cause in message
    assert "code version 0.0.1+g0123456789ab" in message and code_version() in message


def test_an_old_checkpoint_names_the_code_version_of_its_config(checkpointed):
    """Checkpoints from before they recorded their code version: config.json's is named."""
    config = json.loads((checkpointed / "config.json").read_text())
    config["code_version"] = "0.1.0+gfeedfacecafe"
    (checkpointed / "config.json").write_text(json.dumps(config))
    rewrite(checkpointed, lambda s: (s.pop("code_version"), s["agent"].pop("updates")))
    with pytest.raises(ConfigError, match=r"code version 0\.1\.0\+gfeedfacecafe and this"):
        rc_td3.main(rc_td3.Args(resume=str(checkpointed)))


def test_a_checkpoint_without_the_new_flags_still_resumes(checkpointed, tmp_path):
    """Checkpoints written before --print-every and the code version record resume as before."""
    rewrite(checkpointed, lambda s: (s.pop("code_version"), s["args"].pop("print_every")))
    rc_td3.main(rc_td3.Args(resume=str(checkpointed)))
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="full", checkpoint_every=2))
    assert deterministic(checkpointed) == deterministic(tmp_path / "full")


# ---------------------------------------------------------------------------- loss keys
@pytest.mark.parametrize("module", [rc_td3, rc_sac], ids=["td3", "sac"])
def test_actor_loss_is_what_the_actor_minimised_and_fit_loss_the_curriculums(module, tmp_path):
    rc = module.main(tiny(module, tmp_path, run_name="keys"))
    config = json.loads((tmp_path / "keys" / "config.json").read_text())
    assert config["metrics_format"] == METRICS_FORMAT == 2
    iterations = [r for r in read_metrics(tmp_path / "keys", "iteration") if r["updates"]]
    assert rc["total_steps"] == 900 and len(iterations) == 6
    for previous, record in zip(iterations, iterations[1:], strict=False):
        assert record["fit_loss"] == previous["fit_loss_iter"]  # each check sees the last mean
    for record in iterations:
        if module is rc_td3:  # unedited: the actor loss is -Q1, the fit loss
            assert record["actor_loss"] == pytest.approx(record["fit_loss_iter"], rel=1e-6)
        else:  # SAC's actor loss carries the entropy term, the fit loss does not
            assert record["actor_loss"] != pytest.approx(record["fit_loss_iter"])


def test_td3_logs_its_actor_loss_and_its_fit_loss_apart():
    """(The TD3+BC edit of docs/agents.md, where the two differ: tests/agents/test_edits.py.)"""
    low, high = -np.ones(2, np.float32), np.ones(2, np.float32)
    torch.manual_seed(0)
    agent = rc_td3.RCTD3(3, 2, low, high, rc_td3.Args(gamma=0.9, policy_delay=1, hidden=(16,)))
    g = torch.Generator().manual_seed(0)
    batch = {
        "obs": torch.randn(16, 3, generator=g), "actions": torch.rand(16, 2, generator=g),
        "terms": torch.randn(16, 2, generator=g), "terminated": torch.zeros(16),
        "next_obs": torch.randn(16, 3, generator=g),
    }  # fmt: skip
    agent.update(batch, torch.ones(2))
    q1 = agent.critic(torch.cat([batch["obs"], agent.actor(batch["obs"])], 1), member=0)
    metrics = agent.end_iteration()
    assert metrics["actor_loss"] == pytest.approx(metrics["fit_loss_iter"])
    assert metrics["fit_loss_iter"] != pytest.approx(-q1.mean().item())  # taken before the step
    assert set(metrics) == {"actor_loss", "fit_loss_iter", "critic_loss", "updates"}


def test_the_report_groups_runs_of_both_metrics_formats(tmp_path):
    """A new run's config adds metrics_format and print_every: they must not split a group."""
    from tests.agents.test_report import write_run

    old = write_run(tmp_path, "old", curriculum="auto", seed=1)
    new = write_run(tmp_path, "new", curriculum="auto", seed=2, metrics_format=2, print_every=10)
    assert grouping.load_run(old).settings == grouping.load_run(new).settings


# ---------------------------------------------------------------------------- publish
def test_publish_drops_the_training_machines_paths(tmp_path):
    run_dir = tmp_path / "runs" / "done"
    run_dir.mkdir(parents=True)
    config = {"algo": "rc_td3", "seed": 1, "runs_dir": "/home/me/runs", "resume": None}
    (run_dir / "config.json").write_text(json.dumps(config, indent=2))
    (run_dir / "summary.json").write_text('{"return_report_last": 1.0}')
    (run_dir / "metrics.jsonl").write_text('{"kind": "episode", "step": 1}\n')
    publish.main(publish.PublishArgs(str(tmp_path / "runs"), str(tmp_path / "out")))
    published = json.loads((tmp_path / "out" / "done" / "config.json").read_text())
    assert published == {"algo": "rc_td3", "seed": 1}
    assert set(publish.MACHINE_KEYS) == {"runs_dir", "resume"}


# ---------------------------------------------------------------------------- budgets, env ids
@pytest.mark.parametrize("total, starts", [(10_000, 10_000), (5_000, 10_000), (1, 1)])
def test_a_budget_without_gradient_steps_is_refused(total, starts, tmp_path):
    with pytest.raises(ConfigError, match=f"--total-timesteps {total} is not above"):
        rc_td3.main(tiny(rc_td3, tmp_path, run_name="r", total_timesteps=total,
                         learning_starts=starts))  # fmt: skip
    assert not (tmp_path / "r").exists()


def test_an_env_module_that_does_not_import_is_one_env_error(tmp_path):
    with pytest.raises(EnvError, match=r"cannot make env 'my_env:Foo-v0': No module named"):
        rc_td3.main(tiny(rc_td3, tmp_path, run_name="r", env_id="my_env:Foo-v0"))
    assert not (tmp_path / "r").exists()


# ---------------------------------------------------------------------------- non-finite terms
class BadTerms(gym.Env):
    """A plain env (no DecomposedReward) whose ``info["reward_terms"]`` turn bad at step ``at``."""

    def __init__(self, at: int = 5, value: float = float("nan"), drop: bool = False):
        self.reward_spec = RewardSpec(
            terms=("task", "action"), base={"task": 1.0}, constraint={"action": 1.0}
        )
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self._at, self._value, self._drop = at, value, drop
        self._t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(2, np.float32), {}

    def step(self, action):
        self._t += 1
        terms = {"task": 1.0, "action": 0.0}
        if self._t == self._at and self._drop:
            del terms["action"]
        elif self._t == self._at:
            terms["action"] = self._value
        return np.zeros(2, np.float32), 1.0, False, False, {"reward_terms": terms}


BAD = {
    "BadTermsNaN-v0": ({"value": float("nan")}, "reward term 'action' is nan"),
    "BadTermsInf-v0": ({"value": float("-inf")}, "reward term 'action' is -inf"),
    "BadTermsMissing-v0": (
        {"drop": True},
        r"info\['reward_terms'\] has no term 'action'; the spec's terms are \['task', 'action'\]",
    ),
}
for _id, (_kwargs, _) in BAD.items():
    if _id not in gym.registry:
        gym.register(_id, entry_point=BadTerms, kwargs=_kwargs)


@pytest.mark.parametrize("env", sorted(BAD))
def test_collect_refuses_a_bad_term_before_anything_is_stored(env, tmp_path):
    env_id = f"tests.agents.test_operability:{env}"
    args = tiny(rc_td3, tmp_path, env_id=env_id, switch_threshold=-1.0, run_name="bad")
    run = Session.start(args, "rc_td3", rc_td3.DEFAULTS, rc_td3.check_args)
    run.open()
    match = f"{re.escape(env_id)} at env step 5 \\(episode 0\\): {BAD[env][1]}"
    with pytest.raises(EnvError, match=match):
        run.collect(lambda obs: np.zeros(1, np.float32))
    assert len(run.buffer) == 4 and run.tracker.length == 4  # steps 1-4 only
    run.bar.close()
    run.logger.close()


def typo_terms(obs, action, reward, next_obs, info) -> dict[str, float]:
    """A user's terms_fn with a typo: Pendulum's info has no such key."""
    return {"task": info["rewrd"], "action": 0.0}


def make_typo_terms(w_c: float = 1.0) -> gym.Env:
    spec = RewardSpec(terms=("task", "action"), base={"task": 1.0}, constraint={"action": 1.0})
    return DecomposedReward(gym.make("Pendulum-v1"), typo_terms, spec.with_w_c(w_c))


for _id, _entry, _kwargs in (
    ("TypoTerms-v0", make_typo_terms, {}),
    ("BadTermsAtOnce-v0", BadTerms, {"at": 1, "drop": True}),
):
    if _id not in gym.registry:
        gym.register(_id, entry_point=_entry, kwargs=_kwargs)


@pytest.mark.parametrize(
    ("env", "message"),
    [
        ("TypoTerms-v0", "KeyError: 'rewrd'"),
        ("BadTermsAtOnce-v0", r"ValueError: info\['reward_terms'\] has no term 'action'"),
    ],
)
def test_an_error_in_the_terms_stops_the_run_before_its_folder_is_written(env, message, tmp_path):
    env_id = f"tests.agents.test_operability:{env}"
    args = tiny(rc_td3, tmp_path, env_id=env_id, switch_threshold=-1.0, run_name="typo")
    with pytest.raises(
        EnvError, match=f"{re.escape(repr(env_id))}: its first step failed: {message}"
    ):
        Session.start(args, "rc_td3", rc_td3.DEFAULTS, rc_td3.check_args)
    assert not (tmp_path / "typo").exists()


def test_a_non_finite_action_stops_the_run_in_one_line(tmp_path):
    args = tiny(rc_td3, tmp_path, learning_starts=0, run_name="nan")
    run = Session.start(args, "rc_td3", rc_td3.DEFAULTS, rc_td3.check_args)
    run.open()
    with pytest.raises(EnvError, match=r"at env step 1 \(episode 0\): action must be finite"):
        run.collect(lambda obs: np.full(1, np.nan, np.float32))
    assert len(run.buffer) == 0
    run.bar.close()
    run.logger.close()
