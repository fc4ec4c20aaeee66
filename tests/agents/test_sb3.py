"""rc_agents.sb3: the term buffer and the curriculum callback inside SB3's TD3 and SAC."""

from __future__ import annotations

import copy
import json

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.logger import KVWriter, Logger
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import rc_envs
from rc_agents.runlog import read_metrics
from rc_agents.sb3 import RewardCurriculumCallback, SB3TermReplayBuffer, rc_sac, rc_td3
from rc_envs import RewardSpec
from tests.agents.toy_envs import PENDULUM, PENDULUM_COSTS, REACH, REACH_ROBOT

CARTPOLE = "rc_envs/cartpole-swingup-v0"
# Tiny budgets: training from step 100, small networks. SB3 writes into policy_kwargs (SAC adds
# use_sde): direct SB3 calls get a copy.
SMALL = {"learning_starts": 100, "batch_size": 32, "policy_kwargs": {"net_arch": [32, 32]}}


@pytest.fixture(autouse=True)
def one_torch_thread():
    # Two busy cores: several torch threads per process only contend (5-10x slower updates).
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def float32_reward(terms: np.ndarray, weights: np.ndarray) -> np.float32:
    """One transition's reward as the buffer defines it: w_0 t_0 + w_1 t_1 + ... in float32."""
    acc = np.float32(terms[0]) * np.float32(weights[0])
    for t, w in zip(terms[1:], weights[1:], strict=True):
        acc = np.float32(acc + np.float32(t) * np.float32(w))
    return acc


class Capture(KVWriter):
    """An SB3 logger output that keeps every dump."""

    def __init__(self):
        self.dumps: list[dict] = []

    def write(self, key_values, key_excluded, step=0):
        self.dumps.append(dict(key_values))

    def close(self):
        pass


def capture_logs(model) -> Capture:
    capture = Capture()
    model.set_logger(Logger(None, [capture]))
    return capture


# ---------------------------------------------------------------------- the buffer on its own
SPEC = RewardSpec(terms=("a", "b", "c"), base={"a": 1.0, "b": 0.3}, constraint={"c": 0.7}, w_c=0.55)
OBS = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
ACT = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)


def fill(buffers, steps: int, n_envs: int, seed: int = 0) -> None:
    """The same random transitions (env reward r = terms @ SPEC.weights()) into every buffer."""
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        terms = rng.normal(size=(n_envs, 3))
        done = rng.random(n_envs) < 0.2
        timeout = done & (rng.random(n_envs) < 0.5)
        infos = [
            {
                "reward_terms": dict(zip(SPEC.terms, row, strict=True)),
                "TimeLimit.truncated": bool(t),
            }
            for row, t in zip(terms, timeout, strict=True)
        ]
        obs, next_obs = rng.normal(size=(2, n_envs, 2)).astype(np.float32)
        action = rng.uniform(-1, 1, (n_envs, 1)).astype(np.float32)
        for buffer in buffers:
            buffer.add(obs, next_obs, action, terms @ SPEC.weights(), done, infos)


def test_buffer_rewards_are_the_terms_at_the_current_weights():
    buffer = SB3TermReplayBuffer(64, OBS, ACT, "cpu", n_envs=2, reward_spec=SPEC)
    fill([buffer], 20, 2)
    np.testing.assert_array_equal(buffer.weights, SPEC.weights().astype(np.float32))
    rng = np.random.default_rng(3)
    b, e = rng.integers(0, 20, 256), rng.integers(0, 2, 256)
    full = buffer.sample(256, rng=np.random.default_rng(3))
    expected = [
        float32_reward(buffer.terms[i, j], buffer.weights) for i, j in zip(b, e, strict=True)
    ]
    assert full.rewards.dtype == torch.float32 and full.rewards.shape == (256, 1)
    np.testing.assert_array_equal(full.rewards.numpy()[:, 0], np.array(expected))
    np.testing.assert_allclose(
        full.rewards.numpy()[:, 0], buffer.terms[b, e] @ SPEC.weights(), rtol=1e-6, atol=1e-6
    )
    # Re-weighting re-labels the very same stored transitions.
    buffer.set_weights(SPEC.base_weights())
    base = buffer.sample(256, rng=np.random.default_rng(3))
    for name in ("observations", "actions", "next_observations", "dones"):
        torch.testing.assert_close(getattr(base, name), getattr(full, name), rtol=0, atol=0)
    expected = [
        float32_reward(buffer.terms[i, j], buffer.weights) for i, j in zip(b, e, strict=True)
    ]
    np.testing.assert_array_equal(base.rewards.numpy()[:, 0], np.array(expected))
    assert not torch.equal(base.rewards, full.rewards)


@pytest.mark.parametrize("handle_timeout_termination", [True, False])
def test_buffer_samples_what_sb3s_replay_buffer_samples(handle_timeout_termination):
    kwargs = {"n_envs": 3, "handle_timeout_termination": handle_timeout_termination}
    ours = SB3TermReplayBuffer(40, OBS, ACT, "cpu", reward_spec=SPEC, **kwargs)
    theirs = ReplayBuffer(40, OBS, ACT, "cpu", **kwargs)
    fill([ours, theirs], 30, 3)  # wraps around: 40 // 3 = 13 rows
    assert ours.size() == theirs.size() == 13 and ours.full
    # Both draw indices from SB3's generator, the legacy global one.
    np.random.seed(7)  # noqa: NPY002
    a = ours.sample(500)
    np.random.seed(7)  # noqa: NPY002
    b = theirs.sample(500)
    for name in ("observations", "actions", "next_observations", "dones"):
        torch.testing.assert_close(getattr(a, name), getattr(b, name), rtol=0, atol=0)
    torch.testing.assert_close(a.rewards, b.rewards, rtol=1e-6, atol=1e-6)
    if handle_timeout_termination:  # some episodes ended by timeout: sampled as not done
        assert ((ours.dones == 1) & (ours.timeouts == 1)).any()
    else:
        assert not ours.timeouts.any()


def test_buffer_refuses_what_it_cannot_do():
    with pytest.raises(TypeError, match="reward_spec"):
        SB3TermReplayBuffer(10, OBS, ACT)
    with pytest.raises(ValueError, match="optimize_memory_usage"):
        SB3TermReplayBuffer(
            10, OBS, ACT, optimize_memory_usage=True, handle_timeout_termination=False,
            reward_spec=SPEC,
        )  # fmt: skip
    with pytest.raises(TypeError, match="Dict"):
        SB3TermReplayBuffer(10, gym.spaces.Dict({"x": OBS}), ACT, reward_spec=SPEC)
    buffer = SB3TermReplayBuffer(10, OBS, ACT, "cpu", reward_spec=SPEC)
    with pytest.raises(ValueError, match="empty"):
        buffer.sample(4)
    with pytest.raises(KeyError, match="reward_terms"):
        buffer.add(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 1)), [0.0], [False], [{}])
    assert buffer.size() == 0
    for bad in ([1.0, 2.0], [1.0, np.nan, 0.0]):
        with pytest.raises(ValueError, match="3 finite numbers"):
            buffer.set_weights(bad)
    fill([buffer], 3, 1)
    venv = VecNormalize(DummyVecEnv([lambda: gym.make(REACH)]), norm_reward=True)
    with pytest.raises(ValueError, match="norm_reward"):
        buffer.sample(4, env=venv)
    venv.norm_reward = False  # observation normalisation alone is fine
    assert buffer.sample(4, env=venv).observations.shape == (4, 2)


# ---------------------------------------------------------------------- inside SB3's algorithms
def test_td3_on_dmc_static_switch_relabels_old_samples_and_logs_per_term_returns():
    env = gym.make(CARTPOLE, w_c=0.5, max_episode_steps=100)
    spec = rc_envs.reward_spec_of(env)
    model, callback = rc_td3(
        env, "static", switch_step=300, steps_per_iter=100, seed=0, **SMALL
    )  # fmt: skip
    logs = capture_logs(model)
    model.learn(200, callback=callback, log_interval=1)
    buffer = model.replay_buffer
    assert callback.curriculum.phase == 0
    np.testing.assert_array_equal(buffer.weights, spec.base_weights().astype(np.float32))
    rows, envs = np.arange(200), np.zeros(200, dtype=int)
    terms = buffer.terms[:200].copy()
    base = [float32_reward(t, buffer.weights) for t in terms[:, 0]]
    np.testing.assert_array_equal(buffer.weighted_rewards(rows, envs), base)
    model.learn(200, callback=callback, log_interval=1, reset_num_timesteps=False)
    assert callback.curriculum.switch_step == 300 and callback.curriculum.phase == 1
    np.testing.assert_array_equal(buffer.weights, spec.weights().astype(np.float32))
    np.testing.assert_array_equal(buffer.terms[:200], terms)  # stored once ...
    relabelled = [float32_reward(t, buffer.weights) for t in terms[:, 0]]
    np.testing.assert_array_equal(buffer.weighted_rewards(rows, envs), relabelled)  # ... re-used
    # The env's own reward (stored by SB3, unused) is the full reward of the same terms.
    np.testing.assert_allclose(
        buffer.rewards[:400, 0], buffer.terms[:400, 0] @ spec.weights(), 0, 1e-6
    )

    episodes = [d for d in logs.dumps if "episode/return" in d]
    assert len(episodes) == 4 and [d["curriculum/phase"] for d in episodes] == [0, 0, 1, 1]
    first = episodes[0]
    # Monitor's return is the env's reward at its w_c = 0.5; ours adds the report weight 1.0.
    assert first["episode/return"] == pytest.approx(first["rollout/ep_rew_mean"], abs=1e-5)
    task, action = first["episode/term/task"], first["episode/term/action"]
    assert first["episode/return"] == pytest.approx(task + 0.5 * action)
    assert first["episode/return_report"] == pytest.approx(task + 1.0 * action)
    assert first["episode/return_base"] == pytest.approx(task)
    assert first["episode/length"] == 100
    assert episodes[-1]["curriculum/switch_step"] == 300
    assert "curriculum/fit_loss" in episodes[-1]


def test_sac_on_the_robot_switches_and_its_fit_loss_leaves_training_rngs_alone():
    env = gym.make("rc_envs/MobileRobot-v0", time_limit=50)
    spec = rc_envs.reward_spec_of(env)
    model, callback = rc_sac(
        env, "static", switch_step=200, steps_per_iter=100, seed=0, **SMALL
    )  # fmt: skip
    model.learn(300, callback=callback)
    buffer = model.replay_buffer
    assert callback.curriculum.switch_step == 200
    np.testing.assert_array_equal(buffer.weights, spec.weights().astype(np.float32))
    np.testing.assert_allclose(
        buffer.rewards[:300, 0], buffer.terms[:300, 0] @ spec.weights(), 0, 1e-5
    )
    # Checks at 100 and 200 saw no actor updates yet (training starts after step 100's rollout);
    # at 300 the fit loss is -min Q(s, a~) of the current networks.
    assert np.isfinite(callback.curriculum.last_fit_loss)
    np_state, torch_state = np.random.get_state(), torch.get_rng_state()  # noqa: NPY002
    fit = callback._sac_fit_loss()
    assert np.isfinite(fit)
    assert np.array_equal(np.random.get_state()[1], np_state[1])  # noqa: NPY002
    assert torch.equal(torch.get_rng_state(), torch_state)


def test_auto_switch_offers_sb3s_own_td3_actor_loss():
    model, callback = rc_td3(
        gym.make(REACH), "auto", threshold=1e9, patience=2, steps_per_iter=100, seed=1, **SMALL
    )
    # Record every actor loss SB3's TD3 computes (q1_forward is its actor loss alone) ...
    losses: dict[int, list[float]] = {}
    q1_forward = model.critic.q1_forward

    def recording(obs, actions):
        q = q1_forward(obs, actions)
        losses.setdefault(model.num_timesteps, []).append((-q.mean()).item())
        return q

    model.critic.q1_forward = recording
    model.learn(100, callback=callback)  # creates the curriculum
    offered = []
    observe = callback.curriculum.observe

    def spy(step, fit_loss):
        offered.append((step, fit_loss))
        return observe(step, fit_loss)

    callback.curriculum.observe = spy
    # In two learn() calls: the train() call ending the first one counts for the next check.
    model.learn(100, callback=callback, reset_num_timesteps=False)  # to step 200
    model.learn(200, callback=callback, reset_num_timesteps=False)  # to step 400
    # ... and compare with what each check offered: the mean of the previous iteration's.
    assert [step for step, _ in offered] == [200, 300, 400]
    assert offered[0][1] is None  # step 200: training begins after this rollout
    assert offered[1][1] == pytest.approx(np.mean(losses[200]), rel=1e-12)
    assert offered[2][1] == pytest.approx(np.mean(losses[300]), rel=1e-12)
    assert len(losses[200]) == 50  # policy_delay 2: 50 actor updates per 100 gradient steps
    assert callback.curriculum.switch_step == 400  # two checks below the threshold


def test_auto_switch_defaults_to_the_papers_threshold_per_family_and_algorithm():
    for make, env_id, threshold in (
        (rc_td3, REACH_ROBOT, -6.0),
        (rc_sac, REACH_ROBOT, -20.0),
        (rc_td3, CARTPOLE, -50.0),
    ):
        model, callback = make(gym.make(env_id, max_episode_steps=20), steps_per_iter=10, **SMALL)
        model.learn(1, callback=callback)
        assert callback.curriculum.threshold == threshold
        assert callback.curriculum.phase == 0
    # No family threshold and no bounds: refused when the model is built, not inside learn.
    with pytest.raises(ValueError, match="declare no bounds.*threshold= for the paper rule"):
        rc_td3(gym.make(PENDULUM), steps_per_iter=10, **SMALL)
    with pytest.raises(ValueError, match="the paper gives none"):
        rc_td3(gym.make(PENDULUM), rule="paper", steps_per_iter=10, **SMALL)


@pytest.mark.parametrize("gamma", [0.9, 0.99])
def test_without_a_family_threshold_the_headroom_and_scale_free_rules_use_the_models_gamma(gamma):
    """The rules derive Gamma from the bounds at the model's gamma, not the agents' default."""
    env_kw = {"max_episode_steps": 20}
    model, callback = rc_td3(gym.make(PENDULUM_COSTS, **env_kw), steps_per_iter=10, gamma=gamma,
                             **SMALL)  # fmt: skip
    model.learn(1, callback=callback)
    c = callback.curriculum
    spec = rc_envs.reward_spec_of(model.get_env().envs[0])
    assert c.rule == "headroom" and c.fraction == 0.05
    assert c.floor == -spec.value_range(spec.base_weights(), gamma)[1] == 0.0
    model, callback = rc_td3(gym.make(PENDULUM_COSTS, **env_kw), rule="scale-free",
                             steps_per_iter=10, gamma=gamma, **SMALL)  # fmt: skip
    model.learn(1, callback=callback)
    low, high = spec.value_range(spec.base_weights(), gamma)
    assert callback.curriculum.margin == pytest.approx(0.05 * (high - low))


def test_a_run_folder_of_an_untrained_or_unseeded_run_is_refused(tmp_path):
    env_kw = {"max_episode_steps": 20}
    model, callback = rc_td3(gym.make(REACH_ROBOT, **env_kw), run_dir=tmp_path / "a", seed=0,
                             steps_per_iter=10, **SMALL)  # fmt: skip
    with pytest.raises(ValueError, match=r"learn\(100\) with learning_starts=100 makes no"):
        model.learn(100, callback=callback)
    model, callback = rc_td3(gym.make(REACH_ROBOT, **env_kw), run_dir=tmp_path / "b", steps_per_iter=10,
                             **SMALL)  # fmt: skip
    with pytest.raises(ValueError, match="pass seed="):
        model.learn(200, callback=callback)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_a_fraction_of_zero_is_refused_not_replaced():
    for fraction in (0.0, 1.5):
        with pytest.raises(ValueError, match="fraction must be in"):
            RewardCurriculumCallback("auto", fraction=fraction)


class Counter(gym.Env):
    """obs = [t], one term = t (the step index that produced it): every transition's terms must
    match its own next observation, also on auto-reset."""

    def __init__(self, length: int, terminate: bool):
        self.reward_spec = RewardSpec(terms=("t", "a"), base={"t": 1.0}, constraint={"a": 1.0})
        self.observation_space = gym.spaces.Box(0.0, 100.0, (1,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.length, self.terminate = length, terminate

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.t += 1
        end = self.t == self.length
        terms = {"t": float(self.t), "a": -abs(float(action[0]))}
        reward = float(self.reward_spec.term_vector(terms) @ self.reward_spec.weights())
        obs = np.array([self.t], np.float32)
        return (
            obs,
            reward,
            end and self.terminate,
            end and not self.terminate,
            {"reward_terms": terms},
        )


@pytest.mark.filterwarnings("ignore:.*render_mode:UserWarning")  # make_vec_env's rgb_array
def test_two_envs_keep_the_final_steps_terms_on_auto_reset():
    venv = DummyVecEnv([lambda: Counter(3, terminate=True), lambda: Counter(5, terminate=False)])
    model, callback = rc_td3(venv, "off", steps_per_iter=10, learning_starts=1000)
    model.learn(30, callback=callback)
    buffer = model.replay_buffer
    assert buffer.n_envs == 2 and buffer.size() == 15
    np.testing.assert_array_equal(buffer.terms[:15, :, 0], buffer.next_observations[:15, :, 0])
    assert buffer.terms[:15, 0, 0].max() == 3 and buffer.terms[:15, 1, 0].max() == 5
    # env 0 terminates (done, no timeout); env 1 truncates (done, timeout: bootstrapped).
    final0, final1 = buffer.terms[:15, 0, 0] == 3, buffer.terms[:15, 1, 0] == 5
    assert (buffer.dones[:15, 0] == final0).all() and (buffer.timeouts[:15, 0] == 0).all()
    assert (buffer.dones[:15, 1] == final1).all() and (buffer.timeouts[:15, 1] == final1).all()
    sample = buffer.sample(200, rng=np.random.default_rng(0))
    rng = np.random.default_rng(0)
    rows, envs = rng.integers(0, 15, 200), rng.integers(0, 2, 200)
    t = sample.next_observations[:, 0].numpy()
    np.testing.assert_array_equal(t, buffer.terms[rows, envs, 0])
    np.testing.assert_array_equal(sample.dones[:, 0].numpy(), (envs == 0) & (t == 3))

    # The same through make_vec_env and Monitor: the env's reward is its terms' at every step.
    venv = make_vec_env(REACH, n_envs=2, seed=0)
    spec = rc_envs.reward_spec_of(venv.envs[0])
    model, callback = rc_td3(venv, "off", steps_per_iter=100, learning_starts=1000)
    model.learn(300, callback=callback)
    buffer = model.replay_buffer
    assert buffer.dones[:150].sum() > 4  # episodes ended (40-step limit or the goal)
    np.testing.assert_allclose(buffer.rewards[:150], buffer.terms[:150] @ spec.weights(), 0, 1e-5)


def test_save_load_and_load_replay_buffer_keep_weights_and_learn_reapplies_the_phase(tmp_path):
    spec = rc_envs.reward_spec_of(gym.make(REACH))
    model, callback = rc_td3(
        gym.make(REACH), "static", switch_step=200, steps_per_iter=100, **SMALL
    )
    model.learn(300, callback=callback)
    model.save(tmp_path / "model.zip")
    model.save_replay_buffer(tmp_path / "buffer.pkl")

    fresh = TD3.load(tmp_path / "model.zip", env=gym.make(REACH))
    assert isinstance(fresh.replay_buffer, SB3TermReplayBuffer)  # rebuilt from the saved kwargs
    assert fresh.replay_buffer.reward_spec == spec and fresh.replay_buffer.size() == 0
    fresh.load_replay_buffer(tmp_path / "buffer.pkl")
    loaded = fresh.replay_buffer
    assert loaded is not model.replay_buffer and loaded.size() == 300
    np.testing.assert_array_equal(loaded.weights, spec.weights().astype(np.float32))  # pickled
    np.testing.assert_array_equal(loaded.terms, model.replay_buffer.terms)
    # A new curriculum in phase 0: learn() puts the base weights on the loaded buffer.
    new = RewardCurriculumCallback("auto", threshold=-1e9, steps_per_iter=100)
    fresh.learn(100, callback=new, reset_num_timesteps=False)
    assert fresh.replay_buffer is loaded
    np.testing.assert_array_equal(loaded.weights, spec.base_weights().astype(np.float32))

    # The phase itself travels with the callback's state_dict.
    resumed = RewardCurriculumCallback("static", switch_step=200, steps_per_iter=100)
    resumed.load_state_dict(callback.state_dict())
    fresh.learn(100, callback=resumed, reset_num_timesteps=False)
    assert resumed.curriculum.phase == 1 and resumed.curriculum.switch_step == 200
    np.testing.assert_array_equal(loaded.weights, spec.weights().astype(np.float32))


class StopAtSwitch(BaseCallback):
    """Stops learn() right after the switch (before the step is stored or trained on); keeps a
    copy of the policy and optimizer states taken after each train() call."""

    def __init__(self, curriculum_callback: RewardCurriculumCallback):
        super().__init__()
        self.curriculum_callback = curriculum_callback

    def _on_rollout_start(self) -> None:
        self.policy_before = copy.deepcopy(self.model.policy.state_dict())
        self.optimizer_states = len(self.model.actor.optimizer.state)

    def _on_step(self) -> bool:
        return self.curriculum_callback.curriculum.phase == 0


@pytest.mark.parametrize("make", [rc_td3, rc_sac])
def test_reset_weights_on_switch(make):
    kwargs = {"ent_coef": "auto_0.5"} if make is rc_sac else {}
    model, callback = make(
        gym.make(REACH), "static", switch_step=300, reset_on_switch="weights",
        steps_per_iter=100, seed=0, **SMALL, **kwargs,
    )  # fmt: skip
    stop = StopAtSwitch(callback)
    model.learn(1000, callback=CallbackList([callback, stop]))
    assert model.num_timesteps == 300 and callback.curriculum.switch_step == 300
    assert stop.optimizer_states > 0  # trained before the switch
    policy = model.policy
    after = policy.state_dict()
    changed = [k for k in after if not torch.equal(after[k], stop.policy_before[k])]
    assert {k.split(".")[0] for k in changed} >= {"actor", "critic", "critic_target"}
    # Targets start as copies of the fresh networks, as in a new SB3 model.
    for name in ("actor", "critic"):
        if hasattr(policy, f"{name}_target"):
            target = getattr(policy, f"{name}_target").state_dict()
            for key, value in getattr(policy, name).state_dict().items():
                assert torch.equal(value, target[key])
    assert len(model.actor.optimizer.state) == 0 and len(model.critic.optimizer.state) == 0
    if make is rc_sac:
        assert model.log_ent_coef.item() == pytest.approx(np.log(0.5))
        assert len(model.ent_coef_optimizer.state) == 0
    model.learn(100, callback=callback, reset_num_timesteps=False)  # trains on from there


def test_reset_buffer_on_switch():
    model, callback = rc_td3(
        gym.make(REACH), "static", switch_step=300, reset_on_switch="buffer", steps_per_iter=100,
        **SMALL,
    )  # fmt: skip
    model.learn(300, callback=CallbackList([callback, StopAtSwitch(callback)]))
    assert model.replay_buffer.size() == 0
    model.learn(200, callback=callback, reset_num_timesteps=False)
    assert model.replay_buffer.size() == 200  # stored again from the switch on


@pytest.mark.filterwarnings("ignore:.*render_mode:UserWarning")
def test_callback_refusals():
    with pytest.raises(ValueError, match="mode"):
        RewardCurriculumCallback("sometimes")
    with pytest.raises(ValueError, match="switch_step"):
        RewardCurriculumCallback("static")
    with pytest.raises(ValueError, match="needs a curriculum that switches"):
        RewardCurriculumCallback("off", reset_on_switch="buffer")
    with pytest.raises(ValueError, match="steps_per_iter"):
        RewardCurriculumCallback("off", steps_per_iter=0)
    for kwargs, match in (
        ({"rule": "sometimes"}, "rule must be"),
        ({"rule": "scale-free", "threshold": -5.0}, "paper rule's Gamma"),
        ({"fraction": 0.1, "threshold": -5.0}, "fraction is used only"),
        ({"transition": "soft"}, "transition must be"),
        ({"ramp_steps": 10}, "ramp_steps is used only"),
        ({"deadline": -1}, "deadline must be a non-negative integer"),
    ):
        with pytest.raises(ValueError, match=match):
            RewardCurriculumCallback("auto", **kwargs)
    with pytest.raises(ValueError, match="a ramp needs"):
        RewardCurriculumCallback("off", transition="ramp")
    with pytest.raises(ValueError, match="deadline is used only with mode='auto'"):
        RewardCurriculumCallback("static", switch_step=5, deadline=10)
    env = gym.make(REACH)
    with pytest.raises(TypeError, match="replay_buffer_class=SB3TermReplayBuffer"):
        TD3("MlpPolicy", env, **copy.deepcopy(SMALL)).learn(
            1, callback=RewardCurriculumCallback("off")
        )
    with pytest.raises(TypeError, match="TD3, DDPG and SAC"):
        PPO("MlpPolicy", env, n_steps=8, batch_size=8).learn(
            8, callback=RewardCurriculumCallback("off")
        )
    kwargs = {
        "replay_buffer_class": SB3TermReplayBuffer,
        "replay_buffer_kwargs": {"reward_spec": rc_envs.reward_spec_of(env)},
    }
    with pytest.warns(UserWarning, match="n_steps"), pytest.raises(ValueError, match="1-step"):
        SAC("MlpPolicy", env, n_steps=3, **kwargs, **copy.deepcopy(SMALL)).learn(
            1, callback=RewardCurriculumCallback("off")
        )
    venv = VecNormalize(DummyVecEnv([lambda: gym.make(REACH)]), norm_reward=True)
    model, callback = rc_td3(venv, "off", **SMALL)
    with pytest.raises(ValueError, match="norm_reward"):
        model.learn(1, callback=callback)
    with pytest.raises(TypeError, match="no RewardSpec"):
        rc_td3(gym.make("Pendulum-v1"))
    with pytest.raises(ValueError, match="multiple of n_envs"):
        rc_td3(make_vec_env(REACH, n_envs=3), steps_per_iter=1000)


def test_td3_learns_pendulum_with_a_static_switch():
    # SB3's interleaved schedule and a short horizon learn faster than the paper's in 8k steps:
    # seeds 0-3 reach -150 to -275 against about -1200 for the random warm-up episodes (~20 s).
    model, callback = rc_td3(
        gym.make(PENDULUM), "static", switch_step=4000, steps_per_iter=200, seed=1,
        learning_starts=1000, train_freq=1, gradient_steps=1, gamma=0.98, learning_rate=1e-3,
        policy_kwargs={"net_arch": [64, 64]},
    )  # fmt: skip
    model.learn(8000, callback=callback)
    assert callback.curriculum.switch_step == 4000
    warm_up = np.mean([episode["r"] for episode in list(model.ep_info_buffer)[:5]])
    evaluation = Monitor(gym.make(PENDULUM))
    trained, _ = evaluate_policy(model, evaluation, n_eval_episodes=5, deterministic=True)
    assert warm_up < -800 and trained > -600, (warm_up, trained)


def test_sampled_rewards_after_a_switch_are_the_terms_at_the_new_weights():
    """Every batch SB3's train() samples has rewards = terms @ the phase's weights, computed here
    from the spec: r_b before the static switch, r after it (on the same stored transitions)."""
    env = gym.make(REACH)
    spec = rc_envs.reward_spec_of(env)
    model, callback = rc_td3(
        env, "static", switch_step=300, steps_per_iter=100, seed=0, **SMALL
    )  # fmt: skip
    buffer = model.replay_buffer
    batches = []  # (phase, stored terms, sampled rewards)
    get_samples = buffer._get_samples

    def recording(batch_inds, env=None, env_indices=None):
        samples = get_samples(batch_inds, env=env, env_indices=env_indices)
        terms = buffer.terms[batch_inds, env_indices].astype(np.float64)
        batches.append((callback.curriculum.phase, terms, samples.rewards[:, 0].numpy()))
        return samples

    buffer._get_samples = recording
    model.learn(500, callback=callback)
    assert callback.curriculum.switch_step == 300
    phases = [phase for phase, _, _ in batches]
    assert phases.count(0) >= 100 and phases.count(1) >= 100  # trained in both phases
    weights = {0: spec.base_weights(), 1: spec.weights()}
    for phase, terms, rewards in batches:
        np.testing.assert_allclose(rewards, terms @ weights[phase], rtol=1e-6, atol=1e-6)
    _, terms, rewards = batches[-1]
    assert np.abs(terms @ weights[0] - rewards).max() > 1e-2  # not the base reward any more


def test_ramp_moves_the_buffers_weights_at_every_check_after_the_switch():
    env = gym.make(REACH, w_c=0.5)
    spec = rc_envs.reward_spec_of(env)
    base, full = spec.base_weights(), spec.weights()
    model, callback = rc_td3(
        env, "static", switch_step=200, transition="ramp", ramp_steps=200, steps_per_iter=100,
        seed=0, **SMALL,
    )  # fmt: skip
    seen = []
    for _ in range(5):  # checks at 100 ... 500: the switch at 200, the ramp until 400
        model.learn(100, callback=callback, reset_num_timesteps=False)
        seen.append(model.replay_buffer.weights.copy())
    expected = [base, base, base + 0.5 * (full - base), full, full]
    for got, want in zip(seen, expected, strict=True):
        np.testing.assert_allclose(got, want.astype(np.float32), rtol=0, atol=1e-7)
    assert callback.curriculum.switch_step == 200


def test_deadline_switches_the_buffer_when_the_rule_has_not_fired(tmp_path):
    model, callback = rc_td3(
        gym.make(REACH, w_c=0.5), "auto", threshold=-1e9, deadline=300, steps_per_iter=100,
        run_dir=tmp_path / "run", seed=0, **SMALL,
    )  # fmt: skip
    model.learn(400, callback=callback)
    spec = callback.spec
    np.testing.assert_allclose(model.replay_buffer.weights, spec.weights().astype(np.float32))
    assert (callback.curriculum.switch_step, callback.curriculum.switch_cause) == (300, "deadline")
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["switch_deadline"] == 300
    assert [r["cause"] for r in read_metrics(tmp_path / "run", "switch")] == ["deadline"]


def test_run_dir_writes_the_agents_run_folder_that_the_report_reads(tmp_path):
    from rc_agents.experiments import grouping

    run_dir = tmp_path / "sb3_run"
    model, callback = rc_td3(
        gym.make(REACH_ROBOT, max_episode_steps=20), "static", switch_step=300,
        steps_per_iter=100, run_dir=run_dir, seed=0, **SMALL,
    )  # fmt: skip
    model.learn(400, callback=callback)
    config = json.loads((run_dir / "config.json").read_text())
    assert config["algo"] == "sb3_td3" and config["curriculum"] == "static"
    assert config["reward_spec"]["terms"] == ["goal", "progress", "action"]
    iterations = read_metrics(run_dir, "iteration")
    assert [r["step"] for r in iterations] == [100, 200, 300, 400]
    assert [r["phase"] for r in iterations] == [0, 0, 1, 1]
    episodes = read_metrics(run_dir, "episode")
    assert episodes and {"return_report", "term/goal", "phase", "outcome"} <= set(episodes[0])
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["total_steps"] == 400 and summary["switch_step"] == 300
    config_text = (run_dir / "config.json").read_text() + "\n"  # a mark a rewrite would lose
    (run_dir / "config.json").write_text(config_text)
    model.learn(100, callback=callback, reset_num_timesteps=False)  # continues the same run
    assert [r["step"] for r in read_metrics(run_dir, "iteration")] == [100, 200, 300, 400, 500]
    assert (run_dir / "config.json").read_text() == config_text  # not rewritten
    with pytest.raises(ValueError, match="already holds a run"):
        model.learn(100, callback=callback)
    run = grouping.load_run(run_dir)
    groups = grouping.group_runs([run])
    assert (
        grouping.partitions(groups)[("sb3_td3", "robot")]
        .variant(groups[0])
        .startswith("SB3 RC-TD3 static")
    )
