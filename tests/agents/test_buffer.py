"""TermReplayBuffer: next observations across episode ends, wrap-around, save/restore, memory."""

from __future__ import annotations

import numpy as np
import pytest

from rc_agents.buffer import TermReplayBuffer


def fill(buffer: TermReplayBuffer, episodes: list[tuple[int, bool]], obs_dim: int = 3):
    """Add episodes (length, terminated-at-end); obs value = global counter, final obs marked -c.

    Returns the list of expected transitions (obs, action, terms, terminated, next_obs).
    """
    expected = []
    counter = 0
    for length, terminated in episodes:
        obs = np.full(obs_dim, counter, dtype=np.float32)
        for t in range(length):
            counter += 1
            last = t == length - 1
            # the real final observation is negative, so a wrong "next obs" cannot pass unnoticed
            next_obs = np.full(obs_dim, -counter if last else counter, dtype=np.float32)
            action = np.array([counter, -counter], dtype=np.float32) / 1000
            terms = np.array([counter, 2 * counter, 3 * counter], dtype=np.float32)
            term = terminated and last
            buffer.add(obs, action, terms, term, next_obs, done=last)
            expected.append((obs, action, terms, term, next_obs))
            obs = next_obs
    return expected


def transitions(buffer: TermReplayBuffer) -> dict[float, tuple]:
    """Every sampleable transition, keyed by its action (unique per transition here)."""
    idx = np.flatnonzero(buffer.valid)
    nxt = (idx + 1) % buffer.capacity
    b = buffer.batch(idx, nxt)
    out = {}
    for i in range(len(idx)):
        key = round(float(b["actions"][i, 0]) * 1000)
        out[key] = tuple(
            b[k][i].numpy() for k in ("obs", "actions", "terms", "terminated", "next_obs")
        )
    return out


def check_against(buffer: TermReplayBuffer, expected: list[tuple]) -> None:
    stored = transitions(buffer)
    for obs, action, terms, term, next_obs in expected:
        got = stored.pop(round(float(action[0]) * 1000))
        np.testing.assert_array_equal(got[0], obs)
        np.testing.assert_array_equal(got[1], action)
        np.testing.assert_array_equal(got[2], terms)
        assert bool(got[3]) == term
        np.testing.assert_array_equal(got[4], next_obs)
    assert not stored, f"unexpected transitions {sorted(stored)}"


def test_episode_ends_keep_the_real_final_observation():
    buffer = TermReplayBuffer(100, (3,), 2, 3)
    expected = fill(buffer, [(4, False), (3, True), (1, True), (5, False)])
    assert len(buffer) == 13
    assert buffer.rows == 13 + 4  # one extra row per episode end
    check_against(buffer, expected)


def test_terminated_only_for_true_terminal_states():
    buffer = TermReplayBuffer(50, (3,), 2, 3)
    fill(buffer, [(3, False), (3, True)])
    stored = transitions(buffer)
    flags = [bool(stored[k][3]) for k in sorted(stored)]
    assert flags == [False, False, False, False, False, True]  # truncation is not termination


def test_wrap_around_keeps_the_newest_transitions_consistent():
    buffer = TermReplayBuffer(10, (3,), 2, 3)
    expected = fill(buffer, [(4, False), (3, True), (6, False), (2, True)])  # 15 + 4 rows > 10
    assert buffer.rows == 10
    stored = transitions(buffer)
    assert 0 < len(stored) <= 9
    by_action = {round(float(a[0]) * 1000): (o, a, t, d, n) for o, a, t, d, n in expected}
    newest = sorted(by_action)[-len(stored) :]
    assert sorted(stored) == newest  # exactly the newest transitions survive
    for key, got in stored.items():
        obs, _, terms, term, next_obs = by_action[key]
        np.testing.assert_array_equal(got[0], obs)
        np.testing.assert_array_equal(got[2], terms)
        assert bool(got[3]) == term
        np.testing.assert_array_equal(got[4], next_obs)


def test_open_row_and_episode_ends_are_never_sampled():
    buffer = TermReplayBuffer(20, (3,), 2, 3)
    fill(buffer, [(2, False), (3, False)])
    obs = np.full(3, 99, dtype=np.float32)
    buffer.add(obs, np.zeros(2), np.zeros(3), False, obs + 1, done=False)  # open chain
    rng = np.random.default_rng(0)
    idx = buffer.sample_indices(5000, rng)
    assert buffer.valid[idx].all()
    assert set(idx.tolist()) == set(np.flatnonzero(buffer.valid).tolist())


def test_sample_returns_float32_tensors():
    buffer = TermReplayBuffer(20, (3,), 2, 3)
    fill(buffer, [(5, True)])
    batch = buffer.sample(8, np.random.default_rng(0))
    assert set(batch) == {"obs", "actions", "terms", "terminated", "next_obs"}
    shapes = {k: tuple(v.shape) for k, v in batch.items()}
    assert shapes == {
        "obs": (8, 3),
        "actions": (8, 2),
        "terms": (8, 3),
        "terminated": (8,),
        "next_obs": (8, 3),
    }
    assert all(str(v.dtype) == "torch.float32" for v in batch.values())


def test_empty_buffer_and_clear():
    buffer = TermReplayBuffer(20, (3,), 2, 3)
    with pytest.raises(ValueError, match="empty"):
        buffer.sample(4, np.random.default_rng(0))
    fill(buffer, [(5, False)])
    buffer.clear()
    assert len(buffer) == 0
    with pytest.raises(ValueError, match="empty"):
        buffer.sample(4, np.random.default_rng(0))
    expected = fill(buffer, [(3, True)])
    check_against(buffer, expected)


def test_save_restore_roundtrip_continues_identically():
    a = TermReplayBuffer(12, (3,), 2, 3)
    fill(a, [(4, False), (5, True), (2, False)])
    obs = np.full(3, 7, dtype=np.float32)
    a.add(obs, np.ones(2), np.ones(3), False, obs + 1, done=False)  # mid-episode
    b = TermReplayBuffer(12, (3,), 2, 3)
    b.load_state_dict(a.state_dict())
    for buf in (a, b):
        buf.add(obs + 1, 2 * np.ones(2), np.ones(3), True, obs + 2, done=True)
    for name in ("obs", "actions", "terms", "terminated", "valid"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    ra, rb = np.random.default_rng(3), np.random.default_rng(3)
    sa, sb = a.sample(16, ra), b.sample(16, rb)
    for key, value in sa.items():
        np.testing.assert_array_equal(value.numpy(), sb[key].numpy())
    with pytest.raises(ValueError, match="capacity"):
        TermReplayBuffer(13, (3,), 2, 3).load_state_dict(a.state_dict())


def sb3_bytes_per_transition(obs_dim: int, action_dim: int, size: int = 1000) -> float:
    import gymnasium as gym
    from stable_baselines3.common.buffers import ReplayBuffer

    obs_space = gym.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
    act_space = gym.spaces.Box(-1, 1, (action_dim,), np.float32)
    rb = ReplayBuffer(size, obs_space, act_space, device="cpu", optimize_memory_usage=False)
    arrays = [rb.observations, rb.next_observations, rb.actions, rb.rewards, rb.dones, rb.timeouts]
    return sum(a.nbytes for a in arrays) / size


def test_bytes_per_transition_at_most_0_55_of_sb3_at_obs_178_act_2():
    """Issue target at the robot's shapes (obs 178, act 2, 5 terms, 300-step episodes)."""
    ours = TermReplayBuffer(1000, (178,), 2, 5)
    sb3 = sb3_bytes_per_transition(178, 2)
    per_transition = ours.bytes_per_row * (300 + 1) / 300  # one extra row per episode end
    assert sb3 == (2 * 178 + 2 + 3) * 4  # 1444 B: obs + next obs + action + reward/done/timeout
    assert per_transition <= 0.55 * sb3, (per_transition, sb3)
