"""The update trains on r_b in phase 0 and on r in phase 1, checked on the computed TD targets."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from rc_agents import rc_sac, rc_td3
from rc_agents.curriculum import RewardCurriculum
from rc_agents.nets import polyak
from rc_envs import RewardSpec

SPEC = RewardSpec(
    terms=("task", "action", "smooth"),
    base={"task": 1.0},
    constraint={"action": 1.0, "smooth": 0.5},
    w_c=2.0,
)
OBS, ACT, B = 5, 2, 64


def make_agent(algo: str, **kw):
    low, high = -np.ones(ACT, np.float32), np.array([1.0, 3.0], np.float32)
    if algo == "td3":
        args = rc_td3.Args(gamma=0.9, **kw)
        return rc_td3.RCTD3(OBS, ACT, low, high, args)
    return rc_sac.RCSAC(OBS, ACT, low, high, rc_sac.Args(gamma=0.9, **kw))


def make_batch(terminated_every: int = 3) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    terms = torch.randn(B, 3, generator=g)
    terms[:, 1:] = (
        -2.0 - terms[:, 1:].abs()
    )  # constraint terms far from zero, so r_b and r differ on every sample
    return {
        "obs": torch.randn(B, OBS, generator=g),
        "actions": torch.rand(B, ACT, generator=g) * 2 - 1,
        "terms": terms,
        "terminated": (torch.arange(B) % terminated_every == 0).float(),
        "next_obs": torch.randn(B, OBS, generator=g),
    }


def spy_targets(agent) -> list[torch.Tensor]:
    seen: list[torch.Tensor] = []
    original = agent.td_target

    def spy(reward, terminated, next_obs, *rest):
        out = original(reward, terminated, next_obs, *rest)
        seen.append((reward.clone(), out.clone()))
        return out

    agent.td_target = spy
    return seen


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_targets_use_base_reward_in_phase_0_and_full_reward_in_phase_1(algo):
    torch.manual_seed(0)
    agent = make_agent(algo)
    curriculum = RewardCurriculum(SPEC, mode="static", switch_step=1)
    batch = make_batch()
    terms = batch["terms"].double().numpy()
    r_b, r = terms @ SPEC.base_weights(), terms @ SPEC.weights()
    assert np.abs(r_b - r).min() > 0.5

    seen = spy_targets(agent)
    agent.update(batch, curriculum.weights())
    curriculum.observe(1, None)
    agent.update(batch, curriculum.weights())
    (reward0, _), (reward1, _) = seen
    np.testing.assert_allclose(reward0.numpy(), r_b, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(reward1.numpy(), r, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_target_with_gamma_zero_is_the_curriculum_reward(algo):
    torch.manual_seed(0)
    agent = make_agent(algo)
    agent.args.gamma = 0.0
    seen = spy_targets(agent)
    batch = make_batch()
    for phase, weights in enumerate((SPEC.base_weights(), SPEC.weights())):
        agent.update(batch, torch.tensor(weights, dtype=torch.float32))
        _, target = seen[phase]
        expected = batch["terms"].double().numpy() @ weights
        np.testing.assert_allclose(target[:, 0].numpy(), expected, rtol=1e-5, atol=1e-5)


def test_td3_target_matches_hand_computation_and_stops_at_termination_only():
    torch.manual_seed(0)
    agent = make_agent("td3", policy_noise=0.0)  # deterministic target action
    batch = make_batch()
    reward = batch["terms"] @ torch.tensor(SPEC.weights(), dtype=torch.float32)
    target = agent.td_target(reward, batch["terminated"], batch["next_obs"])
    with torch.no_grad():
        a = agent.actor_target(batch["next_obs"])
        a = torch.max(torch.min(a, agent.actor.high), agent.actor.low)
        x = torch.cat([batch["next_obs"], a], 1)
        q1 = agent.critic_target.forward_cached(x, member=0)[0][0]
        q2 = agent.critic_target.forward_cached(x, member=1)[0][0]
        expected = reward[:, None] + 0.9 * (1 - batch["terminated"])[:, None] * torch.min(q1, q2)
    torch.testing.assert_close(target, expected, rtol=1e-5, atol=1e-5)
    done = batch["terminated"].bool()
    torch.testing.assert_close(target[done, 0], reward[done])  # no bootstrap after termination


def test_td3_target_actions_are_clamped_per_dimension():
    """cleanrl #196: the clamp must use the whole low/high vectors (here high = [1, 3])."""
    torch.manual_seed(0)
    agent = make_agent("td3", policy_noise=10.0, noise_clip=10.0)
    captured = {}
    original = agent.critic_target.forward

    def spy(x):
        captured["actions"] = x[:, OBS:].clone()
        return original(x)

    agent.critic_target.forward = spy
    batch = make_batch()
    agent.td_target(torch.zeros(B), batch["terminated"], batch["next_obs"])
    a = captured["actions"]
    assert a[:, 0].max() <= 1.0 and a[:, 1].max() <= 3.0
    assert a[:, 1].max() > 1.0  # the second dimension reaches beyond high[0]


def test_sac_alpha_starts_at_alpha_init_and_is_clipped_at_alpha_min():
    torch.manual_seed(0)
    assert make_agent("sac").target_entropy == -ACT  # default: -dim(A)
    # a target entropy far below the policy's drives alpha down to its floor
    agent = make_agent("sac", alpha_min=0.5, learning_rate=0.1, target_entropy=-100.0)
    assert agent.alpha == pytest.approx(1.0)
    batch = make_batch()
    w = torch.tensor(SPEC.weights(), dtype=torch.float32)
    for _ in range(50):
        agent.update(batch, w)
    assert agent.alpha == pytest.approx(0.5)


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_fit_loss_is_the_actor_loss_without_entropy(algo):
    """TD3: -Q1(s, pi(s)); SAC: -min_i Q_i(s, a~), no entropy term; one value per actor update."""
    torch.manual_seed(0)
    agent = make_agent(algo, policy_delay=1) if algo == "td3" else make_agent(algo)
    recorded = []
    original = agent.critic.forward_cached

    def spy(x, member=None):
        out, cache = original(x, member)
        if x.shape[1] == OBS + ACT and not torch.equal(x[:, OBS:], batch["actions"]):
            # the actor's forward through the critic: TD3 uses Q1 only, SAC both
            assert member == (0 if algo == "td3" else None)
            recorded.append(-out.amin(0).mean().item())
        return out, cache

    agent.critic.forward_cached = spy
    batch = make_batch()
    w = torch.tensor(SPEC.weights(), dtype=torch.float32)
    for _ in range(3):
        agent.update(batch, w)
    metrics = agent.end_iteration()
    assert len(recorded) == 3
    assert agent.fit_loss() == pytest.approx(np.mean(recorded), rel=1e-5)
    if algo == "sac":
        assert metrics["actor_loss"] != pytest.approx(metrics["fit_loss_iter"])  # entropy term
    assert agent.end_iteration()["updates"] == 3
    assert agent.fit_loss() is None  # an iteration without actor updates offers no fit loss


def test_td3_policy_delay_updates_actor_every_second_step():
    torch.manual_seed(0)
    agent = make_agent("td3")
    batch = make_batch()
    w = torch.tensor(SPEC.weights(), dtype=torch.float32)
    before = [p.clone() for p in agent.actor.parameters()]
    agent.update(batch, w)
    assert all(torch.equal(a, b) for a, b in zip(before, agent.actor.parameters(), strict=True))
    agent.update(batch, w)
    assert not all(torch.equal(a, b) for a, b in zip(before, agent.actor.parameters(), strict=True))


def autograd_mlp(net, x, member=None, constant=False):
    """``net``'s forward on autograd (the reference for its hand-written backward)."""
    pairs = list(zip(net.weights, net.biases, strict=True))
    h = x.expand(net.n if member is None else 1, *x.shape)
    for i, (w, b) in enumerate(pairs):
        if member is not None:
            w, b = w[member : member + 1], b[member : member + 1]
        if constant:
            w, b = w.detach(), b.detach()
        h = torch.baddbmm(b, h, w)
        if i < len(pairs) - 1:
            h = h.relu()
    return h


def autograd_step(loss, module, opt):
    params = list(module.parameters())
    for p, g in zip(params, torch.autograd.grad(loss, params), strict=True):
        p.grad = g
    opt.step()


def reference_td3_update(agent, batch, weights):
    """RC-TD3's update written with autograd losses (the textbook form)."""
    obs, a = batch["obs"], agent.args
    target = agent.td_target(batch["terms"] @ weights, batch["terminated"], batch["next_obs"])
    q = autograd_mlp(agent.critic, torch.cat([obs, batch["actions"]], 1))
    autograd_step((q - target).pow(2).mean((1, 2)).sum(), agent.critic, agent.critic_opt)
    agent.updates += 1
    if agent.updates % a.policy_delay == 0:
        pi = torch.tanh(autograd_mlp(agent.actor.net, obs)[0]) * agent.actor.action_scale
        pi = pi + agent.actor.action_bias
        q1 = autograd_mlp(agent.critic, torch.cat([obs, pi], 1), member=0, constant=True)
        autograd_step(-q1.mean(), agent.actor, agent.actor_opt)
        polyak(*agent._pairs, a.tau)


def reference_sac_update(agent, batch, weights):
    """RC-SAC's update written with autograd losses (the textbook form)."""
    obs, a = batch["obs"], agent.args
    alpha = agent.log_alpha.detach().exp()
    reward = batch["terms"] @ weights
    target = agent.td_target(reward, batch["terminated"], batch["next_obs"], alpha)
    q = autograd_mlp(agent.critic, torch.cat([obs, batch["actions"]], 1))
    autograd_step((q - target).pow(2).mean((1, 2)).sum(), agent.critic, agent.critic_opt)
    pi = agent.actor.sample_from(autograd_mlp(agent.actor.net, obs)[0])
    logp = pi.logp
    q_pi = autograd_mlp(agent.critic, torch.cat([obs, pi.action], 1), constant=True).amin(0)
    autograd_step((alpha * logp - q_pi).mean(), agent.actor, agent.actor_opt)
    log_alpha = agent.log_alpha.detach().requires_grad_()
    alpha_loss = (-log_alpha.exp() * (logp.detach() + agent.target_entropy)).mean()
    agent.log_alpha.grad = torch.autograd.grad(alpha_loss, log_alpha)[0]
    agent.alpha_opt.step()
    with torch.no_grad():
        agent.log_alpha.clamp_(min=agent.log_alpha_min)
    polyak(*agent._pairs, a.tau)


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_update_equals_the_autograd_update(algo):
    """The hand-written backward passes give the parameters the textbook autograd update gives."""
    torch.manual_seed(0)
    agent = make_agent(algo)
    reference = copy.deepcopy(agent)
    initial = agent.actor.net.weights[1].detach().clone()
    reference_update = reference_td3_update if algo == "td3" else reference_sac_update
    w = torch.tensor(SPEC.weights(), dtype=torch.float32)
    for step in range(4):
        batch = make_batch(terminated_every=3 + step)
        torch.manual_seed(100 + step)  # the same target and policy noise for both
        agent.update(batch, w)
        torch.manual_seed(100 + step)
        reference_update(reference, batch, w)
    state, expected = agent.state_dict(), reference.state_dict()
    for net in ("actor", "critic", "critic_target") + (("actor_target",) if algo == "td3" else ()):
        for name, value in state[net].items():
            torch.testing.assert_close(value, expected[net][name], rtol=1e-4, atol=1e-6, msg=name)
    if algo == "sac":
        torch.testing.assert_close(agent.log_alpha, reference.log_alpha, rtol=1e-5, atol=1e-7)
    assert not torch.equal(state["actor"]["net.weights.1"], initial)  # the actor did step


def test_sac_policy_head_backward_equals_autograd():
    torch.manual_seed(3)
    actor = make_agent("sac").actor
    out = (torch.randn(B, 2 * ACT) * 3).requires_grad_()  # large values reach the tanh tails
    grad_action = torch.randn(B, ACT)
    torch.manual_seed(4)
    pi = actor.sample_from(out)
    (expected,) = torch.autograd.grad(0.7 * pi.logp.sum() + (pi.action * grad_action).sum(), out)
    with torch.no_grad():
        torch.manual_seed(4)
        got = actor.backward(actor.sample_from(out), torch.tensor(0.7), grad_action)
    torch.testing.assert_close(got, expected, rtol=1e-4, atol=1e-5)
