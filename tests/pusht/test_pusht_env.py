"""PushT-v0: the Gymnasium contract, terms and rewards, determinism, episode ends, bad input."""

import contextlib
import io
import math
import os
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rc_envs  # noqa: F401  (registers the IDs)
from rc_envs.pusht import ENV_ID, geometry, register_pusht_envs
from rc_envs.pusht.env import TARGET_POSE, V_MAX, PushTEnv
from rc_envs.spec import RewardSpec
from tests.env_contract import (
    assert_bad_actions_and_weights_fail_loudly,
    assert_out_of_range_actions_are_clipped,
    assert_same_trajectory,
    trajectory,
)

ID = "rc_envs/PushT-v0"
TERMS = ("task", "success", "action", "smoothness")
# The block 6 units from the target along its own +y axis (stem side), world (-sin, cos).
C, S = math.cos(TARGET_POSE[2]), math.sin(TARGET_POSE[2])
NEAR = (TARGET_POSE[0] - 6.0 * S, TARGET_POSE[1] + 6.0 * C, TARGET_POSE[2])


def test_check_env_without_warnings():
    env = gym.make(ID, render_mode="rgb_array", width=64, height=64).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    assert not [str(w.message) for w in caught]
    env.close()


def test_stable_baselines3_accepts_it():
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(gym.make(ID).unwrapped, warn=True)
    assert not [str(w.message) for w in caught]


def test_contract_shapes_metadata_and_spec():
    env = gym.make(ID, w_c=0.5)
    u = env.unwrapped
    assert u.metadata["render_modes"] == ["rgb_array"] and u.metadata["render_fps"] == 10
    assert isinstance(u.reward_spec, RewardSpec)
    assert u.reward_spec.terms == TERMS
    assert u.reward_spec.w_c == 0.5 and u.reward_spec.report_w_c == 1.0
    assert u.reward_spec.family == "pusht"
    assert env.spec.max_episode_steps == 300 and u.time_limit == 300
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    obs, info = env.reset(seed=3)
    assert obs.shape == (12,) and obs.dtype == np.float32 and info == {}
    obs, r, term, trunc, info = env.step(env.action_space.sample())
    assert tuple(info["reward_terms"]) == TERMS
    assert all(type(v) is float for v in info["reward_terms"].values())
    assert info["outcome"] in {"goal", "timeout", None}
    assert type(info["is_success"]) is bool and type(r) is float


def test_observation_layout():
    env = gym.make(ID)
    start, _ = env.reset(seed=0, options={"block": (300.0, 150.0, 0.5), "pusher": (100.0, 400.0)})
    expected = [
        (100 - 256) / 256, (400 - 256) / 256, 0.0, 0.0,
        (300 - 256) / 256, (150 - 256) / 256, math.cos(0.5), math.sin(0.5),
        0.0, 0.0, math.cos(math.pi / 4), math.sin(math.pi / 4),
    ]  # fmt: skip
    np.testing.assert_allclose(start, expected, atol=1e-7)
    # In free space the pusher moves at the commanded velocity; positions integrate the previous
    # substep's velocity, so the first step covers 9 of its 10 substeps.
    first, *_ = env.step([1.0, -0.5])
    obs, *_ = env.step([1.0, -0.5])
    np.testing.assert_allclose(obs[2:4], [1.0, -0.5], atol=1e-6)
    step = (obs[:2].astype(np.float64) - first[:2]) * 256
    np.testing.assert_allclose(step, [0.1 * V_MAX, -0.05 * V_MAX], atol=1e-3)
    np.testing.assert_array_equal(obs[4:], start[4:])  # the block was not touched


def test_starts_are_random_valid_and_inside_bounds():
    env = gym.make(ID)
    space, starts = env.observation_space, set()
    for seed in range(40):
        obs, _ = env.reset(seed=seed)
        assert space.contains(obs)
        u = env.unwrapped
        block, (px, py, _, _) = u.world.block_pose, u.world.pusher_state
        assert 100 <= block[0] <= 400 and 100 <= block[1] <= 400
        assert 50 <= px <= 450 and 50 <= py <= 450
        assert geometry.distance_to_t(block, (px, py)) >= 16.0
        assert geometry.coverage(block, TARGET_POSE) <= 0.95
        starts.add(tuple(obs.tolist()))
    assert len(starts) == 40


def rollouts(env, n_steps, seed=0, low=-1.0, high=1.0):
    """``(action, obs, r, terminated, truncated, info)`` of random steps, resetting on ends."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    out = []
    for _ in range(n_steps):
        a = rng.uniform(low, high, 2)
        obs, r, term, trunc, info = env.step(a)
        out.append((a, obs, r, term, trunc, info))
        if term or trunc:
            env.reset()
    return out


def test_terms_stay_in_their_ranges_and_add_up_exactly():
    env = gym.make(ID, w_c=0.37)
    spec = env.unwrapped.reward_spec
    space = env.observation_space
    prev = np.zeros(2)
    for a, obs, r, term, trunc, info in rollouts(env, 600, low=-1.3, high=1.3):
        t = info["reward_terms"]
        assert r == spec.term_vector(t) @ spec.weights(0.37)
        assert r == pytest.approx(
            t["task"] + 100 * t["success"] + 0.37 * (t["action"] + t["smoothness"])
        )
        assert 0.0 <= t["task"] <= 1.0 and t["success"] in (0.0, 1.0)
        assert -1.0 <= t["action"] <= 0.0 and -1.0 <= t["smoothness"] <= 0.0
        clipped = np.clip(a, -1.0, 1.0)
        assert t["action"] == -np.abs(clipped).sum() / 2
        assert t["smoothness"] == -np.abs(clipped - prev).sum() / 4
        assert space.contains(obs)
        prev = np.zeros(2) if term or trunc else clipped


def test_smoothness_starts_from_zero_each_episode():
    env = gym.make(ID)
    env.reset(seed=1)
    env.step([0.8, -0.6])
    env.reset(seed=2)
    _, _, _, _, info = env.step([0.2, 0.4])
    assert info["reward_terms"]["smoothness"] == pytest.approx(-0.6 / 4, abs=1e-15)


def test_same_seed_same_actions_same_trajectory():
    used = gym.make(ID)
    trajectory(used, 5, n=150)  # an instance that ran other episodes first
    assert_same_trajectory(trajectory(gym.make(ID), 11, n=150), trajectory(gym.make(ID), 11, n=150))
    assert_same_trajectory(trajectory(gym.make(ID), 11, n=150), trajectory(used, 11, n=150))
    assert not np.array_equal(
        trajectory(gym.make(ID), 12, n=150)[0], trajectory(used, 11, n=150)[0]
    )


# A fixed episode with pushing; prints a hash of its observations and rewards.
DIGEST = """
import hashlib, gymnasium as gym, numpy as np, rc_envs
from rc_envs.pusht.controller import ScriptedPusher
env, policy = gym.make("rc_envs/PushT-v0"), ScriptedPusher()
obs, _ = env.reset(seed=4)
h = hashlib.sha256(obs.tobytes())
for _ in range(120):
    obs, r, *_ = env.step(policy(obs))
    h.update(obs.tobytes() + np.float64(r).tobytes())
print(h.hexdigest())
"""


def test_another_process_reproduces_it_and_exits_cleanly():
    here = io.StringIO()
    with contextlib.redirect_stdout(here):
        exec(DIGEST, {})
    env = {**os.environ, "PYTHONHASHSEED": "123"}
    done = subprocess.run(
        [sys.executable, "-c", DIGEST], capture_output=True, text=True, env=env, check=True
    )
    assert done.stdout == here.getvalue()
    assert "Exception ignored" not in done.stderr, done.stderr  # pymunk#270 at exit


def test_pushing_onto_the_target_succeeds_and_terminates():
    env = gym.make(ID, w_c=0.5)
    # The pusher 1 unit beyond the stem's end pushes along the stem, through the centroid.
    pusher = geometry.to_world(NEAR, [(0.0, 4 * geometry.SCALE - geometry.CENTROID_Y + 16.0)])[0]
    env.reset(seed=0, options={"block": NEAR, "pusher": pusher})
    assert geometry.coverage(NEAR, TARGET_POSE) == pytest.approx(1 - 720 / 6300)
    push = np.array([S, -C]) * 0.2  # 20 units/s along the T's -y axis
    term, steps = False, 0
    while not term and steps < 40:
        _, r, term, trunc, info = env.step(push)
        steps += 1
    assert info["outcome"] == "goal" and info["is_success"] is True and not trunc
    t = info["reward_terms"]
    assert t["success"] == 1.0 and t["task"] > 0.95
    spec = env.unwrapped.reward_spec
    assert r == spec.term_vector(t) @ spec.weights()
    assert r == pytest.approx(t["task"] + 100.0 + 0.5 * (t["action"] + t["smoothness"]))
    assert 3 <= steps < 10  # 4 units to go at 2 units per step


def test_timeout_truncates_with_outcome():
    env = gym.make(ID, time_limit=20)
    assert env.spec.max_episode_steps == 20 and env.unwrapped.time_limit == 20
    env.reset(seed=0)
    for i in range(20):
        _, _, term, trunc, info = env.step([0.0, 0.0])
        assert not term and trunc == (i == 19)
        assert info["outcome"] == ("timeout" if i == 19 else None)
        assert info["is_success"] is False


def test_default_time_limit_is_300_steps():
    env = gym.make(ID)
    assert env.spec.max_episode_steps == 300
    env.reset(seed=0)
    for i in range(300):
        _, _, term, trunc, info = env.step([0.0, 0.0])
        assert not term
        assert trunc == (i == 299)
    assert info["outcome"] == "timeout"


def test_walls_stop_the_pusher_and_the_block():
    env = gym.make(ID)
    env.reset(seed=0, options={"block": (256.0, 420.0, math.pi), "pusher": (256.0, 300.0)})
    for _ in range(60):
        obs, *_ = env.step([0.0, 1.0])  # push the block into the top wall
    u = env.unwrapped
    top = max(p[1] for part in geometry.t_polygons(u.world.block_pose) for p in part)
    assert 490.0 < top <= 504.0 + 0.5
    assert u.world.pusher_state[1] < top
    assert env.observation_space.contains(obs)


def test_out_of_range_actions_are_clipped():
    assert_out_of_range_actions_are_clipped(ID, outside=[5.0, -3.0], inside=[1.0, -1.0])


def test_bad_input_fails_loudly():
    assert_bad_actions_and_weights_fail_loudly(ID)
    with pytest.raises(TypeError):
        gym.make(ID, colour="red")
    with pytest.raises(ValueError, match="success_coverage"):
        gym.make(ID, success_coverage=1.0)
    with pytest.raises(ValueError, match="time_limit"):
        gym.make(ID, time_limit=0)
    with pytest.raises(ValueError, match="render_mode"):
        PushTEnv(render_mode="human")
    with pytest.raises(RuntimeError, match="reset"):
        PushTEnv().step(np.zeros(2))
    env = gym.make(ID)
    with pytest.raises(ValueError, match="block"):
        env.reset(options={"block": (20.0, 256.0, 0.0)})  # off the table
    with pytest.raises(ValueError, match="block"):
        env.reset(options={"block": (256.0, 256.0)})
    with pytest.raises(ValueError, match="overlaps"):
        env.reset(options={"block": TARGET_POSE, "pusher": (256.0, 256.0)})
    with pytest.raises(ValueError, match="pusher"):
        env.reset(options={"pusher": (math.inf, 256.0)})


def test_render_returns_rgb_frames():
    env = gym.make(ID, render_mode="rgb_array", width=96, height=80)
    env.reset(seed=0, options={"block": (150.0, 150.0, 0.0), "pusher": (400.0, 400.0)})
    frame = env.render()
    assert frame.shape == (80, 96, 3) and frame.dtype == np.uint8
    colours = {tuple(c) for c in frame.reshape(-1, 3).tolist()}
    assert {(255, 255, 255), (144, 238, 144), (119, 136, 153), (65, 105, 225)} <= colours
    # +y is up: the pusher at (400, 400) appears in the top right quarter.
    blue = np.argwhere((frame == (65, 105, 225)).all(axis=2))
    assert (blue[:, 0] < 40).all() and (blue[:, 1] > 48).all()
    env.step([1.0, 0.0])
    assert not np.array_equal(env.render(), frame)
    with pytest.warns(UserWarning, match="render_mode"):
        assert gym.make(ID).unwrapped.render() is None


def test_sync_vector_env_carries_term_arrays():
    envs = gym.make_vec(ID, num_envs=2, vectorization_mode="sync")
    envs.reset(seed=0)
    obs, r, term, trunc, info = envs.step(np.zeros((2, 2), dtype=np.float32))
    assert obs.shape == (2, 12) and r.shape == (2,)
    for name in TERMS:
        assert info["reward_terms"][name].dtype == np.float64
    spec = envs.get_attr("reward_spec")[0]
    np.testing.assert_array_equal(r, spec.term_matrix(info["reward_terms"]) @ spec.weights())
    envs.close()


def test_time_limit_is_the_one_episode_limit():
    assert gym.spec(ID).max_episode_steps is None  # the limit is the env's kwarg
    assert gym.make(ID, time_limit=40, max_episode_steps=40).spec.max_episode_steps == 40
    assert gym.make(ID, time_limit=40, max_episode_steps=-1).spec.max_episode_steps == 40
    for kwargs in ({"max_episode_steps": 100}, {"time_limit": 40, "max_episode_steps": 300}):
        with pytest.raises(ValueError, match="time_limit"):
            gym.make(ID, **kwargs)


def test_registration_is_idempotent():
    before = gym.spec(ENV_ID)
    register_pusht_envs()
    register_pusht_envs()
    assert gym.spec(ENV_ID) is before
