"""The robot's reward terms at known points, and its RewardSpec."""

import numpy as np
import pytest

from rc_envs.robot import rewards


def test_velocity_known_points():
    assert rewards.velocity_reward(1.2) == pytest.approx(1.0)
    assert rewards.velocity_reward(1.5) == pytest.approx(-1.0)
    assert rewards.velocity_reward(0.0) == pytest.approx(-0.970, abs=5e-4)
    # Going too fast costs more than going equally too slow (kappa > 0.5).
    assert rewards.velocity_reward(1.4) < rewards.velocity_reward(1.0)


def test_velocity_range_and_vectorised():
    v = np.linspace(0.0, 1.5, 301)
    r = rewards.velocity_reward(v)
    assert r.shape == v.shape
    assert r.min() >= -1.0 - 1e-12 and r.max() <= 1.0 + 1e-12
    assert int(np.argmax(r)) == 240  # v = 1.2


def test_path_known_points():
    assert rewards.path_reward(0.0) == 1.0
    assert rewards.path_reward(2.5) == pytest.approx(0.0)
    np.testing.assert_array_equal(rewards.path_reward(np.array([5.0, 7.0, -9.0])), -1.0)
    # Deviating is penalised: the paper's printed formula would reward it.
    assert rewards.path_reward(1.0) > rewards.path_reward(2.0)


def test_progress_known_points():
    assert rewards.progress_reward(10.15, 10.0, 1.5, 0.1) == pytest.approx(1.0)
    assert rewards.progress_reward(10.0, 10.15, 1.5, 0.1) == pytest.approx(-1.0)
    assert rewards.progress_reward(3.0, 3.0) == 0.0
    assert rewards.progress_reward(12.0, 10.0) == 1.0  # clipped to the stated range


def test_action_and_goal():
    assert rewards.action_reward(np.zeros(2)) == 1.0
    assert rewards.action_reward(np.array([1.0, -1.0])) == -1.0
    np.testing.assert_array_equal(
        rewards.action_reward(np.array([[0.5, 0.0], [0.25, -0.25]])), [0.5, 0.5]
    )
    assert rewards.goal_reward(True) == 100.0
    assert rewards.goal_reward(False) == 0.0


def test_spec_groups_and_weights():
    s = rewards.spec(w_c=0.3)
    assert s.terms == ("goal", "progress", "velocity", "action", "path")
    assert s.base == {"goal": 1.0, "progress": 0.25}
    assert s.constraint == {"velocity": 1.0, "action": 1.0, "path": 1.0}
    assert s.w_c == 0.3 and s.report_w_c == 0.1
    np.testing.assert_allclose(s.weights(), [1.0, 0.25, 0.3, 0.3, 0.3])


@pytest.mark.parametrize(
    ("subset", "moved"),
    [
        ("gp", set()),
        ("gpv", {"velocity"}),
        ("gpa", {"action"}),
        ("gpx", {"path"}),
        ("full", {"velocity", "action", "path"}),
    ],
)
def test_base_subsets_keep_weights(subset, moved):
    s = rewards.spec(w_c=0.4, base_terms=subset)
    assert set(s.base_constraints) == moved
    np.testing.assert_array_equal(s.weights(), rewards.spec(w_c=0.4).weights())
    np.testing.assert_array_equal(s.weights(0.1), rewards.spec(w_c=0.4).weights(0.1))
    expected = [1.0, 0.25] + [0.4 if name in moved else 0.0 for name in s.terms[2:]]
    np.testing.assert_array_equal(s.base_weights(), expected)


def test_unknown_subset_is_named():
    with pytest.raises(ValueError, match="gpq"):
        rewards.spec(base_terms="gpq")
