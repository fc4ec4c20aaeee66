"""The batched MLP and its hand-written backward compute what separate nn.Linear MLPs and autograd do."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from rc_agents.nets import EnsembleMLP, FusedAdam, critic_step, polyak


def separate(ens: EnsembleMLP, k: int) -> nn.Sequential:
    """Member ``k`` of ``ens`` as an ``nn.Linear`` ReLU MLP with copied weights."""
    layers: list[nn.Module] = []
    with torch.no_grad():
        for w, b in zip(ens.weights, ens.biases, strict=True):
            lin = nn.Linear(w.shape[1], w.shape[2])
            lin.weight.copy_(w[k].T)
            lin.bias.copy_(b[k, 0])
            layers += [lin, nn.ReLU()]
    return nn.Sequential(*layers[:-1])


def linears(net: nn.Sequential) -> list[nn.Linear]:
    return [m for m in net if isinstance(m, nn.Linear)]


def test_forward_equals_separate_mlps():
    torch.manual_seed(0)
    ens = EnsembleMLP(2, 23)
    nets = [separate(ens, k) for k in range(2)]
    x = torch.randn(128, 23)
    q = ens(x)
    assert q.shape == (2, 128, 1)
    for k in range(2):
        torch.testing.assert_close(q[k], nets[k](x), rtol=1e-5, atol=1e-5)
    # one input per member, and a single member
    xs = torch.randn(2, 16, 23)
    torch.testing.assert_close(ens(xs)[1], nets[1](xs[1]), rtol=1e-5, atol=1e-5)
    out, _ = ens.forward_cached(x, member=1)
    torch.testing.assert_close(out[0], q[1])


def test_backward_writes_the_autograd_weight_gradients():
    torch.manual_seed(1)
    ens = EnsembleMLP(2, 23, hidden=(64, 32), out_dim=3)
    nets = [separate(ens, k) for k in range(2)]
    x = torch.randn(50, 23)
    upstream = torch.randn(2, 50, 3)
    out, cache = ens.forward_cached(x)
    assert ens.backward(cache, upstream) is None
    for k in range(2):
        (nets[k](x) * upstream[k]).sum().backward()
        for lin, w, b in zip(linears(nets[k]), ens.weights, ens.biases, strict=True):
            torch.testing.assert_close(w.grad[k], lin.weight.grad.T, rtol=1e-4, atol=1e-6)
            torch.testing.assert_close(b.grad[k, 0], lin.bias.grad, rtol=1e-4, atol=1e-6)
    # a second call replaces the gradients in the same buffers, it does not accumulate
    first = [(p.grad, p.grad.clone()) for p in ens.parameters()]
    ens.backward(cache, upstream)
    for p, (buffer, value) in zip(ens.parameters(), first, strict=True):
        assert p.grad is buffer
        torch.testing.assert_close(p.grad, value)


@pytest.mark.parametrize("member", [None, 0, 1])
def test_input_gradient_of_selected_columns_with_constant_weights(member):
    torch.manual_seed(2)
    ens = EnsembleMLP(2, 9)
    x = torch.randn(40, 9, requires_grad=True)
    upstream = torch.randn(2 if member is None else 1, 40, 1)
    out, cache = ens.forward_cached(x.detach(), member=member)
    grad = ens.backward(
        cache, upstream, member=member, weight_grads=False, input_columns=slice(5, None)
    )
    assert grad.shape == (upstream.shape[0], 40, 4)
    assert all(p.grad is None for p in ens.parameters())
    members = range(2) if member is None else [member]
    for j, k in enumerate(members):
        x.grad = None
        (separate(ens, k)(x) * upstream[j]).sum().backward()
        torch.testing.assert_close(grad[j], x.grad[:, 5:], rtol=1e-4, atol=1e-6)


def test_critic_step_is_a_step_on_the_summed_mse():
    torch.manual_seed(4)
    ens = EnsembleMLP(2, 6)
    x, y = torch.randn(32, 6), torch.randn(32, 1)
    nets = [separate(ens, k) for k in range(2)]
    expected = sum(nn.functional.mse_loss(n(x), y) for n in nets)
    expected.backward()

    class Recorder:  # an optimizer that keeps the gradients it is asked to apply
        def step(self):
            self.grads = [p.grad.clone() for p in ens.parameters()]

    opt = Recorder()
    loss = critic_step(ens, opt, x, y)
    torch.testing.assert_close(loss, expected.detach(), rtol=1e-5, atol=1e-6)
    for i, lin in enumerate(linears(nets[0])):
        torch.testing.assert_close(opt.grads[i][0], lin.weight.grad.T, rtol=1e-4, atol=1e-6)


def test_weight_gradients_of_one_member_are_refused():
    ens = EnsembleMLP(2, 3)
    out, cache = ens.forward_cached(torch.randn(4, 3), member=0)
    with pytest.raises(ValueError, match="member=None"):
        ens.backward(cache, torch.ones_like(out), member=0)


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
