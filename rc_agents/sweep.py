"""Grids of runs: the paper's comparisons as one command per run, run one after another.

    python -m rc_agents.sweep --algos rc_td3 --envs rc_envs/finger-spin-v0 rc_envs/walker-run-v0 \
        --w-c 0.2 0.5 1.0 --seeds 1 2 3 4 --curricula auto off --dry-run
    python -m rc_agents.sweep ... --extra --total-timesteps 500000      # flags passed to every run

Each run gets the deterministic name ``<algo>__<env>__<curriculum>__<reset>__wc<w_c>__s<seed>``;
a grid point whose run directory already has a ``summary.json`` is skipped, and one that has only a
``checkpoint.pt`` is resumed, so re-running an interrupted sweep continues it. Aggregate with
``python -m rc_agents.report``.
"""

from __future__ import annotations

import itertools
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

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
    """curriculum modes; "static" needs --switch-fractions."""
    switch_fractions: list[float] = field(default_factory=lambda: [1 / 8, 1 / 3, 1 / 2])
    """static switch steps as fractions of --total-timesteps (the paper: T/8, T/3, T/2)."""
    resets: list[str] = field(default_factory=lambda: ["none"])
    """reset ablations (ignored for --curricula off)."""
    total_timesteps: int = 1_000_000
    """environment steps of every run."""
    runs_dir: str = "runs"
    """parent directory of the run directories."""
    extra: list[str] = field(default_factory=list)
    """further flags passed unchanged to every run (e.g. --extra --torch-threads 2)."""
    dry_run: bool = False
    """print the commands instead of running them."""


def check(args: SweepArgs) -> None:
    """Reject unknown grid values before any run starts."""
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


def commands(args: SweepArgs) -> list[tuple[str, list[str]]]:
    """``(run_name, argv)`` of every grid point."""
    out = []
    grid = itertools.product(
        args.algos, args.envs, args.w_c, args.curricula, args.resets, args.seeds
    )
    seen = set()
    for algo, env, w_c, curriculum, reset, seed in grid:
        reset = "none" if curriculum == "off" else reset
        variants = [None]
        if curriculum == "static":
            variants = [int(f * args.total_timesteps) for f in args.switch_fractions]
        for switch_step in variants:
            label = curriculum if switch_step is None else f"static{switch_step}"
            name = f"{algo}__{env.replace('/', '_')}__{label}__{reset}__wc{w_c:g}__s{seed}"
            if name in seen:
                continue
            seen.add(name)
            argv = [
                sys.executable, "-m", f"rc_agents.{algo}",
                "--env-id", env, "--w-c", str(w_c), "--seed", str(seed),
                "--curriculum", curriculum, "--reset-on-switch", reset,
                "--total-timesteps", str(args.total_timesteps),
                "--runs-dir", args.runs_dir, "--run-name", name,
            ]  # fmt: skip
            if switch_step is not None:
                argv += ["--switch-step", str(switch_step)]
            out.append((name, argv + list(args.extra)))
    return out


def main(args: SweepArgs) -> int:
    """Run (or print) the grid; returns the number of failed runs."""
    check(args)
    failed = 0
    for name, argv in commands(args):
        run_dir = Path(args.runs_dir) / name
        if (run_dir / "summary.json").exists():  # written only when a run finishes
            print(f"done     {name}")
            continue
        if (run_dir / "checkpoint.pt").exists():
            argv = [*argv[:3], "--resume", str(run_dir)]
        print(("         " if args.dry_run else "running  ") + " ".join(argv[1:]), flush=True)
        if not args.dry_run and subprocess.run(argv).returncode != 0:
            failed += 1
            print(f"FAILED   {name}", flush=True)
    return failed


if __name__ == "__main__":
    import tyro

    sys.exit(1 if main(tyro.cli(SweepArgs)) else 0)
