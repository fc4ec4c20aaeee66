"""The mobile robot's reward terms (Freitag et al., Sec. IV-B): pure, vectorised numpy functions.

The reward is ``r = r_g + w_p r_p + w_c (r_v + r_a + r_x)`` (paper Eq. "true_reward", w_p = 0.25);
``spec()`` holds the grouping and weights. Each function accepts scalars or arrays.
"""

from __future__ import annotations

import numpy as np

from rc_envs.spec import RewardSpec, TermRange

TERMS: tuple[str, ...] = ("goal", "progress", "velocity", "action", "path")
GOAL_REWARD = 100.0
PROGRESS_WEIGHT = 0.25
KAPPA = 0.942
V_REF = 1.2
V_MAX = 1.5
D_TRACK_MAX = 5.0
REPORT_W_C = 0.1
# goal once per episode (it terminates); the others per step, on v in [0, V_MAX], a in [-1, 1]^2.
BOUNDS: dict[str, TermRange] = {
    "goal": TermRange(0.0, GOAL_REWARD, once=True),
    "progress": TermRange(-1.0, 1.0),
    "velocity": TermRange(-1.0, 1.0),
    "action": TermRange(-1.0, 1.0),
    "path": TermRange(-1.0, 1.0),
}
# The paper's base-reward subsets (appendix "Mobile robot base reward"): terms added to
# {goal, progress}.
BASE_SUBSETS: dict[str, tuple[str, ...]] = {
    "gp": (),
    "gpv": ("velocity",),
    "gpa": ("action",),
    "gpx": ("path",),
    "full": ("velocity", "action", "path"),
}


def spec(w_c: float = REPORT_W_C, base_terms: str = "gp") -> RewardSpec:
    """The RewardSpec: base {goal: 1, progress: 0.25}, constraint {velocity, action, path: 1}.

    Family ``"robot"``, bounds ``BOUNDS``. ``base_terms`` in ``BASE_SUBSETS`` adds constraint terms to the base
    reward ``r_b`` at their full-reward weight ``w_c``; the full reward ``r`` is the same for every
    subset.
    """
    if base_terms not in BASE_SUBSETS:
        raise ValueError(f"unknown base_terms {base_terms!r}; known: {list(BASE_SUBSETS)}")
    s = RewardSpec(
        terms=TERMS,
        base={"goal": 1.0, "progress": PROGRESS_WEIGHT},
        constraint={"velocity": 1.0, "action": 1.0, "path": 1.0},
        w_c=w_c,
        report_w_c=REPORT_W_C,
        family="robot",
        bounds=BOUNDS,
    )
    return s.with_base_terms(BASE_SUBSETS[base_terms])


def goal_reward(reached: np.ndarray | bool) -> np.ndarray | float:
    """``r_g``: 100 on reaching the goal, else 0 (no collision penalty; paper Sec. IV-B)."""
    return np.where(reached, GOAL_REWARD, 0.0)


def progress_reward(
    s_new: np.ndarray | float, s_old: np.ndarray | float, v_max: float = V_MAX, dt: float = 0.1
) -> np.ndarray | float:
    """``r_p = (p_path(s') - p_path(s)) / (v_max dt)``, clipped to the paper's stated [-1, 1].

    The denominator is the largest distance the robot covers in one step; the clip only matters
    where the projection slides faster than the robot (cutting a corner of the path).
    """
    return np.minimum(np.maximum((np.asarray(s_new) - s_old) / (v_max * dt), -1.0), 1.0)


def _l2k(x: np.ndarray, kappa: float) -> np.ndarray:
    """The paper's piecewise quadratic ``l_2^kappa(x)``: kappa x^2 if x > 0 else (1 - kappa) x^2."""
    return np.where(x > 0.0, kappa, 1.0 - kappa) * np.square(x)


def velocity_reward(
    v: np.ndarray | float, v_ref: float = V_REF, v_max: float = V_MAX, kappa: float = KAPPA
) -> np.ndarray | float:
    """``r_v = 1 - 2 l(v - v_ref) / max(l(-v_ref), l(v_max - v_ref))``, in [-1, 1] on [0, v_max].

    Going too fast costs more than going too slow (kappa > 0.5).
    """
    norm = max(
        (1.0 - kappa) * v_ref**2, kappa * (v_max - v_ref) ** 2
    )  # l(-v_ref), l(v_max - v_ref)
    return 1.0 - 2.0 * _l2k(np.asarray(v, dtype=np.float64) - v_ref, kappa) / norm


def action_reward(action: np.ndarray) -> np.ndarray | float:
    """``r_a = 1 - sum_i |a_i|`` over the last axis; in [-1, 1] for 2-D actions in [-1, 1]^2."""
    return 1.0 - np.abs(np.asarray(action, dtype=np.float64)).sum(axis=-1)


def path_reward(d_track: np.ndarray | float, d_max: float = D_TRACK_MAX) -> np.ndarray | float:
    """``r_x = 1 - 2 clip(|d_track| / d_max, 0, 1)``: 1 on the path, -1 at ``d_max`` or farther.

    The paper prints ``clip(|d|/d_max, -1, 1)``, which would *reward* leaving the path and never
    reach -1; its text ("linearly penalize deviating") and its figure give this sign and range.
    """
    return 1.0 - 2.0 * np.minimum(np.abs(d_track) / d_max, 1.0)
