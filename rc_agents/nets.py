"""Network pieces shared by RC-TD3 and RC-SAC: batched MLPs with a hand-written backward pass,
fused Adam, Polyak updates."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import torch
from torch import nn


class EnsembleMLP(nn.Module):
    """``n`` independent ReLU MLPs evaluated as one batched network, with a hand-written backward.

    Layer ``l`` of member ``k`` is ``h @ weight[l][k] + bias[l][k]``; all members run in one
    ``baddbmm`` per layer (TD3/SAC's twin critics cost about the op count of one; the actors are
    ``n = 1``). Autograd is not involved: ``forward_cached`` keeps every layer's input and
    ``backward`` computes the gradients autograd would, with fewer ops and no graph
    bookkeeping. Each member is initialised exactly like a stack of ``nn.Linear`` layers; outputs and
    gradients equal those of separate ``nn.Linear`` MLPs (``tests/agents/test_nets.py``).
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
        # (weight, bias) per layer, kept as a plain tuple: indexing a ParameterList costs microseconds
        self._params = tuple(zip(self.weights, self.biases, strict=True))
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """Initialise like ``nn.Linear``: U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for weights and biases."""
        with torch.no_grad():
            for w, b in self._params:
                for k in range(self.n):
                    # nn.Linear keeps its weight as (out, in); init that view so the draws match it.
                    nn.init.kaiming_uniform_(w[k].T, a=math.sqrt(5))
                    bound = 1.0 / math.sqrt(w.shape[1])
                    nn.init.uniform_(b[k], -bound, bound)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Outputs of every member, shape ``(n, batch, out_dim)``, for an input ``x`` of shape
        ``(batch, in_dim)`` shared by all members (or ``(n, batch, in_dim)``, one per member)."""
        return self.forward_cached(x)[0]

    def forward_cached(
        self, x: torch.Tensor, member: int | None = None
    ) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """``forward`` plus the cache ``backward`` needs (every layer's input), without autograd.

        ``member=k`` evaluates member ``k`` alone (output shape ``(1, batch, out_dim)``).
        """
        with torch.no_grad():
            layers = self._layers(member)
            n = layers[0][0].shape[0]
            h = x.expand(n, *x.shape) if x.dim() == 2 else x
            cache = []
            for i, (w, b) in enumerate(layers):
                cache.append(h)
                h = torch.baddbmm(b, h, w)
                if i < len(layers) - 1:
                    h = h.relu_()  # in place: the next layer's input is also the ReLU's mask
            return h, cache

    def backward(
        self,
        cache: list[torch.Tensor],
        grad_out: torch.Tensor,
        member: int | None = None,
        weight_grads: bool = True,
        input_columns: slice | None = None,
    ) -> torch.Tensor | None:
        """Backpropagate ``grad_out`` (d loss / d output, shape of the output) through the network.

        The same gradients autograd computes (``tests/agents/test_nets.py``), with no graph, fewer
        ops and no per-node bookkeeping. ``weight_grads=True`` writes d loss / d theta
        into every parameter's ``.grad`` (replacing, not accumulating); ``False`` treats the weights
        as constants, as an actor loss through the critic needs. ``input_columns`` selects the
        input columns whose gradient is returned (shape ``(n, batch, columns)``); ``None`` returns
        nothing and skips the first layer's input gradient.
        """
        if weight_grads and member is not None:
            raise ValueError("weight gradients are written for all members; pass member=None")
        with torch.no_grad():
            layers = self._layers(member)
            g = grad_out
            for i in range(len(layers) - 1, -1, -1):
                w, _ = layers[i]
                if i < len(layers) - 1:
                    g = torch.ops.aten.threshold_backward(g, cache[i + 1], 0)  # ReLU
                if weight_grads:
                    w_param, b_param = self._params[i]
                    w_param.grad = _into(w_param.grad, torch.bmm, cache[i].transpose(1, 2), g)
                    b_param.grad = _into(b_param.grad, torch.sum, g, 1, keepdim=True)
                if i > 0:
                    g = torch.bmm(g, w.transpose(1, 2))
                elif input_columns is not None:
                    return torch.bmm(g, w[:, input_columns].transpose(1, 2))
            return None

    def _layers(self, member: int | None) -> tuple[tuple[torch.Tensor, torch.Tensor], ...]:
        if member is None:
            return self._params
        return tuple((w[member : member + 1], b[member : member + 1]) for w, b in self._params)


def _into(out: torch.Tensor | None, op, *args, **kwargs) -> torch.Tensor:
    """``op(*args)``, written into ``out`` when there is one (no allocation per update)."""
    return op(*args, **kwargs) if out is None else op(*args, **kwargs, out=out)


def critic_step(critic: EnsembleMLP, optimizer, inputs: torch.Tensor, target: torch.Tensor):
    """One optimizer step on L = sum_i MSE(Q_i(inputs), target), the twin-critic loss of TD3 and
    SAC (``target``: shape ``(batch, 1)``); returns L. Its gradient dL/dQ_i = 2 (Q_i - y) / batch
    is backpropagated by ``critic.backward``."""
    q, cache = critic.forward_cached(inputs)  # (n, batch, 1)
    error = q - target
    critic.backward(cache, error * (2.0 / target.shape[0]))
    optimizer.step()
    return error.square().mean((1, 2)).sum()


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
