"""The report on synthetic run directories whose numbers are known (no training)."""

from __future__ import annotations

import gzip
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import tyro

from rc_agents.experiments import (
    aggregate,
    figures,
    grouping,
    paper_results,
    report,
    scores,
    tables,
)
from rc_agents.runlog import summarize
from rc_envs.dmc import dmc_reward_spec
from rc_envs.pusht import rewards as pusht_rewards
from rc_envs.robot import rewards as robot_rewards

DMC_SPEC = dmc_reward_spec(1.0).to_json()
ROBOT_SPEC = robot_rewards.spec(0.1).to_json()
# The records of runs written before config.json held family and bounds (the published runs).
OLD_KEYS = ("terms", "base", "constraint", "w_c", "report_w_c", "base_constraints")
TEX = Path(__file__).resolve().parents[3] / "shared" / "paper" / "curriculum-rl-complex-rewards.tex"


def write_run(
    root: Path,
    name: str,
    *,
    algo: str = "rc_td3",
    env: str = "finger-spin",
    family: str = "dmc",
    w_c: float | None = 1.0,
    seed: int = 1,
    curriculum: str = "auto",
    static_step: int | None = None,
    reset: str = "none",
    switched_at: int | None = None,
    late: dict[str, float] | None = None,
    early: dict[str, float] | None = None,
    success: bool | None = None,
    total: int = 200_000,
    window: int = 50_000,
    episode_steps: int = 10_000,
    gz: bool = False,
    **config: object,
) -> Path:
    """A finished run in the agents' format: episodes every ``episode_steps`` whose terms are
    ``early`` until ``total - window`` and ``late`` after it; summary.json from runlog.summarize."""
    spec = dict(DMC_SPEC if family == "dmc" else ROBOT_SPEC)
    spec["w_c"] = spec["w_c"] if w_c is None else w_c
    late = late or {"task": 500.0, "action": -100.0}
    early = early or {k: 0.0 for k in late}
    d = root / name
    d.mkdir(parents=True)
    cfg = {
        "algo": algo, "env_id": f"rc_envs/{env}-v0", "w_c": w_c, "env_kwargs": {}, "seed": seed,
        "total_timesteps": total, "steps_per_iter": 1000, "learning_starts": 10_000,
        "buffer_size": 1_000_000, "batch_size": 128, "hidden": [256, 256],
        "learning_rate": 3e-4, "tau": 0.005, "gamma": 0.999, "curriculum": curriculum,
        "switch_threshold": -50.0, "switch_patience": 20, "switch_step": static_step,
        "reset_on_switch": reset, "eval_every": 100, "eval_episodes": 5, "checkpoint_every": 50,
        "summary_window": window, "run_name": name, "runs_dir": str(root), "resume": None,
        "progress": False, "device": "cpu", "torch_threads": 1, "policy_noise": 0.2,
        **config,
        "reward_family": family, "reward_spec": spec, "obs_dim": 5, "action_dim": 2,
    }  # fmt: skip
    weights = {
        k: spec["base"].get(k, 0.0) + spec["w_c"] * spec["constraint"].get(k, 0.0) for k in late
    }
    report_w = {
        k: spec["base"].get(k, 0.0) + spec["report_w_c"] * spec["constraint"].get(k, 0.0)
        for k in late
    }
    lines = []
    for i, step in enumerate(range(episode_steps, total + 1, episode_steps)):
        terms = late if step > total - window else early
        phase = int(switched_at is not None and step >= switched_at)
        record = {
            "kind": "episode", "step": step, "length": episode_steps,
            "return": sum(weights[k] * v for k, v in terms.items()),
            "return_report": sum(report_w[k] * v for k, v in terms.items()),
            "return_base": sum(spec["base"].get(k, 0.0) * v for k, v in terms.items()),
            **{f"term/{k}": v for k, v in terms.items()}, "episode": i, "phase": phase,
        }  # fmt: skip
        if success is not None:
            record["outcome"] = "goal" if success else "timeout"
            record["is_success"] = success
        lines.append(record)
        lines.append({"kind": "iteration", "step": step, "phase": phase, "fit_loss": -1.0})
        if step == switched_at:
            lines.append({"kind": "switch", "step": step, "phase": 1, "reset_on_switch": reset})
    (d / "config.json").write_text(json.dumps(cfg, indent=2))
    (d / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in lines))
    summarize(d, total, window, {"algo": algo, "env_id": cfg["env_id"], "seed": seed,
              "curriculum": curriculum, "switch_step": switched_at, "episodes": len(lines) // 2,
              "wall_seconds": 1.0})  # fmt: skip
    if gz:
        with gzip.open(d / "metrics.jsonl.gz", "wt") as f:
            f.write((d / "metrics.jsonl").read_text())
        (d / "metrics.jsonl").unlink()
    return d


def dmc_pair(root: Path, env: str, w_c: float, base: list[float], rc: list[float], **kw) -> None:
    """Baseline and RC runs of one task and w_c with the given late report returns per seed."""
    for curriculum, values in (("off", base), ("auto", rc)):
        for seed, value in enumerate(values, 1):
            write_run(
                root, f"{curriculum}_{env}_{w_c}_{seed}", env=env, w_c=w_c, seed=seed,
                curriculum=curriculum, late={"task": value, "action": 0.0},
                switched_at=40_000 if curriculum == "auto" else None, **kw,
            )  # fmt: skip


def row_of(table: str, start: str) -> list[str]:
    line = next(line for line in table.splitlines() if line.startswith(f"| {start} |"))
    return [c.strip() for c in line.strip("|").split(" | ")]


def test_grouping_keeps_static_switch_steps_budgets_and_env_kwargs_apart(tmp_path):
    for seed in (1, 2):
        for step in (25_000, 66_666, 100_000):  # T/8, T/3, T/2 of 200k
            write_run(tmp_path, f"static{step}_{seed}", seed=seed, curriculum="static",
                      static_step=step, switched_at=step)  # fmt: skip
        write_run(tmp_path, f"auto_{seed}", seed=seed, switched_at=30_000, torch_threads=seed)
        write_run(tmp_path, f"off_{seed}", seed=seed, curriculum="off", device=f"d{seed}")
        write_run(tmp_path, f"short_{seed}", seed=seed, curriculum="off", total=100_000)
        write_run(tmp_path, f"gpv_{seed}", seed=seed, env_kwargs={"base_terms": "gpv"})
        write_run(tmp_path, f"new_{seed}", seed=seed, future_flag="x", curriculum="off")
    groups = grouping.group_runs(grouping.load_runs(tmp_path))
    assert len(groups) == 8 and all(len(g.runs) == 2 for g in groups)
    labels = grouping.partitions(groups)[("rc_td3", "dmc")]
    names = sorted((labels.variant(g), labels.context(g)) for g in groups)
    assert names == [
        ("RC-TD3", "future_flag=–, total_timesteps=200000"),
        ("RC-TD3 static T/2", "future_flag=–, total_timesteps=200000"),
        ("RC-TD3 static T/3", "future_flag=–, total_timesteps=200000"),
        ("RC-TD3 static T/8", "future_flag=–, total_timesteps=200000"),
        ("RC-TD3, base r_gpv", "future_flag=–, total_timesteps=200000"),
        ("TD3", "future_flag=x, total_timesteps=200000"),
        ("TD3", "future_flag=–, total_timesteps=100000"),
        ("TD3", "future_flag=–, total_timesteps=200000"),
    ]
    table = tables.all_configs_table(groups)
    assert table.count("RC-TD3 static") == 3


def test_grouping_ignores_per_run_flags_and_pairs_baselines_with_rc(tmp_path):
    write_run(tmp_path, "a", seed=1, torch_threads=2, eval_every=5, run_name="x")
    write_run(
        tmp_path,
        "b",
        seed=2,
        device="cuda",
        compile=True,
        checkpoint_every=0,
        code_version="0.1.0+gab",
    )
    write_run(tmp_path, "c", seed=1, curriculum="off", switch_threshold=None, switch_patience=3)
    write_run(tmp_path, "d", seed=3, w_c=None)  # null w_c: the spec's (1.0)
    groups = grouping.group_runs(grouping.load_runs(tmp_path))
    assert sorted(len(g.runs) for g in groups) == [1, 3]
    (comp,) = grouping.comparisons(groups)
    assert comp.row == "finger-spin" and comp.w_c == 1.0
    assert comp.baseline is not None and comp.rc is not None and len(comp.rc.runs) == 3


def test_a_seed_twice_in_one_configuration_is_an_error(tmp_path, capsys):
    write_run(tmp_path, "runs/a", seed=1)
    write_run(tmp_path, "runs/copy_of_a", seed=1)
    with pytest.raises(ValueError, match="seed.s. 1 more than once"):
        grouping.group_runs(grouping.load_runs(tmp_path / "runs"))
    with pytest.raises(SystemExit, match="more than once"):
        report.main(report.ReportArgs(runs=str(tmp_path / "runs"), out=str(tmp_path / "o")))


def test_normalisation_uses_a_shorter_max_episode_steps(tmp_path):
    write_run(tmp_path, "full", late={"task": 500.0, "action": 0.0})
    write_run(tmp_path, "short", late={"task": 500.0, "action": 0.0},
              env_kwargs={"max_episode_steps": 500})  # fmt: skip
    full, short = sorted(
        grouping.group_runs(grouping.load_runs(tmp_path)), key=lambda g: len(g.settings)
    )
    (run_full,), (run_short,) = full.runs, short.runs
    assert full.normalised()(run_full) == pytest.approx((500 + 1000) / 2000)
    assert short.normalised()(run_short) == pytest.approx((500 + 500) / 1000)


def test_normalisation_of_an_env_without_a_family_reads_the_recorded_time_limit(tmp_path):
    """A user's env (no family, no time_limit kwarg): the run's config records its TimeLimit."""
    for name, limit in (("with", 500), ("without", None)):
        write_run(tmp_path / name, "r", late={"task": 500.0, "action": 0.0})
        path = tmp_path / name / "r" / "config.json"  # a family-less spec, its time limit
        config = json.loads(path.read_text())
        config["reward_family"] = config["reward_spec"]["family"] = None
        config["episode_steps"] = limit
        path.write_text(json.dumps(config))
    (with_limit,) = grouping.group_runs(grouping.load_runs(tmp_path / "with"))
    (without,) = grouping.group_runs(grouping.load_runs(tmp_path / "without"))
    assert with_limit.normalised()(with_limit.runs[0]) == pytest.approx((500 + 500) / 1000)
    assert without.normalised() is None


def test_dm_table_values_marks_and_paper_columns(tmp_path):
    dmc_pair(tmp_path, "finger-spin", 1.0, base=[-80, -82, -78, -80], rc=[560, 570, 550, 560])
    dmc_pair(tmp_path, "walker-walk", 1.0, base=[400, 500, 300, 400], rc=[450, 350, 550, 450])
    dmc_pair(tmp_path, "walker-walk", 0.5, base=[100, 100, 100], rc=[50, 50, 50, 50])
    table = tables.dm_table(grouping.group_runs(grouping.load_runs(tmp_path)), "rc_td3")
    assert tables.dm_table([], "rc_sac") is None
    header = row_of(table, "task")
    assert header == [
        "task", "TD3 w_c=0.5", "RC-TD3 w_c=0.5", "paper TD3 w_c=0.5", "paper RC-TD3 w_c=0.5",
        "TD3 w_c=1", "RC-TD3 w_c=1", "paper TD3 w_c=1", "paper RC-TD3 w_c=1",
    ]  # fmt: skip
    spin = row_of(table, "finger-spin")
    assert spin[1:5] == ["–", "–", "-80 ± 1", "**501 ± 75**"]
    assert spin[5:] == ["-80 ± 2", "**560 ± 8**", "-80 ± 1", "**561 ± 74**"]
    walk = row_of(table, "walker-walk")
    # 0.5: the baseline is higher (std 0 on both sides: bands do not overlap) with 3 seeds
    assert walk[1:3] == ["**100 ± 0 (n=3)**", "50 ± 0"]
    assert walk[3:5] == ["462 ± 321", "<u>538 ± 123</u>"]
    assert walk[5:7] == ["400 ± 82", "<u>450 ± 82</u>"]
    assert "4 per cell" in table and "last 50k steps" in table


def test_dm_table_needs_a_baseline_run(tmp_path):
    """RC runs alone (an ablation folder) make no RC-vs-baseline table."""
    dmc_pair(tmp_path, "walker-run", 1.0, base=[], rc=[-60, -70])
    assert tables.dm_table(grouping.group_runs(grouping.load_runs(tmp_path)), "rc_td3") is None
    dmc_pair(tmp_path, "finger-spin", 1.0, base=[-80], rc=[])
    assert "walker-run" in tables.dm_table(
        grouping.group_runs(grouping.load_runs(tmp_path)), "rc_td3"
    )


def test_marks_follow_the_paper_rule():
    s = grouping.Stat
    assert tables.marks(s(10, 1, 4), s(20, 1, 4)) == ("", "b")
    assert tables.marks(s(10, 6, 4), s(20, 5, 4)) == ("", "u")
    assert tables.marks(s(20, 1, 1), s(10, 1, 4)) == ("u", "")  # one seed: never bold
    assert tables.marks(s(5, 1, 4), s(5, 2, 4)) == ("", "")
    assert tables.marks(s(10, 2, 4), s(14, 2, 4)) == ("", "u")  # bands touch at 12: they overlap
    assert tables.marks(s(10, 2, 4), s(14.01, 2, 4)) == ("", "b")
    assert tables.marks(None, s(5, 2, 4)) == ("", "")
    assert tables.num(-0.4) == "0" and tables.num(-1.25, 1) == "-1.2"


def test_window_table_uses_summary_and_curves_use_metrics(tmp_path):
    # early episodes (before T - 50k) return 0, late ones 300: the window decides the value
    d = write_run(tmp_path, "r", late={"task": 400.0, "action": -100.0}, gz=True)
    run = grouping.load_runs(tmp_path)[0]
    assert run.summary["return_report_last"] == 300.0 and run.summary["episodes_in_window"] == 5
    assert not (d / "metrics.jsonl").exists() and len(run.metrics("episode")) == 20
    c = figures.curve(grouping.group_runs([run])[0])
    assert c is not None and c.median[-1] == pytest.approx(300.0)
    assert c.median[0] == 0.0 and c.steps[-1] == 200_000
    steps = np.array([10.0, 20.0, 30.0, 40.0])
    values = np.array([1.0, 2.0, 3.0, 4.0])
    got = figures.running_mean(steps, values, np.array([5.0, 20.0, 40.0, 100.0]), window=25)
    np.testing.assert_allclose(got, [np.nan, 1.5, 3.0, np.nan])


def test_window_flag_recomputes_the_last_window_from_the_metrics(tmp_path):
    # summarised over the last 50k steps (5 late episodes of 300); over the last 20k the same
    # run has 2 episodes, all late; over the last 100k, 5 late and 5 early (0) ones
    write_run(tmp_path, "r", late={"task": 400.0, "action": -100.0}, gz=True)
    assert grouping.load_runs(tmp_path)[0].summary["return_report_last"] == 300.0
    short = grouping.load_runs(tmp_path, window=20_000)[0]
    assert short.summary["episodes_in_window"] == 2 and short.summary["window"] == 20_000
    assert short.summary["return_report_last"] == 300.0
    long = grouping.load_runs(tmp_path, window=100_000)[0]
    assert long.summary["episodes_in_window"] == 10
    assert long.summary["return_report_last"] == 150.0 and long.summary["term/task_last"] == 200.0
    assert long.settings["summary_window"] == 100_000  # curves and table captions follow it
    assert long.summary["switch_step"] is None and long.summary["algo"] == "rc_td3"  # kept
    written = report.main(
        report.ReportArgs(
            runs=str(tmp_path), out=str(tmp_path / "out"), figures=False, window=100_000
        )
    )
    assert "the last-100k-steps means" in written["all_configs"]
    assert "| RC-TD3 | 1 | 150.0 |" in written["runs"]
    assert "td3_dm" not in written  # an RC run alone: no RC-vs-baseline table
    with pytest.raises(SystemExit, match="--window must be a positive"):
        report.main(report.ReportArgs(runs=str(tmp_path), out=str(tmp_path / "o2"), window=0))


def test_curve_median_and_interquartile_band_over_seeds(tmp_path):
    for seed, value in enumerate([100.0, 200.0, 300.0, 400.0], 1):
        write_run(tmp_path, f"s{seed}", seed=seed, late={"task": value, "action": 0.0},
                  switched_at=10_000 * seed)  # fmt: skip
    c = figures.curve(grouping.group_runs(grouping.load_runs(tmp_path))[0])
    assert c is not None
    assert (c.median[-1], c.q25[-1], c.q75[-1]) == (250.0, 175.0, 325.0)
    assert c.switches == (10_000, 20_000, 30_000, 40_000)


def test_seed_curve_weighs_the_terms_of_each_episode(tmp_path):
    # episodes every 10k steps: zero terms until T - 50k, the late terms after it
    write_run(tmp_path, "r", family="robot", env="MobileRobot", w_c=0.5,
              late={"goal": 40.0, "progress": 8.0, "velocity": -1.0, "action": -2.0,
                    "path": -3.0})  # fmt: skip
    run = grouping.load_runs(tmp_path)[0]
    (steps, r_b), (steps_c, r_c) = figures.seed_curves(
        run, [run.spec["base"], run.spec["constraint"]], 50_000
    )
    assert np.array_equal(steps, steps_c)
    assert (
        steps[0] == 10_000 and steps[-1] == 200_000
    )  # the grid points before any episode: left out
    assert r_b[-1] == pytest.approx(40.0 + 0.25 * 8.0) and r_c[-1] == pytest.approx(-6.0)
    assert r_b[0] == 0.0 and r_c[0] == 0.0


def test_term_figures_draw_baseline_and_rc_only(tmp_path):
    for curriculum, reset in (("auto", "none"), ("off", "none"), ("auto", "weights")):
        write_run(tmp_path, f"{curriculum}_{reset}", curriculum=curriculum, reset=reset,
                  switched_at=100_000 if curriculum == "auto" else None)  # fmt: skip
    groups = grouping.group_runs(grouping.load_runs(tmp_path))
    paths = figures.term_figures(groups, tmp_path / "figs")
    assert [p.name for p in paths] == ["terms_rc_td3_finger-spin.png"]
    assert paths[0].read_bytes()[:4] == b"\x89PNG"


def test_fit_loss_curve_leaves_out_the_warm_up(tmp_path):
    d = write_run(tmp_path, "r", total=50_000)
    warm_up = [{"kind": "iteration", "step": s, "phase": 0, "fit_loss": None} for s in (1000, 2000)]
    lines = (d / "metrics.jsonl").read_text()
    (d / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in warm_up) + lines)
    steps, values = figures.fit_loss_curve(grouping.load_runs(tmp_path)[0])
    assert steps.tolist() == [10_000, 20_000, 30_000, 40_000, 50_000]
    assert values.tolist() == [-1.0] * 5


def test_switch_figures_draw_the_auto_switch_groups_only(tmp_path):
    for curriculum, reset, step in (
        ("auto", "none", None),
        ("auto", "weights", None),
        ("off", "none", None),
        ("static", "none", 50_000),
    ):
        write_run(tmp_path, f"{curriculum}_{reset}", curriculum=curriculum, reset=reset,
                  static_step=step, switched_at=50_000 if curriculum != "off" else None)  # fmt: skip
    write_run(tmp_path, "other_task_off", env="walker-run", curriculum="off")
    groups = grouping.group_runs(grouping.load_runs(tmp_path))
    paths = figures.switch_figures(groups, tmp_path / "figs")
    assert [p.name for p in paths] == ["switch_rc_td3_finger-spin.png"]
    assert paths[0].read_bytes()[:4] == b"\x89PNG"


def test_family_lines_keep_the_tasks_of_a_family_apart(tmp_path):
    for env in ("highway", "racetrack"):
        for curriculum in ("auto", "off"):
            write_run(tmp_path, f"{env}_{curriculum}", env=env, family="highway",
                      curriculum=curriculum)  # fmt: skip
    lines = figures.family_lines(grouping.group_runs(grouping.load_runs(tmp_path)), "highway")
    assert sorted(name for _, _, name in lines) == [
        "RC-TD3 (highway)", "RC-TD3 (racetrack)", "TD3 (highway)", "TD3 (racetrack)",
    ]  # fmt: skip
    assert all(len(members) == 1 for members in lines.values())


def test_groups_order_their_runs_by_seed_numerically(tmp_path):
    for seed in (10, 2, 1):
        write_run(tmp_path, f"s{seed}", seed=seed)
    (group,) = grouping.group_runs(grouping.load_runs(tmp_path))
    assert [r.seed for r in group.runs] == [1, 2, 10]


def test_runs_table_has_a_row_per_seed(tmp_path):
    write_run(tmp_path, "rc1", seed=1, switched_at=100_000, late={"task": 500.0, "action": -120.0})
    write_run(tmp_path, "rc2", seed=2, late={"task": 300.0, "action": -50.0})
    write_run(tmp_path, "td3", seed=1, curriculum="off", late={"task": 0.0, "action": -80.0})
    text = tables.runs_table(grouping.group_runs(grouping.load_runs(tmp_path)))
    rows = [line for line in text.splitlines() if line.startswith("| rc_td3")]
    assert rows == [
        "| rc_td3 | finger-spin | – | 1 | TD3 | 1 | -80.0 | 0.0 | -80.0 | – |",
        "| rc_td3 | finger-spin | – | 1 | RC-TD3 | 1 | 380.0 | 500.0 | -120.0 | 100.0 |",
        "| rc_td3 | finger-spin | – | 1 | RC-TD3 | 2 | 250.0 | 300.0 | -50.0 | – |",
    ]
    assert "success rate" not in text and "last 50k steps" in text
    write_run(tmp_path / "robot", "r", env="MobileRobot", family="robot", w_c=0.5, success=True,
              late={"goal": 10.0, "progress": 4.0, "velocity": -1.0, "action": -1.0,
                    "path": -2.0})  # fmt: skip
    text = tables.runs_table(grouping.group_runs(grouping.load_runs(tmp_path / "robot")))
    assert "| success rate |" in text
    assert "| 0.5 | RC-TD3 | 1 | 10.6 | 11.0 | -4.0 | 1.000 | – |"  # report w_c 0.1 in text


def test_switch_table_marks_seeds_that_switched(tmp_path):
    cases = {"finger-spin": [100_000, 120_000, 140_000, 160_000],
             "walker-run": [300_000, 200_000, None, 250_000],
             "walker-stand": [None, 122_000, None, 122_000],
             "fish-swim": [10_000, None, None],
             "cheetah-run": [None, None, None, None]}  # fmt: skip
    for env, steps in cases.items():
        for seed, step in enumerate(steps, 1):
            write_run(tmp_path, f"{env}{seed}", env=env, seed=seed, switched_at=step)
    table = tables.switch_table(grouping.group_runs(grouping.load_runs(tmp_path)))
    assert row_of(table, "task") == ["task", "w_c=1", "paper w_c=1"]
    assert row_of(table, "finger-spin")[1:] == ["130 ± 26", "303 ± 95"]
    assert row_of(table, "walker-run")[1:] == ["250 ± 50 *", "290 ± 48"]
    assert row_of(table, "walker-stand")[1:] == ["122 ± 0 †", "122 ± 11"]
    assert row_of(table, "fish-swim")[1:] == ["10 (1/3)", "265 ± 75 *"]
    assert row_of(table, "cheetah-run")[1:] == ["never (0/4)", "293 ± 33 *"]
    assert tables.switch_mark(2, 4) == " †" and tables.switch_mark(4, 4) == ""


def test_switch_table_keeps_a_ramped_transition_apart_from_the_hard_switch(tmp_path):
    """A ramp acts only after the switch, yet it is another configuration: its switch steps get a
    row of their own (before, the two groups shared a row key and one of them was dropped)."""
    for seed, (hard, ramp) in enumerate([(100_000, 180_000), (120_000, 200_000)], 1):
        write_run(tmp_path, f"hard{seed}", seed=seed, switched_at=hard)
        write_run(tmp_path, f"ramp{seed}", seed=seed, switched_at=ramp, transition="ramp",
                  ramp_steps=100_000)  # fmt: skip
    table = tables.switch_table(grouping.group_runs(grouping.load_runs(tmp_path)))
    assert row_of(table, "finger-spin")[1] == "110 ± 14"
    assert row_of(table, "finger-spin (ramp 100k)")[1] == "190 ± 14"


def test_a_decomposed_critic_is_its_own_row_and_old_runs_read_as_scalar(tmp_path):
    for seed, (scalar, split) in enumerate([(100_000, 150_000), (120_000, 170_000)], 1):
        write_run(tmp_path, f"scalar{seed}", seed=seed, switched_at=scalar)  # no critic key
        write_run(tmp_path, f"split{seed}", seed=seed, switched_at=split, critic="decomposed",
                  head_loss="sum")  # fmt: skip
    write_run(
        tmp_path, "ranged", seed=1, switched_at=90_000, critic="decomposed", head_loss="range"
    )
    write_run(tmp_path, "own", seed=1, switched_at=80_000, critic="decomposed-separate",
              head_loss="sum")  # fmt: skip
    groups = grouping.group_runs(grouping.load_runs(tmp_path))
    assert len(groups) == 4
    table = tables.switch_table(groups)
    assert row_of(table, "finger-spin")[1] == "110 ± 14"
    assert row_of(table, "finger-spin (decomposed critic)")[1] == "160 ± 14"
    assert row_of(table, "finger-spin (decomposed critic, head loss range)")[1].startswith("90")
    assert row_of(table, "finger-spin (decomposed critic, separate layers)")[1].startswith("80")


def test_switch_table_counts_the_seeds_that_switched_only_at_their_deadline(tmp_path):
    for seed, step in enumerate([60_000, 100_000, 100_000], 1):
        d = write_run(tmp_path, f"d{seed}", seed=seed, switched_at=step, switch_deadline=100_000)
        summary = json.loads((d / "summary.json").read_text())
        summary["switch_cause"] = "rule" if step < 100_000 else "deadline"
        (d / "summary.json").write_text(json.dumps(summary))
    table = tables.switch_table(grouping.group_runs(grouping.load_runs(tmp_path)))
    assert row_of(table, "finger-spin (deadline T/2)")[1] == "87 ± 23 (2 at the deadline)"


def test_normalisation_bounds_from_the_spec():
    dmc, robot = scores.recorded_bounds(DMC_SPEC), scores.recorded_bounds(ROBOT_SPEC)
    assert scores.return_bounds(DMC_SPEC, dmc, 1000) == (-1000.0, 1000.0)
    assert scores.normalise(0.0, (-1000.0, 1000.0)) == 0.5
    assert scores.return_bounds(ROBOT_SPEC, robot, 300) == pytest.approx((-165.0, 265.0))
    assert scores.return_bounds(ROBOT_SPEC, robot, 100) == pytest.approx((-55.0, 155.0))
    pusht = pusht_rewards.spec().to_json()
    assert scores.return_bounds(pusht, scores.recorded_bounds(pusht), 300) == (-600.0, 400.0)
    # the report weight, not the training weight, sets the bounds
    assert scores.return_bounds({**DMC_SPEC, "w_c": 0.0}, dmc, 1000) == (-1000.0, 1000.0)
    assert scores.return_bounds({**DMC_SPEC, "report_w_c": 0.5}, dmc, 1000) == (-500.0, 1000.0)
    assert scores.return_bounds(DMC_SPEC, {}, 1000) is None
    # a term without bounds counts only where it has a weight
    assert scores.return_bounds(DMC_SPEC, {"task": dmc["task"]}, 1000) is None
    assert scores.return_bounds({**DMC_SPEC, "report_w_c": 0.0}, {"task": dmc["task"]}, 10) == (
        0.0,
        10.0,
    )


def test_bounds_of_old_records_come_from_the_registered_env():
    old = {k: DMC_SPEC[k] for k in OLD_KEYS}
    assert scores.recorded_bounds(old) is None
    assert scores.recorded_bounds({**DMC_SPEC, "bounds": {}}) == {}
    bounds = scores.registered_bounds("rc_envs/finger-spin-v0", {})
    assert bounds == scores.recorded_bounds(DMC_SPEC)
    robot = scores.registered_bounds("rc_envs/MobileRobot-v0", {"time_limit": 50})
    assert robot == scores.recorded_bounds(ROBOT_SPEC)
    assert scores.registered_bounds("rc_envs/NoSuchEnv-v0", {}) == {}
    assert scores.registered_bounds("no_such_module:Env-v0", {}) == {}


@pytest.mark.parametrize("record", ["new", "old"])
def test_report_normalises_old_and_new_records_alike(tmp_path, record):
    d = write_run(tmp_path, "a", late={"task": 500.0, "action": -100.0}, total=200_000)
    if record == "old":
        config = json.loads((d / "config.json").read_text())
        config["reward_spec"] = {k: DMC_SPEC[k] for k in OLD_KEYS}
        (d / "config.json").write_text(json.dumps(config))
    (group,) = grouping.group_runs(grouping.load_runs(tmp_path))
    assert group.normalised()(group.runs[0]) == pytest.approx((400 + 1000) / 2000)
    # a record that declares no bounds has no normalised value, whatever the env declares now
    config = json.loads((d / "config.json").read_text())
    config["reward_spec"] = {**DMC_SPEC, "bounds": {}}
    (d / "config.json").write_text(json.dumps(config))
    assert grouping.group_runs(grouping.load_runs(tmp_path))[0].normalised() is None


def test_normalisation_ranges_follow_the_envs():
    from rc_envs.robot import env as robot_env

    assert scores.EPISODE_STEPS["robot"] == robot_env.MAX_EPISODE_STEPS
    assert scores.recorded_bounds(ROBOT_SPEC)["goal"].high == robot_rewards.GOAL_REWARD
    assert robot_rewards.spec(0.5).report_w_c == ROBOT_SPEC["report_w_c"]


def test_family_table_derives_r_b_and_r_c_from_the_terms(tmp_path):
    late = {"goal": 50.0, "progress": 40.0, "velocity": 100.0, "action": -20.0, "path": 10.0}
    for seed in (1, 2):
        write_run(tmp_path, f"rc{seed}", env="MobileRobot", family="robot", w_c=0.5, seed=seed,
                  late=late, success=seed == 1, switched_at=150_000, total=300_000)  # fmt: skip
        write_run(tmp_path, f"off{seed}", env="MobileRobot", family="robot", w_c=0.5, seed=seed,
                  late=late, success=False, curriculum="off", total=300_000)  # fmt: skip
    table = tables.family_table(grouping.group_runs(grouping.load_runs(tmp_path)), "robot")
    assert "r_b = the base group alone (goal + 0.25 progress)" in table
    assert "r_c = the constraint terms (velocity + action + path, before w_c)" in table
    # report return = 50 + 0.25 * 40 + 0.1 * (100 - 20 + 10) = 69; r_b = 60; r_c = 90
    rc = row_of(table, "MobileRobot | RC-TD3")
    assert rc[3:10] == ["0.5", "2", "69.0 ± 0.0", "60.0 ± 0.0", "90.0 ± 0.0", "0.500 ± 0.707",
                       f"{(69 + 165) / 430:.3f} ± 0.000"]  # fmt: skip
    assert rc[10] == "150 ± 0"
    assert row_of(table, "MobileRobot | TD3")[8] == "0.000 ± 0.000"
    assert "| RC-TD3 | 150 ± 0 | 170 ± 44 |" in table  # pooled over w_c, beside the paper's


def test_main_writes_tables_figures_and_report(tmp_path, capsys):
    runs = tmp_path / "runs"
    dmc_pair(runs, "finger-spin", 1.0, base=[-80, -70], rc=[500, 520], total=100_000)
    dmc_pair(runs, "walker-run", 1.0, base=[-60, -50], rc=[200, 150], total=100_000)
    for curriculum in ("auto", "off"):
        write_run(runs, f"robot_{curriculum}", env="MobileRobot", family="robot", w_c=0.2,
                  curriculum=curriculum, success=True, total=60_000,
                  late={"goal": 100.0, "progress": 50.0, "velocity": 1.0, "action": 1.0,
                        "path": 1.0})  # fmt: skip
    out = tmp_path / "out"
    written = report.main(tyro.cli(report.ReportArgs, args=[str(runs), "--out", str(out)]))
    stdout = capsys.readouterr().out
    assert "10 runs in 6 configurations" in stdout
    assert {"td3_dm", "switch_steps", "robot", "all_configs"} <= set(written)
    for name, text in written.items():
        assert (out / "tables" / f"{name}.md").read_text() == f"# {report.TITLES[name]}\n\n{text}"
    pngs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert pngs == [
        "curves_rc_td3_MobileRobot.png", "curves_rc_td3_finger-spin.png",
        "curves_rc_td3_walker-run.png", "robot.png", "scatter_rc_td3_dmc.png",
        "switch_rc_td3_MobileRobot.png", "switch_rc_td3_finger-spin.png",
        "switch_rc_td3_walker-run.png", "terms_rc_td3_MobileRobot.png",
        "terms_rc_td3_finger-spin.png", "terms_rc_td3_walker-run.png",
    ]  # fmt: skip
    for png in pngs:
        data = (out / "figures" / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    doc = (out / "report.md").read_text()
    assert "](figures/scatter_rc_td3_dmc.png)" in doc and written["td3_dm"] in doc
    # the flag spelling and no figures
    report.main(tyro.cli(report.ReportArgs, args=["--runs-dir", str(runs), "--out",
                                                 str(tmp_path / "o2"), "--no-figures"]))  # fmt: skip
    assert not (tmp_path / "o2" / "figures").exists()


def test_tables_are_reproducible_byte_for_byte(tmp_path):
    runs = tmp_path / "runs"
    dmc_pair(runs, "finger-spin", 0.5, base=[-80, -70], rc=[500, 520], total=60_000)
    dmc_pair(runs, "cartpole-swingup", 0.5, base=[60, 70], rc=[50, 52], total=60_000)
    outputs = []
    for name in ("a", "b"):
        report.main(report.ReportArgs(runs=str(runs), out=str(tmp_path / name), figures=False,
                                      bootstrap_reps=50))  # fmt: skip
        outputs.append({p.name: p.read_bytes() for p in (tmp_path / name).rglob("*.md")})
    assert outputs[0] == outputs[1] and len(outputs[0]) >= 4


def test_quote_in_replaces_the_quoted_tables_with_their_new_bodies(tmp_path, capsys):
    runs, out = tmp_path / "runs", tmp_path / "out"
    dmc_pair(runs, "finger-spin", 1.0, base=[-80, -70], rc=[500, 520], total=60_000)
    first = report.main(report.ReportArgs(runs=str(runs), out=str(out), figures=False))
    page = tmp_path / "README.md"
    page.write_text(f"# Results\n\nOurs:\n\n{first['td3_dm']}\n\nText after.\n")
    dmc_pair(runs, "walker-run", 1.0, base=[-60, -50], rc=[200, 150], total=60_000)
    capsys.readouterr()
    second = report.main(report.ReportArgs(runs=str(runs), out=str(out), figures=False,
                                           quote_in=str(page)))  # fmt: skip
    assert second["td3_dm"] != first["td3_dm"] and "walker-run" in second["td3_dm"]
    assert page.read_text() == f"# Results\n\nOurs:\n\n{second['td3_dm']}\n\nText after.\n"
    stdout = capsys.readouterr().out
    assert f"requoted the changed tables in {page}" in stdout
    assert "does not quote tables/switch_steps.md" in stdout  # never quoted: named, not added
    assert "tables/td3_dm.md" not in stdout.split("does not quote", 1)[1]


def test_aggregate_iqm_and_probability_of_improvement(tmp_path):
    pytest.importorskip("rliable")
    from rliable import metrics

    rng = np.random.default_rng(0)
    base, rc = rng.uniform(0.2, 0.4, (4, 6)), rng.uniform(0.5, 0.7, (4, 6))
    agg = aggregate.aggregate(base, rc, reps=200, seed=3)
    assert agg.improvement[0] > 0.9 and agg.improvement[1] > 0.9
    assert agg.iqm_baseline[1] <= agg.iqm_baseline[0] <= agg.iqm_baseline[2] < agg.iqm_rc[1]
    assert agg == aggregate.aggregate(base, rc, reps=200, seed=3)
    ties = rng.integers(0, 3, (4, 6)).astype(float), rng.integers(0, 3, (3, 6)).astype(float)
    assert aggregate.probability_of_improvement(*ties) == pytest.approx(
        metrics.probability_of_improvement(*ties)
    )
    runs = tmp_path / "runs"
    for i, env in enumerate(["finger-spin", "walker-run", "cheetah-run"]):
        dmc_pair(runs, env, 1.0, base=[-100 + i, -90, -95], rc=[400, 410 + i, 420], total=60_000)
    table = aggregate.aggregate_table(
        grouping.group_runs(grouping.load_runs(runs)), reps=100, seed=0
    )
    row = row_of(table, "dmc")
    assert row[1:6] == ["RC-TD3 vs TD3", "–", "1", "3", "3 / 3"]
    assert row[8] == "1.000 [1.000, 1.000]"
    iqm_rc = float(row[7].split()[0])
    assert iqm_rc == pytest.approx((410 + 1000) / 2000, abs=0.01)
    # one seed a side: no interval to bootstrap, so no row (and no table without other rows)
    single = tmp_path / "single"
    dmc_pair(single, "finger-spin", 1.0, base=[-100], rc=[400], total=60_000)
    assert (
        aggregate.aggregate_table(grouping.group_runs(grouping.load_runs(single)), 100, 0) is None
    )


def test_report_works_without_rliable(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "rliable", None)  # import rliable now raises ImportError
    dmc_pair(tmp_path / "runs", "finger-spin", 1.0, base=[-80, -70], rc=[500, 520], total=60_000)
    written = report.main(
        report.ReportArgs(runs=str(tmp_path / "runs"), out=str(tmp_path / "out"), figures=False)
    )
    assert "aggregate" not in written and "td3_dm" in written
    assert "aggregate skipped: rliable is not installed" in capsys.readouterr().out


def test_report_without_runs_fails_clearly(tmp_path):
    (tmp_path / "unfinished").mkdir()
    (tmp_path / "unfinished" / "config.json").write_text("{}")
    with pytest.raises(SystemExit, match="no finished runs"):
        report.main(report.ReportArgs(runs=str(tmp_path), out=str(tmp_path / "out")))


# ----------------------------------------------------------------------------- the paper's data

CELL = re.compile(r"^(?:\\(underline|textbf)\{)?(-?\d+) ± (\d+)\}?\s*([*†])?$")


def latex_rows(tex: str, label: str) -> list[tuple[str, list[tuple[int, int, str, str]]]]:
    """(task, [(mean, std, mark, switch mark)]) of the body of the table labelled ``label``."""
    end = tex.index(f"\\label{{{label}}}")
    start = tex.rindex("\\begin{tabular}", 0, end)
    body = tex[start : tex.index("\\end{tabular}", start)]
    body = body.split("\\midrule")[1].split("\\bottomrule")[0]
    rows = []
    for line in (r.strip() for r in body.split("\\\\")):
        if line:
            task, *cells = (c.strip() for c in line.split("&"))
            parsed = [CELL.match(c) for c in cells]
            assert all(parsed), cells
            rows.append(
                (
                    task.replace("\\_", "_"),
                    [(int(m[2]), int(m[3]), m[1] or "", m[4] or "") for m in parsed],
                )
            )
    return rows


@pytest.fixture(scope="module")
def tex() -> str:
    if not TEX.exists():
        pytest.skip(f"the paper's LaTeX source is not at {TEX} (the shared folder beside the repo)")
    return TEX.read_text(encoding="utf-8")


@pytest.mark.parametrize(
    ("label", "algo", "w_cs"),
    [("tab:td3_dm", "rc_td3", (0.0, 0.5, 1.0)), ("tab:sac_dm", "rc_sac", (0.5, 1.0))],
)
def test_paper_returns_match_the_latex(tex, label, algo, w_cs):
    rows = latex_rows(tex, label)
    assert len(rows) == 15 and set(paper_results.DM_RETURNS[algo]) == {t for t, _ in rows}
    for task, cells in rows:
        data = paper_results.DM_RETURNS[algo][task]
        assert sorted(data) == list(w_cs)
        for i, w in enumerate(w_cs):
            base, rc = cells[2 * i], cells[2 * i + 1]
            assert data[w] == ((base[0], base[1]), (rc[0], rc[1])), (task, w)
            # the marking rule reproduces the paper's marks, except on its one rounded tie
            if base[0] != rc[0]:
                got = tables.marks(*(grouping.Stat(m, s, 4) for m, s, _, _ in (base, rc)))
                latex = tuple({"underline": "u", "textbf": "b"}.get(c[2], "") for c in (base, rc))
                assert got == latex, (task, w)


def test_paper_switch_steps_match_the_latex(tex):
    rows = latex_rows(tex, "tab:autoswitch")
    data = paper_results.SWITCH_STEPS_K["rc_td3"]
    assert len(rows) == 15 and set(data) == {t for t, _ in rows}
    seeds = {"": 4, "*": 3, "†": 2}
    for task, cells in rows:
        for w, (mean, std, _, mark) in zip((0.0, 0.5, 1.0), cells, strict=True):
            assert data[task][w] == (mean, std, seeds[mark]), (task, w)


def test_family_caption_names_each_tasks_terms_where_the_specs_differ(tmp_path):
    late = {"goal": 50.0, "progress": 40.0, "velocity": 100.0, "action": -20.0, "path": 10.0}
    write_run(tmp_path, "a", env="MobileRobot", family="robot", late=late, total=300_000)
    other = {**ROBOT_SPEC, "base": {"goal": 1.0}, "constraint": {"action": 1.0}}
    d = write_run(tmp_path, "b", env="OtherRobot", family="robot", late=late, total=300_000)
    config = json.loads((d / "config.json").read_text())
    (d / "config.json").write_text(json.dumps({**config, "reward_spec": other}))
    table = tables.family_table(grouping.group_runs(grouping.load_runs(tmp_path)), "robot")
    assert (
        "r_b = the base group alone (MobileRobot: goal + 0.25 progress; OtherRobot: goal)" in table
    )
    assert "(MobileRobot: velocity + action + path; OtherRobot: action, before w_c)" in table


def test_transitions_rules_and_base_only_runs_get_their_own_groups_and_labels(tmp_path):
    """Runs from before the switch rules and ramps (no such keys) group with the paper rule and a
    hard switch; a ramp, a scale-free rule and a static switch beyond the budget are labelled."""
    write_run(tmp_path, "old", switched_at=30_000)  # no switch_rule / transition keys
    write_run(tmp_path, "paper", seed=2, switched_at=40_000, switch_rule="paper", transition="hard",
              ramp_steps=None, switch_fraction=None, switch_deadline=None)  # fmt: skip
    write_run(tmp_path, "deadline", switched_at=100_000, switch_deadline=100_000)
    write_run(tmp_path, "ramp", switched_at=30_000, transition="ramp", ramp_steps=100_000)
    write_run(tmp_path, "scale", switched_at=30_000, switch_rule="scale-free",
              switch_threshold=None, switch_fraction=0.05, switch_margin=50.0,
              base_value_range=[0.0, 1000.0])  # fmt: skip
    write_run(tmp_path, "base", curriculum="static", static_step=10**9)
    groups = grouping.group_runs(grouping.load_runs(tmp_path))
    assert sorted(len(g.runs) for g in groups) == [1, 1, 1, 1, 2]  # old + paper: one group
    labels = grouping.partitions(groups)[("rc_td3", "dmc")]
    assert sorted(labels.variant(g) for g in groups) == [
        "RC-TD3 (switch_rule=paper, switch_threshold=-50.0)",
        "RC-TD3 (switch_rule=scale-free, switch_fraction=0.05)",
        "RC-TD3, deadline T/2 (switch_rule=paper, switch_threshold=-50.0)",
        "RC-TD3, ramp 100k (switch_rule=paper, switch_threshold=-50.0)",
        "TD3 on r_b",
    ]


def test_scatter_draws_a_panel_only_where_two_tasks_share_a_w_c(tmp_path):
    """Two tasks at different w_c give no point to compare across tasks, so no scatter; a second
    task at one of them gives a figure with that panel alone."""
    dmc_pair(tmp_path, "finger-spin", 1.0, base=[-60, -50], rc=[200, 150])
    dmc_pair(tmp_path, "walker-run", 0.5, base=[-30, -20], rc=[100, 90])
    groups = grouping.group_runs(grouping.load_runs(tmp_path))
    assert figures.scatter_figures(groups, tmp_path / "figures") == []
    dmc_pair(tmp_path, "cheetah-run", 1.0, base=[-40, -45], rc=[10, 20])
    groups = grouping.group_runs(grouping.load_runs(tmp_path))
    (path,) = figures.scatter_figures(groups, tmp_path / "figures")
    assert path.name == "scatter_rc_td3_dmc.png" and path.stat().st_size > 5000
    one_panel = int.from_bytes(path.read_bytes()[16:20], "big")  # the PNG's width
    dmc_pair(tmp_path, "cheetah-run", 0.5, base=[-40, -45], rc=[10, 20])
    groups = grouping.group_runs(grouping.load_runs(tmp_path))
    (path,) = figures.scatter_figures(groups, tmp_path / "figures")
    assert int.from_bytes(path.read_bytes()[16:20], "big") > 1.5 * one_panel


def test_settings_label_what_differs_within_a_task_not_between_tasks(tmp_path):
    """Two tasks of one family, each with a budget and patience of its own: no label names them;
    a budget that differs within one task still labels its runs."""
    for seed in (1, 2):
        for curriculum in ("auto", "off"):
            write_run(tmp_path, f"a_{curriculum}_{seed}", env="finger-spin", seed=seed,
                      curriculum=curriculum, total=200_000, switch_patience=5)  # fmt: skip
            write_run(tmp_path, f"b_{curriculum}_{seed}", env="walker-run", seed=seed,
                      curriculum=curriculum, total=300_000, switch_patience=20)  # fmt: skip
    groups = grouping.group_runs(grouping.load_runs(tmp_path))
    labels = grouping.partitions(groups)[("rc_td3", "dmc")]
    assert labels.varying == ["curriculum"]
    assert sorted(labels.row(g) for g in groups) == ["finger-spin"] * 2 + ["walker-run"] * 2
    write_run(tmp_path, "a_auto_3", env="finger-spin", seed=3, total=400_000, switch_patience=5)
    groups = grouping.group_runs(grouping.load_runs(tmp_path))
    labels = grouping.partitions(groups)[("rc_td3", "dmc")]
    assert labels.varying == ["curriculum", "total_timesteps"]
    assert sorted(labels.context(g) for g in groups if g.env_id.endswith("finger-spin-v0")) == [
        "total_timesteps=200000", "total_timesteps=200000", "total_timesteps=400000",
    ]  # fmt: skip


def test_runs_without_an_env_kwarg_take_the_envs_default_and_subsets_get_a_figure(tmp_path):
    """The robot's base_terms defaults to "gp": TD3 on r_gp given explicitly and the runs given
    nothing share one partition and figure; other subsets are variants beside them; the platform
    a run was made on does not split a configuration."""
    robot = {"env": "MobileRobot", "family": "robot", "w_c": 0.5, "success": True}
    robot["late"] = {"goal": 100.0, "progress": 8.0, "velocity": -5.0, "action": -2.0, "path": -1.0}
    for seed in (1, 2):
        platform = {"cpu": f"cpu {seed}", "isa": ["avx2"]}
        write_run(tmp_path, f"off_{seed}", seed=seed, curriculum="off", platform=platform, **robot)
        for subset in ("gp", "gpv"):
            write_run(tmp_path, f"{subset}_{seed}", seed=seed, curriculum="static",
                      static_step=10**9, env_kwargs={"base_terms": subset}, **robot)  # fmt: skip
    runs = grouping.load_runs(tmp_path)
    assert {r.settings["env_kwargs.base_terms"] for r in runs} == {"gp", "gpv"}
    groups = grouping.group_runs(runs)
    assert sorted(len(g.runs) for g in groups) == [2, 2, 2]
    labels = grouping.partitions(groups)[("rc_td3", "robot")]
    assert sorted((labels.variant(g), labels.context(g)) for g in groups) == [
        ("TD3", ""), ("TD3 on r_gp", ""), ("TD3 on r_gpv", ""),
    ]  # fmt: skip
    (path,) = figures.subset_figures(groups, tmp_path / "figures")
    assert path.name == "subsets_rc_td3_MobileRobot.png" and path.stat().st_size > 10_000
    assert figures.subset_figures([g for g in groups if not g.never_switches], tmp_path) == []


def test_switch_cells_keep_steps_that_are_not_whole_thousands():
    assert tables.switch_cell([2250.0], 1) == "2.2"  # all_configs shows 2.2 too, not "2"
    assert tables.switch_cell([48_000.0, 44_000.0], 2) == "46 ± 3"


def test_figure_titles_wrap_to_the_figure_width():
    from matplotlib.figure import Figure

    from rc_agents.experiments import figures

    fig = Figure(figsize=(4.6, 3.2))
    long = "rc_td3 MobileRobot (env_kwargs.base_terms=gpv, total_timesteps=300000): the fit loss"
    figures._suptitle(fig, long, fontsize=10)
    lines = fig.get_suptitle().split("\n")
    assert len(lines) > 1 and all(len(line) <= 55 for line in lines)
    assert " ".join(lines) == long


def test_task_names_drop_the_namespace_the_module_and_the_version():
    assert grouping.task_name("rc_envs/finger-spin-v0") == "finger-spin"
    assert grouping.task_name("my_envs:PendulumTerms-v0") == "PendulumTerms"
    assert grouping.task_name("pkg.mod:ns/Task-v3") == "Task"
    assert grouping.task_name("Plain") == "Plain"


def test_switch_table_says_why_a_run_never_switched(tmp_path):
    write_run(tmp_path, "a1", seed=1, switched_at=100_000)
    write_run(tmp_path, "a2", seed=2, notes=["--switch-patience 20 needs 20 ... never fire"])
    write_run(tmp_path, "a3", seed=3)
    table = tables.switch_table(grouping.group_runs(grouping.load_runs(tmp_path)))
    assert "Never switched:" in table
    assert "- `a2`: --switch-patience 20 needs 20 ... never fire" in table
    assert "- `a3`: " in table and "`a1`" not in table


def test_a_variant_has_one_colour_in_every_figure_and_its_seeds_shades_of_it(tmp_path):
    dmc_pair(tmp_path, "finger-spin", 1.0, base=[-80, -81], rc=[300, 320])
    for seed in (1, 2):
        write_run(tmp_path, f"ramp_{seed}", seed=seed, transition="ramp", ramp_steps=100_000,
                  switched_at=40_000)  # fmt: skip
    ((_, labels),) = grouping.partitions(grouping.group_runs(grouping.load_runs(tmp_path))).items()
    colours = figures.variant_colours(labels, "rc_envs/finger-spin-v0", "")
    assert colours == {"TD3": "C0", "RC-TD3": "C1", "RC-TD3, ramp 100k": "C2"}
    shades = [figures.seed_colour("C1", k) for k in range(4)]
    assert shades[0] == pytest.approx(figures.to_rgb("C1")) and len(set(shades)) == 4
