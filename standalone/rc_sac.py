"""RC-SAC in one file: SAC (Haarnoja et al., 2018) with the two-phase reward curriculum of Freitag
et al., "Curriculum Reinforcement Learning for Complex Reward Functions" (Algorithm 1).

    python rc_sac.py --env-id rc_envs/finger-spin-v0 --total-timesteps 1000000 --seed 1
    python rc_sac.py --env-id rc_envs/finger-spin-v0 --curriculum off   # the SAC baseline
    tensorboard --logdir runs

Phase 0 trains on the base reward r_b, phase 1 on the full reward r = r_b + w_c r_c. The buffer
stores the unweighted reward terms, so every gradient step computes r_cr = terms @ weights and a
switch re-labels every stored transition. Each iteration collects --steps-per-iter env steps,
offers the curriculum the mean fit loss J = -min_i Q_i(s, a~) (the actor loss without its entropy
term) of the previous iteration's updates, then runs as many gradient steps (replay ratio 1). The
temperature starts at alpha_init = 1, is tuned towards the target entropy -dim(A) and is kept at
or above alpha_min = 1e-4 (Sec. III-A).

This file needs gymnasium, numpy, torch, tensorboard and rc_envs (the env and its RewardSpec):
copy it into your own repository and edit it. It repeats rc_agents.rc_sac on purpose, in CleanRL's
reading order; tests/agents/test_standalone.py checks that one update here gives the library's
numbers. It leaves out exact --resume and checkpoints, evaluation, metrics.jsonl and summary.json,
sweeps and reports, the decomposed critic, the ramp transition, the reset ablations and the switch
deadline: `python -m rc_agents.rc_sac` has them (docs/agents.md).
"""

from __future__ import annotations

import argparse
import copy
import math
import time

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn, optim
from torch.utils.tensorboard import SummaryWriter

import rc_envs  # noqa: F401  (registers the rc_envs/* IDs)
from rc_envs import RewardSpec, reward_spec_of


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The flags; the defaults are the paper's (Sec. V-C)."""
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add = p.add_argument
    # fmt: off
    add("--env-id", default="rc_envs/cartpole-swingup-v0",
        help="Gymnasium ID of an env with a RewardSpec: an rc_envs ID, or module:ID for your own")
    add("--w-c", type=float, default=None, help="constraint weight w_c (default: the env's own)")
    add("--seed", type=int, default=1, help="seed of numpy, torch and the env")
    add("--total-timesteps", type=int, default=1_000_000, help="environment steps T")
    add("--steps-per-iter", type=int, default=1000,
        help="env steps per iteration; each iteration then runs as many gradient steps")
    add("--learning-starts", type=int, default=10_000,
        help="uniform random actions and no gradient steps before this env step")
    add("--buffer-size", type=int, default=1_000_000, help="replay buffer capacity")
    add("--batch-size", type=int, default=128, help="minibatch size of every gradient step")
    add("--hidden", type=int, nargs="+", default=[256, 256], help="hidden layer sizes")
    add("--learning-rate", type=float, default=3e-4, help="Adam learning rate of all networks")
    add("--tau", type=float, default=0.005, help="Polyak step (the paper's tau_targ is 1 - tau)")
    add("--gamma", type=float, default=0.99, help="discount")
    add("--alpha-init", type=float, default=1.0, help="initial entropy temperature alpha")
    add("--alpha-min", type=float, default=1e-4, help="alpha is kept at or above this value")
    add("--autotune", action=argparse.BooleanOptionalAction, default=True,
        help="tune alpha towards the target entropy")
    add("--target-entropy", type=float, default=None, help="default: -dim(A)")
    add("--curriculum", choices=("auto", "static", "off"), default="auto",
        help="auto switch, static switch at --switch-step, or off (the full reward throughout)")
    add("--switch-rule", choices=("paper", "headroom", "scale-free"), default=None,
        help="where the auto switch's Gamma comes from (default: paper where the env family has "
             "the paper's Gamma or --switch-threshold is given, else headroom)")
    add("--switch-threshold", type=float, default=None,
        help="Gamma of the paper rule (default: -50 on dmc, -20 on robot)")
    add("--switch-fraction", type=float, default=0.05, help="rho of the relative rules")
    add("--switch-patience", type=int, default=20,
        help="m: consecutive checks below Gamma before the auto switch")
    add("--switch-step", type=int, default=None, help="env step of the static switch")
    add("--runs-dir", default="runs", help="TensorBoard events go to RUNS_DIR/RUN_NAME")
    add("--run-name", default=None, help="default: <env>__rc_sac__<seed>__<unix time>")
    add("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    add("--torch-threads", type=int, default=1, help="torch intra-op threads (0: torch's default)")
    # fmt: on
    args = p.parse_args(argv)
    if args.curriculum == "static" and args.switch_step is None:
        p.error("--curriculum static needs --switch-step")
    return args


def resolve_defaults(args: argparse.Namespace, family: str | None) -> None:
    """Fill the per-family defaults left at None (rc_agents.rc_sac.DEFAULTS), in place."""
    if args.switch_rule in (None, "paper") and args.switch_threshold is None:
        args.switch_threshold = {"dmc": -50.0, "robot": -20.0}.get(family)
    if args.switch_rule is None:
        args.switch_rule = "paper" if args.switch_threshold is not None else "headroom"
    if args.curriculum == "auto" and args.switch_rule == "paper" and args.switch_threshold is None:
        raise SystemExit(f"the paper gives no Gamma for env family {family!r}: pass one")


class TermReplayBuffer:
    """A ring buffer of (s, a, reward terms, terminated, s'); the terms are stored unweighted."""

    def __init__(self, capacity: int, obs_dim: int, action_dim: int, n_terms: int, device: str):
        self.obs = np.zeros((capacity, obs_dim), np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), np.float32)
        self.actions = np.zeros((capacity, action_dim), np.float32)
        self.terms = np.zeros((capacity, n_terms), np.float32)
        self.terminated = np.zeros(capacity, np.float32)
        self.capacity, self.device, self.ptr, self.size = capacity, device, 0, 0

    def add(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        terms: np.ndarray,
        terminated: bool,
        next_obs: np.ndarray,
    ) -> None:
        i = self.ptr
        self.obs[i], self.actions[i], self.terms[i] = np.ravel(obs), action, terms
        self.terminated[i], self.next_obs[i] = terminated, np.ravel(next_obs)
        self.ptr, self.size = (i + 1) % self.capacity, min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> dict[str, torch.Tensor]:
        idx = rng.integers(0, self.size, batch_size)
        names = ("obs", "actions", "terms", "terminated", "next_obs")
        return {k: torch.as_tensor(getattr(self, k)[idx], device=self.device) for k in names}


def mlp(in_dim: int, hidden: list[int], out_dim: int) -> nn.Sequential:
    """``Linear -> ReLU -> ... -> Linear``."""
    dims = [in_dim, *hidden]
    layers: list[nn.Module] = []
    for d_in, d_out in zip(dims[:-1], dims[1:], strict=True):
        layers += [nn.Linear(d_in, d_out), nn.ReLU()]
    return nn.Sequential(*layers, nn.Linear(dims[-1], out_dim))


class QNetwork(nn.Module):
    """Q(s, a): an MLP on the observation and the action."""

    def __init__(self, obs_dim: int, action_dim: int, hidden: list[int]):
        super().__init__()
        self.net = mlp(obs_dim + action_dim, hidden, 1)

    def forward(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([obs, actions], 1)).view(-1)


LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0  # cleanrl's bounds on the policy's log std


class Actor(nn.Module):
    """Tanh-squashed Gaussian policy; one MLP gives the mean and the (bounded) log std."""

    def __init__(
        self, obs_dim: int, action_dim: int, low: np.ndarray, high: np.ndarray, hidden: list[int]
    ):
        super().__init__()
        self.net = mlp(obs_dim, hidden, 2 * action_dim)
        low, high = torch.as_tensor(low), torch.as_tensor(high)
        self.register_buffer("action_scale", (high - low) / 2)
        self.register_buffer("action_bias", (high + low) / 2)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterised sample a~ = tanh(mean + std * eps) * scale + bias and log pi(a~|s)."""
        mean, raw_log_std = self.net(obs).chunk(2, dim=-1)
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (torch.tanh(raw_log_std) + 1)
        eps = torch.randn_like(mean)
        x = mean + log_std.exp() * eps
        # log pi = log N(x; mean, std) - log|da/dx|, with the numerically stable
        # log(1 - tanh(x)^2) = 2 (log 2 - x - softplus(-2x)) (Haarnoja et al. 2018, App. C)
        log_normal = -0.5 * eps.pow(2) - log_std - 0.5 * math.log(2 * math.pi)
        log_det = 2.0 * (math.log(2.0) - x - F.softplus(-2.0 * x)) + torch.log(self.action_scale)
        logp = (log_normal - log_det).sum(-1)
        return torch.tanh(x) * self.action_scale + self.action_bias, logp


class Curriculum:
    """The phase and its switch (Sec. III-C). auto: switch once the fit loss was below Gamma for m
    consecutive checks; static: at --switch-step; off: phase 1 from the start. Gamma comes from
    the rule: paper, the absolute --switch-threshold; headroom, rho of the way from the highest fit
    loss seen, J_max, down to the lowest the term bounds allow, -V+; scale-free, rho (V+ - V-)
    below J_max (V-, V+: the extreme discounted base returns the bounds allow at gamma)."""

    def __init__(self, spec: RewardSpec, args: argparse.Namespace):
        self.args = args
        self.base = torch.as_tensor(spec.base_weights(), dtype=torch.float32, device=args.device)
        self.full = torch.as_tensor(spec.weights(), dtype=torch.float32, device=args.device)
        self.phase = 1 if args.curriculum == "off" else 0
        self.below, self.highest, self.switch_step = 0, None, None
        if args.curriculum == "auto" and args.switch_rule != "paper":
            self.v_low, self.v_high = spec.value_range(spec.base_weights(), args.gamma)

    def threshold(self) -> float | None:
        """Gamma of the next check (None before the first fit loss of a relative rule)."""
        a = self.args
        if a.curriculum != "auto":
            return None
        if a.switch_rule == "paper":
            return a.switch_threshold
        if self.highest is None:
            return None
        if a.switch_rule == "headroom":
            return self.highest - a.switch_fraction * max(self.highest + self.v_high, 0.0)
        return self.highest - a.switch_fraction * (self.v_high - self.v_low)

    def observe(self, step: int, fit_loss: float | None) -> bool:
        """One check, offered the previous iteration's mean fit loss; True iff it switched now."""
        if fit_loss is not None and (self.highest is None or fit_loss > self.highest):
            self.highest = fit_loss
        if self.phase == 1:
            return False
        if self.args.curriculum == "static":
            switch = step >= self.args.switch_step
        else:
            self.below = (
                self.below + 1 if fit_loss is not None and fit_loss < self.threshold() else 0
            )
            switch = self.below >= self.args.switch_patience
        if switch:
            self.phase, self.switch_step = 1, step
        return switch

    def weights(self) -> torch.Tensor:
        """r_cr = terms @ weights(): r_b's weights in phase 0, r's in phase 1 (Eq. 2)."""
        return self.full if self.phase == 1 else self.base


class RCSAC:
    """The networks, the temperature, the optimizers and one gradient step."""

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        low: np.ndarray,
        high: np.ndarray,
        args: argparse.Namespace,
    ):
        self.args, device = args, torch.device(args.device)
        self.actor = Actor(obs_dim, action_dim, low, high, args.hidden).to(device)
        self.qf1 = QNetwork(obs_dim, action_dim, args.hidden).to(device)
        self.qf2 = QNetwork(obs_dim, action_dim, args.hidden).to(device)
        self.qf1_target, self.qf2_target = copy.deepcopy(self.qf1), copy.deepcopy(self.qf2)
        self.target_entropy = -action_dim if args.target_entropy is None else args.target_entropy
        self.log_alpha = torch.tensor(math.log(args.alpha_init), device=device, requires_grad=True)
        params = [*self.qf1.parameters(), *self.qf2.parameters()]
        self.q_optimizer = optim.Adam(params, lr=args.learning_rate)
        self.actor_optimizer = optim.Adam(self.actor.parameters(), lr=args.learning_rate)
        self.a_optimizer = optim.Adam([self.log_alpha], lr=args.learning_rate)

    @torch.no_grad()
    def explore(self, obs: np.ndarray) -> np.ndarray:
        """a ~ pi(.|s)."""
        obs_t = torch.as_tensor(obs, dtype=torch.float32, device=self.args.device).view(1, -1)
        return self.actor(obs_t)[0][0].cpu().numpy()

    def update(
        self, data: dict[str, torch.Tensor], weights: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """One gradient step on r_cr = terms @ weights; returns the critic loss, the fit loss
        J_{pi,Q} = -mean min_i Q_i(s, a~) and the entropy estimate -mean log pi(a~|s)."""
        a = self.args
        obs, actions = data["obs"], data["actions"]
        alpha = self.log_alpha.detach().exp()
        rewards = data["terms"] @ weights  # r_cr: r_b in phase 0, r in phase 1 (Eq. 2)
        with torch.no_grad():  # the soft TD target
            next_actions, next_logp = self.actor(data["next_obs"])
            qf1_next = self.qf1_target(data["next_obs"], next_actions)
            qf2_next = self.qf2_target(data["next_obs"], next_actions)
            soft_q_next = torch.min(qf1_next, qf2_next) - alpha * next_logp
            # bootstrap through truncation: only true terminal states stop it
            y = rewards + a.gamma * (1 - data["terminated"]) * soft_q_next

        qf_loss = F.mse_loss(self.qf1(obs, actions), y) + F.mse_loss(self.qf2(obs, actions), y)
        self.q_optimizer.zero_grad()
        qf_loss.backward()
        self.q_optimizer.step()

        self.qf1.requires_grad_(False)  # constants in the actor loss: no critic gradients
        self.qf2.requires_grad_(False)
        pi, logp = self.actor(obs)
        min_q_pi = torch.min(self.qf1(obs, pi), self.qf2(obs, pi))
        actor_loss = (alpha * logp - min_q_pi).mean()
        self.actor_optimizer.zero_grad()
        actor_loss.backward()
        self.actor_optimizer.step()
        self.qf1.requires_grad_(True)
        self.qf2.requires_grad_(True)

        if a.autotune:  # J(alpha) = E[-alpha (log pi + target entropy)], alpha >= alpha_min
            alpha_loss = -(self.log_alpha.exp() * (logp.detach() + self.target_entropy)).mean()
            self.a_optimizer.zero_grad()
            alpha_loss.backward()
            self.a_optimizer.step()
            with torch.no_grad():
                self.log_alpha.clamp_(min=math.log(a.alpha_min))
        with torch.no_grad():
            for net, target in ((self.qf1, self.qf1_target), (self.qf2, self.qf2_target)):
                for p, p_target in zip(net.parameters(), target.parameters(), strict=True):
                    p_target.lerp_(p, a.tau)
        return qf_loss.detach(), -min_q_pi.detach().mean(), -logp.detach().mean()


def main(args: argparse.Namespace) -> str:
    """Train; returns the run directory (TensorBoard events)."""
    torch.manual_seed(args.seed)
    if args.torch_threads:
        torch.set_num_threads(args.torch_threads)
    rng = np.random.default_rng(args.seed)
    env = gym.make(args.env_id, **({} if args.w_c is None else {"w_c": args.w_c}))
    assert isinstance(env.action_space, gym.spaces.Box), "only continuous actions are supported"
    spec = reward_spec_of(env)
    resolve_defaults(args, spec.family)
    env.action_space.seed(args.seed)
    run_name = args.run_name or (
        f"{args.env_id.replace('/', '_').replace(':', '_')}__rc_sac__{args.seed}__{int(time.time())}"
    )
    run_dir = f"{args.runs_dir}/{run_name}"
    writer = SummaryWriter(run_dir)
    writer.add_text(
        "hyperparameters",
        "|param|value|\n|-|-|\n" + "\n".join(f"|{k}|{v}|" for k, v in vars(args).items()),
    )

    obs_dim = int(np.prod(env.observation_space.shape))
    action_dim = int(np.prod(env.action_space.shape))
    low, high = env.action_space.low.astype(np.float32), env.action_space.high.astype(np.float32)
    agent = RCSAC(obs_dim, action_dim, low, high, args)
    curriculum = Curriculum(spec, args)
    rb = TermReplayBuffer(args.buffer_size, obs_dim, action_dim, spec.n_terms, args.device)
    w_train, w_base, w_report = spec.weights(), spec.base_weights(), spec.weights(spec.report_w_c)
    obs, _ = env.reset(seed=args.seed)
    episode_terms, episode_length = np.zeros(spec.n_terms), 0
    global_step, fit_loss = 0, None
    start_time = time.time()
    while global_step < args.total_timesteps:
        # collect an iteration's env steps
        n_steps = min(args.steps_per_iter, args.total_timesteps - global_step)
        for _ in range(n_steps):
            if global_step < args.learning_starts:
                action = env.action_space.sample()
            else:
                action = agent.explore(obs)
            next_obs, _, terminated, truncated, info = env.step(action)
            terms = spec.term_vector(info["reward_terms"])
            # store `terminated` only and the real final observation: truncation bootstraps
            rb.add(obs, action, terms, terminated, next_obs)
            episode_terms += terms
            episode_length += 1
            global_step += 1
            if terminated or truncated:
                episode_return = episode_terms @ w_train
                writer.add_scalar("episode/return", episode_return, global_step)
                writer.add_scalar("episode/return_base", episode_terms @ w_base, global_step)
                writer.add_scalar("episode/return_report", episode_terms @ w_report, global_step)
                for name, value in zip(spec.terms, episode_terms, strict=True):
                    writer.add_scalar(f"episode/term/{name}", value, global_step)
                writer.add_scalar("episode/length", episode_length, global_step)
                writer.add_scalar("episode/phase", curriculum.phase, global_step)
                print(f"step={global_step} phase={curriculum.phase} return={episode_return:.1f}")
                episode_terms, episode_length = np.zeros(spec.n_terms), 0
                obs, _ = env.reset()
            else:
                obs = next_obs

        # the curriculum check, offered the previous iteration's mean fit loss (Algorithm 1)
        checked = fit_loss
        if curriculum.observe(global_step, fit_loss):
            writer.add_scalar("switch/phase", 1, global_step)
            print(f"step={global_step}: switched to the full reward (phase 1)")

        # as many gradient steps as env steps, on r_cr = terms @ weights
        weights = curriculum.weights()
        losses = []
        if global_step >= args.learning_starts:
            for _ in range(n_steps):
                losses.append(torch.stack(agent.update(rb.sample(args.batch_size, rng), weights)))
        qf_loss, fit_loss, entropy = torch.stack(losses).mean(0).tolist() if losses else [None] * 3

        sps = int(global_step / (time.time() - start_time))
        threshold = curriculum.threshold()  # the Gamma this iteration's check compared with
        writer.add_scalar("iteration/phase", curriculum.phase, global_step)
        writer.add_scalar("iteration/below", curriculum.below, global_step)
        writer.add_scalar("iteration/sps", sps, global_step)
        if checked is not None:
            writer.add_scalar("iteration/fit_loss", checked, global_step)
        if threshold is not None:
            writer.add_scalar("iteration/threshold", threshold, global_step)
        if losses:
            writer.add_scalar("iteration/fit_loss_iter", fit_loss, global_step)
            writer.add_scalar("iteration/critic_loss", qf_loss, global_step)
            writer.add_scalar("iteration/entropy", entropy, global_step)
            writer.add_scalar("iteration/alpha", agent.log_alpha.exp().item(), global_step)
    env.close()
    writer.close()
    return run_dir


if __name__ == "__main__":
    main(parse_args())
