"""The driving terms of the highway family: pure, vectorised numpy functions, and the RewardSpecs.

Every term is built from the ego vehicle's state after the transition (and before it, for the
stateful ones), never from highway-env's scalar reward, which is rescaled to [0, 1] and multiplied
by its on-road flag, so it is no weighted sum of its terms (highway-env #241, #418).

Sign convention: base terms are >= 0 except the terminal penalties (``collision``, ``offroad``),
and every constraint term is <= 0. So no term pays for merely staying alive (a parked car earns
nothing, highway-env #312), and a driver that meets every constraint earns ``r == r_b``.
"""

from __future__ import annotations

import numpy as np

from rc_envs.spec import RewardSpec, TermRange
from rc_envs.terms import action_l1_penalty

HIGHWAY_TERMS: tuple[str, ...] = (
    "progress",
    "collision",
    "offroad",
    "right_lane",
    "lane_change",
    "action",
    "jerk",
)
RACETRACK_TERMS: tuple[str, ...] = (
    "progress",
    "collision",
    "offroad",
    "lane_centering",
    "lane_change",
    "action",
    "jerk",
)
BASE = {"progress": 1.0, "collision": 1.0, "offroad": 1.0}
# highway-env weighs the right lane at 1/4 of full speed (0.1 vs 0.4): keep that ratio, so at
# w_c = 1 overtaking in the middle lane (cost 0.125 a step) still beats following a car at 22 m/s.
RIGHT_LANE_WEIGHT = 0.25
LANE_CENTERING_COST = 4.0  # highway-env's racetrack: 1 / (1 + 4 y^2)
REPORT_W_C = 1.0
FAMILY = "highway"
# The terminal penalties once per episode (they end it); the others per step, for actions in
# [-1, 1]^d. lane_centering never reaches -1 but comes arbitrarily close.
BOUNDS: dict[str, TermRange] = {
    "progress": TermRange(0.0, 1.0),
    "collision": TermRange(-1.0, 0.0, once=True),
    "offroad": TermRange(-1.0, 0.0, once=True),
    "right_lane": TermRange(-1.0, 0.0),
    "lane_centering": TermRange(-1.0, 0.0),
    "lane_change": TermRange(-1.0, 0.0),
    "action": TermRange(-1.0, 0.0),
    "jerk": TermRange(-1.0, 0.0),
}


def highway_spec(w_c: float = 1.0) -> RewardSpec:
    """Highway: base {progress, collision, offroad: 1}, constraint {right_lane: 0.25, others: 1}."""
    return RewardSpec(
        terms=HIGHWAY_TERMS,
        base=BASE,
        constraint={
            "right_lane": RIGHT_LANE_WEIGHT,
            "lane_change": 1.0,
            "action": 1.0,
            "jerk": 1.0,
        },
        w_c=w_c,
        report_w_c=REPORT_W_C,
        family=FAMILY,
        bounds={name: BOUNDS[name] for name in HIGHWAY_TERMS},
    )


def racetrack_spec(w_c: float = 1.0) -> RewardSpec:
    """Racetrack: base {progress, collision, offroad: 1}, constraint {each of the four: 1}."""
    return RewardSpec(
        terms=RACETRACK_TERMS,
        base=BASE,
        constraint={"lane_centering": 1.0, "lane_change": 1.0, "action": 1.0, "jerk": 1.0},
        w_c=w_c,
        report_w_c=REPORT_W_C,
        family=FAMILY,
        bounds={name: BOUNDS[name] for name in RACETRACK_TERMS},
    )


def progress_reward(
    distance: np.ndarray | float, dt: float, v_ref: float, on_road: np.ndarray | bool
) -> np.ndarray | float:
    """``progress`` = clip(distance / (v_ref dt), 0, 1) on the road, else 0; in [0, 1].

    ``distance`` is the distance driven along the lane during the step of ``dt`` seconds, so
    speed across or against the lane earns nothing (highway-env #268, #364, #653), and neither
    does standing still (#312).
    """
    return np.where(on_road, np.clip(np.asarray(distance) / (v_ref * dt), 0.0, 1.0), 0.0)


def collision_reward(crashed: np.ndarray | bool) -> np.ndarray | float:
    """``collision`` = -1 on the step the ego vehicle crashes (the episode ends), else 0."""
    return np.where(crashed, -1.0, 0.0)


def offroad_reward(on_road: np.ndarray | bool) -> np.ndarray | float:
    """``offroad`` = -1 on the step the ego vehicle leaves the road (the episode ends), else 0."""
    return np.where(on_road, 0.0, -1.0)


def right_lane_reward(lane: np.ndarray | int, n_lanes: np.ndarray | int) -> np.ndarray | float:
    """``right_lane`` = lane / (n_lanes - 1) - 1: 0 in the rightmost lane, -1 in the leftmost.

    highway-env's ``right_lane_reward`` minus 1; lane ids count from the left (0) to the right.
    A road of one lane gives 0.
    """
    last = np.maximum(np.asarray(n_lanes) - 1, 0)
    return (np.asarray(lane) - last) / np.maximum(last, 1)


def lane_change_reward(lane: np.ndarray | int, previous: np.ndarray | int) -> np.ndarray | float:
    """``lane_change`` = -1 when the lane id differs from the previous step's, else 0."""
    return np.where(np.asarray(lane) != np.asarray(previous), -1.0, 0.0)


def lane_centering_reward(
    lateral: np.ndarray | float, cost: float = LANE_CENTERING_COST
) -> np.ndarray | float:
    """``lane_centering`` = 1 / (1 + cost y^2) - 1 of the lateral offset y (m); in (-1, 0].

    highway-env's racetrack ``lane_centering_reward`` minus 1: 0 on the lane's centre line,
    -0.5 at 0.5 m from it (cost 4), -0.94 at the edge of a 5 m lane.
    """
    return 1.0 / (1.0 + cost * np.square(lateral)) - 1.0


def action_reward(action: np.ndarray) -> np.ndarray | float:
    """``action`` = -||a||_1 / d over the last axis; in [-1, 0] for actions in [-1, 1]^d."""
    return action_l1_penalty(action)


def jerk_reward(action: np.ndarray, previous: np.ndarray) -> np.ndarray | float:
    """``jerk`` = -||a_t - a_{t-1}||_1 / (2 d): the change of throttle and steering per step.

    In [-1, 0] for actions in [-1, 1]^d; ``a_{-1} = 0`` after a reset.
    """
    diff = np.asarray(action, dtype=np.float64) - np.asarray(previous, dtype=np.float64)
    return -np.abs(diff).sum(axis=-1) / (2.0 * diff.shape[-1])
