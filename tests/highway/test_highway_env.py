"""highway-v0 and racetrack-v0: the Gymnasium contract, terms and rewards, determinism, episode
ends, config, bad input."""

import os
import random
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rc_envs  # noqa: F401  (registers the IDs)
from rc_envs.highway import HIGHWAY_IDS, register_highway_envs
from rc_envs.spec import RewardSpec
from tests.env_contract import (
    assert_bad_actions_and_weights_fail_loudly,
    assert_out_of_range_actions_are_clipped,
    assert_same_trajectory,
    trajectory,
)

pytest.importorskip("highway_env")
from rc_envs.highway.highway import HighwayEnv  # noqa: E402  (needs highway-env)

HIGHWAY, RACETRACK = "rc_envs/highway-v0", "rc_envs/racetrack-v0"
IDS = (HIGHWAY, RACETRACK)
LANE_TERM = {HIGHWAY: "right_lane", RACETRACK: "lane_centering"}
SHAPES = {HIGHWAY: ((25,), (2,), 150), RACETRACK: ((288,), (1,), 1500)}


def terms_of(env_id):
    return ("progress", "collision", "offroad", LANE_TERM[env_id], "lane_change", "action", "jerk")


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_without_warnings(env_id):
    env = gym.make(env_id, render_mode="rgb_array").unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    assert not [str(w.message) for w in caught]
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_stable_baselines3_accepts_it(env_id):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(gym.make(env_id).unwrapped, warn=True)
    assert not [str(w.message) for w in caught]


@pytest.mark.parametrize("env_id", IDS)
def test_contract_shapes_metadata_and_spec(env_id):
    obs_shape, act_shape, limit = SHAPES[env_id]
    env = gym.make(env_id, w_c=0.5)
    u = env.unwrapped
    assert u.metadata["render_modes"] == ["rgb_array"] and u.metadata["render_fps"] == 5
    assert isinstance(u.reward_spec, RewardSpec) and u.reward_spec.terms == terms_of(env_id)
    assert u.reward_spec.w_c == 0.5 and u.reward_spec.report_w_c == 1.0
    assert u.reward_spec.family == "highway"
    assert env.spec.max_episode_steps == limit == u.time_limit
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, act_shape, np.float32)
    assert env.observation_space.shape == obs_shape
    assert env.observation_space.dtype == np.float32 and env.observation_space.is_bounded()
    obs, info = env.reset(seed=3)
    assert obs.shape == obs_shape and obs.dtype == np.float32 and info == {}
    obs, r, term, trunc, info = env.step(np.zeros(act_shape))
    assert tuple(info["reward_terms"]) == terms_of(env_id)
    assert all(type(v) is float for v in info["reward_terms"].values())
    assert info["outcome"] in {"collision", "offroad", "timeout", None}
    assert type(info["is_success"]) is bool and type(r) is float
    assert type(term) is bool and type(trunc) is bool


def test_highway_observation_layout():
    env = gym.make(HIGHWAY)
    obs, _ = env.reset(seed=0)
    rows = obs.reshape(5, 5)  # vehicles x (presence, x, y, vx, vy)
    ego = env.unwrapped.sim.vehicle
    assert rows[0, 0] == 1.0
    np.testing.assert_allclose(rows[0, 2:], [ego.position[1] / 12, ego.speed / 80, 0.0], atol=1e-6)
    assert env.observation_space.contains(obs)
    present = rows[:, 0] == 1.0
    assert present.sum() >= 2 and (rows[~present] == 0).all()


def test_racetrack_observation_layout():
    env = gym.make(RACETRACK)
    obs, _ = env.reset(seed=0)
    presence, on_road = obs.reshape(2, 12, 12)
    assert presence[6, 6] == 1.0 and on_road[6, 6] == 1.0  # the ego, on the track
    assert set(np.unique(obs)) <= {0.0, 1.0} and 0 < on_road.sum() < 144
    assert env.observation_space.contains(obs)


def test_road_grid_sets_the_cells_highway_envs_occupancy_grid_sets():
    """The faster on_road layer against highway-env's own, at 3000 ego poses over the whole
    track: on its lanes (any lateral offset up to 8 m, any heading) and anywhere around it."""
    from rc_envs.highway.observation import RoadGridObservation
    from rc_envs.highway.sim import OccupancyGridObservation

    env = gym.make(RACETRACK)
    env.reset(seed=0)
    sim = env.unwrapped.sim
    grid = sim.observation_type
    assert type(grid) is RoadGridObservation
    lanes = [
        lane for ends in sim.road.network.graph.values() for ls in ends.values() for lane in ls
    ]
    corners = np.array([lane.position(s, 0) for lane in lanes for s in (0, lane.length)])
    low, high = corners.min(axis=0) - 30, corners.max(axis=0) + 30
    rng = np.random.default_rng(0)
    for k in range(3000):
        if k % 2:
            lane = lanes[rng.integers(len(lanes))]
            pose = lane.position(rng.uniform(0, lane.length), rng.uniform(-8, 8))
        else:
            pose = rng.uniform(low, high)
        sim.vehicle.position, sim.vehicle.heading = pose, rng.uniform(-np.pi, np.pi)
        grid.grid.fill(0)
        grid.fill_road_layer_by_lanes(1)
        ours = grid.grid[1].copy()
        grid.grid.fill(0)
        OccupancyGridObservation.fill_road_layer_by_lanes(grid, 1)
        np.testing.assert_array_equal(ours, grid.grid[1], err_msg=f"pose {k}: {pose}")
    env.close()


def test_racetrack_observations_are_highway_envs():
    """A whole rollout gives highway-env's racetrack-v1 observations bit for bit."""
    from rc_envs.highway.observation import RoadGridObservation
    from rc_envs.highway.racetrack import RacetrackEnv
    from rc_envs.highway.sim import ConnectedLaneRacetrackEnv, OccupancyGridObservation

    ours = gym.make(RACETRACK)
    theirs = gym.make(RACETRACK)
    sim = theirs.unwrapped.sim
    plain = ConnectedLaneRacetrackEnv(config=sim.config)  # highway-env's own observation
    theirs.unwrapped.sim = plain
    assert isinstance(ours.unwrapped, RacetrackEnv)
    assert isinstance(ours.unwrapped.sim, ConnectedLaneRacetrackEnv)
    assert type(ours.unwrapped.sim.observation_type) is RoadGridObservation
    assert type(plain.observation_type) is OccupancyGridObservation
    for a, b in zip(rollout(ours, 400, seed=4), rollout(theirs, 400, seed=4), strict=True):
        np.testing.assert_array_equal(a[1], b[1])
        assert a[2:6] == b[2:6]


def rollout(env, n_steps, seed=0, scale=0.3):
    """``(action, obs, r, terminated, truncated, info, lanes)`` of random steps, resetting on ends.

    ``lanes`` is the ego's lane id before and after the step.
    """
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    out = []
    for _ in range(n_steps):
        a = rng.uniform(-scale, scale, env.action_space.shape)
        before = env.unwrapped.sim.vehicle.lane_index[2]
        obs, r, term, trunc, info = env.step(a)
        out.append(
            (a, obs, r, term, trunc, info, (before, env.unwrapped.sim.vehicle.lane_index[2]))
        )
        if term or trunc:
            env.reset()
    return out


@pytest.mark.parametrize("env_id", IDS)
def test_terms_stay_in_their_ranges_and_add_up_exactly(env_id):
    env = gym.make(env_id, w_c=0.37)
    spec, space = env.unwrapped.reward_spec, env.observation_space
    d = env.action_space.shape[0]
    prev, seen = np.zeros(d), set()
    for a, obs, r, term, trunc, info, (before, after) in rollout(env, 120, scale=1.3):
        t = info["reward_terms"]
        assert r == spec.term_vector(t) @ spec.weights(0.37)
        assert 0.0 <= t["progress"] <= 1.0
        for name in terms_of(env_id)[1:]:
            assert -1.0 <= t[name] <= 0.0
        clipped = np.clip(a, -1.0, 1.0)
        assert t["action"] == -np.abs(clipped).sum() / d
        assert t["jerk"] == -np.abs(clipped - prev).sum() / (2 * d)
        assert t["lane_change"] == (-1.0 if before != after else 0.0)
        assert term == (t["collision"] == -1.0 or t["offroad"] == -1.0)
        if t["offroad"] == -1.0:
            assert t["progress"] == 0.0
        seen.add(info["outcome"])
        assert space.contains(obs)
        prev = np.zeros(d) if term or trunc else clipped
    assert "offroad" in seen and None in seen


@pytest.mark.parametrize("env_id", IDS)
def test_lane_terms_match_highway_env(env_id):
    env = gym.make(env_id)
    sim = env.unwrapped.sim
    rng = np.random.default_rng(1)
    env.reset(seed=1)
    for _ in range(30):
        a = rng.uniform(-0.3, 0.3, env.action_space.shape)
        *_, term, trunc, info = env.step(a)
        theirs = sim._rewards(a)  # highway-env's own terms of the same state
        t = info["reward_terms"]
        if env_id == HIGHWAY:
            assert t["right_lane"] == theirs["right_lane_reward"] - 1.0
        else:
            assert t["lane_centering"] == theirs["lane_centering_reward"] - 1.0
        assert t["collision"] == -float(theirs["collision_reward"])
        assert t["offroad"] == float(theirs["on_road_reward"]) - 1.0
        if term or trunc:
            env.reset()


def test_progress_pays_nothing_for_standing_still_or_reversing():
    env = gym.make(HIGHWAY)
    env.reset(seed=0)
    ego = env.unwrapped.sim.vehicle
    speeds, progress = [], []
    for _ in range(30):  # full braking: 25 m/s to 0 in 5 s, then reversing
        _, _, term, _, info = env.step([-1.0, 0.0])
        assert not term
        speeds.append(ego.speed)
        progress.append(info["reward_terms"]["progress"])
    assert progress[0] == pytest.approx(5 / 6)  # 25 m/s for 0.2 s: 5 m of the 6 that pay 1
    # Speed changes after the move within a step: a step that starts at rest earns nothing.
    assert all(p == 0.0 for s, p in zip(speeds[:-1], progress[1:], strict=True) if s <= 0.0)
    assert min(speeds) < 0.0


@pytest.mark.parametrize("env_id", IDS)
def test_stateful_terms_start_afresh_each_episode(env_id):
    env = gym.make(env_id)
    u, d = env.unwrapped, env.action_space.shape[0]
    starts = []
    for seed in (1, 2):
        env.reset(seed=seed)
        starts.append(u.sim.vehicle.lane_index[2])
    assert starts[0] != starts[1]  # so a stale previous lane would count a lane change
    env.reset(seed=1)
    env.step(np.full(d, 0.8))
    env.reset(seed=2)
    _, _, _, _, info = env.step(np.full(d, 0.2))
    assert u.sim.vehicle.lane_index[2] == starts[1]
    assert info["reward_terms"]["lane_change"] == 0.0
    assert info["reward_terms"]["jerk"] == pytest.approx(-0.1, abs=1e-15)  # a_{-1} = 0


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_actions_same_trajectory(env_id):
    used = gym.make(env_id)
    trajectory(used, 5, n=10, scale=0.3)  # an instance that ran another episode first
    first = trajectory(gym.make(env_id), 11, n=40, scale=0.3)
    assert_same_trajectory(first, trajectory(gym.make(env_id), 11, n=40, scale=0.3))
    assert_same_trajectory(first, trajectory(used, 11, n=40, scale=0.3))
    assert not np.array_equal(trajectory(used, 12, n=0, scale=0.3)[0], first[0])


def test_no_global_random_state_is_used():
    # The legacy global generators, which highway-env must not draw from (highway-env #329).
    np.random.seed(0)  # noqa: NPY002
    random.seed(0)
    np_state, py_state = np.random.get_state(), random.getstate()  # noqa: NPY002
    env = gym.make(HIGHWAY)
    trajectory(env, 3, n=20, scale=0.3)
    after = np.random.get_state()  # noqa: NPY002
    assert all(np.array_equal(x, y) for x, y in zip(np_state, after, strict=True))
    assert random.getstate() == py_state


DIGEST = """
import hashlib, gymnasium as gym, numpy as np, rc_envs
env = gym.make("rc_envs/highway-v0")
obs, _ = env.reset(seed=4)
h = hashlib.sha256(obs.tobytes())
for a in np.random.default_rng(1).uniform(-0.2, 0.2, (40, 2)):
    obs, r, term, trunc, _ = env.step(a)
    h.update(obs.tobytes() + np.float64(r).tobytes())
    if term or trunc:
        h.update(env.reset()[0].tobytes())
print(h.hexdigest())
"""


def test_another_process_reproduces_it():
    runs = [
        subprocess.run(
            [sys.executable, "-c", DIGEST],
            capture_output=True,
            text=True,
            env={**os.environ, "PYTHONHASHSEED": seed},
            check=True,
        ).stdout
        for seed in ("1", "2")
    ]
    assert runs[0] == runs[1] and len(runs[0].strip()) == 64


def test_driving_into_a_stopped_car_is_a_collision():
    env = gym.make(HIGHWAY, w_c=0.5)
    env.reset(seed=0)
    sim = env.unwrapped.sim
    ego, other = sim.vehicle, sim.road.vehicles[1]
    other.position = ego.position + np.array([20.0, 0.0])  # 20 m ahead, in the ego's lane
    other.heading, other.speed, other.target_speed = 0.0, 0.0, 0.0
    term, steps = False, 0
    while not term and steps < 10:
        _, r, term, trunc, info = env.step([1.0, 0.0])
        steps += 1
    assert info["outcome"] == "collision" and info["is_success"] is False and not trunc
    t = info["reward_terms"]
    assert t["collision"] == -1.0 and t["offroad"] == 0.0
    spec = env.unwrapped.reward_spec
    assert r == spec.term_vector(t) @ spec.weights()
    assert steps <= 4  # 20 m at >= 25 m/s


@pytest.mark.parametrize("env_id", IDS)
def test_steering_off_the_road_is_offroad(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    d = env.action_space.shape[0]
    steer = np.zeros(d)
    steer[-1] = -1.0 if env_id == HIGHWAY else 1.0  # towards the nearer edge
    term, steps = False, 0
    while not term and steps < 20:
        _, _, term, trunc, info = env.step(steer)
        steps += 1
    assert info["outcome"] == "offroad" and info["is_success"] is False and not trunc
    assert not env.unwrapped.sim.vehicle.on_road
    t = info["reward_terms"]
    assert t["offroad"] == -1.0 and t["progress"] == 0.0 and t["collision"] == 0.0
    assert steps < 20


@pytest.mark.parametrize("env_id", IDS)
def test_timeout_truncates_with_success(env_id):
    env = gym.make(env_id, time_limit=8)
    assert env.spec.max_episode_steps == 8 and env.unwrapped.time_limit == 8
    env.reset(seed=0)
    for i in range(8):
        _, _, term, trunc, info = env.step(np.zeros(env.action_space.shape))
        assert not term and trunc == (i == 7)
        assert info["outcome"] == ("timeout" if i == 7 else None)
        assert info["is_success"] is (i == 7)


def test_time_limit_is_the_one_episode_limit():
    assert gym.spec(HIGHWAY).max_episode_steps is None  # the limit is the env's kwarg
    assert gym.make(HIGHWAY, time_limit=40, max_episode_steps=40).spec.max_episode_steps == 40
    assert gym.make(HIGHWAY, time_limit=40, max_episode_steps=-1).spec.max_episode_steps == 40
    assert gym.make(HIGHWAY, time_limit=40).unwrapped.sim.config["duration"] == 8.0
    for kwargs in ({"max_episode_steps": 100}, {"time_limit": 40, "max_episode_steps": 150}):
        with pytest.raises(ValueError, match="time_limit"):
            gym.make(HIGHWAY, **kwargs)


def test_config_takes_effect_at_construction():
    config = {"lanes_count": 4, "vehicles_count": 5, "observation": {"vehicles_count": 3}}
    env = gym.make(HIGHWAY, config=config)
    sim = env.unwrapped.sim
    assert env.observation_space.shape == (15,)  # 3 vehicles x 5 features, before any reset
    assert len(sim.road.network.all_side_lanes(sim.vehicle.lane_index)) == 4
    assert sim.config["observation"] == {"type": "Kinematics", "vehicles_count": 3}
    obs, _ = env.reset(seed=0)
    assert obs.shape == (15,) and len(sim.road.vehicles) == 6
    assert sim.config["action"]["type"] == "ContinuousAction" and sim.config["offroad_terminal"]
    throttle = gym.make(RACETRACK, config={"action": {"longitudinal": True}})
    assert throttle.action_space.shape == (2,)
    assert throttle.unwrapped.sim.config["action"]["lateral"] is True  # merged key by key


def test_out_of_range_actions_are_clipped():
    assert_out_of_range_actions_are_clipped(HIGHWAY, [5.0, -0.01], [1.0, -0.01], steps=3)


def test_bad_input_fails_loudly():
    assert_bad_actions_and_weights_fail_loudly(HIGHWAY)
    env = gym.make(HIGHWAY)
    env.reset(seed=0)
    with pytest.raises(TypeError):
        gym.make(HIGHWAY, colour="red")
    for config, match in (
        ({"lane_change_reward": -1.0}, "scalar reward"),
        ({"reward_speed_range": [10, 20]}, "scalar reward"),
        ({"lanes_cnt": 4}, "lanes_cnt"),
        ({"duration": 10}, "time_limit"),
        ({"offroad_terminal": False}, "offroad_terminal"),
        ({"controlled_vehicles": 2}, "controlled_vehicles"),
        ({"action": {"type": "DiscreteMetaAction"}}, "ContinuousAction"),
        ({"observation": "Kinematics"}, "mapping"),
        (["lanes_count"], "mapping"),
    ):
        with pytest.raises(ValueError, match=match):
            gym.make(HIGHWAY, config=config)
    with pytest.raises(ValueError, match="lane_centering_cost"):
        gym.make(RACETRACK, config={"lane_centering_cost": 1.0})
    with pytest.raises(ValueError, match="time_limit"):
        gym.make(HIGHWAY, time_limit=0)
    with pytest.raises(ValueError, match="render_mode"):
        HighwayEnv(render_mode="human")
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"config": {"lanes_count": 2}})  # highway-env's deferred config
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.unwrapped.render() is None


def test_sync_vector_env_carries_term_arrays():
    envs = gym.make_vec(HIGHWAY, num_envs=2, vectorization_mode="sync")
    envs.reset(seed=0)
    obs, r, term, trunc, info = envs.step(np.zeros((2, 2), dtype=np.float32))
    assert obs.shape == (2, 25) and r.shape == (2,)
    for name in terms_of(HIGHWAY):
        assert info["reward_terms"][name].dtype == np.float64
    spec = envs.get_attr("reward_spec")[0]
    np.testing.assert_array_equal(r, spec.term_matrix(info["reward_terms"]) @ spec.weights())
    envs.close()


def test_registration_is_idempotent():
    before = {env_id: gym.spec(env_id) for env_id in HIGHWAY_IDS}
    register_highway_envs()
    register_highway_envs()
    assert all(gym.spec(env_id) is spec for env_id, spec in before.items())
