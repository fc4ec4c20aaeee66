"""RC-SAC: SAC (Haarnoja et al., 2018) with the two-phase reward curriculum (Freitag et al., Sec. III-A).

    python -m rc_agents.rc_sac --env-id rc_envs/finger-spin-v0
    python -m rc_agents.rc_sac --env-id rc_envs/finger-spin-v0 --curriculum off   # the SAC baseline
    python -m rc_agents.rc_sac --resume runs/<run_name>

Each iteration collects ``steps_per_iter`` env steps, offers the curriculum the mean fit loss
``J = -min_i Q_i(s, a~)`` (the actor loss without its entropy term, Sec. III-C) of the previous
iteration's actor updates, then runs as many gradient steps on ``r_cr = terms @ curriculum.weights()``.
The temperature starts at alpha_init = 1.0, is tuned towards the target entropy -dim(A) and is
clipped below at alpha_min = 1e-4 (Sec. III-A). The paper's objectives are maximised
(``min_i Q_i - alpha log pi``); the losses here are their negatives, so the fit loss and the
thresholds Gamma are negative where the critic's values are positive. ``--compile`` runs the update
through ``torch.compile`` (docs/performance.md).

Per-family defaults (when the flag is not given): gamma 0.99; switch threshold -50 on "dmc", -20 on
"robot". The env, buffer, curriculum, logs and checkpoints live in ``rc_agents.session``.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from rc_agents.config import ConfigError, TrainArgs, cli
from rc_agents.nets import TwinCritic, adam, compiled, load_optimizer, mlp, polyak, reset_optimizer
from rc_agents.session import Session


@dataclass
class Args(TrainArgs):
    """RC-SAC flags (the shared ones are in ``rc_agents.config.TrainArgs``)."""

    alpha_init: float = 1.0
    """initial entropy temperature alpha_init."""
    alpha_min: float = 1e-4
    """alpha is clipped below at this value."""
    autotune: bool = True
    """tune alpha towards the target entropy (the entropy-constrained SAC variant)."""
    target_entropy: float | None = None
    """target entropy of the alpha tuning (default: -dim(A))."""


DEFAULTS = {
    "gamma": {None: 0.99},
    "switch_threshold": {"dmc": -50.0, "robot": -20.0},
}

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0  # cleanrl's bounds on the policy's log std


def check_args(args: Args, env: gym.Env) -> None:
    """Validate the SAC flags."""
    if not (math.isfinite(args.alpha_init) and args.alpha_init > 0):
        raise ConfigError(f"--alpha-init must be positive, got {args.alpha_init}")
    if not (math.isfinite(args.alpha_min) and 0 < args.alpha_min <= args.alpha_init):
        raise ConfigError(f"--alpha-min must be in (0, alpha-init], got {args.alpha_min}")


class Actor(nn.Module):
    """Tanh-squashed Gaussian policy; one MLP gives the mean and the (bounded) log std."""

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        low: np.ndarray,
        high: np.ndarray,
        hidden: tuple[int, ...] = (256, 256),
    ):
        super().__init__()
        self.net = mlp(obs_dim, hidden, 2 * action_dim)
        low_t = torch.as_tensor(low, dtype=torch.float32)
        high_t = torch.as_tensor(high, dtype=torch.float32)
        self.register_buffer("action_scale", (high_t - low_t) / 2)
        self.register_buffer("action_bias", (high_t + low_t) / 2)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterised sample a~ = tanh(mean + std * eps) * scale + bias and log pi(a~|s),
        shapes ``(batch, action_dim)`` and ``(batch, 1)``."""
        mean, raw_log_std = self.net(obs).chunk(2, dim=-1)
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (torch.tanh(raw_log_std) + 1)
        eps = torch.randn_like(mean)
        x = mean + log_std.exp() * eps
        # log pi = log N(x; mean, std) - log|da/dx|, with the numerically stable
        # log(1 - tanh(x)^2) = 2 (log 2 - x - softplus(-2x)) (Haarnoja et al. 2018, App. C).
        log_normal = -0.5 * eps.pow(2) - log_std - 0.5 * math.log(2 * math.pi)
        log_det = 2.0 * (math.log(2.0) - x - F.softplus(-2.0 * x)) + torch.log(self.action_scale)
        logp = (log_normal - log_det).sum(-1, keepdim=True)
        return torch.tanh(x) * self.action_scale + self.action_bias, logp

    def mode(self, obs: torch.Tensor) -> torch.Tensor:
        """The deterministic action tanh(mean) (evaluation)."""
        mean = self.net(obs).chunk(2, dim=-1)[0]
        return torch.tanh(mean) * self.action_scale + self.action_bias


class RCSAC:
    """The networks, optimizers and update of RC-SAC.

    ``head_loss_weights`` picks the critic: None, the scalar critic of the paper (one head that
    learns the soft value of r_cr); one weight per reward term, the decomposed critic (head i
    learns term i, weighed by ``head_loss_weights[i]`` in the critic loss; ``rc_agents.heads``)
    with one more head, of weight 1, for the entropy bonus. The bonus ``-alpha log pi`` belongs to
    no term: in a head of its own every term head's target stays free of the curriculum's weights,
    and ``Q_terms @ w + Q_entropy`` is exactly the soft value of the weighting. The heads share
    hidden layers or, with ``args.critic == "decomposed-separate"``, each has its own.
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
        self.target_entropy = (
            -float(action_dim) if args.target_entropy is None else float(args.target_entropy)
        )
        self.log_alpha_min = math.log(args.alpha_min)
        hidden = tuple(args.hidden)
        self.decomposed = head_loss_weights is not None
        loss_weights = [1.0] if head_loss_weights is None else [*head_loss_weights, 1.0]
        self.head_loss_weights = torch.as_tensor(loss_weights, dtype=torch.float32).to(device)
        heads = len(self.head_loss_weights)
        # The entropy bonus is learnt by the last head (the only one of the scalar critic).
        self._entropy_head = torch.zeros(heads, device=self.device)
        self._entropy_head[-1] = 1.0
        self.actor = Actor(obs_dim, action_dim, low, high, hidden).to(self.device)
        separate = args.critic == "decomposed-separate"  # each head on hidden layers of its own
        self.critic = TwinCritic(obs_dim + action_dim, hidden, heads=heads, separate=separate)
        self.critic = self.critic.to(self.device)
        self.critic_target = copy.deepcopy(self.critic)
        self.log_alpha = nn.Parameter(torch.tensor(math.log(args.alpha_init), device=self.device))
        self.updates = 0
        self._make_optimizers()
        self._last_fit: float | None = None
        self._reset_stats()
        self._gradient_step = compiled(self.gradient_step, args.compile)

    def _make_optimizers(self) -> None:
        lr = self.args.learning_rate
        self.actor_opt = adam(self.actor.parameters(), lr)
        self.critic_opt = adam(self.critic.parameters(), lr)
        self.alpha_opt = adam([self.log_alpha], lr)

    def _reset_stats(self) -> None:
        # Accumulated on the device: no host sync per update, one .item() per iteration.
        self._sums = torch.zeros(4, device=self.device)  # fit, critic, actor loss, entropy
        self._n = 0

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic action tanh(mean) (evaluation)."""
        obs_t = torch.as_tensor(obs, dtype=torch.float32, device=self.device)
        return self.actor.mode(obs_t[None])[0].cpu().numpy()

    @torch.no_grad()
    def explore(self, obs: np.ndarray) -> np.ndarray:
        """a ~ pi(.|s) (Algorithm 1, SAC branch)."""
        obs_t = torch.as_tensor(obs, dtype=torch.float32, device=self.device)
        return self.actor(obs_t[None])[0][0].cpu().numpy()

    @property
    def alpha(self) -> float:
        return math.exp(self.log_alpha.item())

    def head_rewards(
        self, terms: torch.Tensor, weights: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """What the critic's heads learn, shape ``(batch, heads)``, and the weights ``v`` that make
        ``Q @ v`` the soft value of r_cr = terms @ weights: the scalar critic's one head learns
        r_cr (``v = [1]``); the decomposed critic's heads learn the terms and, in the last head,
        only the entropy bonus (``v = [weights, 1]``)."""
        if self.decomposed:
            no_reward = terms.new_zeros(terms.shape[0], 1)
            return torch.cat([terms, no_reward], 1), torch.cat([weights, weights.new_ones(1)])
        return (terms @ weights)[:, None], self._entropy_head

    def update(self, batch: dict[str, torch.Tensor], weights: torch.Tensor) -> None:
        """One gradient step on r_cr = terms @ weights (Eq. 2: r_b in phase 0, r in phase 1): the
        critic's, the actor's, alpha's and the target's (``gradient_step``, compiled under
        ``--compile``)."""
        self.updates += 1
        self._n += 1
        self._gradient_step(batch, weights)

    def gradient_step(self, batch: dict[str, torch.Tensor], weights: torch.Tensor) -> None:
        """The losses and optimizer steps of one update. Under ``--compile`` this is the function
        ``torch.compile`` compiles: the weights are a tensor, so a switch or a ramp changes values
        and not the graph."""
        a = self.args
        obs, actions = batch["obs"], batch["actions"]
        alpha = self.log_alpha.detach().exp()
        rewards, v = self.head_rewards(batch["terms"], weights)
        y = self.td_target(rewards, batch["terminated"], batch["next_obs"], alpha, v)

        # Critic: J_Q = sum_i MSE(Q_i(s, a), y), each head's error weighed (one head: the paper's).
        q = self.critic(torch.cat([obs, actions], 1))  # (2, batch, heads)
        critic_loss = ((q - y).pow(2).mean(dim=1) @ self.head_loss_weights).sum()
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()

        # Actor: J_pi = mean(alpha log pi(a~|s) - min_i Q_i(s, a~) @ v), a~ reparameterised; the
        # critic is a constant here, so no critic gradients are computed.
        self.critic.requires_grad_(False)
        pi_action, logp = self.actor(obs)
        q_pi = (self.critic(torch.cat([obs, pi_action], 1)) @ v).amin(0)[:, None]  # (batch, 1)
        actor_loss = (alpha * logp - q_pi).mean()
        self.actor_opt.zero_grad()
        actor_loss.backward()
        self.actor_opt.step()
        self.critic.requires_grad_(True)

        if a.autotune:
            # J(alpha) = E[-alpha (log pi + target entropy)] (Sec. III-A), alpha >= alpha_min.
            alpha_loss = -(self.log_alpha.exp() * (logp.detach() + self.target_entropy)).mean()
            self.alpha_opt.zero_grad()
            alpha_loss.backward()
            self.alpha_opt.step()
            with torch.no_grad():
                self.log_alpha.clamp_(min=self.log_alpha_min)
        polyak(self.critic_target, self.critic, a.tau)

        fit = -q_pi.detach().mean()  # J_{pi,Q}: the actor loss without its entropy term
        entropy = -logp.detach().mean()
        self._sums += torch.stack([fit, critic_loss.detach(), actor_loss.detach(), entropy])

    @torch.no_grad()
    def td_target(
        self,
        rewards: torch.Tensor,
        terminated: torch.Tensor,
        next_obs: torch.Tensor,
        alpha: torch.Tensor,
        v: torch.Tensor,
    ) -> torch.Tensor:
        """y = rewards + gamma (1 - terminated) [Q_targ,j(s', a~') - alpha log pi(a~'|s') e], shape
        ``(batch, heads)``: j the twin of lower value ``Q_targ,j @ v`` per sample (one head: SAC's
        min of the twins), ``e`` the entropy head (the scalar critic's only head)."""
        next_action, next_logp = self.actor(next_obs)
        q_next = self.critic_target(torch.cat([next_obs, next_action], 1))  # (2, batch, heads)
        lower = (q_next @ v).argmin(0)  # (batch,)
        q_next = q_next[lower, torch.arange(q_next.shape[1], device=self.device)]
        # Bootstrap through truncation: only true terminal states stop it.
        return rewards + self.args.gamma * (1.0 - terminated)[:, None] * (
            q_next - alpha * next_logp * self._entropy_head
        )

    def end_iteration(self) -> dict[str, float | None]:
        """Means of the iteration's losses: ``actor_loss`` (what the actor optimiser minimised,
        entropy term included), ``fit_loss_iter`` (J_{pi,Q}, kept for the next curriculum check),
        ``critic_loss``; the entropy and alpha."""
        if self._n:
            fit, critic, actor, entropy = (self._sums / self._n).tolist()
        else:
            fit = critic = actor = entropy = None
        self._last_fit = fit
        self._reset_stats()
        return {
            "fit_loss_iter": fit,
            "critic_loss": critic,
            "actor_loss": actor,
            "entropy": entropy,
            "alpha": self.alpha,
            "updates": self.updates,
        }

    def fit_loss(self) -> float | None:
        """Mean J_{pi,Q} = -min_i Q_i(s, a~) over the previous iteration's actor updates."""
        return self._last_fit

    def reset_parameters(self) -> None:
        """Fresh networks, target, temperature and optimizer states (the paper's weight-reset
        ablation), all in place: a compiled update keeps its graphs."""
        for layer in self.actor.net:
            if isinstance(layer, nn.Linear):
                layer.reset_parameters()
        self.critic.reset_parameters()
        self.critic_target.load_state_dict(self.critic.state_dict())
        with torch.no_grad():
            self.log_alpha.fill_(math.log(self.args.alpha_init))
        for opt in (self.actor_opt, self.critic_opt, self.alpha_opt):
            reset_optimizer(opt)

    def state_dict(self) -> dict:
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "log_alpha": self.log_alpha.detach().clone(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "alpha_opt": self.alpha_opt.state_dict(),
            "updates": self.updates,
            "last_fit": self._last_fit,
        }

    def load_state_dict(self, state: dict) -> None:
        for name in ("actor", "critic", "critic_target"):
            getattr(self, name).load_state_dict(state[name])
        for name in ("actor_opt", "critic_opt", "alpha_opt"):
            load_optimizer(getattr(self, name), state[name])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
        self.updates, self._last_fit = int(state["updates"]), state["last_fit"]


def main(args: Args) -> dict:
    """Train RC-SAC; returns the run's summary (also in ``runs/<run_name>/summary.json``)."""
    run = Session.start(args, "rc_sac", DEFAULTS, check=check_args)
    args = run.args
    agent = RCSAC(
        run.obs_dim, run.action_dim, run.low, run.high, args, run.device, run.head_loss_weights
    )
    run.restore(agent)
    while not run.done:
        run.collect(agent.explore)
        run.check_curriculum(agent)
        weights = run.curriculum.weights()
        for _ in range(run.updates_due()):
            agent.update(run.sample(), weights)
        run.end_iteration(agent, agent.end_iteration())
    return run.finish(agent)


if __name__ == "__main__":
    cli(main, Args)
