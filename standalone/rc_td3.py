"""RC-TD3 in one file: TD3 (Fujimoto et al., 2018) with the two-phase reward curriculum of Freitag
et al., "Curriculum Reinforcement Learning for Complex Reward Functions" (Algorithm 1).

    python rc_td3.py --env-id rc_envs/cartpole-swingup-v0 --total-timesteps 1000000 --seed 1
    python rc_td3.py --env-id rc_envs/walker-run-v0 --curriculum static --switch-step 250000
    tensorboard --logdir runs

Phase 0 trains on the base reward r_b, phase 1 on the full reward r = r_b + w_c r_c. The buffer
stores the unweighted reward terms, so every gradient step computes r_cr = terms @ weights and a
switch re-labels every stored transition. Each iteration collects --steps-per-iter env steps,
offers the curriculum the mean fit loss J = -Q1(s, pi(s)) of the previous iteration's actor
updates, then runs as many gradient steps (replay ratio 1).

This file needs gymnasium, numpy, torch, tensorboard and rc_envs (the env and its RewardSpec):
copy it into your own repository and edit it. It repeats rc_agents.rc_td3 on purpose, in CleanRL's
reading order; tests/agents/test_standalone.py checks that one update here gives the library's
numbers. It leaves out exact --resume and checkpoints, evaluation, metrics.jsonl and summary.json,
sweeps and reports, the decomposed critic, the ramp transition, the reset ablations and the switch
deadline: `python -m rc_agents.rc_td3` has them (docs/agents.md).
"""

from __future__ import annotations

import argparse
import copy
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
    add("--gamma", type=float, default=None, help="discount (default: 0.999 on dmc, else 0.99)")
    add("--policy-noise", type=float, default=0.2,
        help="std of the target policy smoothing noise, in units of the action half-range")
    add("--noise-clip", type=float, default=0.5, help="the smoothing noise is clipped to [-c, c]")
    add("--exploration-noise", type=float, default=0.1,
        help="std of the Gaussian exploration noise (its final value when annealed)")
    add("--exploration-noise-start", type=float, default=None,
        help="exploration std at step 0, annealed linearly to --exploration-noise (default: 0.9 "
             "on the robot family, else no annealing)")
    add("--exploration-anneal-fraction", type=float, default=0.5,
        help="fraction of --total-timesteps over which the exploration noise is annealed")
    add("--policy-delay", type=int, default=2,
        help="the actor and the targets are updated every this many critic updates")
    add("--curriculum", choices=("auto", "static", "off"), default="auto",
        help="auto switch, static switch at --switch-step, or off (the full reward throughout)")
    add("--switch-rule", choices=("paper", "headroom", "scale-free"), default=None,
        help="where the auto switch's Gamma comes from (default: paper where the env family has "
             "the paper's Gamma or --switch-threshold is given, else headroom)")
    add("--switch-threshold", type=float, default=None,
        help="Gamma of the paper rule (default: -50 on dmc, -6 on robot)")
    add("--switch-fraction", type=float, default=0.05, help="rho of the relative rules")
    add("--switch-patience", type=int, default=20,
        help="m: consecutive checks below Gamma before the auto switch")
    add("--switch-step", type=int, default=None, help="env step of the static switch")
    add("--runs-dir", default="runs", help="TensorBoard events go to RUNS_DIR/RUN_NAME")
    add("--run-name", default=None, help="default: <env>__rc_td3__<seed>__<unix time>")
    add("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    add("--torch-threads", type=int, default=1, help="torch intra-op threads (0: torch's default)")
    # fmt: on
    args = p.parse_args(argv)
    if args.curriculum == "static" and args.switch_step is None:
        p.error("--curriculum static needs --switch-step")
    return args


def resolve_defaults(args: argparse.Namespace, family: str | None) -> None:
    """Fill the per-family defaults left at None (rc_agents.rc_td3.DEFAULTS), in place."""
    if args.gamma is None:
        args.gamma = 0.999 if family == "dmc" else 0.99
    if args.exploration_noise_start is None:
        args.exploration_noise_start = 0.9 if family == "robot" else args.exploration_noise
    if args.switch_rule in (None, "paper") and args.switch_threshold is None:
        args.switch_threshold = {"dmc": -50.0, "robot": -6.0}.get(family)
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


class Actor(nn.Module):
    """Deterministic policy: a tanh MLP rescaled to the action Box."""

    def __init__(
        self, obs_dim: int, action_dim: int, low: np.ndarray, high: np.ndarray, hidden: list[int]
    ):
        super().__init__()
        self.net = mlp(obs_dim, hidden, action_dim)
        low, high = torch.as_tensor(low), torch.as_tensor(high)
        self.register_buffer("action_scale", (high - low) / 2)
        self.register_buffer("action_bias", (high + low) / 2)
        self.register_buffer("low", low)
        self.register_buffer("high", high)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.net(obs)) * self.action_scale + self.action_bias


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


class RCTD3:
    """The networks, the optimizers and one gradient step."""

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        low: np.ndarray,
        high: np.ndarray,
        args: argparse.Namespace,
    ):
        self.args, device = args, torch.device(args.device)
        self.low, self.high, self.half_range = low, high, (high.astype(np.float64) - low) / 2
        self.actor = Actor(obs_dim, action_dim, low, high, args.hidden).to(device)
        self.qf1 = QNetwork(obs_dim, action_dim, args.hidden).to(device)
        self.qf2 = QNetwork(obs_dim, action_dim, args.hidden).to(device)
        self.actor_target = copy.deepcopy(self.actor)
        self.qf1_target, self.qf2_target = copy.deepcopy(self.qf1), copy.deepcopy(self.qf2)
        params = [*self.qf1.parameters(), *self.qf2.parameters()]
        self.q_optimizer = optim.Adam(params, lr=args.learning_rate)
        self.actor_optimizer = optim.Adam(self.actor.parameters(), lr=args.learning_rate)
        self.updates = 0

    @torch.no_grad()
    def explore(self, obs: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
        """pi(s) + N(0, sigma * action half-range), clipped to the Box."""
        obs_t = torch.as_tensor(obs, dtype=torch.float32, device=self.args.device).view(1, -1)
        action = self.actor(obs_t)[0].cpu().numpy() + rng.normal(0.0, sigma * self.half_range)
        return np.clip(action, self.low, self.high).astype(np.float32)

    def update(
        self, data: dict[str, torch.Tensor], weights: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """One gradient step on r_cr = terms @ weights; returns the critic loss and, on the
        delayed steps, the fit loss J_{pi,Q} = -mean Q1(s, pi(s)) (else None)."""
        a = self.args
        obs, actions = data["obs"], data["actions"]
        rewards = data["terms"] @ weights  # r_cr: r_b in phase 0, r in phase 1 (Eq. 2)
        with torch.no_grad():  # the TD target, with target policy smoothing
            noise = (torch.randn_like(actions) * a.policy_noise).clamp(-a.noise_clip, a.noise_clip)
            next_actions = self.actor_target(data["next_obs"]) + noise * self.actor.action_scale
            next_actions = next_actions.clamp(self.actor.low, self.actor.high)  # cleanrl #196
            qf1_next = self.qf1_target(data["next_obs"], next_actions)
            qf2_next = self.qf2_target(data["next_obs"], next_actions)
            # bootstrap through truncation: only true terminal states stop it
            y = rewards + a.gamma * (1 - data["terminated"]) * torch.min(qf1_next, qf2_next)

        qf_loss = F.mse_loss(self.qf1(obs, actions), y) + F.mse_loss(self.qf2(obs, actions), y)
        self.q_optimizer.zero_grad()
        qf_loss.backward()
        self.q_optimizer.step()
        self.updates += 1
        if self.updates % a.policy_delay:
            return qf_loss.detach(), None

        self.qf1.requires_grad_(False)  # a constant in the actor loss: no critic gradients
        q1_pi = self.qf1(obs, self.actor(obs))
        actor_loss = -q1_pi.mean()
        self.actor_optimizer.zero_grad()
        actor_loss.backward()
        self.actor_optimizer.step()
        self.qf1.requires_grad_(True)
        with torch.no_grad():  # TD3: the actor and both critic targets on the delayed steps
            for net, target in (
                (self.actor, self.actor_target),
                (self.qf1, self.qf1_target),
                (self.qf2, self.qf2_target),
            ):
                for p, p_target in zip(net.parameters(), target.parameters(), strict=True):
                    p_target.lerp_(p, a.tau)
        return qf_loss.detach(), -q1_pi.detach().mean()  # whatever else actor_loss holds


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
        f"{args.env_id.replace('/', '_').replace(':', '_')}__rc_td3__{args.seed}__{int(time.time())}"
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
    agent = RCTD3(obs_dim, action_dim, low, high, args)
    curriculum = Curriculum(spec, args)
    rb = TermReplayBuffer(args.buffer_size, obs_dim, action_dim, spec.n_terms, args.device)
    w_train, w_base, w_report = spec.weights(), spec.base_weights(), spec.weights(spec.report_w_c)
    anneal_steps = args.exploration_anneal_fraction * args.total_timesteps

    def sigma_at(step: int) -> float:
        frac = min(step / anneal_steps, 1.0) if anneal_steps > 0 else 1.0
        return args.exploration_noise_start + frac * (
            args.exploration_noise - args.exploration_noise_start
        )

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
                action = agent.explore(obs, sigma_at(global_step), rng)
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
        qf_losses, fit_losses = [], []
        if global_step >= args.learning_starts:
            for _ in range(n_steps):
                qf_loss, fit = agent.update(rb.sample(args.batch_size, rng), weights)
                qf_losses.append(qf_loss)
                if fit is not None:
                    fit_losses.append(fit)
        fit_loss = torch.stack(fit_losses).mean().item() if fit_losses else None

        sps = int(global_step / (time.time() - start_time))
        threshold = curriculum.threshold()  # the Gamma this iteration's check compared with
        writer.add_scalar("iteration/phase", curriculum.phase, global_step)
        writer.add_scalar("iteration/below", curriculum.below, global_step)
        writer.add_scalar("iteration/exploration_noise", sigma_at(global_step), global_step)
        writer.add_scalar("iteration/sps", sps, global_step)
        if checked is not None:
            writer.add_scalar("iteration/fit_loss", checked, global_step)
        if threshold is not None:
            writer.add_scalar("iteration/threshold", threshold, global_step)
        if fit_loss is not None:
            writer.add_scalar("iteration/fit_loss_iter", fit_loss, global_step)
        if qf_losses:
            writer.add_scalar("iteration/critic_loss", torch.stack(qf_losses).mean(), global_step)
    env.close()
    writer.close()
    return run_dir


if __name__ == "__main__":
    main(parse_args())
