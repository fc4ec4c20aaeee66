"""Grids of runs: the paper's comparisons as one command per grid point, run in parallel.

    python -m rc_agents.sweep --algos rc_td3 --envs rc_envs/finger-spin-v0 rc_envs/walker-run-v0 \
        --w-c 0.5 1.0 --seeds 1 2 3 4 --curricula auto off --dry-run
    python -m rc_agents.sweep ... --jobs 2 --extra="--checkpoint-every 10"   # flags for every run
    python -m rc_agents.sweep --envs rc_envs/MobileRobot-v0 --env-kwargs base_terms=gp,gpv,gpa

Each point gets the deterministic name
``<algo>__<env>__<curriculum>__<reset>__wc<w_c>[__<key>-<value>...]__s<seed>``; a point whose run
directory has a ``summary.json`` is skipped, one with only a ``checkpoint.pt`` is resumed, so
re-running an interrupted sweep continues it. ``--jobs N`` runs N points at a time (default: cores
divided by the torch threads of one run); each run's output goes to ``<runs_dir>/<name>.log`` and a
progress bar counts finished points. The grid is ordered seed by seed, so the first finished points
already compare every configuration. Aggregate with ``python -m rc_agents.report``.
"""

from __future__ import annotations

import itertools
import os
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

from tqdm import tqdm

ALGOS = ("rc_td3", "rc_sac")
CURRICULA = ("auto", "static", "off")
RESETS = ("none", "weights", "buffer")


@dataclass
class SweepArgs:
    """Flags of the sweep."""

    algos: list[str] = field(default_factory=lambda: ["rc_td3"])
    """agents: rc_td3 and/or rc_sac."""
    envs: list[str] = field(default_factory=lambda: ["rc_envs/cartpole-swingup-v0"])
    """env IDs."""
    w_c: list[float] = field(default_factory=lambda: [1.0])
    """constraint weights."""
    seeds: list[int] = field(default_factory=lambda: [1, 2, 3, 4])
    """seeds."""
    curricula: list[str] = field(default_factory=lambda: ["auto", "off"])
    """curriculum modes; "static" switches at each of --switch-fractions."""
    switch_fractions: list[float] = field(default_factory=lambda: [1 / 8, 1 / 3, 1 / 2])
    """static switch steps as fractions of --total-timesteps (the paper: T/8, T/3, T/2)."""
    resets: list[str] = field(default_factory=lambda: ["none"])
    """reset ablations (ignored for --curricula off)."""
    env_kwargs: list[str] = field(default_factory=list)
    """env keyword arguments to grid over, KEY=V1,V2,... (e.g. base_terms=gp,gpv,gpa)."""
    total_timesteps: int = 1_000_000
    """environment steps of every run."""
    runs_dir: str = "runs"
    """parent directory of the run directories."""
    jobs: int | None = None
    """grid points run at a time (default: CPU cores // torch threads of one run)."""
    extra: str = ""
    """further flags for every run, as one shell-quoted string (e.g. --extra="--torch-threads 2")."""
    dry_run: bool = False
    """print the commands instead of running them."""


class Point(NamedTuple):
    """One grid point."""

    algo: str
    env: str
    w_c: float
    curriculum: str
    reset: str
    switch_step: int | None
    env_kwargs: tuple[tuple[str, str], ...]
    seed: int


def parse_grid_kwargs(specs: list[str]) -> list[tuple[tuple[str, str], ...]]:
    """``["k=a,b", "j=c"]`` -> every combination ``((k, a), (j, c)), ((k, b), (j, c))``."""
    axes = []
    for spec in specs:
        key, sep, values = spec.partition("=")
        if not sep or not key.isidentifier() or not values or "" in values.split(","):
            raise SystemExit(f"error: --env-kwargs takes KEY=V1,V2,..., got {spec!r}")
        axes.append([(key, v) for v in values.split(",")])
    return [tuple(combo) for combo in itertools.product(*axes)]


def check(args: SweepArgs) -> None:
    """Reject bad grid values before any run starts."""
    for name, values, allowed in (
        ("algos", args.algos, ALGOS),
        ("curricula", args.curricula, CURRICULA),
        ("resets", args.resets, RESETS),
    ):
        unknown = set(values) - set(allowed)
        if unknown:
            raise SystemExit(f"error: --{name} {sorted(unknown)} not in {list(allowed)}")
    if args.total_timesteps <= 0:
        raise SystemExit(f"error: --total-timesteps must be positive, got {args.total_timesteps}")
    if any(not 0 <= f <= 1 for f in args.switch_fractions):
        raise SystemExit("error: --switch-fractions must lie in [0, 1]")
    if any(not w >= 0 for w in args.w_c):
        raise SystemExit(f"error: --w-c must be non-negative, got {args.w_c}")
    if args.jobs is not None and args.jobs < 1:
        raise SystemExit(f"error: --jobs must be >= 1, got {args.jobs}")
    for key in {k for combo in parse_grid_kwargs(args.env_kwargs) for k, _ in combo}:
        if key == "w_c":
            raise SystemExit("error: grid the constraint weight with --w-c, not --env-kwargs")
    import gymnasium as gym

    import rc_envs  # noqa: F401  (registers the IDs)

    for env in args.envs:
        try:
            gym.spec(env)
        except gym.error.Error as e:
            raise SystemExit(f"error: --envs {env!r}: {e}") from None


def points(args: SweepArgs) -> list[Point]:
    """The grid, seed by seed; ``curriculum off`` has no reset ablation and one point per seed."""
    out, seen = [], set()
    kwarg_grid = parse_grid_kwargs(args.env_kwargs)
    grid = itertools.product(
        args.seeds, args.algos, args.envs, args.w_c, kwarg_grid, args.curricula, args.resets
    )
    for seed, algo, env, w_c, kwargs, curriculum, reset in grid:
        reset = "none" if curriculum == "off" else reset
        steps = [None]
        if curriculum == "static":
            steps = [int(f * args.total_timesteps) for f in args.switch_fractions]
        for step in steps:
            point = Point(algo, env, w_c, curriculum, reset, step, kwargs, seed)
            if point not in seen:
                seen.add(point)
                out.append(point)
    return out


def command(point: Point, args: SweepArgs) -> tuple[str, list[str]]:
    """``(run_name, argv)`` of one grid point: the one place a point becomes a command line."""
    label = point.curriculum if point.switch_step is None else f"static{point.switch_step}"
    kwargs = "".join(f"__{k}-{v}" for k, v in point.env_kwargs)
    name = (
        f"{point.algo}__{point.env.replace('/', '_')}__{label}__{point.reset}"
        f"__wc{point.w_c:g}{kwargs}__s{point.seed}"
    )
    argv = [
        sys.executable, "-m", f"rc_agents.{point.algo}",
        "--env-id", point.env, "--w-c", str(point.w_c), "--seed", str(point.seed),
        "--curriculum", point.curriculum, "--reset-on-switch", point.reset,
        "--total-timesteps", str(args.total_timesteps),
        "--runs-dir", args.runs_dir, "--run-name", name,
    ]  # fmt: skip
    if point.switch_step is not None:
        argv += ["--switch-step", str(point.switch_step)]
    if point.env_kwargs:
        argv += ["--env-kwargs", *(f"{k}={v}" for k, v in point.env_kwargs)]
    return name, argv + shlex.split(args.extra)


def commands(args: SweepArgs) -> list[tuple[str, list[str]]]:
    """``(run_name, argv)`` of every grid point."""
    return [command(p, args) for p in points(args)]


def default_jobs(extra: str) -> int:
    """CPU cores divided by the torch threads one run uses (``--torch-threads`` in ``extra``)."""
    threads, extra = 1, shlex.split(extra)
    if "--torch-threads" in extra:
        threads = int(extra[extra.index("--torch-threads") + 1]) or (os.cpu_count() or 1)
    return max(1, (os.cpu_count() or 1) // threads)


def main(args: SweepArgs) -> int:
    """Run (or print) the grid; returns the number of failed runs."""
    check(args)
    todo = []
    for name, argv in commands(args):
        run_dir = Path(args.runs_dir) / name
        if (run_dir / "summary.json").exists():  # written only when a run finishes
            print(f"done     {name}")
            continue
        if (run_dir / "checkpoint.pt").exists():
            argv = [*argv[:3], "--resume", str(run_dir)]
        todo.append((name, argv))
    if args.dry_run:
        for _, argv in todo:
            print("         " + " ".join(argv[1:]))
        return 0
    jobs = args.jobs or default_jobs(args.extra)
    Path(args.runs_dir).mkdir(parents=True, exist_ok=True)
    bar = tqdm(total=len(todo), unit="run", desc=f"sweep ({jobs} at a time)")

    def run(item: tuple[str, list[str]]) -> bool:
        name, argv = item
        argv = [*argv, "--no-progress"]  # the run's output goes to its log; one bar, the grid's
        bar.write(f"running  {' '.join(argv[1:])}")
        with open(Path(args.runs_dir) / f"{name}.log", "a", encoding="utf-8") as log:
            ok = subprocess.run(argv, stdout=log, stderr=subprocess.STDOUT).returncode == 0
        bar.write(f"{'finished' if ok else 'FAILED  '} {name}")
        bar.update()
        return ok

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        failed = sum(not ok for ok in pool.map(run, todo))
    bar.close()
    return failed


if __name__ == "__main__":
    import tyro

    sys.exit(1 if main(tyro.cli(SweepArgs)) else 0)
