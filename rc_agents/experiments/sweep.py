r"""The sweep's command line: a grid of runs listed, printed, run here in a pool, or handed to an engine.

    python -m rc_agents.experiments.sweep --algos rc_td3 --envs rc_envs/finger-spin-v0 \
        rc_envs/walker-run-v0 --w-c 0.5 1.0 --seeds 1 2 3 4 --curricula auto off --dry-run
    python -m rc_agents.experiments.sweep ... --jobs 2 --extra="--checkpoint-every 10"
    python -m rc_agents.experiments.sweep --envs rc_envs/MobileRobot-v0 --env-kwargs base_terms=gp,gpv
    python -m rc_agents.experiments.sweep ... --list     # INDEX<TAB>NAME<TAB>COMMAND, one point a line
    python -m rc_agents.experiments.sweep ... --index 7  # point 7 alone (a Slurm array task)
    python -m rc_agents.experiments.sweep ... --backend submitit --slurm-partition cpu  # a job array
    python -m rc_agents.experiments.sweep ... --backend ray --address auto              # Ray tasks

The grid, its point names and the command of a point are ``rc_agents.experiments.grid``'s: a
finished point (``summary.json``) is skipped, an interrupted one (``checkpoint.pt``) resumed, so
re-running an interrupted sweep continues it. ``--jobs N`` runs N points at a time (default: cores
divided by the torch threads of one run); each run's output goes to ``<runs_dir>/<name>.log`` and a
progress bar counts finished points. ``--backend submitit`` and ``--backend ray`` run the same
points through ``rc_agents.experiments.engines``. Aggregate with
``python -m rc_agents.experiments.report``; see docs/sweeps.md for Slurm and Ray.
"""

from __future__ import annotations

import dataclasses
import os
import shlex
import sys
from concurrent.futures import ThreadPoolExecutor

import tyro
from tqdm import tqdm

from rc_agents.experiments import engines
from rc_agents.experiments.grid import (
    Point,
    SweepArgs,
    check,
    command,
    plan,
    points,
    run_point,
    torch_threads,
)


def default_jobs(extra: str) -> int:
    """CPU cores divided by the torch threads one run uses (``--torch-threads`` in ``extra``)."""
    cores = os.cpu_count() or 1
    return max(1, cores // (torch_threads(extra) or cores))


def main(args: SweepArgs) -> int:
    """List, print or run the grid (or its point ``--index``); returns the number of failed runs."""
    check(args)
    if args.backend != "local":  # workers elsewhere start in other directories
        args = dataclasses.replace(args, runs_dir=os.path.abspath(args.runs_dir))
    grid = points(args)
    if args.list_grid:
        for i, point in enumerate(grid):
            name, argv = command(point, args)
            print(f"{i}\t{name}\t{shlex.join(argv)}")
        return 0
    if args.index is not None:
        grid = grid[args.index : args.index + 1]
    todo = []
    for point in grid:
        name, argv = plan(point, args)
        if argv is None:
            print(f"done     {name}")
        else:
            todo.append((point, argv))
    if args.dry_run:
        for _, argv in todo:
            print("         " + " ".join(argv[1:]))
        return 0
    if not todo:
        return 0
    if args.backend != "local":
        run = engines.run_submitit if args.backend == "submitit" else engines.run_ray
        return run([point for point, _ in todo], args)
    jobs = min(args.jobs or default_jobs(args.extra), len(todo))
    bar = tqdm(total=len(todo), unit="run", desc=f"sweep ({jobs} at a time)")

    def run_one(point: Point) -> bool:
        ok = run_point(point, args, echo=bar.write)
        bar.update()
        return ok

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        failed = sum(not ok for ok in pool.map(run_one, [point for point, _ in todo]))
    bar.close()
    return failed


if __name__ == "__main__":
    sys.exit(1 if main(tyro.cli(SweepArgs)) else 0)
