"""``--compile``: the update through ``torch.compile`` gives eager's numbers up to rounding, compiles
once (a switch, a ramp or a weight reset changes values, not graphs), resumes exactly and takes
the reset ablations and the ramp.

Compiling an agent's update takes tens of seconds on the project's 2-core CPU (docs/performance.md),
so `make test` compiles one agent (``test_a_switch_a_ramp_and_a_reset_do_not_recompile[td3]``)
and the other compiling tests are ``slow``. The tests without ``compile=True`` pin what eager mode
relies on.
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import torch

from rc_agents import rc_sac, rc_td3
from rc_agents.nets import adam, compiled, reset_optimizer
from rc_agents.runlog import read_metrics
from tests.agents.test_session import crash_then_resume, deterministic, tiny
from tests.agents.test_update import ACT, OBS, SPEC, make_batch

ALGOS = {"td3": rc_td3, "sac": rc_sac}
LOW, HIGH = -np.ones(ACT, np.float32), np.array([1.0, 3.0], np.float32)
W_B = torch.tensor(SPEC.base_weights(), dtype=torch.float32)
W_FULL = torch.tensor(SPEC.weights(), dtype=torch.float32)
RTOL, ATOL = 1e-5, 1e-7
"""One compiled update against one eager update from the same state: inductor fuses and reorders
float32 arithmetic (measured on the four agents here: at most 2.4e-7 apart on any state tensor, 5.5e-7
of its largest entry, and 2.6e-7 relative on the losses)."""


@pytest.fixture(autouse=True)
def fresh_compiler():
    """Each test compiles its own agents: no graphs or recompile counts carried between tests."""
    torch.compiler.reset()
    yield
    torch.compiler.reset()


def agent(algo: str, critic: str = "scalar", compile: bool = False, **kw):
    """An RC-TD3 / RC-SAC of small networks, seeded (the same initial state for both modes)."""
    torch.manual_seed(0)
    module = ALGOS[algo]
    args = module.Args(gamma=0.9, hidden=(32, 32), critic=critic, compile=compile, **kw)
    heads = np.ones(SPEC.n_terms) if critic == "decomposed" else None
    agent_type = rc_td3.RCTD3 if algo == "td3" else rc_sac.RCSAC
    return agent_type(OBS, ACT, LOW, HIGH, args, head_loss_weights=heads)


def tensors(agent) -> dict[str, torch.Tensor]:
    """Every tensor of the agent's state: networks, targets, optimizer moments and step counts."""
    out = {}

    def walk(prefix: str, value) -> None:
        if isinstance(value, torch.Tensor):
            out[prefix] = value
        elif isinstance(value, dict):
            for k, v in value.items():
                walk(f"{prefix}.{k}", v)

    walk("agent", agent.state_dict())
    return out


def batches(n: int) -> list[dict[str, torch.Tensor]]:
    out = []
    for k in range(n):
        batch = make_batch()
        batch["obs"] = batch["obs"] + 0.1 * k  # distinct batches of the same shapes
        out.append(batch)
    return out


def test_reset_optimizer_is_a_fresh_adam_bit_for_bit():
    torch.manual_seed(0)
    params = [torch.nn.Parameter(torch.randn(4, 3)), torch.nn.Parameter(torch.randn(3))]
    copies = [torch.nn.Parameter(p.detach().clone()) for p in params]
    used, fresh = adam(params, 1e-2), adam(copies, 1e-2)
    for _ in range(3):
        for p in params:
            p.grad = torch.randn_like(p)
        used.step()
    reset_optimizer(used)
    with torch.no_grad():
        for p, c in zip(params, copies, strict=True):
            c.copy_(p)
    for _ in range(2):  # the same gradients into both: equal updates, equal state
        for p, c in zip(params, copies, strict=True):
            p.grad = torch.randn_like(p)
            c.grad = p.grad.clone()
        used.step()
        fresh.step()
    for p, c in zip(params, copies, strict=True):
        assert torch.equal(p, c)
        for key in ("step", "exp_avg", "exp_avg_sq"):
            assert torch.equal(used.state[p][key], fresh.state[c][key])


def test_eager_mode_runs_the_update_itself_and_config_records_the_mode(tmp_path):
    def fn():
        return None

    assert compiled(fn, False) is fn
    eager = agent("td3")
    assert eager._gradient_step == eager.gradient_step  # no torch.compile in eager mode
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="e", total_timesteps=300))
    config = json.loads((tmp_path / "e" / "config.json").read_text())
    assert config["compile"] is False


@pytest.mark.slow
@pytest.mark.parametrize("critic", ["scalar", "decomposed"])
@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_a_compiled_update_matches_the_eager_one(algo, critic):
    """From the same state and batch (and the same generator state: eager's random numbers), one
    compiled update gives eager's networks, targets, optimizer state and losses up to rounding:
    TD3 on a critic-only step and on a delayed actor step, SAC on its every-step update."""
    eager, comp = agent(algo, critic), agent(algo, critic, compile=True)
    data = batches(5)
    for k in range(3):  # warm Adam moments, so the compared step is not a first step
        torch.manual_seed(10 + k)
        eager.update(data[k], W_B)
    eager.end_iteration()
    for k in (3, 4):  # TD3: update 4 moves the actor and the targets, update 5 the critic only
        comp.load_state_dict(copy.deepcopy(eager.state_dict()))  # no tensors shared
        comp._reset_stats()
        before = {name: t.clone() for name, t in tensors(eager).items()}
        for a in (eager, comp):
            torch.manual_seed(100 + k)
            a.update(data[k], W_FULL)
        got, want = tensors(comp), tensors(eager)
        assert got.keys() == want.keys()
        for name, t in want.items():
            torch.testing.assert_close(
                got[name], t, rtol=RTOL, atol=ATOL, msg=lambda m, name=name: f"{name}: {m}"
            )
        moved = [
            n for n, t in want.items() if n.startswith("agent.actor.") and t.is_floating_point()
        ]
        actor_moved = any(not torch.equal(want[n], before[n]) for n in moved)
        assert actor_moved == (algo == "sac" or eager.updates % 2 == 0)
        stats_got, stats_want = comp.end_iteration(), eager.end_iteration()
        assert stats_got.keys() == stats_want.keys()
        for key, value in stats_want.items():
            assert stats_got[key] == (None if value is None else pytest.approx(value, rel=1e-5))


@pytest.mark.parametrize(
    "algo", ["td3", pytest.param("sac", marks=pytest.mark.slow)], ids=["td3", "sac"]
)
def test_a_switch_a_ramp_and_a_reset_do_not_recompile(algo):
    """Once both graphs exist (TD3: a critic-only and an actor step), new weights (the switch, a
    ramp's blend), new batches, a new iteration's statistics and the weight-reset ablation run
    the compiled code as it is: ``torch.compiler.set_stance("fail_on_recompile")`` raises on any
    recompilation. The decomposed critic, where the weights enter every value ``Q @ w``."""
    comp = agent(algo, "decomposed", compile=True)
    data = batches(8)
    comp.update(data[0], W_B)
    comp.update(data[1], W_B)
    comp.end_iteration()
    before = {name: t.clone() for name, t in tensors(comp).items()}
    with torch.compiler.set_stance("fail_on_recompile"):
        for k, w in enumerate((W_FULL, W_B + 0.5 * (W_FULL - W_B), W_FULL.clone())):
            comp.update(data[2 + k], w)
        stats = comp.end_iteration()
        comp.reset_parameters()
        for k in (5, 6):
            comp.update(data[k], W_FULL)
        comp.end_iteration()
    assert stats["critic_loss"] is not None and stats["fit_loss_iter"] is not None
    assert comp.updates == 7
    after = tensors(comp)
    assert not torch.equal(after["agent.critic.weights.0"], before["agent.critic.weights.0"])
    steps = [s["step"].item() for s in comp.critic_opt.state.values()]
    assert steps == [2.0] * len(steps)  # counted from the reset


@pytest.mark.slow
@pytest.mark.parametrize(
    "algo, kw",
    [
        ("td3", {"reset_on_switch": "weights", "transition": "ramp", "ramp_steps": 300}),
        ("sac", {"critic": "decomposed", "reset_on_switch": "weights"}),
    ],
    ids=["td3-reset-ramp", "sac-decomposed-reset"],
)
def test_a_compiled_run_resumes_exactly_through_the_switch(algo, kw, tmp_path, monkeypatch):
    """A compiled run stopped after iteration 5 (its checkpoint from iteration 3, the switch and
    its weight reset after it) and resumed gives the uninterrupted compiled run's metrics."""
    module = ALGOS[algo]
    kw = {"compile": True, "checkpoint_every": 3, **kw}
    module.main(tiny(module, tmp_path, run_name="full", **kw))
    full = read_metrics(tmp_path / "full")
    switch = [r for r in full if r["kind"] == "switch"]
    assert switch and switch[0]["step"] > 450 and switch[0]["reset_on_switch"] == "weights"
    crash_then_resume(module, tmp_path, monkeypatch, "part", after_iteration=5, **kw)
    assert deterministic(read_metrics(tmp_path / "part")) == deterministic(full)
    config = json.loads((tmp_path / "part" / "config.json").read_text())
    assert config["compile"] is True
