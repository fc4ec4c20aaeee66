"""PushT's reward terms at known points, their ranges, and the RewardSpec."""

import numpy as np
import pytest

from rc_envs.pusht import rewards


def test_task_and_success():
    assert rewards.task_reward(0.4) == 0.4
    np.testing.assert_array_equal(
        rewards.task_reward(np.array([-0.1, 0.0, 1.0, 1.2])), [0, 0, 1, 1]
    )
    assert rewards.success_reward(0.96) == 1.0
    assert rewards.success_reward(0.95) == 0.0  # strictly above the threshold
    assert rewards.success_reward(0.91, threshold=0.9) == 1.0
    np.testing.assert_array_equal(rewards.success_reward(np.array([0.2, 0.99])), [0.0, 1.0])


def test_action_and_smoothness_known_points():
    assert rewards.action_reward(np.zeros(2)) == 0.0
    assert rewards.action_reward(np.array([1.0, -1.0])) == -1.0
    assert rewards.action_reward(np.array([0.5, 0.0])) == -0.25
    assert rewards.smoothness_reward(np.array([1.0, -1.0]), np.array([-1.0, 1.0])) == -1.0
    assert rewards.smoothness_reward(np.array([0.3, 0.2]), np.array([0.3, 0.2])) == 0.0
    assert rewards.smoothness_reward(np.array([0.5, 0.0]), np.zeros(2)) == -0.125


def test_cost_ranges_vectorised():
    rng = np.random.default_rng(0)
    a, b = rng.uniform(-1, 1, (2, 1000, 2))
    for values in (rewards.action_reward(a), rewards.smoothness_reward(a, b)):
        assert values.shape == (1000,)
        assert values.min() >= -1.0 and values.max() <= 0.0


def test_spec_groups_and_weights():
    s = rewards.spec(w_c=0.3)
    assert s.terms == ("task", "success", "action", "smoothness")
    assert s.base == {"task": 1.0, "success": 100.0}
    assert s.constraint == {"action": 1.0, "smoothness": 1.0}
    assert s.w_c == 0.3 and s.report_w_c == 1.0 and s.family == "pusht"
    np.testing.assert_array_equal(s.weights(), [1.0, 100.0, 0.3, 0.3])
    np.testing.assert_array_equal(s.base_weights(), [1.0, 100.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="w_c"):
        rewards.spec(w_c=-0.5)
