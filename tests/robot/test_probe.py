"""The robot probe: outcome shares and per-term means of scripted policies."""

from __future__ import annotations

import pytest

from rc_envs.robot import probe, rewards


def test_probe_reports_outcome_shares_lengths_and_r_gp(capsys):
    results = probe.main(["--episodes", "3", "--env-kwargs", "time_limit=40"])
    assert [r.policy for r in results] == ["pure-pursuit", "random"]
    for r in results:
        assert sum(r.outcomes.values()) == pytest.approx(1.0)
        assert 1 <= r.length <= 40
        assert set(r.terms) == set(rewards.TERMS)
        assert r.r_gp == pytest.approx(r.terms["goal"] + 0.25 * r.terms["progress"])
    out = capsys.readouterr().out
    assert "{'time_limit': 40}, 3 episodes per policy" in out and "pure-pursuit  goal" in out


def test_probe_is_deterministic_per_seed():
    a = probe.run_policy("random", probe.random_actions, 2, {"time_limit": 30})
    b = probe.run_policy("random", probe.random_actions, 2, {"time_limit": 30})
    assert a == b


def test_probe_refuses_bad_flags():
    with pytest.raises(SystemExit, match="KEY=VALUE"):
        probe.main(["--episodes", "1", "--env-kwargs", "map_size"])
    with pytest.raises(SystemExit, match="--episodes must be positive"):
        probe.main(["--episodes", "0"])
