"""The sweep's Slurm (submitit) and Ray backends: tiny real grids on submitit's local executor and
a local Ray, and the Ray backend's logic against a stand-in ``ray`` module (ray is an extra)."""

from __future__ import annotations

import importlib.machinery
import os
import signal
import subprocess
import sys
import threading
import time
import types
from pathlib import Path
from typing import NamedTuple

import pytest

from rc_agents.experiments import engines, grid, sweep

# A tiny run: under ten seconds of cartpole on a loaded CPU (as tests/agents/test_cli.py).
TINY = "--steps-per-iter 250 --learning-starts 500 --batch-size 32 --eval-every 0"


def tiny_grid(tmp_path: Path, **changes) -> grid.SweepArgs:
    fields = {
        "curricula": ["off"],
        "seeds": [1, 2],
        "total_timesteps": 1000,
        "runs_dir": str(tmp_path / "runs"),
        "extra": TINY,
        **changes,
    }
    return grid.SweepArgs(**fields)


def finished(args: grid.SweepArgs) -> list[bool]:
    return [(Path(args.runs_dir) / n / "summary.json").exists() for n, _ in grid.commands(args)]


class WorkerDied(Exception):
    """A stand-in for a Ray worker lost mid-task."""


class Ref:
    """A stand-in ObjectRef: hashable, holds its task."""

    def __init__(self, fn, args):
        self.fn, self.args = fn, args


def fake_ray(monkeypatch) -> types.SimpleNamespace:
    """A ``ray`` with the calls the backend makes; ``get`` runs the task then and there, and again
    (up to ``max_retries`` times) when its worker dies, as Ray retries a task."""
    ray = types.ModuleType("ray")
    ray.__spec__ = importlib.machinery.ModuleSpec("ray", None)
    ray.exceptions = types.SimpleNamespace(RayError=type("RayError", (Exception,), {}))
    seen = types.SimpleNamespace(init=None, shutdown=False, options=None, in_flight=0, peak=0)
    ray.is_initialized = lambda: seen.init is not None
    ray.init = lambda address=None: setattr(seen, "init", {"address": address})
    ray.shutdown = lambda: setattr(seen, "shutdown", True)

    def remote(**options):
        seen.options = options

        def wrap(fn):
            def submit(*args):
                seen.in_flight += 1
                seen.peak = max(seen.peak, seen.in_flight)
                return Ref(fn, args)

            return types.SimpleNamespace(remote=submit)

        return wrap

    def get(ref):
        seen.in_flight -= 1
        for _ in range(seen.options["max_retries"] + 1):
            try:
                return ref.fn(*ref.args)
            except WorkerDied:
                continue
        raise ray.exceptions.RayError("the worker died too often")

    ray.remote, ray.get = remote, get
    ray.wait = lambda refs, num_returns: (refs[:num_returns], refs[num_returns:])
    monkeypatch.setitem(sys.modules, "ray", ray)
    return seen


def test_ray_backend_retries_a_lost_task_which_resumes(monkeypatch, tmp_path, capsys):
    seen = fake_ray(monkeypatch)
    args = tiny_grid(tmp_path, seeds=[1, 2, 3], backend="ray", address="auto", jobs=2)
    args.extra += " --torch-threads 2"
    calls = []

    def fake_run(argv, **kwargs):  # every run's first try checkpoints, then its worker dies
        calls.append(argv)
        if "--resume" in argv:
            run_dir = Path(argv[argv.index("--resume") + 1])
            if run_dir.name.endswith("__s2"):
                return subprocess.CompletedProcess(argv, 1)
            (run_dir / "summary.json").write_text("{}")
            return subprocess.CompletedProcess(argv, 0)
        run_dir = Path(args.runs_dir) / argv[argv.index("--run-name") + 1]
        run_dir.mkdir(parents=True)
        (run_dir / "checkpoint.pt").write_bytes(b"")
        raise WorkerDied

    monkeypatch.setattr(grid.subprocess, "run", fake_run)
    assert sweep.main(args) == 1  # seed 2's resumed run fails
    assert seen.options == {"num_cpus": 2, "max_retries": 3}
    assert seen.init == {"address": "auto"} and seen.shutdown
    assert seen.peak <= 2
    assert len(calls) == 6
    assert all(a[3] == "--resume" for a in calls[1::2])
    out = capsys.readouterr()
    assert "FAILED   rc_td3__rc_envs_cartpole-swingup-v0__off__none__wc1__s2" in out.out + out.err
    assert finished(args) == [True, False, True]


def test_ray_backend_counts_tasks_out_of_retries(monkeypatch, tmp_path):
    fake_ray(monkeypatch)

    def die(argv, **kwargs):
        raise WorkerDied

    monkeypatch.setattr(grid.subprocess, "run", die)
    assert sweep.main(tiny_grid(tmp_path, backend="ray", max_retries=1)) == 2


def test_submitit_job_requeues_itself_and_raises_on_a_failed_run(monkeypatch, tmp_path):
    submitit = pytest.importorskip("submitit")
    args = tiny_grid(tmp_path)
    point = grid.points(args)[0]
    job = engines.PointJob()
    again = job.checkpoint(point, args)
    assert isinstance(again, submitit.helpers.DelayedSubmission)
    assert (again.function, again.args) == (job, (point, args))
    monkeypatch.setattr(
        grid.subprocess, "run", lambda argv, **kw: subprocess.CompletedProcess(argv, 1)
    )
    with pytest.raises(RuntimeError, match=r"__s1 failed: see .*__s1\.log"):
        job(point, args)


def test_submitit_local_executor_runs_a_tiny_grid(tmp_path):
    pytest.importorskip("submitit")
    args = tiny_grid(tmp_path, backend="submitit", submitit_cluster="local", timeout_min=5)
    assert sweep.main(args) == 0
    assert finished(args) == [True, True]
    assert (tmp_path / "runs" / "submitit").is_dir()
    assert sweep.main(args) == 0  # all finished: nothing is submitted


def training_process(name: str) -> int | None:
    """The pid of the training process of run ``name``, if any."""
    for entry in Path("/proc").iterdir():
        try:
            cmdline = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if entry.name.isdigit() and f"--run-name {name}".encode() in b" ".join(cmdline):
            return int(entry.name)
    return None


def wait_for_training(name: str, checkpoint: Path) -> int:
    """The pid of run ``name``'s training process once ``checkpoint`` exists."""
    deadline = time.monotonic() + 120
    while not checkpoint.exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    train = training_process(name)
    assert checkpoint.exists() and train is not None
    return train


def parent(pid: int) -> int:
    return int(Path(f"/proc/{pid}/stat").read_text().split()[3])


def tries(log: Path) -> list[str]:
    """The commands of a run's tries, as run_point heads each in the log."""
    return [line for line in log.read_text().splitlines() if line.startswith("$ ")]


class Started(NamedTuple):
    args: grid.SweepArgs
    name: str
    thread: threading.Thread
    result: list
    train: int


def start_point(tmp_path: Path, **changes) -> Started:
    """``sweep.main`` in a thread on one 3000-step point that checkpoints every iteration; returns
    once it has a checkpoint, with the pid of its training process."""
    args = tiny_grid(tmp_path, seeds=[1], total_timesteps=3000, **changes)
    args.extra += " --checkpoint-every 1"
    name, _ = grid.command(grid.points(args)[0], args)
    result: list = []
    thread = threading.Thread(target=lambda: result.append(sweep.main(args)), daemon=True)
    thread.start()
    train = wait_for_training(name, tmp_path / "runs" / name / "checkpoint.pt")
    return Started(args, name, thread, result, train)


def assert_resumed_once(run: Started) -> None:
    run.thread.join(timeout=240)
    assert run.result == [0]
    assert finished(run.args) == [True]
    first, second = tries(Path(run.args.runs_dir) / f"{run.name}.log")
    assert "--resume" not in first and "--resume" in second


@pytest.mark.slow
def test_submitit_requeues_a_preempted_job_which_resumes(tmp_path):
    pytest.importorskip("submitit")
    run = start_point(tmp_path, backend="submitit", submitit_cluster="local")
    os.kill(parent(run.train), signal.SIGUSR2)  # Slurm's preemption signal, to this test's job
    assert_resumed_once(run)


@pytest.mark.slow
def test_ray_backend_resumes_a_run_whose_worker_is_killed(tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False)
    try:
        run = start_point(tmp_path, backend="ray")
        os.kill(parent(run.train), signal.SIGKILL)  # the Ray worker this test's ray.init started
        deadline = time.monotonic() + 30
        while Path(f"/proc/{run.train}").exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not Path(f"/proc/{run.train}").exists(), "the run outlived its worker"
        assert_resumed_once(run)
    finally:
        ray.shutdown()


@pytest.mark.slow
def test_ray_backend_runs_a_tiny_grid_on_a_local_ray(tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False)
    try:
        args = tiny_grid(tmp_path, backend="ray")
        assert sweep.main(args) == 0
        assert finished(args) == [True, True]
        assert ray.is_initialized()  # a connected Ray is left as it was
    finally:
        ray.shutdown()
