"""Two Gymnasium envs with named, bounded reward terms, written as a user writes their own.

Both rewards are negative everywhere, the case a fixed negative switch threshold never reaches::

    python -m rc_agents.rc_td3 --env-id examples.classic_terms:PendulumTerms-v0 --w-c 100
    python -m rc_agents.rc_td3 --env-id examples.classic_terms:ReacherTerms-v0

- ``PendulumTerms-v0``: Pendulum-v1's cost ``theta^2 + 0.1 theta_dot^2 + 0.001 u^2`` split into
  base ``angle = -theta^2`` (weight 1) and ``speed = -theta_dot^2`` (0.1), constraint
  ``torque = -u^2`` (0.001); at ``w_c = 1`` the reward is Pendulum's own, results are reported at
  ``w_c = 100`` (a torque cost of ``0.1 u^2``). 200 steps, truncation only.
- ``ReacherTerms-v0``: Reacher-v5's reward split into base ``distance`` (minus the fingertip's
  distance to the target, in [-0.45, 0]: the arm reaches 0.21, targets lie within 0.2 of the
  centre) and constraint ``control = -||a||^2`` (in [-2, 0]); at ``w_c = 1`` the reward is
  Reacher's own. 50 steps, truncation only.

Run from the repository root (``examples`` is imported by that name).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from rc_envs import DecomposedReward, RewardSpec

PENDULUM_SPEC = RewardSpec(
    terms=("angle", "speed", "torque"),
    base={"angle": 1.0, "speed": 0.1},
    constraint={"torque": 0.001},
    report_w_c=100.0,
    bounds={"angle": (-(np.pi**2), 0.0), "speed": (-64.0, 0.0), "torque": (-4.0, 0.0)},
)

REACHER_SPEC = RewardSpec(
    terms=("distance", "control"),
    base={"distance": 1.0},
    constraint={"control": 1.0},
    report_w_c=1.0,
    bounds={"distance": (-0.45, 0.0), "control": (-2.0, 0.0)},
)


def pendulum_terms(obs, action, reward, next_obs, info) -> dict[str, float]:
    """Pendulum's cost terms of one transition, unweighted (``obs`` is before the step)."""
    cos, sin, theta_dot = obs
    return {
        "angle": -(float(np.arctan2(sin, cos)) ** 2),
        "speed": -(float(theta_dot) ** 2),
        "torque": -(float(action[0]) ** 2),
    }


def reacher_terms(obs, action, reward, next_obs, info) -> dict[str, float]:
    """Reacher's reward terms of one transition, unweighted."""
    return {"distance": float(info["reward_dist"]), "control": -float(np.sum(np.square(action)))}


def make_pendulum(w_c: float = 1.0, **kwargs) -> gym.Env:
    """Pendulum-v1 with the terms of ``PENDULUM_SPEC`` at constraint weight ``w_c``."""
    return DecomposedReward(
        gym.make("Pendulum-v1", **kwargs), pendulum_terms, PENDULUM_SPEC.with_w_c(w_c)
    )


def make_reacher(w_c: float = 1.0, **kwargs) -> gym.Env:
    """Reacher-v5 with the terms of ``REACHER_SPEC`` at constraint weight ``w_c``."""
    return DecomposedReward(
        gym.make("Reacher-v5", **kwargs), reacher_terms, REACHER_SPEC.with_w_c(w_c)
    )


for _id, _entry in (("PendulumTerms-v0", make_pendulum), ("ReacherTerms-v0", make_reacher)):
    if _id not in gym.registry:
        gym.register(id=_id, entry_point=_entry)
