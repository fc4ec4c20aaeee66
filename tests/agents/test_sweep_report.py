"""Sweep grids (dry run, skip / resume logic, --list / --index, flag checks); the report is tested
in test_report.py, the Slurm and Ray engines in test_sweep_engines.py."""

from __future__ import annotations

import dataclasses
import fcntl
import importlib.util
import re
import shlex
import subprocess
from pathlib import Path

import pytest
import tyro

from rc_agents.experiments import grid, sweep

ROOT = Path(__file__).resolve().parents[2]


def test_sweep_grid_names_and_flags(capsys, tmp_path):
    args = grid.SweepArgs(
        algos=["rc_td3", "rc_sac"], envs=["rc_envs/finger-spin-v0"], w_c=[0.5, 1.0], seeds=[1, 2],
        curricula=["auto", "static", "off"], resets=["none", "weights"], total_timesteps=24_000,
        runs_dir=str(tmp_path), extra="--torch-threads 2", dry_run=True,
    )  # fmt: skip
    cmds = grid.commands(args)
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


def test_sweep_grids_transitions_and_names_the_ramp():
    args = grid.SweepArgs(
        envs=["rc_envs/MobileRobot-v0"], seeds=[1], curricula=["auto", "off"],
        transitions=["hard", "ramp"], ramp_steps=50_000, total_timesteps=300_000,
    )  # fmt: skip
    cmds = dict(grid.commands(args))
    assert sorted(cmds) == [
        "rc_td3__rc_envs_MobileRobot-v0__auto-ramp50000__none__wc1__s1",
        "rc_td3__rc_envs_MobileRobot-v0__auto__none__wc1__s1",  # hard: the names of before
        "rc_td3__rc_envs_MobileRobot-v0__off__none__wc1__s1",  # off has no transition
    ]
    ramp = cmds["rc_td3__rc_envs_MobileRobot-v0__auto-ramp50000__none__wc1__s1"]
    assert ramp[ramp.index("--transition") + 1 :][:3] == ["ramp", "--ramp-steps", "50000"]
    assert "--transition" not in cmds["rc_td3__rc_envs_MobileRobot-v0__auto__none__wc1__s1"]
    with pytest.raises(SystemExit, match="transitions"):
        grid.check(grid.SweepArgs(transitions=["soft"]))
    with pytest.raises(SystemExit, match="--ramp-steps"):
        grid.check(grid.SweepArgs(ramp_steps=-1))


def test_sweep_grids_critics_and_names_the_decomposed_one():
    args = grid.SweepArgs(
        envs=["rc_envs/finger-spin-v0"], seeds=[1], curricula=["auto"],
        critics=["scalar", "decomposed", "decomposed-separate"], total_timesteps=500_000,
    )  # fmt: skip
    cmds = dict(grid.commands(args))
    name = "rc_td3__rc_envs_finger-spin-v0__auto__none__wc1__{}s1".format
    assert sorted(cmds) == [
        name("critic-decomposed-separate__"),
        name("critic-decomposed__"),
        name(""),  # scalar: the names of before
    ]
    for critic in ("decomposed", "decomposed-separate"):
        split = cmds[name(f"critic-{critic}__")]
        assert split[split.index("--critic") + 1] == critic
    assert "--critic" not in cmds["rc_td3__rc_envs_finger-spin-v0__auto__none__wc1__s1"]
    with pytest.raises(SystemExit, match="critics"):
        grid.check(grid.SweepArgs(critics=["vector"]))


def test_sweep_takes_a_module_id_env_and_names_a_module_it_cannot_import():
    grid.check(grid.SweepArgs(envs=["tests.agents.toy_envs:PendulumCosts-v0"]))
    with pytest.raises(SystemExit, match="cannot import 'no_such_module'"):
        grid.check(grid.SweepArgs(envs=["no_such_module:Task-v0"]))
    with pytest.raises(SystemExit, match="--envs 'tests.agents.toy_envs:NoSuch-v0'"):
        grid.check(grid.SweepArgs(envs=["tests.agents.toy_envs:NoSuch-v0"]))


def test_sweep_skips_finished_runs_and_resumes_interrupted_ones(capsys, tmp_path):
    args = grid.SweepArgs(seeds=[1, 2, 3], curricula=["off"], runs_dir=str(tmp_path), dry_run=True)
    names = [n for n, _ in grid.commands(args)]
    (tmp_path / names[0]).mkdir()
    (tmp_path / names[0] / "summary.json").write_text("{}")
    (tmp_path / names[1]).mkdir()
    (tmp_path / names[1] / "checkpoint.pt").write_bytes(b"")
    sweep.main(args)
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"done     {names[0]}"
    assert out[1].split()[-2:] == ["--resume", str(tmp_path / names[1])]
    assert "--seed 3" in out[2]


def test_sweep_branches_every_point_from_the_trunk_of_its_seed():
    template = "trunks/{algo}__{env}__static250000__none__wc{wc}__s{seed}"
    args = grid.SweepArgs(
        envs=["rc_envs/walker-run-v0"], seeds=[1, 2], curricula=["static", "auto"],
        switch_fractions=[0.125], resets=["none", "weights"], total_timesteps=500_000,
        branch_from=template,
    )  # fmt: skip
    for name, argv in grid.commands(args):
        seed = name.rsplit("__s", 1)[1]
        trunk = f"trunks/rc_td3__rc_envs_walker-run-v0__static250000__none__wc1__s{seed}"
        assert argv[argv.index("--branch-from") + 1] == trunk, name
    assert len(grid.commands(args)) == 2 * 2 * 2


def test_sweep_rejects_unknown_values():
    with pytest.raises(SystemExit, match="curricula"):
        grid.check(grid.SweepArgs(curricula=["sometimes"]))


def test_sweep_list_prints_index_name_and_command_of_every_point(capsys, tmp_path):
    args = grid.SweepArgs(
        seeds=[1, 2], curricula=["auto", "off"], runs_dir=str(tmp_path), list_grid=True
    )
    assert sweep.main(args) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split("\t")[:2] for line in lines] == [
        [str(i), name] for i, (name, _) in enumerate(grid.commands(args))
    ]
    assert [shlex.split(line.split("\t")[2]) for line in lines] == [
        a for _, a in grid.commands(args)
    ]
    assert not any(tmp_path.iterdir())


def test_sweep_index_runs_one_point_with_skip_and_resume(capsys, tmp_path):
    args = grid.SweepArgs(seeds=[1, 2, 3], curricula=["off"], runs_dir=str(tmp_path), dry_run=True)
    names = [n for n, _ in grid.commands(args)]
    sweep.main(dataclasses.replace(args, index=1))
    (out,) = capsys.readouterr().out.splitlines()
    assert f"--run-name {names[1]}" in out
    (tmp_path / names[1]).mkdir()
    (tmp_path / names[1] / "checkpoint.pt").write_bytes(b"")
    sweep.main(dataclasses.replace(args, index=1))
    assert capsys.readouterr().out.split()[-2:] == ["--resume", str(tmp_path / names[1])]
    (tmp_path / names[1] / "summary.json").write_text("{}")
    sweep.main(dataclasses.replace(args, index=1))
    assert capsys.readouterr().out == f"done     {names[1]}\n"


def test_run_point_derives_the_command_when_it_starts(monkeypatch, tmp_path):
    args = grid.SweepArgs(seeds=[1], curricula=["off"], runs_dir=str(tmp_path / "runs"))
    (point,) = grid.points(args)
    name, _ = grid.command(point, args)
    calls = []

    def fake_run(argv, **kwargs):
        calls.append(argv)
        return subprocess.CompletedProcess(argv, 0 if len(calls) > 1 else 1)

    monkeypatch.setattr(grid.subprocess, "run", fake_run)
    assert not grid.run_point(point, args, echo=lambda _: None)
    (tmp_path / "runs" / name).mkdir()
    (tmp_path / "runs" / name / "checkpoint.pt").write_bytes(b"")  # the first try checkpointed
    assert grid.run_point(point, args, echo=lambda _: None)
    assert "--resume" not in calls[0]
    assert calls[1][3:] == ["--resume", str(tmp_path / "runs" / name), "--no-progress"]
    log = (tmp_path / "runs" / f"{name}.log").read_text().splitlines()
    assert log == [f"$ {shlex.join(calls[0])}", f"$ {shlex.join(calls[1])}"]


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"index": 4}, "--index 4 out of range: the grid has 4 points, 0 to 3"),
        ({"index": -1}, "--index -1 out of range"),
        ({"index": 0, "backend": "ray"}, "--index runs one point here"),
        ({"index": 0, "list_grid": True}, "--index runs one point here"),
        ({"address": "auto"}, "--address is a flag of --backend ray"),
        ({"slurm_partition": "cpu", "backend": "ray"}, "--slurm-partition is a flag of --backend"),
        ({"extra": "--torch-threads two"}, "--extra '--torch-threads two'"),
        ({"extra": "--flag 'unclosed"}, "--extra"),
        ({"index": 0, "runs_dir": "/no/such/dir/runs"}, "/no/such/dir does not exist"),
        ({"backend": "submitit", "submitit_cluster": "local", "timeout_min": 0}, "--timeout-min"),
        ({"branch_from": "runs/{algo}__{task}"}, "no field 'task' (the fields: {algo}, {env}"),
        (
            {"branch_from": "runs/{algo}__{env}__off__none__wc{wc}__s{seed}"},
            "rc_td3__rc_envs_cartpole-swingup-v0__off__none__wc1__s1 would branch from itself",
        ),
    ],
)
def test_sweep_rejects_bad_flags_before_anything_starts(changes, message):
    args = dataclasses.replace(grid.SweepArgs(seeds=[1, 2], curricula=["auto", "off"]), **changes)
    with pytest.raises(SystemExit, match=re.escape(message)):
        grid.check(args)


@pytest.mark.parametrize("backend, extra", [("ray", "ray"), ("submitit", "slurm")])
def test_sweep_names_the_extra_of_a_missing_engine(monkeypatch, backend, extra):
    find_spec = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name: None if name == backend else find_spec(name)
    )
    with pytest.raises(SystemExit) as e:
        grid.check(grid.SweepArgs(backend=backend))
    assert str(e.value) == (
        f"error: --backend {backend} needs the {backend!r} package: "
        f"pip install 'reward-curriculum[{extra}]'"
    )


def test_sbatch_example_array_covers_its_grid():
    text = (ROOT / "docs" / "examples" / "sweep.sbatch").read_text()
    (grid_flags,) = re.findall(r"^GRID=\((.*)\)$", text, flags=re.M)
    (first, last) = re.search(r"^#SBATCH --array=(\d+)-(\d+)$", text, flags=re.M).groups()
    args = tyro.cli(grid.SweepArgs, args=shlex.split(grid_flags))
    grid.check(args)
    assert (int(first), int(last)) == (0, len(grid.points(args)) - 1)
    assert 'srun python -m rc_agents.experiments.sweep "${GRID[@]}" --runs-dir' in text
    assert '--index "$SLURM_ARRAY_TASK_ID"' in text


def test_run_point_leaves_a_point_that_another_process_runs(monkeypatch, tmp_path):
    args = grid.SweepArgs(seeds=[1], curricula=["off"], runs_dir=str(tmp_path))
    (point,) = grid.points(args)
    name, _ = grid.command(point, args)
    monkeypatch.setattr(grid.subprocess, "run", lambda *a, **kw: pytest.fail("ran twice"))
    echoed = []
    with open(tmp_path / f"{name}.log", "a") as held:  # as a running run holds its log
        fcntl.flock(held, fcntl.LOCK_EX)
        assert not grid.run_point(point, args, echo=echoed.append)
    assert echoed == [f"busy     {name}: another process runs it"]


def test_the_sweeps_critics_and_transitions_are_the_agents():
    """grid.py keeps its own copies (the sweep imports no env or agent code): they must not drift."""
    from rc_agents import curriculum, heads

    assert grid.CRITICS == heads.CRITICS
    assert grid.TRANSITIONS == curriculum.TRANSITIONS
