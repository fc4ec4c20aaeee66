"""A DeepMind Control suite task with the paper's action penalty as a Gymnasium environment."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from dm_control import suite
from dm_control.rl.control import PhysicsError

from rc_envs.actions import clip_unit_action
from rc_envs.spec import RewardSpec, TermRange, check_finite_terms, check_weight


def dmc_reward_spec(w_c: float = 1.0) -> RewardSpec:
    """The DM Control spec: base ``{task: 1}``, constraint ``{action: 1}``, report_w_c 1, family
    "dmc"; bounds: task [0, 1] (every suite reward is a ``rewards.tolerance`` product), action
    [-1, 0]."""
    return RewardSpec(
        terms=("task", "action"),
        base={"task": 1.0},
        constraint={"action": 1.0},
        w_c=w_c,
        report_w_c=1.0,
        family="dmc",
        bounds={"task": TermRange(0.0, 1.0), "action": TermRange(-1.0, 0.0)},
    )


class DMControlEnv(gym.Env):
    """## Description
    A task of the DeepMind Control suite (Tassa et al., 2018) whose reward gains the constraint term
    of "Curriculum Reinforcement Learning for Complex Reward Functions" (Freitag et al., Sec. V-A):
    the agent is also penalised for large actions. The physics, the initial-state distribution and
    the task reward are dm_control's own, stepped through the same calls ``dm_control.suite.load``
    makes, so a seed and an action sequence give bit-identical episodes in both.

    ## Action Space
    ``Box(-1, 1, (d,), float32)`` with ``d`` the task's actuator count (dm_control's action spec;
    index ``i`` drives actuator ``i`` of the model). Finite actions outside the box are clipped to it
    (as MuJoCo clamps limited controls) and the ``action`` term sees the clipped action. NaN/inf
    entries or a wrong shape raise ``ValueError``.

    ## Observation Space
    dm_control's observation dict flattened to one ``float32`` vector, keys in dm_control's own
    order (``task.get_observation``), each key raveled. ``observation_keys`` gives the layout as
    ``(key, start, stop)`` and ``docs/envs/dmc.md`` lists it for every task.

    ## Rewards
    ``r = r_b + w_c * r_c`` with, in ``info["reward_terms"]`` (unweighted, Python floats):

    - ``task``: dm_control's reward, in ``[0, 1]``; base group, weight 1.
    - ``action``: ``-||a||_1 / d``, in ``[-1, 0]``; constraint group, weight 1.

    Cartpole's suite reward already contains a small-control factor (``(4 + small_control) / 5``),
    so on the two cartpole tasks the penalty partly double-counts the cost of acting; it is kept as
    the paper defines it. ``reward_spec.report_w_c`` is 1.0.

    ## Starting State
    dm_control's ``task.initialize_episode``, drawn from ``numpy.random.RandomState(seed)`` when
    ``reset(seed=seed)`` is given (the same generator ``suite.load(..., task_kwargs={"random": seed})``
    uses); otherwise from a state seeded by the env's ``np_random`` on the first reset and continued
    after.

    ## Episode End
    - Termination: only when the dm_control task itself ends the episode with discount 0 (none of
      the 15 tasks do, but a diverged simulation raises dm_control's ``PhysicsError``).
    - Truncation: after ``time_limit`` = 1000 steps (dm_control's time limit over its control
      timestep), enforced by the env itself, exactly as dm_control does. The IDs are registered
      with ``max_episode_steps=1000`` (``env.spec.max_episode_steps == 1000``), a ``TimeLimit``
      that coincides with it. ``gym.make(ID, max_episode_steps=N)`` truncates at ``N < 1000``;
      ``N > 1000`` raises ``ValueError`` (dm_control's episode cannot be lengthened).

    ## Arguments
    | parameter   | type          | default | description                                        |
    |-------------|---------------|---------|----------------------------------------------------|
    | domain      | str           |         | dm_control domain, e.g. ``"walker"``               |
    | task        | str           |         | dm_control task, e.g. ``"run"``                    |
    | w_c         | float         | 1.0     | constraint weight the reward is returned with, >= 0 |
    | render_mode | str or None   | None    | ``"rgb_array"`` (headless: ``MUJOCO_GL=egl``)      |
    | width       | int           | 320     | rendered frame width in pixels                     |
    | height      | int           | 240     | rendered frame height in pixels                    |
    | camera_id   | int           | 0       | dm_control camera used by ``render()``             |

    ## Version History
    - v0: initial version.
    """

    # "reward_family" is deprecated (removed in the next release): use reward_spec.family.
    metadata = {"render_modes": ["rgb_array"], "reward_family": "dmc"}

    def __init__(
        self,
        domain: str,
        task: str,
        w_c: float = 1.0,
        render_mode: str | None = None,
        width: int = 320,
        height: int = 240,
        camera_id: int = 0,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if (domain, task) not in suite.ALL_TASKS:
            raise ValueError(f"dm_control has no task {domain}-{task}")
        self.reward_spec = dmc_reward_spec(check_weight("w_c", w_c))
        self.render_mode = render_mode
        self._render_size = (int(height), int(width))
        self._camera_id = int(camera_id)

        self._dmc = suite.load(domain, task, task_kwargs={"random": np.random.RandomState(0)})
        self._physics = self._dmc.physics
        self._task = self._dmc.task
        self._n_sub_steps = self._dmc._n_sub_steps
        self._step_limit = int(round(self._dmc._step_limit))
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self._dmc.control_timestep())}
        self._seeded = False
        self._closed = False
        # The lean step reproduces dm_control's legacy stepping only; anything else uses its own.
        self._lean_physics_step = bool(getattr(self._physics, "legacy_step", False)) and hasattr(
            self._physics, "_warnings"
        )
        self._rk4 = int(self._physics.model.opt.integrator) == mujoco.mjtIntegrator.mjINT_RK4.value

        action_spec = self._dmc.action_spec()
        if not (np.all(action_spec.minimum == -1.0) and np.all(action_spec.maximum == 1.0)):
            raise ValueError(f"{domain}-{task}: the action penalty needs [-1, 1] actions")
        self._action_shape = action_spec.shape
        self._action_dim = int(np.prod(action_spec.shape))
        self.action_space = gym.spaces.Box(-1.0, 1.0, action_spec.shape, dtype=np.float32)
        layout, where, start = [], [], 0
        for key, array_spec in self._dmc.observation_spec().items():
            size = int(np.prod(array_spec.shape))
            layout.append((key, start, start + size))
            # A scalar key is written by index: a 0-d value through a slice costs twice as much.
            where.append((key, start if array_spec.shape == () else slice(start, start + size)))
            start += size
        self.observation_keys: tuple[tuple[str, int, int], ...] = tuple(layout)
        self._obs_size = start
        self._obs_slices = tuple(where)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (start,), dtype=np.float32)
        self._weights = self.reward_spec.weights()
        self._term_values = np.zeros(self.reward_spec.n_terms)
        self._steps = 0

    @property
    def time_limit(self) -> int:
        """Steps after which the env truncates: dm_control's time limit over its control timestep."""
        return self._step_limit

    def _flatten(self, observation: dict[str, Any]) -> np.ndarray:
        flat = np.empty(self._obs_size, dtype=np.float32)
        for key, where in self._obs_slices:
            flat[where] = observation[key]
        return flat

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if self._closed:
            raise RuntimeError("cannot reset a closed env: make a new one")
        super().reset(seed=seed)
        if seed is not None:
            self._task._random = np.random.RandomState(seed)
        elif not self._seeded:
            self._task._random = np.random.RandomState(int(self.np_random.integers(2**32)))
        self._seeded = True
        self._steps = 0
        time_step = self._dmc.reset()
        return self._flatten(time_step.observation), {}

    def _simulate(self, action: np.ndarray) -> tuple[float, dict[str, Any], float | None]:
        """Advance dm_control by one control step: the calls of ``dm_control.rl.control.Environment.step``."""
        physics, task = self._physics, self._task
        task.before_step(action, physics)
        if self._lean_physics_step:
            self._physics_step(physics)
        else:
            physics.step(self._n_sub_steps)
        task.after_step(physics)
        return (
            task.get_reward(physics),
            task.get_observation(physics),
            task.get_termination(physics),
        )

    def _physics_step(self, physics: Any) -> None:
        """``Physics.step(n)`` of dm_control's legacy stepping, minus its per-call Python.

        The same MuJoCo calls in the same order (``mj_step2``, ``mj_step`` for the remaining
        substeps, ``mj_step1`` so position/velocity fields stay current; RK4 models: ``mj_step``
        then ``mj_step1``) and the same ``PhysicsError`` when MuJoCo raised a new warning, at
        about half the cost; the fidelity tests check bit-identical episodes against ``suite.load``.
        """
        counts = physics._warnings  # dm_control's view of mjData.warning[:].number
        before = counts.tolist()
        model, data = physics.model.ptr, physics.data.ptr
        if self._rk4:
            mujoco.mj_step(model, data, self._n_sub_steps)
        else:
            mujoco.mj_step2(model, data)
            if self._n_sub_steps > 1:
                mujoco.mj_step(model, data, self._n_sub_steps - 1)
        mujoco.mj_step1(model, data)
        after = counts.tolist()
        if after != before:
            raised = [
                name
                for name, old, new in zip(
                    mujoco.mjtWarning.__members__, before, after, strict=False
                )
                if new > old
            ]
            raise PhysicsError(f"Physics state is invalid. Warning(s) raised: {', '.join(raised)}")

    def step(self, action):
        if not self._seeded:
            raise RuntimeError(
                "cannot step a closed env" if self._closed else "call reset() before step()"
            )
        action, l1_norm = clip_unit_action(action, self._action_shape)
        task_reward, observation, discount = self._simulate(action)
        self._steps += 1
        task_term = float(task_reward)
        action_term = -l1_norm / self._action_dim  # terms.action_l1_penalty, bit for bit
        # The reward is the term vector dotted with the weights through numpy, as users compute
        # ``terms @ spec.weights()``: BLAS may fuse multiply-adds, so plain float arithmetic can
        # differ in the last bit.
        values = self._term_values
        values[0] = task_term
        values[1] = action_term
        reward = float(values.dot(self._weights))
        terms = {"task": task_term, "action": action_term}
        check_finite_terms(terms)
        # dm_control ends an episode with discount 0 on a terminal state; any other end and the
        # time limit are truncations (dm_env's convention, as Shimmy maps it).
        terminated = discount is not None and discount == 0.0
        truncated = not terminated and (discount is not None or self._steps >= self._step_limit)
        return self._flatten(observation), reward, terminated, truncated, {"reward_terms": terms}

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self._closed:
            raise RuntimeError("cannot render a closed env: make a new one")
        height, width = self._render_size
        return self._physics.render(height=height, width=width, camera_id=self._camera_id)

    def close(self) -> None:
        """Free dm_control's physics: its MuJoCo data and rendering contexts. Idempotent.

        A closed env cannot be used again: ``reset``, ``step`` and ``render`` raise ``RuntimeError``.
        """
        if self._closed:
            return
        self._closed = True
        self._seeded = False
        self._physics.free()
