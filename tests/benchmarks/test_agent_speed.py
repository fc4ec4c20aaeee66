"""Gradient steps/s of RC-TD3 and RC-SAC vs Stable-Baselines3 ``train()`` vs a CleanRL-style loop.

Every variant does the same work per gradient step: sample a batch of 128 from its replay buffer,
update twin critics and the actor (2x256 ReLU MLPs, Adam 3e-4), Polyak-average the targets; TD3
with policy delay 2, SAC with the actor and alpha every step. All three use autograd and
``torch.optim.Adam``. Shapes obs 17 / act 6 (cheetah-like) and obs 178 / act 2 (the mobile robot).
One round = ``STEPS`` (100) gradient steps; the best of ``ROUNDS`` (15) counts: many short rounds
make the minimum robust to other jobs on a shared machine.

``test_reweight_cost`` checks the curriculum's target: an RC update (sample the term vectors, ``r =
terms @ curriculum.weights()``, TD target, losses, steps) costs <= 2 % more than the same update on
a buffer that stores the scalar reward; ``test_decomposed_critic_cost`` that the decomposed critic
(one value head per term) costs <= 5 % more than the scalar one. ``test_speed_ratios`` (last in the file) turns the best
rounds into ratios, prints them and writes them to ``.benchmarks/agent_speed_ratios.json``; it fails
when a measurement is missing. The speed target of the agents is end to end (env steps and updates
together): ``test_end_to_end_speed.py``. Threads: ``RC_BENCH_THREADS`` (default 1).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
import torch.nn.functional as F
from torch import nn

from rc_agents import rc_sac, rc_td3
from rc_agents.buffer import TermReplayBuffer
from rc_agents.curriculum import RewardCurriculum
from rc_envs import RewardSpec
from tests.benchmarks.targets import require, timed
from tests.benchmarks.threads import THREADS, bench_threads  # noqa: F401  (autouse)

pytestmark = pytest.mark.benchmark

SHAPES = [(17, 6), (178, 2)]
STEPS = 100
ROUNDS = 15
FILL = 20_000
BATCH = 128
best_seconds: dict[tuple[str, str, int], float] = {}
SPEC = RewardSpec(
    terms=("goal", "progress", "velocity", "action", "path"),
    base={"goal": 1.0, "progress": 0.25},
    constraint={"velocity": 1.0, "action": 1.0, "path": 1.0},
    w_c=0.5,
)


def spaces(obs_dim: int, act_dim: int) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    return (
        gym.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32),
        gym.spaces.Box(-1.0, 1.0, (act_dim,), np.float32),
    )


def random_data(obs_dim: int, act_dim: int, n: int = FILL, seed: int = 0):
    rng = np.random.default_rng(seed)
    obs = rng.standard_normal((n + 1, obs_dim)).astype(np.float32)
    act = rng.uniform(-1, 1, (n, act_dim)).astype(np.float32)
    terms = rng.standard_normal((n, SPEC.n_terms)).astype(np.float32)
    done = np.zeros(n, dtype=bool)
    done[999::1000] = True
    return obs, act, terms, done


def measure(benchmark, key: tuple[str, str, int], fn) -> None:
    fn()  # warm-up (allocator, lazy optimizer state)
    benchmark.pedantic(fn, rounds=ROUNDS, iterations=1)
    if timed(benchmark):
        best_seconds[key] = benchmark.stats.stats.min / STEPS


# ----------------------------------------------------------------- ours
def new_agent(algo: str, obs_dim: int, act_dim: int):
    """RC-TD3 or RC-SAC with the paper's networks on [-1, 1] actions, seeded."""
    torch.manual_seed(0)
    low, high = -np.ones(act_dim, np.float32), np.ones(act_dim, np.float32)
    if algo == "td3":
        return rc_td3.RCTD3(obs_dim, act_dim, low, high, rc_td3.Args(gamma=0.99))
    return rc_sac.RCSAC(obs_dim, act_dim, low, high, rc_sac.Args(gamma=0.99))


def ours(algo: str, obs_dim: int, act_dim: int):
    agent = new_agent(algo, obs_dim, act_dim)
    buffer = TermReplayBuffer(FILL + 100, (obs_dim,), act_dim, SPEC.n_terms)
    obs, act, terms, done = random_data(obs_dim, act_dim)
    for i in range(FILL):
        buffer.add(obs[i], act[i], terms[i], False, obs[i + 1], done[i])
    curriculum = RewardCurriculum(SPEC, mode="auto", threshold=-50.0)
    rng = np.random.default_rng(0)

    def run():
        for _ in range(STEPS):  # the real loop: phase weights from the curriculum, r = terms @ w
            agent.update(buffer.sample(BATCH, rng), curriculum.weights())
        agent.end_iteration()
        curriculum.observe(STEPS, agent.fit_loss())

    return run


# ----------------------------------------------------------------- SB3
def sb3(algo: str, obs_dim: int, act_dim: int):
    from stable_baselines3 import SAC, TD3
    from stable_baselines3.common.env_util import DummyVecEnv

    obs_space, act_space = spaces(obs_dim, act_dim)

    class Dummy(gym.Env):
        observation_space, action_space = obs_space, act_space

        def reset(self, *, seed=None, options=None):
            return np.zeros(obs_dim, np.float32), {}

        def step(self, action):
            return np.zeros(obs_dim, np.float32), 0.0, False, False, {}

    cls = TD3 if algo == "td3" else SAC
    kwargs = dict(
        policy_kwargs={"net_arch": [256, 256]},
        learning_rate=3e-4,
        batch_size=BATCH,
        buffer_size=FILL + 100,
        tau=0.005,
        gamma=0.99,
        learning_starts=0,
        device="cpu",
        seed=0,
    )
    if algo == "sac":
        kwargs["ent_coef"] = "auto_1.0"
    model = cls("MlpPolicy", DummyVecEnv([Dummy]), **kwargs)
    obs, act, terms, done = random_data(obs_dim, act_dim)
    rb = model.replay_buffer
    rb.observations[:FILL, 0] = obs[:-1]
    rb.next_observations[:FILL, 0] = obs[1:]
    rb.actions[:FILL, 0] = act
    rb.rewards[:FILL, 0] = terms[:, 0]
    rb.dones[:FILL, 0] = done
    rb.pos = FILL
    model._setup_learn(total_timesteps=1, progress_bar=False)

    def run():
        model.train(gradient_steps=STEPS, batch_size=BATCH)

    return run


# ----------------------------------------------------------------- CleanRL-style
class QNetwork(nn.Module):
    def __init__(self, obs_dim, act_dim):
        super().__init__()
        self.fc1 = nn.Linear(obs_dim + act_dim, 256)
        self.fc2 = nn.Linear(256, 256)
        self.fc3 = nn.Linear(256, 1)

    def forward(self, x, a):
        x = torch.cat([x, a], 1)
        return self.fc3(F.relu(self.fc2(F.relu(self.fc1(x)))))


class TD3Actor(nn.Module):
    def __init__(self, obs_dim, act_dim):
        super().__init__()
        self.fc1, self.fc2 = nn.Linear(obs_dim, 256), nn.Linear(256, 256)
        self.fc_mu = nn.Linear(256, act_dim)
        self.register_buffer("action_scale", torch.ones(act_dim))
        self.register_buffer("action_bias", torch.zeros(act_dim))

    def forward(self, x):
        x = torch.tanh(self.fc_mu(F.relu(self.fc2(F.relu(self.fc1(x))))))
        return x * self.action_scale + self.action_bias


class SACActor(nn.Module):
    def __init__(self, obs_dim, act_dim):
        super().__init__()
        self.fc1, self.fc2 = nn.Linear(obs_dim, 256), nn.Linear(256, 256)
        self.fc_mean, self.fc_logstd = nn.Linear(256, act_dim), nn.Linear(256, act_dim)
        self.register_buffer("action_scale", torch.ones(act_dim))
        self.register_buffer("action_bias", torch.zeros(act_dim))

    def get_action(self, x):
        x = F.relu(self.fc2(F.relu(self.fc1(x))))
        mean, log_std = self.fc_mean(x), torch.tanh(self.fc_logstd(x))
        log_std = -5 + 0.5 * (2 - -5) * (log_std + 1)
        normal = torch.distributions.Normal(mean, log_std.exp())
        x_t = normal.rsample()
        y_t = torch.tanh(x_t)
        action = y_t * self.action_scale + self.action_bias
        log_prob = normal.log_prob(x_t) - torch.log(self.action_scale * (1 - y_t.pow(2)) + 1e-6)
        return action, log_prob.sum(1, keepdim=True)


def cleanrl(algo: str, obs_dim: int, act_dim: int):
    """cleanrl/td3_continuous_action.py and sac_continuous_action.py's update loops (SAC with
    policy_frequency = target_network_frequency = 1, the paper's schedule), SB3's ReplayBuffer."""
    from stable_baselines3.common.buffers import ReplayBuffer

    torch.manual_seed(0)
    obs_space, act_space = spaces(obs_dim, act_dim)
    rb = ReplayBuffer(FILL + 100, obs_space, act_space, "cpu", handle_timeout_termination=False)
    obs, act, terms, done = random_data(obs_dim, act_dim)
    rb.observations[:FILL, 0], rb.next_observations[:FILL, 0] = obs[:-1], obs[1:]
    rb.actions[:FILL, 0], rb.rewards[:FILL, 0], rb.dones[:FILL, 0] = act, terms[:, 0], done
    rb.pos = FILL
    qf1, qf2 = QNetwork(obs_dim, act_dim), QNetwork(obs_dim, act_dim)
    qf1_t, qf2_t = QNetwork(obs_dim, act_dim), QNetwork(obs_dim, act_dim)
    qf1_t.load_state_dict(qf1.state_dict())
    qf2_t.load_state_dict(qf2.state_dict())
    q_opt = torch.optim.Adam(list(qf1.parameters()) + list(qf2.parameters()), lr=3e-4)
    gamma, tau = 0.99, 0.005
    if algo == "td3":
        actor, actor_t = TD3Actor(obs_dim, act_dim), TD3Actor(obs_dim, act_dim)
        actor_t.load_state_dict(actor.state_dict())
        a_opt = torch.optim.Adam(actor.parameters(), lr=3e-4)

        def run():
            for step in range(STEPS):
                data = rb.sample(BATCH)
                with torch.no_grad():
                    clipped_noise = (torch.randn_like(data.actions) * 0.2).clamp(-0.5, 0.5)
                    next_a = (actor_t(data.next_observations) + clipped_noise).clamp(-1, 1)
                    qf1_next = qf1_t(data.next_observations, next_a)
                    qf2_next = qf2_t(data.next_observations, next_a)
                    min_next = torch.min(qf1_next, qf2_next)
                    next_q = data.rewards.flatten() + (1 - data.dones.flatten()) * gamma * (
                        min_next
                    ).view(-1)
                qf1_a = qf1(data.observations, data.actions).view(-1)
                qf2_a = qf2(data.observations, data.actions).view(-1)
                qf_loss = F.mse_loss(qf1_a, next_q) + F.mse_loss(qf2_a, next_q)
                q_opt.zero_grad()
                qf_loss.backward()
                q_opt.step()
                if step % 2 == 0:
                    actor_loss = -qf1(data.observations, actor(data.observations)).mean()
                    a_opt.zero_grad()
                    actor_loss.backward()
                    a_opt.step()
                    for net, target in ((actor, actor_t), (qf1, qf1_t), (qf2, qf2_t)):
                        for p, tp in zip(net.parameters(), target.parameters(), strict=True):
                            tp.data.copy_(tau * p.data + (1 - tau) * tp.data)

        return run

    actor = SACActor(obs_dim, act_dim)
    a_opt = torch.optim.Adam(actor.parameters(), lr=3e-4)
    target_entropy = -float(act_dim)
    log_alpha = torch.zeros(1, requires_grad=True)
    alpha_opt = torch.optim.Adam([log_alpha], lr=3e-4)

    def run():
        for _ in range(STEPS):
            alpha = log_alpha.exp().item()
            data = rb.sample(BATCH)
            with torch.no_grad():
                next_a, next_logp = actor.get_action(data.next_observations)
                qf1_next = qf1_t(data.next_observations, next_a)
                qf2_next = qf2_t(data.next_observations, next_a)
                min_next = torch.min(qf1_next, qf2_next) - alpha * next_logp
                next_q = data.rewards.flatten() + (1 - data.dones.flatten()) * gamma * (
                    min_next
                ).view(-1)
            qf1_a = qf1(data.observations, data.actions).view(-1)
            qf2_a = qf2(data.observations, data.actions).view(-1)
            qf_loss = F.mse_loss(qf1_a, next_q) + F.mse_loss(qf2_a, next_q)
            q_opt.zero_grad()
            qf_loss.backward()
            q_opt.step()
            pi, log_pi = actor.get_action(data.observations)
            min_q_pi = torch.min(qf1(data.observations, pi), qf2(data.observations, pi))
            actor_loss = ((alpha * log_pi) - min_q_pi).mean()
            a_opt.zero_grad()
            actor_loss.backward()
            a_opt.step()
            with torch.no_grad():
                _, log_pi = actor.get_action(data.observations)
            alpha_loss = (-log_alpha.exp() * (log_pi + target_entropy)).mean()
            alpha_opt.zero_grad()
            alpha_loss.backward()
            alpha_opt.step()
            for net, target in ((qf1, qf1_t), (qf2, qf2_t)):
                for p, tp in zip(net.parameters(), target.parameters(), strict=True):
                    tp.data.copy_(tau * p.data + (1 - tau) * tp.data)

    return run


VARIANTS = {"rc": ours, "sb3": sb3, "cleanrl": cleanrl}


@pytest.mark.parametrize("obs_dim, act_dim", SHAPES, ids=lambda v: str(v))
@pytest.mark.parametrize("impl", list(VARIANTS))
@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_update_speed(benchmark, algo, impl, obs_dim, act_dim):
    fn = VARIANTS[impl](algo, obs_dim, act_dim)
    benchmark.group = f"{algo} obs {obs_dim} act {act_dim}"
    measure(benchmark, (algo, impl, obs_dim), fn)


class StoredReward:
    """Stands in for a batch's ``terms`` in the stored-reward update: ``@ weights`` returns the
    sampled scalar reward as it is, so that update does no re-weighting at all."""

    def __init__(self, reward: torch.Tensor):
        self.reward = reward

    def __matmul__(self, weights: torch.Tensor) -> torch.Tensor:
        return self.reward


def reweight_pair(algo: str, obs_dim: int, act_dim: int):
    """Two ``STEPS``-update rounds of the same agent code on the same data: ``term`` samples term
    vectors and computes ``r = terms @ curriculum.weights()`` (the real loop), ``stored`` samples a
    buffer whose one column is that ``r``, precomputed."""
    obs, act, terms, done = random_data(obs_dim, act_dim)
    curriculum = RewardCurriculum(SPEC, mode="off")
    reward = terms @ SPEC.weights().astype(np.float32)
    rounds = {}
    for name in ("term", "stored"):
        agent = new_agent(algo, obs_dim, act_dim)
        buffer = TermReplayBuffer(FILL + 100, (obs_dim,), act_dim, SPEC.n_terms)
        if name == "stored":
            buffer.terms = np.zeros(buffer.capacity, np.float32)  # one scalar per row
        values = terms if name == "term" else reward
        for i in range(FILL):
            buffer.add(obs[i], act[i], values[i], False, obs[i + 1], done[i])
        rng = np.random.default_rng(0)

        def run(agent=agent, buffer=buffer, rng=rng, stored=name == "stored"):
            weights = curriculum.weights()  # once per iteration, as in the agents' loop
            for _ in range(STEPS):
                batch = buffer.sample(BATCH, rng)
                if stored:
                    batch["terms"] = StoredReward(batch["terms"])
                agent.update(batch, weights)
            agent.end_iteration()

        rounds[name] = run
    return rounds["term"], rounds["stored"]


def interleaved(benchmark, timed, other, group: str, names: tuple[str, str]) -> tuple[float, float]:
    """Best round of ``timed`` (benchmarked) and of ``other``, the two alternating (each ``other``
    round is the untimed setup of a ``timed`` round) so both see the same state of the machine."""
    other_s = []

    def timed_other_round():
        start = time.perf_counter()
        other()
        other_s.append(time.perf_counter() - start)

    timed()  # warm-up
    other()
    benchmark.group = group
    benchmark.pedantic(timed, setup=timed_other_round, rounds=ROUNDS, iterations=1)
    require(
        {names[0]: benchmark.stats, names[1]: other_s or None},
        list(names),
        "run without --benchmark-disable",
    )
    return benchmark.stats.stats.min, min(other_s)


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_reweight_cost(benchmark, algo):
    """Re-weighting stored terms costs <= 2 % of an update: the best ``term`` round against the
    best ``stored`` round, the two alternating (each ``stored`` round is the untimed setup of a
    ``term`` round) so both see the same state of the machine."""
    term, stored = reweight_pair(algo, 17, 6)
    group = f"re-weighting {algo} obs 17 act 6"
    term_s, stored_best = interleaved(benchmark, term, stored, group, ("term", "stored"))
    overhead = 100 * (term_s / stored_best - 1)
    best_seconds[(algo, "reweight", 17)] = term_s / STEPS
    best_seconds[(algo, "stored", 17)] = stored_best / STEPS
    benchmark.extra_info.update(
        {"stored_s_best": stored_best, "term_s_best": term_s, "overhead_pct": overhead}
    )
    print(f"{algo}: re-weighting overhead {overhead:.2f} % of an update")
    assert overhead <= 2.0, (algo, term_s, stored_best)


def critic_pair(algo: str, obs_dim: int, act_dim: int, critic: str = "decomposed"):
    """Two ``STEPS``-update rounds on the same data and weights: the scalar critic and
    ``critic``, a decomposed one (one head per term of ``SPEC``, the robot's five; SAC one more)."""
    obs, act, terms, done = random_data(obs_dim, act_dim)
    curriculum = RewardCurriculum(SPEC, mode="off")
    rounds = {}
    for name in ("scalar", critic):
        torch.manual_seed(0)
        low, high = -np.ones(act_dim, np.float32), np.ones(act_dim, np.float32)
        module = rc_td3 if algo == "td3" else rc_sac
        agent_type = rc_td3.RCTD3 if algo == "td3" else rc_sac.RCSAC
        heads = np.ones(SPEC.n_terms) if name != "scalar" else None
        args = module.Args(gamma=0.99, critic=name)
        agent = agent_type(obs_dim, act_dim, low, high, args, head_loss_weights=heads)
        buffer = TermReplayBuffer(FILL + 100, (obs_dim,), act_dim, SPEC.n_terms)
        for i in range(FILL):
            buffer.add(obs[i], act[i], terms[i], False, obs[i + 1], done[i])
        rng = np.random.default_rng(0)

        def run(agent=agent, buffer=buffer, rng=rng):
            weights = curriculum.weights()
            for _ in range(STEPS):
                agent.update(buffer.sample(BATCH, rng), weights)
            agent.end_iteration()

        rounds[name] = run
    return rounds[critic], rounds["scalar"]


@pytest.mark.parametrize("obs_dim, act_dim", SHAPES, ids=lambda v: str(v))
@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_decomposed_critic_cost(benchmark, algo, obs_dim, act_dim):
    """The decomposed critic's wider last layer (and the weighted value it is read through)
    costs <= 5 % of an update: best decomposed round against best scalar round, alternating."""
    decomposed, scalar = critic_pair(algo, obs_dim, act_dim)
    group = f"decomposed critic {algo} obs {obs_dim} act {act_dim}"
    split_s, scalar_best = interleaved(
        benchmark, decomposed, scalar, group, ("decomposed", "scalar")
    )
    overhead = 100 * (split_s / scalar_best - 1)
    best_seconds[(algo, "decomposed", obs_dim)] = split_s / STEPS
    best_seconds[(algo, "scalar", obs_dim)] = scalar_best / STEPS
    benchmark.extra_info.update({"overhead_pct": overhead})
    print(f"{algo} obs {obs_dim}: decomposed critic overhead {overhead:.2f} % of an update")
    assert overhead <= 5.0, (algo, obs_dim, split_s, scalar_best)


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_separate_heads_cost(benchmark, algo):
    """What hidden layers per head cost (``--critic decomposed-separate``, the robot's five terms,
    SAC six heads): measured and printed; it must stay below the cost of ``heads`` whole updates,
    i.e. the batched stacks must be cheaper than one update per head."""
    separate, scalar = critic_pair(algo, 17, 6, critic="decomposed-separate")
    group = f"separate heads {algo} obs 17 act 6"
    separate_s, scalar_best = interleaved(
        benchmark, separate, scalar, group, ("decomposed-separate", "scalar")
    )
    heads = SPEC.n_terms + (algo == "sac")
    ratio = separate_s / scalar_best
    benchmark.extra_info.update({"ratio": ratio, "heads": heads})
    print(f"{algo} obs 17: {heads} separate heads cost {ratio:.2f}x a scalar critic's update")
    assert ratio < heads, (algo, separate_s, scalar_best)


def test_speed_ratios():
    """Ratios of the best rounds above (run with the whole file): vs SB3 and CleanRL, and the
    re-weighting overhead."""
    keys = [(a, impl, o) for a in ("td3", "sac") for impl in VARIANTS for o, _ in SHAPES]
    keys += [(a, kind, 17) for a in ("td3", "sac") for kind in ("reweight", "stored")]
    keys += [(a, k, o) for a in ("td3", "sac") for k in ("decomposed", "scalar") for o, _ in SHAPES]
    require(best_seconds, keys, "run the whole file (make bench)")
    rows = {}
    for algo in ("td3", "sac"):
        for obs_dim, _ in SHAPES:
            t = {impl: best_seconds[(algo, impl, obs_dim)] for impl in VARIANTS}
            split = best_seconds[(algo, "decomposed", obs_dim)]
            rows[f"{algo} obs {obs_dim}"] = {
                "updates_per_s": {k: round(1 / v, 1) for k, v in t.items()},
                "vs_sb3": round(t["sb3"] / t["rc"], 2),
                "vs_cleanrl": round(t["cleanrl"] / t["rc"], 2),
                "decomposed_overhead_pct": round(
                    100 * (split / best_seconds[(algo, "scalar", obs_dim)] - 1), 2
                ),
            }
        reweight = best_seconds[(algo, "reweight", 17)] / best_seconds[(algo, "stored", 17)]
        rows[f"{algo} obs 17"]["reweight_overhead_pct"] = round(100 * (reweight - 1), 2)
    out = Path(".benchmarks")
    out.mkdir(exist_ok=True)
    (out / "agent_speed_ratios.json").write_text(json.dumps({"threads": THREADS, **rows}, indent=2))
    print(json.dumps(rows, indent=2))


def profile_breakdown(algo: str, obs_dim: int = 17, act_dim: int = 6, steps: int = STEPS) -> None:
    """Print where an update's time goes (``torch.profiler``, self CPU time by op category)."""
    from torch.profiler import ProfilerActivity, profile

    torch.set_num_threads(THREADS)
    run = ours(algo, obs_dim, act_dim)
    run()
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        run()
    categories = {
        "matrix products": ("aten::mm", "aten::addmm", "aten::bmm", "aten::baddbmm"),
        "Adam": (
            "Optimizer.step#Adam.step",
            "aten::_fused_adam_",
            "Optimizer.zero_grad#Adam.zero_grad",
        ),
        "ReLU fwd + bwd": ("aten::clamp_min", "aten::threshold_backward"),
        "Polyak lerp_": ("aten::lerp_",),
    }
    events = prof.key_averages()
    total = sum(e.self_cpu_time_total for e in events)
    n_ops = sum(e.count for e in events)
    print(
        f"{algo} obs {obs_dim} act {act_dim}, {THREADS} thread(s): "
        f"{total / steps:.0f} us profiled self time and {n_ops / steps:.0f} ops per update"
    )
    rest = total
    for name, ops in categories.items():
        t = sum(e.self_cpu_time_total for e in events if e.key in ops)
        rest -= t
        print(f"  {name:<18} {t / steps:7.0f} us  {100 * t / total:4.0f} %")
    print(f"  {'everything else':<18} {rest / steps:7.0f} us  {100 * rest / total:4.0f} %")


if __name__ == "__main__":  # python tests/benchmarks/test_agent_speed.py
    for _algo in ("td3", "sac"):
        profile_breakdown(_algo)
