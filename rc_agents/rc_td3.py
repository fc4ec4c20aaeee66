r"""RC-TD3: TD3 (Fujimoto et al., 2018) with the two-phase reward curriculum (Freitag et al., Sec. III-B).

    python -m rc_agents.rc_td3 --env-id rc_envs/walker-run-v0 --total-timesteps 2000000 --seed 1
    python -m rc_agents.rc_td3 --env-id rc_envs/cartpole-swingup-v0 --curriculum static \
        --switch-step 250000
    python -m rc_agents.rc_td3 --resume runs/<run_name>

Each iteration collects ``steps_per_iter`` env steps, offers the curriculum the mean fit loss
``J = -Q1(s, pi(s))`` of the previous iteration's actor updates, then runs as many gradient steps on
``r_cr = terms @ curriculum.weights()`` (r_b in phase 0, r in phase 1; Algorithm 1).

Two readings of the paper made explicit: its actor objective ``J_pi = Q1(s, pi(s))`` is maximised,
so the loss minimised here (and the fit loss the switch checks) is ``-Q1``, which is why the
thresholds Gamma are negative; and both target networks move on the delayed steps only, as in TD3
(Fujimoto et al.) and CleanRL, where Algorithm 1 read literally moves the critic targets every step.
``--compile`` runs the update through ``torch.compile`` (docs/performance.md).

Per-family defaults (when the flag is not given): gamma 0.999 on "dmc", 0.99 otherwise; switch
threshold -50 on "dmc", -6 on "robot"; exploration noise annealed 0.9 -> 0.1 over T/2 on "robot".
The env, buffer, curriculum, logs and checkpoints live in ``rc_agents.session``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from rc_agents.config import ConfigError, TrainArgs, cli
from rc_agents.nets import TwinCritic, adam, compiled, load_optimizer, mlp, polyak, reset_optimizer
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


def check_args(args: Args, env: gym.Env) -> None:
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
    """Deterministic policy: a tanh MLP rescaled to the action Box."""

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        low: np.ndarray,
        high: np.ndarray,
        hidden: tuple[int, ...] = (256, 256),
    ):
        super().__init__()
        self.net = mlp(obs_dim, hidden, action_dim)
        low_t = torch.as_tensor(low, dtype=torch.float32)
        high_t = torch.as_tensor(high, dtype=torch.float32)
        self.register_buffer("action_scale", (high_t - low_t) / 2)
        self.register_buffer("action_bias", (high_t + low_t) / 2)
        self.register_buffer("low", low_t)
        self.register_buffer("high", high_t)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.net(obs)) * self.action_scale + self.action_bias


class RCTD3:
    """The networks, optimizers and update of RC-TD3.

    ``head_loss_weights`` picks the critic: None, the scalar critic of the paper (one head that
    learns r_cr); one weight per reward term, the decomposed critic (head i learns term i, its
    squared error weighed by ``head_loss_weights[i]``; ``rc_agents.heads``), its heads on shared
    hidden layers or, with ``args.critic == "decomposed-separate"``, each on its own.
    """

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        low: np.ndarray,
        high: np.ndarray,
        args: Args,
        device: str | torch.device = "cpu",
        head_loss_weights: np.ndarray | None = None,
    ):
        self.args = args
        self.device = torch.device(device)
        hidden = tuple(args.hidden)
        self._low, self._high = np.asarray(low, np.float32), np.asarray(high, np.float32)
        self._noise_scale = (self._high.astype(np.float64) - self._low) / 2
        self.decomposed = head_loss_weights is not None
        loss_weights = [1.0] if head_loss_weights is None else head_loss_weights
        self.head_loss_weights = torch.as_tensor(loss_weights, dtype=torch.float32).to(device)
        heads = len(self.head_loss_weights)
        self.actor = Actor(obs_dim, action_dim, low, high, hidden).to(self.device)
        separate = args.critic == "decomposed-separate"  # each head on hidden layers of its own
        self.critic = TwinCritic(obs_dim + action_dim, hidden, heads=heads, separate=separate)
        self.critic = self.critic.to(self.device)
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_target = copy.deepcopy(self.critic)
        self._one = torch.ones(1, device=self.device)
        self.updates = 0
        self._make_optimizers()
        self._last_fit: float | None = None
        self._reset_stats()
        self._gradient_step = compiled(self.gradient_step, args.compile)

    def _make_optimizers(self) -> None:
        self.actor_opt = adam(self.actor.parameters(), self.args.learning_rate)
        self.critic_opt = adam(self.critic.parameters(), self.args.learning_rate)

    def _reset_stats(self) -> None:
        # Accumulated on the device: no host sync per update, one .item() per iteration.
        self._fit_sum = torch.zeros((), device=self.device)
        self._actor_sum = torch.zeros((), device=self.device)
        self._critic_sum = torch.zeros((), device=self.device)
        self._fit_n = self._critic_n = 0

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic action pi(s)."""
        obs_t = torch.as_tensor(obs, dtype=torch.float32, device=self.device)
        return self.actor(obs_t[None])[0].cpu().numpy()

    def explore(self, obs: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
        """pi(s) + N(0, sigma * scale), clipped to the Box (Algorithm 1, TD3 branch)."""
        a = self.act(obs) + rng.normal(0.0, sigma * self._noise_scale)
        return np.clip(a, self._low, self._high).astype(np.float32)

    def head_rewards(
        self, terms: torch.Tensor, weights: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """What the critic's heads learn, shape ``(batch, heads)``, and the weights ``v`` that make
        ``Q @ v`` the value of r_cr = terms @ weights: the scalar critic's one head learns r_cr
        (``v = [1]``), the decomposed critic's heads learn the terms themselves (``v = weights``)."""
        if self.decomposed:
            return terms, weights
        return (terms @ weights)[:, None], self._one

    def update(self, batch: dict[str, torch.Tensor], weights: torch.Tensor) -> None:
        """One gradient step on r_cr = terms @ weights (Eq. 2: r_b in phase 0, r in phase 1): the
        critic's, and on every ``policy_delay``-th the actor's and the targets' (``gradient_step``,
        compiled under ``--compile``)."""
        self.updates += 1
        actor_step = self.updates % self.args.policy_delay == 0
        self._gradient_step(batch, weights, actor_step)
        self._critic_n += 1
        self._fit_n += int(actor_step)

    def gradient_step(
        self, batch: dict[str, torch.Tensor], weights: torch.Tensor, actor_step: bool
    ) -> None:
        """The losses and optimizer steps of one update, the actor's and the targets' when
        ``actor_step``. Under ``--compile`` this is the function ``torch.compile`` compiles: the
        weights are a tensor, so a switch or a ramp changes values and not the graph, and
        ``actor_step`` selects one of two graphs."""
        a = self.args
        obs, actions, next_obs = batch["obs"], batch["actions"], batch["next_obs"]
        rewards, v = self.head_rewards(batch["terms"], weights)
        y = self.td_target(rewards, batch["terminated"], next_obs, v)

        # Critic: J_Q = sum_i MSE(Q_i(s, a), y) (Eq. 3), each head's error weighed (one head:
        # the paper's loss).
        q = self.critic(torch.cat([obs, actions], 1))  # (2, batch, heads)
        critic_loss = ((q - y).pow(2).mean(dim=1) @ self.head_loss_weights).sum()
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()
        self._critic_sum += critic_loss.detach()

        # Actor, every policy_delay critic steps: J_pi = -mean Q1(s, pi(s)) (Eq. 4), the value of
        # r_cr at the current weights; the critic is a constant here, so no critic gradients.
        if actor_step:
            self.critic.requires_grad_(False)
            pi = self.actor(obs)
            q1_pi = self.critic(torch.cat([obs, pi], 1), member=0)[0] @ v  # (batch,)
            actor_loss = -q1_pi.mean()
            self.actor_opt.zero_grad()
            actor_loss.backward()
            self.actor_opt.step()
            self.critic.requires_grad_(True)
            polyak(self.critic_target, self.critic, a.tau)  # TD3: both targets on delayed steps
            polyak(self.actor_target, self.actor, a.tau)
            self._fit_sum -= q1_pi.detach().mean()  # the curriculum's fit loss J_{pi,Q}
            self._actor_sum += actor_loss.detach()  # what the actor step minimised

    @torch.no_grad()
    def td_target(
        self,
        rewards: torch.Tensor,
        terminated: torch.Tensor,
        next_obs: torch.Tensor,
        v: torch.Tensor,
    ) -> torch.Tensor:
        """y = rewards + gamma (1 - terminated) Q_targ,j(s', a~'), shape ``(batch, heads)``, with
        a~' = pi_targ(s') + clip(N(0, sigma~), -c, c) in units of the action half-range and j the
        twin of lower value ``Q_targ,j @ v`` per sample (one head: TD3's min of the twins).

        The twin is chosen by the weighted value, not head by head: then ``y @ v`` is exactly TD3's
        target of r_cr, while a per-term minimum would stack the pessimism of every head and pick
        the higher twin for a term of negative weight."""
        a = self.args
        noise = torch.randn(next_obs.shape[0], self.actor.low.shape[0], device=self.device)
        noise = (noise * a.policy_noise).clamp(-a.noise_clip, a.noise_clip)
        next_actions = self.actor_target(next_obs) + noise * self.actor.action_scale
        # Clamp with the full low/high vectors, not low[0]/high[0] (cleanrl #196).
        next_actions = torch.clamp(next_actions, self.actor.low, self.actor.high)
        q_next = self.critic_target(torch.cat([next_obs, next_actions], 1))  # (2, batch, heads)
        lower = (q_next @ v).argmin(0)  # (batch,)
        q_next = q_next[lower, torch.arange(q_next.shape[1], device=self.device)]
        # Bootstrap through truncation: only true terminal states stop it.
        return rewards + a.gamma * (1.0 - terminated)[:, None] * q_next

    def end_iteration(self) -> dict[str, float | None]:
        """Means of the iteration's losses: ``actor_loss`` (what the actor optimiser minimised),
        ``fit_loss_iter`` (J_{pi,Q}, kept for the next curriculum check), ``critic_loss``."""
        fit = self._fit_sum.item() / self._fit_n if self._fit_n else None
        actor = self._actor_sum.item() / self._fit_n if self._fit_n else None
        critic = self._critic_sum.item() / self._critic_n if self._critic_n else None
        self._last_fit = fit
        self._reset_stats()
        return {
            "fit_loss_iter": fit,
            "critic_loss": critic,
            "actor_loss": actor,
            "updates": self.updates,
        }

    def fit_loss(self) -> float | None:
        """Mean J_{pi,Q} = -Q1(s, pi(s)) over the previous iteration's actor updates."""
        return self._last_fit

    def reset_parameters(self) -> None:
        """Fresh networks, targets and optimizer states (the paper's weight-reset ablation), all
        in place: a compiled update keeps its graphs."""
        for layer in self.actor.net:
            if isinstance(layer, nn.Linear):
                layer.reset_parameters()
        self.critic.reset_parameters()
        self.actor_target.load_state_dict(self.actor.state_dict())
        self.critic_target.load_state_dict(self.critic.state_dict())
        for opt in (self.actor_opt, self.critic_opt):
            reset_optimizer(opt)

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
        for name in ("actor", "critic", "actor_target", "critic_target"):
            getattr(self, name).load_state_dict(state[name])
        for name in ("actor_opt", "critic_opt"):
            load_optimizer(getattr(self, name), state[name])
        self.updates, self._last_fit = int(state["updates"]), state["last_fit"]


def main(args: Args) -> dict:
    """Train RC-TD3; returns the run's summary (also in ``runs/<run_name>/summary.json``)."""
    run = Session.start(args, "rc_td3", DEFAULTS, check=check_args)
    args = run.args
    agent = RCTD3(
        run.obs_dim, run.action_dim, run.low, run.high, args, run.device, run.head_loss_weights
    )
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
