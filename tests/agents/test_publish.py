"""publish copies finished runs' config, summary and gzipped metrics, and nothing else."""

from __future__ import annotations

import gzip

import pytest

from rc_agents.experiments import publish
from rc_agents.runlog import read_metrics


def make_run(root, name, finished=True):
    d = root / name
    d.mkdir(parents=True)
    (d / "config.json").write_text('{"algo": "rc_td3"}')
    (d / "metrics.jsonl").write_text('{"kind": "episode", "step": 1}\n')
    (d / "checkpoint.pt").write_bytes(b"\0" * 100)
    (d / "events.out.tfevents.1").write_bytes(b"tb")
    if finished:
        (d / "summary.json").write_text('{"return_report_last": 1.0}')
    return d


def test_publishes_finished_runs_only_and_without_checkpoints(tmp_path):
    src, dest = tmp_path / "runs", tmp_path / "results"
    make_run(src, "done")
    make_run(src, "running", finished=False)
    copied = publish.main(publish.PublishArgs(str(src), str(dest)))
    assert copied == [dest / "done"]
    assert sorted(p.name for p in (dest / "done").iterdir()) == [
        "config.json", "metrics.jsonl.gz", "summary.json",
    ]  # fmt: skip
    with gzip.open(dest / "done" / "metrics.jsonl.gz", "rt") as f:
        assert f.read() == '{"kind": "episode", "step": 1}\n'
    first = (dest / "done" / "metrics.jsonl.gz").read_bytes()
    assert publish.main(publish.PublishArgs(str(src), str(dest))) == []  # unchanged: skipped
    (dest / "done" / "summary.json").write_text("{}")
    assert publish.main(publish.PublishArgs(str(src), str(dest))) == [dest / "done"]
    assert (dest / "done" / "metrics.jsonl.gz").read_bytes() == first  # same bytes again


def test_publishes_only_the_runs_that_match(tmp_path):
    src, dest = tmp_path / "runs", tmp_path / "results"
    for name in ("a__static62500__s1", "a__auto__weights__s1", "a__auto__none__s1"):
        make_run(src, name)
    args = publish.PublishArgs(str(src), str(dest), match=("*static*", "*__weights__*"))
    assert publish.main(args) == [dest / "a__auto__weights__s1", dest / "a__static62500__s1"]
    assert sorted(p.name for p in dest.iterdir()) == ["a__auto__weights__s1", "a__static62500__s1"]


def test_missing_source_fails_clearly(tmp_path):
    with pytest.raises(SystemExit, match="not a directory"):
        publish.main(publish.PublishArgs(str(tmp_path / "nope"), str(tmp_path / "out")))


def test_published_metrics_read_as_the_originals(tmp_path):
    src = make_run(tmp_path / "runs", "done")
    with open(src / "metrics.jsonl", "a") as f:
        f.write('{"kind": "iteration", "step": 1000, "note": "episode"}\n')
    publish.main(publish.PublishArgs(str(tmp_path / "runs"), str(tmp_path / "results")))
    dest = tmp_path / "results" / "done"
    assert not (dest / "metrics.jsonl").exists()
    for kind in (None, "episode", "iteration"):
        assert read_metrics(dest, kind) == read_metrics(src, kind)
    assert [r["kind"] for r in read_metrics(dest, "episode")] == ["episode"]  # not the "note"
    with pytest.raises(FileNotFoundError, match="no metrics.jsonl"):
        read_metrics(tmp_path / "runs")


def test_a_run_with_other_flags_under_a_published_name_is_refused(tmp_path):
    """A sweep's names do not show every flag (a budget): publishing must not replace a run by
    another of the same name; a rerun that differs only in provenance or output flags may."""
    src, dest = tmp_path / "runs", tmp_path / "results"
    run = make_run(src, "robot_s1")
    (run / "config.json").write_text('{"algo": "rc_td3", "total_timesteps": 300000}')
    publish.main(publish.PublishArgs(str(src), str(dest)))
    (run / "config.json").write_text(
        '{"algo": "rc_td3", "total_timesteps": 300000, "code_version": "0.2", "platform": {},'
        ' "checkpoint_every": 5, "runs_dir": "/elsewhere"}'
    )
    (run / "summary.json").write_text('{"return_report_last": 2.0}')
    assert publish.main(publish.PublishArgs(str(src), str(dest))) == [dest / "robot_s1"]
    (run / "config.json").write_text('{"algo": "rc_td3", "total_timesteps": 1000000}')
    (run / "summary.json").write_text('{"return_report_last": 3.0}')
    with pytest.raises(SystemExit, match="differs in total_timesteps"):
        publish.main(publish.PublishArgs(str(src), str(dest)))
    assert (dest / "robot_s1" / "summary.json").read_text() == '{"return_report_last": 2.0}'


def test_a_flag_only_one_of_the_two_runs_has_still_refuses_the_replacement(tmp_path):
    """A run from before a flag existed (no ``transition`` key) and one that sets it differ: the
    comparison covers the keys of both configs, not only those they share."""
    src, dest = tmp_path / "runs", tmp_path / "results"
    run = make_run(src, "walker_s1")
    publish.main(publish.PublishArgs(str(src), str(dest)))
    (run / "config.json").write_text('{"algo": "rc_td3", "transition": "ramp"}')
    (run / "summary.json").write_text('{"return_report_last": 2.0}')
    with pytest.raises(SystemExit, match="differs in transition"):
        publish.main(publish.PublishArgs(str(src), str(dest)))
