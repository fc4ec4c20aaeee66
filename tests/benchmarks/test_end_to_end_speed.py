"""End to end: RC-TD3 / RC-SAC training vs Stable-Baselines3 TD3 / SAC on a DM Control task.

Both sides run the paper's schedule on ``rc_envs/cheetah-run-v0`` (obs 17, act 6): ``WARMUP`` random
steps, then iterations of 1000 env steps followed by 1000 gradient steps (replay ratio 1), batch
128, 2x256 ReLU MLPs, Adam 3e-4, Polyak 0.005, buffer 1e6, one torch thread (``RC_BENCH_THREADS``).
Ours is ``rc_agents.rc_td3.main`` / ``rc_sac.main`` as a user runs it (metrics.jsonl, TensorBoard,
the final checkpoint and summary included); SB3's is ``model.learn`` with ``train_freq=1000`` and
``gradient_steps=1000``. Both make the same ``UPDATES`` gradient steps: ours trains after every
iteration from the one that reaches ``learning_starts`` on, SB3 only once ``num_timesteps`` exceeds
its ``learning_starts``, so SB3 gets ``WARMUP - 1`` (checked on both sides). One round = ``STEPS``
env steps; the best of ``ROUNDS`` counts. ``test_end_to_end_ratios`` reports RC / SB3 and asserts
the agents' speed target, RC >= 1.3x SB3, for both algorithms.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import rc_envs  # noqa: F401  (registers the IDs)
from rc_agents import rc_sac, rc_td3
from rc_agents.runlog import read_metrics
from tests.benchmarks.threads import THREADS, bench_threads  # noqa: F401  (autouse)

pytestmark = pytest.mark.benchmark

ENV = "rc_envs/cheetah-run-v0"
WARMUP, STEPS, ROUNDS = 1000, 4000, 3
UPDATES = STEPS - WARMUP + 1000
best: dict[tuple[str, str], float] = {}


def ours(algo: str):
    module = rc_td3 if algo == "td3" else rc_sac
    counter = iter(range(1000))

    def run():
        with tempfile.TemporaryDirectory() as runs:
            name = f"bench{next(counter)}"
            module.main(
                module.Args(
                    env_id=ENV, total_timesteps=STEPS, learning_starts=WARMUP, eval_every=0,
                    checkpoint_every=0, progress=False, runs_dir=runs, torch_threads=THREADS,
                    run_name=name,
                )
            )  # fmt: skip
            last = read_metrics(Path(runs) / name, "iteration")[-1]
            assert last["updates"] == UPDATES, last

    return run


def sb3(algo: str):
    from stable_baselines3 import SAC, TD3
    from stable_baselines3.common.noise import NormalActionNoise

    def run():
        env = gym.make(ENV)
        kwargs = dict(
            policy_kwargs={"net_arch": [256, 256]}, learning_rate=3e-4, batch_size=128,
            buffer_size=1_000_000, tau=0.005, learning_starts=WARMUP - 1, train_freq=(1000, "step"),
            gradient_steps=1000, device="cpu", seed=0, verbose=0,
        )  # fmt: skip
        if algo == "td3":
            noise = NormalActionNoise(np.zeros(6), 0.1 * np.ones(6))
            model = TD3("MlpPolicy", env, gamma=0.999, action_noise=noise, **kwargs)
        else:
            model = SAC("MlpPolicy", env, gamma=0.99, ent_coef="auto_1.0", **kwargs)
        model.learn(total_timesteps=STEPS)
        assert model._n_updates == UPDATES, model._n_updates
        env.close()

    return run


@pytest.mark.parametrize("impl", ["rc", "sb3"])
@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_end_to_end_speed(benchmark, algo, impl):
    fn = (ours if impl == "rc" else sb3)(algo)
    benchmark.group = f"end to end {algo} {ENV}"
    benchmark.pedantic(fn, rounds=ROUNDS, iterations=1)
    if benchmark.stats is not None:  # None under --benchmark-disable
        best[(algo, impl)] = benchmark.stats.stats.min


def test_end_to_end_ratios():
    """RC >= 1.3x SB3 end to end (run with the whole file)."""
    if len(best) < 4:
        pytest.skip("run the whole file: the ratios need every variant")
    rows = {
        algo: {
            "env_steps_per_s": {
                impl: round(STEPS / best[(algo, impl)], 1) for impl in ("rc", "sb3")
            },
            "vs_sb3": round(best[(algo, "sb3")] / best[(algo, "rc")], 2),
        }
        for algo in ("td3", "sac")
    }
    out = Path(".benchmarks")
    out.mkdir(exist_ok=True)
    (out / "end_to_end_ratios.json").write_text(json.dumps({"threads": THREADS, **rows}, indent=2))
    print(json.dumps(rows, indent=2))
    for algo, row in rows.items():
        assert row["vs_sb3"] >= 1.3, (algo, row)
