"""``rc_envs/highway-v0``: highway-env's fast highway with continuous control and named terms."""

from __future__ import annotations

from rc_envs.highway import rewards
from rc_envs.highway.env import DrivingEnv
from rc_envs.highway.observation import RoadGridSpaces
from rc_envs.highway.sim import HighwayEnvFast, Vehicle
from rc_envs.spec import RewardSpec

V_REF = 30.0  # m/s: the road's speed limit, the top of highway-env's reward_speed_range
POLICY_FREQUENCY = 5  # Hz: one simulation step (5 Hz) per action


class HighwaySim(RoadGridSpaces, HighwayEnvFast):
    """highway-env's ``highway-fast-v0``; an ``OccupancyGrid`` observation (``config``) gets the
    faster road layer (the same observations)."""


class HighwayEnv(DrivingEnv):
    r"""
    ## Description
    Drive fast through traffic on a straight three-lane highway without crashing: highway-env's
    ``highway-fast-v0`` (Leurent, "An Environment for Autonomous Driving Decision-Making", 2018)
    with continuous throttle and steering (``ContinuousAction``), off-road termination, one action
    per simulation step (``policy_frequency`` 5 Hz, so the terms see every simulated state:
    highway-env #364) and its reward replaced by named terms. The highway-env env is
    ``env.unwrapped.sim``; its scalar reward (rescaled to [0, 1] and multiplied by its on-road
    flag, not a weighted sum of its terms) is never used.

    ## Action Space
    ``Box(-1, 1, (2,), float32)``, held for the control step of 0.2 s (highway-env's
    ``ContinuousAction``). Finite out-of-range actions are clipped; NaN/inf or a wrong shape raise
    ``ValueError``.

    | index | meaning        | min | max | unit             |
    |-------|----------------|-----|-----|------------------|
    | 0     | acceleration   | -1  | 1   | x 5 m/s^2        |
    | 1     | steering angle | -1  | 1   | x pi/4 rad       |

    ## Observation Space
    ``Box(low, high, (25,), float32)``: highway-env's ``Kinematics`` observation, 5 vehicles x 5
    features, flattened row by row (index ``5 i + j`` is feature j of vehicle i). Row 0 is the ego
    vehicle (absolute x, y), rows 1-4 the nearest vehicles ahead (or up to 10 m behind), sorted by
    distance, relative to the ego; missing vehicles are rows of zeros. highway-env normalises and
    clips the features to [-1, 1] (presence: {0, 1}), and the Box says so (highway-env's own
    declares (-inf, inf)):

    | feature j | content                                       | normalised from |
    |-----------|-----------------------------------------------|-----------------|
    | 0         | presence (1, or 0: no vehicle)                | -               |
    | 1         | x, along the road (the ego's: 1 beyond 200 m) | [-200, 200] m   |
    | 2         | y, across it (+ to the right)                 | [-12, 12] m     |
    | 3         | vx                                            | [-80, 80] m/s   |
    | 4         | vy                                            | [-80, 80] m/s   |

    ``config={"observation": {...}}`` changes it (any Box observation, flattened the same way;
    bounds from ``rc_envs.highway.observation.observation_bounds``).

    ## Rewards
    ``r = r_b + w_c r_c`` with ``r_b = progress + collision + offroad`` and
    ``r_c = 0.25 right_lane + lane_change + action + jerk``, returned as
    ``float(spec.term_vector(info["reward_terms"]) @ spec.weights())``; the unweighted terms are in
    ``info["reward_terms"]`` (Python floats), all from the ego vehicle's state after the step:

    - ``progress`` = clip(ds / (30 m/s x 0.2 s), 0, 1) while on the road, else 0, where ds is the
      distance driven along the lane during the step; [0, 1]. Base, weight 1. Driving across or
      against the lane, spinning or weaving earn nothing (highway-env #268, #364, #653), and
      neither does standing still (#312).
    - ``collision`` = -1 on the step the ego crashes (the episode ends), else 0. Base, weight 1.
    - ``offroad`` = -1 on the step the ego leaves the road (the episode ends), else 0. Base,
      weight 1.
    - ``right_lane`` = lane / 2 - 1: 0 in the rightmost lane, -0.5 in the middle, -1 in the
      leftmost; [-1, 0]. Constraint, weight 0.25 (highway-env's ratio of 0.1 to 0.4 for speed).
    - ``lane_change`` = -1 on a step whose lane id differs from the previous step's, else 0.
      Constraint, weight 1 (highway-env has no such term for continuous actions).
    - ``action`` = -||a||_1 / 2 of the clipped action; [-1, 0]. Constraint, weight 1.
    - ``jerk`` = -||a_t - a_{t-1}||_1 / 4 of the clipped actions, a_{-1} = 0 after every reset;
      [-1, 0]. Constraint, weight 1.

    No term pays for surviving: the constraint terms are <= 0 and a car that stands still earns 0,
    so the parking that highway-env's reward teaches continuous agents (#312: it pays >= 0.67 a
    step for being alive) earns nothing here. ``env.unwrapped.reward_spec`` holds the grouping
    (``family="highway"``); results are reported at ``w_c = 1`` (``report_w_c``).

    ## Starting State
    highway-env's: the ego at 25 m/s in a random lane, 20 IDM vehicles ahead of it (speeds
    uniform in [21, 24] m/s, randomised driving styles), all from the simulation's
    ``np_random``, which ``env.unwrapped.np_random`` is. The same seed and actions give the same
    observations and terms bit for bit.

    ## Episode End
    - Termination: a collision (``info["outcome"] == "collision"``) or leaving the road
      (``"offroad"``).
    - Truncation: after ``time_limit`` = 150 steps (30 s, highway-fast's duration), outcome
      ``"timeout"`` and ``info["is_success"] = True`` (survived). The env counts the steps
      itself, so the last step reports the outcome; ``gym.make(ID, time_limit=N)`` adds a
      ``TimeLimit`` of ``N`` that coincides, and a ``max_episode_steps`` other than
      ``time_limit`` raises ``ValueError``. Otherwise ``info["outcome"]`` is ``None``.

    ## Arguments
    | parameter       | type         | default | description                                  |
    |-----------------|--------------|---------|----------------------------------------------|
    | ``w_c``         | float        | 1.0     | constraint weight of the returned reward     |
    | ``config``      | dict or None | None    | highway-env settings, applied before the first reset |
    | ``time_limit``  | int          | 150     | steps before truncation ("timeout")          |
    | ``render_mode`` | str or None  | None    | "rgb_array": highway-env's frames            |

    ``config`` is merged into highway-env's config (``action`` and ``observation`` key by key)
    and takes effect at once: there is no ``configure()``, and ``reset(options=...)`` raises
    ``ValueError``. Keys of highway-env's reward (``collision_reward``, ``lane_change_reward``,
    ...), ``duration``, ``controlled_vehicles``, ``offroad_terminal``, unknown keys and an action
    type other than ``ContinuousAction`` raise ``ValueError``; so does a negative or non-finite
    ``w_c``. Unknown keyword arguments raise ``TypeError``.

    ## Version History
    - v0: initial version (highway-env 1.12).
    """

    SIM = HighwaySim
    CONFIG = {
        "action": {"type": "ContinuousAction"},
        "offroad_terminal": True,
        "policy_frequency": POLICY_FREQUENCY,
    }
    V_REF = V_REF
    TIME_LIMIT = 30 * POLICY_FREQUENCY

    def make_spec(self, w_c: float) -> RewardSpec:
        return rewards.highway_spec(w_c)

    def lane_terms(self, vehicle: Vehicle, lateral: float) -> dict[str, float]:
        n_lanes = len(self.sim.road.network.all_side_lanes(vehicle.lane_index))
        return {"right_lane": float(rewards.right_lane_reward(vehicle.lane_index[2], n_lanes))}
