"""``--compile`` against eager mode: compile time, time per update, peak memory.

``test_compiled_update_speed`` (per agent, obs 17 / act 6 as cheetah-run, 2x256, batch 128, one
torch thread ``RC_BENCH_THREADS``):

- **compile time**: the first updates of a compiled agent in a fresh process with an empty
  inductor cache (``TORCHINDUCTOR_CACHE_DIR`` a new folder), TD3's first two (the critic-only
  graph, then the delayed actor step's), SAC's first; and the peak RSS of that process and of
  the compiler's worker processes, against an eager process doing the same updates;
- **per update**: an eager and a compiled agent in this process, on the same ``BATCHES``
  pre-sampled batches, in alternating rounds of ``STEPS`` updates (E C E C ... E: ``ROUNDS``
  compiled rounds); the median of the paired ratios eager / compiled (each compiled round with
  the eager round before and after it) and the best rounds' ratio;
- **the verdict** the default follows: which mode finishes ``RUN_STEPS`` (100k) updates sooner,
  compile time included (cold cache).

Results print and go to ``.benchmarks/compiled_update.json``; no target is asserted (the
measurements are the point: docs/performance.md, "The compiled update"). ``python -m
tests.benchmarks.test_compiled_speed`` prints where an update's time goes in both modes
(``torch.profiler``); ``... probe ALGO MODE UPDATES`` is the subprocess of the compile-time and
memory measurement.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from rc_agents import rc_sac, rc_td3
from tests.benchmarks.targets import record, require, timed
from tests.benchmarks.threads import THREADS, bench_threads  # noqa: F401  (autouse)

pytestmark = pytest.mark.benchmark

OBS, ACT, BATCH, N_TERMS = 17, 6, 128, 2
STEPS, ROUNDS, BATCHES = 100, 10, 16
RUN_STEPS = 100_000
PROBE_UPDATES = 300
ROOT = Path(__file__).resolve().parents[2]
MODULE = "tests.benchmarks.test_compiled_speed"


def new_agent(algo: str, compile: bool):
    """RC-TD3 or RC-SAC with the paper's networks (cheetah-run's shapes), seeded."""
    torch.manual_seed(0)
    low, high = -np.ones(ACT, np.float32), np.ones(ACT, np.float32)
    module = rc_td3 if algo == "td3" else rc_sac
    agent_type = rc_td3.RCTD3 if algo == "td3" else rc_sac.RCSAC
    return agent_type(OBS, ACT, low, high, module.Args(gamma=0.99, compile=compile))


def batches(n: int = BATCHES, seed: int = 0) -> list[dict[str, torch.Tensor]]:
    g = torch.Generator().manual_seed(seed)
    return [
        {
            "obs": torch.randn(BATCH, OBS, generator=g),
            "actions": torch.rand(BATCH, ACT, generator=g) * 2 - 1,
            "terms": torch.randn(BATCH, N_TERMS, generator=g),
            "terminated": (torch.rand(BATCH, generator=g) < 0.01).float(),
            "next_obs": torch.randn(BATCH, OBS, generator=g),
        }
        for _ in range(n)
    ]


WEIGHTS = torch.tensor([1.0, 0.5])


def rounds_of(agent, data):
    """One round: ``STEPS`` updates over the fixed batches, then the iteration's statistics."""

    def run():
        for k in range(STEPS):
            agent.update(data[k % len(data)], WEIGHTS)
        agent.end_iteration()

    return run


def probe(algo: str, mode: str, updates: int) -> dict:
    """What one process measures: the first updates' time (TD3: two, SAC: one; in compiled mode
    the compilation), the rest's, and the peak RSS of the process and of its children."""
    import resource

    torch.set_num_threads(THREADS)
    agent = new_agent(algo, compile=mode == "compiled")
    data = batches()
    first = 2 if algo == "td3" else 1
    start = time.perf_counter()
    for k in range(first):
        agent.update(data[k], WEIGHTS)
    first_s = time.perf_counter() - start
    start = time.perf_counter()
    for k in range(first, updates):
        agent.update(data[k % len(data)], WEIGHTS)
    agent.end_iteration()
    rest_s = time.perf_counter() - start
    return {
        "first_updates_s": first_s,
        "update_ms": 1e3 * rest_s / (updates - first),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "children_peak_rss_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024,
    }


def run_probe(algo: str, mode: str) -> dict:
    """``probe`` in a fresh process with an empty inductor cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "TORCHINDUCTOR_CACHE_DIR": cache, "RC_BENCH_THREADS": str(THREADS)}
        out = subprocess.run(
            [sys.executable, "-m", MODULE, "probe", algo, mode, str(PROBE_UPDATES)],
            capture_output=True, text=True, check=True, env=env, cwd=ROOT,
        ).stdout  # fmt: skip
    return json.loads(out.strip().splitlines()[-1])


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_compiled_update_speed(benchmark, algo):
    """Compile time, per-update time and peak memory of ``--compile`` against eager mode, and
    which of the two finishes a ``RUN_STEPS``-update run sooner (see the module docstring)."""
    cold = {mode: run_probe(algo, mode) for mode in ("eager", "compiled")}
    data = batches()
    eager, comp = new_agent(algo, False), new_agent(algo, True)
    eager_round, comp_round = rounds_of(eager, data), rounds_of(comp, data)
    eager_s: list[float] = []

    def timed_eager_round():  # pedantic's setup: before each timed compiled round, untimed there
        start = time.perf_counter()
        eager_round()
        eager_s.append(time.perf_counter() - start)

    comp_round()  # compiles (warm cache: the probe's was its own) and warms both
    eager_round()
    benchmark.group = f"compiled update {algo} obs {OBS} act {ACT}"
    benchmark.pedantic(comp_round, setup=timed_eager_round, rounds=ROUNDS, iterations=1)
    if not timed(benchmark):
        return
    timed_eager_round()  # the closing eager round: every compiled round between two
    comp_s = list(benchmark.stats.stats.data)
    require({"eager": eager_s or None, "compiled": comp_s}, ["eager", "compiled"], "timed rounds")
    ratios = [e / c for e, c in zip(eager_s[:-1], comp_s, strict=True)]
    ratios += [e / c for e, c in zip(eager_s[1:], comp_s, strict=True)]
    eager_ms = 1e3 * statistics.median(eager_s) / STEPS
    comp_ms = 1e3 * statistics.median(comp_s) / STEPS
    compile_s = cold["compiled"]["first_updates_s"] - cold["eager"]["first_updates_s"]
    run_eager = RUN_STEPS * eager_ms / 1e3
    run_compiled = compile_s + RUN_STEPS * comp_ms / 1e3
    row = {
        "compile_s_cold_cache": round(compile_s, 1),
        "eager_update_ms_median": round(eager_ms, 3),
        "compiled_update_ms_median": round(comp_ms, 3),
        "paired_ratios_eager_over_compiled": [round(r, 3) for r in ratios],
        "median_ratio": round(statistics.median(ratios), 3),
        "best_of_ratio": round(min(eager_s) / min(comp_s), 3),
        "peak_rss_mb": {m: round(cold[m]["peak_rss_mb"], 1) for m in cold},
        "children_peak_rss_mb": {m: round(cold[m]["children_peak_rss_mb"], 1) for m in cold},
        f"run_{RUN_STEPS}_updates_s": {"eager": round(run_eager), "compiled": round(run_compiled)},
        "faster_default": "compile" if run_compiled < run_eager else "no-compile",
        "load_average": round(os.getloadavg()[0], 2),
    }
    benchmark.extra_info.update(row)
    record("compiled_update", THREADS, algo, row)


CATEGORIES = {
    "matrix products": ("aten::mm", "aten::addmm", "aten::bmm", "aten::baddbmm"),
    "Adam (fused kernel and its Python)": (
        "Optimizer.step#Adam.step",
        "aten::_fused_adam_",
        "aten::_foreach_add_",
        "Optimizer.zero_grad#Adam.zero_grad",
    ),
    "inductor's kernels (compiled graphs)": ("## Call CompiledFxGraph",),
    "dynamo: guards, frames, graph glue": (
        "TorchDynamo Cache Lookup",
        "Torch-Compiled Region",
        "Pregraph bytecode",
        "AOTDispatcher Runtime Wrapper Prologue",
        "CompiledFunction",
        "CompiledFunctionBackward",
    ),
    "autograd engine": ("autograd::engine", "torch::autograd::AccumulateGrad"),
    "elementwise and copies (eager)": (
        "aten::clamp_min",
        "aten::threshold_backward",
        "aten::copy_",
        "aten::lerp_",
        "aten::sum",
        "aten::add_",
        "aten::mul",
    ),
}


def profile_breakdown(algo: str, compile: bool, updates: int = 200) -> None:
    """Print where an update's time goes (``torch.profiler``, self CPU time by category)."""
    from torch.profiler import ProfilerActivity, profile

    torch.set_num_threads(THREADS)
    agent, data = new_agent(algo, compile), batches()
    for k in range(10):  # compiles, warms up
        agent.update(data[k % len(data)], WEIGHTS)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for k in range(updates):
            agent.update(data[k % len(data)], WEIGHTS)
    events = prof.key_averages()
    total = sum(e.self_cpu_time_total for e in events)
    n_ops = sum(e.count for e in events)
    mode = "compiled" if compile else "eager"
    print(
        f"{algo} {mode}, obs {OBS} act {ACT}, {THREADS} thread(s): {total / updates:.0f} us "
        f"profiled self time and {n_ops / updates:.0f} profiler events per update"
    )
    rest = total
    for name, prefixes in CATEGORIES.items():
        t = sum(e.self_cpu_time_total for e in events if e.key.startswith(prefixes))
        rest -= t
        print(f"  {name:<38} {t / updates:7.0f} us  {100 * t / total:4.0f} %")
    print(f"  {'everything else':<38} {rest / updates:7.0f} us  {100 * rest / total:4.0f} %")


if __name__ == "__main__":  # python -m tests.benchmarks.test_compiled_speed [probe ALGO MODE N]
    if sys.argv[1:2] == ["probe"]:
        print(json.dumps(probe(sys.argv[2], sys.argv[3], int(sys.argv[4]))))
    else:
        for _algo in ("td3", "sac"):
            for _compile in (False, True):
                profile_breakdown(_algo, _compile)
