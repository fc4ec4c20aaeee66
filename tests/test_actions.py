"""Action checks: loud failure on bad input, clipping of finite overshoot, the fused L1 norm."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from rc_envs.actions import clip_action, clip_unit_action
from rc_envs.terms import action_l1_penalty

LOW, HIGH = np.array([-1.0, -2.0]), np.array([1.0, 0.5])


def test_clip_action_clips_to_each_bound():
    np.testing.assert_array_equal(clip_action([3.0, -7.0], LOW, HIGH), [1.0, -2.0])
    np.testing.assert_array_equal(clip_action(np.float32([0.25, 0.5]), LOW, HIGH), [0.25, 0.5])


@pytest.mark.parametrize(
    "check", [lambda a: clip_action(a, LOW, HIGH), lambda a: clip_unit_action(a, (2,))]
)
@pytest.mark.parametrize(
    ("action", "message"),
    [
        ([np.nan, 0.0], "finite"),
        ([0.0, -np.inf], "finite"),
        ([0.0], "shape"),
        ([[0.0, 0.0]], "shape"),
    ],
)
def test_bad_actions_raise_naming_the_value(check, action, message):
    with pytest.raises(ValueError, match=message):
        check(np.array(action))


def test_huge_finite_actions_are_clipped_not_rejected():
    # Their sum overflows to inf; the exact check must still accept them.
    clipped, norm = clip_unit_action(np.array([1e308, 1e308]), (2,))
    np.testing.assert_array_equal(clipped, [1.0, 1.0])
    assert norm == 2.0


@given(arrays(np.float64, st.integers(1, 7), elements=st.floats(-3, 3)))
def test_fused_norm_equals_the_pure_penalty_bit_for_bit(action):
    clipped, norm = clip_unit_action(action, action.shape)
    np.testing.assert_array_equal(clipped, np.clip(action, -1, 1))
    assert -norm / action.size == action_l1_penalty(np.clip(action, -1, 1))


def test_action_l1_penalty_is_vectorised_and_bounded():
    batch = np.array([[0.0, 0.0], [1.0, -1.0], [0.5, 0.0]])
    np.testing.assert_array_equal(action_l1_penalty(batch), [0.0, -1.0, -0.25])


@given(arrays(np.float32, 6, elements=st.floats(-3, 3, width=32)))
def test_float32_actions_keep_their_values(action):
    clipped, norm = clip_unit_action(action, (6,))
    np.testing.assert_array_equal(clipped, np.clip(action, -1, 1))
    assert -norm / 6 == action_l1_penalty(np.clip(action.astype(np.float64), -1, 1))


def test_non_numeric_actions_raise():
    with pytest.raises(ValueError):
        clip_unit_action(np.array(["left", "right"]), (2,))
