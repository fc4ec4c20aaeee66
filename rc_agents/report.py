"""Aggregate finished runs into a table (and optionally a figure) of the paper's headline metric.

    python -m rc_agents.report runs/                      # markdown table to stdout
    python -m rc_agents.report runs/ --out docs/results/table.md --figure docs/results/wc.png

Reads every ``runs/*/summary.json`` (with its ``config.json``), groups runs by algorithm, env,
curriculum (mode and reset ablation) and ``w_c``, and reports over seeds the mean ± std of
``return_report_last`` (the mean report-weight episode return over the last 50k training steps), of
the base return, and the mean switch step.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

GROUP_KEYS = ("algo", "env_id", "curriculum", "reset_on_switch", "w_c")


@dataclass
class ReportArgs:
    """Flags of the report."""

    runs_dir: str = "runs"
    """directory holding run directories (each with summary.json and config.json)."""
    out: str | None = None
    """write the markdown table here as well as to stdout."""
    figure: str | None = None
    """write a figure of return_report_last over w_c per (env, algo, curriculum) here."""


def load_runs(runs_dir: Path) -> list[dict[str, Any]]:
    """Summary plus config of every finished run under ``runs_dir`` (unfinished ones are skipped)."""
    runs = []
    for summary_path in sorted(Path(runs_dir).glob("*/summary.json")):
        config_path = summary_path.with_name("config.json")
        if not config_path.exists():
            continue
        config = json.loads(config_path.read_text())
        summary = json.loads(summary_path.read_text())
        w_c = config["w_c"] if config.get("w_c") is not None else config["reward_spec"]["w_c"]
        runs.append({**summary, **{k: config.get(k) for k in GROUP_KEYS}, "w_c": w_c})
    return runs


def _mean_std(values: list[float]) -> tuple[float, float]:
    mean = sum(values) / len(values)
    var = sum((v - mean) ** 2 for v in values) / (len(values) - 1) if len(values) > 1 else 0.0
    return mean, math.sqrt(var)


def aggregate(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per group of ``GROUP_KEYS``: seeds, mean/std of the headline metric, switch steps."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for run in runs:
        groups[tuple(run.get(k) for k in GROUP_KEYS)].append(run)
    rows = []
    for key, members in sorted(groups.items(), key=lambda kv: tuple(map(str, kv[0]))):
        row: dict[str, Any] = dict(zip(GROUP_KEYS, key, strict=True))
        row["seeds"] = len(members)
        for metric in ("return_report_last", "return_base_last"):
            values = [m[metric] for m in members if m.get(metric) is not None]
            row[metric] = _mean_std(values) if values else None
        switches = [m["switch_step"] for m in members if m.get("switch_step") is not None]
        row["switched"] = len(switches)
        row["switch_step"] = sum(switches) / len(switches) if switches else None
        rows.append(row)
    return rows


def markdown(rows: list[dict[str, Any]]) -> str:
    """The rows as a markdown table."""

    def ms(v):
        return "–" if v is None else f"{v[0]:.1f} ± {v[1]:.1f}"

    lines = [
        "| algo | env | curriculum | reset | w_c | seeds | return (report w_c), last 50k | "
        "base return | switched | mean switch step |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        switch = "–" if r["switch_step"] is None else f"{r['switch_step']:.0f}"
        lines.append(
            f"| {r['algo']} | {r['env_id']} | {r['curriculum']} | {r['reset_on_switch']} | "
            f"{r['w_c']} | {r['seeds']} | {ms(r['return_report_last'])} | "
            f"{ms(r['return_base_last'])} | {r['switched']}/{r['seeds']} | {switch} |"
        )
    return "\n".join(lines) + "\n"


def figure(rows: list[dict[str, Any]], path: Path) -> None:
    """return_report_last over w_c, one line per (env, algo, curriculum, reset)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lines: dict[tuple, list] = defaultdict(list)
    for r in rows:
        if r["return_report_last"] is not None:
            key = (r["env_id"], r["algo"], r["curriculum"], r["reset_on_switch"])
            lines[key].append((r["w_c"], *r["return_report_last"]))
    envs = sorted({k[0] for k in lines})
    fig, axes = plt.subplots(
        1, max(len(envs), 1), figsize=(4.5 * max(len(envs), 1), 3.5), squeeze=False
    )
    for ax, env in zip(axes[0], envs, strict=False):
        for key, points in sorted(lines.items()):
            if key[0] != env:
                continue
            points.sort()
            w, mean, std = zip(*points, strict=True)
            ax.errorbar(w, mean, yerr=std, marker="o", capsize=3, label=" ".join(key[1:]))
        ax.set_title(env, fontsize=9)
        ax.set_xlabel("w_c")
        ax.set_ylabel("return at report w_c (last 50k steps)")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(args: ReportArgs) -> str:
    """Print (and optionally write) the table; returns it."""
    runs = load_runs(Path(args.runs_dir))
    if not runs:
        raise SystemExit(
            f"error: no finished runs (summary.json + config.json) under {args.runs_dir}"
        )
    rows = aggregate(runs)
    table = markdown(rows)
    print(table, end="")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(table)
    if args.figure:
        figure(rows, Path(args.figure))
    return table


if __name__ == "__main__":
    import tyro

    main(tyro.cli(ReportArgs))
