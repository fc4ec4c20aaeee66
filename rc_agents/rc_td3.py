"""RC-TD3: TD3 (Fujimoto et al., 2018) with the two-phase reward curriculum (Freitag et al., Sec. III-B).

    python -m rc_agents.rc_td3 --env-id rc_envs/walker-run-v0 --total-timesteps 2000000 --seed 1
    python -m rc_agents.rc_td3 --env-id rc_envs/cartpole-swingup-v0 --curriculum static \
        --switch-step 250000
    python -m rc_agents.rc_td3 --resume runs/<run_name>

Each iteration collects ``steps_per_iter`` env steps, offers the curriculum the mean fit loss
``J = -Q1(s, pi(s))`` of the previous iteration's actor updates, then runs as many gradient steps on
``r_cr = terms @ curriculum.weights()`` (r_b in phase 0, r in phase 1; Algorithm 1).

Per-family defaults (when the flag is not given): gamma 0.999 on "dmc", 0.99 otherwise; switch
threshold -50 on "dmc", -6 on "robot"; exploration noise annealed 0.9 -> 0.1 over T/2 on "robot".
The env, buffer, curriculum, logs and checkpoints live in ``rc_agents.session``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from rc_agents.config import ConfigError, TrainArgs, cli
from rc_agents.nets import EnsembleMLP, adam, critic_step, polyak
from rc_agents.session import Session


@dataclass
class Args(TrainArgs):
    """RC-TD3 flags (the shared ones are in ``rc_agents.config.TrainArgs``)."""

    policy_noise: float = 0.2
    """sigma~: std of the target policy smoothing noise, in units of the action half-range."""
    noise_clip: float = 0.5
    """c: the target policy smoothing noise is clipped to [-c, c] (action half-range units)."""
    exploration_noise: float = 0.1
    """sigma: std of the Gaussian exploration noise (its final value when annealed)."""
    exploration_noise_start: float | None = None
    """sigma at step 0, annealed linearly to --exploration-noise (default: 0.9 on the robot family;
    otherwise no annealing)."""
    exploration_anneal_fraction: float = 0.5
    """fraction of --total-timesteps over which the exploration noise is annealed."""
    policy_delay: int = 2
    """actor and target networks are updated every this many critic updates."""


# Per-family defaults of the flags that are None above (key None: envs of no known family).
DEFAULTS = {
    "gamma": {"dmc": 0.999, None: 0.99},
    "switch_threshold": {"dmc": -50.0, "robot": -6.0},
    "exploration_noise_start": {"robot": 0.9},
}


def check_args(args: Args, env) -> None:
    """Validate the TD3 flags."""
    for name in ("policy_noise", "noise_clip", "exploration_noise"):
        if not getattr(args, name) >= 0:
            raise ConfigError(f"--{name.replace('_', '-')} must be non-negative")
    if args.exploration_noise_start is not None and not args.exploration_noise_start >= 0:
        raise ConfigError("--exploration-noise-start must be non-negative")
    if not 0 <= args.exploration_anneal_fraction <= 1:
        raise ConfigError("--exploration-anneal-fraction must be in [0, 1]")
    if args.policy_delay < 1:
        raise ConfigError(f"--policy-delay must be >= 1, got {args.policy_delay}")


class Actor(nn.Module):
    """Deterministic policy: tanh MLP rescaled to the action Box."""

    def __init__(self, obs_dim: int, action_dim: int, low: np.ndarray, high: np.ndarray):
        super().__init__()
        self.net = EnsembleMLP(1, obs_dim, out_dim=action_dim)  # one member: the same MLP code
        low_t, high_t = torch.as_tensor(low), torch.as_tensor(high)
        self.register_buffer("action_scale", (high_t - low_t) / 2)
        self.register_buffer("action_bias", (high_t + low_t) / 2)
        self.register_buffer("low", low_t)
        self.register_buffer("high", high_t)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.net(obs)[0]) * self.action_scale + self.action_bias


class RCTD3:
    """The networks, optimizers and update of RC-TD3."""

    def __init__(self, obs_dim: int, action_dim: int, low: np.ndarray, high: np.ndarray, args):
        self.args = args
        self.action_columns = slice(obs_dim, None)  # where the action sits in the critic's input
        self.actor = Actor(obs_dim, action_dim, low, high)
        self.critic = EnsembleMLP(2, obs_dim + action_dim)  # Q1 and Q2 as one batched network
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_target = copy.deepcopy(self.critic)
        self._make_optimizers()
        self._pairs = (
            list(self.critic_target.parameters()) + list(self.actor_target.parameters()),
            list(self.critic.parameters()) + list(self.actor.parameters()),
        )
        self._noise_scale = self.actor.action_scale.numpy().astype(np.float64)
        self.updates = 0
        self._last_fit: float | None = None
        self._reset_stats()

    def _make_optimizers(self) -> None:
        self.actor_opt = adam(self.actor.parameters(), self.args.learning_rate)
        self.critic_opt = adam(self.critic.parameters(), self.args.learning_rate)

    def _reset_stats(self) -> None:
        # Accumulated on-device: no host sync per update, one .item() per iteration.
        self._fit_sum, self._fit_n = torch.zeros(()), 0
        self._critic_sum, self._critic_n = torch.zeros(()), 0

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic action pi(s)."""
        return self.actor(torch.as_tensor(obs, dtype=torch.float32)[None])[0].numpy()

    def explore(self, obs: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
        """pi(s) + N(0, sigma * scale), clipped to the Box (Algorithm 1, TD3 branch)."""
        a = self.act(obs) + rng.normal(0.0, sigma * self._noise_scale)
        return np.clip(a, self.actor.low.numpy(), self.actor.high.numpy()).astype(np.float32)

    def update(self, batch: dict[str, torch.Tensor], weights: torch.Tensor) -> None:
        """One gradient step on r_cr = terms @ weights (Eq. 2), computed on the sampled batch."""
        reward = batch["terms"] @ weights
        self.update_on_reward(
            batch["obs"], batch["actions"], reward, batch["terminated"], batch["next_obs"]
        )

    @torch.no_grad()
    def update_on_reward(self, obs, actions, reward, terminated, next_obs) -> None:
        """The TD3 update for given rewards (shape ``(batch,)``).

        Gradients are backpropagated through the MLPs by ``EnsembleMLP.backward`` (the same
        gradients as autograd, with fewer ops and no graph); the loss derivatives are written out.
        """
        a = self.args
        batch = obs.shape[0]
        target = self.td_target(reward, terminated, next_obs)
        # Critic: L = MSE(Q1, y) + MSE(Q2, y).
        self._critic_sum += critic_step(
            self.critic, self.critic_opt, torch.cat([obs, actions], 1), target
        )
        self._critic_n += 1
        self.updates += 1
        if self.updates % a.policy_delay == 0:
            # Actor: J = -mean Q1(s, pi(s)) with pi(s) = tanh(u) * scale + bias, u the actor MLP's
            # output; the critic's weights are constants here (only the actor steps).
            u, actor_cache = self.actor.net.forward_cached(obs)
            squashed = u.tanh()
            pi = squashed * self.actor.action_scale + self.actor.action_bias
            q1, q1_cache = self.critic.forward_cached(torch.cat([obs, pi[0]], 1), member=0)
            grad_pi = self.critic.backward(
                q1_cache,
                torch.full_like(q1, -1.0 / batch),  # dJ/dQ1
                member=0,
                weight_grads=False,
                input_columns=self.action_columns,
            )
            # d pi / du = scale * (1 - tanh(u)^2)
            grad_u = grad_pi * self.actor.action_scale * (1.0 - squashed.square())
            self.actor.net.backward(actor_cache, grad_u)
            self.actor_opt.step()
            polyak(*self._pairs, a.tau)
            self._fit_sum -= q1.mean()
            self._fit_n += 1

    @torch.no_grad()
    def td_target(self, reward, terminated, next_obs) -> torch.Tensor:
        """y = r_cr + gamma (1 - terminated) min_i Q_targ,i(s', a~'), shape ``(batch, 1)``."""
        a = self.args
        noise = torch.randn(next_obs.shape[0], self.actor.low.shape[0]) * a.policy_noise
        noise = noise.clamp_(-a.noise_clip, a.noise_clip)
        next_actions = self.actor_target(next_obs) + noise * self.actor.action_scale
        # Clamp with the full low/high vectors, not low[0]/high[0] (cleanrl #196).
        next_actions = torch.clamp(next_actions, self.actor.low, self.actor.high)
        q_next = self.critic_target(torch.cat([next_obs, next_actions], 1)).amin(0)
        # Bootstrap through truncation: only true terminal states stop it.
        return torch.addcmul(reward[:, None], (1.0 - terminated)[:, None], q_next, value=a.gamma)

    def end_iteration(self) -> dict[str, float | None]:
        """Means of the iteration's losses (the fit loss is kept for the next curriculum check)."""
        fit = self._fit_sum.item() / self._fit_n if self._fit_n else None
        critic = self._critic_sum.item() / self._critic_n if self._critic_n else None
        self._last_fit = fit
        self._reset_stats()
        return {"actor_loss": fit, "critic_loss": critic, "updates": self.updates}

    def fit_loss(self) -> float | None:
        """Mean J_{pi,Q} = -Q1(s, pi(s)) over the previous iteration's actor updates."""
        return self._last_fit

    def reset_parameters(self) -> None:
        """Fresh networks, targets and optimizers (the paper's weight-reset ablation)."""
        self.actor.net.reset_parameters()
        self.critic.reset_parameters()
        self.actor_target.load_state_dict(self.actor.state_dict())
        self.critic_target.load_state_dict(self.critic.state_dict())
        self._make_optimizers()

    def state_dict(self) -> dict:
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "updates": self.updates,
            "last_fit": self._last_fit,
        }

    def load_state_dict(self, state: dict) -> None:
        for name in ("actor", "critic", "actor_target", "critic_target", "actor_opt", "critic_opt"):
            getattr(self, name).load_state_dict(state[name])
        self.updates, self._last_fit = int(state["updates"]), state["last_fit"]


def main(args: Args) -> dict:
    """Train RC-TD3; returns the run's summary (also in ``runs/<run_name>/summary.json``)."""
    run = Session.start(args, "rc_td3", DEFAULTS, check=check_args)
    args = run.args
    agent = RCTD3(run.obs_dim, run.action_dim, run.low, run.high, args)
    run.restore(agent)

    sigma_end = args.exploration_noise
    sigma_start = (
        sigma_end if args.exploration_noise_start is None else args.exploration_noise_start
    )
    anneal_steps = args.exploration_anneal_fraction * args.total_timesteps

    def sigma_at(step: int) -> float:
        frac = min(step / anneal_steps, 1.0) if anneal_steps > 0 else 1.0
        return sigma_start + frac * (sigma_end - sigma_start)

    while not run.done:
        run.collect(lambda obs: agent.explore(obs, sigma_at(run.step), run.rng))
        run.check_curriculum(agent)
        weights = run.curriculum.weights()
        for _ in range(run.updates_due()):
            agent.update(run.sample(), weights)
        run.end_iteration(agent, {**agent.end_iteration(), "exploration_noise": sigma_at(run.step)})
    return run.finish(agent)


if __name__ == "__main__":
    cli(main, Args)
