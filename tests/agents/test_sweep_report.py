"""Sweep grids (dry run, skip / resume logic); the report is tested in test_report.py."""

from __future__ import annotations

import pytest

from rc_agents import sweep


def test_sweep_grid_names_and_flags(capsys, tmp_path):
    args = sweep.SweepArgs(
        algos=["rc_td3", "rc_sac"], envs=["rc_envs/finger-spin-v0"], w_c=[0.5, 1.0], seeds=[1, 2],
        curricula=["auto", "static", "off"], resets=["none", "weights"], total_timesteps=24_000,
        runs_dir=str(tmp_path), extra="--torch-threads 2", dry_run=True,
    )  # fmt: skip
    cmds = sweep.commands(args)
    # per algo, w_c, seed: auto x 2 resets + static x 3 steps x 2 resets + off x 1 = 9
    assert len(cmds) == 2 * 2 * 2 * 9
    names = [n for n, _ in cmds]
    assert len(set(names)) == len(names)
    static = dict(cmds)["rc_td3__rc_envs_finger-spin-v0__static3000__weights__wc0.5__s2"]
    assert static[static.index("--switch-step") + 1] == "3000"  # T/8
    assert static[-2:] == ["--torch-threads", "2"]
    off = [a for n, a in cmds if "__off__" in n]
    assert all(a[a.index("--reset-on-switch") + 1] == "none" for a in off)
    assert sweep.main(args) == 0
    assert "rc_agents.rc_sac" in capsys.readouterr().out
    assert not any(tmp_path.iterdir())  # a dry run writes nothing


def test_sweep_skips_finished_runs_and_resumes_interrupted_ones(capsys, tmp_path):
    args = sweep.SweepArgs(seeds=[1, 2, 3], curricula=["off"], runs_dir=str(tmp_path), dry_run=True)
    names = [n for n, _ in sweep.commands(args)]
    (tmp_path / names[0]).mkdir()
    (tmp_path / names[0] / "summary.json").write_text("{}")
    (tmp_path / names[1]).mkdir()
    (tmp_path / names[1] / "checkpoint.pt").write_bytes(b"")
    sweep.main(args)
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"done     {names[0]}"
    assert out[1].split()[-2:] == ["--resume", str(tmp_path / names[1])]
    assert "--seed 3" in out[2]


def test_sweep_rejects_unknown_values():
    with pytest.raises(SystemExit, match="curricula"):
        sweep.check(sweep.SweepArgs(curricula=["sometimes"]))
