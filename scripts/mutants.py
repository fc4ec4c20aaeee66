"""Targeted mutation testing: each bug below must make the tests named beside it fail.

    python scripts/mutants.py            # every mutant (make mutants)
    python scripts/mutants.py -k buffer  # the mutants whose name contains "buffer"
    python scripts/mutants.py --list

The script checks out a commit (default ``HEAD``) into a temporary git worktree, runs the union of
the named tests there once unmutated (they must pass), then for each mutant replaces one piece of
text in one file (it must occur exactly once), runs only that mutant's tests and restores the file.
A mutant is *killed* when pytest reports failing tests (exit status 1). The script exits 1 if any
mutant survived, and 2 if one could not be applied (its text is gone: update the entry) or its
tests did not run. Commit the tests first: uncommitted changes are not in the worktree.

Adding a mutant is one 3-line entry in ``MUTANTS``: its name, file, text -> replacement, tests.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Mutant:
    name: str
    file: str
    old: str
    new: str
    tests: str  # pytest arguments, space-separated (files, node ids)


# fmt: off
MUTANTS = [
    Mutant("auto switch rule < becomes <=", "rc_agents/curriculum.py",
           "fit_loss is not None and fit_loss < threshold", "fit_loss is not None and fit_loss <= threshold",
           "tests/agents/test_curriculum.py"),
    Mutant("static switch rule >= becomes >", "rc_agents/curriculum.py",
           "step >= self.static_step", "step > self.static_step",
           "tests/agents/test_curriculum.py"),
    Mutant("RC-SAC TD target drops (1 - terminated)", "rc_agents/rc_sac.py",
           "self.args.gamma * (1.0 - terminated)[:, None] * (", "self.args.gamma * (",
           "tests/agents/test_bootstrap.py"),
    Mutant("RC-TD3 TD target drops (1 - terminated)", "rc_agents/rc_td3.py",
           "a.gamma * (1.0 - terminated)[:, None] * q_next", "a.gamma * q_next",
           "tests/agents/test_bootstrap.py"),
    Mutant("session stores done instead of terminated", "rc_agents/session.py",
           "buffer.add(obs, action, terms, terminated, next_obs, done)", "buffer.add(obs, action, terms, done, next_obs, done)",
           "tests/agents/test_bootstrap.py"),
    Mutant("updates_due halved (replay ratio 1/2)", "rc_agents/session.py",
           "        return self._collected\n", "        return self._collected // 2\n",
           "tests/agents/test_replay_ratio.py"),
    Mutant("switch with reset_on_switch=buffer does not clear the buffer", "rc_agents/session.py",
           "                self.buffer.clear()\n", "                pass\n",
           "tests/agents/test_session.py::test_reset_buffer_on_switch_empties_the_buffer_only"),
    Mutant("buffer clear() keeps the old transitions valid", "rc_agents/buffer.py",
           "        self.valid[:] = False\n", "",
           "tests/agents/test_buffer.py"),
    Mutant("buffer state_dict round trip loses terminated", "rc_agents/buffer.py",
           'for name in ("obs", "actions", "terms", "terminated", "valid"):', 'for name in ("obs", "actions", "terms", "valid"):',
           "tests/agents/test_buffer.py"),
    Mutant("resume accepts an env that replays differently", "rc_agents/session.py",
           "if not np.array_equal(np.asarray(self._obs), obs.numpy()):", "if False:",
           "tests/agents/test_resume_guard.py"),
    Mutant("torch RNG not restored on resume", "rc_agents/checkpoint.py",
           '    torch.set_rng_state(state["torch"])\n', "",
           "tests/agents/test_session.py::test_checkpoint_then_resume_equals_an_uninterrupted_run"),
    Mutant("TD3 target smoothing noise not scaled to the action range", "rc_agents/rc_td3.py",
           "next_obs) + noise * self.actor.action_scale", "next_obs) + noise",
           "tests/agents/test_td3_targets.py"),
    Mutant("TD3 actor target never moves (Polyak removed)", "rc_agents/rc_td3.py",
           "            polyak(self.actor_target, self.actor, a.tau)\n", "",
           "tests/agents/test_td3_targets.py"),
    Mutant("SB3TermReplayBuffer.set_weights is a no-op", "rc_agents/sb3.py",
           "        self._weights = w.astype(np.float32)\n", "",
           "tests/agents/test_sb3.py::test_sampled_rewards_after_a_switch_are_the_terms_at_the_new_weights"),
    Mutant("clip_unit_action penalises the unclipped action", "rc_envs/actions.py",
           "    return a, sum(map(abs, a.ravel().tolist()))\n", "    return a, norm\n",
           "tests/test_actions.py"),
    Mutant("summary window of the last 50k steps doubled", "rc_agents/runlog.py",
           'e["step"] > total_steps - window]', 'e["step"] > total_steps - 2 * window]',
           "tests/agents/test_session.py::test_run_directory_contents_and_summary"),
    Mutant("report std over the population, not the sample", "rc_agents/experiments/grouping.py",
           "/ (len(v) - 1) if len(v) > 1", "/ len(v) if len(v) > 1",
           "tests/test_results.py"),
    Mutant("ramp ignored: the full reward at the switch", "rc_agents/curriculum.py",
           "if self.switch_step is None or self.ramp_steps == 0:", "if True:",
           "tests/agents/test_curriculum.py tests/agents/test_session.py::test_resume_mid_ramp_equals_an_uninterrupted_run"),
    Mutant("ramp position not restored on resume", "rc_agents/curriculum.py",
           'self.last_step = state.get("last_step")', "self.last_step = self.switch_step",
           "tests/agents/test_curriculum.py"),
    Mutant("SB3 buffer weights not moved along the ramp", "rc_agents/sb3.py",
           "if curriculum.progress != before:", "if switched:",
           "tests/agents/test_sb3.py::test_ramp_moves_the_buffers_weights_at_every_check_after_the_switch"),
    Mutant("scale-free reference not restored on resume", "rc_agents/curriculum.py",
           'self.highest_fit_loss = state.get("highest_fit_loss")', "self.highest_fit_loss = None",
           "tests/agents/test_curriculum.py"),
    Mutant("scale-free reference fixed at the first fit loss", "rc_agents/curriculum.py",
           "self.highest_fit_loss is None or fit_loss > self.highest_fit_loss", "self.highest_fit_loss is None",
           "tests/agents/test_curriculum.py"),
    Mutant("scale-free margin from V+ alone", "rc_agents/curriculum.py",
           "return float(fraction) * (high - low)", "return float(fraction) * high",
           "tests/agents/test_session.py::test_auto_without_a_paper_threshold_takes_the_scale_free_rule_from_the_bounds tests/agents/test_switch_replay.py"),
    Mutant("deadline fires one check late (> instead of >=)", "rc_agents/curriculum.py",
           "self.deadline is not None and step >= self.deadline", "self.deadline is not None and step > self.deadline",
           "tests/agents/test_curriculum.py"),
    Mutant("switch cause not restored on resume", "rc_agents/curriculum.py",
           'self.switch_cause = state.get("switch_cause")', "self.switch_cause = None",
           "tests/agents/test_curriculum.py"),
    Mutant("SB3 callback drops the deadline", "rc_agents/sb3.py",
           "            deadline=self.deadline,\n", "",
           "tests/agents/test_sb3.py::test_deadline_switches_the_buffer_when_the_rule_has_not_fired"),
    Mutant("racetrack road grid drops cells near its edge", "rc_envs/highway/observation.py",
           "reach = float(np.hypot(*np.abs(self.grid_size).max(axis=1))) + 1.0", "reach = float(np.hypot(*np.abs(self.grid_size).max(axis=1))) - 6.0",
           "tests/highway/test_highway_env.py::test_road_grid_sets_the_cells_highway_envs_occupancy_grid_sets"),
    Mutant("windows count an episode in the window it closes and the next", "rc_agents/experiments/windows.py",
           'episodes = [e for e in run.episodes if low < e["step"] <= high]', 'episodes = [e for e in run.episodes if low <= e["step"] <= high]',
           "tests/agents/test_windows.py"),
    Mutant("windows ignore each run's switch", "rc_agents/experiments/windows.py",
           "offsets = [run.switch_step for run in runs]", "offsets = [0 for run in runs]",
           "tests/agents/test_windows.py"),
    Mutant("windows --mean keeps only the first run of a row", "rc_agents/experiments/windows.py",
           "cells += [_cell([windows[i][j] for i in members], args.show) for j in range(len(starts))]",
           "cells += [_cell([windows[members[0]][j]], args.show) for j in range(len(starts))]",
           "tests/agents/test_windows.py"),
    Mutant("report --quote-in leaves the page as it was", "rc_agents/experiments/report.py",
           "updated = updated.replace(old, new)", "updated = updated",
           "tests/agents/test_report.py::test_quote_in_replaces_the_quoted_tables_with_their_new_bodies"),
    Mutant("decomposed TD3 head bootstraps on another head's value", "rc_agents/rc_td3.py",
           "return rewards + a.gamma * (1.0 - terminated)[:, None] * q_next", "return rewards + a.gamma * (1.0 - terminated)[:, None] * q_next.roll(1, 1)",
           "tests/agents/test_decomposed.py"),
    Mutant("decomposed TD3 twin chosen term by term", "rc_agents/rc_td3.py",
           "q_next = q_next[lower, torch.arange(q_next.shape[1], device=self.device)]", "q_next = q_next.amin(0)",
           "tests/agents/test_decomposed.py"),
    Mutant("decomposed TD3 actor and J on the heads summed (the full weights in phase 0)", "rc_agents/rc_td3.py",
           "q1_pi = self.critic(torch.cat([obs, pi], 1), member=0)[0] @ v", "q1_pi = self.critic(torch.cat([obs, pi], 1), member=0)[0].sum(1)",
           "tests/agents/test_decomposed.py"),
    Mutant("decomposed SAC head bootstraps on another head's value", "rc_agents/rc_sac.py",
           "q_next - alpha * next_logp * self._entropy_head", "q_next.roll(1, 1) - alpha * next_logp * self._entropy_head",
           "tests/agents/test_decomposed.py"),
    Mutant("decomposed SAC twin chosen term by term", "rc_agents/rc_sac.py",
           "q_next = q_next[lower, torch.arange(q_next.shape[1], device=self.device)]", "q_next = q_next.amin(0)",
           "tests/agents/test_decomposed.py"),
    Mutant("decomposed SAC actor and J on the heads summed", "rc_agents/rc_sac.py",
           "q_pi = (self.critic(torch.cat([obs, pi_action], 1)) @ v).amin(0)", "q_pi = self.critic(torch.cat([obs, pi_action], 1)).sum(2).amin(0)",
           "tests/agents/test_decomposed.py"),
    Mutant("decomposed SAC entropy bonus in every head", "rc_agents/rc_sac.py",
           "self._entropy_head[-1] = 1.0", "self._entropy_head[:] = 1.0",
           "tests/agents/test_decomposed.py"),
    Mutant("separate heads: the stacks read back as (twin, batch, head) without the transpose", "rc_agents/nets.py",
           "h = h.view(n, self.heads, -1).transpose(1, 2)", "h = h.view(n, -1, self.heads)",
           "tests/agents/test_decomposed.py"),
    Mutant("separate heads: member i evaluates stack i instead of its own stacks", "rc_agents/nets.py",
           "first = 0 if member is None else member * per_member", "first = 0 if member is None else member",
           "tests/agents/test_decomposed.py"),
    Mutant("RC-SAC's decomposed-separate critic built with shared layers", "rc_agents/rc_sac.py",
           'separate = args.critic == "decomposed-separate"', "separate = False",
           "tests/agents/test_decomposed.py"),
    Mutant("the weight reset keeps Adam's step counts", "rc_agents/nets.py",
           "if isinstance(value, torch.Tensor):", "if isinstance(value, torch.Tensor) and value.dim():",
           "tests/agents/test_compiled.py::test_reset_optimizer_is_a_fresh_adam_bit_for_bit"),
    Mutant("the compiled update draws inductor's random numbers", "rc_agents/nets.py",
           'options={"fallback_random": True}', 'options={"fallback_random": False}',
           "tests/agents/test_compiled.py::test_a_compiled_update_matches_the_eager_one"),
    Mutant("scale-free margin at a fixed gamma 0.99", "rc_agents/session.py",
           "margin = scale_free_margin(reward_spec_of(env), args.gamma, args.switch_fraction)", "margin = scale_free_margin(reward_spec_of(env), 0.99, args.switch_fraction)",
           "tests/agents/test_switch_rules.py"),
    Mutant("SB3 scale-free margin at a fixed gamma 0.99", "rc_agents/sb3.py",
           "margin = scale_free_margin(spec, self.model.gamma, self._fraction())", "margin = scale_free_margin(spec, 0.99, self._fraction())",
           "tests/agents/test_sb3.py::test_without_a_family_threshold_the_headroom_and_scale_free_rules_use_the_models_gamma"),
    Mutant("the deadline wins when the rule fires at the same check", "rc_agents/curriculum.py",
           'if self.below >= self.patience:\n                cause = "rule"\n            elif self.deadline is not None and step >= self.deadline:\n                cause = "deadline"',
           'if self.deadline is not None and step >= self.deadline:\n                cause = "deadline"\n            elif self.below >= self.patience:\n                cause = "rule"',
           "tests/agents/test_curriculum.py"),
    Mutant("same_platform compares only CPU and ISA", "rc_agents/provenance.py",
           "return a is not None and b is not None and a == b", 'return a is not None and b is not None and (a["cpu"], a["isa"]) == (b["cpu"], b["isa"])',
           "tests/agents/test_verify.py"),
    Mutant("publish compares only the keys both configs have", "rc_agents/experiments/publish.py",
           "for k in set(config) | set(published)", "for k in set(config) & set(published)",
           "tests/agents/test_publish.py"),
    Mutant("bold for touching bands", "rc_agents/experiments/separation.py",
           "hi.mean - hi.std > lo.mean + lo.std", "hi.mean - hi.std >= lo.mean + lo.std",
           "tests/agents/test_report.py::test_marks_follow_the_paper_rule tests/agents/test_claims.py::test_verdicts"),
    Mutant("claims: two seeds a side called separated", "rc_agents/experiments/separation.py",
           "MIN_SEEDS = 3", "MIN_SEEDS = 2",
           "tests/agents/test_claims.py"),
    Mutant("claims: the bootstrap interval not checked", "rc_agents/experiments/separation.py",
           "        if low <= 0 <= high:\n            return OVERLAPPING", "        if False:\n            return OVERLAPPING",
           "tests/agents/test_claims.py::test_verdicts"),
    Mutant("SB3 continuation rewrites config.json", "rc_agents/sb3.py",
           "        if fresh:\n            write_json(config_path, self._config())", "        if True:\n            write_json(config_path, self._config())",
           "tests/agents/test_sb3.py::test_run_dir_writes_the_agents_run_folder_that_the_report_reads"),
    Mutant("SB3 continuation truncates metrics.jsonl", "rc_agents/sb3.py",
           "self._run_log = RunLogger(self.run_dir)", "self._run_log = RunLogger(self.run_dir, offset=0)",
           "tests/agents/test_sb3.py::test_run_dir_writes_the_agents_run_folder_that_the_report_reads"),
    Mutant("value_range adds a once term's bounds as they are", "rc_envs/spec.py",
           "lo, hi = min(lo, 0.0), max(hi, 0.0)", "lo, hi = lo, hi",
           "tests/test_spec.py"),
    Mutant("headroom measured from 0 instead of the highest fit loss", "rc_agents/curriculum.py",
           "headroom = max(self.highest_fit_loss - self.floor, 0.0)", "headroom = max(-self.floor, 0.0)",
           "tests/agents/test_switch_rules.py"),
    Mutant("the checks a budget leaves counted one short", "rc_agents/config.py",
           "checks = max(iterations - warm, 0)", "checks = max(iterations - warm - 1, 0)",
           "tests/agents/test_switch_rules.py"),
    Mutant("single-file TD3: target noise not in action half-range units", "standalone/rc_td3.py",
           "+ noise * self.actor.action_scale", "+ noise",
           "tests/agents/test_standalone.py"),
    Mutant("single-file TD3: a target moves by a slightly other step", "standalone/rc_td3.py",
           "p_target.lerp_(p, a.tau)", "p_target.lerp_(p, 0.99 * a.tau)",
           "tests/agents/test_standalone.py"),
    Mutant("single-file SAC: the critic loss weighs one twin twice", "standalone/rc_sac.py",
           "F.mse_loss(self.qf1(obs, actions), y) + F", "2 * F.mse_loss(self.qf1(obs, actions), y) + F",
           "tests/agents/test_standalone.py"),
    Mutant("single-file SAC: the alpha loss's target entropy sign flipped", "standalone/rc_sac.py",
           "(logp.detach() + self.target_entropy)", "(logp.detach() - self.target_entropy)",
           "tests/agents/test_standalone.py"),
    Mutant("single-file SAC: headroom without its floor at 0", "standalone/rc_sac.py",
           "max(self.highest + self.v_high, 0.0)", "(self.highest + self.v_high)",
           "tests/agents/test_standalone.py"),
    Mutant("a branch's log keeps the trunk's count below the threshold", "rc_agents/branch.py",
           '"below": curriculum.below,', '"below": record["below"],',
           "tests/agents/test_branch.py"),
    Mutant("a branch loads the trunk's curriculum state", "rc_agents/session.py",
           "if log is None:  # a branch brought", "if True:  # a branch brought",
           "tests/agents/test_branch.py"),
    Mutant("a branch that switches before its branch point is not refused", "rc_agents/branch.py",
           'if curriculum.observe(step, record["fit_loss"]):', 'if curriculum.observe(step, record["fit_loss"]) and False:',
           "tests/agents/test_branch.py"),
    Mutant("a branch may change any flag", "rc_agents/config.py",
           "if name not in free and _as_json", "if False and _as_json",
           "tests/agents/test_branch.py"),
    Mutant("a trunk's folder gives the checkpoint of the switch's own step", "rc_agents/branch.py",
           "if departure is None or k < departure]", "if departure is None or k <= departure]",
           "tests/agents/test_branch.py"),
    Mutant("the sweep branches every seed from seed 1's trunk", "rc_agents/experiments/grid.py",
           "point.seed, point.critic), strict=True)", "1, point.critic), strict=True)",
           "tests/agents/test_sweep_report.py::test_sweep_branches_every_point_from_the_trunk_of_its_seed"),
    Mutant("the sweep lets a point branch from its own run", "rc_agents/experiments/grid.py",
           "if Path(path).resolve() == own.resolve():", "if False:",
           "tests/agents/test_sweep_report.py::test_sweep_rejects_bad_flags_before_anything_starts"),
    Mutant("a checkpoint kept one iteration early", "rc_agents/session.py",
           "if self.step in a.keep_checkpoints:", "if self.step + a.steps_per_iter in a.keep_checkpoints:",
           "tests/agents/test_branch.py"),
]
# fmt: on


def git(*args: str, cwd: Path = ROOT) -> str:
    return subprocess.run(
        ["git", *args], cwd=cwd, check=True, capture_output=True, text=True
    ).stdout


def pytest(tree: Path, tests: list[str], timeout: float, verbose: bool = False) -> tuple[int, str]:
    """Run pytest on ``tests`` in ``tree`` (its code imported, not this checkout's)."""
    env = {**os.environ, "PYTHONPATH": str(tree), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    env["PYOPENGL_PLATFORM"] = env.get("PYOPENGL_PLATFORM", env["MUJOCO_GL"])
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider"]
    cmd += ["--benchmark-disable", *tests]
    try:
        proc = subprocess.run(
            cmd, cwd=tree, env=env, capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired:
        return -1, f"timed out after {timeout:.0f} s"
    lines = (proc.stdout + proc.stderr).strip().splitlines()
    if verbose and proc.returncode != 0:
        print("\n".join(lines[-40:]))
    return proc.returncode, lines[-1] if lines else ""


def check_imports(tree: Path) -> None:
    """The worktree's packages, not this checkout's editable install, must be the ones imported."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    code = "import rc_agents, rc_envs; print(rc_agents.__file__); print(rc_envs.__file__)"
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tree, env=env, check=True, capture_output=True, text=True
    ).stdout.split()
    if not all(Path(p).resolve().is_relative_to(tree.resolve()) for p in out):
        sys.exit(f"mutants: the worktree's packages are not the ones imported: {out}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-k", dest="only", help="run the mutants whose name contains this")
    parser.add_argument("--rev", default="HEAD", help="commit to mutate (default HEAD)")
    parser.add_argument("--list", action="store_true", help="list the mutants and exit")
    parser.add_argument("--no-baseline", action="store_true", help="skip the unmutated run")
    parser.add_argument("--timeout", type=float, default=900, help="seconds per pytest run")
    args = parser.parse_args()
    mutants = [m for m in MUTANTS if not args.only or args.only.lower() in m.name.lower()]
    if args.list:
        for m in mutants:
            print(f"{m.name}\n    {m.file}: {m.old.strip()!r} -> {m.new.strip()!r}\n    {m.tests}")
        return 0
    if not mutants:
        print(f"mutants: none matches {args.only!r}", file=sys.stderr)
        return 2
    tree = Path(tempfile.mkdtemp(prefix="rc-mutants-")) / "tree"
    git("worktree", "add", "--detach", "--quiet", str(tree), args.rev)
    try:
        return run_all(tree, mutants, args)
    finally:
        git("worktree", "remove", "--force", str(tree))
        tree.parent.rmdir()


def run_all(tree: Path, mutants: list[Mutant], args: argparse.Namespace) -> int:
    check_imports(tree)
    print(f"mutants: {len(mutants)} on {git('rev-parse', '--short', args.rev).strip()} in {tree}")
    if not args.no_baseline:
        tests = list(dict.fromkeys(t for m in mutants for t in m.tests.split()))
        t0 = time.perf_counter()
        rc, last = pytest(tree, tests, args.timeout * 2, verbose=True)
        print(f"baseline ({time.perf_counter() - t0:.0f} s): {last}")
        if rc != 0:
            print("mutants: the tests fail without a mutation; fix them first", file=sys.stderr)
            return 2
    survived, broken = [], []
    for m in mutants:
        path = tree / m.file
        original = path.read_text(encoding="utf-8")
        count = original.count(m.old)
        if count != 1:
            print(f"BROKEN    {m.name}: its text occurs {count} times in {m.file}")
            broken.append(m.name)
            continue
        path.write_text(original.replace(m.old, m.new), encoding="utf-8")
        t0 = time.perf_counter()
        try:
            rc, last = pytest(tree, m.tests.split(), args.timeout)
        finally:
            path.write_text(original, encoding="utf-8")
        verdict = {0: "SURVIVED", 1: "killed"}.get(rc, "BROKEN")
        print(f"{verdict:9} {m.name} ({time.perf_counter() - t0:.0f} s): {last}", flush=True)
        if rc == 0:
            survived.append(m.name)
        elif rc != 1:
            broken.append(m.name)
    print(f"mutants: {len(mutants) - len(survived) - len(broken)} killed, "
          f"{len(survived)} survived, {len(broken)} broken")  # fmt: skip
    return 1 if survived else 2 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
