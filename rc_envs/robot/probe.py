"""How hard is a robot configuration? Outcomes and per-term returns of scripted policies.

    python -m rc_envs.robot.probe --episodes 200
    python -m rc_envs.robot.probe --episodes 200 --env-kwargs map_size=24 n_static=12

Runs ``--episodes`` episodes (reset seeds 0, 1, ...) of each policy — ``pure-pursuit`` (the
reference controller of :mod:`rc_envs.robot.controllers`) and ``random`` (uniform actions, what the
agents' warm-up collects) — and prints per policy the share of each outcome (goal, collision,
timeout), the mean episode length, the mean of r_gp = goal + 0.25 progress and of each term's
episode sum. A change to the map generator's free parameters (map size, start-goal distance,
obstacle counts) shows here in seconds, before any training.
"""

from __future__ import annotations

import argparse
import os
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import rc_envs  # noqa: E402, F401  (registers the IDs)
from rc_envs.kwargs import parse_env_kwargs  # noqa: E402
from rc_envs.robot import rewards  # noqa: E402
from rc_envs.robot.controllers import PurePursuit  # noqa: E402

ENV_ID = "rc_envs/MobileRobot-v0"
OUTCOMES = ("goal", "collision", "timeout")


@dataclass(frozen=True)
class ProbeResult:
    """Outcome shares and means over the episodes of one policy."""

    policy: str
    episodes: int
    outcomes: dict[str, float]
    length: float
    r_gp: float
    terms: dict[str, float]


def run_policy(
    name: str, make_policy: Callable[[gym.Env], Callable], episodes: int, env_kwargs: dict
) -> ProbeResult:
    """``episodes`` episodes of the policy ``make_policy(env)`` returns, reset seeds 0, 1, ..."""
    env = gym.make(ENV_ID, **env_kwargs)
    outcomes: Counter[str] = Counter()
    lengths, sums = [], []
    try:
        for seed in range(episodes):
            obs, _ = env.reset(seed=seed)
            policy = make_policy(env)
            total, length, done = dict.fromkeys(rewards.TERMS, 0.0), 0, False
            while not done:
                obs, _, terminated, truncated, info = env.step(policy(obs))
                for k, v in info["reward_terms"].items():
                    total[k] += v
                length, done = length + 1, terminated or truncated
            outcomes[str(info["outcome"])] += 1
            lengths.append(length)
            sums.append(total)
    finally:
        env.close()
    terms = {k: float(np.mean([s[k] for s in sums])) for k in rewards.TERMS}
    return ProbeResult(
        policy=name,
        episodes=episodes,
        outcomes={k: outcomes[k] / episodes for k in OUTCOMES},
        length=float(np.mean(lengths)),
        r_gp=terms["goal"] + rewards.PROGRESS_WEIGHT * terms["progress"],
        terms=terms,
    )


def pure_pursuit(env: gym.Env) -> Callable:
    return PurePursuit.for_env(env)


def random_actions(env: gym.Env) -> Callable:
    rng = np.random.default_rng(int(env.unwrapped.np_random.integers(2**31)))
    space = env.action_space
    return lambda _obs: rng.uniform(space.low, space.high).astype(np.float32)


POLICIES = {"pure-pursuit": pure_pursuit, "random": random_actions}


def format_row(r: ProbeResult) -> str:
    shares = " ".join(f"{k} {r.outcomes[k]:.2f}" for k in OUTCOMES)
    terms = " ".join(f"{k} {v:+.1f}" for k, v in r.terms.items() if k != "goal")
    return f"{r.policy:>12}  {shares}  length {r.length:5.1f}  r_gp {r.r_gp:6.1f}  sums: {terms}"


def main(argv: list[str] | None = None) -> list[ProbeResult]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--env-kwargs", nargs="*", default=[], metavar="KEY=VALUE")
    parser.add_argument("--policies", nargs="*", default=list(POLICIES), choices=list(POLICIES))
    args = parser.parse_args(argv)
    if args.episodes < 1:
        raise SystemExit(f"error: --episodes must be positive, got {args.episodes}")
    try:
        env_kwargs = parse_env_kwargs(args.env_kwargs)
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    print(f"{ENV_ID} {env_kwargs or '(defaults)'}, {args.episodes} episodes per policy")
    results = []
    for name in args.policies:
        results.append(run_policy(name, POLICIES[name], args.episodes, env_kwargs))
        print(format_row(results[-1]), flush=True)
    return results


if __name__ == "__main__":
    main()
