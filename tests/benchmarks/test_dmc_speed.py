"""DM Control step rates: rc_envs vs raw dm_control vs Shimmy + FlattenObservation (make bench).

Two measurements, each a pytest-benchmark test per (task, implementation), compared in one run:

- whole steps: 1000 steps of real physics per round;
- wrapper cost: the same step with the simulation stubbed out (a cached dm_control result), which
  isolates the Python each implementation adds around dm_control.

``test_speed_targets`` (last in the file) turns the fastest rounds into ratios and checks the
targets: >= 0.95x raw dm_control, faster than Shimmy + FlattenObservation, <= 3 us of own cost.
"""

import dm_env
import gymnasium as gym
import numpy as np
import pytest
import shimmy  # noqa: F401  (registers dm_control/ IDs)
from dm_control import suite

import rc_envs  # noqa: F401  (registers rc_envs/ IDs)
from tests.benchmarks.targets import require, timed

pytestmark = pytest.mark.benchmark

TASKS = ["cheetah-run", "walker-run", "finger-spin"]
STEPS = 1000
STUB_STEPS = 20_000
best_seconds: dict[tuple[str, str, str], float] = {}


def actions_for(name: str, n: int) -> list[np.ndarray]:
    domain, task = name.split("-")
    dim = suite.load(domain, task).action_spec().shape[0]
    return list(np.random.default_rng(0).uniform(-1, 1, (n, dim)).astype(np.float32))


def make_stepper(name: str, impl: str):
    """A function ``step(action)`` of one implementation, reset and ready."""
    domain, task = name.split("-")
    if impl == "dm_control":
        env = suite.load(domain, task, task_kwargs={"random": 0})
        env.reset()
        return env.step
    if impl == "rc_envs":
        env = gym.make(f"rc_envs/{name}-v0")
    elif impl == "rc_envs (unwrapped)":
        env = gym.make(f"rc_envs/{name}-v0").unwrapped
    elif impl == "shimmy":
        env = gym.make(f"dm_control/{name}-v0")
    else:
        env = gym.wrappers.FlattenObservation(gym.make(f"dm_control/{name}-v0"))
    env.reset(seed=0)
    return env.step


def stub_simulation(name: str, impl: str):
    """A stepper whose dm_control simulation returns a cached result: only the wrapper runs."""
    step = make_stepper(name, impl)
    env = step.__self__
    action = actions_for(name, 1)[0]
    if impl.startswith("rc_envs"):
        core = env.unwrapped
        cached = core._simulate(action.astype(np.float64))
        core._simulate = lambda a: cached
        core._step_limit = 10**12
    else:
        inner = env.unwrapped._env
        cached = inner.step(action)._replace(step_type=dm_env.StepType.MID)
        inner.step = lambda a: cached
    return step, action


@pytest.mark.parametrize("impl", ["rc_envs", "dm_control", "shimmy + flatten"])
@pytest.mark.parametrize("name", TASKS)
def test_whole_step_rate(benchmark, name, impl):
    step = make_stepper(name, impl)
    actions = actions_for(name, STEPS)

    def episode():
        for action in actions:
            step(action)

    benchmark.pedantic(
        episode, setup=lambda: step.__self__.reset() and None, rounds=8, warmup_rounds=1
    )
    if not timed(benchmark):
        return
    best_seconds[("whole", name, impl)] = benchmark.stats.stats.min / STEPS
    benchmark.extra_info["steps_per_s"] = STEPS / benchmark.stats.stats.mean


@pytest.mark.parametrize("impl", ["rc_envs (unwrapped)", "rc_envs", "shimmy", "shimmy + flatten"])
@pytest.mark.parametrize("name", TASKS)
def test_wrapper_cost(benchmark, name, impl):
    step, action = stub_simulation(name, impl)

    def many_steps():
        for _ in range(STUB_STEPS):
            step(action)

    benchmark.pedantic(many_steps, rounds=8, warmup_rounds=1)
    if not timed(benchmark):
        return
    best_seconds[("stub", name, impl)] = benchmark.stats.stats.min / STUB_STEPS
    benchmark.extra_info["us_per_step"] = 1e6 * benchmark.stats.stats.mean / STUB_STEPS


def test_speed_targets():
    whole = ("rc_envs", "dm_control", "shimmy + flatten")
    stub = ("rc_envs (unwrapped)", "rc_envs", "shimmy", "shimmy + flatten")
    keys = [("whole", n, i) for n in TASKS for i in whole]
    keys += [("stub", n, i) for n in TASKS for i in stub]
    require(best_seconds, keys, "run the whole file (make bench)")
    lines = []
    for name in TASKS:
        ours = best_seconds[("whole", name, "rc_envs")]
        raw = best_seconds[("whole", name, "dm_control")]
        shim = best_seconds[("whole", name, "shimmy + flatten")]
        own = best_seconds[("stub", name, "rc_envs (unwrapped)")] * 1e6
        lines.append(
            f"{name}: rc_envs {1 / ours:,.0f}/s = {raw / ours:.3f}x dm_control "
            f"({1 / raw:,.0f}/s), {shim / ours:.2f}x shimmy+flatten ({1 / shim:,.0f}/s); "
            f"own cost {own:.2f} us (made {best_seconds[('stub', name, 'rc_envs')] * 1e6:.2f}), "
            f"shimmy {best_seconds[('stub', name, 'shimmy')] * 1e6:.2f}, "
            f"shimmy+flatten {best_seconds[('stub', name, 'shimmy + flatten')] * 1e6:.2f} us"
        )
    print("\n" + "\n".join(lines))
    for name in TASKS:
        ours = best_seconds[("whole", name, "rc_envs")]
        assert best_seconds[("whole", name, "dm_control")] / ours >= 0.95, name
        assert best_seconds[("whole", name, "shimmy + flatten")] / ours > 1.0, name
        assert best_seconds[("stub", name, "rc_envs (unwrapped)")] <= 3e-6, name
