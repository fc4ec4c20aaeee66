"""A grid of runs: its flags (``SweepArgs``), their checks, its points, and the one function that
turns a point into a command line (``command``).

Each point gets the deterministic name
``<algo>__<env>__<curriculum>[-ramp<K>]__<reset>__wc<w_c>[__<key>-<value>...][__critic-<critic>]__s<seed>``. A point
whose run directory has a ``summary.json`` is skipped, one with only a ``checkpoint.pt`` is resumed
(``plan``). ``run_point`` runs one point to its end with the command derived when it starts, so a
retried or requeued point resumes too: the local pool of ``rc_agents.experiments.sweep`` and the
engines of ``rc_agents.experiments.engines`` (Slurm through submitit, Ray) all run points through
it. The grid is ordered seed by seed, so the first finished points already compare every
configuration.
"""

from __future__ import annotations

import dataclasses
import fcntl
import importlib.util
import itertools
import shlex
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal, NamedTuple

import tyro

ALGOS = ("rc_td3", "rc_sac")
CURRICULA = ("auto", "static", "off")
RESETS = ("none", "weights", "buffer")
TRANSITIONS = ("hard", "ramp")
CRITICS = ("scalar", "decomposed", "decomposed-separate")
TRUNK_FIELDS = ("algo", "env", "wc", "seed", "critic")
"""the fields of a point that --branch-from's template may name."""
# The package each non-local backend imports, and the extra that installs it.
ENGINES = {"submitit": ("submitit", "slurm"), "ray": ("ray", "ray")}
# Flags that only a backend reads: set for another backend they are an error.
BACKEND_FLAGS = {
    "address": ("ray",),
    "max_retries": ("submitit", "ray"),
    "slurm_partition": ("submitit",),
    "timeout_min": ("submitit",),
    "submitit_cluster": ("submitit",),
    "submitit_dir": ("submitit",),
}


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
    transitions: list[str] = field(default_factory=lambda: ["hard"])
    """how phase 1 begins: hard and/or ramp (ignored for --curricula off)."""
    critics: list[str] = field(default_factory=lambda: ["scalar"])
    """the agents' critic: scalar (the paper), decomposed (one value head per term) and/or
    decomposed-separate (the same heads, each on hidden layers of its own)."""
    ramp_steps: int = 100_000
    """K of every ramp point: env steps over which w_c rises after the switch."""
    env_kwargs: list[str] = field(default_factory=list)
    """env keyword arguments to grid over, KEY=V1,V2,... (e.g. base_terms=gp,gpv,gpa)."""
    total_timesteps: int = 1_000_000
    """environment steps of every run."""
    runs_dir: str = "runs"
    """parent directory of the run directories (Slurm, Ray: on a filesystem all nodes share)."""
    jobs: int | None = None
    """points run at a time (local default: CPU cores // torch threads of one run; submitit: the
    array's parallelism; ray: tasks in flight; default for both: no limit)."""
    extra: str = ""
    """further flags for every run, as one shell-quoted string (--extra="--torch-threads 2")."""
    branch_from: str | None = None
    """the trunk each run branches from (the agents' --branch-from): a path with the point's
    fields {algo}, {env} and {wc} as in run names ({env}: the ID with "/" as "_"), {seed},
    {critic}, e.g. runs/{algo}__{env}__static250000__none__wc{wc}__s{seed}. Run the trunks
    (--extra="--keep-checkpoints ...") in a sweep of their own first: a branch starts from the
    latest kept checkpoint there is when it starts (docs/agents.md, "Branching")."""
    dry_run: bool = False
    """print the commands instead of running them."""
    list_grid: Annotated[bool, tyro.conf.arg(name="list")] = False
    """print every point as INDEX<TAB>NAME<TAB>COMMAND, one a line, and exit."""
    index: int | None = None
    """run point INDEX of --list alone, on this machine (e.g. $SLURM_ARRAY_TASK_ID)."""
    backend: Literal["local", "submitit", "ray"] = "local"
    """local: a pool of --jobs processes; submitit: a Slurm job array; ray: one Ray task a point."""
    address: str | None = None
    """ray: the cluster's address ("auto": this node's cluster; default: start a local Ray)."""
    max_retries: int = 3
    """submitit: requeues of a timed-out job; ray: retries of a task whose worker died."""
    slurm_partition: str | None = None
    """submitit: the Slurm partition (default: the cluster's)."""
    timeout_min: int = 1440
    """submitit: time limit of one job in minutes; a timed-out job is requeued and resumes."""
    submitit_cluster: Literal["slurm", "local"] = "slurm"
    """submitit: slurm, or local (the jobs as processes on this machine, for testing)."""
    submitit_dir: str | None = None
    """submitit: folder of its job files and logs (default: <runs_dir>/submitit)."""


class Point(NamedTuple):
    """One grid point."""

    algo: str
    env: str
    w_c: float
    curriculum: str
    reset: str
    switch_step: int | None
    transition: str
    env_kwargs: tuple[tuple[str, str], ...]
    seed: int
    critic: str = "scalar"


def parse_grid_kwargs(specs: list[str]) -> list[tuple[tuple[str, str], ...]]:
    """``["k=a,b", "j=c"]`` -> every combination ``((k, a), (j, c)), ((k, b), (j, c))``."""
    axes = []
    for spec in specs:
        key, sep, values = spec.partition("=")
        if not sep or not key.isidentifier() or not values or "" in values.split(","):
            raise SystemExit(f"error: --env-kwargs takes KEY=V1,V2,..., got {spec!r}")
        axes.append([(key, v) for v in values.split(",")])
    return [tuple(combo) for combo in itertools.product(*axes)]


def torch_threads(extra: str) -> int:
    """The ``--torch-threads`` of one run in ``extra`` (the agents' default 1; 0: all cores)."""
    flags = shlex.split(extra)
    for i, flag in enumerate(flags):
        if flag == "--torch-threads" and i + 1 < len(flags):
            return int(flags[i + 1])
        if flag.startswith("--torch-threads="):
            return int(flag.partition("=")[2])
    return 1


def check(args: SweepArgs) -> None:
    """Reject bad grid values, flags and missing engines before any run starts."""
    for name, values, allowed in (
        ("algos", args.algos, ALGOS),
        ("curricula", args.curricula, CURRICULA),
        ("resets", args.resets, RESETS),
        ("transitions", args.transitions, TRANSITIONS),
        ("critics", args.critics, CRITICS),
    ):
        unknown = set(values) - set(allowed)
        if unknown:
            raise SystemExit(f"error: --{name} {sorted(unknown)} not in {list(allowed)}")
    if args.ramp_steps < 0:
        raise SystemExit(f"error: --ramp-steps must be non-negative, got {args.ramp_steps}")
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
    try:
        threads = torch_threads(args.extra)
    except ValueError as e:  # unbalanced quotes or a non-integer --torch-threads
        raise SystemExit(f"error: --extra {args.extra!r}: {e}") from None
    check_backend(args, threads)
    if args.branch_from is not None:
        try:
            commands(args)
        except (KeyError, IndexError) as e:
            raise SystemExit(
                f"error: --branch-from {args.branch_from!r}: no field {e} (the fields: "
                f"{', '.join('{' + k + '}' for k in TRUNK_FIELDS)})"
            ) from None
        except ValueError as e:
            raise SystemExit(f"error: --branch-from {args.branch_from!r}: {e}") from None
    import gymnasium as gym

    import rc_envs  # noqa: F401  (registers the IDs)

    for env in args.envs:
        module, sep, env_id = env.partition(":")
        try:
            if sep:  # a module:ID registers its ID on import, as gym.make imports it
                importlib.import_module(module)
            gym.spec(env_id if sep else env)
        except ImportError as e:
            raise SystemExit(f"error: --envs {env!r}: cannot import {module!r}: {e}") from None
        except gym.error.Error as e:
            raise SystemExit(f"error: --envs {env!r}: {e}") from None
    if args.index is not None:
        n = len(points(args))
        if not 0 <= args.index < n:
            raise SystemExit(
                f"error: --index {args.index} out of range: the grid has {n} points, 0 to {n - 1}"
            )


def check_backend(args: SweepArgs, threads: int) -> None:
    """The backend flags of ``check``: known combinations, an installed engine, a runs dir."""
    defaults = {f.name: f.default for f in dataclasses.fields(SweepArgs)}
    for name, backends in BACKEND_FLAGS.items():
        if getattr(args, name) != defaults[name] and args.backend not in backends:
            flag = name.replace("_", "-")
            raise SystemExit(f"error: --{flag} is a flag of --backend {' or '.join(backends)}")
    if args.index is not None and (args.list_grid or args.backend != "local"):
        raise SystemExit("error: --index runs one point here: it takes no --list or --backend")
    if args.max_retries < 0 or args.timeout_min < 1:
        raise SystemExit("error: --max-retries must be >= 0 and --timeout-min >= 1")
    if args.backend != "local":
        package, extra = ENGINES[args.backend]
        if importlib.util.find_spec(package) is None:
            raise SystemExit(
                f"error: --backend {args.backend} needs the {package!r} package: "
                f"pip install 'reward-curriculum[{extra}]'"
            )
        if threads == 0:
            raise SystemExit(
                f"error: --backend {args.backend} reserves --torch-threads CPUs for a run: "
                "give --extra a number of threads, not 0"
            )
        slurm = args.backend == "submitit" and args.submitit_cluster == "slurm"
        if slurm and shutil.which("sbatch") is None:
            raise SystemExit(
                "error: --backend submitit submits to Slurm, but there is no sbatch here "
                "(--submitit-cluster local runs the jobs as processes on this machine)"
            )
    elsewhere = args.index is not None or args.backend != "local"
    if not elsewhere or args.list_grid or args.dry_run:
        return
    parent = Path(args.runs_dir).resolve().parent
    if not parent.is_dir():  # a mistyped shared path would otherwise be created on one node
        raise SystemExit(
            f"error: --runs-dir {args.runs_dir}: {parent} does not exist "
            "(for an array job or a cluster, put the runs on a filesystem every node shares)"
        )


def points(args: SweepArgs) -> list[Point]:
    """The grid, seed by seed; ``curriculum off`` has no reset ablation or transition and one
    point per seed."""
    out, seen = [], set()
    kwarg_grid = parse_grid_kwargs(args.env_kwargs)
    grid = itertools.product(
        args.seeds, args.algos, args.envs, args.w_c, kwarg_grid, args.curricula, args.resets,
        args.transitions, args.critics,
    )  # fmt: skip
    for seed, algo, env, w_c, kwargs, curriculum, reset, transition, critic in grid:
        if curriculum == "off":
            reset, transition = "none", "hard"
        steps = [None]
        if curriculum == "static":
            steps = [int(f * args.total_timesteps) for f in args.switch_fractions]
        for step in steps:
            point = Point(algo, env, w_c, curriculum, reset, step, transition, kwargs, seed, critic)
            if point not in seen:
                seen.add(point)
                out.append(point)
    return out


def command_name(point: Point, args: SweepArgs) -> str:
    """The run name of one grid point (the module docstring's pattern)."""
    label = point.curriculum if point.switch_step is None else f"static{point.switch_step}"
    if point.transition == "ramp":
        label += f"-ramp{args.ramp_steps}"
    kwargs = "".join(f"__{k}-{v}" for k, v in point.env_kwargs)
    critic = "" if point.critic == "scalar" else f"__critic-{point.critic}"
    return (
        f"{point.algo}__{point.env.replace('/', '_')}__{label}__{point.reset}"
        f"__wc{point.w_c:g}{kwargs}{critic}__s{point.seed}"
    )


def command(point: Point, args: SweepArgs) -> tuple[str, list[str]]:
    """``(run_name, argv)`` of one grid point: the one place a point becomes a command line."""
    name = command_name(point, args)
    argv = [
        sys.executable, "-m", f"rc_agents.{point.algo}",
        "--env-id", point.env, "--w-c", str(point.w_c), "--seed", str(point.seed),
        "--curriculum", point.curriculum, "--reset-on-switch", point.reset,
        "--total-timesteps", str(args.total_timesteps),
        "--runs-dir", args.runs_dir, "--run-name", name,
    ]  # fmt: skip
    if point.switch_step is not None:
        argv += ["--switch-step", str(point.switch_step)]
    if point.transition == "ramp":
        argv += ["--transition", "ramp", "--ramp-steps", str(args.ramp_steps)]
    if point.env_kwargs:
        argv += ["--env-kwargs", *(f"{k}={v}" for k, v in point.env_kwargs)]
    if point.critic != "scalar":
        argv += ["--critic", point.critic]
    if args.branch_from is not None:
        argv += ["--branch-from", trunk(point, args)]
    return name, argv + shlex.split(args.extra)


def trunk(point: Point, args: SweepArgs) -> str:
    """The point's ``--branch-from`` path: the template with the point's fields. Raises
    ``KeyError`` for a field the template names that a point has not, and ``ValueError`` for a
    point that would branch from its own run."""
    fields = dict(zip(TRUNK_FIELDS, (point.algo, point.env.replace("/", "_"), f"{point.w_c:g}",
                                     point.seed, point.critic), strict=True))  # fmt: skip
    path = args.branch_from.format(**fields)
    own = Path(args.runs_dir) / command_name(point, args)
    if Path(path).resolve() == own.resolve():
        raise ValueError(f"{own.name} would branch from itself: run the trunks in their own sweep")
    return path


def commands(args: SweepArgs) -> list[tuple[str, list[str]]]:
    """``(run_name, argv)`` of every grid point."""
    return [command(p, args) for p in points(args)]


def plan(point: Point, args: SweepArgs) -> tuple[str, list[str] | None]:
    """``(run_name, argv)`` of the point as its run directory stands now: ``argv`` is None when
    the run finished (``summary.json``) and ``--resume <run_dir>`` when it has a checkpoint."""
    name, argv = command(point, args)
    run_dir = Path(args.runs_dir) / name
    if (run_dir / "summary.json").exists():  # written only when a run finishes
        return name, None
    if (run_dir / "checkpoint.pt").exists():
        argv = [*argv[:3], "--resume", str(run_dir)]
    return name, argv


def run_point(point: Point, args: SweepArgs, echo: Callable[[str], object] = print) -> bool:
    """Run one point to its end (skip it when finished, resume it when interrupted), its command
    and output appended to ``<runs_dir>/<name>.log``; True when it finished. Every backend runs
    points through this, so the command is derived where and when the point starts (a retry
    resumes), under a lock on the log that the run holds too (a point runs once at a time)."""
    name, _ = command(point, args)
    Path(args.runs_dir).mkdir(parents=True, exist_ok=True)
    with open(Path(args.runs_dir) / f"{name}.log", "a", encoding="utf-8") as log:
        try:
            fcntl.flock(log, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            echo(f"busy     {name}: another process runs it")
            return False
        except OSError:
            pass  # a filesystem without locks: run unguarded
        _, argv = plan(point, args)
        if argv is None:
            echo(f"done     {name}")
            return True
        argv = [*argv, "--no-progress"]  # the run's output goes to its log; one bar, the grid's
        echo(f"running  {' '.join(argv[1:])}")
        log.write(f"$ {shlex.join(argv)}\n")  # each try's command: a fresh start or a resume
        log.flush()
        ok = subprocess.run(argv, stdout=log, stderr=subprocess.STDOUT).returncode == 0
    echo(f"{'finished' if ok else 'FAILED  '} {name}")
    return ok
