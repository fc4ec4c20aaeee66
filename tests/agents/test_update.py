"""The update trains on r_b in phase 0 and on r in phase 1, checked on the computed TD targets."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from rc_agents import rc_sac, rc_td3
from rc_agents.curriculum import RewardCurriculum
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
    np.testing.assert_allclose(reward0[:, 0].numpy(), r_b, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(reward1[:, 0].numpy(), r, rtol=1e-5, atol=1e-5)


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
    target = agent.td_target(reward[:, None], batch["terminated"], batch["next_obs"], torch.ones(1))
    with torch.no_grad():
        a = agent.actor_target(batch["next_obs"])
        a = torch.max(torch.min(a, agent.actor.high), agent.actor.low)
        x = torch.cat([batch["next_obs"], a], 1)
        q1 = agent.critic_target(x, member=0)[0]
        q2 = agent.critic_target(x, member=1)[0]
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
    agent.td_target(torch.zeros(B, 1), batch["terminated"], batch["next_obs"], torch.ones(1))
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
    original = agent.critic.forward

    def spy(x, member=None):
        out = original(x, member)
        if not torch.equal(x[:, OBS:], batch["actions"]):
            # the actor's forward through the critic: TD3 uses Q1 only, SAC both
            assert member == (0 if algo == "td3" else None)
            recorded.append(-out.amin(0).mean().item())
        return out

    agent.critic.forward = spy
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


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_actor_step_computes_no_critic_gradients(algo):
    """The critic is a constant in the actor loss: after an update its gradients are the critic
    loss's alone (checked against a critic step taken by itself)."""
    torch.manual_seed(0)
    agent = make_agent(algo, policy_delay=1) if algo == "td3" else make_agent(algo)
    batch = make_batch()
    w = torch.tensor(SPEC.weights(), dtype=torch.float32)
    grads = []
    original = agent.critic_opt.step

    def spy(*args, **kwargs):
        grads.append([p.grad.clone() for p in agent.critic.parameters()])
        return original(*args, **kwargs)

    agent.critic_opt.step = spy
    agent.update(batch, w)
    after = [p.grad for p in agent.critic.parameters()]
    assert all(torch.equal(a, g) for a, g in zip(after, grads[0], strict=True))
    assert all(p.requires_grad for p in agent.critic.parameters())


def test_optimizers_are_torch_optimizers_in_checkpoints():
    agent = make_agent("sac")
    for opt in (agent.actor_opt, agent.critic_opt, agent.alpha_opt):
        assert isinstance(opt, torch.optim.Adam)
    state = agent.state_dict()
    fresh = make_agent("sac")
    fresh.load_state_dict(state)
    assert fresh.critic_opt.state_dict()["param_groups"] == state["critic_opt"]["param_groups"]


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_float64_action_bounds_train_in_float32(algo):
    # a float64 Box (common in custom envs) must not turn the actor's outputs into float64
    low, high = -np.ones(ACT), np.array([1.0, 3.0])
    if algo == "td3":
        agent = rc_td3.RCTD3(OBS, ACT, low, high, rc_td3.Args(gamma=0.9))
    else:
        agent = rc_sac.RCSAC(OBS, ACT, low, high, rc_sac.Args(gamma=0.9))
    weights = RewardCurriculum(SPEC, mode="off").weights()
    for _ in range(2):
        agent.update(make_batch(), weights)
    assert agent.act(np.zeros(OBS, np.float32)).dtype == np.float32
