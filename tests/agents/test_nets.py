"""The shared network pieces: the batched twin critic equals separate nn.Linear MLPs (outputs and
autograd gradients), Adam is torch's own optimizer, Polyak is a lerp."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from rc_agents.nets import TwinCritic, adam, load_optimizer, mlp, polyak


def separate(critic: TwinCritic, k: int) -> nn.Sequential:
    """Member ``k`` of ``critic`` as an ``nn.Linear`` ReLU MLP with copied weights."""
    layers: list[nn.Module] = []
    with torch.no_grad():
        for w, b in zip(critic.weights, critic.biases, strict=True):
            lin = nn.Linear(w.shape[1], w.shape[2])
            lin.weight.copy_(w[k].T)
            lin.bias.copy_(b[k, 0])
            layers += [lin, nn.ReLU()]
    return nn.Sequential(*layers[:-1])


def test_forward_and_gradients_equal_separate_mlps():
    torch.manual_seed(0)
    critic = TwinCritic(7, hidden=(32, 16))
    x = torch.randn(5, 7)
    out = critic(x)
    assert out.shape == (2, 5, 1)
    refs = [separate(critic, k) for k in range(2)]
    for k, ref in enumerate(refs):
        torch.testing.assert_close(out[k], ref(x))
        torch.testing.assert_close(critic(x, member=k)[0], ref(x))
    (out.square().sum()).backward()
    for ref in refs:
        ref(x).square().sum().backward()
    for layer, (w, b) in enumerate(zip(critic.weights, critic.biases, strict=True)):
        for k, ref in enumerate(refs):
            lin = [m for m in ref if isinstance(m, nn.Linear)][layer]
            torch.testing.assert_close(w.grad[k], lin.weight.grad.T)
            torch.testing.assert_close(b.grad[k, 0], lin.bias.grad)


def test_frozen_critic_passes_gradients_to_its_input_only():
    torch.manual_seed(1)
    critic = TwinCritic(4)
    x = torch.randn(3, 4, requires_grad=True)
    critic.requires_grad_(False)
    critic(x, member=0).sum().backward()
    assert x.grad is not None and x.grad.abs().sum() > 0
    assert all(p.grad is None for p in critic.parameters())


def test_init_matches_nn_linear_bounds_and_members_differ():
    torch.manual_seed(2)
    critic = TwinCritic(100)
    for w, b in zip(critic.weights, critic.biases, strict=True):
        bound = 1 / w.shape[1] ** 0.5
        assert w.abs().max() <= bound and b.abs().max() <= bound
        assert w.abs().max() > 0.9 * bound  # uniform over the whole range
        assert not torch.equal(w[0], w[1])


def test_mlp_layer_sizes():
    net = mlp(3, (8, 9, 10), 2)
    sizes = [(m.in_features, m.out_features) for m in net if isinstance(m, nn.Linear)]
    assert sizes == [(3, 8), (8, 9), (9, 10), (10, 2)]
    assert sum(isinstance(m, nn.ReLU) for m in net) == 3


def test_polyak_is_a_lerp():
    target, source = nn.Linear(2, 3), nn.Linear(2, 3)
    with torch.no_grad():
        for p in target.parameters():
            p.zero_()
        for p in source.parameters():
            p.fill_(2.0)
    polyak(target, source, 0.25)
    assert all(torch.equal(p, torch.full_like(p, 0.5)) for p in target.parameters())


def test_adam_is_a_torch_optimizer_that_schedulers_accept():
    p = nn.Parameter(torch.ones(3))
    opt = adam([p], lr=0.1)
    assert isinstance(opt, torch.optim.Adam)
    assert opt.defaults["fused"] or opt.defaults["foreach"]
    scheduler = torch.optim.lr_scheduler.LinearLR(
        opt, start_factor=1.0, end_factor=0.5, total_iters=2
    )
    p.grad = torch.ones(3)
    opt.step()
    scheduler.step()
    assert opt.param_groups[0]["lr"] == pytest.approx(0.075)
    state = opt.state_dict()
    fresh = torch.optim.Adam([nn.Parameter(torch.ones(3))], lr=0.1, foreach=True)
    fresh.load_state_dict(state)  # fused and foreach Adam share one state format
    assert torch.equal(fresh.state_dict()["state"][0]["exp_avg"], state["state"][0]["exp_avg"])


def test_load_optimizer_keeps_the_loading_optimizers_kernel():
    params = [torch.nn.Parameter(torch.ones(3))]
    fused = torch.optim.Adam(params, lr=1e-3, fused=True)
    params[0].grad = torch.ones(3)
    fused.step()
    other = torch.optim.Adam([torch.nn.Parameter(torch.ones(3))], lr=1e-3, foreach=True)
    load_optimizer(other, fused.state_dict())
    assert other.param_groups[0]["foreach"] is True and not other.param_groups[0]["fused"]
    assert torch.equal(other.state_dict()["state"][0]["exp_avg"], fused.state[params[0]]["exp_avg"])
