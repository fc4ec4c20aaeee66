"""PushT's reward terms: pure, vectorised numpy functions, and the RewardSpec that groups them.

``r = r_b + w_c r_c = task + 100 success + w_c (action + smoothness)``; each function accepts
scalars or arrays (actions with the action dimension last).
"""

from __future__ import annotations

import numpy as np

from rc_envs.spec import RewardSpec, TermRange

TERMS: tuple[str, ...] = ("task", "success", "action", "smoothness")
# Reaching the goal must beat hovering just below the threshold, worth at most
# 0.95 / (1 - gamma) = 95 for gamma = 0.99, since truncation is bootstrapped.
SUCCESS_WEIGHT = 100.0
SUCCESS_COVERAGE = 0.95  # PushT's threshold ("coverage > 95 %")
REPORT_W_C = 1.0
# success once per episode (it terminates); the others per step, for actions in [-1, 1]^2.
BOUNDS: dict[str, TermRange] = {
    "task": TermRange(0.0, 1.0),
    "success": TermRange(0.0, 1.0, once=True),
    "action": TermRange(-1.0, 0.0),
    "smoothness": TermRange(-1.0, 0.0),
}


def spec(w_c: float = 1.0) -> RewardSpec:
    """The RewardSpec: base {task: 1, success: 100}, constraint {action: 1, smoothness: 1};
    family ``"pusht"``, bounds ``BOUNDS``."""
    return RewardSpec(
        terms=TERMS,
        base={"task": 1.0, "success": SUCCESS_WEIGHT},
        constraint={"action": 1.0, "smoothness": 1.0},
        w_c=w_c,
        report_w_c=REPORT_W_C,
        family="pusht",
        bounds=BOUNDS,
    )


def task_reward(coverage: np.ndarray | float) -> np.ndarray | float:
    """``task``: the covered fraction of the target T, clipped to [0, 1]."""
    return np.minimum(np.maximum(coverage, 0.0), 1.0)


def success_reward(
    coverage: np.ndarray | float, threshold: float = SUCCESS_COVERAGE
) -> np.ndarray | float:
    """``success``: 1 once the coverage exceeds ``threshold`` (the episode then ends), else 0."""
    return np.where(np.asarray(coverage) > threshold, 1.0, 0.0)


def action_reward(action: np.ndarray) -> np.ndarray | float:
    """``action`` = ``-||a||_1 / d`` over the last axis, in [-1, 0] for actions in [-1, 1]^d."""
    action = np.asarray(action, dtype=np.float64)
    return -np.abs(action).sum(axis=-1) / action.shape[-1]


def smoothness_reward(action: np.ndarray, previous: np.ndarray) -> np.ndarray | float:
    """``smoothness`` = ``-||a_t - a_{t-1}||_1 / (2 d)``, in [-1, 0] for actions in [-1, 1]^d."""
    diff = np.asarray(action, dtype=np.float64) - np.asarray(previous, dtype=np.float64)
    return -np.abs(diff).sum(axis=-1) / (2.0 * diff.shape[-1])
