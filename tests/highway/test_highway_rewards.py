"""The highway family's reward terms at known points, their ranges, and the RewardSpecs."""

import numpy as np
import pytest

from rc_envs.highway import rewards


def test_progress_counts_distance_along_the_lane_on_the_road():
    assert rewards.progress_reward(3.0, 0.2, 30.0, True) == 0.5
    assert rewards.progress_reward(6.0, 0.2, 30.0, True) == 1.0
    assert rewards.progress_reward(9.0, 0.2, 30.0, True) == 1.0  # beyond the reference speed
    assert rewards.progress_reward(-2.0, 0.2, 30.0, True) == 0.0  # backwards
    assert rewards.progress_reward(0.0, 0.2, 30.0, True) == 0.0  # standing still
    assert rewards.progress_reward(3.0, 0.2, 30.0, False) == 0.0  # off the road
    np.testing.assert_array_equal(
        rewards.progress_reward(np.array([1.0, 2.0]), 0.2, 10.0, np.array([True, False])),
        [0.5, 0.0],
    )


def test_terminal_terms():
    assert rewards.collision_reward(True) == -1.0 and rewards.collision_reward(False) == 0.0
    assert rewards.offroad_reward(False) == -1.0 and rewards.offroad_reward(True) == 0.0
    np.testing.assert_array_equal(rewards.collision_reward(np.array([True, False])), [-1, 0])


def test_lane_terms():
    # Lane ids count from the left: with 3 lanes, 2 is the rightmost.
    assert [rewards.right_lane_reward(lane, 3) for lane in (0, 1, 2)] == [-1.0, -0.5, 0.0]
    assert rewards.right_lane_reward(0, 1) == 0.0
    assert rewards.right_lane_reward(1, 4) == pytest.approx(-2 / 3)
    assert rewards.lane_change_reward(1, 2) == -1.0 and rewards.lane_change_reward(2, 2) == 0.0
    assert rewards.lane_centering_reward(0.0) == 0.0
    assert rewards.lane_centering_reward(0.5) == -0.5
    assert rewards.lane_centering_reward(-0.5) == -0.5
    assert rewards.lane_centering_reward(2.5) == pytest.approx(1 / 26 - 1)


def test_action_and_jerk_known_points():
    assert rewards.action_reward(np.zeros(2)) == 0.0
    assert rewards.action_reward(np.array([1.0, -1.0])) == -1.0
    assert rewards.action_reward(np.array([0.5])) == -0.5
    assert rewards.jerk_reward(np.array([1.0, -1.0]), np.array([-1.0, 1.0])) == -1.0
    assert rewards.jerk_reward(np.array([0.3, 0.2]), np.array([0.3, 0.2])) == 0.0
    assert rewards.jerk_reward(np.array([0.5]), np.zeros(1)) == -0.25


def test_ranges_vectorised():
    rng = np.random.default_rng(0)
    a, b = rng.uniform(-1, 1, (2, 1000, 2))
    lateral = rng.uniform(-10, 10, 1000)
    lanes = rng.integers(0, 4, 1000)
    for values in (
        rewards.action_reward(a),
        rewards.jerk_reward(a, b),
        rewards.lane_centering_reward(lateral),
        rewards.right_lane_reward(lanes, 4),
        rewards.lane_change_reward(lanes, rng.integers(0, 4, 1000)),
    ):
        assert values.shape == (1000,)
        assert values.min() >= -1.0 and values.max() <= 0.0
    progress = rewards.progress_reward(rng.uniform(-10, 10, 1000), 0.2, 30.0, lanes > 0)
    assert progress.min() == 0.0 and progress.max() == 1.0


@pytest.mark.parametrize(
    ("make", "lane_term", "lane_weight"),
    [(rewards.highway_spec, "right_lane", 0.25), (rewards.racetrack_spec, "lane_centering", 1.0)],
)
def test_specs(make, lane_term, lane_weight):
    s = make(w_c=0.3)
    assert s.terms == (
        "progress", "collision", "offroad", lane_term, "lane_change", "action", "jerk"
    )  # fmt: skip
    assert s.base == {"progress": 1.0, "collision": 1.0, "offroad": 1.0}
    assert s.constraint == {
        lane_term: lane_weight, "lane_change": 1.0, "action": 1.0, "jerk": 1.0
    }  # fmt: skip
    assert s.w_c == 0.3 and s.report_w_c == 1.0 and s.family == "highway"
    np.testing.assert_array_equal(s.base_weights(), [1, 1, 1, 0, 0, 0, 0])
    np.testing.assert_allclose(s.weights(), [1, 1, 1, 0.3 * lane_weight, 0.3, 0.3, 0.3])
    with pytest.raises(ValueError, match="w_c"):
        make(w_c=-0.5)
