"""RC-SAC: SAC (Haarnoja et al., 2018) with the two-phase reward curriculum (Freitag et al., Sec. III-A).

    python -m rc_agents.rc_sac --env-id rc_envs/finger-spin-v0
    python -m rc_agents.rc_sac --env-id rc_envs/finger-spin-v0 --curriculum off   # the SAC baseline
    python -m rc_agents.rc_sac --resume runs/<run_name>

Each iteration collects ``steps_per_iter`` env steps, offers the curriculum the mean fit loss
``J = -min_i Q_i(s, a~)`` (the actor loss without its entropy term, Sec. III-C) of the previous
iteration's actor updates, then runs as many gradient steps on ``r_cr = terms @ curriculum.weights()``.
The temperature starts at alpha_init = 1.0, is tuned towards the target entropy -dim(A) and is
clipped below at alpha_min = 1e-4 (Sec. III-A).

Per-family defaults (when the flag is not given): gamma 0.99; switch threshold -50 on "dmc", -20 on
"robot". The env, buffer, curriculum, logs and checkpoints live in ``rc_agents.session``.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from rc_agents.config import ConfigError, TrainArgs, cli
from rc_agents.nets import EnsembleMLP, adam, critic_step, polyak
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
LOG_STD_HALF_RANGE = 0.5 * (LOG_STD_MAX - LOG_STD_MIN)
HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)


def check_args(args: Args, env) -> None:
    """Validate the SAC flags."""
    if not (math.isfinite(args.alpha_init) and args.alpha_init > 0):
        raise ConfigError(f"--alpha-init must be positive, got {args.alpha_init}")
    if not (math.isfinite(args.alpha_min) and 0 < args.alpha_min <= args.alpha_init):
        raise ConfigError(f"--alpha-min must be in (0, alpha-init], got {args.alpha_min}")


class PolicySample(NamedTuple):
    """A reparameterised action a~ = tanh(x) * scale + bias, x = mean + std * eps, with log pi(a~|s)
    and the intermediates ``Actor.backward`` needs."""

    action: torch.Tensor
    logp: torch.Tensor  # (batch, 1)
    eps: torch.Tensor
    std: torch.Tensor
    tanh_x: torch.Tensor
    tanh_log_std: torch.Tensor  # tanh of the MLP's raw log-std output


class Actor(nn.Module):
    """Tanh-squashed Gaussian policy; one MLP head gives the mean and the log std."""

    def __init__(self, obs_dim: int, action_dim: int, low: np.ndarray, high: np.ndarray):
        super().__init__()
        self.net = EnsembleMLP(1, obs_dim, out_dim=2 * action_dim)  # one member: the same MLP code
        low_t, high_t = torch.as_tensor(low), torch.as_tensor(high)
        self.register_buffer("action_scale", (high_t - low_t) / 2)
        self.register_buffer("action_bias", (high_t + low_t) / 2)
        self.register_buffer("log_scale_sum", torch.log(self.action_scale).sum())

    def sample(self, obs: torch.Tensor) -> PolicySample:
        """a~ ~ pi(.|s) for a batch of observations."""
        return self.sample_from(self.net(obs)[0])

    def sample_from(self, out: torch.Tensor) -> PolicySample:
        """``sample`` given the MLP's output ``out = [mean, raw log std]`` (differentiable in it)."""
        mean, raw_log_std = out.chunk(2, dim=-1)
        tanh_log_std = torch.tanh(raw_log_std)
        log_std = LOG_STD_MIN + LOG_STD_HALF_RANGE * (tanh_log_std + 1)
        std = log_std.exp()
        eps = torch.randn_like(mean)
        x = mean + std * eps
        tanh_x = torch.tanh(x)
        # log N(x; mean, std) - log|da/dx|, with log(1 - tanh(x)^2) = 2 (log 2 - x - softplus(-2x))
        # (the numerically stable form of Haarnoja et al. 2018, App. C).
        log_prob = -0.5 * eps.square() - log_std - HALF_LOG_2PI
        log_det = 2.0 * (math.log(2.0) - x - F.softplus(-2.0 * x))
        logp = (log_prob - log_det).sum(-1, keepdim=True) - self.log_scale_sum
        action = tanh_x * self.action_scale + self.action_bias
        return PolicySample(action, logp, eps, std, tanh_x, tanh_log_std)

    def backward(
        self, sample: PolicySample, logp_weight: torch.Tensor, grad_action: torch.Tensor
    ) -> torch.Tensor:
        """d/d out of ``logp_weight * sum(logp) + <action, grad_action>`` for a ``sample_from(out)``.

        By hand (``tests/agents/test_update.py`` checks it against autograd): with eps held fixed,
        d logp / dx = 2 tanh(x) (the -log|da/dx| term), d logp / d log_std = -1, dx/d mean = 1,
        dx / d log_std = std * eps, d log_std / d raw = half_range * (1 - tanh(raw)^2).
        """
        scale = self.action_scale
        grad_x = torch.addcmul(
            2.0 * logp_weight * sample.tanh_x, grad_action * scale, 1.0 - sample.tanh_x.square()
        )
        grad_log_std = grad_x * sample.std * sample.eps - logp_weight
        grad_raw = grad_log_std * LOG_STD_HALF_RANGE * (1.0 - sample.tanh_log_std.square())
        return torch.cat([grad_x, grad_raw], -1)

    def mode(self, obs: torch.Tensor) -> torch.Tensor:
        """The deterministic action tanh(mean) (evaluation)."""
        return (
            torch.tanh(self.net(obs)[0].chunk(2, dim=-1)[0]) * self.action_scale + self.action_bias
        )


class RCSAC:
    """The networks, optimizers and update of RC-SAC."""

    def __init__(self, obs_dim: int, action_dim: int, low: np.ndarray, high: np.ndarray, args):
        self.args = args
        self.target_entropy = (
            -float(action_dim) if args.target_entropy is None else float(args.target_entropy)
        )
        self.log_alpha_min = math.log(args.alpha_min)
        self.actor = Actor(obs_dim, action_dim, low, high)
        self.critic = EnsembleMLP(2, obs_dim + action_dim)  # Q1 and Q2 as one batched network
        self.critic_target = copy.deepcopy(self.critic)
        self.action_columns = slice(obs_dim, None)  # where the action sits in the critic's input
        self.log_alpha = nn.Parameter(torch.tensor(math.log(args.alpha_init)))
        self._make_optimizers()
        self._pairs = (list(self.critic_target.parameters()), list(self.critic.parameters()))
        self.updates = 0
        self._last_fit: float | None = None
        self._reset_stats()

    def _make_optimizers(self) -> None:
        lr = self.args.learning_rate
        self.actor_opt = adam(self.actor.parameters(), lr)
        self.critic_opt = adam(self.critic.parameters(), lr)
        self.alpha_opt = adam([self.log_alpha], lr)

    def _reset_stats(self) -> None:
        # Accumulated on-device: no host sync per update, one .item() per iteration.
        self._sums = torch.zeros(4)  # fit loss, critic loss, actor loss, entropy (-log pi)
        self._n = 0

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic action tanh(mean) (evaluation)."""
        return self.actor.mode(torch.as_tensor(obs, dtype=torch.float32)[None])[0].numpy()

    @torch.no_grad()
    def explore(self, obs: np.ndarray) -> np.ndarray:
        """a ~ pi(.|s) (Algorithm 1, SAC branch)."""
        return self.actor.sample(torch.as_tensor(obs, dtype=torch.float32)[None]).action[0].numpy()

    @property
    def alpha(self) -> float:
        return math.exp(self.log_alpha.item())

    def update(self, batch: dict[str, torch.Tensor], weights: torch.Tensor) -> None:
        """One gradient step on r_cr = terms @ weights (Eq. 2), computed on the sampled batch."""
        reward = batch["terms"] @ weights
        self.update_on_reward(
            batch["obs"], batch["actions"], reward, batch["terminated"], batch["next_obs"]
        )

    @torch.no_grad()
    def update_on_reward(self, obs, actions, reward, terminated, next_obs) -> None:
        """The SAC update for given rewards (shape ``(batch,)``).

        Gradients are backpropagated through the MLPs by ``EnsembleMLP.backward`` and through the
        policy head by ``Actor.backward`` (the same gradients as autograd, with fewer ops and no
        graph); the loss derivatives are written out.
        """
        a = self.args
        batch = obs.shape[0]
        alpha = self.log_alpha.detach().exp()
        target = self.td_target(reward, terminated, next_obs, alpha)
        # Critic: L = MSE(Q1, y) + MSE(Q2, y).
        critic_loss = critic_step(
            self.critic, self.critic_opt, torch.cat([obs, actions], 1), target
        )

        # Actor: J = mean(alpha log pi(a~|s) - min_i Q_i(s, a~)); the critic's weights are
        # constants here (only the actor steps).
        u, actor_cache = self.actor.net.forward_cached(obs)
        pi = self.actor.sample_from(u[0])
        q_pi, q_pi_cache = self.critic.forward_cached(torch.cat([obs, pi.action], 1))
        q_min = q_pi.amin(0)
        # d(-mean min_i Q_i)/dQ_i is -1/batch on the smaller member (ties share it, as with autograd)
        is_min = (q_pi == q_min).float()
        grad_q = is_min / is_min.sum(0) * (-1.0 / batch)
        grad_action = self.critic.backward(
            q_pi_cache, grad_q, weight_grads=False, input_columns=self.action_columns
        ).sum(0)
        grad_u = self.actor.backward(pi, alpha / batch, grad_action)
        self.actor.net.backward(actor_cache, grad_u[None])
        self.actor_opt.step()
        mean_logp = pi.logp.mean()
        actor_loss = alpha * mean_logp - q_min.mean()

        if a.autotune:
            # J(alpha) = E[-alpha (log pi + target entropy)] (Sec. III-A); its gradient w.r.t.
            # log alpha is written directly, saving a backward pass over a scalar graph.
            self.log_alpha.grad = -(alpha * (mean_logp + self.target_entropy))
            self.alpha_opt.step()
            self.log_alpha.clamp_(min=self.log_alpha_min)  # alpha >= alpha_min
        polyak(*self._pairs, a.tau)
        self.updates += 1
        self._n += 1
        stats = torch.stack([-q_min.mean(), critic_loss, actor_loss])
        self._sums[:3] += stats
        self._sums[3] -= mean_logp

    @torch.no_grad()
    def td_target(self, reward, terminated, next_obs, alpha: torch.Tensor) -> torch.Tensor:
        """y = r_cr + gamma (1 - terminated) [min_i Q_targ,i(s', a~') - alpha log pi(a~'|s')]."""
        next_pi = self.actor.sample(next_obs)
        q_next = self.critic_target(torch.cat([next_obs, next_pi.action], 1)).amin(0)
        soft_next = q_next - alpha * next_pi.logp
        # Bootstrap through truncation: only true terminal states stop it.
        return torch.addcmul(
            reward[:, None], (1.0 - terminated)[:, None], soft_next, value=self.args.gamma
        )

    def end_iteration(self) -> dict[str, float | None]:
        """Means of the iteration's losses (the fit loss is kept for the next curriculum check)."""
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
        """Fresh networks, target, temperature and optimizers (the paper's weight-reset ablation)."""
        self.actor.net.reset_parameters()
        self.critic.reset_parameters()
        self.critic_target.load_state_dict(self.critic.state_dict())
        with torch.no_grad():
            self.log_alpha.fill_(math.log(self.args.alpha_init))
        self._make_optimizers()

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
        for name in ("actor", "critic", "critic_target", "actor_opt", "critic_opt", "alpha_opt"):
            getattr(self, name).load_state_dict(state[name])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
        self.updates, self._last_fit = int(state["updates"]), state["last_fit"]


def main(args: Args) -> dict:
    """Train RC-SAC; returns the run's summary (also in ``runs/<run_name>/summary.json``)."""
    run = Session.start(args, "rc_sac", DEFAULTS, check=check_args)
    args = run.args
    agent = RCSAC(run.obs_dim, run.action_dim, run.low, run.high, args)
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
