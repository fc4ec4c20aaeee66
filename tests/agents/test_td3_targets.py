"""RC-TD3's target networks: the smoothing noise is scaled to each action dimension's half-range,
and both targets take a Polyak step on the delayed (actor) updates only."""

from __future__ import annotations

import numpy as np
import torch

from rc_agents import rc_td3

OBS, B = 3, 4096
LOW, HIGH = np.array([-1.0, -1.0], np.float32), np.array([1.0, 3.0], np.float32)  # scale 1, 2


def test_target_smoothing_noise_is_scaled_per_dimension():
    torch.manual_seed(0)
    args = rc_td3.Args(gamma=0.9, hidden=(16, 16), policy_noise=0.2, noise_clip=0.5)
    agent = rc_td3.RCTD3(OBS, 2, LOW, HIGH, args)
    last = agent.actor_target.net[-1]
    with torch.no_grad():  # pi_targ(s') = the Box centre (0, 1): no clamping below
        last.weight.zero_()
        last.bias.zero_()
    seen = {}
    forward = agent.critic_target.forward

    def spy(x):
        seen["x"] = x.clone()
        return forward(x)

    agent.critic_target.forward = spy
    agent.td_target(torch.zeros(B, 1), torch.zeros(B), torch.randn(B, OBS), torch.ones(1))
    noise = seen["x"][:, OBS:] - torch.tensor([0.0, 1.0])
    # N(0, 0.2) clipped at 0.5, times the half-range (1, 2) of each dimension
    torch.testing.assert_close(noise.std(0), torch.tensor([0.2, 0.4]), rtol=0.05, atol=0)
    assert noise[:, 0].abs().max() <= 0.5 + 1e-6 and noise[:, 1].abs().max() <= 1.0 + 1e-6
    assert noise[:, 1].abs().max() > 0.9


def test_both_targets_move_by_polyak_on_delayed_steps_only():
    torch.manual_seed(0)
    args = rc_td3.Args(gamma=0.9, hidden=(16, 16), tau=0.1, policy_delay=2)
    agent = rc_td3.RCTD3(OBS, 2, LOW, HIGH, args)
    batch = {
        "obs": torch.randn(32, OBS),
        "actions": torch.rand(32, 2) * 2 - 1,
        "terms": torch.randn(32, 2),
        "terminated": torch.zeros(32),
        "next_obs": torch.randn(32, OBS),
    }
    weights = torch.tensor([1.0, 0.5])

    def params(module):
        return [p.detach().clone() for p in module.state_dict().values()]

    targets0 = params(agent.actor_target), params(agent.critic_target)
    agent.update(batch, weights)  # critic step only
    assert all(map(torch.equal, params(agent.actor_target), targets0[0]))
    assert all(map(torch.equal, params(agent.critic_target), targets0[1]))
    agent.update(batch, weights)  # critic and actor step, then both targets
    for target, online, before in (
        (agent.actor_target, agent.actor, targets0[0]),
        (agent.critic_target, agent.critic, targets0[1]),
    ):
        expected = [0.9 * b + 0.1 * o for b, o in zip(before, params(online), strict=True)]
        for got, want in zip(params(target), expected, strict=True):
            torch.testing.assert_close(got, want)
        assert not all(map(torch.equal, params(target), before))
