"""highway-env observations: their bounds (highway-env declares (-inf, inf)) and a faster
occupancy grid that gives the same values."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from rc_envs.highway.sim import (
    AbstractLane,
    CircularLane,
    KinematicObservation,
    ObservationType,
    OccupancyGridObservation,
    StraightLane,
)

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


class RoadGridObservation(OccupancyGridObservation):
    """highway-env's ``OccupancyGrid`` with the same values, its ``on_road`` layer ~10x faster.

    highway-env fills the layer by mapping waypoints every ``min(grid_step)`` metres, ±100 m
    around the ego's projection on every lane, to cells one at a time (three quarters of a
    racetrack step). Most of them lie far outside the grid. This class computes the waypoints
    the same way, drops those farther from the ego than any cell reaches (``reach``, with a 1 m
    margin: a rotation cannot bring them in) and maps the rest with highway-env's own
    ``lane.position`` and ``pos_to_index``, so every cell it sets is one highway-env sets.
    """

    def fill_road_layer_by_lanes(
        self, layer_index: int, lane_perception_distance: float = 100
    ) -> None:
        spacing = np.amin(self.grid_step)
        ego = np.asarray(self.observer_vehicle.position, dtype=np.float64)
        reach = float(np.hypot(*np.abs(self.grid_size).max(axis=1))) + 1.0
        rows, cols = self.grid.shape[-2:]
        network = self.env.road.network
        for _from in network.graph:
            for _to in network.graph[_from]:
                for lane in network.graph[_from][_to]:
                    origin, _ = lane.local_coordinates(self.observer_vehicle.position)
                    waypoints = np.arange(
                        origin - lane_perception_distance,
                        origin + lane_perception_distance,
                        spacing,
                    ).clip(0, lane.length)
                    waypoints = np.unique(waypoints)
                    points = centre_line(lane, waypoints)
                    if points is not None:
                        near = np.hypot(*(points - ego).T) <= reach
                        waypoints = waypoints[near]
                    for waypoint in waypoints:
                        i, j = self.pos_to_index(lane.position(waypoint, 0))
                        if 0 <= i < rows and 0 <= j < cols:
                            self.grid[layer_index, i, j] = 1


class RoadGridSpaces:
    """Mixin for a highway-env env class: an ``OccupancyGrid`` observation becomes a
    :class:`RoadGridObservation` (the same values, faster) whenever highway-env builds it."""

    def define_spaces(self) -> None:
        super().define_spaces()
        if type(self.observation_type) is OccupancyGridObservation:
            self.observation_type = RoadGridObservation(self, **self.config["observation"])


def centre_line(lane: AbstractLane, longitudinal: np.ndarray) -> np.ndarray | None:
    """World positions ``(n, 2)`` of ``lane``'s centre at each ``longitudinal`` coordinate,
    vectorised for straight and circular lanes (None for other kinds): approximately
    ``lane.position(s, 0)``, to within rounding."""
    s = longitudinal[:, None]
    if type(lane) is StraightLane:
        return lane.start + s * lane.direction
    if type(lane) is CircularLane:
        phi = lane.direction * s / lane.radius + lane.start_phase
        return lane.center + lane.radius * np.hstack([np.cos(phi), np.sin(phi)])
    return None
