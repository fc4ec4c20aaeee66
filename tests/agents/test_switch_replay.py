"""Replaying the auto switch rules on a run's logged phase-0 fit losses."""

from __future__ import annotations

import pytest

from rc_agents.experiments import switch_replay
from rc_envs import RewardSpec

SPEC = RewardSpec(
    terms=("task", "action"), base={"task": 1.0}, constraint={"action": 1.0}, family="dmc",
    bounds={"task": (0.0, 1.0), "action": (-1.0, 0.0)},
).to_json()  # fmt: skip


def logged(losses, switch_at=None, spec=SPEC, curriculum="auto"):
    records = []
    for i, loss in enumerate(losses):
        step = 1000 * (i + 1)
        records.append({"step": step, "fit_loss": loss, "switch_step": None})
        if switch_at is not None and step >= switch_at:
            records[-1]["switch_step"] = switch_at
    settings = {"env_id": "rc_envs/finger-spin-v0", "gamma": 0.999, "switch_patience": 2,
                "curriculum": curriculum}  # fmt: skip
    return switch_replay.LoggedRun("run", "rc_td3", "dmc", "finger-spin", 1, settings, spec,
                                   records)  # fmt: skip


def test_the_paper_rule_replays_the_logged_switch_and_censors_later_rules():
    # V range 0 ... 1000: scale-free 0.05 needs J < max J - 50, 0.1 needs J < max J - 100.
    run = logged([None, 2.0, -30.0, -55.0, -60.0, -120.0], switch_at=5000)
    r = switch_replay.replay(run)
    assert r.value_range == pytest.approx((0.0, 1000.0))
    assert r.fires["paper"] == 5000  # Gamma -50, m = 2: checks at 4000 and 5000
    assert r.fires["scale-free 0.05"] == 5000  # -55 and -60 lie below 2 - 50
    assert r.fires["scale-free 0.1"] is None  # -120 came after the switch: not replayed
    table = switch_replay.replay_table([run])
    assert "| 5k | 5k | > 5k | > 5k |" in table


def test_runs_without_bounds_or_on_the_full_reward():
    unbounded = {**SPEC, "bounds": {}}
    r = switch_replay.replay(logged([None, -60.0, -60.0], spec=unbounded))
    assert r.value_range is None and set(r.fires) == {"paper"}
    assert switch_replay.replay(logged([-60.0], curriculum="off")) is None
    never = switch_replay.replay(logged([None, -10.0, -20.0]))
    assert never.fires["paper"] is None
    assert "never" in switch_replay.replay_table([logged([None, -10.0, -20.0])])
