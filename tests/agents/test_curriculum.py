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
