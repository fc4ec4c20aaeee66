"""Roll out a random policy on DM Control tasks and print the per-term episode returns.

python -m rc_envs.demo --env-id rc_envs/finger-spin-v0 --episodes 2 --w-c 0.5
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import rc_envs


def random_rollout_returns(env_id: str, episodes: int, w_c: float, seed: int) -> dict[str, float]:
    """Mean per-term, base, training-weight and report-weight returns of a uniform random policy."""
    env = gym.make(env_id, w_c=w_c)
    spec = rc_envs.reward_spec_of(env)
    env.action_space.seed(seed)
    totals = np.zeros(spec.n_terms)
    for episode in range(episodes):
        env.reset(seed=seed + episode)
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(env.action_space.sample())
            totals += spec.term_vector(info["reward_terms"])
            done = terminated or truncated
    env.close()
    mean = totals / episodes
    table = dict(zip(spec.terms, mean.tolist(), strict=True))
    table["r_b"] = float(mean @ spec.base_weights())
    table[f"r (w_c={spec.w_c:g})"] = float(mean @ spec.weights())
    table[f"r (report w_c={spec.report_w_c:g})"] = float(mean @ spec.weights(spec.report_w_c))
    return table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env-id", action="append", help="repeatable; default: three tasks")
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--w-c", type=float, default=1.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    env_ids = args.env_id or [
        "rc_envs/cartpole-swingup-v0",
        "rc_envs/finger-spin-v0",
        "rc_envs/walker-walk-v0",
    ]
    print(f"random policy, {args.episodes} episode(s) per task, w_c={args.w_c:g}")
    rows = {
        env_id: random_rollout_returns(env_id, args.episodes, args.w_c, args.seed)
        for env_id in env_ids
    }
    columns = list(next(iter(rows.values())))
    print(f"{'env':32s}" + "".join(f"{c:>20s}" for c in columns))
    for env_id, row in rows.items():
        print(f"{env_id:32s}" + "".join(f"{row[c]:>20.2f}" for c in columns))


if __name__ == "__main__":
    main()
