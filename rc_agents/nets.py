"""Network pieces RC-TD3 and RC-SAC share: an MLP, the twin critics as one batched network, Adam,
the Polyak update and the compiled update of ``--compile``. Everything is ordinary autograd, public
``torch.optim`` and public ``torch.compile``."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from typing import TypeVar

import torch
from torch import nn

Fn = TypeVar("Fn", bound=Callable)


def mlp(in_dim: int, hidden: Sequence[int], out_dim: int) -> nn.Sequential:
    """``Linear -> ReLU -> ... -> Linear`` with the given hidden layer sizes (in-place ReLUs:
    a Linear's backward needs its input, not its output, so nothing autograd saves is overwritten)."""
    dims = [in_dim, *hidden]
    layers: list[nn.Module] = []
    for d_in, d_out in zip(dims[:-1], dims[1:], strict=True):
        layers += [nn.Linear(d_in, d_out), nn.ReLU(inplace=True)]
    return nn.Sequential(*layers, nn.Linear(dims[-1], out_dim))


class TwinCritic(nn.Module):
    """``n`` independent ReLU MLPs ``Q_i(x)`` evaluated as one batched network.

    Layer ``l`` of member ``i`` computes ``h @ weight[l][i] + bias[l][i]``; all members run in one
    ``torch.baddbmm`` per layer, so TD3's and SAC's twin critics cost about the ops of one MLP.
    Each member is initialised like a stack of ``nn.Linear`` layers. ``heads`` is the number of
    values a member gives: 1 for a scalar critic, one per reward term for a decomposed one. By
    default the heads share the member's hidden layers (one wider last layer); ``separate=True``
    gives every head hidden layers of its own (``n * heads`` one-output MLPs, still batched), so
    no head's errors shape another head's features, at ``heads`` times the critic's arithmetic.
    """

    def __init__(
        self,
        in_dim: int,
        hidden: Sequence[int] = (256, 256),
        n: int = 2,
        heads: int = 1,
        separate: bool = False,
    ):
        super().__init__()
        if heads < 1:
            raise ValueError(f"a critic needs at least one value head, got {heads}")
        self.n, self.heads, self.separate = n, heads, separate
        stacks, out = (n * heads, 1) if separate else (n, heads)
        dims = [in_dim, *hidden, out]
        self.weights = nn.ParameterList(
            nn.Parameter(torch.empty(stacks, d_in, d_out))
            for d_in, d_out in zip(dims[:-1], dims[1:], strict=True)
        )
        self.biases = nn.ParameterList(nn.Parameter(torch.empty(stacks, 1, d)) for d in dims[1:])
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for weights and biases, as ``nn.Linear`` does."""
        with torch.no_grad():
            for w, b in zip(self.weights, self.biases, strict=True):
                bound = 1.0 / math.sqrt(w.shape[1])
                w.uniform_(-bound, bound)
                b.uniform_(-bound, bound)

    def forward(self, x: torch.Tensor, member: int | None = None) -> torch.Tensor:
        """``Q_i(x)`` of every member, shape ``(n, batch, heads)``, for ``x`` of shape
        ``(batch, in)``; ``member=i`` evaluates member ``i`` alone (shape ``(1, batch, heads)``)."""
        n = self.n if member is None else 1
        per_member = self.heads if self.separate else 1  # stacks of one member, in member order
        first = 0 if member is None else member * per_member
        stacks = n * per_member
        h = x.expand(stacks, *x.shape).contiguous()  # bmm of a stride-0 batch is slower in backward
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            if member is not None:
                w, b = w[first : first + stacks], b[first : first + stacks]
            h = torch.baddbmm(b, h, w)
            if i < last:
                h = torch.relu_(h)  # in place: baddbmm's backward does not need its output
        if self.separate:  # (n * heads, batch, 1) -> (n, batch, heads)
            h = h.view(n, self.heads, -1).transpose(1, 2)
        return h


def adam(params: Iterable[nn.Parameter], lr: float) -> torch.optim.Adam:
    """``torch.optim.Adam`` with the fused kernel where the build supports it on the parameters'
    device, else the foreach implementation (same arithmetic, same ``state_dict`` format; load it
    with :func:`load_optimizer`)."""
    params = list(params)
    try:
        return torch.optim.Adam(params, lr=lr, fused=True)
    except RuntimeError:  # fused Adam is not supported for this device/dtype in this build
        return torch.optim.Adam(params, lr=lr, foreach=True)


def reset_optimizer(opt: torch.optim.Optimizer) -> None:
    """Adam's moments and step counts back to zero, in place: the state a fresh ``torch.optim.Adam``
    of the same parameters starts from, so the next step is a first step (bit for bit), while a
    compiled update keeps the optimizer it was compiled against."""
    for state in opt.state.values():
        for value in state.values():
            if isinstance(value, torch.Tensor):
                value.zero_()


def load_optimizer(opt: torch.optim.Optimizer, state: dict) -> None:
    """``opt.load_state_dict(state)`` that keeps ``opt``'s own ``fused`` / ``foreach`` choice:
    torch restores the saved groups' options, so a checkpoint written where fused Adam ran would
    otherwise turn it on where this build or device has no fused kernel."""
    kernels = [{k: g[k] for k in ("fused", "foreach") if k in g} for g in opt.param_groups]
    opt.load_state_dict(state)
    for group, kernel in zip(opt.param_groups, kernels, strict=True):
        group.update(kernel)


@torch.no_grad()
def polyak(target: nn.Module, source: nn.Module, tau: float) -> None:
    """``target <- (1 - tau) target + tau source``, parameter by parameter."""
    for t, s in zip(target.parameters(), source.parameters(), strict=True):
        t.lerp_(s, tau)


def compiled(fn: Fn, enabled: bool) -> Fn:
    """``fn`` compiled by ``torch.compile`` when ``enabled`` (``--compile``), else ``fn`` itself.

    Shapes are static (``dynamic=False``: every batch has ``batch_size`` rows) and random numbers
    come from torch's generator as in eager mode (inductor's ``fallback_random``), so a compiled
    update draws eager's noise, matches it up to rounding and resumes exactly from a checkpoint's
    generator state. Dynamo splits ``fn`` where it cannot trace (``zero_grad``, ``backward``,
    ``requires_grad_``, the fused Adam kernel, which runs as in eager mode) and compiles the
    pieces between; the backward pass of each compiled loss is compiled with it.
    """
    if not enabled:
        return fn
    return torch.compile(fn, dynamic=False, options={"fallback_random": True})
