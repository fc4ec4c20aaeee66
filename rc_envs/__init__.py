"""rc_envs: Gymnasium environments whose reward is a weighted sum of named terms.

``import rc_envs`` registers every environment ID (registering twice is a no-op)::

    import gymnasium as gym, rc_envs
    env = gym.make("rc_envs/finger-spin-v0", w_c=0.5)
    env.unwrapped.reward_spec   # RewardSpec(terms=("task", "action"), ...)
"""

from __future__ import annotations

import importlib.metadata
import os
import sys

# Headless Linux: render through EGL rather than let dm_control try GLFW, which warns "DISPLAY
# missing". Set before any import of dm_control or mujoco reads them; explicit settings win.
if (
    sys.platform.startswith("linux")
    and "MUJOCO_GL" not in os.environ
    and not os.environ.get("DISPLAY")
    and not os.environ.get("WAYLAND_DISPLAY")
):
    os.environ["MUJOCO_GL"] = "egl"
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

from rc_envs.dmc import DMC_IDS, register_dmc_envs
from rc_envs.highway import register_highway_envs
from rc_envs.interop import ConstraintCost, VectorReward
from rc_envs.pusht import register_pusht_envs
from rc_envs.robot import register_robot_envs
from rc_envs.spec import RewardSpec, TermRange, reward_spec_of
from rc_envs.wrappers import ActionPenalty, DecomposedReward

__all__ = [
    "DMC_IDS",
    "ActionPenalty",
    "ConstraintCost",
    "DecomposedReward",
    "RewardSpec",
    "TermRange",
    "VectorReward",
    "reward_spec_of",
]
# pyproject.toml is the one place the version is written; a source tree that was never installed
# has no metadata to read it from.
try:
    __version__ = importlib.metadata.version("reward-curriculum")
except importlib.metadata.PackageNotFoundError:
    __version__ = "0+unknown"


register_dmc_envs()
register_robot_envs()
register_pusht_envs()
register_highway_envs()
