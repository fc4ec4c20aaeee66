"""End to end: RC-TD3 / RC-SAC training vs Stable-Baselines3 TD3 / SAC on a DM Control task.

Both sides run the paper's schedule on ``rc_envs/cheetah-run-v0`` (obs 17, act 6): ``WARMUP`` random
steps, then iterations of 1000 env steps followed by 1000 gradient steps (replay ratio 1), batch
128, 2x256 ReLU MLPs, Adam 3e-4, Polyak 0.005, buffer 1e6, one torch thread (``RC_BENCH_THREADS``).
Ours is ``rc_agents.rc_td3.main`` / ``rc_sac.main`` as a user runs it (metrics.jsonl, TensorBoard,
the final checkpoint and summary included); SB3's is ``model.learn`` with ``train_freq=1000`` and
``gradient_steps=1000``. Both make the same ``UPDATES`` gradient steps: ours trains after every
iteration from the one that reaches ``learning_starts`` on, SB3 only once ``num_timesteps`` exceeds
its ``learning_starts``, so SB3 gets ``WARMUP - 1`` (checked on both sides). One round = ``STEPS``
env steps. The two sides' rounds alternate, SB3 first and last (S R S R ... R S, ``ROUNDS`` RC
rounds): the SB3 time of a round beside an RC round over that RC round's time is one paired ratio,
and the median of the ``2 * ROUNDS`` paired ratios must meet the agents' speed target
(``TARGETS``: RC-TD3 >= 1.2x SB3 TD3, RC-SAC >= 1.3x SB3 SAC). Interleaving makes both sides see the same state of the machine: between
separate runs of the benchmark SB3's time moved by 12 %, more than either side's rounds within one
run. Results: ``.benchmarks/end_to_end_ratios.json`` and the benchmark's ``extra_info``. Under
``--benchmark-disable`` one untimed round of each side runs and the test checks only that both made
``UPDATES`` gradient steps (no speed is compared).
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import rc_envs  # noqa: F401  (registers the IDs)
from rc_agents import rc_sac, rc_td3
from rc_agents.runlog import read_metrics
from tests.benchmarks.targets import record, timed
from tests.benchmarks.threads import THREADS, bench_threads  # noqa: F401  (autouse)

pytestmark = pytest.mark.benchmark

ENV = "rc_envs/cheetah-run-v0"
WARMUP, STEPS, ROUNDS = 1000, 4000, 4
UPDATES = STEPS - WARMUP + 1000


def ours(algo: str):
    module = rc_td3 if algo == "td3" else rc_sac
    counter = iter(range(1000))

    def run():
        run.rounds += 1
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

    run.rounds = 0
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


def paired_ratios(sb3_s: list[float], rc_s: list[float]) -> list[float]:
    """SB3 / RC time of every adjacent pair of the interleaved sequence S1 R1 S2 R2 ... Sn Rn S(n+1):
    each RC round is compared with the SB3 round just before it and the one just after it, so
    neither side always runs first and slow drift of the machine cancels out."""
    if len(sb3_s) != len(rc_s) + 1:
        raise ValueError(
            f"need one more SB3 round than RC rounds, got {len(sb3_s)} and {len(rc_s)}"
        )
    return [s / r for s, r in zip(sb3_s[:-1], rc_s, strict=True)] + [
        s / r for s, r in zip(sb3_s[1:], rc_s, strict=True)
    ]


TARGETS = {"td3": 1.2, "sac": 1.3}
"""SB3 time / RC time, median over the paired rounds. TD3's 1.3x was retired: its update already
runs the same matrix products as SB3's at the core's speed (docs/performance.md)."""


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_end_to_end_speed(benchmark, algo):
    """RC >= TARGETS[algo] x SB3 end to end: the median SB3 / RC time over adjacent interleaved
    rounds."""
    sb3_round, sb3_s = sb3(algo), []

    def timed_sb3_round():  # pedantic's setup: runs before each timed RC round, untimed there
        start = time.perf_counter()
        sb3_round()
        sb3_s.append(time.perf_counter() - start)

    benchmark.group = f"end to end {algo} {ENV}"
    rc_round = ours(algo)
    benchmark.pedantic(rc_round, setup=timed_sb3_round, rounds=ROUNDS, iterations=1)
    if not timed(benchmark):  # --benchmark-disable: one untimed round of each side, no speed
        assert rc_round.rounds == len(sb3_s) == 1  # each asserted its UPDATES gradient steps
        return
    timed_sb3_round()  # the closing SB3 round, so every RC round has an SB3 round on each side
    rc_s = list(benchmark.stats.stats.data)
    ratios = paired_ratios(sb3_s, rc_s)
    row = {
        "rc_s": [round(t, 2) for t in rc_s],
        "sb3_s": [round(t, 2) for t in sb3_s],
        "paired_ratios": [round(r, 3) for r in ratios],
        "median_ratio": round(statistics.median(ratios), 3),
        "best_of_ratio": round(min(sb3_s) / min(rc_s), 3),
        "env_steps_per_s": {"rc": round(STEPS / min(rc_s), 1), "sb3": round(STEPS / min(sb3_s), 1)},
    }
    benchmark.extra_info.update(row)
    record("end_to_end_ratios", THREADS, algo, row)
    assert row["median_ratio"] >= TARGETS[algo], (algo, row)


def test_paired_ratios():
    assert paired_ratios([3.0, 6.0], [2.0]) == [1.5, 3.0]
    with pytest.raises(ValueError, match="one more SB3 round"):
        paired_ratios([1.0], [1.0])
