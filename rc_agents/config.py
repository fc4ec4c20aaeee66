"""Flags shared by RC-TD3 and RC-SAC, their validation and the per-family defaults.

Defaults are the paper's (Freitag et al., Sec. V-C): 2x256 ReLU networks, lr 3e-4, Polyak step 0.005
(tau_targ = 0.995), batch 128, buffer 1e6, replay ratio 1 with iterations of 1000 env steps, m = 20.
Values that differ per env family are ``None`` here and resolved by the agent from
``env.unwrapped.metadata["reward_family"]`` when the user gives no flag; the resolved values are
what ``config.json`` records.
"""

from __future__ import annotations

import dataclasses
import math
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import torch

import rc_envs.kwargs
from rc_agents.curriculum import RELATIVE_RULES, RULES, TRANSITIONS, is_step_count
from rc_agents.heads import CRITICS, DECOMPOSED, HEAD_LOSSES


@dataclass
class TrainArgs:
    """Flags of every agent (see the algorithm's ``Args`` for the rest)."""

    env_id: str = "rc_envs/cartpole-swingup-v0"
    """Gymnasium ID of an env that carries a RewardSpec: an rc_envs ID, or module:ID for your own
    (the module is imported first, and registers the ID; docs/tutorials/02-your-own-reward.md)."""
    w_c: float | None = None
    """constraint weight passed to the env as ``w_c`` (default: the env's own)."""
    env_kwargs: tuple[str, ...] = ()
    """further keyword arguments of ``gym.make`` as KEY=VALUE (VALUE parsed as JSON when it is, e.g.
    ``base_terms=gpv time_limit=200``); written to config.json."""
    seed: int = 1
    """seed of numpy, torch, python and the env episodes; the same seed on the same machine (CPU
    model and packages) gives the same metrics (docs/agents.md, "Reproducibility")."""
    total_timesteps: int = 1_000_000
    """environment steps T of the run."""
    steps_per_iter: int = 1000
    """env steps per iteration; each iteration then runs as many gradient steps (replay ratio 1)."""
    learning_starts: int = 10_000
    """random-action warm-up: uniform random actions and no gradient steps before this env step."""
    buffer_size: int = 1_000_000
    """replay buffer capacity in rows (one per transition, plus one per episode end)."""
    batch_size: int = 128
    """minibatch size of every gradient step."""
    hidden: tuple[int, ...] = (256, 256)
    """hidden layer sizes of the actor and of each critic."""
    learning_rate: float = 3e-4
    """Adam learning rate of the actor, the critics (and alpha for SAC)."""
    tau: float = 0.005
    """Polyak step of the target networks (the paper's tau_targ = 0.995 is 1 - tau)."""
    gamma: float | None = None
    """discount factor (default per family: see the description above)."""
    curriculum: Literal["auto", "static", "off"] = "auto"
    """reward curriculum: auto switch, static switch at --switch-step, or off (full reward)."""
    switch_rule: Literal["paper", "scale-free", "headroom"] | None = None
    """where the auto switch's threshold comes from: paper (an absolute --switch-threshold; the
    default where the family has the paper's value: dmc, robot), headroom (the fit loss must come
    down --switch-fraction of the way from its highest value to the lowest the term bounds allow;
    the default everywhere else) or scale-free (a margin of --switch-fraction of the base
    reward's whole value range). See docs/agents.md."""
    switch_threshold: float | None = None
    """Gamma_CR of the paper rule: the fit loss must stay below it (default per family)."""
    switch_fraction: float | None = None
    """rho of the headroom and scale-free rules (default 0.05): the fit loss must lie
    rho * (J_max + V+) (headroom) or rho * (V+ - V-) (scale-free) below the highest fit loss seen,
    J_max, with V+- the extreme discounted base returns the bounds allow."""
    switch_patience: int = 20
    """m: consecutive iterations with fit loss below the threshold before the auto switch."""
    switch_deadline: int | None = None
    """env step by which the auto switch happens at the latest, if its rule has not fired (not
    in the paper; default: no deadline). See docs/agents.md."""
    switch_step: int | None = None
    """env step of the static switch (required with --curriculum static; the paper: T/8, T/3, T/2)."""
    reset_on_switch: Literal["none", "weights", "buffer"] = "none"
    """ablation: on the switch re-initialise all networks and optimizers, or empty the buffer."""
    transition: Literal["hard", "ramp"] = "hard"
    """how phase 1 begins: hard (the paper: the full reward at once) or ramp (the weights move
    linearly from r_b's to r's, i.e. w_c rises from 0, over --ramp-steps env steps)."""
    ramp_steps: int | None = None
    """K: env steps of the ramp after the switch (default 100000; --transition ramp only)."""
    critic: Literal["scalar", "decomposed", "decomposed-separate"] = "scalar"
    """scalar (the paper: one value of r_cr) or decomposed (one value head per reward term, each
    trained on its own term from step 0; every use of a value takes w . Q at the curriculum's
    current weights, so a switch does not invalidate the critic); decomposed-separate: the same
    heads, each on hidden layers of its own instead of shared ones. See docs/agents.md."""
    head_loss: Literal["sum", "range"] | None = None
    """how the decomposed critic's per-head squared errors add up: sum, or range (each weighed by
    (R_max / R_i)^2, R_i the span of term i's discounted return from its bounds; default sum)."""
    eval_every: int = 100
    """deterministic evaluation every this many iterations (0: never)."""
    eval_episodes: int = 5
    """episodes per deterministic evaluation."""
    checkpoint_every: int = 50
    """write checkpoint.pt every this many iterations (always at the end; 0: only at the end)."""
    summary_window: int = 50_000
    """summary.json averages episodes that ended within this many final training steps."""
    run_name: str | None = None
    """run directory name under --runs-dir (default: <env>__<algo>__<seed>__<unix time>)."""
    runs_dir: str = "runs"
    """parent directory of run directories."""
    resume: str | None = None
    """continue the run in this directory exactly from its checkpoint.pt (no other flags)."""
    keep_checkpoints: tuple[int, ...] = ()
    """env steps (multiples of --steps-per-iter) at which to keep a copy of the checkpoint as
    checkpoints/step-<STEP>.pt, to start --branch-from runs from (each copy holds the buffer)."""
    branch_from: str | None = None
    """start a new run from a kept checkpoint of another run (RUN/checkpoints/step-<K>.pt): the
    trunk's networks, buffer, RNGs and log up to step K, then this run's own curriculum flags
    (--curriculum, --switch-*, --reset-on-switch, --transition, --ramp-steps); every other flag
    must be the trunk's. Refused unless the trunk was in phase 0 at K and this run's curriculum,
    offered the trunk's fit losses, would not have switched by K: the branch is then the run
    its flags give from scratch (bit for bit on the trunk's platform). See docs/agents.md."""
    progress: bool = True
    """show a progress bar (steps/s, phase, latest episode return)."""
    print_every: int = 10
    """with --no-progress, print one line (step, phase, last return, fit loss, steps/s) every
    this many iterations, for job logs (0: never)."""
    device: str = "auto"
    """where networks, batches and the update live: auto (CUDA when available, else CPU), cpu,
    cuda or cuda:N. May be given next to --resume (the continuation is then not bit-identical)."""
    torch_threads: int = 1
    """torch intra-op threads (0: torch's default). One is fastest for 2x256 nets at batch 128 on
    small CPUs and avoids thread oversubscription next to the simulator."""
    compile: bool = False
    """compile the update with torch.compile (eager's maths and random numbers, equal up to
    rounding; the first updates wait tens of seconds for the compiler). Off by default: slower
    than eager on the project's 2-core CPU (docs/performance.md)."""


class ConfigError(ValueError):
    """A flag value the agents cannot run with; raised before any work."""


DEFAULT_SWITCH_FRACTION = 0.05  # the paper's TD3 thresholds are about 5 % of V+ (docs/agents.md)
DEFAULT_RELATIVE_RULE = "headroom"  # the rule of families without the paper's Gamma
DEFAULT_RAMP_STEPS = 100_000
DEFAULT_HEAD_LOSS = "sum"

# Flags accepted next to --resume: the output flags, and the device (which changes the last bits).
RESUMABLE_FLAGS = ("resume", "progress", "print_every", "device")
# Flags a --branch-from run sets for itself: its curriculum, and what only names or logs the run.
CURRICULUM_FLAGS = (
    "curriculum", "switch_rule", "switch_threshold", "switch_fraction", "switch_patience",
    "switch_deadline", "switch_step", "reset_on_switch", "transition", "ramp_steps",
)  # fmt: skip
OUTPUT_FLAGS = (
    "run_name", "runs_dir", "resume", "branch_from", "keep_checkpoints", "checkpoint_every",
    "progress", "print_every", "device",
)  # fmt: skip
DEVICE = re.compile(r"auto|cpu|cuda(:\d+)?")


def parse_env_kwargs(pairs: tuple[str, ...] | list[str]) -> dict[str, Any]:
    """``["k=v", ...]`` as a dict, as :func:`rc_envs.kwargs.parse_env_kwargs` reads them; the
    constraint weight has its own flag."""
    try:
        out = rc_envs.kwargs.parse_env_kwargs(pairs)
    except ValueError as e:
        raise ConfigError(str(e)) from None
    if "w_c" in out:
        raise ConfigError("pass the constraint weight as --w-c, not in --env-kwargs")
    return out


def resolve_device(name: str) -> torch.device:
    """The torch device of ``--device`` (``auto``: CUDA when available, else CPU); ``cuda`` and
    ``cuda:N`` must name a CUDA device this machine has."""
    if not DEVICE.fullmatch(name):
        raise ConfigError(f"--device must be auto, cpu, cuda or cuda:N, got {name!r}")
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    device = torch.device(name)
    if device.type == "cuda":
        count = torch.cuda.device_count() if torch.cuda.is_available() else 0
        if count == 0:
            raise ConfigError(
                f"--device {name}, but this torch build or machine has no CUDA device"
            )
        if device.index is not None and device.index >= count:
            raise ConfigError(
                f"--device {name}, but this machine has {count} CUDA device(s): cuda:0 to "
                f"cuda:{count - 1}"
            )
    return device


def check_common(args: TrainArgs) -> None:
    """Raise ``ConfigError`` naming the flag for any invalid value of the shared flags."""
    positive = {
        "total_timesteps": args.total_timesteps,
        "steps_per_iter": args.steps_per_iter,
        "batch_size": args.batch_size,
        "switch_patience": args.switch_patience,
        "eval_episodes": args.eval_episodes,
        "summary_window": args.summary_window,
    }
    non_negative = {
        "learning_starts": args.learning_starts,
        "eval_every": args.eval_every,
        "checkpoint_every": args.checkpoint_every,
        "torch_threads": args.torch_threads,
        "print_every": args.print_every,
    }
    for name, value in {**positive, **non_negative}.items():
        if not isinstance(value, int) or isinstance(value, bool):
            raise ConfigError(f"--{flag(name)} must be an integer, got {value!r}")
        if value < (1 if name in positive else 0):
            bound = "positive" if name in positive else "non-negative"
            raise ConfigError(f"--{flag(name)} must be {bound}, got {value}")
    if args.total_timesteps <= args.learning_starts:
        raise ConfigError(
            f"--total-timesteps {args.total_timesteps} is not above --learning-starts "
            f"{args.learning_starts}: the run would make no gradient step"
        )
    if not isinstance(args.buffer_size, int) or args.buffer_size < 2:
        raise ConfigError(f"--buffer-size must be an integer >= 2, got {args.buffer_size!r}")
    if not (math.isfinite(args.learning_rate) and args.learning_rate > 0):
        raise ConfigError(f"--learning-rate must be positive, got {args.learning_rate}")
    if not (0 < args.tau <= 1):
        raise ConfigError(f"--tau must be in (0, 1], got {args.tau}")
    if args.gamma is not None and not (0 <= args.gamma < 1):
        raise ConfigError(f"--gamma must be in [0, 1), got {args.gamma}")
    if args.w_c is not None and not (math.isfinite(args.w_c) and args.w_c >= 0):
        raise ConfigError(f"--w-c must be a non-negative finite number, got {args.w_c}")
    if not args.hidden or any(
        not isinstance(h, int) or isinstance(h, bool) or h < 1 for h in args.hidden
    ):
        raise ConfigError(f"--hidden must be one or more positive integers, got {args.hidden}")
    if not isinstance(args.device, str) or not DEVICE.fullmatch(args.device):
        raise ConfigError(f"--device must be auto, cpu, cuda or cuda:N, got {args.device!r}")
    parse_env_kwargs(args.env_kwargs)
    if args.curriculum == "static":
        if args.switch_step is None:
            raise ConfigError("--curriculum static needs --switch-step (e.g. T/8, T/3 or T/2)")
        if args.switch_step < 0:
            raise ConfigError(f"--switch-step must be non-negative, got {args.switch_step}")
    elif args.switch_step is not None:
        raise ConfigError(
            f"--switch-step is used only with --curriculum static, not {args.curriculum}"
        )
    if args.switch_threshold is not None and not math.isfinite(args.switch_threshold):
        raise ConfigError(f"--switch-threshold must be finite, got {args.switch_threshold}")
    if args.curriculum == "off" and args.reset_on_switch != "none":
        raise ConfigError("--reset-on-switch needs a curriculum that switches (auto or static)")
    check_switch_flags(args)
    check_critic_flags(args)
    check_kept_checkpoints(args)


def check_critic_flags(args: TrainArgs) -> None:
    """``--critic`` and ``--head-loss``: known values, and the head loss only where it acts."""
    if args.critic not in CRITICS:
        raise ConfigError(f"--critic must be one of {list(CRITICS)}, got {args.critic!r}")
    if args.head_loss is not None:
        if args.head_loss not in HEAD_LOSSES:
            raise ConfigError(
                f"--head-loss must be one of {list(HEAD_LOSSES)}, got {args.head_loss!r}"
            )
        if args.critic not in DECOMPOSED:
            raise ConfigError(
                "--head-loss is used only with --critic decomposed or decomposed-separate"
            )


def check_kept_checkpoints(args: TrainArgs) -> None:
    """``--keep-checkpoints``: iteration boundaries inside the run."""
    for step in args.keep_checkpoints:
        inside = is_step_count(step) and 0 < step < args.total_timesteps
        if not (inside and step % args.steps_per_iter == 0):
            raise ConfigError(
                f"--keep-checkpoints {step!r}: a kept checkpoint lies at an iteration boundary "
                f"inside the run, a multiple of --steps-per-iter {args.steps_per_iter} below "
                f"--total-timesteps {args.total_timesteps}"
            )


def branch_conflicts(args: TrainArgs, trunk: dict[str, Any]) -> list[str]:
    """The resolved flags of a ``--branch-from`` run that differ from its trunk's (``trunk``: the
    checkpoint's ``args``) although only the curriculum and the output flags may."""
    free = {*CURRICULUM_FLAGS, *OUTPUT_FLAGS}
    ours = dataclasses.asdict(args)
    return [
        name
        for name in ours
        if name not in free and _as_json(ours[name]) != _as_json(trunk.get(name))
    ]


def _as_json(value: Any) -> Any:
    """Tuples as lists, as a checkpoint's ``args`` round-trip holds them."""
    return list(value) if isinstance(value, tuple) else value


def check_switch_flags(args: TrainArgs) -> None:
    """The flags of the switch rule and the transition: known values, and only where they act."""
    if args.switch_rule not in (None, *RULES):
        raise ConfigError(f"--switch-rule must be one of {list(RULES)}, got {args.switch_rule!r}")
    if args.transition not in TRANSITIONS:
        raise ConfigError(
            f"--transition must be one of {list(TRANSITIONS)}, got {args.transition!r}"
        )
    if args.curriculum != "auto":
        for name in ("switch_rule", "switch_fraction", "switch_deadline"):
            if getattr(args, name) is not None:
                raise ConfigError(f"--{flag(name)} is used only with --curriculum auto")
    if args.switch_rule in RELATIVE_RULES and args.switch_threshold is not None:
        raise ConfigError(
            "--switch-threshold is the paper rule's Gamma: drop it, or use --switch-rule paper"
        )
    if args.switch_fraction is not None:
        if args.switch_rule == "paper" or (
            args.switch_rule is None and args.switch_threshold is not None
        ):
            raise ConfigError(
                "--switch-fraction is used only with --switch-rule headroom or scale-free"
            )
        if not (math.isfinite(args.switch_fraction) and 0 < args.switch_fraction <= 1):
            raise ConfigError(f"--switch-fraction must be in (0, 1], got {args.switch_fraction}")
    if args.switch_deadline is not None and not is_step_count(args.switch_deadline):
        raise ConfigError(
            f"--switch-deadline must be a non-negative integer, got {args.switch_deadline!r}"
        )
    if args.curriculum == "off" and args.transition != "hard":
        raise ConfigError("--transition ramp needs a curriculum that switches (auto or static)")
    if args.ramp_steps is not None:
        if args.transition != "ramp":
            raise ConfigError("--ramp-steps is used only with --transition ramp")
        if isinstance(args.ramp_steps, bool) or not isinstance(args.ramp_steps, int):
            raise ConfigError(f"--ramp-steps must be an integer, got {args.ramp_steps!r}")
        if args.ramp_steps < 0:
            raise ConfigError(f"--ramp-steps must be non-negative, got {args.ramp_steps}")


def resolve_switch(args: TrainArgs, family: str | None, paper_threshold: float | None) -> TrainArgs:
    """``args`` with the switch rule and its parameters filled in (see ``check_switch_flags``).

    ``paper_threshold`` is the algorithm's Gamma for ``family`` (None where the paper gives none).
    The auto switch without a rule takes ``paper`` when a threshold is given or known, else
    ``DEFAULT_RELATIVE_RULE``; a ramp without ``--ramp-steps`` takes ``DEFAULT_RAMP_STEPS``; the decomposed
    critic without ``--head-loss`` takes ``DEFAULT_HEAD_LOSS``.
    """
    updates: dict[str, Any] = {}
    if args.critic in DECOMPOSED and args.head_loss is None:
        updates["head_loss"] = DEFAULT_HEAD_LOSS
    if args.transition == "ramp" and args.ramp_steps is None:
        updates["ramp_steps"] = DEFAULT_RAMP_STEPS
    if args.curriculum == "auto":
        threshold = paper_threshold if args.switch_threshold is None else args.switch_threshold
        rule = args.switch_rule or ("paper" if threshold is not None else DEFAULT_RELATIVE_RULE)
        if rule == "paper":
            if threshold is None:
                raise ConfigError(
                    f"--switch-rule paper needs --switch-threshold: the paper gives no Gamma for "
                    f"env family {family!r} (--switch-rule headroom derives one from the "
                    "reward's term bounds)"
                )
            updates.update(switch_rule="paper", switch_threshold=threshold)
        else:
            fraction = args.switch_fraction or DEFAULT_SWITCH_FRACTION
            updates.update(switch_rule=rule, switch_fraction=fraction)
    return dataclasses.replace(args, **updates)


def checks_that_cannot_pass(args: TrainArgs, value_high: float | None) -> list[str]:
    """What of the resolved flags can never act in this run, one sentence each (empty: none).

    ``value_high`` is V+, the highest discounted base return the bounds allow (None: unbounded);
    the fit loss ``J = -Q`` of a critic within the bounds never falls below ``-V+``.
    """
    notes = []
    iterations = -(-args.total_timesteps // args.steps_per_iter)
    if args.curriculum == "auto":
        # the first check offered a fit loss follows the first iteration with gradient steps
        warm = -(-max(args.learning_starts, 1) // args.steps_per_iter)
        checks = max(iterations - warm, 0)
        if checks < args.switch_patience:
            notes.append(
                f"--switch-patience {args.switch_patience} needs {args.switch_patience} "
                f"consecutive checks with a fit loss, and this run makes {checks} (one every "
                f"{args.steps_per_iter} steps after the --learning-starts {args.learning_starts} "
                "warm-up): the rule can never fire"
            )
        paper = args.switch_rule == "paper" and value_high is not None
        if paper and args.switch_threshold < -value_high:
            notes.append(
                f"--switch-threshold {args.switch_threshold:g} lies below {-value_high:g}, the "
                "lowest fit loss -V+ the term bounds allow: the paper rule can never fire"
            )
        if args.switch_deadline is not None and args.switch_deadline >= args.total_timesteps:
            notes.append(
                f"--switch-deadline {args.switch_deadline} is not before the end of the run "
                f"(--total-timesteps {args.total_timesteps}): it never acts"
            )
    if args.curriculum == "static" and args.switch_step >= args.total_timesteps:
        notes.append(
            f"--switch-step {args.switch_step} is not before the end of the run: it trains on "
            "r_b throughout"
        )
    if args.eval_every and iterations < args.eval_every:
        notes.append(
            f"--eval-every {args.eval_every} iterations, and this run has {iterations}: no "
            "evaluation runs"
        )
    return notes


def flag(name: str) -> str:
    """The CLI spelling of a field name."""
    return name.replace("_", "-")


def changed_fields(args: TrainArgs) -> list[str]:
    """Fields whose value differs from the dataclass default (to reject flags next to --resume)."""
    out = []
    for f in dataclasses.fields(args):
        default = f.default if f.default is not dataclasses.MISSING else None
        if getattr(args, f.name) != default:
            out.append(f.name)
    return out


def resolve(args: TrainArgs, family: str | None, defaults: dict[str, dict]) -> TrainArgs:
    """``args`` with every ``None`` field that has a default for ``family`` filled in.

    ``defaults`` maps a field name to ``{family: value}``; the key ``None`` is the value for envs
    of no known family. A field still ``None`` after this has no default for the family.
    """
    updates = {}
    for name, per_family in defaults.items():
        if getattr(args, name) is None:
            value = per_family.get(family, per_family.get(None))
            if value is not None:
                updates[name] = value
    return dataclasses.replace(args, **updates)


def cli(main: Callable[[Any], Any], args_type: type) -> None:
    """Parse ``args_type`` with tyro and run ``main``; flag and env errors exit with a clear message."""
    import tyro

    from rc_agents.envs import EnvError

    # The agent module's docstring (usage, per-family defaults) is the --help description.
    args = tyro.cli(args_type, description=sys.modules[main.__module__].__doc__)
    try:
        main(args)
    except (ConfigError, EnvError) as e:
        sys.exit(f"error: {e}")
