"""The headroom rule, and the notes a run gives when one of its checks can never pass."""

from __future__ import annotations

import json

import pytest

from rc_agents import rc_td3
from rc_agents.config import checks_that_cannot_pass
from rc_agents.curriculum import RewardCurriculum, headroom_floor
from rc_envs import RewardSpec
from tests.agents.test_session import tiny
from tests.agents.toy_envs import PENDULUM_COSTS, PENDULUM_COSTS_SPEC

COSTS = RewardSpec(
    terms=("angle", "effort"),
    base={"angle": 1.0},
    constraint={"effort": 1.0},
    bounds={"angle": (-10.0, 0.0), "effort": (-1.0, 0.0)},
)
DMC_LIKE = RewardSpec(
    terms=("task", "action"),
    base={"task": 1.0},
    constraint={"action": 1.0},
    bounds={"task": (0.0, 1.0), "action": (-1.0, 0.0)},
)


def headroom(spec: RewardSpec, gamma: float, patience: int = 3) -> RewardCurriculum:
    floor = headroom_floor(spec, gamma)
    return RewardCurriculum(spec, "auto", rule="headroom", fraction=0.05, floor=floor,
                            patience=patience)  # fmt: skip


def test_headroom_is_the_papers_gamma_where_the_fit_loss_starts_near_zero():
    assert headroom_floor(DMC_LIKE, 0.999) == pytest.approx(-1000.0)
    c = headroom(DMC_LIKE, 0.999)
    c.observe(1000, 0.0)
    assert c.current_threshold == pytest.approx(-50.0)  # the paper's Gamma on DM Control


def test_headroom_fires_on_a_reward_that_is_negative_everywhere():
    """Pendulum-like costs: V+ = 0, J = -Q > 0 peaks at 75 while the critic learns what a poor
    policy costs; the rule asks J to come down 5 % of that (to 71.25), which the scale-free rule's
    margin (0.05 of the whole range, 50 here) never allows."""
    assert headroom_floor(COSTS, 0.99) == 0.0
    c = headroom(COSTS, 0.99)
    switched = [c.observe(step, loss) for step, loss in enumerate([40, 75, 73, 71, 70, 69], 1)]
    assert c.highest_fit_loss == 75 and c.current_threshold == pytest.approx(71.25)
    assert switched == [False, False, False, False, False, True]  # 71, 70, 69: three below
    assert c.switch_cause == "rule"


def test_headroom_takes_no_margin_once_the_critic_is_at_its_bound():
    c = headroom(DMC_LIKE, 0.999)
    c.observe(1000, -1001.0)  # a critic above V+: nothing left to fall
    assert c.current_threshold == -1001.0


@pytest.mark.parametrize("kw", [{"fraction": 0.0, "floor": 0.0}, {"fraction": 0.05, "floor": None}])
def test_headroom_needs_a_fraction_and_a_floor(kw):
    with pytest.raises(ValueError, match="fraction|floor"):
        RewardCurriculum(COSTS, "auto", rule="headroom", **kw)


def args_of(**kw) -> rc_td3.Args:
    base = dict(total_timesteps=20_000, learning_starts=2000, steps_per_iter=1000,
                switch_rule="paper", switch_threshold=-50.0, curriculum="auto", eval_every=0)  # fmt: skip
    return rc_td3.Args(**{**base, **kw})


def test_patience_that_does_not_fit_the_budget_is_said():
    (note,) = checks_that_cannot_pass(args_of(), value_high=1000.0)
    assert "--switch-patience 20" in note and "makes 18" in note
    assert checks_that_cannot_pass(args_of(switch_patience=18), value_high=1000.0) == []
    assert "makes 18" in checks_that_cannot_pass(args_of(switch_patience=19), 1000.0)[0]


def test_a_threshold_below_the_lowest_fit_loss_is_said():
    notes = checks_that_cannot_pass(args_of(switch_patience=5, switch_threshold=-50.0), 25.0)
    assert len(notes) == 1 and "lies below -25" in notes[0]
    assert checks_that_cannot_pass(args_of(switch_patience=5), value_high=None) == []


def test_a_deadline_past_the_end_and_an_evaluation_that_never_runs_are_said():
    notes = checks_that_cannot_pass(
        args_of(switch_patience=5, switch_deadline=20_000, eval_every=100), 1000.0
    )
    assert len(notes) == 2
    assert "--switch-deadline 20000 is not before the end" in notes[0]
    assert "--eval-every 100 iterations, and this run has 20" in notes[1]
    static = args_of(curriculum="static", switch_step=20_000, switch_rule=None,
                     switch_threshold=None, eval_every=0)  # fmt: skip
    assert "trains on r_b throughout" in checks_that_cannot_pass(static, 1000.0)[0]


def test_a_run_says_its_notes_at_start_and_records_them(tmp_path, capsys):
    rc_td3.main(
        tiny(rc_td3, tmp_path, env_id=PENDULUM_COSTS, switch_threshold=-1e6, switch_patience=9,
             run_name="n")
    )  # fmt: skip
    config = json.loads((tmp_path / "n" / "config.json").read_text())
    err = capsys.readouterr().err
    assert len(config["notes"]) == 2  # patience 9 > 5 checks; -1e6 below -V+ = 0
    for note in config["notes"]:
        assert f"note: {note}" in err


@pytest.mark.parametrize("gamma", [0.9, 0.99])
def test_the_relative_rules_take_the_runs_gamma(gamma, tmp_path):
    for rule in ("scale-free", "headroom"):
        rc_td3.main(tiny(rc_td3, tmp_path, env_id=PENDULUM_COSTS, switch_threshold=None,
                         switch_rule=rule, gamma=gamma, run_name=rule))  # fmt: skip
    low, high = PENDULUM_COSTS_SPEC.value_range(PENDULUM_COSTS_SPEC.base_weights(), gamma)
    scale_free = json.loads((tmp_path / "scale-free" / "config.json").read_text())
    assert scale_free["switch_margin"] == pytest.approx(0.05 * (high - low))
    assert scale_free["base_value_range"] == pytest.approx([low, high])
    headroom = json.loads((tmp_path / "headroom" / "config.json").read_text())
    assert headroom["fit_loss_floor"] == -high and headroom["base_value_range"][0] == low
