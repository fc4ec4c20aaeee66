"""RewardCurriculum: phases, the auto / static / off switch rules, state."""

from __future__ import annotations

import pytest
import torch

from rc_agents.curriculum import RewardCurriculum
from rc_envs import RewardSpec

SPEC = RewardSpec(
    terms=("goal", "progress", "velocity"),
    base={"goal": 1.0, "progress": 0.25},
    constraint={"velocity": 1.0},
    w_c=0.5,
)


def test_weights_are_base_in_phase_0_and_full_in_phase_1():
    c = RewardCurriculum(SPEC, mode="static", switch_step=10)
    assert c.phase == 0
    assert c.weights().tolist() == [1.0, 0.25, 0.0]
    assert c.observe(10, None)
    assert c.phase == 1 and c.switch_step == 10
    assert c.weights().tolist() == [1.0, 0.25, 0.5]
    assert c.weights().dtype == torch.float32


def test_auto_switches_only_after_m_consecutive_checks_below_threshold():
    c = RewardCurriculum(SPEC, mode="auto", threshold=-50.0, patience=3)
    losses = [-60, -60, -40, -60, -60, None, -60, -60]  # interrupted by -40 and by None
    for i, loss in enumerate(losses):
        assert not c.observe(1000 * (i + 1), loss), f"switched early at check {i}"
    assert c.below == 2
    assert c.observe(9000, -51.0)  # third consecutive
    assert c.phase == 1 and c.switch_step == 9000
    assert not c.observe(10000, -100.0)  # switches once


def test_auto_threshold_is_strict():
    c = RewardCurriculum(SPEC, mode="auto", threshold=-50.0, patience=1)
    assert not c.observe(1000, -50.0)
    assert c.observe(2000, -50.0001)


def test_static_switches_at_the_first_check_at_or_after_the_step():
    c = RewardCurriculum(SPEC, mode="static", switch_step=2500)
    assert not c.observe(1000, -1e9)
    assert not c.observe(2000, -1e9)
    assert c.observe(3000, 1e9)  # the fit loss plays no role
    assert c.switch_step == 3000


def test_off_is_phase_1_from_the_start_and_never_switches():
    c = RewardCurriculum(SPEC, mode="off")
    assert c.phase == 1
    assert c.weights().tolist() == [1.0, 0.25, 0.5]
    assert not c.observe(1000, -1e9)
    assert c.switch_step is None


def test_state_roundtrip():
    c = RewardCurriculum(SPEC, mode="auto", threshold=0.0, patience=4)
    for step in (1, 2):
        c.observe(step, -1.0)
    d = RewardCurriculum(SPEC, mode="auto", threshold=0.0, patience=4)
    d.load_state_dict(c.state_dict())
    assert (
        [d.observe(s, -1.0) for s in (3, 4)]
        == [c.observe(s, -1.0) for s in (3, 4)]
        == [
            False,
            True,
        ]
    )


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"mode": "sometimes"}, "mode"),
        ({"mode": "auto"}, "threshold"),
        ({"mode": "auto", "threshold": float("nan")}, "threshold"),
        ({"mode": "auto", "threshold": 1.0, "patience": 0}, "patience"),
        ({"mode": "static"}, "switch_step"),
        ({"mode": "off", "reset_on_switch": "everything"}, "reset_on_switch"),
    ],
)
def test_bad_settings_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        RewardCurriculum(SPEC, **kwargs)


def test_base_reward_subsets_enter_phase_0_at_their_full_reward_weight():
    """The robot's base-reward subsets (paper App. A): r_b also holds some constraint terms."""
    spec = RewardSpec(
        terms=("goal", "progress", "velocity", "action"),
        base={"goal": 1.0, "progress": 0.25},
        constraint={"velocity": 1.0, "action": 1.0},
        w_c=0.2,
        base_constraints=("velocity",),
    )
    c = RewardCurriculum(spec, mode="static", switch_step=0)
    assert c.weights().tolist() == pytest.approx([1.0, 0.25, 0.2, 0.0])
    c.observe(0, None)
    assert c.weights().tolist() == pytest.approx([1.0, 0.25, 0.2, 0.2])


def test_scale_free_rule_needs_the_margin_below_the_highest_fit_loss_seen():
    c = RewardCurriculum(SPEC, mode="auto", rule="scale-free", margin=10.0, patience=2)
    assert c.current_threshold is None  # no fit loss yet
    assert not c.observe(1000, None)
    assert not c.observe(2000, 3.0)  # the reference: 3.0, threshold -7
    assert c.current_threshold == -7.0
    assert not c.observe(3000, 40.0)  # the critic learns the costs: J rises, so does Gamma
    assert c.current_threshold == 30.0
    assert not c.observe(4000, 29.0) and c.below == 1
    assert not c.observe(5000, 30.0) and c.below == 0  # strict, and the count restarts
    assert not c.observe(6000, 20.0)
    assert c.observe(7000, 25.0)
    assert c.switch_step == 7000


def test_scale_free_rule_on_a_reward_that_is_negative_everywhere():
    """A fixed negative Gamma never fires where J = -Q > 0 throughout (Pendulum's costs)."""
    losses = [6.5, 30.0, 57.7, 80.0, 75.0, 60.0, 45.0, 30.0, 25.0]
    paper = RewardCurriculum(SPEC, mode="auto", threshold=-50.0, patience=2)
    scale = RewardCurriculum(SPEC, mode="auto", rule="scale-free", margin=40.0, patience=2)
    fired = [scale.observe(1000 * (i + 1), loss) for i, loss in enumerate(losses)]
    assert not any(paper.observe(1000 * (i + 1), loss) for i, loss in enumerate(losses))
    assert fired.index(True) == 8  # 30 and 25: two checks below 80 - 40


def test_ramp_moves_the_weights_linearly_over_ramp_steps_after_the_switch():
    c = RewardCurriculum(SPEC, mode="static", switch_step=2000, transition="ramp", ramp_steps=4000)
    base, full = [1.0, 0.25, 0.0], [1.0, 0.25, 0.5]
    assert not c.observe(1000, None) and c.weights().tolist() == base
    assert c.observe(2000, None)  # the switch: the ramp starts at 0
    assert c.phase == 1 and c.progress == 0.0 and c.weights().tolist() == base
    for step, progress in ((3000, 0.25), (4000, 0.5), (5000, 0.75)):
        c.observe(step, None)
        assert c.progress == progress
        assert c.weights().tolist() == pytest.approx([1.0, 0.25, 0.5 * progress])
    c.observe(6000, None)
    assert c.progress == 1.0 and c.weights().tolist() == full
    c.observe(7000, None)
    assert c.weights().tolist() == full


def test_hard_transition_is_the_full_reward_at_the_switch():
    c = RewardCurriculum(SPEC, mode="static", switch_step=0, transition="hard", ramp_steps=5)
    c.observe(0, None)
    assert c.progress == 1.0 and c.weights().tolist() == [1.0, 0.25, 0.5]


def test_state_roundtrip_mid_ramp_and_with_the_scale_free_reference():
    kwargs = {"mode": "auto", "rule": "scale-free", "margin": 1.0, "patience": 1}
    c = RewardCurriculum(SPEC, transition="ramp", ramp_steps=3000, **kwargs)
    for step, loss in ((1000, 5.0), (2000, 3.0), (3000, 2.0)):
        c.observe(step, loss)
    assert c.switch_step == 2000 and c.highest_fit_loss == 5.0
    d = RewardCurriculum(SPEC, transition="ramp", ramp_steps=3000, **kwargs)
    d.load_state_dict(c.state_dict())
    assert torch.equal(d.weights(), c.weights()) and d.progress == pytest.approx(1 / 3)
    assert d.highest_fit_loss == 5.0
    c.observe(4000, 1.0)
    d.observe(4000, 1.0)
    assert torch.equal(d.weights(), c.weights())


def test_state_of_an_older_checkpoint_loads():
    c = RewardCurriculum(SPEC, mode="auto", threshold=-1.0)
    c.load_state_dict({"phase": 1, "below": 0, "switch_step": 5000, "last_fit_loss": -3.0})
    assert c.weights().tolist() == [1.0, 0.25, 0.5] and c.highest_fit_loss is None
    assert c.switch_cause == "rule"


def test_deadline_switches_auto_when_its_rule_has_not_fired():
    c = RewardCurriculum(SPEC, mode="auto", threshold=-50.0, patience=3, deadline=4000)
    for step in (1000, 2000, 3000):
        assert not c.observe(step, -10.0)
    assert c.observe(4000, -10.0)
    assert (c.phase, c.switch_step, c.switch_cause) == (1, 4000, "deadline")
    assert not c.observe(5000, -100.0)


def test_the_rule_fires_before_a_later_deadline_and_says_so():
    c = RewardCurriculum(SPEC, mode="auto", threshold=-50.0, patience=2, deadline=10_000)
    assert not c.observe(1000, -60.0)
    assert c.observe(2000, -60.0)
    assert (c.switch_step, c.switch_cause) == (2000, "rule")


def test_static_and_off_name_their_cause():
    static = RewardCurriculum(SPEC, mode="static", switch_step=0)
    static.observe(0, None)
    off = RewardCurriculum(SPEC, mode="off")
    off.observe(0, None)
    assert (static.switch_cause, off.switch_cause) == ("static", None)


def test_state_roundtrip_keeps_the_switch_cause():
    c = RewardCurriculum(SPEC, mode="auto", threshold=-50.0, deadline=0)
    c.observe(1000, 3.0)
    d = RewardCurriculum(SPEC, mode="auto", threshold=-50.0, deadline=0)
    d.load_state_dict(c.state_dict())
    assert (d.phase, d.switch_step, d.switch_cause) == (1, 1000, "deadline")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"rule": "sometimes", "threshold": 1.0}, "switch rule"),
        ({"rule": "scale-free"}, "margin"),
        ({"rule": "scale-free", "margin": -1.0}, "margin"),
        ({"rule": "paper"}, "threshold"),
        ({"threshold": 1.0, "transition": "soft"}, "transition"),
        ({"threshold": 1.0, "transition": "ramp", "ramp_steps": -1}, "ramp_steps"),
        ({"mode": "off", "transition": "ramp", "ramp_steps": 10}, "ramp"),
        ({"threshold": 1.0, "deadline": -1}, "deadline must be an integer >= 0"),
        ({"threshold": 1.0, "deadline": 1.5}, "deadline must be an integer >= 0"),
        ({"mode": "static", "switch_step": 5, "deadline": 10}, "deadline needs the auto"),
        ({"mode": "off", "deadline": 10}, "deadline needs the auto"),
    ],
)
def test_bad_rule_and_transition_settings_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        RewardCurriculum(SPEC, **{"mode": "auto", **kwargs})


def test_a_rule_that_fires_at_the_deadlines_check_is_the_cause():
    """The rule's m-th check below Gamma falls on the deadline's step: the switch is the rule's."""
    spec = RewardSpec(terms=("task", "action"), base={"task": 1.0}, constraint={"action": 1.0})
    c = RewardCurriculum(spec, "auto", threshold=-1.0, patience=2, deadline=3000)
    assert not c.observe(1000, 0.0)
    assert not c.observe(2000, -2.0)
    assert c.observe(3000, -2.0)
    assert (c.switch_step, c.switch_cause) == (3000, "rule")
