"""The batched twin critic computes exactly what two separate MLPs compute."""

from __future__ import annotations

import torch
from torch import nn

from rc_agents.nets import EnsembleMLP, FusedAdam, mlp, polyak


def separate(ens: EnsembleMLP, k: int) -> nn.Sequential:
    """Member ``k`` of ``ens`` as an ``nn.Linear`` MLP with copied weights."""
    dims = [ens.weights[0].shape[1]] + [w.shape[2] for w in ens.weights]
    net = mlp(dims[0], dims[-1], dims[1:-1])
    linears = [m for m in net if isinstance(m, nn.Linear)]
    with torch.no_grad():
        for lin, w, b in zip(linears, ens.weights, ens.biases, strict=True):
            lin.weight.copy_(w[k].T)
            lin.bias.copy_(b[k, 0])
    return net


def test_forward_and_gradients_equal_two_separate_mlps():
    torch.manual_seed(0)
    ens = EnsembleMLP(2, 23)
    nets = [separate(ens, k) for k in range(2)]
    x = torch.randn(128, 23)
    y = torch.randn(128, 1)
    q = ens(x)
    assert q.shape == (2, 128, 1)
    for k in range(2):
        torch.testing.assert_close(q[k], nets[k](x), rtol=1e-5, atol=1e-5)
    # the fused loss MSE(Q1) + MSE(Q2) gives each member its own MSE gradient
    (q - y).pow(2).mean((1, 2)).sum().backward()
    for k in range(2):
        nn.functional.mse_loss(nets[k](x), y).backward()
        linears = [m for m in nets[k] if isinstance(m, nn.Linear)]
        for lin, w, b in zip(linears, ens.weights, ens.biases, strict=True):
            torch.testing.assert_close(w.grad[k], lin.weight.grad.T, rtol=1e-4, atol=1e-6)
            torch.testing.assert_close(b.grad[k, 0], lin.bias.grad, rtol=1e-4, atol=1e-6)


def test_member_and_detached_forward():
    torch.manual_seed(1)
    ens = EnsembleMLP(2, 7)
    x = torch.randn(16, 7, requires_grad=True)
    torch.testing.assert_close(ens.member(x, 1), ens(x)[1], rtol=1e-5, atol=1e-6)
    ens.member(x, 0, detach=True).sum().backward()
    assert x.grad is not None and x.grad.abs().sum() > 0
    assert all(p.grad is None for p in ens.parameters())


def test_init_matches_nn_linear_bounds_and_members_differ():
    torch.manual_seed(2)
    ens = EnsembleMLP(2, 100)
    for w, b in zip(ens.weights, ens.biases, strict=True):
        bound = 1 / w.shape[1] ** 0.5
        assert w.abs().max() <= bound and b.abs().max() <= bound
        assert w.abs().max() > 0.9 * bound  # uniform over the whole range
        assert not torch.equal(w[0], w[1])


def test_polyak_is_a_lerp():
    target, source = [torch.zeros(3), torch.ones(2)], [torch.ones(3), torch.full((2,), 3.0)]
    polyak(target, source, 0.25)
    assert target[0].tolist() == [0.25] * 3 and target[1].tolist() == [1.5] * 2


def test_fused_adam_is_bit_identical_to_torch_adam():
    torch.manual_seed(3)
    a = [torch.randn(4, 5, requires_grad=True), torch.randn(5, requires_grad=True)]
    b = [p.detach().clone().requires_grad_(True) for p in a]
    ours, ref = FusedAdam(a, lr=3e-4), torch.optim.Adam(b, lr=3e-4, fused=True)
    for step in range(5):
        g = [torch.randn_like(p) for p in a]
        for p, q, gi in zip(a, b, g, strict=True):
            p.grad, q.grad = gi.clone(), gi.clone()
        ours.step()
        ref.step()
        if step == 2:  # a checkpoint round trip mid-way changes nothing
            restored = FusedAdam(a, lr=3e-4)
            restored.load_state_dict(ours.state_dict())
            ours = restored
    for p, q in zip(a, b, strict=True):
        assert torch.equal(p, q)
    assert ours.step_count == 5
