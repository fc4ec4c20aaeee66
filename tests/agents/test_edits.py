"""The worked edits of docs/agents.md ("Changing the algorithm") apply to the code and train.

Every ```diff block under that section names its file in the fence (```diff rc_agents/rc_td3.py);
its context and ``-`` lines must occur exactly once in the file and are replaced by its context and
``+`` lines. The patched modules are loaded in place of the real ones and trained on a toy env.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from rc_agents import nets, rc_td3
from tests.agents.toy_envs import PENDULUM

ROOT = Path(__file__).resolve().parents[2]
DOC = (ROOT / "docs" / "agents.md").read_text()
FENCE = re.compile(r"```diff (\S+)\n(.*?)```", re.S)


def edits() -> dict[str, list[tuple[str, str]]]:
    """``{edit heading: [(file, hunk), ...]}`` of the "Changing the algorithm" section."""
    section = DOC.split("## Changing the algorithm", 1)[1].split("\n## ", 1)[0]
    out = {}
    for part in section.split("\n### ")[1:]:
        heading = part.splitlines()[0]
        out[heading] = FENCE.findall(part)
    return out


def apply(source: str, hunk: str) -> str:
    lines = hunk.splitlines()
    before = "\n".join(line[1:] for line in lines if line[:1] in (" ", "-")) + "\n"
    after = "\n".join(line[1:] for line in lines if line[:1] in (" ", "+")) + "\n"
    assert source.count(before) == 1, f"hunk does not match the code once:\n{before}"
    return source.replace(before, after)


def patched_module(name: str, source: str, monkeypatch):
    """``source`` loaded as module ``name`` (and put in ``sys.modules`` for its importers)."""
    spec = importlib.util.spec_from_loader(name, loader=None)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, name, module)
    exec(compile(source, f"<patched {name}>", "exec"), module.__dict__)
    return module


def load_edit(heading: str, monkeypatch) -> dict[str, object]:
    """The modules the edit touches, patched; ``rc_agents.rc_td3`` re-imported on top of them."""
    hunks = edits()[heading]
    assert hunks, heading
    sources: dict[str, str] = {}
    for path, hunk in hunks:
        sources[path] = apply(sources.get(path, (ROOT / path).read_text()), hunk)
    modules = {}
    for path in ("rc_agents/nets.py", "rc_agents/rc_td3.py"):  # dependencies first
        name = path[:-3].replace("/", ".")
        source = sources.get(path, (ROOT / path).read_text())
        modules[name] = patched_module(name, source, monkeypatch)
    return modules


def tiny_run(module, tmp_path, **kw) -> dict:
    args = module.Args(
        env_id=PENDULUM, total_timesteps=1500, steps_per_iter=250, learning_starts=500,
        batch_size=32, curriculum="off", eval_every=0, progress=False, runs_dir=str(tmp_path),
        run_name="edited", **kw,
    )  # fmt: skip
    summary = module.main(args)
    assert summary["total_steps"] == 1500 and (tmp_path / "edited" / "summary.json").exists()
    return summary


def make(module):
    torch.manual_seed(0)
    low, high = -np.ones(2, np.float32), np.ones(2, np.float32)
    return module.RCTD3(5, 2, low, high, module.Args(gamma=0.9, policy_delay=1))


def batch() -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    return {
        "obs": torch.randn(64, 5, generator=g),
        "actions": torch.rand(64, 2, generator=g) * 2 - 1,
        "terms": torch.randn(64, 2, generator=g),
        "terminated": torch.zeros(64),
        "next_obs": torch.randn(64, 5, generator=g),
    }


def test_the_doc_has_three_edits():
    assert len(edits()) == 3


def test_td3_bc_actor_term(monkeypatch, tmp_path):
    patched = load_edit("1. A behaviour-cloning term in the TD3 actor loss (TD3+BC)", monkeypatch)
    module = patched["rc_agents.rc_td3"]
    edited, plain = make(module), make(rc_td3)
    w = torch.tensor([1.0, 1.0])
    for agent in (edited, plain):
        torch.manual_seed(1)  # the same target noise for both
        agent.update(batch(), w)
    # the same fit loss (-Q1 before the step); actor_loss is the loss each actor minimised
    logged, unedited = edited.end_iteration(), plain.end_iteration()
    assert logged["fit_loss_iter"] == pytest.approx(unedited["fit_loss_iter"])
    assert unedited["actor_loss"] == pytest.approx(unedited["fit_loss_iter"])
    assert logged["actor_loss"] != pytest.approx(logged["fit_loss_iter"])
    e, p = edited.actor.state_dict(), plain.actor.state_dict()
    assert any(not torch.equal(e[k], p[k]) for k in e)
    tiny_run(module, tmp_path)


def test_layer_norm_critic(monkeypatch, tmp_path):
    patched = load_edit("2. A LayerNorm critic", monkeypatch)
    critic = patched["rc_agents.nets"].TwinCritic(4, hidden=(16, 16))
    x = torch.randn(8, 4)
    out = critic(x)
    with torch.no_grad():  # LayerNorm makes the first layer's positive scale irrelevant
        critic.weights[0].mul_(3.0)
        critic.biases[0].mul_(3.0)
    torch.testing.assert_close(critic(x), out, rtol=1e-4, atol=1e-5)
    plain = nets.TwinCritic(4, hidden=(16, 16))
    plain.load_state_dict(critic.state_dict())
    assert not torch.allclose(plain(x), out, rtol=1e-3)
    tiny_run(patched["rc_agents.rc_td3"], tmp_path)


def test_learning_rate_schedule(monkeypatch, tmp_path):
    patched = load_edit("3. A learning-rate schedule", monkeypatch)
    module = patched["rc_agents.rc_td3"]
    agent = make(module)
    assert isinstance(agent.critic_sched, torch.optim.lr_scheduler.LambdaLR)
    w = torch.tensor([1.0, 1.0])
    for _ in range(3):
        agent.update(batch(), w)
    expected = 3e-4 * (1.0 - 3 / agent.args.total_timesteps)
    assert agent.critic_opt.param_groups[0]["lr"] == pytest.approx(expected)
    assert agent.actor_opt.param_groups[0]["lr"] == pytest.approx(expected)
    tiny_run(module, tmp_path)
