"""The highway-env names this family uses, imported in one place.

highway-env is an optional dependency (the ``highway`` extra): without it, or with a version older
than 1.12 (the first with ``racetrack-v1``'s connected lanes), importing this module raises an
``ImportError`` that says what to install.
"""

from __future__ import annotations

try:
    import highway_env
    from highway_env.envs.common.abstract import AbstractEnv
    from highway_env.envs.common.observation import (
        KinematicObservation,
        ObservationType,
        OccupancyGridObservation,
    )
    from highway_env.envs.highway_env import HighwayEnvFast
    from highway_env.envs.racetrack_env import ConnectedLaneRacetrackEnv
    from highway_env.road.lane import AbstractLane, CircularLane, StraightLane
    from highway_env.vehicle.kinematics import Vehicle
except ImportError as e:
    raise ImportError(
        "the rc_envs highway family needs highway-env>=1.12: "
        "pip install 'reward-curriculum[highway]'"
    ) from e

VERSION = highway_env.__version__
if tuple(int(part) for part in VERSION.split(".")[:2]) < (1, 12):
    raise ImportError(f"the rc_envs highway family needs highway-env>=1.12, found {VERSION}")

__all__ = [
    "VERSION",
    "AbstractEnv",
    "AbstractLane",
    "CircularLane",
    "ConnectedLaneRacetrackEnv",
    "HighwayEnvFast",
    "KinematicObservation",
    "ObservationType",
    "OccupancyGridObservation",
    "StraightLane",
    "Vehicle",
]
