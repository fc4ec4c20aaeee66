"""The fixed-seed update trace shared by the trace test and its recorder.

Initial networks come from a seeded generator in ``nn.Linear`` layout (weight ``(out, in)``, bias
``(out,)``) for the actor and each critic; batches come from a seeded buffer of Pendulum
transitions. The trace is every update's losses and, every 50 updates, layout-independent
parameter checksums (sums and absolute sums over each network), so any implementation of the same
maths, whatever its parameter layout, must reproduce it.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch

from rc_agents.buffer import TermReplayBuffer
from rc_envs import reward_spec_of

UPDATES = 300
CHECK_EVERY = 50
OBS, ACT, HIDDEN = 3, 1, (256, 256)
SAC_OUT = 2 * ACT


def canonical_layers(seed: int, dims: list[int]) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """(weight (out, in), bias (out,)) per layer, U(-1/sqrt(in), 1/sqrt(in)) from ``seed``."""
    g = torch.Generator().manual_seed(seed)
    layers = []
    for d_in, d_out in zip(dims[:-1], dims[1:], strict=True):
        bound = 1.0 / d_in**0.5
        w = (torch.rand(d_out, d_in, generator=g) * 2 - 1) * bound
        b = (torch.rand(d_out, generator=g) * 2 - 1) * bound
        layers.append((w, b))
    return layers


def canonical_params(algo: str) -> dict[str, list]:
    """Initial actor, Q1 and Q2 layers of the trace."""
    out = ACT if algo == "td3" else SAC_OUT
    return {
        "actor": canonical_layers(1, [OBS, *HIDDEN, out]),
        "q1": canonical_layers(2, [OBS + ACT, *HIDDEN, 1]),
        "q2": canonical_layers(3, [OBS + ACT, *HIDDEN, 1]),
    }


def pendulum_buffer() -> tuple[TermReplayBuffer, np.ndarray]:
    """4000 random-action Pendulum transitions with terms task/action, and the term weights."""
    from tests.agents.toy_envs import PENDULUM

    env = gym.make(PENDULUM)
    spec = reward_spec_of(env)
    buffer = TermReplayBuffer(10_000, env.observation_space.shape, ACT, spec.n_terms)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    for _ in range(4000):
        action = rng.uniform(-2.0, 2.0, size=ACT).astype(np.float32)
        next_obs, _, terminated, truncated, info = env.step(action)
        buffer.add(
            obs,
            action,
            spec.term_vector(info["reward_terms"]),
            terminated,
            next_obs,
            terminated or truncated,
        )
        obs = env.reset()[0] if terminated or truncated else next_obs
    env.close()
    return buffer, spec.weights()


def checksums(modules: dict[str, torch.nn.Module]) -> dict[str, list[float]]:
    """Sum and absolute sum of every parameter of each module (layout-independent)."""
    out = {}
    for name, module in modules.items():
        params = [p.detach().double() for p in module.parameters()]
        out[name] = [float(sum(p.sum() for p in params)), float(sum(p.abs().sum() for p in params))]
    return out


def run_trace(agent, modules: dict[str, torch.nn.Module], algo: str) -> dict:
    """``UPDATES`` updates of ``agent`` on the seeded batches; the per-update losses and checksums."""
    buffer, weights = pendulum_buffer()
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    w = torch.as_tensor(weights, dtype=torch.float32)
    keys = (
        ("critic_loss", "actor_loss")
        if algo == "td3"
        else ("critic_loss", "actor_loss", "fit_loss_iter", "entropy", "alpha")
    )
    losses: dict[str, list] = {k: [] for k in keys}
    sums = []
    for k in range(1, UPDATES + 1):
        agent.update(buffer.sample(128, rng), w)
        metrics = agent.end_iteration()
        for key in keys:
            losses[key].append(metrics[key])
        if k % CHECK_EVERY == 0:
            sums.append(checksums(modules))
    return {"losses": losses, "checksums": sums}
