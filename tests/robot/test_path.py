"""Arc-length projection on the reference path: windowed, so it cannot jump across a fold."""

import numpy as np
import pytest

from rc_envs.robot import planner
from rc_envs.robot.path import ReferencePath


def u_turn() -> np.ndarray:
    """Up 5 m at x = 0, across 1 m, down 5 m at x = 1, resampled every 0.25 m."""
    return planner.resample(np.array([[0.0, 0.0], [0.0, 5.0], [1.0, 5.0], [1.0, 0.0]]), 0.25)


def test_projection_follows_the_robot_along_the_path():
    path = ReferencePath(u_turn())
    assert path.length == pytest.approx(11.0)
    assert path.reset(np.array([0.0, 0.0])) == 0.0
    s_prev = 0.0
    for y in np.arange(0.1, 5.0, 0.1):
        s, d = path.project(np.array([0.05, y]))
        assert s == pytest.approx(y) and d == pytest.approx(0.05)
        assert s >= s_prev
        s_prev = s


def test_projection_cannot_jump_across_the_fold():
    path = ReferencePath(u_turn())
    path.reset(np.array([0.0, 0.0]))
    for y in np.arange(0.1, 2.05, 0.1):
        path.project(np.array([0.0, y]))
    # Now step sideways to x = 0.7: closer to the far leg (x = 1, arc length 6 + 3 = 9) than to
    # ours. The windowed projection stays on our leg; the tracking distance is the true one.
    s, d = path.project(np.array([0.7, 2.0]))
    assert s == pytest.approx(2.0)
    assert d == pytest.approx(0.3)


def test_progress_term_uses_arc_length():
    path = ReferencePath(u_turn())
    path.reset(np.array([0.0, 4.9]))
    s0, _ = path.project(np.array([0.0, 4.9]))
    for x in np.arange(0.0, 1.01, 0.05):  # round the corner along the top
        s, _ = path.project(np.array([x, 5.0]))
    assert s - s0 == pytest.approx(1.1, abs=1e-9)


def test_short_paths_are_rejected():
    with pytest.raises(ValueError, match="at least 2 points"):
        ReferencePath(np.zeros((1, 2)))
