"""The reward curriculum as Stable-Baselines3 pieces: RC-TD3 / RC-SAC from SB3's own algorithms.

- :class:`SB3TermReplayBuffer`: an SB3 ``ReplayBuffer`` that also stores every transition's
  reward-term vector and returns ``rewards = terms @ weights`` at sample time, with the weights
  current then (``set_weights``), so a phase change re-labels every stored sample.
- :class:`RewardCurriculumCallback`: an SB3 ``BaseCallback`` that runs
  :class:`rc_agents.curriculum.RewardCurriculum` (auto / static / off switch, reset ablations) on
  the algorithm's fit loss, switches the buffer from ``spec.base_weights()`` to
  ``spec.weights()`` and logs phase, fit loss, switch step and per-term episode returns.
- :func:`rc_td3` / :func:`rc_sac`: an SB3 ``TD3`` / ``SAC`` wired to both, with the paper's
  defaults where SB3's differ.

::

    model, callback = rc_td3("rc_envs/cartpole-swingup-v0")
    model.learn(500_000, callback=callback)

See ``docs/sb3.md`` for the defaults, the fit loss of each algorithm and the pitfalls
(VecNormalize, n-step returns, ``load_replay_buffer``, Monitor).
"""

from __future__ import annotations

import math
from operator import attrgetter
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from rc_agents import rc_sac as _rc_sac
from rc_agents import rc_td3 as _rc_td3
from rc_agents.config import DEFAULT_RAMP_STEPS, DEFAULT_RELATIVE_RULE, DEFAULT_SWITCH_FRACTION
from rc_agents.curriculum import (
    MODES,
    RELATIVE_RULES,
    RESETS,
    RULES,
    TRANSITIONS,
    RewardCurriculum,
    check_fraction,
    headroom_floor,
    is_step_count,
    scale_free_margin,
)
from rc_agents.envs import EpisodeTracker, reward_family
from rc_agents.provenance import platform_record
from rc_agents.runlog import METRICS_FORMAT, RunLogger, summarize, write_json
from rc_agents.session import code_version
from rc_envs import RewardSpec, reward_spec_of

__all__ = [
    "RewardCurriculumCallback",
    "SB3TermReplayBuffer",
    "rc_sac",
    "rc_td3",
    "vec_reward_spec",
]


def _family(spec: RewardSpec, env: gym.Env | VecEnv) -> str | None:
    """``spec.family``, else the deprecated ``metadata["reward_family"]`` (as ``reward_family``)."""
    if spec.family is not None:
        return spec.family
    if isinstance(env, VecEnv):
        return env.get_attr("metadata", indices=[0])[0].get("reward_family")
    return reward_family(env)


def vec_reward_spec(env: gym.Env | VecEnv) -> RewardSpec:
    """The RewardSpec of a Gymnasium env or of every sub-env of an SB3 VecEnv (they must agree).

    Raises ``TypeError`` when the env carries none and ``ValueError`` when sub-envs differ.
    """
    if not isinstance(env, VecEnv):
        return reward_spec_of(env)
    try:
        specs = env.get_attr("reward_spec")
    except AttributeError:
        specs = [None]
    if not all(isinstance(spec, RewardSpec) for spec in specs):
        raise TypeError(
            f"{env} has no RewardSpec: use rc_envs IDs or wrap each env in rc_envs.DecomposedReward"
        )
    if any(spec != specs[0] for spec in specs[1:]):
        raise ValueError(f"the sub-envs of {env} have different RewardSpecs: {specs}")
    return specs[0]


class SB3TermReplayBuffer(ReplayBuffer):
    """SB3's ``ReplayBuffer`` plus each transition's term vector; rewards are re-weighted on sampling.

    Pass it to any SB3 off-policy algorithm (``TD3``, ``DDPG``, ``SAC``)::

        TD3("MlpPolicy", env, replay_buffer_class=SB3TermReplayBuffer,
            replay_buffer_kwargs={"reward_spec": vec_reward_spec(env)})

    ``add`` stores ``infos[i]["reward_terms"]`` of every sub-env in ``terms`` (float32,
    ``reward_spec.terms`` order; SB3's VecEnvs pass the *final* step's info on auto-reset, so a
    transition into a terminal observation keeps its own terms). ``sample`` returns
    ``rewards = sum_k weights[k] * terms[k]``, accumulated in spec order in float32, with the
    weights current at sampling time: ``spec.weights()`` (the env's own reward) until
    ``set_weights`` changes them. SB3's ``rewards`` array still records the reward the env
    returned, for reference only. Everything else (observations, ``next_observations``, dones,
    ``handle_timeout_termination``, VecNormalize's observation normalisation, ``n_envs``) is SB3's.

    Refused: ``optimize_memory_usage=True`` (SB3 drops the final observation of truncated episodes
    with it), Dict observation spaces, and sampling with a ``VecNormalize`` that normalises rewards
    (its statistics describe the env's reward, not the re-weighted one).
    """

    terms: np.ndarray

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        reward_spec: RewardSpec | None = None,
    ):
        if not isinstance(reward_spec, RewardSpec):
            raise TypeError(
                "SB3TermReplayBuffer needs replay_buffer_kwargs={'reward_spec': "
                f"vec_reward_spec(env)}}, got reward_spec={reward_spec!r}"
            )
        if optimize_memory_usage:
            raise ValueError(
                "SB3TermReplayBuffer does not support optimize_memory_usage=True: SB3 then loses the "
                "final observation of truncated episodes; use optimize_memory_usage=False"
            )
        if isinstance(observation_space, spaces.Dict):
            raise TypeError("SB3TermReplayBuffer supports Box observation spaces, not Dict")
        super().__init__(
            buffer_size,
            observation_space,
            action_space,
            device=device,
            n_envs=n_envs,
            optimize_memory_usage=False,
            handle_timeout_termination=handle_timeout_termination,
        )
        self.reward_spec = reward_spec
        self.terms = np.zeros((self.buffer_size, self.n_envs, reward_spec.n_terms), np.float32)
        self._weights = reward_spec.weights().astype(np.float32)

    @property
    def weights(self) -> np.ndarray:
        """The float32 term weights rewards are sampled with (a copy)."""
        return self._weights.copy()

    def set_weights(self, weights: np.ndarray | th.Tensor) -> None:
        """Sample rewards as ``terms @ weights`` from now on (one weight per term, spec order)."""
        if isinstance(weights, th.Tensor):
            weights = weights.detach().cpu().numpy()
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (self.reward_spec.n_terms,) or not np.isfinite(w).all():
            raise ValueError(
                f"weights must be {self.reward_spec.n_terms} finite numbers (terms "
                f"{self.reward_spec.terms}), got {weights!r}"
            )
        self._weights = w.astype(np.float32)

    def add(
        self,
        obs: np.ndarray,
        next_obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        """Store one step of every sub-env, with ``infos[i]["reward_terms"]`` as its terms."""
        if len(infos) != self.n_envs:
            raise ValueError(f"expected {self.n_envs} infos (one per sub-env), got {len(infos)}")
        rows = np.empty((self.n_envs, self.reward_spec.n_terms), dtype=np.float32)
        for i, info in enumerate(infos):
            if "reward_terms" not in info:
                raise KeyError(
                    f"infos[{i}] has no 'reward_terms' (keys {sorted(info)}): the env must be an "
                    "rc_envs env or wrapped in rc_envs.DecomposedReward"
                )
            rows[i] = self.reward_spec.term_vector(info["reward_terms"])
        self.terms[self.pos] = rows
        super().add(obs, next_obs, action, reward, done, infos)

    def weighted_rewards(self, batch_inds: np.ndarray, env_indices: np.ndarray) -> np.ndarray:
        """float32 rewards of the stored transitions ``(batch_inds, env_indices)`` at the current
        weights: ``w[0] t[0] + w[1] t[1] + ...`` accumulated left to right in float32."""
        terms = self.terms[batch_inds, env_indices]
        rewards = terms[:, 0] * self._weights[0]
        for k in range(1, self.reward_spec.n_terms):
            rewards = rewards + terms[:, k] * self._weights[k]
        return rewards

    def sample(
        self,
        batch_size: int,
        env: VecNormalize | None = None,
        rng: np.random.Generator | None = None,
    ) -> ReplayBufferSamples:
        """``batch_size`` transitions, uniform over stored steps and sub-envs, with replacement.

        Indices come from NumPy's global generator, as in SB3 (seeded by the algorithm's
        ``seed``), or from ``rng`` when given.
        """
        upper = self.size()
        if upper == 0:
            raise ValueError("cannot sample from an empty buffer")
        if rng is None:  # SB3's generator: the legacy global one its set_random_seed seeds
            batch_inds = np.random.randint(0, upper, size=batch_size)  # noqa: NPY002
            env_indices = np.random.randint(0, self.n_envs, size=batch_size)  # noqa: NPY002
        else:
            batch_inds = rng.integers(0, upper, size=batch_size)
            env_indices = rng.integers(0, self.n_envs, size=batch_size)
        return self._get_samples(batch_inds, env=env, env_indices=env_indices)

    def _get_samples(
        self,
        batch_inds: np.ndarray,
        env: VecNormalize | None = None,
        env_indices: np.ndarray | None = None,
    ) -> ReplayBufferSamples:
        if env is not None and getattr(env, "norm_reward", False):
            raise ValueError(
                "VecNormalize(norm_reward=True) normalises the env's reward, not the re-weighted "
                "one SB3TermReplayBuffer samples: use VecNormalize(norm_reward=False)"
            )
        if env_indices is None:
            env_indices = np.random.randint(0, self.n_envs, size=len(batch_inds))  # noqa: NPY002
        b, e = batch_inds, env_indices
        data = (
            self._normalize_obs(self.observations[b, e, :], env),
            self.actions[b, e, :],
            self._normalize_obs(self.next_observations[b, e, :], env),
            # Timeouts are not terminal: bootstrap through them (handle_timeout_termination).
            (self.dones[b, e] * (1 - self.timeouts[b, e])).reshape(-1, 1),
            self.weighted_rewards(b, e).reshape(-1, 1),
        )
        return ReplayBufferSamples(*tuple(map(self.to_torch, data)))


def _algorithm(model: Any) -> str:
    """ "td3" (TD3 and its subclass DDPG) or "sac"; ``TypeError`` for any other algorithm."""
    if isinstance(model, TD3):
        return "td3"
    if isinstance(model, SAC):
        return "sac"
    raise TypeError(f"RewardCurriculumCallback supports SB3's TD3, DDPG and SAC, not {model!r}")


_DEFAULTS = {"td3": _rc_td3.DEFAULTS, "sac": _rc_sac.DEFAULTS}


class RewardCurriculumCallback(BaseCallback):
    """Runs the two-phase reward curriculum inside ``model.learn`` (Freitag et al., Algorithm 1).

    Every ``steps_per_iter`` env steps (summed over sub-envs) it offers
    :class:`~rc_agents.curriculum.RewardCurriculum` the fit loss ``J_{pi,Q}`` of the actor updates
    since the previous check (``None`` while there were none, e.g. during ``learning_starts``):

    - TD3 / DDPG: SB3's own actor loss ``-Q1(s, pi(s))``, read from ``train/actor_loss`` after each
      ``train`` call and averaged over every actor update (weighted by the updates per call);
    - SAC: SB3's actor loss includes ``alpha log pi`` and SB3 does not log ``log pi``, so the fit
      loss is ``-min_i Q_i(s, a~)``, ``a~ ~ pi(.|s)``, computed at the check with the current
      networks on ``fit_batches * batch_size`` buffer samples (drawn from the callback's own
      generators: training's random streams are untouched).

    Phase 0 trains on ``spec.base_weights()``, phase 1 on ``spec.weights()``; on the switch the
    model's buffer gets the new weights and ``reset_on_switch`` applies the ablations:
    ``weights`` re-initialises the policy (actor, critics, targets, as SB3 builds a new one), clears
    every optimizer's state and resets SAC's learned entropy coefficient to its initial value;
    ``buffer`` empties the replay buffer. The switch rule and transition are the agents'
    (``rc_agents.curriculum``): ``rule`` ``"paper"`` compares with ``threshold`` (Gamma; default the
    paper's value for the env family and algorithm), ``"headroom"`` and ``"scale-free"`` derive
    it from the spec's term bounds, the model's gamma and ``fraction`` (default 0.05); without a
    ``rule``, ``paper`` where a threshold is given or known, else ``headroom``. ``transition="ramp"``
    moves the buffer's weights from ``r_b``'s to ``r``'s over ``ramp_steps`` env steps (default
    100_000), re-applied at every check. ``deadline``: the env step by which ``auto`` switches at
    the latest if its rule has not fired (default: none). The rule is resolved, and bad settings raise, when the
    model is built (:func:`rc_td3` / :func:`rc_sac`) or at the latest when ``learn`` starts.

    Logged with SB3's logger: ``curriculum/phase``, ``curriculum/fit_loss``, ``curriculum/below``,
    ``curriculum/switch_step`` and, averaged over the episodes that ended since the last dump,
    ``episode/return`` (at the env's ``w_c``), ``episode/return_report`` (at
    ``spec.report_w_c``), ``episode/return_base``, ``episode/length`` and ``episode/term/<name>``.

    The weights are re-applied to ``model.replay_buffer`` at the start of every ``learn`` call, so
    a buffer restored with ``model.load_replay_buffer`` trains with the curriculum's phase.
    ``state_dict`` / ``load_state_dict`` carry the phase across processes.

    ``run_dir``: also write the agents' run folder there (``config.json``, ``metrics.jsonl`` with
    the same episode / iteration / switch records, ``summary.json`` over the last
    ``summary_window`` steps at the end of every ``learn``), so
    ``python -m rc_agents.experiments.report`` reads SB3 runs beside RC-TD3 / RC-SAC runs (algo
    ``sb3_td3`` / ``sb3_sac``). A folder that holds a run is continued by
    ``learn(..., reset_num_timesteps=False)`` and refused otherwise.
    """

    def __init__(
        self,
        mode: str = "auto",
        threshold: float | None = None,
        patience: int = 20,
        switch_step: int | None = None,
        reset_on_switch: str = "none",
        steps_per_iter: int = 1000,
        fit_batches: int = 8,
        verbose: int = 0,
        *,
        rule: str | None = None,
        fraction: float | None = None,
        transition: str = "hard",
        ramp_steps: int | None = None,
        deadline: int | None = None,
        run_dir: str | Path | None = None,
        summary_window: int = 50_000,
    ):
        super().__init__(verbose)
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        if reset_on_switch not in RESETS:
            raise ValueError(f"reset_on_switch must be one of {RESETS}, got {reset_on_switch!r}")
        if mode == "off" and reset_on_switch != "none":
            raise ValueError("reset_on_switch needs a curriculum that switches (auto or static)")
        if mode == "static" and (switch_step is None or switch_step < 0):
            raise ValueError(f"mode 'static' needs a switch_step >= 0, got {switch_step!r}")
        if rule not in (None, *RULES):
            raise ValueError(f"rule must be one of {RULES}, got {rule!r}")
        if rule in RELATIVE_RULES and threshold is not None:
            raise ValueError("threshold is the paper rule's Gamma: drop it or use rule='paper'")
        if fraction is not None:
            if rule == "paper" or (rule is None and threshold is not None):
                raise ValueError("fraction is used only with rule='headroom' or 'scale-free'")
            check_fraction(fraction)
        if transition not in TRANSITIONS:
            raise ValueError(f"transition must be one of {TRANSITIONS}, got {transition!r}")
        if ramp_steps is not None and transition != "ramp":
            raise ValueError("ramp_steps is used only with transition='ramp'")
        if deadline is not None and mode != "auto":
            raise ValueError(f"deadline is used only with mode='auto', not {mode!r}")
        if deadline is not None and not is_step_count(deadline):
            raise ValueError(f"deadline must be a non-negative integer, got {deadline!r}")
        if (
            isinstance(summary_window, bool)
            or not isinstance(summary_window, int)
            or summary_window < 1
        ):
            raise ValueError(f"summary_window must be a positive integer, got {summary_window!r}")
        self.run_dir = None if run_dir is None else Path(run_dir)
        self.summary_window = summary_window
        self._run_log: RunLogger | None = None
        self._episodes = 0
        if mode == "off" and transition != "hard":
            raise ValueError("a ramp needs a curriculum that switches (auto or static)")
        for name, value in (("steps_per_iter", steps_per_iter), ("fit_batches", fit_batches)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        self.mode, self.threshold, self.patience = mode, threshold, patience
        self.rule, self.fraction = rule, fraction
        self.transition = transition
        self.ramp_steps = (
            DEFAULT_RAMP_STEPS if transition == "ramp" and ramp_steps is None else ramp_steps
        )
        self.switch_step, self.reset_on_switch = switch_step, reset_on_switch
        self.deadline = deadline
        self.steps_per_iter, self.fit_batches = steps_per_iter, fit_batches
        self.curriculum: RewardCurriculum | None = None
        self.spec: RewardSpec | None = None
        self._algo = ""
        self._pending_state: dict | None = None
        self._episodes_running: list[EpisodeTracker] = []  # one per sub-env
        self._updates_seen = 0  # the model's gradient steps accounted for
        self._fit_sum, self._fit_n = 0.0, 0  # actor losses since the last check

    # ------------------------------------------------------------------ setup
    def _term_buffer(self) -> SB3TermReplayBuffer:
        buffer = self.model.replay_buffer
        if not isinstance(buffer, SB3TermReplayBuffer):
            raise TypeError(
                f"the model's replay buffer is a {type(buffer).__name__}: pass "
                "replay_buffer_class=SB3TermReplayBuffer, replay_buffer_kwargs={'reward_spec': "
                "vec_reward_spec(env)} (or build the model with rc_td3 / rc_sac)"
            )
        return buffer

    def _init_callback(self) -> None:
        self._algo = _algorithm(self.model)
        if getattr(self.model, "n_steps", 1) > 1:
            raise ValueError(
                f"n_steps={self.model.n_steps}: SB3TermReplayBuffer computes 1-step rewards only"
            )
        spec = self._term_buffer().reward_spec
        if self.curriculum is None:
            self.curriculum = self._build_curriculum(spec)
            self.spec = spec
            self._rng = np.random.default_rng(self.model.seed)
            if self._pending_state is not None:
                self.curriculum.load_state_dict(self._pending_state)
                self._pending_state = None
        elif spec.terms != self.spec.terms:
            raise ValueError(
                f"the model's buffer has terms {spec.terms}, this curriculum {self.spec.terms}"
            )

    def _build_curriculum(self, spec: RewardSpec) -> RewardCurriculum:
        """The curriculum of these settings, its rule resolved for the model's env and gamma."""
        family = _family(spec, self.training_env)
        threshold, margin, floor, rule = self.threshold, None, None, self.rule
        if self.mode == "auto":
            if threshold is None and rule not in RELATIVE_RULES:
                threshold = _DEFAULTS[self._algo]["switch_threshold"].get(family)
            rule = rule or ("paper" if threshold is not None else DEFAULT_RELATIVE_RULE)
            if rule == "paper" and threshold is None:
                raise ValueError(
                    f"rule='paper' needs a threshold: the paper gives none for env family "
                    f"{family!r} and {self._algo.upper()} (rule='headroom' derives one from the "
                    "reward's term bounds)"
                )
            try:
                if rule == "scale-free":
                    margin = scale_free_margin(spec, self.model.gamma, self._fraction())
                if rule == "headroom":
                    floor = headroom_floor(spec, self.model.gamma)
            except ValueError as e:
                raise ValueError(f"{e}; or pass threshold= for the paper rule") from None
        return RewardCurriculum(
            spec,
            mode=self.mode,
            threshold=threshold,
            patience=self.patience,
            switch_step=self.switch_step,
            reset_on_switch=self.reset_on_switch,
            rule=rule or "paper",
            margin=margin,
            fraction=self._fraction() if rule == "headroom" else None,
            floor=floor,
            transition=self.transition,
            ramp_steps=self.ramp_steps or 0,
            deadline=self.deadline,
        )

    def _on_training_start(self) -> None:
        vec_normalize = self.model.get_vec_normalize_env()
        if vec_normalize is not None and vec_normalize.norm_reward:
            raise ValueError(
                "VecNormalize(norm_reward=True) normalises the env's reward, not the curriculum's "
                "re-weighted one: use VecNormalize(norm_reward=False)"
            )
        self._term_buffer().set_weights(self.curriculum.weights())
        n_envs = self.training_env.num_envs
        if self.locals.get("reset_num_timesteps", True) or len(self._episodes_running) != n_envs:
            self._episodes_running = [EpisodeTracker(self.spec) for _ in range(n_envs)]
        self._next_check = (
            self.model.num_timesteps // self.steps_per_iter + 1
        ) * self.steps_per_iter
        self._updates_seen = self.model._n_updates
        if self.run_dir is not None:
            self._open_run_dir()
        self._record()

    def _open_run_dir(self) -> None:
        """Write config.json for a new run, or continue the run already in ``run_dir``."""
        fresh = self.locals.get("reset_num_timesteps", True)
        config_path = self.run_dir / "config.json"
        if fresh and config_path.exists():
            raise ValueError(
                f"{self.run_dir} already holds a run: continue it with "
                "learn(..., reset_num_timesteps=False) or give another run_dir"
            )
        if fresh:
            total, starts = int(self.locals.get("total_timesteps", 0)), self.model.learning_starts
            if total <= starts:
                raise ValueError(
                    f"learn({total}) with learning_starts={starts} makes no gradient step: the run "
                    f"folder {self.run_dir} would hold an untrained run"
                )
            if self.model.seed is None:
                raise ValueError(
                    f"run_dir {self.run_dir}: pass seed= to the model, so the run folder records "
                    "a run that can be rerun and compared"
                )
        self.run_dir.mkdir(parents=True, exist_ok=True)
        if fresh:
            write_json(config_path, self._config())
        self._run_log = RunLogger(self.run_dir)

    def _config(self) -> dict[str, Any]:
        """The run's settings in the agents' config.json keys (what the report groups by)."""
        model, c, spec = self.model, self.curriculum, self.spec
        env_spec = self.training_env.get_attr("spec", indices=[0])[0]
        record: dict[str, Any] = {
            "algo": f"sb3_{self._algo}",
            "env_id": None if env_spec is None else env_spec.id,
            "w_c": spec.w_c,
            "env_kwargs": {},
            "seed": model.seed,
            "total_timesteps": int(self.locals.get("total_timesteps", 0)),
            "steps_per_iter": self.steps_per_iter,
            "learning_starts": model.learning_starts,
            "buffer_size": model.buffer_size,
            "batch_size": model.batch_size,
            "learning_rate": model.learning_rate,
            "tau": model.tau,
            "gamma": model.gamma,
            "n_envs": self.training_env.num_envs,
            "curriculum": c.mode,
            "switch_rule": c.rule if c.mode == "auto" else None,
            "switch_threshold": c.threshold if c.mode == "auto" and c.rule == "paper" else None,
            "switch_fraction": self._fraction_used(),
            "switch_patience": c.patience,
            "switch_deadline": c.deadline,
            "switch_step": c.static_step,
            "reset_on_switch": c.reset_on_switch,
            "transition": c.transition,
            "ramp_steps": c.ramp_steps if c.transition == "ramp" else None,
            "summary_window": self.summary_window,
            "reward_family": _family(spec, self.training_env),
            "reward_spec": spec.to_json(),
            "code_version": code_version(),
            "metrics_format": METRICS_FORMAT,
            "platform": platform_record(),
        }
        if c.margin is not None:
            record["switch_margin"] = c.margin
        if c.floor is not None:
            record["fit_loss_floor"] = c.floor
        return record

    def _fraction(self) -> float:
        """The fraction of the scale-free or headroom rule (``fraction``, default 0.05)."""
        return DEFAULT_SWITCH_FRACTION if self.fraction is None else self.fraction

    def _fraction_used(self) -> float | None:
        c = self.curriculum
        if c.mode != "auto" or c.rule == "paper":
            return None
        return self._fraction()

    # ------------------------------------------------------------------ fit loss
    def _on_rollout_start(self) -> None:
        self._account_updates()

    def _on_training_end(self) -> None:
        self._account_updates()
        if self._run_log is not None:
            self._run_log.close()
            self._run_log = None
            summarize(
                self.run_dir,
                self.num_timesteps,
                self.summary_window,
                {
                    "algo": f"sb3_{self._algo}",
                    "seed": self.model.seed,
                    "curriculum": self.curriculum.mode,
                    "switch_step": self.curriculum.switch_step,
                    "switch_cause": self.curriculum.switch_cause,
                    "episodes": self._episodes,
                },
            )

    def _account_updates(self) -> None:
        """Account the actor updates of the train() call just made (SB3 calls train() only between
        rollouts and before ``on_training_end``, and each call records ``train/actor_loss``)."""
        n = self.model._n_updates
        if self._algo == "td3" and n > self._updates_seen:
            delay = self.model.policy_delay
            actor_updates = n // delay - self._updates_seen // delay
            loss = self.logger.name_to_value.get("train/actor_loss")
            if actor_updates > 0 and loss is not None:
                self._fit_sum += float(loss) * actor_updates
                self._fit_n += actor_updates
        elif self._algo == "sac" and n > self._updates_seen:
            self._fit_n += n - self._updates_seen
        self._updates_seen = n

    def _fit_loss(self) -> float | None:
        """J_{pi,Q} of the actor updates since the last check, or None if there were none."""
        if self._fit_n == 0:
            return None
        fit = self._fit_sum / self._fit_n if self._algo == "td3" else self._sac_fit_loss()
        self._fit_sum, self._fit_n = 0.0, 0
        return fit

    def _sac_fit_loss(self) -> float:
        """``-min_i Q_i(s, a~)`` over ``fit_batches * batch_size`` buffer states, a~ ~ pi(.|s)."""
        model = self.model
        n = self.fit_batches * model.batch_size
        device = model.device
        forked = [device] if device.type == "cuda" else []
        with th.no_grad(), th.random.fork_rng(devices=forked):
            data = model.replay_buffer.sample(n, env=model._vec_normalize_env, rng=self._rng)
            actions, _ = model.actor.action_log_prob(data.observations)
            q = th.cat(model.critic(data.observations, actions), dim=1)
            return -q.min(dim=1).values.mean().item()

    # ------------------------------------------------------------------ per step
    def _on_step(self) -> bool:
        infos, dones = self.locals["infos"], self.locals["dones"]
        for i, info in enumerate(infos):
            self._episodes_running[i].add(self.spec.term_vector(info["reward_terms"]))
            if dones[i]:
                self._log_episode(i, info)
        if self.num_timesteps >= self._next_check:
            while self._next_check <= self.num_timesteps:
                self._next_check += self.steps_per_iter
            self._check()
        self._record()
        return True

    def _log_episode(self, i: int, info: dict[str, Any]) -> None:
        episode = self._episodes_running[i].finish(info)
        for key, value in episode.items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                self.logger.record_mean(f"episode/{key}", float(value))
        if self._run_log is not None:
            episode.update(episode=self._episodes, phase=self.curriculum.phase)
            self._run_log.log("episode", self.num_timesteps, episode)
        self._episodes += 1

    def _check(self) -> None:
        curriculum = self.curriculum
        before = curriculum.progress
        switched = curriculum.observe(self.num_timesteps, self._fit_loss())
        if curriculum.progress != before:  # the switch, or a step of the ramp
            self._term_buffer().set_weights(curriculum.weights())
        if self._run_log is not None:
            self._run_log.log(
                "iteration",
                self.num_timesteps,
                {
                    "phase": curriculum.phase,
                    "fit_loss": curriculum.last_fit_loss,
                    "below": curriculum.below,
                    "switch_step": curriculum.switch_step,
                    "threshold": curriculum.current_threshold,
                    "transition": curriculum.progress,
                    "buffer": self.model.replay_buffer.size(),
                    "updates": self.model._n_updates,
                },
            )
            if switched:
                self._run_log.log(
                    "switch",
                    self.num_timesteps,
                    {
                        "phase": 1,
                        "cause": curriculum.switch_cause,
                        "reset_on_switch": curriculum.reset_on_switch,
                    },
                )
        if not switched:
            return
        if curriculum.reset_on_switch == "weights":
            self._reset_weights()
        elif curriculum.reset_on_switch == "buffer":
            self.model.replay_buffer.reset()
        if self.verbose >= 1:
            print(
                f"reward curriculum: phase 1 (full reward) from step {self.num_timesteps} "
                f"({curriculum.switch_cause}), reset_on_switch={curriculum.reset_on_switch}"
            )

    def _reset_weights(self) -> None:
        """Fresh policy parameters (as SB3 initialises them), optimizer states and SAC alpha."""
        model = self.model
        fresh = model.policy_class(
            model.observation_space, model.action_space, model.lr_schedule, **model.policy_kwargs
        ).to(model.device)
        model.policy.load_state_dict(fresh.state_dict())
        for name in model._get_torch_save_params()[0]:
            optimizer = attrgetter(name)(model)
            if isinstance(optimizer, th.optim.Optimizer):
                optimizer.state.clear()
        if self._algo == "sac" and model.ent_coef_optimizer is not None:
            init = float(model.ent_coef.split("_")[1]) if "_" in model.ent_coef else 1.0
            with th.no_grad():
                model.log_ent_coef.fill_(math.log(init))

    def _record(self) -> None:
        c, record = self.curriculum, self.logger.record
        record("curriculum/phase", c.phase)
        if c.last_fit_loss is not None:
            record("curriculum/fit_loss", c.last_fit_loss)
        if c.mode == "auto":
            record("curriculum/below", c.below)
        if c.switch_step is not None:
            record("curriculum/switch_step", c.switch_step)

    # ------------------------------------------------------------------ persistence
    def state_dict(self) -> dict:
        """The curriculum's state (phase, consecutive checks below Gamma, switch step)."""
        if self.curriculum is None:
            return dict(self._pending_state or {})
        return self.curriculum.state_dict()

    def load_state_dict(self, state: dict) -> None:
        """Restore ``state_dict()``, e.g. next to ``TD3.load`` to continue a saved run's phase."""
        if self.curriculum is None:
            self._pending_state = dict(state)
        else:
            self.curriculum.load_state_dict(state)


def _make(
    algo: str,
    env: str | gym.Env | VecEnv,
    steps_per_iter: int,
    policy: str | type,
    sb3_kwargs: dict[str, Any],
    curriculum_kwargs: dict[str, Any],
) -> tuple[Any, RewardCurriculumCallback]:
    if isinstance(env, str):
        env = gym.make(env)
    spec = vec_reward_spec(env)
    family = _family(spec, env)
    if "replay_buffer_class" in sb3_kwargs:
        raise ValueError("rc_td3 / rc_sac use SB3TermReplayBuffer; do not pass replay_buffer_class")
    n_envs = env.num_envs if isinstance(env, VecEnv) else 1
    if steps_per_iter % n_envs:
        raise ValueError(f"steps_per_iter={steps_per_iter} must be a multiple of n_envs={n_envs}")
    kwargs: dict[str, Any] = {
        "learning_rate": 3e-4,
        "batch_size": 128,
        "learning_starts": 10_000,
        "gamma": _DEFAULTS[algo]["gamma"].get(family, _DEFAULTS[algo]["gamma"][None]),
        # Algorithm 1: collect steps_per_iter env steps, then as many gradient steps.
        "train_freq": (steps_per_iter // n_envs, "step"),
        "gradient_steps": -1,
    }
    if algo == "td3":
        action_dim = int(np.prod(env.action_space.shape))
        kwargs["action_noise"] = NormalActionNoise(np.zeros(action_dim), np.full(action_dim, 0.1))
    kwargs.update(sb3_kwargs)
    kwargs["policy_kwargs"] = {"net_arch": [256, 256], **(sb3_kwargs.get("policy_kwargs") or {})}
    kwargs["replay_buffer_class"] = SB3TermReplayBuffer
    kwargs["replay_buffer_kwargs"] = {
        **(sb3_kwargs.get("replay_buffer_kwargs") or {}),
        "reward_spec": spec,
    }
    callback = RewardCurriculumCallback(steps_per_iter=steps_per_iter, **curriculum_kwargs)
    model = (TD3 if algo == "td3" else SAC)(policy, env, **kwargs)
    callback.init_callback(model)  # resolves the switch rule now: bad settings fail here
    return model, callback


def rc_td3(
    env: str | gym.Env | VecEnv,
    curriculum: str = "auto",
    *,
    threshold: float | None = None,
    patience: int = 20,
    switch_step: int | None = None,
    reset_on_switch: str = "none",
    rule: str | None = None,
    fraction: float | None = None,
    transition: str = "hard",
    ramp_steps: int | None = None,
    deadline: int | None = None,
    run_dir: str | Path | None = None,
    steps_per_iter: int = 1000,
    policy: str | type = "MlpPolicy",
    **sb3_kwargs: Any,
) -> tuple[TD3, RewardCurriculumCallback]:
    """SB3 ``TD3`` with :class:`SB3TermReplayBuffer`, and its :class:`RewardCurriculumCallback`.

    ``env``: an ID (made with ``gym.make``), a Gymnasium env or an SB3 VecEnv with a RewardSpec.
    The paper's defaults replace SB3's: learning rate 3e-4 (SB3 1e-3), batch 128 (256), 2x256
    networks (400x300), Gaussian exploration noise 0.1 (none), learning_starts 10_000 (100),
    gamma 0.999 on the "dmc" family (0.99), and ``steps_per_iter`` env steps then as many
    gradient steps (SB3: 1 and 1). ``sb3_kwargs`` go to ``TD3`` and win over these.
    """
    curriculum_kwargs = dict(
        mode=curriculum, threshold=threshold, patience=patience, switch_step=switch_step,
        reset_on_switch=reset_on_switch, rule=rule, fraction=fraction, transition=transition,
        ramp_steps=ramp_steps, deadline=deadline, run_dir=run_dir,
    )  # fmt: skip
    return _make("td3", env, steps_per_iter, policy, sb3_kwargs, curriculum_kwargs)


def rc_sac(
    env: str | gym.Env | VecEnv,
    curriculum: str = "auto",
    *,
    threshold: float | None = None,
    patience: int = 20,
    switch_step: int | None = None,
    reset_on_switch: str = "none",
    rule: str | None = None,
    fraction: float | None = None,
    transition: str = "hard",
    ramp_steps: int | None = None,
    deadline: int | None = None,
    run_dir: str | Path | None = None,
    steps_per_iter: int = 1000,
    policy: str | type = "MlpPolicy",
    **sb3_kwargs: Any,
) -> tuple[SAC, RewardCurriculumCallback]:
    """SB3 ``SAC`` with :class:`SB3TermReplayBuffer`, and its :class:`RewardCurriculumCallback`.

    As :func:`rc_td3`; the paper's defaults that differ from SB3's: batch 128 (256),
    learning_starts 10_000 (100), ``steps_per_iter`` env steps then as many gradient steps (1 and
    1). SB3's learning rate, 2x256 networks, gamma 0.99 and entropy tuning from alpha 1.0 are the
    paper's; its alpha floor (1e-4) has no SB3 counterpart.
    """
    curriculum_kwargs = dict(
        mode=curriculum, threshold=threshold, patience=patience, switch_step=switch_step,
        reset_on_switch=reset_on_switch, rule=rule, fraction=fraction, transition=transition,
        ramp_steps=ramp_steps, deadline=deadline, run_dir=run_dir,
    )  # fmt: skip
    return _make("sac", env, steps_per_iter, policy, sb3_kwargs, curriculum_kwargs)
