"""Highway family speed (make bench): our IDs' steps/s against the raw highway-env env.

Each pair runs the same highway-env config (``rc_envs/highway-v0`` vs ``highway-fast-v0`` with
ContinuousAction, off-road termination and 5 Hz control; ``rc_envs/racetrack-v0`` vs
``racetrack-v1``), the same seeds and the same random actions through ``gym.make``'s wrappers, so
both drive the same scenes: 50 steps per round, resetting (timed) on episode ends, from a
fresh seed per round (reset in the untimed setup).

``test_highway_overhead`` (last) checks, on the fastest rounds, that our terms, checks and
flattening cost at most 10 % of the raw env's step time (``overhead`` in ``best``).
"""

import itertools

import gymnasium as gym
import numpy as np
import pytest

import rc_envs  # noqa: F401  (registers rc_envs/ IDs)

pytest.importorskip("highway_env")
from rc_envs.highway.highway import HighwayEnv  # noqa: E402  (needs highway-env)
from rc_envs.highway.racetrack import RacetrackEnv  # noqa: E402
from tests.benchmarks.stepping import step_rate  # noqa: E402
from tests.benchmarks.targets import require  # noqa: E402

pytestmark = pytest.mark.benchmark

STEPS = 50
PAIRS = {
    "highway": (
        "rc_envs/highway-v0",
        "highway-fast-v0",
        {**HighwayEnv.CONFIG, "duration": HighwayEnv.TIME_LIMIT / 5},
    ),
    "racetrack": (
        "rc_envs/racetrack-v0",
        "racetrack-v1",
        {**RacetrackEnv.CONFIG, "duration": RacetrackEnv.TIME_LIMIT / 5},
    ),
}
best: dict[str, float] = {}


def run_steps(benchmark, env, name):
    rng = np.random.default_rng(0)
    scale = np.array([1.0, 0.05]) if env.action_space.shape == (2,) else np.array([0.3])
    actions = list((rng.uniform(-1.0, 1.0, (STEPS, len(scale))) * scale).astype(np.float32))
    episodes = ((seed, actions) for seed in itertools.count())
    best[name] = step_rate(benchmark, env, episodes, rounds=10, warmup_rounds=1, reset_on_end=True)


@pytest.mark.parametrize("family", PAIRS)
def test_highway_family_steps(benchmark, family):
    run_steps(benchmark, gym.make(PAIRS[family][0]), family)


@pytest.mark.parametrize("family", PAIRS)
def test_highway_family_raw_steps(benchmark, family):
    _, raw_id, config = PAIRS[family]
    run_steps(benchmark, gym.make(raw_id, config=config), f"{family} raw")


def test_highway_overhead():
    names = [name for family in PAIRS for name in (family, f"{family} raw")]
    require(best, names, "run the whole file (make bench)")
    overhead = {f: best[f"{f} raw"] / best[f] - 1.0 for f in PAIRS}
    best.update({f"{f} overhead": o for f, o in overhead.items()})
    assert max(overhead.values()) <= 0.10, best
