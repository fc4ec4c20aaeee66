"""``rc_envs/racetrack-v0``: highway-env's racetrack (v1, connected lanes) with named terms."""

from __future__ import annotations

from rc_envs.highway import rewards
from rc_envs.highway.env import DrivingEnv
from rc_envs.highway.observation import RoadGridSpaces
from rc_envs.highway.sim import ConnectedLaneRacetrackEnv, Vehicle
from rc_envs.spec import RewardSpec

V_REF = 10.0  # m/s: the track's speed limit, the ego's speed
POLICY_FREQUENCY = 5  # Hz (highway-env's racetrack), 3 simulation steps of 1/15 s per action


class RacetrackSim(RoadGridSpaces, ConnectedLaneRacetrackEnv):
    """highway-env's ``racetrack-v1`` with the faster occupancy grid (the same observations)."""


class RacetrackEnv(DrivingEnv):
    r"""
    ## Description
    Steer a car at constant speed around a closed two-lane circuit of straights and bends,
    overtaking the slower car ahead without crashing or leaving the track: highway-env's
    ``racetrack-v1`` (the v1.12 version with connected lanes; Leurent, "An Environment for
    Autonomous Driving Decision-Making", 2018) with its reward replaced by named terms. The
    highway-env env is ``env.unwrapped.sim``; its scalar reward (rescaled to [0, 1] and multiplied
    by its on-road flag) is never used.

    ## Action Space
    ``Box(-1, 1, (1,), float32)``, held for the control step of 0.2 s: the steering angle only,
    as in highway-env (``ContinuousAction`` with ``longitudinal=False``; the speed stays at
    10 m/s). Finite out-of-range actions are clipped; NaN/inf or a wrong shape raise
    ``ValueError``. ``config={"action": {"longitudinal": True}}`` adds throttle (index 0, then
    steering at index 1, as in ``rc_envs/highway-v0``).

    | index | meaning        | min | max | unit       |
    |-------|----------------|-----|-----|------------|
    | 0     | steering angle | -1  | 1   | x pi/4 rad |

    ## Observation Space
    ``Box(0, 1, (288,), float32)``: highway-env's ``OccupancyGrid`` of 2 layers x 12 x 12
    cells of 3 m around the ego, aligned with its heading, flattened (index ``144 k + 12 i + j``
    is layer k, cell i along the ego's heading from -18 m, cell j across it from -18 m). Layer 0:
    presence (1 in a cell holding a vehicle, the ego included at i, j = 6, 6), layer 1: on_road
    (1 in a cell on a lane); all other cells 0, so every value lies in {0, 1}.

    ## Rewards
    ``r = r_b + w_c r_c`` with ``r_b = progress + collision + offroad`` and
    ``r_c = lane_centering + lane_change + action + jerk``, returned as
    ``float(spec.term_vector(info["reward_terms"]) @ spec.weights())``; the unweighted terms are in
    ``info["reward_terms"]`` (Python floats), all from the ego vehicle's state after the step:

    - ``progress`` = clip(ds / (10 m/s x 0.2 s), 0, 1) while on the track, else 0, where ds is
      the distance driven along the lane during the step; [0, 1]. Base, weight 1. Driving
      against the track or in circles earns nothing (highway-env #364, #653).
    - ``collision`` = -1 on the step the ego crashes (the episode ends), else 0. Base, weight 1.
    - ``offroad`` = -1 on the step the ego leaves the track (the episode ends), else 0. Base,
      weight 1.
    - ``lane_centering`` = 1 / (1 + 4 y^2) - 1 of the lateral offset y (m) from the centre of the
      ego's lane: highway-env's ``lane_centering_reward`` minus 1; (-1, 0]. Constraint, weight 1.
    - ``lane_change`` = -1 on a step whose lane id differs from the previous step's, else 0.
      Constraint, weight 1.
    - ``action`` = -||a||_1 / d of the clipped action; [-1, 0]. Constraint, weight 1.
    - ``jerk`` = -||a_t - a_{t-1}||_1 / (2 d) of the clipped actions, a_{-1} = 0 after every
      reset; [-1, 0]. Constraint, weight 1.

    ``lane_centering`` is a constraint, not the task: highway-env's racetrack rewards it as the
    task, but ``progress`` already pays for following the track, and keeping to a lane's centre
    is how to drive it, one that conflicts with the task where the slower car ahead must be
    overtaken (its lane left). No term pays for surviving (the constraint terms are <= 0).
    ``env.unwrapped.reward_spec`` holds the grouping (``family="highway"``); results are
    reported at ``w_c = 1`` (``report_w_c``).

    ## Starting State
    highway-env's: the ego at 10 m/s at a random point 20-50 m along the first straight, in a
    random lane; one IDM car (6-9 m/s) somewhere on the next bend, in the same lane; all from
    the simulation's ``np_random``, which ``env.unwrapped.np_random`` is. The same seed and
    actions give the same observations and terms bit for bit.

    ## Episode End
    - Termination: a collision (``info["outcome"] == "collision"``) or leaving the track
      (``"offroad"``).
    - Truncation: after ``time_limit`` = 1500 steps (300 s, highway-env's duration), outcome
      ``"timeout"`` and ``info["is_success"] = True`` (survived). The env counts the steps
      itself, so the last step reports the outcome; ``gym.make(ID, time_limit=N)`` adds a
      ``TimeLimit`` of ``N`` that coincides, and a ``max_episode_steps`` other than
      ``time_limit`` raises ``ValueError``. Otherwise ``info["outcome"]`` is ``None``.

    ## Arguments
    | parameter       | type         | default | description                                  |
    |-----------------|--------------|---------|----------------------------------------------|
    | ``w_c``         | float        | 1.0     | constraint weight of the returned reward     |
    | ``config``      | dict or None | None    | highway-env settings, applied before the first reset |
    | ``time_limit``  | int          | 1500    | steps before truncation ("timeout")          |
    | ``render_mode`` | str or None  | None    | "rgb_array": highway-env's frames            |

    ``config`` is merged into highway-env's config (``action`` and ``observation`` key by key)
    and takes effect at once: there is no ``configure()``, and ``reset(options=...)`` raises
    ``ValueError``. Keys of highway-env's reward (``lane_centering_cost``, ``action_reward``,
    ...), ``duration``, ``controlled_vehicles``, ``terminate_off_road``, unknown keys and an
    action type other than ``ContinuousAction`` raise ``ValueError``; so does a negative or
    non-finite ``w_c``. Unknown keyword arguments raise ``TypeError``.

    ## Version History
    - v0: initial version (highway-env 1.12, ``racetrack-v1``).
    """

    SIM = RacetrackSim
    CONFIG = {"terminate_off_road": True, "policy_frequency": POLICY_FREQUENCY}
    V_REF = V_REF
    TIME_LIMIT = 300 * POLICY_FREQUENCY

    def make_spec(self, w_c: float) -> RewardSpec:
        return rewards.racetrack_spec(w_c)

    def lane_terms(self, vehicle: Vehicle, lateral: float) -> dict[str, float]:
        return {"lane_centering": float(rewards.lane_centering_reward(lateral))}
