"""The per-window table of a run's episodes (``rc_agents.experiments.windows``)."""

from __future__ import annotations

import gzip
import json

import pytest

from rc_agents import rc_td3
from rc_agents.experiments.windows import WindowsArgs, main, window_table
from rc_agents.runlog import read_metrics
from tests.agents.toy_envs import PENDULUM

SPEC = {"terms": ["goal", "progress", "action"], "w_c": 0.5}


def write_run(root, name, episodes, *, iterations=(), total=300, gz=False, **config):
    """A run folder: config.json and the metrics log of ``episodes`` and ``iterations``."""
    d = root / name
    d.mkdir()
    cfg = {"total_timesteps": total, "seed": 1, "curriculum": "auto", "reward_spec": SPEC}
    (d / "config.json").write_text(json.dumps({**cfg, **config}))
    records = [{"kind": "episode", **e} for e in episodes]
    records += [{"kind": "iteration", **r} for r in iterations]
    text = "".join(json.dumps(r) + "\n" for r in records)
    if gz:
        with gzip.open(d / "metrics.jsonl.gz", "wt") as f:
            f.write(text)
    else:
        (d / "metrics.jsonl").write_text(text)
    return d


def episode(step, goal=0.0, progress=0.0, action=0.0, outcome="collision", base=None):
    return {
        "step": step, "length": 10, "return": goal + progress, "return_report": goal,
        "return_base": goal + 0.25 * progress if base is None else base, "term/goal": goal,
        "term/progress": progress, "term/action": action, "outcome": outcome,
        "is_success": outcome == "goal",
    }  # fmt: skip


def test_cells_are_the_means_of_the_episodes_that_ended_in_each_window(tmp_path):
    run = write_run(
        tmp_path,
        "r1",
        [
            episode(50, progress=4.0),
            episode(100, goal=100.0, outcome="goal"),  # step 100 closes the first window
            episode(101, progress=8.0, outcome="timeout"),
            episode(250, goal=100.0, progress=2.0, outcome="goal"),
        ],
    )
    args = WindowsArgs(
        runs=[str(run)], width=100, show=["goal+0.25*progress", "success", "outcome=timeout"]
    )
    lines = window_table(args).splitlines()
    assert lines[0] == "| name | 0–0.1k | 0.1–0.2k | 0.2–0.3k |"
    # r_gp (1 + 100) / 2; one success in two; no timeout
    assert lines[2] == "| r1 | 50.5 / 0.50 / 0.00 | 2.0 / 0.00 / 1.00 | 100.5 / 1.00 / 0.00 |"
    assert "goal+0.25*progress / success / outcome=timeout" in lines[-1]
    # --stop ends the last window, however wide the others are
    clipped = window_table(WindowsArgs(runs=[str(run)], width=200, stop=240, show=["report"]))
    assert clipped.splitlines()[0] == "| name | 0–0.2k | 0.2–0.24k |"
    assert clipped.splitlines()[2] == "| r1 | 33.3 | – |"  # the episode at 250 is past --stop


def test_labels_switch_columns_and_runs_of_different_length(tmp_path):
    iterations = [
        {"step": 100, "iteration": 1, "below": 0, "switch_step": None},
        {"step": 200, "iteration": 2, "below": 1, "switch_step": None},
        {"step": 300, "iteration": 3, "below": 2, "switch_step": 300},
    ]
    a = write_run(
        tmp_path, "a", [episode(150, goal=100.0)], iterations=iterations, gz=True,
        env_kwargs={"base_terms": "gpv"},
    )  # fmt: skip
    b = write_run(tmp_path, "b", [episode(90, progress=2.0)], total=100, env_kwargs={}, seed=2)
    table = window_table(
        WindowsArgs(
            runs=[str(a), str(b)],
            width=100,
            show=["base"],
            switch=True,
            label=["env_kwargs.base_terms", "seed"],
        )  # fmt: skip
    )
    lines = table.splitlines()
    assert lines[0] == (
        "| env_kwargs.base_terms | seed | switch | first J < Γ | 0–0.1k | 0.1–0.2k | 0.2–0.3k |"
    )
    assert lines[2] == "| gpv | 1 | 0.3k | 0.2k | – | 100.0 | – |"
    assert lines[3] == "| – | 2 | – | – | 0.5 | – | – |"  # b has no base_terms and ended at 100


def test_windows_from_each_runs_switch_with_the_fit_loss_of_its_checks(tmp_path):
    def checks(switch):
        return [
            {"step": s, "iteration": s // 100, "below": 0, "fit_loss": -s / 100,
             "switch_step": switch if s >= switch else None}
            for s in range(100, 700, 100)
        ]  # fmt: skip

    early = write_run(tmp_path, "early", [episode(150, progress=4.0), episode(350, progress=8.0)],
                      iterations=checks(200), total=600)  # fmt: skip
    late = write_run(tmp_path, "late", [episode(350, progress=12.0)], iterations=checks(400),
                     total=600)  # fmt: skip
    args = WindowsArgs(runs=[str(early), str(late)], from_switch=True, start=-200, stop=200,
                       width=200, show=["base", "fit_loss"])  # fmt: skip
    lines = window_table(args).splitlines()
    assert lines[0] == "| name | −0.2–0k | 0–0.2k |"
    # early: (0, 200] before its switch at 200, (200, 400] after; late: (200, 400], (400, 600]
    assert lines[2] == "| early | 1.0 / -1.5 | 2.0 / -3.5 |"
    assert lines[3] == "| late | 3.0 / -3.5 | – / -5.5 |"
    assert "(fit_loss: the checks)" in lines[-1] and "from each run's switch" in lines[-1]
    off = write_run(tmp_path, "off", [episode(10)], curriculum="off")
    with pytest.raises(ValueError, match="these runs did not switch: .*off"):
        window_table(WindowsArgs(runs=[str(early), str(off)], from_switch=True))


def test_mean_folds_the_runs_of_a_label_into_mean_and_std(tmp_path):
    def checks(switch):
        return [{"step": 100, "iteration": 1, "below": 1, "switch_step": switch}]

    a = write_run(tmp_path, "a", [episode(50, progress=4.0), episode(150, goal=100.0, outcome="goal")],
                  iterations=checks(100))  # fmt: skip
    b = write_run(tmp_path, "b", [episode(60, progress=8.0)], iterations=checks(None), seed=2)
    c = write_run(tmp_path, "c", [episode(70, progress=40.0)], curriculum="off", seed=3)
    args = WindowsArgs(runs=[str(a), str(c), str(b)], width=100, stop=200, show=["base", "success"],
                       label=["curriculum"], mean=True, switch=True)  # fmt: skip
    lines = window_table(args).splitlines()
    assert lines[0] == "| curriculum | runs | switch | first J < Γ | 0–0.1k | 0.1–0.2k |"
    # auto: r_b 1 and 2 over the first window (std 0.71), only a has an episode in the second;
    # one of its two runs switched, both were below Γ at 100
    assert (
        lines[2]
        == "| auto | 2 | 0.1k (1/2) | 0.1 ± 0k | 1.5 ± 0.7 / 0.00 ± 0.00 | 100.0 / 1.00 (1/2) |"
    )
    assert lines[3] == "| off | 1 | – | – | 10.0 / 0.00 | – |"
    assert len(lines) == 6 and lines[-1].endswith("mean ± std over each row's runs.")


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"show": ["speed"]}, "no term 'speed'"),
        ({"show": ["2*"]}, "not return, report"),
        ({"show": ["1e*goal"]}, "'1e' is not a number"),
        ({"show": []}, "one or more quantities"),
        ({"width": 0}, "--width must be positive"),
        ({"width": 2.5}, "--width must be an integer"),
        ({"start": -100}, "before the run's first step"),
        ({"start": 100, "stop": 100}, "--stop 100 must lie after --start 100"),
        ({"label": ["switch_rule"]}, "no run's config.json has that key"),
        ({"runs": []}, "name one or more run directories"),
    ],
)
def test_bad_flags_raise_one_clear_error(tmp_path, kwargs, message):
    run = write_run(tmp_path, "r", [episode(10)])
    with pytest.raises(ValueError, match=message):
        window_table(WindowsArgs(**{"runs": [str(run)], **kwargs}))


def test_a_folder_that_is_not_a_run_exits_with_the_reason(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    with pytest.raises(SystemExit, match="not a run directory"):
        main(WindowsArgs(runs=[str(tmp_path / "empty")]))
    (tmp_path / "empty" / "config.json").write_text("{}")
    with pytest.raises(SystemExit, match="has no metrics.jsonl"):
        main(WindowsArgs(runs=[str(tmp_path / "empty")]))


def test_a_real_run_reads_back_as_the_summary_of_its_last_window(tmp_path, capsys):
    args = rc_td3.Args(
        env_id=PENDULUM, total_timesteps=1200, steps_per_iter=200, learning_starts=200,
        batch_size=32, switch_threshold=1e9, switch_patience=2, eval_every=0,
        runs_dir=str(tmp_path), run_name="run", progress=False, summary_window=600,
    )  # fmt: skip
    summary = rc_td3.main(args)
    run = tmp_path / "run"
    main(WindowsArgs(runs=[str(run)], width=600, show=["report", "base", "length"], switch=True))
    row = capsys.readouterr().out.splitlines()[2].split(" | ")
    last = [e for e in read_metrics(run, "episode") if e["step"] > 600]
    assert row[1] == f"{summary['switch_step'] / 1000:g}k"
    assert row[-1].rstrip(" |") == (
        f"{summary['return_report_last']:.1f} / {summary['return_base_last']:.1f} / "
        f"{sum(e['length'] for e in last) / len(last):.1f}"
    )
