"""The decomposed critic: one value head per reward term, every value used as ``w . Q``."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from rc_agents import rc_sac, rc_td3
from rc_agents.config import ConfigError
from rc_agents.heads import head_loss_weights, term_value_spans
from rc_agents.nets import TwinCritic
from rc_agents.runlog import read_metrics
from rc_envs import RewardSpec
from tests.agents.test_session import deterministic, tiny
from tests.agents.test_update import ACT, OBS, SPEC, make_batch

ALGOS = {"td3": rc_td3, "sac": rc_sac}
LOW, HIGH = -np.ones(ACT, np.float32), np.array([1.0, 3.0], np.float32)
W_B = torch.tensor(SPEC.base_weights(), dtype=torch.float32)
W_FULL = torch.tensor(SPEC.weights(), dtype=torch.float32)


def decomposed(algo: str, n_terms: int = 3, **kw):
    torch.manual_seed(0)
    module = ALGOS[algo]
    agent_type = rc_td3.RCTD3 if algo == "td3" else rc_sac.RCSAC
    args = module.Args(gamma=0.9, critic="decomposed", **kw)
    return agent_type(OBS, ACT, LOW, HIGH, args, head_loss_weights=np.ones(n_terms))


def fixed_target_values(agent, values: torch.Tensor) -> None:
    """The target critic answers ``values`` (shape ``(2, heads)``) for every input."""

    def forward(x, member=None):
        return values[:, None, :].expand(2, x.shape[0], values.shape[1]).clone()

    agent.critic_target.forward = forward


def test_each_td3_head_bootstraps_on_its_own_term():
    agent = decomposed("td3", policy_noise=0.0)
    batch = make_batch()
    rewards, v = agent.head_rewards(batch["terms"], W_FULL)
    assert torch.equal(rewards, batch["terms"]) and torch.equal(v, W_FULL)
    target = agent.td_target(rewards, batch["terminated"], batch["next_obs"], v)
    with torch.no_grad():
        a = agent.actor_target(batch["next_obs"]).clamp(agent.actor.low, agent.actor.high)
        q = agent.critic_target(torch.cat([batch["next_obs"], a], 1))  # (2, B, 3)
    twin = (q @ W_FULL).argmin(0)
    keep = (1 - batch["terminated"])[:, None]
    for i in range(3):  # head i: r_i + gamma (1 - d) Q_targ,i of the chosen twin, by hand
        chosen = torch.where(twin == 0, q[0, :, i], q[1, :, i])
        expected = batch["terms"][:, i] + 0.9 * keep[:, 0] * chosen
        torch.testing.assert_close(target[:, i], expected)
    done = batch["terminated"].bool()
    torch.testing.assert_close(target[done], batch["terms"][done])  # no bootstrap at the end


def test_each_sac_head_bootstraps_on_its_own_term_and_the_entropy_on_the_last():
    agent = decomposed("sac")
    batch = make_batch()
    alpha = torch.tensor(0.3)
    rewards, v = agent.head_rewards(batch["terms"], W_FULL)
    assert rewards.shape == (64, 4) and torch.equal(rewards[:, 3], torch.zeros(64))
    assert torch.equal(v, torch.cat([W_FULL, torch.ones(1)]))
    torch.manual_seed(5)
    target = agent.td_target(rewards, batch["terminated"], batch["next_obs"], alpha, v)
    torch.manual_seed(5)  # the same next actions
    with torch.no_grad():
        a, logp = agent.actor(batch["next_obs"])
        q = agent.critic_target(torch.cat([batch["next_obs"], a], 1))
    twin = (q @ v).argmin(0)
    keep = 1 - batch["terminated"]
    for i in range(4):
        chosen = torch.where(twin == 0, q[0, :, i], q[1, :, i])
        bonus = -alpha * logp[:, 0] if i == 3 else 0.0
        expected = rewards[:, i] + 0.9 * keep * (chosen + bonus)
        torch.testing.assert_close(target[:, i], expected)


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_the_weighted_target_is_the_scalar_target_of_r_cr(algo):
    """y @ v = r_cr + gamma (1 - d) [min_j Q_targ,j @ v (- alpha log pi')]: the decomposed
    target, weighed, is the scalar critic's target of the weighted reward."""
    agent = decomposed(algo, policy_noise=0.0) if algo == "td3" else decomposed(algo)
    batch = make_batch()
    rewards, v = agent.head_rewards(batch["terms"], W_FULL)
    extra = (torch.tensor(0.2),) if algo == "sac" else ()
    torch.manual_seed(1)
    y = agent.td_target(rewards, batch["terminated"], batch["next_obs"], *extra[:1], v)
    torch.manual_seed(1)
    with torch.no_grad():
        if algo == "td3":
            a = agent.actor_target(batch["next_obs"]).clamp(agent.actor.low, agent.actor.high)
            bonus = 0.0
        else:
            a, logp = agent.actor(batch["next_obs"])
            bonus = -0.2 * logp[:, 0]
        q = agent.critic_target(torch.cat([batch["next_obs"], a], 1)) @ v
    r_cr = batch["terms"] @ W_FULL
    expected = r_cr + 0.9 * (1 - batch["terminated"]) * (q.amin(0) + bonus)
    torch.testing.assert_close(y @ v, expected)


@pytest.mark.parametrize("critic", ["decomposed", "decomposed-separate"])
def test_with_one_term_the_decomposed_td3_critic_gives_the_scalar_critics_numbers(critic):
    batch = make_batch()
    batch["terms"] = batch["terms"][:, :1]
    one = torch.ones(1)
    agents = []
    for kind, heads in (("scalar", None), (critic, np.ones(1))):
        torch.manual_seed(0)
        args = rc_td3.Args(gamma=0.9, critic=kind)
        agent = rc_td3.RCTD3(OBS, ACT, LOW, HIGH, args, head_loss_weights=heads)
        for _ in range(6):
            agent.update(batch, one)
        agents.append(agent)
    scalar, split = agents
    assert not scalar.decomposed and split.decomposed
    for name in ("actor", "critic", "actor_target", "critic_target"):
        for (k, a), b in zip(
            getattr(scalar, name).state_dict().items(),
            getattr(split, name).state_dict().values(),
            strict=True,
        ):
            assert torch.equal(a, b), f"{name}.{k}"
    assert scalar.end_iteration() == split.end_iteration()


def test_separate_heads_have_hidden_layers_of_their_own():
    torch.manual_seed(0)
    critic = TwinCritic(OBS + ACT, (16, 16), heads=3, separate=True)
    assert [w.shape[0] for w in critic.weights] == [6, 6, 6]  # twin j, head i: stack 3 j + i
    x = torch.randn(8, OBS + ACT)
    q = critic(x)
    assert q.shape == (2, 8, 3)
    for member in (0, 1):
        torch.testing.assert_close(critic(x, member=member)[0], q[member])
    for twin, head in ((0, 1), (1, 2)):  # a head's value moves only its own stack's parameters
        critic.zero_grad()
        critic(x)[twin, :, head].sum().backward()
        for w in (*critic.weights, *critic.biases):
            moved = [s for s in range(6) if w.grad[s].abs().sum() > 0]
            assert moved == [3 * twin + head]


def test_in_phase_0_separate_heads_train_the_base_head_as_a_scalar_critic_of_r_b():
    """With the constraint weights at 0, RC-TD3's actor, twin choice and base head follow a
    scalar critic of r_b started from the same parameters; the other heads learn beside it."""
    torch.manual_seed(0)
    args = rc_td3.Args(gamma=0.9, critic="decomposed-separate")
    split = rc_td3.RCTD3(OBS, ACT, LOW, HIGH, args, head_loss_weights=np.ones(3))
    scalar = rc_td3.RCTD3(OBS, ACT, LOW, HIGH, rc_td3.Args(gamma=0.9))
    base_stacks = [0, 3]  # head 0 of twin 0 and of twin 1
    scalar.actor.load_state_dict(split.actor.state_dict())
    scalar.actor_target.load_state_dict(split.actor_target.state_dict())
    for net in ("critic", "critic_target"):
        base = {k: v[base_stacks] for k, v in getattr(split, net).state_dict().items()}
        getattr(scalar, net).load_state_dict(base)
    scalar._make_optimizers()
    batch = make_batch()
    constraint_start = split.critic.weights[-1][[1, 2, 4, 5]].detach().clone()
    for agent in (split, scalar):
        torch.manual_seed(1)  # the same target-policy noise
        for _ in range(6):  # three actor steps at policy_delay 2
            agent.update(batch, W_B)
    for net in ("critic", "critic_target"):
        ours, theirs = getattr(split, net).state_dict(), getattr(scalar, net).state_dict()
        for k, v in theirs.items():
            torch.testing.assert_close(ours[k][base_stacks], v, rtol=1e-5, atol=1e-6, msg=k)
    for net in ("actor", "actor_target"):
        for (k, a), b in zip(
            getattr(split, net).state_dict().items(),
            getattr(scalar, net).state_dict().values(),
            strict=True,
        ):
            torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6, msg=k)
    assert not torch.equal(split.critic.weights[-1][[1, 2, 4, 5]], constraint_start)


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_the_twin_is_chosen_by_its_weighted_value_not_term_by_term(algo):
    agent = decomposed(algo, n_terms=2, policy_noise=0.0) if algo == "td3" else decomposed(algo, 2)
    heads = 2 if algo == "td3" else 3
    # Twin 0 is the lower on the weighted value (-10 + 0 against -1 - 5 at w = (1, 1)) but not
    # on the second term: a per-term minimum would mix the twins into (-10, -5).
    values = torch.tensor([[-10.0, 0.0, 0.0], [-1.0, -5.0, 0.0]])[:, :heads]
    fixed_target_values(agent, values)
    terms = torch.zeros(8, 2)
    rewards, v = agent.head_rewards(terms, torch.ones(2))
    extra = (torch.tensor(0.0),) if algo == "sac" else ()
    y = agent.td_target(rewards, torch.zeros(8), torch.zeros(8, OBS), *extra, v)
    torch.testing.assert_close(y[:, :2], 0.9 * values[0, :2].expand(8, 2))
    # Weighing only the first term (phase 0) keeps twin 0; only the second picks twin 1.
    rewards, v = agent.head_rewards(terms, torch.tensor([1.0, 0.0]))
    y = agent.td_target(rewards, torch.zeros(8), torch.zeros(8, OBS), *extra, v)
    torch.testing.assert_close(y[:, :2], 0.9 * values[0, :2].expand(8, 2))
    rewards, v = agent.head_rewards(terms, torch.tensor([0.0, 1.0]))
    y = agent.td_target(rewards, torch.zeros(8), torch.zeros(8, OBS), *extra, v)
    torch.testing.assert_close(y[:, :2], 0.9 * values[1, :2].expand(8, 2))


def twins_alike(agent) -> None:
    """Both twins of the critic and of its target the same network (the twin choice is moot)."""
    with torch.no_grad():
        for net in (agent.critic, agent.critic_target):
            for p in net.parameters():
                p[1].copy_(p[0])


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_a_weight_change_moves_the_actor_loss_and_leaves_the_heads_targets(algo):
    agent = decomposed(algo, policy_noise=0.0) if algo == "td3" else decomposed(algo)
    twins_alike(agent)
    batch = make_batch()
    extra = (torch.tensor(0.1),) if algo == "sac" else ()
    targets, actor_values = [], []
    for w in (W_B, W_FULL):
        rewards, v = agent.head_rewards(batch["terms"], w)
        torch.manual_seed(2)
        targets.append(agent.td_target(rewards, batch["terminated"], batch["next_obs"], *extra, v))
        with torch.no_grad():
            torch.manual_seed(2)
            pi = agent.actor(batch["obs"]) if algo == "td3" else agent.actor(batch["obs"])[0]
            q = agent.critic(torch.cat([batch["obs"], pi], 1), member=0)[0]
        actor_values.append((q @ v).mean())
    torch.testing.assert_close(targets[0], targets[1])  # what each head learns: unchanged
    w_gap = (actor_values[1] - actor_values[0]).abs()
    assert w_gap > 1e-3  # the value the actor maximises moved with the weights
    # the scalar critic's target moves with the weights
    scalar = rc_td3.RCTD3(OBS, ACT, LOW, HIGH, rc_td3.Args(gamma=0.9, policy_noise=0.0))
    ys = []
    for w in (W_B, W_FULL):
        rewards, v = scalar.head_rewards(batch["terms"], w)
        ys.append(scalar.td_target(rewards, batch["terminated"], batch["next_obs"], v))
    assert (ys[0] - ys[1]).abs().min() > 0.5


@pytest.mark.parametrize("algo", ["td3", "sac"])
@pytest.mark.parametrize("phase_weights", ["base", "full"])
def test_the_actor_loss_and_fit_loss_weigh_the_heads_with_the_current_weights(algo, phase_weights):
    """With a zero learning rate nothing moves, so J and the actor loss of one update are the
    critic's ``-Q1(s, pi(s)) @ w`` (TD3) / ``-min_j Q_j(s, a~) @ [w, 1]`` (SAC) by hand; in
    phase 0 that is the base weights, not the full ones."""
    w = W_B if phase_weights == "base" else W_FULL
    kw = {"learning_rate": 0.0}
    agent = decomposed(algo, policy_delay=1, **kw) if algo == "td3" else decomposed(algo, **kw)
    batch = make_batch()
    _, v = agent.head_rewards(batch["terms"], w)
    torch.manual_seed(4)
    with torch.no_grad():
        if algo == "td3":
            q = agent.critic(torch.cat([batch["obs"], agent.actor(batch["obs"])], 1), member=0)
            expected = -(q[0] @ v).mean()
        else:  # the update draws the target's next actions first, then the actor's
            agent.actor(batch["next_obs"])
            a, _ = agent.actor(batch["obs"])
            expected = -(agent.critic(torch.cat([batch["obs"], a], 1)) @ v).amin(0).mean()
    torch.manual_seed(4)
    agent.update(batch, w)
    stats = agent.end_iteration()
    assert stats["fit_loss_iter"] == pytest.approx(expected.item(), rel=1e-5, abs=1e-6)
    if algo == "td3":
        assert stats["actor_loss"] == pytest.approx(expected.item(), rel=1e-5, abs=1e-6)


def test_range_head_loss_weighs_each_head_by_its_span():
    spec = RewardSpec(
        terms=("goal", "speed", "effort"),
        base={"goal": 1.0},
        constraint={"speed": 1.0, "effort": 1.0},
        bounds={"goal": (0.0, 100.0, True), "speed": (-1.0, 1.0), "effort": (-0.5, 0.0)},
    )
    spans = term_value_spans(spec, 0.99)
    np.testing.assert_allclose(spans, [100.0, 200.0, 50.0])
    np.testing.assert_allclose(head_loss_weights(spec, 0.99, "range"), [4.0, 1.0, 16.0])
    np.testing.assert_array_equal(head_loss_weights(spec, 0.99, "sum"), np.ones(3))
    dmc = RewardSpec(
        terms=("task", "action"),
        base={"task": 1.0},
        constraint={"action": 1.0},
        bounds={"task": (0.0, 1.0), "action": (-1.0, 0.0)},
    )
    np.testing.assert_array_equal(head_loss_weights(dmc, 0.999, "range"), np.ones(2))
    with pytest.raises(ValueError, match="bounds"):
        head_loss_weights(RewardSpec(("a", "b"), {"a": 1.0}, {"b": 1.0}), 0.99, "range")


def test_range_head_loss_weighs_the_critic_loss():
    agent = decomposed("td3")
    agent.head_loss_weights = torch.tensor([1.0, 0.0, 0.0])  # only the first head counts
    batch = make_batch()
    fixed = {k: v.clone() for k, v in agent.critic.state_dict().items()}
    agent.critic_opt = torch.optim.SGD(agent.critic.parameters(), lr=1.0)
    agent.update(batch, W_FULL)
    last_w = agent.critic.weights[-1]
    # the last layer's columns of heads 1 and 2 get no gradient from a zero weight
    torch.testing.assert_close(last_w[:, :, 1:], fixed["weights.2"][:, :, 1:])
    assert not torch.equal(last_w[:, :, 0], fixed["weights.2"][:, :, 0])


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_a_decomposed_run_records_its_critic_and_resumes_exactly(algo, tmp_path, monkeypatch):
    from tests.agents.test_session import crash_then_resume

    module = ALGOS[algo]
    kw = {"critic": "decomposed", "checkpoint_every": 3}
    module.main(tiny(module, tmp_path, run_name="full", **kw))
    full = read_metrics(tmp_path / "full")
    assert any(r["kind"] == "switch" for r in full)
    crash_then_resume(module, tmp_path, monkeypatch, "part", after_iteration=5, **kw)
    assert deterministic(read_metrics(tmp_path / "part")) == deterministic(full)
    config = json.loads((tmp_path / "part" / "config.json").read_text())
    assert (config["critic"], config["head_loss"]) == ("decomposed", "sum")
    state = torch.load(tmp_path / "part" / "checkpoint.pt", weights_only=True)
    heads = len(config["reward_spec"]["terms"]) + (algo == "sac")  # SAC: + the entropy head
    assert heads >= 2
    assert state["agent"]["critic"]["weights.2"].shape[-1] == heads


def test_a_separate_heads_run_records_its_critic_and_resumes_exactly(tmp_path, monkeypatch):
    from tests.agents.test_session import crash_then_resume

    kw = {"critic": "decomposed-separate", "checkpoint_every": 3}
    rc_sac.main(tiny(rc_sac, tmp_path, run_name="full", **kw))
    crash_then_resume(rc_sac, tmp_path, monkeypatch, "part", after_iteration=5, **kw)
    assert deterministic(read_metrics(tmp_path / "part")) == deterministic(
        read_metrics(tmp_path / "full")
    )
    config = json.loads((tmp_path / "part" / "config.json").read_text())
    assert (config["critic"], config["head_loss"]) == ("decomposed-separate", "sum")
    critic = torch.load(tmp_path / "part" / "checkpoint.pt", weights_only=True)["agent"]["critic"]
    heads = len(config["reward_spec"]["terms"]) + 1  # + the entropy head
    assert critic["weights.0"].shape[0] == 2 * heads  # a stack of hidden layers per twin and head
    assert critic["weights.2"].shape[-1] == 1


@pytest.mark.parametrize("reset", ["weights", "buffer"])
def test_a_decomposed_run_takes_the_reset_ablations_and_the_ramp(reset, tmp_path):
    kw = {"critic": "decomposed", "reset_on_switch": reset, "transition": "ramp"}
    rc_td3.main(tiny(rc_td3, tmp_path, run_name="r", ramp_steps=300, **kw))
    records = read_metrics(tmp_path / "r")
    switch = [r for r in records if r["kind"] == "switch"]
    assert switch and switch[0]["reset_on_switch"] == reset
    ramp = [r["transition"] for r in records if r["kind"] == "iteration"]
    assert ramp[-1] == 1.0 and 0.0 < ramp[-2] < 1.0


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"head_loss": "range"}, "--head-loss is used only with --critic decomposed"),
        ({"critic": "vector"}, "--critic must be one of"),
        ({"critic": "decomposed", "head_loss": "max"}, "--head-loss must be one of"),
    ],
)
def test_bad_critic_flags_fail_before_any_work(kw, match, tmp_path):
    with pytest.raises(ConfigError, match=match):
        rc_td3.main(tiny(rc_td3, tmp_path, run_name="bad", **kw))
    assert not (tmp_path / "bad").exists()
