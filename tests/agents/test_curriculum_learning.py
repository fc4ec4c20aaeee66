"""The curriculum learns on a cheap task: phase 0 learns the base reward, the auto switch fires,
phase 1 keeps the base return within a margin while the constraint term improves.

The task (``Track-v0``, a ``DecomposedReward`` toy): each step shows a target ``g ~ U[-1, 1]``; the
base term ``1 - (a - g)^2`` asks for ``a = g``, the constraint term ``-a^2`` for small actions.
The full reward ``r_b + w_c r_c`` is maximised by ``a = g / (1 + w_c)``: at ``w_c = 0.5`` that costs
``(g / 3)^2`` of base reward per step (about -0.37 per 10-step episode) and saves ``5/9 g^2`` of
action cost (+1.85 per episode). 10-step episodes, gamma 0.5: a learned critic has
``Q(s, pi(s)) ~ 2``, so the fit loss ``-Q`` goes from about 0 (untrained) to about -2 (fitted); the
switch threshold -1.75 asks for a base error below about 0.1 per step (TD3 and SAC fit to about
-1.85 before the switch). The single-file agents of ``standalone/`` train here too, from the same
flags; their episodes come from their TensorBoard events.
"""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from rc_agents import rc_sac, rc_td3
from rc_agents.runlog import read_metrics
from rc_envs import DecomposedReward, RewardSpec
from tests.agents.standalone_files import standalone_sac, standalone_td3

EPISODE = 10


class Targets(gym.Env):
    """obs = a target in [-1, 1], drawn anew every step; the env's own reward is 0."""

    def __init__(self):
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def _target(self):
        self.g = self.np_random.uniform(-1, 1, 1).astype(np.float32)
        return self.g.copy()

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self._target(), {}

    def step(self, action):
        info = {"target": float(self.g[0])}
        return self._target(), 0.0, False, False, info


def track(w_c: float = 0.5) -> gym.Env:
    spec = RewardSpec(
        terms=("track", "effort"), base={"track": 1.0}, constraint={"effort": 1.0}, w_c=w_c
    )

    def terms(obs, action, reward, next_obs, info):
        a = float(action[0])
        return {"track": 1.0 - (a - info["target"]) ** 2, "effort": -(a**2)}

    env = gym.wrappers.TimeLimit(Targets(), EPISODE)
    return DecomposedReward(env, terms, spec)


if "Track-v0" not in gym.registry:
    gym.register("Track-v0", entry_point=track)
TRACK = "tests.agents.test_curriculum_learning:Track-v0"


FLAGS = dict(
    env_id=TRACK, total_timesteps=5_000, steps_per_iter=250, learning_starts=500, batch_size=64,
    hidden=(64, 64), gamma=0.5, learning_rate=1e-3, curriculum="auto", switch_threshold=-1.75,
    switch_patience=3,
)  # fmt: skip


def train(module, tmp_path, seed: int = 1) -> tuple[list[dict], dict]:
    """Episodes and summary of a 5000-step auto-curriculum run (10-20 s on one core)."""
    if module in (standalone_td3, standalone_sac):
        return train_standalone(module, tmp_path, seed)
    args = module.Args(
        **FLAGS, eval_every=0, checkpoint_every=0, runs_dir=str(tmp_path), run_name="track",
        progress=False, seed=seed,
    )  # fmt: skip
    summary = module.main(args)
    return read_metrics(tmp_path / "track", "episode"), summary


def train_standalone(module, tmp_path, seed: int) -> tuple[list[dict], dict]:
    """The same run of a single-file agent, its episodes and switch step read from TensorBoard."""
    argv = [f"--runs-dir={tmp_path}", "--run-name=track", f"--seed={seed}"]
    for name, value in FLAGS.items():
        values = value if isinstance(value, tuple) else (value,)
        argv += [f"--{name.replace('_', '-')}", *map(str, values)]
    events = EventAccumulator(module.main(module.parse_args(argv)))
    events.Reload()
    keys = ("phase", "return_base", "term/effort")
    series = [events.Scalars(f"episode/{key}") for key in keys]
    episodes = [
        {"step": points[0].step, **{k: p.value for k, p in zip(keys, points, strict=True)}}
        for points in zip(*series, strict=True)
    ]
    switches = events.Scalars("switch/phase") if "switch/phase" in events.Tags()["scalars"] else []
    return episodes, {"switch_step": switches[0].step if switches else None}


def mean(episodes: list[dict], key: str) -> float:
    return float(np.mean([e[key] for e in episodes]))


@pytest.mark.parametrize(
    "module",
    [rc_td3, rc_sac, standalone_td3, standalone_sac],
    ids=["td3", "sac", "standalone-td3", "standalone-sac"],
)
def test_phase_0_learns_the_base_reward_switches_and_phase_1_keeps_it(module, tmp_path):
    episodes, summary = train(module, tmp_path)
    switch = summary["switch_step"]
    assert switch is not None and 1_000 < switch <= 3_500, switch  # fired, with time left
    warm_up = [e for e in episodes if e["step"] <= 500]
    phase0 = [e for e in episodes if e["phase"] == 0 and switch - 500 < e["step"] <= switch]
    phase1 = [e for e in episodes if e["step"] > 4_000]  # the last 1000 steps
    assert all(e["phase"] == 1 for e in phase1)
    # Phase 0: from random actions (base return about 10 (1 - 2/3) = 3.3) to near the maximum 10
    # (SAC's episodes explore with its stochastic policy: 8.5 to 9 when it switches).
    assert mean(warm_up, "return_base") < 5
    assert mean(phase0, "return_base") > 8
    # Phase 1: the base return stays within 1.0 of phase 0's (the optimum gives up 0.37) ...
    assert mean(phase1, "return_base") > mean(phase0, "return_base") - 1.0
    # ... while the action cost falls (phase 0's optimum: -10/3; the full reward's: -1.48).
    assert mean(phase1, "term/effort") > mean(phase0, "term/effort") + 0.8


@pytest.mark.slow
def test_the_default_rule_switches_the_pendulum_with_terms_within_30k_steps(tmp_path):
    """Pendulum's costs split into terms (``examples/classic_terms.py``, every term <= 0), no
    family and no threshold: the default headroom rule fires by itself (seed 1 at 16.75k on the
    2-core AMD EPYC of docs/results), where the scale-free rule cannot."""
    summary = rc_td3.main(
        rc_td3.Args(
            env_id="examples.classic_terms:PendulumTerms-v0",
            w_c=100.0,
            total_timesteps=30_000,
            learning_starts=2000,
            steps_per_iter=250,
            switch_patience=5,
            eval_every=0,
            checkpoint_every=0,
            progress=False,
            seed=1,
            runs_dir=str(tmp_path),
            run_name="p",
        )  # fmt: skip
    )
    config = json.loads((tmp_path / "p" / "config.json").read_text())
    assert config["switch_rule"] == "headroom" and config["notes"] == []
    assert summary["switch_cause"] == "rule" and summary["switch_step"] < 30_000
