"""``make demo``: TD3 and RC-TD3 side by side, live, next to the committed full-budget result.

    python -m rc_agents.experiments.demo    # cartpole-swingup, 40k steps: ~3 min on 2 idle cores
    python -m rc_agents.experiments.demo --env-id rc_envs/finger-spin-v0 --total-timesteps 60000

Runs the baseline (``--curriculum off``: the full reward from the start) and RC-TD3 (the automatic
switch with the paper's Gamma and m, nothing scaled down) at the same time, one process per core, on
the same seed and at w_c = 1, then prints their per-term returns side by side and writes
``demo.png``: the live runs' base return r_b and action term per episode, and beside them the
training curves of the committed reproduction runs (``docs/results/runs``, the full budget, several
seeds) of ``--committed-env``, labelled as such.

A few minutes are far too few for the paper's switch (on DM Control it comes after a few hundred
thousand steps), so live RC-TD3 is still in phase 0, training on r_b alone, and its return at
w_c = 1 is the lower one. What the live runs show is the start of the paper's story: TD3 on the full
reward shrinks its actions within a few thousand steps and gives up the task (on cartpole-swingup
its base return drops to about 0), while RC-TD3 learns the task first. The committed curves show how
the full-budget runs go on after the switch.

The demo is experiment tooling: it starts the agents as commands (``rc_agents.experiments.grid``)
and draws with the report's code (``grouping``, ``figures``), so it lives in this wing.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from tqdm import tqdm

from rc_agents.experiments.figures import curve
from rc_agents.experiments.grid import SweepArgs, check, commands
from rc_agents.experiments.grouping import group_runs, load_runs, partitions
from rc_agents.runlog import read_metrics

ROOT = Path(__file__).resolve().parents[2]
LABELS = {"off": "TD3 (full reward from the start)", "auto": "RC-TD3 (curriculum, auto switch)"}
DESCRIPTIONS = {"TD3": "full reward from the start", "RC-TD3": "curriculum, auto switch"}
"""what the committed runs' plain variant names mean, beside them in the legend."""


@dataclass
class DemoArgs:
    """Flags of the demo."""

    env_id: str = "rc_envs/cartpole-swingup-v0"
    """the live runs' task: any rc_envs ID with an action term."""
    total_timesteps: int = 40_000
    """environment steps of each live run (10k of them random warm-up; a quarter of shorter
    budgets)."""
    seed: int = 1
    """seed of both live runs."""
    runs_dir: str = "runs"
    """parent directory of the demo's run directories."""
    committed_env: str = "rc_envs/finger-spin-v0"
    """the task whose committed full-budget runs are drawn beside the live ones."""
    results_dir: str = str(ROOT / "docs" / "results" / "runs")
    """the committed runs (docs/results/runs)."""
    copy_png_to: str | None = None
    """also write the figure to this path (e.g. docs/img/demo.png)."""


def live_runs(demo: DemoArgs, runs_dir: Path) -> dict[str, Path]:
    """Run baseline and RC-TD3 in parallel with a progress bar over both; their run dirs."""
    grid = SweepArgs(
        algos=["rc_td3"], envs=[demo.env_id], w_c=[1.0], seeds=[demo.seed],
        curricula=["off", "auto"], total_timesteps=demo.total_timesteps, runs_dir=str(runs_dir),
        extra="--no-progress --eval-every 0 --summary-window 10000 "
        f"--learning-starts {min(10_000, demo.total_timesteps // 4)}",
    )  # fmt: skip
    check(grid)
    runs_dir.mkdir(parents=True, exist_ok=True)
    procs, dirs = {}, {}
    for name, argv in commands(grid):
        mode = argv[argv.index("--curriculum") + 1]
        log = open(runs_dir / f"{name}.log", "w", encoding="utf-8")  # noqa: SIM115 (closed below)
        procs[mode] = (subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT), log)
        dirs[mode] = runs_dir / name
    bar = tqdm(total=2 * demo.total_timesteps, unit="step", desc="TD3 and RC-TD3")
    while any(p.poll() is None for p, _ in procs.values()):
        time.sleep(1.0)
        bar.n = sum(last_step(d) for d in dirs.values())
        bar.refresh()
    bar.n = sum(last_step(d) for d in dirs.values())
    bar.close()
    for mode, (proc, log) in procs.items():
        log.close()
        if proc.returncode != 0:
            sys.exit(f"error: the {mode} run failed; see {log.name}")
    return dirs


def last_step(run_dir: Path) -> int:
    """The env step of the newest record in a (running) run's metrics.jsonl."""
    path = run_dir / "metrics.jsonl"
    if not path.exists():
        return 0
    with open(path, "rb") as f:
        lines = f.read()[-4096:].splitlines()
    for line in reversed(lines):
        try:
            return int(json.loads(line)["step"])
        except (ValueError, KeyError):
            continue
    return 0


def print_table(dirs: dict[str, Path]) -> None:
    """Per-term returns of the last window's episodes, baseline and RC side by side, opened by
    where RC-TD3's curriculum stands (why it is below TD3 where it is still in phase 0)."""
    summaries = {m: json.loads((d / "summary.json").read_text()) for m, d in dirs.items()}
    rc = read_metrics(dirs["auto"], "iteration")[-1]
    config = json.loads((dirs["auto"] / "config.json").read_text())
    threshold, patience = config["switch_threshold"], config["switch_patience"]
    fit = "none yet (warm-up)" if rc["fit_loss"] is None else f"{rc['fit_loss']:.1f}"
    switch = summaries["auto"].get("switch_step")
    if switch is None:
        print(
            f"\nRC-TD3 is still in phase 0: it trains on r_b alone until its fit loss J stays "
            f"below Γ = {threshold} for {patience} checks (J is {fit} now), which on DM Control "
            f"takes a few hundred thousand steps. So at the report weight, which charges the "
            f"action cost it has not been asked to save yet, it ends below TD3 here; its r_b "
            f"shows what phase 0 learned, and the committed curves in the figure show what the "
            f"full-budget runs do after the switch."
        )
    else:
        print(f"\nRC-TD3 switched to the full reward at step {switch} (J below Γ = {threshold}).")
    rows = [
        ("return r at report w_c = 1", "return_report_last"),
        ("base return r_b", "return_base_last"),
    ]
    rows += [(f"term {k[5:-5]}", k) for k in summaries["off"] if k.startswith("term/")]
    window = summaries["off"]["window"]
    print(f"\nmean over the episodes of the last {window} steps:")
    print(f"  {'':<28}{'TD3':>10}{'RC-TD3':>10}")
    for label, key in rows:
        print(f"  {label:<28}{summaries['off'][key]:>10.1f}{summaries['auto'][key]:>10.1f}")


def committed_curves(results_dir: Path, env_id: str) -> list[tuple[str, object, int]]:
    """``(label, Curve, seeds)`` of the committed TD3 and RC-TD3 runs of ``env_id`` at w_c = 1,
    one per variant (the auto switch, a ramp, ...), each labelled by the report's variant name."""
    if not results_dir.is_dir():
        return []
    runs = load_runs(results_dir)
    runs = [r for r in runs if r.settings.get("env_id") == env_id and r.algo == "rc_td3"]
    out = []
    for labels in partitions(group_runs(runs)).values():
        for group in labels.groups:
            if group.w_c == 1.0 and (group.is_rc or group.is_baseline):
                c = curve(group)
                if c is not None:
                    name = labels.variant(group)
                    label = f"{name} ({DESCRIPTIONS[name]})" if name in DESCRIPTIONS else name
                    out.append((label, c, len(group.runs)))
    return sorted(out, key=lambda item: item[0])


def plot(demo: DemoArgs, dirs: dict[str, Path], out: Path) -> None:
    """Live r_b and action term per episode, and the committed full-budget curves."""
    fig = Figure(figsize=(15, 4))
    ax_base, ax_action, ax_committed = fig.subplots(1, 3)
    for i, mode in enumerate(("off", "auto")):
        episodes = read_metrics(dirs[mode], "episode")
        k = np.array([e["step"] for e in episodes]) / 1000
        ax_base.plot(k, [e["return_base"] for e in episodes], "o-", ms=3, color=f"C{i}")
        ax_action.plot(k, [e["term/action"] for e in episodes], "o-", ms=3, color=f"C{i}")
        ax_base.plot([], [], color=f"C{i}", label=LABELS[mode])
    ax_base.set_title(f"live, this machine: base return r_b (seed {demo.seed})", fontsize=9)
    ax_action.set_title("live: action term -||a||_1/d summed over the episode", fontsize=9)
    ax_base.legend(fontsize=7)
    curves = committed_curves(Path(demo.results_dir), demo.committed_env)
    for i, (label, c, seeds) in enumerate(curves):
        color = "C0" if label.startswith("TD3") else f"C{1 + i}"
        ax_committed.plot(c.steps / 1000, c.median, color=color, label=f"{label}, seeds: {seeds}")
        ax_committed.fill_between(c.steps / 1000, c.q25, c.q75, color=color, alpha=0.2, lw=0)
        for s in c.switches:
            ax_committed.axvline(s / 1000, color=color, ls="--", lw=0.8, alpha=0.7, zorder=i)
    if curves:
        ax_committed.set_title(
            f"committed: {demo.committed_env}, return at w_c = 1\n"
            "(50k-step running mean, median and IQR; dashed: switches)",
            fontsize=9,
        )
        ax_committed.legend(fontsize=7)
    else:
        ax_committed.text(0.5, 0.5, f"no committed runs of\n{demo.committed_env}", ha="center")
    for ax in (ax_base, ax_action, ax_committed):
        ax.set_xlabel("env steps [k]", fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(f"live: {demo.env_id}, action penalty at w_c = 1, TD3 vs RC-TD3", fontsize=10)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)


def main(demo: DemoArgs) -> dict[str, Path]:
    """Run the demo; returns the two live run directories."""
    runs_dir = Path(demo.runs_dir) / f"demo-{demo.env_id.replace('/', '_')}-{int(time.time())}"
    dirs = live_runs(demo, runs_dir)
    print_table(dirs)
    png = runs_dir / "demo.png"
    plot(demo, dirs, png)
    if demo.copy_png_to:
        plot(demo, dirs, Path(demo.copy_png_to))
    print(f"figure: {png}")
    return dirs


if __name__ == "__main__":
    import tyro

    main(tyro.cli(DemoArgs))
