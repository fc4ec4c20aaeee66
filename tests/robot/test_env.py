"""MobileRobot-v0: the Gymnasium contract, episode ends, rewards, determinism, vector envs."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rc_envs  # noqa: F401  (registers the IDs)
from rc_envs.robot import maps
from rc_envs.robot.env import MobileRobotEnv
from rc_envs.spec import RewardSpec
from tests.env_contract import (
    assert_bad_actions_and_weights_fail_loudly,
    assert_out_of_range_actions_are_clipped,
    assert_same_trajectory,
    trajectory,
)

ID = "rc_envs/MobileRobot-v0"
SIZE = 12.0
T = 0.2  # wall thickness
WALLS = np.array(maps.outer_walls(SIZE, T))  # an empty 12 m room


def room(start, goal, yaw=0.0, **kw) -> maps.Layout:
    return maps.custom_layout(WALLS, start, goal, size=SIZE, start_yaw=yaw, **kw)


def make(**kw) -> gym.Env:
    return gym.make(ID, map_size=SIZE, **kw)


def run(env, action, limit):
    """Repeat ``action`` until the episode ends; ``(steps, terminated, truncated, last info)``."""
    steps = 0
    while steps < limit:
        _, _, term, trunc, info = env.step(action)
        steps += 1
        if term or trunc:
            break
    return steps, term, trunc, info


def test_check_env_without_warnings():
    env = gym.make(ID).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    messages = [str(w.message) for w in caught]
    assert not messages, messages


def test_contract_shapes_metadata_and_spec():
    env = gym.make(ID, w_c=0.1, base_terms="gp", render_mode="rgb_array")
    u = env.unwrapped
    assert u.reward_spec.family == "robot"
    assert u.metadata["reward_family"] == "robot"  # deprecated, kept for one release
    assert u.metadata["render_modes"] == ["rgb_array"] and u.metadata["render_fps"] == 10
    assert isinstance(u.reward_spec, RewardSpec)
    assert u.reward_spec.terms == ("goal", "progress", "velocity", "action", "path")
    assert u.reward_spec.w_c == 0.1 and u.reward_spec.report_w_c == 0.1
    assert env.spec.max_episode_steps == 300 and u.time_limit == 300
    obs, info = env.reset(seed=3)
    assert obs.shape == (178,) and obs.dtype == np.float32
    assert env.observation_space.shape == (178,)
    assert info["map_kind"] in maps.KINDS
    obs, r, term, trunc, info = env.step(env.action_space.sample())
    assert set(info["reward_terms"]) == set(u.reward_spec.terms)
    assert all(type(v) is float for v in info["reward_terms"].values())
    assert info["outcome"] in {"goal", "collision", "timeout", None}
    assert isinstance(info["is_success"], bool) and isinstance(r, float)


def test_observation_size_follows_config():
    env = make(n_beams=32, n_waypoints=10)
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape == (2 * 32 + 4 + 2 * 10 + 2,)


def test_observations_stay_in_bounds():
    env = gym.make(ID)
    space = env.observation_space
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        assert space.contains(obs)
        for _ in range(60):
            obs, *_, term, trunc, _ = env.step(env.action_space.sample())
            assert space.contains(obs), obs[~((obs >= space.low) & (obs <= space.high))]
            if term or trunc:
                break


def test_driving_into_a_wall_is_a_collision():
    env = make()
    env.reset(seed=0, options={"layout": room([3.0, 6.0], [3.0, 10.0], yaw=0.0)})
    steps, term, trunc, info = run(env, [1.0, 0.0], 200)
    assert info["outcome"] == "collision" and not info["is_success"] and term and not trunc
    assert info["reward_terms"]["goal"] == 0.0  # no collision penalty
    x = env.unwrapped.pose[0]
    assert SIZE - T - 0.25 - 0.2 < x < SIZE - T  # stopped at the east wall
    assert steps < 100


def test_reaching_the_goal():
    env = make()
    env.reset(seed=0, options={"layout": room([3.0, 6.0], [8.0, 6.0], yaw=0.0)})
    _, term, _, info = run(env, [1.0, 0.0], 100)
    assert term and info["outcome"] == "goal" and info["is_success"] is True
    assert info["reward_terms"]["goal"] == 100.0
    assert math.dist(env.unwrapped.pose[:2], [8.0, 6.0]) <= 0.5


def test_full_speed_along_the_path_gives_progress_one():
    env = make()
    env.reset(seed=0, options={"layout": room([2.0, 6.0], [11.0, 6.0], yaw=0.0)})
    for _ in range(10):  # 0 -> v_max = 1.5 m/s at 1.5 m/s^2
        env.step([1.0, 0.0])
    assert env.unwrapped.speed[0] == pytest.approx(1.5)
    _, _, _, _, info = env.step([0.0, 0.0])
    t = info["reward_terms"]
    assert t["progress"] == pytest.approx(1.0, abs=1e-9)
    assert t["velocity"] == pytest.approx(-1.0)
    assert t["action"] == 1.0
    assert t["path"] == pytest.approx(1.0, abs=1e-6)


def test_waypoints_and_goal_in_the_robot_frame():
    env = make()
    obs, _ = env.reset(seed=0, options={"layout": room([2.0, 6.0], [11.0, 6.0], yaw=0.0)})
    wp = obs[132:176].reshape(22, 2) * SIZE
    # 0.5 m apart from the vertex after the projection; the goal 9 m ahead repeats past the end.
    np.testing.assert_allclose(wp[:, 0], np.minimum(0.25 + 0.5 * np.arange(22), 9.0), atol=1e-5)
    np.testing.assert_allclose(wp[:, 1], 0.0, atol=1e-5)
    np.testing.assert_allclose(obs[176:178] * SIZE, [9.0, 0.0], atol=1e-5)
    np.testing.assert_allclose(obs[128:130], [(2.0 - 6.0) / 6.0, 0.0], atol=1e-6)
    # Turned by +90 degrees, the path lies to the robot's right (negative y).
    obs, _ = env.reset(seed=0, options={"layout": room([2.0, 6.0], [11.0, 6.0], yaw=np.pi / 2)})
    np.testing.assert_allclose(obs[176:178] * SIZE, [0.0, -9.0], atol=1e-5)


def test_moving_obstacles_move_and_can_collide():
    mover = np.array([[6.0, 3.0, 6.0, 9.0, 0.4, 0.8, 0.0]])  # patrols through the robot's spot
    env = make()
    env.reset(seed=0, options={"layout": room([6.0, 6.5], [10.0, 10.0], movers=mover)})
    world = env.unwrapped.world
    mocap = world.mover_mocap_ids[0]
    seen = [world.data.mocap_pos[mocap, :2].copy()]
    for _ in range(60):
        _, _, term, _, info = env.step([0.0, 0.0])
        seen.append(world.data.mocap_pos[mocap, :2].copy())
        if term:
            break
    assert info["outcome"] == "collision"
    ys = np.array(seen)[:, 1]
    np.testing.assert_allclose(np.diff(ys), 0.08)  # 0.8 m/s for 0.1 s, towards B
    assert ys[-1] > 6.5 - 0.25 - 0.4 - 0.08


def test_timeout_truncates_with_outcome():
    env = make(time_limit=25)
    assert env.spec.max_episode_steps == 25 and env.unwrapped.time_limit == 25
    env.reset(seed=0, options={"layout": room([3.0, 6.0], [9.0, 6.0])})
    for i in range(25):
        _, _, term, trunc, info = env.step([0.0, 0.0])
        assert not term
        assert trunc == (i == 24)
        assert info["outcome"] == ("timeout" if i == 24 else None)


def test_default_time_limit_is_300_steps():
    env = make()
    assert env.spec.max_episode_steps == 300
    env.reset(seed=0, options={"layout": room([3.0, 6.0], [9.0, 6.0])})
    steps, term, trunc, info = run(env, [0.0, 0.0], 400)
    assert steps == 300 and trunc and not term and info["outcome"] == "timeout"


def test_time_limit_is_the_one_episode_limit():
    assert gym.spec(ID).max_episode_steps is None  # the limit is the env's kwarg
    # max_episode_steps may only repeat time_limit; -1 (no TimeLimit) keeps the env's own.
    assert make(time_limit=40, max_episode_steps=40).spec.max_episode_steps == 40
    assert make(time_limit=40, max_episode_steps=-1).spec.max_episode_steps == 40
    assert gym.make(make(time_limit=40).spec).spec.max_episode_steps == 40  # re-made from its spec
    for kwargs in ({"max_episode_steps": 100}, {"time_limit": 40, "max_episode_steps": 300}):
        with pytest.raises(ValueError, match="time_limit"):
            make(**kwargs)
    envs = gym.make_vec(ID, num_envs=2, time_limit=30)
    assert envs.get_attr("spec")[0].max_episode_steps == 30
    envs.close()


def test_same_seed_same_actions_same_trajectory():
    a = trajectory(gym.make(ID), 11, n=120, actions_seed=0)
    assert_same_trajectory(a, trajectory(gym.make(ID), 11, n=120, actions_seed=0))
    c = trajectory(gym.make(ID), 12, n=120, actions_seed=0)
    assert not np.array_equal(a[0], c[0])


@pytest.mark.parametrize("base_terms", ["gp", "gpv", "gpa", "gpx", "full"])
def test_reward_is_exactly_terms_at_weights(base_terms):
    env = gym.make(ID, w_c=0.37, base_terms=base_terms)
    spec = env.unwrapped.reward_spec
    assert spec.base == {"goal": 1.0, "progress": 0.25}
    rng = np.random.default_rng(1)
    env.reset(seed=5)
    for _ in range(400):
        _, r, term, trunc, info = env.step(rng.uniform(-1.2, 1.2, 2))
        assert r == spec.term_vector(info["reward_terms"]) @ spec.weights(0.37)
        if term or trunc:
            env.reset()
    # A base-reward subset changes r_b only: the reward is the same as with the default subset.
    a, b = gym.make(ID, w_c=0.37, base_terms=base_terms), gym.make(ID, w_c=0.37)
    a.reset(seed=5)
    b.reset(seed=5)
    for _ in range(50):
        act = rng.uniform(-1, 1, 2)
        ra, rb = a.step(act)[1], b.step(act)[1]
        assert ra == rb


def test_bad_input_fails_loudly():
    assert_bad_actions_and_weights_fail_loudly(ID)
    with pytest.raises(ValueError, match="gpz"):
        gym.make(ID, base_terms="gpz")
    with pytest.raises(ValueError, match="w_c"):
        gym.make(ID, w_c=-1.0)
    with pytest.raises(TypeError):
        gym.make(ID, colour="red")
    with pytest.raises(RuntimeError, match="reset"):
        MobileRobotEnv().step(np.zeros(2))
    with pytest.raises(ValueError, match="min_goal_distance"):
        gym.make(ID, min_goal_distance=100.0)
    with pytest.raises(ValueError, match="n_static"):
        gym.make(ID, n_static=1000)
    with pytest.raises(ValueError, match="waypoint_spacing"):
        gym.make(ID, waypoint_spacing=0.3)
    blocked = room([3.0, 6.0], [9.0, 6.0], boxes=np.array([[3.2, 6.0, 0.3, 0.3]]))
    with pytest.raises(ValueError, match="touches"):
        make().reset(seed=0, options={"layout": blocked})
    with pytest.raises(ValueError, match="size"):
        gym.make(ID).reset(seed=0, options={"layout": blocked})  # a 12 m layout, a 16 m model
    with pytest.raises(ValueError, match="unknown map kind"):
        gym.make(ID).reset(seed=0, options={"kind": "maze"})


def test_out_of_range_actions_are_clipped():
    assert_out_of_range_actions_are_clipped(ID, outside=[5.0, -3.0], inside=[1.0, -1.0])


def test_sync_vector_env_carries_term_arrays():
    envs = gym.make_vec(ID, num_envs=2, vectorization_mode="sync")
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (2, 178)
    obs, r, term, trunc, info = envs.step(np.zeros((2, 2), dtype=np.float32))
    assert r.shape == (2,)
    for name in ("goal", "progress", "velocity", "action", "path"):
        values = info["reward_terms"][name]
        assert values.shape == (2,) and values.dtype == np.float64
    spec = envs.get_attr("reward_spec")[0]
    np.testing.assert_array_equal(r, spec.term_matrix(info["reward_terms"]) @ spec.weights())
    assert info["outcome"].shape == (2,) and info["is_success"].dtype == bool
    envs.close()


def test_render_returns_rgb_frames():
    env = gym.make(ID, render_mode="rgb_array", width=96, height=80)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (80, 96, 3) and frame.dtype == np.uint8
    assert frame.std() > 0  # not a blank image
    env.step([1.0, 0.0])
    assert env.render().shape == (80, 96, 3)
    env.close()


def test_registration_is_idempotent():
    from rc_envs.robot import ENV_ID, register_robot_envs

    before = gym.spec(ENV_ID)
    register_robot_envs()
    register_robot_envs()
    assert gym.spec(ENV_ID) is before


def test_check_env_with_rendering():
    env = gym.make(ID, render_mode="rgb_array", width=64, height=64).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    assert not [str(w.message) for w in caught]
    env.close()
