"""Session: everything of a training run that is not the algorithm.

It owns the env, the TermReplayBuffer, the RewardCurriculum, the RNGs, the run directory
(``config.json``, ``metrics.jsonl``, TensorBoard, ``checkpoint.pt``, ``summary.json``) and the
progress bar, and offers the agent's main loop a handful of calls (Algorithm 1 of the paper)::

    while not run.done:
        run.collect(policy)              # steps_per_iter env steps into the buffer
        run.check_curriculum(agent)      # offer last iteration's fit loss; reset ablations
        for _ in range(run.updates_due()):
            agent.update(run.sample(), run.curriculum.weights())
        run.end_iteration(agent, agent.end_iteration())       # log, evaluate, checkpoint
    run.finish(agent)

With ``--no-progress`` the run prints one status line every ``--print-every`` iterations instead.

Exact resumption: checkpoints are written only at iteration boundaries. Every episode is reset with
a seed drawn from the run's numpy generator, and the checkpoint stores that seed and the actions taken
since; on resume the env is reset with the seed and the actions are replayed, which restores the env
exactly for any env that is deterministic given its reset seed (checked: the replayed observation
must equal the stored one bit for bit). A checkpoint loads on any device (``--device`` may be
given next to ``--resume``), exactly only on the one it was written on.
"""

from __future__ import annotations

import dataclasses
import json
import random
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch
from tqdm import tqdm

from rc_agents import __version__, checkpoint
from rc_agents.branch import (
    branch_point,
    kept_checkpoint,
    replay_checks,
    required_kept_steps,
    trunk_dir,
    trunk_log,
)
from rc_agents.buffer import TermReplayBuffer
from rc_agents.config import (
    RESUMABLE_FLAGS,
    ConfigError,
    TrainArgs,
    branch_conflicts,
    changed_fields,
    check_common,
    checks_that_cannot_pass,
    flag,
    parse_env_kwargs,
    resolve,
    resolve_device,
    resolve_switch,
)
from rc_agents.curriculum import RewardCurriculum, headroom_floor, scale_free_margin
from rc_agents.envs import (
    EnvError,
    EpisodeTracker,
    checked_terms,
    make_env,
    probe_first_step,
    reward_family,
)
from rc_agents.evaluation import evaluate
from rc_agents.heads import DECOMPOSED, head_loss_weights
from rc_agents.provenance import platform_record, same_platform
from rc_agents.runlog import METRICS_FORMAT, RunLogger, summarize, write_json
from rc_envs import reward_spec_of

CHECKPOINT_FORMAT = 2  # 2: torch.optim.Adam state dicts, nn.Sequential actors


def code_version() -> str:
    """The package version, and the git commit when the code runs from a checkout ("+dirty" when
    it has uncommitted changes), so a run records the code it ran."""
    root = Path(__file__).resolve().parent.parent
    try:
        commit = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short=12", "HEAD"],
            capture_output=True, text=True, timeout=10, check=True,
        ).stdout.strip()  # fmt: skip
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True, text=True, timeout=10, check=True,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return __version__
    return f"{__version__}+g{commit}{'.dirty' if dirty else ''}"


def saved_code_version(run_dir: Path, state: dict) -> str:
    """The code version that wrote a checkpoint: its own record, else the run's config.json's
    (checkpoints from before they recorded it), else "unknown"."""
    if "code_version" in state:
        return str(state["code_version"])
    try:
        config = json.loads((run_dir / "config.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return "unknown"
    return str(config.get("code_version", "unknown"))


def incompatible(run_dir: Path, state: dict, cause: str, option: str = "--resume") -> ConfigError:
    """The one-line refusal of a checkpoint this code cannot load, naming both code versions."""
    return ConfigError(
        f"{option} {run_dir}: the checkpoint was written by code version "
        f"{saved_code_version(run_dir, state)} and this code version {code_version()} cannot "
        f"load it ({cause.splitlines()[0]}); use the code that wrote it"
    )


def load_checkpoint(path: Path, algo: str, option: str) -> dict:
    """The checkpoint at ``path`` for ``option`` (--resume, --branch-from), refused with a
    ``ConfigError`` when it is missing, of another format or of another algorithm."""
    if not path.is_file():
        raise ConfigError(f"{option} {path}: no checkpoint there")
    state = checkpoint.load(path)
    if state.get("format") != CHECKPOINT_FORMAT:
        raise ConfigError(
            f"{option} {path}: checkpoint format {state.get('format')}, this version "
            f"reads format {CHECKPOINT_FORMAT} (see CHANGELOG.md)"
        )
    if state.get("algo") != algo:
        raise ConfigError(f"{option} {path}: checkpoint is {state.get('algo')}, not {algo}")
    return state


def resumed_args(args: TrainArgs, state: dict, run_dir: Path) -> TrainArgs:
    """The checkpoint's flags, with the output flags and a ``--device`` given next to --resume."""
    saved = state["args"]
    unknown = sorted(set(saved) - {f.name for f in dataclasses.fields(args)})
    if unknown:
        raise incompatible(run_dir, state, f"flags unknown here: {', '.join(unknown)}")
    given = {"resume": None, "progress": args.progress, "print_every": args.print_every}
    if args.device != "auto":
        given["device"] = args.device
    return type(args)(**{**saved, **given})


def check_branch(args: TrainArgs, trunk: dict, path: Path) -> None:
    """Refuse a ``--branch-from`` whose flags other than the curriculum's and the output flags
    differ from the trunk's (compared resolved); note a trunk made on another platform."""
    conflicts = branch_conflicts(args, trunk["args"])
    if conflicts:
        pairs = ", ".join(
            f"--{flag(name)} {getattr(args, name)!r} (the trunk's {trunk['args'].get(name)!r})"
            for name in conflicts
        )
        raise ConfigError(
            f"--branch-from {path}: a branch changes only the curriculum flags and the output "
            f"flags; {pairs}"
        )
    if int(trunk["step"]) >= args.total_timesteps:
        raise ConfigError(f"--branch-from {path}: the trunk had finished; nothing to branch")
    trunk_platform = trunk_config(path).get("platform")
    if trunk_platform is not None and not same_platform(trunk_platform, platform_record()):
        print(
            f"note: {trunk_dir(path)} ran on another platform ({trunk_platform['cpu']}): the "
            "branch is not bit-identical to a run of its flags from scratch here",
            file=sys.stderr,
        )


def latest_kept(path: Path) -> Path:
    """``path``, or for a trunk's folder its latest kept checkpoint (``ConfigError``: none)."""
    if not path.is_dir():
        return path
    try:
        return kept_checkpoint(path, required_kept_steps(path)[-1])
    except ValueError as e:
        raise ConfigError(f"--branch-from {path}: {e}") from None


def trunk_config(path: Path) -> dict:
    """The config.json of the run the checkpoint at ``path`` belongs to ({} when unreadable)."""
    try:
        return json.loads((trunk_dir(path) / "config.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


RUN_FILES = ("config.json", "metrics.jsonl", "events.out.tfevents.*", "checkpoints/step-*.pt")
"""What a run writes before its first checkpoint.pt."""


def clear_unfinished(run_dir: Path) -> None:
    """Remove what a run that ended before its first checkpoint left in ``run_dir`` (a fresh start
    must not append to its metrics or keep its TensorBoard events), saying so."""
    stale = sorted(p for pattern in RUN_FILES for p in run_dir.glob(pattern))
    if stale:
        print(
            f"note: {run_dir} held files of an earlier run that wrote no checkpoint "
            f"({', '.join(p.name for p in stale)}): removed, starting afresh",
            file=sys.stderr,
        )
    for path in stale:
        path.unlink()


class Agent(Protocol):
    """What the session needs from an algorithm."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic action (evaluation)."""

    def fit_loss(self) -> float | None:
        """Mean fit loss J_{pi,Q} of the last iteration's actor updates (None if there were none)."""

    def reset_parameters(self) -> None:
        """Re-initialise networks and optimizers (the weights-reset ablation)."""

    def state_dict(self) -> dict: ...

    def load_state_dict(self, state: dict) -> None: ...


class Session:
    """A training run's env, buffer, curriculum, RNGs, logs and checkpoints (see module docstring).

    Build one with ``Session.start``; ``args`` then holds the resolved flags written to config.json.
    """

    def __init__(
        self,
        args: TrainArgs,
        algo: str,
        run_dir: Path,
        env,
        family: str | None,
        margin: float | None = None,
        floor: float | None = None,
        head_weights: np.ndarray | None = None,
    ):
        self.args, self.algo, self.run_dir = args, algo, run_dir
        self.device = torch.device(args.device)
        self.env_kwargs = parse_env_kwargs(args.env_kwargs)
        self.env, self.family = env, family
        self.spec = reward_spec_of(env)
        self.obs_dim = int(np.prod(env.observation_space.shape))
        self.action_dim = int(np.prod(env.action_space.shape))
        self.low = env.action_space.low.astype(np.float32)
        self.high = env.action_space.high.astype(np.float32)
        random.seed(args.seed)
        torch.manual_seed(args.seed)
        self.rng = np.random.default_rng(args.seed)
        if args.torch_threads:
            torch.set_num_threads(args.torch_threads)
        self.buffer = TermReplayBuffer(
            args.buffer_size,
            env.observation_space.shape,
            self.action_dim,
            self.spec.n_terms,
            obs_dtype=env.observation_space.dtype,
            device=self.device,
        )
        self.curriculum = RewardCurriculum(
            self.spec,
            mode=args.curriculum,
            threshold=args.switch_threshold,
            patience=args.switch_patience,
            switch_step=args.switch_step,
            reset_on_switch=args.reset_on_switch,
            rule=args.switch_rule or "paper",
            margin=margin,
            fraction=args.switch_fraction,
            floor=floor,
            transition=args.transition,
            ramp_steps=args.ramp_steps or 0,
            deadline=args.switch_deadline,
            device=self.device,
        )
        self.head_loss_weights = head_weights
        """None for the scalar critic; the decomposed critic's weight of each term head's loss."""
        try:
            value_high = self.spec.value_range(self.spec.base_weights(), args.gamma)[1]
        except ValueError:  # a base term declares no bounds
            value_high = None
        self.notes = checks_that_cannot_pass(args, value_high)
        """What of the flags can never act in this run (config.json ``notes``)."""
        self.tracker = EpisodeTracker(self.spec)
        self.step = 0
        self.iteration = 0
        self.episode = 0
        self.last_return: float | None = None
        self.elapsed = 0.0  # wall seconds over all sessions of this run
        self._collected = 0
        self._t_iter = time.perf_counter()
        self._eval_env = None
        self._obs: np.ndarray | None = None
        self._episode_seed = 0
        self._episode_actions: list[np.ndarray] = []
        self._resume_state: dict | None = None  # the checkpoint to resume, or a branch's trunk
        self._branch_log: list[dict] | None = None  # a branch's log up to its trunk's step
        self._branch_checkpoint: Path | None = None  # the trunk's checkpoint it starts from
        self.logger: RunLogger | None = None
        self.bar: tqdm | None = None
        self._code_version = code_version()
        self._printed = (0, time.perf_counter())  # step and time of the last status line

    # ------------------------------------------------------------------ construction
    @classmethod
    def start(
        cls,
        args: TrainArgs,
        algo: str,
        defaults: dict[str, dict],
        check: Callable[[TrainArgs, Any], None] | None = None,
    ) -> Session:
        """Validate flags, make the env, resolve per-family defaults, open or resume the run dir.

        Everything that can be wrong with the flags fails here, with a ``ConfigError`` (or
        ``EnvError``) naming the problem, before any env step or file is written.
        ``check(args, env)`` validates the algorithm's own flags after resolution.
        """
        state = trunk = trunk_path = None
        if args.resume is not None:
            extra = [f for f in changed_fields(args) if f not in RESUMABLE_FLAGS]
            if extra:
                flags = ", ".join("--" + flag(f) for f in extra)
                raise ConfigError(
                    f"--resume continues a run with its saved flags; drop {flags} "
                    "(only --no-progress, --print-every and --device may be given)"
                )
            run_dir = Path(args.resume)
            if not (run_dir / "checkpoint.pt").is_file():
                raise ConfigError(f"--resume {run_dir}: no checkpoint.pt there")
            state = load_checkpoint(run_dir / "checkpoint.pt", algo, "--resume")
            try:
                args = resumed_args(args, state, run_dir)
            except (KeyError, TypeError) as e:
                raise incompatible(run_dir, state, f"{type(e).__name__}: {e}") from None
        elif args.branch_from is not None:  # a trunk's folder: its flags from its latest kept one
            trunk_path = latest_kept(Path(args.branch_from))
            trunk = load_checkpoint(trunk_path, algo, "--branch-from")
        check_common(args)
        try:
            device = resolve_device(args.device)
        except ConfigError as e:
            if state is None:
                raise
            raise ConfigError(
                f"--resume {run_dir} continues on the run's device: {e} (add --device cpu to "
                "continue on the CPU)"
            ) from None
        if state is not None and str(device) != state["args"].get("device"):
            print(
                f"note: {run_dir} trained on {state['args'].get('device')} and continues on "
                f"{device}: the continuation is not bit-identical to an uninterrupted run",
                file=sys.stderr,
            )
        env = make_env(args.env_id, args.w_c, parse_env_kwargs(args.env_kwargs))
        family = reward_family(env)
        others = {k: v for k, v in defaults.items() if k != "switch_threshold"}
        paper_threshold = defaults.get("switch_threshold", {}).get(family)
        try:
            args = resolve_switch(resolve(args, family, others), family, paper_threshold)
            margin = floor = None
            if args.switch_rule == "scale-free":
                margin = scale_free_margin(reward_spec_of(env), args.gamma, args.switch_fraction)
            if args.switch_rule == "headroom":
                floor = headroom_floor(reward_spec_of(env), args.gamma)
        except ConfigError:
            env.close()
            raise
        except ValueError as e:  # the reward's bounds cannot give the rule's margin or floor
            env.close()
            raise ConfigError(
                f"{e} (env family {family!r}); or pass --switch-threshold for the paper rule"
            ) from None
        head_weights = None
        if args.critic in DECOMPOSED:
            try:
                head_weights = head_loss_weights(reward_spec_of(env), args.gamma, args.head_loss)
            except ValueError as e:  # --head-loss range on terms without bounds
                env.close()
                raise ConfigError(f"{e}; or pass --head-loss sum") from None
        args = dataclasses.replace(args, device=str(device))
        if check is not None:
            try:
                check(args, env)
            except ConfigError:
                env.close()
                raise
        if trunk is not None:
            try:
                check_branch(args, trunk, trunk_path)
            except ConfigError:
                env.close()
                raise
        if state is None and family is None:  # a user's reward: its terms fail here, not at step 1
            try:
                probe_first_step(args.env_id, args.w_c, parse_env_kwargs(args.env_kwargs))
            except EnvError:
                env.close()
                raise
        if state is None:
            name = args.run_name or (
                f"{args.env_id.replace('/', '_')}__{algo}__{args.seed}__{int(time.time())}"
            )
            run_dir = Path(args.runs_dir) / name
            if (run_dir / "checkpoint.pt").exists():
                env.close()
                raise ConfigError(f"{run_dir} already holds a run; use --resume {run_dir}")
            if (run_dir / "summary.json").exists():
                env.close()
                raise ConfigError(
                    f"{run_dir} holds a finished run: give another --run-name or remove it"
                )
            args = dataclasses.replace(args, run_name=name)
            clear_unfinished(run_dir)
        session = cls(args, algo, run_dir, env, family, margin, floor, head_weights)
        session._resume_state = state
        if trunk is not None:
            session._branch(trunk, trunk_path)
        if state is None:  # a resumed run said them when it started
            for note in session.notes:
                print(f"note: {note}", file=sys.stderr)
        return session

    def _branch(self, trunk: dict, loaded: Path) -> None:
        """Bring the curriculum to the trunk's step with the trunk's fit losses, and keep the
        trunk's log as this run's from-scratch log (:mod:`rc_agents.branch`); ``restore`` then
        loads the rest of the trunk's state."""
        given = Path(self.args.branch_from)
        try:
            path = branch_point(given, self.curriculum) if given.is_dir() else given
            if path != loaded:  # a trunk's folder, and another kept checkpoint is the one
                trunk = load_checkpoint(path, self.algo, "--branch-from")
            log = trunk_log(trunk_dir(path), int(trunk["metrics_offset"]))
            self._branch_log = replay_checks(self.curriculum, log)
        except ValueError as e:  # ConfigError too
            self.env.close()
            raise ConfigError(f"--branch-from {given}: {e}") from None
        self._resume_state, self._branch_checkpoint = trunk, path
        print(
            f"branch: the state and log of {trunk_dir(path)} at step {trunk['step']} "
            f"({path.name}), then this run's curriculum ({self.args.curriculum})",
            file=sys.stderr,
        )

    def open(self, metrics_offset: int | None = None, log: list[dict] | None = None) -> None:
        """Create the run directory and logs (a fresh run, whose log starts with ``log`` when
        it is a branch), or truncate ``metrics.jsonl`` to ``metrics_offset`` bytes and
        TensorBoard to ``self.step`` (a resumed one)."""
        self.run_dir.mkdir(parents=True, exist_ok=True)
        if metrics_offset is None:
            config = {
                "algo": self.algo,
                **dataclasses.asdict(self.args),
                "env_kwargs": self.env_kwargs,
                "reward_family": self.family,
                "reward_spec": self.spec.to_json(),
                **self._switch_record(),
                "notes": self.notes,
                "obs_dim": self.obs_dim,
                "action_dim": self.action_dim,
                "episode_steps": getattr(self.env.spec, "max_episode_steps", None),
                "code_version": self._code_version,
                "metrics_format": METRICS_FORMAT,
                "platform": platform_record(),
            }
            if self.args.branch_from is not None:
                config["branched_from"] = self._branch_record()
            write_json(self.run_dir / "config.json", config)
            self.logger = RunLogger(self.run_dir)
            if log is None:
                self._new_episode()
            for record in log or []:
                values = {k: v for k, v in record.items() if k not in ("kind", "step")}
                self.logger.log(record["kind"], record["step"], values)
        else:
            self._record_resume_platform()
            self.logger = RunLogger(self.run_dir, offset=metrics_offset, purge_step=self.step + 1)
        self._printed = (self.step, time.perf_counter())
        self.bar = tqdm(
            total=self.args.total_timesteps,
            initial=self.step,
            unit="step",
            dynamic_ncols=True,
            disable=not self.args.progress,
            desc=f"{self.algo} {self.args.env_id}",
        )

    def _branch_record(self) -> dict[str, Any]:
        """config.json's ``branched_from``: the trunk's checkpoint, step, code and platform."""
        path = self._branch_checkpoint
        trunk = trunk_config(path)
        return {
            "checkpoint": str(path),
            "step": self.step,
            "code_version": trunk.get("code_version"),
            "platform": trunk.get("platform"),
        }

    def _record_resume_platform(self) -> None:
        """A run continued on another platform says so, and ``config.json`` lists where and when
        (``resumed_on``): from that step on it cannot match an uninterrupted run bit for bit."""
        path = self.run_dir / "config.json"
        try:
            config = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return
        if "platform" not in config:  # a run from before platforms were recorded
            return
        here = platform_record()
        last = ([config["platform"]] + [r["platform"] for r in config.get("resumed_on", [])])[-1]
        if same_platform(last, here):
            return
        print(
            f"note: {self.run_dir} continues at step {self.step} on another platform "
            f"({here['cpu']}, {' '.join(here['isa'])}) than it last ran on: from here on it is "
            "not bit-identical to an uninterrupted run",
            file=sys.stderr,
        )
        config["resumed_on"] = [
            *config.get("resumed_on", []),
            {"step": self.step, "platform": here},
        ]
        write_json(path, config)

    def _switch_record(self) -> dict[str, Any]:
        """What the scale-free or headroom rule derived from the bounds, for config.json (empty
        otherwise)."""
        c = self.curriculum
        if c.mode != "auto" or c.rule == "paper":
            return {}
        low, high = self.spec.value_range(self.spec.base_weights(), self.args.gamma)
        derived = (
            {"switch_margin": c.margin} if c.rule == "scale-free" else {"fit_loss_floor": c.floor}
        )
        return {**derived, "base_value_range": [low, high]}

    def restore(self, agent: Agent) -> None:
        """Open the run; when resuming, restore agent and session from the checkpoint exactly.

        A checkpoint this code cannot load is refused with a ``ConfigError`` naming both code
        versions; a finished run is only reported (``finish`` then rewrites its summary).
        """
        state, self._resume_state = self._resume_state, None
        log, self._branch_log = self._branch_log, None
        if state is None:
            self.open()
            return
        try:
            agent.load_state_dict(state["agent"])
            self.buffer.load_state_dict(state["buffer"])
            if log is None:  # a branch brought its own curriculum to the step (_branch)
                self.curriculum.load_state_dict(state["curriculum"])
            self.tracker.load_state_dict(state["tracker"])
            self.step, self.iteration = int(state["step"]), int(state["iteration"])
            self.episode, self.last_return = int(state["episode"]), state["last_return"]
            self.elapsed = float(state["elapsed"])
            offset, rng = int(state["metrics_offset"]), state["rng"]
            seed, actions, obs = int(state["episode_seed"]), state["episode_actions"], state["obs"]
        except (KeyError, TypeError, ValueError, RuntimeError) as e:
            if log is not None:
                path = self._branch_checkpoint
                cause = f"{type(e).__name__}: {e}"
                raise incompatible(trunk_dir(path), state, cause, "--branch-from") from e
            raise incompatible(self.run_dir, state, f"{type(e).__name__}: {e}") from e
        if self.done:
            print(
                f"{self.run_dir} finished at step {self.step} (--total-timesteps "
                f"{self.args.total_timesteps}): nothing to resume; summary in summary.json",
                flush=True,
            )
            return
        if log is None:
            self.open(offset)
        else:
            self.open(log=log)
        self._replay_episode(seed, actions, obs)
        # The CUDA generators only on the device they were saved from (elsewhere they do not apply).
        same_device = str(self.device) == state["args"].get("device")
        checkpoint.set_rng_state(self.rng, rng, cuda=same_device)

    def _replay_episode(self, seed: int, actions: torch.Tensor, obs: torch.Tensor) -> None:
        self._obs, _ = self.env.reset(seed=seed)
        self._episode_seed, self._episode_actions = seed, []
        for a in actions.numpy():
            self._obs, *_ = self.env.step(a)
            self._episode_actions.append(a)
        if not np.array_equal(np.asarray(self._obs), obs.numpy()):
            raise RuntimeError(
                f"{self.args.env_id}: replaying the current episode from its reset seed gave a "
                "different observation; the env is not deterministic and cannot be resumed exactly"
            )

    # ------------------------------------------------------------------ the loop
    @property
    def done(self) -> bool:
        """Whether the run has collected its ``total_timesteps``."""
        return self.step >= self.args.total_timesteps

    @property
    def warming_up(self) -> bool:
        """Whether the next env step is part of the random-action warm-up."""
        return self.step < self.args.learning_starts

    def random_action(self) -> np.ndarray:
        """A uniform random action in the Box, drawn from the run's generator."""
        return self.rng.uniform(self.low, self.high).astype(np.float32)

    def _new_episode(self) -> None:
        self._episode_seed = int(self.rng.integers(2**31 - 1))
        self._episode_actions = []
        self._obs, _ = self.env.reset(seed=self._episode_seed)

    def collect(self, policy: Callable[[np.ndarray], np.ndarray]) -> None:
        """Run one iteration's env steps (random actions during warm-up, else ``policy(obs)``)."""
        t0 = time.perf_counter()
        n = min(self.args.steps_per_iter, self.args.total_timesteps - self.step)
        spec, buffer, tracker = self.spec, self.buffer, self.tracker
        for _ in range(n):
            obs = self._obs
            action = self.random_action() if self.warming_up else policy(obs)
            try:
                next_obs, _, terminated, truncated, info = self.env.step(action)
                terms = checked_terms(spec, info)
            except ValueError as e:  # bad action or terms: stop before anything is stored
                raise EnvError(
                    f"{self.args.env_id} at env step {self.step + 1} (episode {self.episode}): {e}"
                ) from e
            done = terminated or truncated
            # Store `terminated` only: a truncated episode is bootstrapped through (Gymnasium's
            # time-limit semantics); its real final observation is kept (cleanrl's final-obs fix).
            buffer.add(obs, action, terms, terminated, next_obs, done)
            self._episode_actions.append(action)
            tracker.add(terms)
            self.step += 1
            if done:
                self._log_episode(info)
                self._new_episode()
            else:
                self._obs = next_obs
        self._collected = n
        self._t_iter = t0

    def _log_episode(self, info: dict) -> None:
        record = self.tracker.finish(info)
        record["episode"] = self.episode
        record["phase"] = self.curriculum.phase
        self.episode += 1
        self.last_return = record["return"]
        self.logger.log("episode", self.step, record)

    def check_curriculum(self, agent: Agent) -> bool:
        """Offer the previous iteration's fit loss to the switch rule; apply reset ablations."""
        switched = self.curriculum.observe(self.step, agent.fit_loss())
        if switched:
            reset = self.curriculum.reset_on_switch
            if reset == "weights":
                agent.reset_parameters()
            elif reset == "buffer":
                self.buffer.clear()
                # The current episode restarts its chain in the emptied buffer with its current obs.
                # The emptied buffer gives this iteration no gradient steps (updates_due is 0):
                # phase 1 learns from the next iteration's transitions on.
            self.logger.log(
                "switch",
                self.step,
                {"phase": 1, "cause": self.curriculum.switch_cause, "reset_on_switch": reset},
            )
        return switched

    def updates_due(self) -> int:
        """Gradient steps of this iteration: one per env step collected (replay ratio 1)."""
        if self.warming_up or len(self.buffer) == 0:
            return 0
        return self._collected

    def sample(self) -> dict[str, torch.Tensor]:
        """A minibatch from the buffer."""
        return self.buffer.sample(self.args.batch_size, self.rng)

    def end_iteration(self, agent: Agent, metrics: dict[str, Any]) -> None:
        """Log the iteration, evaluate and checkpoint when due, advance the progress bar."""
        self.iteration += 1
        now = time.perf_counter()
        self.elapsed += now - self._t_iter
        c = self.curriculum
        record = {
            "iteration": self.iteration,
            "phase": c.phase,
            "fit_loss": c.last_fit_loss,
            "below": c.below,
            "switch_step": c.switch_step,
            "threshold": c.current_threshold,
            "transition": c.progress,
            "buffer": len(self.buffer),
            **metrics,
            "sps": self._collected / max(now - self._t_iter, 1e-9),
            "time": self.elapsed,
        }
        self.logger.log("iteration", self.step, record)
        a = self.args
        if a.eval_every and self.iteration % a.eval_every == 0:
            self.evaluate(agent)
        if self.done or (a.checkpoint_every and self.iteration % a.checkpoint_every == 0):
            self.save(agent)
        if self.step in a.keep_checkpoints:
            self.save(agent, kept_checkpoint(self.run_dir, self.step))
        self.bar.update(self._collected)
        postfix = {"phase": c.phase}
        if self.last_return is not None:
            postfix["return"] = f"{self.last_return:.1f}"
        if c.last_fit_loss is not None:
            postfix["fit"] = f"{c.last_fit_loss:.1f}"
        self.bar.set_postfix(postfix, refresh=False)
        if not a.progress and a.print_every and self.iteration % a.print_every == 0:
            print(self._status_line(), flush=True)

    def _status_line(self) -> str:
        """``step=… phase=… return=… fit_loss=… sps=…``, the line ``--no-progress`` prints; sps
        counts the env steps per wall second since the previous line."""
        step, t = self._printed
        now = time.perf_counter()
        self._printed = (self.step, now)
        c = self.curriculum
        ret = "-" if self.last_return is None else f"{self.last_return:.1f}"
        fit = "-" if c.last_fit_loss is None else f"{c.last_fit_loss:.4g}"
        sps = (self.step - step) / max(now - t, 1e-9)
        return (
            f"step={self.step}/{self.args.total_timesteps} phase={c.phase} return={ret} "
            f"fit_loss={fit} sps={sps:.0f}"
        )

    def evaluate(self, agent: Agent) -> dict[str, float]:
        """Deterministic evaluation, logged as kind ``eval``."""
        if self._eval_env is None:
            self._eval_env = make_env(self.args.env_id, self.args.w_c, self.env_kwargs)
        seed = self.args.seed * 1_000_003 + 7919 * self.iteration  # independent of the train RNGs
        try:
            result = evaluate(self._eval_env, agent.act, self.args.eval_episodes, seed)
        except ValueError as e:
            raise EnvError(f"{self.args.env_id}, evaluation at step {self.step}: {e}") from e
        self.logger.log("eval", self.step, result)
        return result

    def save(self, agent: Agent, path: Path | None = None) -> None:
        """Write ``checkpoint.pt`` (or ``path``, a kept checkpoint) atomically, at an iteration
        boundary."""
        offset = self.logger.flush()
        state = {
            "format": CHECKPOINT_FORMAT,
            "code_version": self._code_version,
            "algo": self.algo,
            "args": dataclasses.asdict(self.args),
            "step": self.step,
            "iteration": self.iteration,
            "episode": self.episode,
            "last_return": self.last_return,
            "elapsed": self.elapsed,
            "metrics_offset": offset,
            "episode_seed": self._episode_seed,
            "episode_actions": torch.from_numpy(
                np.array(self._episode_actions, dtype=np.float32).reshape(-1, self.action_dim)
            ),
            "obs": torch.from_numpy(np.array(self._obs)),
            "tracker": self.tracker.state_dict(),
            "buffer": self.buffer.state_dict(),
            "curriculum": self.curriculum.state_dict(),
            "rng": checkpoint.rng_state(self.rng),
            "agent": agent.state_dict(),
        }
        path = path or self.run_dir / "checkpoint.pt"
        path.parent.mkdir(parents=True, exist_ok=True)
        checkpoint.save_atomic(state, path)

    def finish(self, agent: Agent) -> dict[str, Any]:
        """Write ``summary.json``, close logs and envs; returns the summary."""
        if self.bar is not None:  # None: a finished run resumed, nothing was opened
            self.bar.close()
            self.logger.close()
        summary = summarize(
            self.run_dir,
            self.step,
            self.args.summary_window,
            {
                "algo": self.algo,
                "env_id": self.args.env_id,
                "seed": self.args.seed,
                "curriculum": self.args.curriculum,
                "switch_step": self.curriculum.switch_step,
                "switch_cause": self.curriculum.switch_cause,
                "episodes": self.episode,
                "wall_seconds": self.elapsed,
            },
        )
        self.env.close()
        if self._eval_env is not None:
            self._eval_env.close()
        print(self._closing_line(summary), file=sys.stderr, flush=True)
        return summary

    def _closing_line(self, summary: dict[str, Any]) -> str:
        """The line every run ends with, whatever the flags: its folder and its summary."""
        value = summary.get("return_report_last")
        ret = "–" if value is None else f"{value:.1f}"
        switch = summary.get("switch_step")
        phase = (
            ""
            if self.args.curriculum == "off"
            else (", never switched" if switch is None else f", switched at step {switch}")
        )
        return (
            f"finished {self.step} steps: {self.run_dir} (summary.json: return {ret} at the "
            f"report w_c over the last {self.args.summary_window} steps{phase})"
        )
