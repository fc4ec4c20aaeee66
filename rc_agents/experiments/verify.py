"""Rerun a published run's first steps and say where, if anywhere, it departs from its log.

    python -m rc_agents.experiments.verify docs/results/runs/<name> --steps 12000

The run is retrained from its ``config.json`` (every resolved flag; ``--total-timesteps`` stays
the published one, so the exploration schedule is the same) in a temporary folder, and each record
it logs is compared with the published ``metrics.jsonl(.gz)`` as it is written, every key but the
wall-clock ones (``sps``, ``time``). It stops at the first record that differs, or after
``--steps`` env steps, and prints which record and key differed, by how much, and whether that
record still lies in the random-action warm-up (no network involved: the env's own arithmetic) or
after the first gradient update. Exit status 0: identical over the steps checked; 1: a difference.

Bit-identity holds only on the platform the run was made on (docs/agents.md, "Reproducibility");
``config.json`` records it under ``platform`` (runs from before that record have none).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated, Any

import tyro
from tqdm import tqdm

from rc_agents.provenance import platform_record
from rc_agents.runlog import WALL_CLOCK_KEYS, read_metrics

AGENTS = {"rc_td3": "rc_agents.rc_td3", "rc_sac": "rc_agents.rc_sac"}
"""the algorithms a published run can be rerun with (their ``config.json`` ``algo``)."""


@dataclass
class VerifyArgs:
    """Flags of verify."""

    run: Annotated[str, tyro.conf.Positional]
    """a run folder, published or not (config.json and metrics.jsonl or metrics.jsonl.gz)."""
    steps: int = 12000
    """env steps to rerun and compare (the default covers the warm-up and two training iterations)."""
    rtol: float = 0.0
    """relative tolerance for numbers (0: bit for bit)."""
    code: str | None = None
    """a checkout of the run's ``code_version`` (``git worktree add DIR <commit>``) to rerun with
    instead of this package: tells a change of the code from a change of the platform."""


@dataclass
class Difference:
    """The first record of a rerun that departs from the published log."""

    index: int
    published: dict[str, Any]
    rerun: dict[str, Any] | None
    key: str | None

    def describe(self, learning_starts: int) -> str:
        p = self.published
        where = f"record {self.index} ({p.get('kind')} at step {p.get('step')}"
        if p.get("kind") == "episode":
            where += f", episode {p.get('episode')}"
        where += ")"
        random_only = (
            p.get("step", 0) <= learning_starts
            if p.get("kind") == "episode"
            else not p.get("updates")
        )
        stage = (
            "before any gradient update (random actions: the env's own arithmetic)"
            if random_only
            else "after gradient updates"
        )
        if self.rerun is None:
            return f"{where} is missing from the rerun, {stage}"
        a, b = p.get(self.key), self.rerun.get(self.key)
        line = f"{where}, {stage}: {self.key} published {a!r}, rerun {b!r}"
        if _is_number(a) and _is_number(b) and a != 0:
            line += f", relative difference {abs(a - b) / abs(a):.1e}"
        return line


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def differing_key(published: dict, rerun: dict, rtol: float) -> str | None:
    """The first of the published record's keys (other than the wall-clock ones) whose value the
    rerun does not reproduce within ``rtol``. Keys only the rerun logs (newer code) are not compared.
    """
    for key in sorted(published):
        if key in WALL_CLOCK_KEYS:
            continue
        a, b = published.get(key), rerun.get(key)
        if _is_number(a) and _is_number(b):
            if a != b and abs(a - b) > rtol * max(abs(a), abs(b)):
                return key
        elif a != b:
            return key
    return None


def first_difference(
    published: list[dict], rerun: list[dict], rtol: float = 0.0
) -> Difference | None:
    """The first of ``rerun``'s records that departs from ``published`` (compared in order)."""
    for i, (p, r) in enumerate(zip(published, rerun, strict=False)):
        key = differing_key(p, r, rtol)
        if key is not None:
            return Difference(i, p, r, key)
    return None


def rerun_flags(config: dict[str, Any], runs_dir: Path) -> dict[str, Any]:
    """The flags that retrain a published config into ``runs_dir``, as JSON values."""
    algo = config.get("algo")
    if algo not in AGENTS:
        raise ValueError(
            f"algo {algo!r}: verify reruns {', '.join(AGENTS)} runs (an SB3 run is rerun with "
            "its own script)"
        )
    # config.json holds the parsed dict; the flag takes KEY=VALUE pairs (values as JSON)
    env_kwargs = [f"{k}={json.dumps(v)}" for k, v in config.get("env_kwargs", {}).items()]
    return {
        **config,
        "env_kwargs": env_kwargs,
        "runs_dir": str(runs_dir),
        "run_name": "rerun",
        "resume": None,
        "branch_from": None,  # a branch is the run its flags give from scratch
        "keep_checkpoints": [],
        "progress": False,
        "print_every": 0,
        "checkpoint_every": 0,
        "device": "cpu",
    }


RERUN = """
import dataclasses, importlib, json, sys
saved = json.loads(open(sys.argv[1], encoding="utf-8").read())
if saved["code"] is not None:  # before the working directory, which "python -c" puts first
    sys.path.insert(0, saved["code"])
module = importlib.import_module(saved["module"])
names = {f.name for f in dataclasses.fields(module.Args)}
flags = {k: v for k, v in saved["flags"].items() if k in names}
flags["hidden"] = tuple(flags["hidden"])
flags["env_kwargs"] = tuple(flags["env_kwargs"])
try:
    module.main(module.Args(**flags))
except ValueError as e:  # ConfigError, EnvError: one line, as the agents' own command line says
    sys.exit(f"error: {e}")
"""
"""The rerun's own process: the agent's Args from the config's fields that this code knows, so
that it runs with the code of another checkout too (``--code``, first on ``sys.path``)."""


def _read_new(path: Path, offset: int) -> tuple[list[dict], int]:
    """The complete JSON lines of ``path`` after byte ``offset``, and the new offset."""
    if not path.exists():
        return [], offset
    with open(path, "rb") as f:
        f.seek(offset)
        data = f.read()
    end = data.rfind(b"\n") + 1
    lines = data[:end].decode("utf-8").splitlines()
    return [json.loads(line) for line in lines if line.strip()], offset + end


def read_config(run_dir: Path) -> dict[str, Any]:
    """The run's config.json, parsed."""
    return json.loads((run_dir / "config.json").read_text(encoding="utf-8"))


def verify(
    run_dir: Path,
    steps: int,
    rtol: float = 0.0,
    code: Path | None = None,
    poll_s: float = 0.5,
    progress: bool = False,
    config: dict[str, Any] | None = None,
) -> Difference | None:
    """Rerun ``run_dir`` for ``steps`` env steps (with the package of the checkout ``code`` when
    given, else this one); the first difference from its log, or None. ``progress``: a bar of the
    rerun's env steps on stderr. ``config``: the run's parsed config.json, when already read."""
    config = config if config is not None else read_config(run_dir)
    published = [r for r in read_metrics(run_dir) if r["step"] <= steps]
    with tempfile.TemporaryDirectory(prefix="rc-verify-") as tmp:
        flags = rerun_flags(config, Path(tmp))
        flags_file = Path(tmp) / "rerun.json"
        flags_file.write_text(
            json.dumps(
                {
                    "module": AGENTS[config["algo"]],
                    "flags": flags,
                    "code": None if code is None else str(Path(code).resolve()),
                }
            ),
            encoding="utf-8",
        )
        process = subprocess.Popen(
            [sys.executable, "-c", RERUN, str(flags_file)], stdout=subprocess.DEVNULL
        )
        metrics, offset, rerun = Path(tmp) / "rerun" / "metrics.jsonl", 0, []
        bar = tqdm(total=steps, unit="step", disable=not progress, desc="rerun", leave=False)
        try:
            while len(rerun) < len(published):
                new, offset = _read_new(metrics, offset)
                checked = len(rerun)
                rerun += new
                difference = first_difference(published[checked:], rerun[checked:], rtol)
                if difference is not None:
                    return replace(difference, index=difference.index + checked)
                if new:
                    bar.update(min(new[-1]["step"], steps) - bar.n)
                elif process.poll() is not None:
                    break
                time.sleep(0 if new else poll_s)
        finally:
            bar.close()
            process.kill()
            process.wait()
    if len(rerun) < len(published):
        if process.returncode not in (0, -signal.SIGKILL):
            raise RuntimeError(f"the rerun stopped with exit code {process.returncode}")
        return Difference(len(rerun), published[len(rerun)], None, None)
    return None


def main(args: VerifyArgs) -> int:
    """Print the comparison; 0 when the rerun matched, 1 when it departed."""
    run_dir = Path(args.run)
    if not (run_dir / "config.json").is_file():
        sys.exit(f"error: {run_dir} has no config.json")
    if args.steps < 1:
        sys.exit(f"error: --steps must be positive, got {args.steps}")
    config = read_config(run_dir)
    here = platform_record()
    recorded = config.get("platform")
    print(f"run:      {run_dir.name} (code version {config.get('code_version', 'unknown')})")
    print(f"platform: made on {_platform_line(recorded)}")
    print(f"          rerun on {_platform_line(here)}")
    if args.code is not None and not (Path(args.code) / "rc_agents").is_dir():
        sys.exit(f"error: --code {args.code} is not a checkout of this project (no rc_agents/)")
    if args.code is not None:
        print(f"code:     the checkout {args.code}")
    try:
        code = None if args.code is None else Path(args.code)
        difference = verify(run_dir, args.steps, args.rtol, code, progress=True, config=config)
    except (ValueError, RuntimeError) as e:
        sys.exit(f"error: {e}")
    if difference is None:
        print(f"identical: every record up to step {args.steps} matched")
        return 0
    print(f"differs:  {difference.describe(int(config.get('learning_starts', 0)))}")
    return 1


def _platform_line(record: dict[str, Any] | None) -> str:
    if record is None:
        return "(not recorded: the run predates platform records)"
    kernel_env = " ".join(f"{k}={v}" for k, v in record.get("kernel_env", {}).items())
    return (
        f"{record['cpu']} [{' '.join(record['isa'])}], torch {record['torch']} "
        f"({record['torch_cpu_capability']}), numpy {record['numpy']}, mujoco {record['mujoco']}"
        + (f", {kernel_env}" if kernel_env else "")
    )


if __name__ == "__main__":
    sys.exit(main(tyro.cli(VerifyArgs)))
