"""Network pieces shared by RC-TD3 and RC-SAC: the twin critic as one batched network, Polyak updates."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import torch
from torch import nn


class EnsembleMLP(nn.Module):
    """``n`` independent ReLU MLPs evaluated as one batched network.

    Layer ``l`` of member ``k`` is ``h @ weight[l][k] + bias[l][k]``; all members run in one
    ``baddbmm`` per layer instead of ``n`` separate ``addmm`` calls (TD3/SAC's twin critics cost about
    the op count of one). Each member is initialised exactly like a stack of ``nn.Linear`` layers, and
    ``forward`` equals evaluating the members one by one (``tests/agents/test_nets.py``).
    """

    def __init__(self, n: int, in_dim: int, hidden: Sequence[int] = (256, 256), out_dim: int = 1):
        super().__init__()
        dims = [in_dim, *hidden, out_dim]
        self.n = n
        self.weights = nn.ParameterList(
            nn.Parameter(torch.empty(n, d_in, d_out))
            for d_in, d_out in zip(dims[:-1], dims[1:], strict=True)
        )
        self.biases = nn.ParameterList(nn.Parameter(torch.empty(n, 1, d)) for d in dims[1:])
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """Initialise like ``nn.Linear``: U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for weights and biases."""
        with torch.no_grad():
            for w, b in zip(self.weights, self.biases, strict=True):
                for k in range(self.n):
                    # nn.Linear keeps its weight as (out, in); init that view so the draws match it.
                    nn.init.kaiming_uniform_(w[k].T, a=math.sqrt(5))
                    bound = 1.0 / math.sqrt(w.shape[1])
                    nn.init.uniform_(b[k], -bound, bound)

    def forward(self, x: torch.Tensor, detach: bool = False) -> torch.Tensor:
        """Outputs of every member, shape ``(n, batch, out_dim)``, for an input ``x`` of shape
        ``(batch, in_dim)`` shared by all members.

        ``detach=True`` evaluates with the parameters detached: gradients reach ``x`` only, which is
        what an actor loss needs (the critic's weight gradients would be discarded anyway).
        """
        last = len(self.weights) - 1
        h = x.expand(self.n, *x.shape)
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            if detach:
                w, b = w.detach(), b.detach()
            h = torch.baddbmm(b, h, w)
            if i < last:
                h = h.relu_()  # in place: baddbmm's backward needs its inputs, not its output
        return h

    def member(self, x: torch.Tensor, k: int, detach: bool = False) -> torch.Tensor:
        """Output of member ``k`` alone, shape ``(batch, out_dim)`` (TD3's actor loss needs Q1 only)."""
        last = len(self.weights) - 1
        h = x
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            wk, bk = w[k], b[k]
            if detach:
                wk, bk = wk.detach(), bk.detach()
            h = torch.addmm(bk, h, wk)
            if i < last:
                h = h.relu_()
        return h


def mlp(in_dim: int, out_dim: int, hidden: Sequence[int] = (256, 256)) -> nn.Sequential:
    """A ReLU MLP of ``nn.Linear`` layers (the paper's 2x256)."""
    dims = [in_dim, *hidden]
    layers: list[nn.Module] = []
    for d_in, d_out in zip(dims[:-1], dims[1:], strict=True):
        layers += [nn.Linear(d_in, d_out), nn.ReLU(inplace=True)]
    layers.append(nn.Linear(dims[-1], out_dim))
    return nn.Sequential(*layers)


def reset_linear_layers(module: nn.Module) -> None:
    """Re-initialise every ``nn.Linear`` inside ``module`` with its own default initialisation."""
    for m in module.modules():
        if isinstance(m, nn.Linear):
            m.reset_parameters()


def polyak(target: list[torch.Tensor], source: list[torch.Tensor], tau: float) -> None:
    """``target <- (1 - tau) target + tau source`` for all tensors in one foreach op."""
    with torch.no_grad():
        torch._foreach_lerp_(target, source, tau)


class FusedAdam:
    """Adam (no weight decay, no amsgrad) as one fused kernel call per step.

    The same kernel, state and arithmetic as ``torch.optim.Adam(fused=True)``
    (``tests/agents/test_nets.py`` checks bit-equality), without its per-step Python: grouping the
    tensors by device and dtype, hooks and the state dict lookups cost about twice the kernel at
    2x256 sizes, and an RC-TD3 update makes 1.5 optimizer steps.
    """

    def __init__(self, params, lr: float, betas: tuple[float, float] = (0.9, 0.999), eps=1e-8):
        self.params = list(params)
        self.lr, self.betas, self.eps = float(lr), (float(betas[0]), float(betas[1])), float(eps)
        self.exp_avgs = [torch.zeros_like(p) for p in self.params]
        self.exp_avg_sqs = [torch.zeros_like(p) for p in self.params]
        self.steps = [torch.zeros((), dtype=torch.float32) for _ in self.params]

    @property
    def step_count(self) -> int:
        """Optimizer steps taken (0 for a fresh optimizer)."""
        return int(self.steps[0].item())

    def zero_grad(self, set_to_none: bool = True) -> None:
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self) -> None:
        grads = [p.grad for p in self.params]
        torch._foreach_add_(self.steps, 1)
        torch._fused_adam_(
            self.params,
            grads,
            self.exp_avgs,
            self.exp_avg_sqs,
            [],
            self.steps,
            lr=self.lr,
            beta1=self.betas[0],
            beta2=self.betas[1],
            weight_decay=0.0,
            eps=self.eps,
            amsgrad=False,
            maximize=False,
        )

    def state_dict(self) -> dict:
        return {
            "exp_avgs": [t.clone() for t in self.exp_avgs],
            "exp_avg_sqs": [t.clone() for t in self.exp_avg_sqs],
            "steps": [t.clone() for t in self.steps],
        }

    def load_state_dict(self, state: dict) -> None:
        with torch.no_grad():
            for name in ("exp_avgs", "exp_avg_sqs", "steps"):
                for dst, src in zip(getattr(self, name), state[name], strict=True):
                    dst.copy_(src)


@functools.cache
def _fused_adam_available() -> bool:
    """Whether this torch build has the fused CPU Adam kernel (torch >= 2.4)."""
    try:
        p = torch.zeros(1)
        p.grad = torch.ones(1)
        FusedAdam([p], 1e-3).step()
        return True
    except (AttributeError, RuntimeError, NotImplementedError):
        return False


def adam(params, lr: float) -> FusedAdam | torch.optim.Adam:
    """Adam with the fused CPU kernel (``FusedAdam``), or torch's foreach Adam where it is missing."""
    if _fused_adam_available():
        return FusedAdam(params, lr)
    return torch.optim.Adam(list(params), lr=lr, foreach=True)
