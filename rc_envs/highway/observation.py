"""The bounds of a highway-env observation, which highway-env declares as (-inf, inf)."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from rc_envs.highway.sim import KinematicObservation, ObservationType, OccupancyGridObservation

# Features that lie in [0, 1] or [-1, 1] whatever the normalisation.
UNIT = {"presence": (0.0, 1.0), "on_road": (0.0, 1.0)}
SIGNED_UNIT = {"cos_h", "sin_h", "cos_d", "sin_d"}


def observation_bounds(
    observation: ObservationType, space: spaces.Box
) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` of ``observation``'s values, in the shape of ``space``.

    ``Kinematics``: [0, 1] for presence, [-1, 1] for the cos/sin features and for features it
    normalises and clips, else infinite. ``OccupancyGrid`` (clipped, not as an image): [0, 1] for
    the presence and on_road layers, [-1, 1] for the others. Any other type: ``space``'s bounds.
    Call it after the first reset, when ``Kinematics`` has fixed its ranges.
    """
    low, high = space.low.astype(np.float64), space.high.astype(np.float64)
    if isinstance(observation, KinematicObservation):
        normalised = (
            observation.features_range if observation.normalize and observation.clip else {}
        )
        for j, feature in enumerate(observation.features):
            if feature in UNIT:
                low[:, j], high[:, j] = UNIT[feature]
            elif feature in SIGNED_UNIT or feature in normalised:
                low[:, j], high[:, j] = -1.0, 1.0
    elif (
        isinstance(observation, OccupancyGridObservation)
        and observation.clip
        and not observation.as_image
    ):
        for k, feature in enumerate(observation.features):
            low[k], high[k] = UNIT.get(feature, (-1.0, 1.0))
    return low, high
