"""Sweep grids (dry run, skip / resume logic) and the report's aggregation."""

from __future__ import annotations

import json

import pytest

from rc_agents import report, sweep


def test_sweep_grid_names_and_flags(capsys, tmp_path):
    args = sweep.SweepArgs(
        algos=["rc_td3", "rc_sac"], envs=["rc_envs/finger-spin-v0"], w_c=[0.5, 1.0], seeds=[1, 2],
        curricula=["auto", "static", "off"], resets=["none", "weights"], total_timesteps=24_000,
        runs_dir=str(tmp_path), extra=["--torch-threads", "2"], dry_run=True,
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


def write_run(root, name, algo, curriculum, w_c, seed, ret, base, switch):
    d = root / name
    d.mkdir()
    config = {
        "algo": algo,
        "env_id": "rc_envs/finger-spin-v0",
        "curriculum": curriculum,
        "reset_on_switch": "none",
        "w_c": w_c,
        "seed": seed,
        "reward_spec": {"w_c": w_c},
    }
    summary = {"return_report_last": ret, "return_base_last": base, "switch_step": switch}
    (d / "config.json").write_text(json.dumps(config))
    (d / "summary.json").write_text(json.dumps(summary))


def test_report_aggregates_seeds_per_group(tmp_path):
    write_run(tmp_path, "a1", "rc_td3", "auto", 0.5, 1, 100.0, 300.0, 40_000)
    write_run(tmp_path, "a2", "rc_td3", "auto", 0.5, 2, 200.0, 500.0, None)
    write_run(tmp_path, "b1", "rc_td3", "off", 0.5, 1, 50.0, 60.0, None)
    (tmp_path / "unfinished").mkdir()
    (tmp_path / "unfinished" / "config.json").write_text("{}")
    rows = report.aggregate(report.load_runs(tmp_path))
    assert len(rows) == 2
    auto = next(r for r in rows if r["curriculum"] == "auto")
    assert auto["seeds"] == 2 and auto["switched"] == 1 and auto["switch_step"] == 40_000
    assert auto["return_report_last"] == pytest.approx((150.0, 70.71067811865476))
    assert auto["return_base_last"][0] == 400.0
    out = tmp_path / "out" / "table.md"
    fig = tmp_path / "out" / "wc.png"
    table = report.main(report.ReportArgs(runs_dir=str(tmp_path), out=str(out), figure=str(fig)))
    assert "| rc_td3 | rc_envs/finger-spin-v0 | auto | none | 0.5 | 2 | 150.0 ± 70.7 |" in table
    assert out.read_text() == table and fig.stat().st_size > 0


def test_report_without_runs_fails_clearly(tmp_path):
    with pytest.raises(SystemExit, match="no finished runs"):
        report.main(report.ReportArgs(runs_dir=str(tmp_path)))
