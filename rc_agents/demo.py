"""``make demo``: a short RC-TD3 run with the automatic reward curriculum, then its learning curve.

    python -m rc_agents.demo                      # cartpole-swingup, 30k steps, ~2 minutes on a CPU
    python -m rc_agents.demo --total-timesteps 100000 --switch-threshold -50 --switch-patience 20

Trains RC-TD3 with the paper's settings except the switch rule, scaled down to the short budget:
Gamma = -1.5 and m = 3 instead of the paper's -50 and 20 (on DM Control the fit loss -Q1 only
reaches -50 after a few hundred thousand steps). Prints the switch step and the per-term returns
and writes ``learning_curve.png`` (episode returns over steps, switch marked) into the run directory.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from rc_agents import rc_td3
from rc_agents.runlog import read_metrics


@dataclass
class DemoArgs:
    """Flags of the demo."""

    env_id: str = "rc_envs/cartpole-swingup-v0"
    """a DM Control ID of rc_envs (any env with a RewardSpec works)."""
    w_c: float | None = None
    """constraint weight of the env (default: the env's own, 1.0 on DM Control)."""
    total_timesteps: int = 30_000
    """environment steps of the run."""
    learning_starts: int = 5_000
    """random-action warm-up steps."""
    switch_threshold: float = -1.5
    """Gamma of the automatic switch (the paper uses -50 over runs of millions of steps)."""
    switch_patience: int = 3
    """m of the automatic switch (the paper uses 20)."""
    seed: int = 1
    """run seed."""
    runs_dir: str = "runs"
    """parent directory of the run directory."""
    copy_png_to: str | None = None
    """also write the learning curve to this path (e.g. docs/img/demo_learning_curve.png)."""


def plot(run_dir: Path, out: Path, title: str) -> None:
    """Learning curve of a run: returns at report weights, base return and every term per episode."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    episodes = read_metrics(run_dir, "episode")
    switches = [r["step"] for r in read_metrics(run_dir, "switch")]
    steps = [e["step"] for e in episodes]
    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    ax.plot(steps, [e["return_report"] for e in episodes], "o-", label="return r (report w_c)")
    ax.plot(steps, [e["return_base"] for e in episodes], "s--", label="base return r_b")
    for key in [k for k in episodes[0] if k.startswith("term/")]:
        ax.plot(steps, [e[key] for e in episodes], ":", alpha=0.8, label=f"term {key[5:]}")
    for s in switches:
        ax.axvline(s, color="gray", ls="--", lw=1.5)
        ax.annotate(
            f"switch @ {s}",
            (s, ax.get_ylim()[1]),
            ha="right",
            va="top",
            fontsize=8,
            rotation=90,
            color="gray",
        )
    ax.set_xlabel("environment step")
    ax.set_ylabel("episode return")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)


def main(demo: DemoArgs) -> dict:
    """Run the demo; returns the run's summary."""
    name = f"demo__{demo.env_id.replace('/', '_')}__{demo.seed}__{int(time.time())}"
    args = rc_td3.Args(
        env_id=demo.env_id,
        w_c=demo.w_c,
        total_timesteps=demo.total_timesteps,
        learning_starts=demo.learning_starts,
        switch_threshold=demo.switch_threshold,
        switch_patience=demo.switch_patience,
        seed=demo.seed,
        eval_every=0,
        runs_dir=demo.runs_dir,
        run_name=name,
        summary_window=min(50_000, demo.total_timesteps // 4),
    )
    summary = rc_td3.main(args)
    run_dir = Path(demo.runs_dir) / name
    png = run_dir / "learning_curve.png"
    plot(run_dir, png, f"RC-TD3 on {demo.env_id} (seed {demo.seed})")
    if demo.copy_png_to:
        plot(run_dir, Path(demo.copy_png_to), f"RC-TD3 on {demo.env_id} (seed {demo.seed})")

    last = read_metrics(run_dir, "episode")[-1]
    switch = summary["switch_step"]
    print()
    print(f"run directory: {run_dir}")
    print(f"curriculum switch step: {switch if switch is not None else 'no switch within the run'}")
    print(
        f"per-term returns, mean of the episodes in the last {summary['window']} steps "
        f"({summary['episodes_in_window']} episodes) and of the last episode:"
    )
    rows = [
        ("return (report w_c)", "return_report"),
        ("return (train w_c)", "return"),
        ("base return r_b", "return_base"),
    ]
    rows += [(f"term {k[5:]}", k) for k in last if k.startswith("term/")]
    for label, key in rows:
        print(f"  {label:<22} {summary[key + '_last']:10.2f} {last[key]:10.2f}")
    print(f"learning curve: {png}")
    return summary


if __name__ == "__main__":
    import tyro

    main(tyro.cli(DemoArgs))
