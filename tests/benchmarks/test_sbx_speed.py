"""End to end, three ways: RC-TD3 / RC-SAC against Stable-Baselines3 (PyTorch) and SBX (JAX).

All sides run the paper's schedule on ``rc_envs/cheetah-run-v0`` (obs 17, act 6): ``WARMUP``
random steps, then iterations of ``ITER_STEPS`` env steps followed by as many gradient steps, 2x256
ReLU MLPs, batch 128, Adam 3e-4, gamma 0.999, Polyak 0.005, buffer 1e6; TD3 with exploration
noise 0.1 and policy delay 2, SAC with alpha from 1.0 tuned. Ours is ``rc_td3.main`` /
``rc_sac.main`` as a user runs it (``RC_BENCH_COMPILE=1``: with ``--compile``), SB3's and SBX's
``model.learn`` with ``train_freq=ITER_STEPS`` and ``gradient_steps=ITER_STEPS``; every side makes
``UPDATES`` gradient steps (checked).

Each round is one fresh process (``python -m tests.benchmarks.test_sbx_speed run SIDE ALGO``)
pinned to ``RC_BENCH_THREADS`` cores (``os.sched_setaffinity``; torch on as many threads; JAX's
XLA would otherwise spread its ops over every core). Two times per round:

- **whole process**: from starting the process to its exit (imports, JAX's jit compilation,
  torch's compilation under ``RC_BENCH_COMPILE``, the run, ours its logs and checkpoint);
- **steady state**: the iterations after the first, timed inside the run (ours from
  ``metrics.jsonl``'s ``time``, SB3's and SBX's from a callback at each rollout's start).

The sides' rounds alternate, SB3 and SBX before each RC round and once more at the end (S X R S X
R ... S X R S X, ``ROUNDS`` RC rounds): every RC round is paired with the round of each other side
just before it and just after it. Targets on the medians of the paired steady-state ratios
(``TARGETS``): RC >= 1.0x SBX and >= 1.5x SB3. Results: ``.benchmarks/sbx_ratios.json``.

Needs the ``bench`` extra (``make bench`` installs it). A small run that only proves the
benchmark works end to end: ``RC_BENCH_SBX_ITERATIONS=2 RC_BENCH_SBX_ITER_STEPS=200
RC_BENCH_SBX_ROUNDS=1`` (``SMALL`` in the results; no target is checked then).
"""

from __future__ import annotations

import importlib.util
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from tests.benchmarks.targets import record
from tests.benchmarks.test_end_to_end_speed import paired_ratios
from tests.benchmarks.threads import THREADS

pytestmark = pytest.mark.benchmark

ENV = "rc_envs/cheetah-run-v0"
ITERATIONS = int(os.environ.get("RC_BENCH_SBX_ITERATIONS", "4"))
ITER_STEPS = int(os.environ.get("RC_BENCH_SBX_ITER_STEPS", "1000"))
ROUNDS = int(os.environ.get("RC_BENCH_SBX_ROUNDS", "4"))
COMPILE = os.environ.get("RC_BENCH_COMPILE", "0") == "1"
WARMUP = ITER_STEPS
STEPS = WARMUP + (ITERATIONS - 1) * ITER_STEPS  # the first iteration trains after the warm-up
UPDATES = ITERATIONS * ITER_STEPS
SMALL = (ITERATIONS, ITER_STEPS, ROUNDS) != (4, 1000, 4)
GAMMA, LR, BATCH, TAU, NET = 0.999, 3e-4, 128, 0.005, [256, 256]
TARGETS = {"sbx": 1.0, "sb3": 1.5}
"""Median paired steady-state ratio (the other side's time / RC's) that RC must reach, both
agents."""
ROOT = Path(__file__).resolve().parents[2]
MODULE = "tests.benchmarks.test_sbx_speed"


def run_rc(algo: str) -> dict:
    """One run of ours; steady state from the iteration records' cumulative ``time``."""
    from rc_agents import rc_sac, rc_td3
    from rc_agents.runlog import read_metrics

    module = rc_td3 if algo == "td3" else rc_sac
    with tempfile.TemporaryDirectory() as runs:
        module.main(
            module.Args(
                env_id=ENV, total_timesteps=STEPS, learning_starts=WARMUP,
                steps_per_iter=ITER_STEPS, gamma=GAMMA, eval_every=0, checkpoint_every=0,
                progress=False, runs_dir=runs, run_name="bench", torch_threads=THREADS,
                compile=COMPILE,
            )
        )  # fmt: skip
        iterations = read_metrics(Path(runs) / "bench", "iteration")
    return {
        "updates": iterations[-1]["updates"],
        "steady_s": iterations[-1]["time"] - iterations[0]["time"],
    }


def run_sb3(algo: str, side: str) -> dict:
    """One run of SB3's (``side`` "sb3") or SBX's ("sbx") TD3 / SAC; steady state from the start
    of the second rollout to the end of ``learn``."""
    import gymnasium as gym
    import numpy as np
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    import rc_envs  # noqa: F401  (registers the IDs)

    if side == "sb3":
        import torch
        from stable_baselines3 import SAC, TD3

        torch.set_num_threads(THREADS)
    else:
        from sbx import SAC, TD3

    class RolloutStarts(BaseCallback):
        def __init__(self):
            super().__init__()
            self.starts: list[float] = []

        def _on_rollout_start(self) -> None:
            self.starts.append(time.perf_counter())

        def _on_step(self) -> bool:
            return True

    env = gym.make(ENV)
    kwargs = dict(
        policy_kwargs={"net_arch": NET}, learning_rate=LR, batch_size=BATCH, buffer_size=1_000_000,
        tau=TAU, gamma=GAMMA, learning_starts=WARMUP - 1, train_freq=(ITER_STEPS, "step"),
        gradient_steps=ITER_STEPS, seed=0, verbose=0,
    )  # fmt: skip
    if side == "sb3":
        kwargs["device"] = "cpu"
    if algo == "td3":
        noise = NormalActionNoise(np.zeros(6), 0.1 * np.ones(6))
        model = TD3("MlpPolicy", env, action_noise=noise, **kwargs)
    else:
        model = SAC("MlpPolicy", env, ent_coef="auto_1.0", **kwargs)
    callback = RolloutStarts()
    model.learn(total_timesteps=STEPS, callback=callback)
    end = time.perf_counter()
    env.close()
    return {"updates": model._n_updates, "steady_s": end - callback.starts[1]}


def round_of(side: str, algo: str) -> dict:
    """One round in a fresh process: its whole time, its steady-state time and its updates."""
    env = {**os.environ, "RC_BENCH_THREADS": str(THREADS)}
    start = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", MODULE, "run", side, algo],
        capture_output=True, text=True, env=env, cwd=ROOT,
    )  # fmt: skip
    whole = time.perf_counter() - start
    if out.returncode:
        pytest.fail(f"{side} {algo} round failed:\n{out.stderr[-3000:]}", pytrace=False)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["updates"] == UPDATES, (side, algo, result)
    return {**result, "whole_s": whole}


def medians(rc: list[float], other: list[float]) -> tuple[list[float], float]:
    ratios = paired_ratios(other, rc)
    return ratios, statistics.median(ratios)


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_sbx_end_to_end_speed(algo):
    """RC >= 1.0x SBX and >= 1.5x SB3 in steady state: medians of the paired round ratios."""
    if importlib.util.find_spec("sbx") is None:
        pytest.fail("SBX is not installed: pip install -e '.[bench]' (make bench does)")
    rounds: dict[str, list[dict]] = {"sb3": [], "sbx": [], "rc": []}
    for k in range(ROUNDS + 1):
        for side in ("sb3", "sbx", "rc") if k < ROUNDS else ("sb3", "sbx"):
            rounds[side].append(round_of(side, algo))
    row: dict = {"rc_mode": "compile" if COMPILE else "eager", "small": SMALL}
    for kind in ("steady_s", "whole_s"):
        rc = [r[kind] for r in rounds["rc"]]
        row[kind] = {side: [round(r[kind], 2) for r in rs] for side, rs in rounds.items()}
        for other in ("sbx", "sb3"):
            ratios, median = medians(rc, [r[kind] for r in rounds[other]])
            row[f"{kind}_{other}_over_rc"] = {
                "paired_ratios": [round(r, 3) for r in ratios],
                "median": round(median, 3),
            }
    row["env_steps"], row["updates"] = STEPS, UPDATES
    record("sbx_ratios", THREADS, algo, row)
    if SMALL:
        return  # the shrunk configuration proves the benchmark runs; its times mean nothing
    for other, target in TARGETS.items():
        assert row[f"steady_s_{other}_over_rc"]["median"] >= target, (algo, other, row)


if __name__ == "__main__":  # python -m tests.benchmarks.test_sbx_speed run SIDE ALGO
    _side, _algo = sys.argv[2], sys.argv[3]
    if hasattr(os, "sched_setaffinity"):
        cores = sorted(os.sched_getaffinity(0))
        os.sched_setaffinity(0, cores[: max(THREADS, 1)])
    result = run_rc(_algo) if _side == "rc" else run_sb3(_algo, _side)
    print(json.dumps(result))
