"""Subprocess smoke runs of both agents with tiny budgets, every curriculum mode, and bad flags."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ENV = "rc_envs/cartpole-swingup-v0"
TINY = [
    "--total-timesteps",
    "1000",
    "--steps-per-iter",
    "250",
    "--learning-starts",
    "500",
    "--batch-size",
    "32",
    "--no-progress",
    "--eval-every",
    "2",
    "--eval-episodes",
    "1",
]


def run(module: str, *flags: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run(
        [sys.executable, "-m", f"rc_agents.{module}", *flags],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.mark.parametrize(
    "module, flags",
    [
        (
            "rc_td3",
            [
                "--curriculum",
                "auto",
                "--switch-threshold",
                "1e9",
                "--switch-patience",
                "1",
                "--reset-on-switch",
                "buffer",
            ],
        ),
        (
            "rc_td3",
            ["--curriculum", "static", "--switch-step", "500", "--reset-on-switch", "weights"],
        ),
        ("rc_td3", ["--curriculum", "off"]),
        ("rc_sac", ["--curriculum", "auto"]),
        ("rc_sac", ["--curriculum", "static", "--switch-step", "750"]),
        ("rc_sac", ["--curriculum", "off", "--w-c", "0.5"]),
    ],
)
def test_smoke(module, flags, tmp_path):
    proc = run(
        module, "--env-id", ENV, *TINY, "--runs-dir", str(tmp_path), "--run-name", "r", *flags
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    run_dir = tmp_path / "r"
    config = json.loads((run_dir / "config.json").read_text())
    summary = json.loads((run_dir / "summary.json").read_text())
    assert config["reward_family"] == "dmc" and config["curriculum"] == flags[1]
    assert summary["total_steps"] == 1000 and summary["episodes"] == 1
    kinds = [json.loads(line)["kind"] for line in (run_dir / "metrics.jsonl").open()]
    assert kinds.count("iteration") == 4 and kinds.count("episode") == 1 and "eval" in kinds
    if flags[1] == "off":
        assert summary["switch_step"] is None
    elif flags[1] == "static":
        assert summary["switch_step"] == int(flags[3])
    if module == "rc_td3" and flags[1] == "auto":
        assert summary["switch_step"] == 750  # first check with a fit loss (after iteration 2)


def test_resume_from_the_command_line(tmp_path):
    first = run(
        "rc_td3",
        "--env-id",
        ENV,
        *TINY,
        "--runs-dir",
        str(tmp_path),
        "--run-name",
        "r",
        "--checkpoint-every",
        "1",
        "--curriculum",
        "off",
    )
    assert first.returncode == 0, first.stderr[-3000:]
    again = run("rc_td3", "--resume", str(tmp_path / "r"))
    assert again.returncode == 0, again.stderr[-3000:]  # already complete: nothing left to do
    assert f"{tmp_path / 'r'} finished at step 1000" in again.stdout


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--env-id", "rc_envs/no-such-task-v0"], "cannot make env"),
        (["--env-id", "Pendulum-v1"], "no RewardSpec"),
        (["--total-timesteps", "-1"], "--total-timesteps must be positive"),
        (["--curriculum", "static"], "needs --switch-step"),
        (["--env-id", "my_env:Foo-v0"], "cannot make env 'my_env:Foo-v0': No module named"),
        (["--total-timesteps", "5000"], "--total-timesteps 5000 is not above --learning-starts"),
        (["--device", "cuda:x"], "--device must be auto, cpu, cuda or cuda:N"),
    ],
)
def test_bad_flags_exit_with_a_clear_message(flags, message, tmp_path):
    proc = run("rc_td3", *flags, "--runs-dir", str(tmp_path), "--no-progress")
    assert proc.returncode != 0
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not any(tmp_path.iterdir())


def metric_rows(run_dir: Path) -> list[dict]:
    """metrics.jsonl without its wall-clock values (everything else is deterministic)."""
    from rc_agents.runlog import WALL_CLOCK_KEYS

    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").open()]
    return [{k: v for k, v in r.items() if k not in WALL_CLOCK_KEYS} for r in rows]


def test_sigkill_mid_run_then_resume_gives_identical_metrics(tmp_path):
    """A real crash: the process is killed with SIGKILL mid-run, then resumed without a terminal
    (``--no-progress`` is accepted next to ``--resume``)."""
    flags = [
        "--env-id", ENV, *TINY, "--total-timesteps", "4000", "--checkpoint-every", "1",
        "--runs-dir", str(tmp_path),
    ]  # fmt: skip
    reference = run("rc_td3", *flags, "--run-name", "reference")
    assert reference.returncode == 0, reference.stderr[-3000:]

    killed_dir = tmp_path / "killed"
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    argv = [sys.executable, "-m", "rc_agents.rc_td3", *flags, "--run-name", "killed"]
    proc = subprocess.Popen(argv, cwd=ROOT, env=env, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        # kill once a few iterations with gradient steps are logged (past the 500-step warm-up)
        while time.monotonic() < deadline and proc.poll() is None:
            metrics = killed_dir / "metrics.jsonl"
            if metrics.exists() and metrics.read_text().count('"kind": "iteration"') >= 7:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the run ended before it could be killed"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == -signal.SIGKILL
    assert not (killed_dir / "summary.json").exists()

    resumed = run("rc_td3", "--resume", str(killed_dir), "--no-progress")
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert metric_rows(killed_dir) == metric_rows(tmp_path / "reference")
    refused = run("rc_td3", "--resume", str(killed_dir), "--seed", "2")
    assert refused.returncode != 0 and "drop --seed" in refused.stderr
