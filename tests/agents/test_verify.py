"""verify reruns a run and finds the first record it does not reproduce; runs record their
platform, and a run resumed on another platform says so."""

from __future__ import annotations

import gzip
import json
import shutil
from pathlib import Path

import pytest

from rc_agents import provenance, rc_sac, rc_td3
from rc_agents.experiments import verify
from tests.agents.crashing import Crash, crash_after
from tests.agents.toy_envs import PENDULUM

ROOT = Path(__file__).resolve().parents[2]

CPUINFO = """processor\t: 0
vendor_id\t: GenuineIntel
model name\t: Intel(R) Xeon(R) Platinum 8375C CPU @ 2.90GHz
flags\t\t: fpu sse2 avx fma avx2 avx512f avx512dq avx512vl avx512bw
"""


def small_run(module, tmp_path, name="run", checkpoint=0):
    args = module.Args(
        env_id=PENDULUM, total_timesteps=900, steps_per_iter=150, learning_starts=300,
        batch_size=32, curriculum="auto", switch_threshold=1e9, switch_patience=2, eval_every=0,
        checkpoint_every=checkpoint, progress=False, runs_dir=str(tmp_path), run_name=name,
    )  # fmt: skip
    module.main(args)
    return tmp_path / name


def publish_like(run_dir):
    """Gzip the metrics as publish does (verify reads both forms)."""
    raw = (run_dir / "metrics.jsonl").read_bytes()
    with gzip.open(run_dir / "metrics.jsonl.gz", "wb") as f:
        f.write(raw)
    (run_dir / "metrics.jsonl").unlink()


def edit_record(run_dir, index, key, change):
    path = run_dir / "metrics.jsonl"
    records = [json.loads(line) for line in path.read_text().splitlines()]
    records[index][key] = change(records[index][key])
    path.write_text("".join(json.dumps(r) + "\n" for r in records))


@pytest.mark.parametrize("module", [rc_td3, rc_sac], ids=["td3", "sac"])
def test_a_rerun_on_the_same_machine_reproduces_every_record(module, tmp_path):
    run = small_run(module, tmp_path)
    publish_like(run)
    assert verify.verify(run, steps=900, poll_s=0.05) is None


def test_the_first_differing_record_and_key_are_reported(tmp_path):
    run = small_run(rc_td3, tmp_path)
    records = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    trained = [i for i, r in enumerate(records) if r["kind"] == "iteration" and r["updates"]]
    edit_record(run, trained[0], "critic_loss", lambda v: v * (1 + 1e-12))
    edit_record(run, trained[1], "critic_loss", lambda v: v + 1.0)  # later: not the first
    difference = verify.verify(run, steps=900, poll_s=0.05)
    assert (difference.index, difference.key) == (trained[0], "critic_loss")
    assert "after gradient updates" in difference.describe(learning_starts=300)
    assert "relative difference 1.0e-12" in difference.describe(learning_starts=300)
    # a tolerance above the first edit finds the second
    assert verify.verify(run, steps=900, rtol=1e-9, poll_s=0.05).index == trained[1]


def test_an_episode_before_any_update_is_told_apart_from_training():
    episode = {"kind": "episode", "step": 200, "episode": 0, "return": 1.0}
    d = verify.Difference(0, episode, {**episode, "return": 2.0}, "return")
    assert "before any gradient update" in d.describe(learning_starts=300)
    assert "after gradient updates" in d.describe(learning_starts=100)


def test_keys_only_the_rerun_logs_are_not_compared_but_missing_ones_are():
    published = [{"kind": "iteration", "step": 1, "fit_loss": None, "sps": 10.0}]
    newer = [{"kind": "iteration", "step": 1, "fit_loss": None, "threshold": -5.0, "sps": 99.0}]
    assert verify.first_difference(published, newer) is None
    assert verify.first_difference(newer, published).key == "threshold"


def test_a_run_the_rerun_cannot_reach_is_missing_records(tmp_path):
    run = small_run(rc_td3, tmp_path)
    with open(run / "metrics.jsonl", "a") as f:
        f.write(json.dumps({"kind": "episode", "step": 850, "episode": 99}) + "\n")
    difference = verify.verify(run, steps=900, poll_s=0.05)
    assert difference.rerun is None and "missing from the rerun" in difference.describe(300)


def test_cli_exit_status_and_refusals(tmp_path, capsys):
    run = small_run(rc_td3, tmp_path)
    assert verify.main(verify.VerifyArgs(str(run), steps=450)) == 0
    out = capsys.readouterr().out
    assert "identical: every record up to step 450 matched" in out
    assert f"made on {provenance.platform_record()['cpu']}" in out
    records = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    first_episode = next(i for i, r in enumerate(records) if r["kind"] == "episode")
    edit_record(run, first_episode, "return", lambda v: v + 1.0)
    assert verify.main(verify.VerifyArgs(str(run), steps=450)) == 1
    out = capsys.readouterr().out
    assert f"differs:  record {first_episode} (episode at step 200, episode 0), before any" in out
    with pytest.raises(SystemExit, match="has no config.json"):
        verify.main(verify.VerifyArgs(str(tmp_path / "nothing")))
    config = json.loads((run / "config.json").read_text())
    (run / "config.json").write_text(json.dumps({**config, "algo": "sb3_td3"}))
    with pytest.raises(SystemExit, match="verify reruns rc_td3, rc_sac runs"):
        verify.main(verify.VerifyArgs(str(run)))


def test_a_rerun_that_cannot_start_says_why_in_one_line(tmp_path, capfd):
    run = small_run(rc_td3, tmp_path)
    config = json.loads((run / "config.json").read_text())
    (run / "config.json").write_text(json.dumps({**config, "env_id": "no_such_module:Task-v0"}))
    with pytest.raises(SystemExit, match="the rerun stopped with exit code 1"):
        verify.main(verify.VerifyArgs(str(run), steps=450))
    err = capfd.readouterr().err
    assert "error: cannot make env 'no_such_module:Task-v0'" in err
    assert "Traceback" not in err


def test_cpuinfo_parsing():
    assert provenance.cpu_model(CPUINFO).startswith("Intel(R) Xeon(R) Platinum 8375C")
    assert provenance.isa_flags(CPUINFO) == [
        "avx",
        "avx2",
        "fma",
        "avx512f",
        "avx512dq",
        "avx512vl",
    ]
    assert provenance.isa_flags("") == []


def test_runs_record_their_platform_and_a_resume_elsewhere_says_so(tmp_path, monkeypatch, capsys):
    crash_after(monkeypatch, 3)
    with pytest.raises(Crash):
        small_run(rc_td3, tmp_path, checkpoint=1)
    monkeypatch.undo()
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["platform"] == provenance.platform_record()
    other = {**provenance.platform_record(), "cpu": "Another CPU", "isa": ["avx2"]}
    monkeypatch.setattr("rc_agents.session.platform_record", lambda: other)
    rc_td3.main(rc_td3.Args(resume=str(tmp_path / "run")))
    assert (
        "continues at step 450 on another platform (Another CPU, avx2)" in capsys.readouterr().err
    )
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["resumed_on"] == [{"step": 450, "platform": other}]


@pytest.mark.parametrize("key, value", [("torch", "0.0.1"), ("numpy", "0.0.1"), ("mujoco", None)])
def test_a_resume_where_only_a_library_differs_says_so_too(
    key, value, tmp_path, monkeypatch, capsys
):
    """Same CPU and instruction set, another torch / numpy / mujoco: the last bits may differ."""
    crash_after(monkeypatch, 3)
    with pytest.raises(Crash):
        small_run(rc_td3, tmp_path, checkpoint=1)
    monkeypatch.undo()
    other = {**provenance.platform_record(), key: value}
    monkeypatch.setattr("rc_agents.session.platform_record", lambda: other)
    rc_td3.main(rc_td3.Args(resume=str(tmp_path / "run")))
    assert "continues at step 450 on another platform" in capsys.readouterr().err
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["resumed_on"][0]["platform"][key] == value


def test_code_reruns_with_the_other_checkout_from_the_repository_root(tmp_path, monkeypatch):
    """``--code DIR`` wins over the working directory, which ``python -c`` puts first on sys.path:
    from the repository root (where the docs run verify) the rerun must still import DIR's code."""
    run = small_run(rc_td3, tmp_path / "runs")
    checkout = tmp_path / "checkout"
    for package in ("rc_agents", "rc_envs"):
        shutil.copytree(
            ROOT / package, checkout / package, ignore=shutil.ignore_patterns("__pycache__")
        )
    marker = tmp_path / "imported-from"
    init = checkout / "rc_agents" / "__init__.py"
    init.write_text(
        init.read_text() + f"\nimport pathlib\npathlib.Path({str(marker)!r}).write_text(__file__)\n"
    )
    monkeypatch.chdir(ROOT)
    assert verify.verify(run, steps=450, code=checkout, poll_s=0.05) is None
    assert marker.read_text() == str(checkout / "rc_agents" / "__init__.py")


def test_the_platform_records_the_kernel_overrides_that_are_set(monkeypatch):
    for name in provenance.KERNEL_ENV:
        monkeypatch.delenv(name, raising=False)
    assert provenance.platform_record()["kernel_env"] == {}
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Haswell")
    monkeypatch.setenv("NPY_DISABLE_CPU_FEATURES", "X86_V4")
    record = provenance.platform_record()
    assert record["kernel_env"] == {
        "OPENBLAS_CORETYPE": "Haswell",
        "NPY_DISABLE_CPU_FEATURES": "X86_V4",
    }
    assert verify._platform_line(record).endswith(
        "OPENBLAS_CORETYPE=Haswell NPY_DISABLE_CPU_FEATURES=X86_V4"
    )
