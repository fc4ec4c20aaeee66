"""The paper's tables and figures from a folder of finished runs.

    python -m rc_agents.experiments.report runs/ --out report/
    python -m rc_agents.experiments.report --runs-dir docs/results/runs --out docs/results

Reads every run directory below the runs folder that has ``config.json`` and ``summary.json``
(``metrics.jsonl`` or ``metrics.jsonl.gz`` for the training curves) and writes under ``--out``:

- ``tables/td3_dm.md``, ``tables/sac_dm.md``: the appendix layout, baseline and RC per ``w_c``,
  mean ± std over seeds of ``return_report_last``, the paper's values beside ours;
- ``tables/switch_steps.md``: the auto switch step per task and ``w_c`` (k steps);
- ``tables/robot.md``, ``tables/highway.md``, ``tables/pusht.md``: a task family's return, r_b,
  r_c and success rate per ``w_c``;
- ``tables/claims.md``: every comparison of two configurations of a cell, with n, the bootstrap
  interval of the difference and the verdict (``rc_agents.experiments.claims``);
- ``tables/all_configs.md``: every configuration (static switches, reset ablations, ...);
- ``tables/runs.md``: every run, one row a seed (return, r_b, r_c, success rate, switch step);
- ``tables/aggregate.md``: rliable's IQM and probability of improvement over tasks (needs the
  ``report`` extra);
- ``figures/*.png`` and ``report.md``, which holds the tables and links the figures.

Runs are grouped by every flag except the seed and the flags that cannot change results
(``IGNORED_KEYS``), so runs that differ in anything else (a static switch step, a budget,
``env_kwargs``) are never averaged together (``rc_agents.experiments.grouping``). Tables are
byte-for-byte reproducible from the runs. This module is the command line; the tables are
``tables``'s, the aggregate ``aggregate``'s, the figures ``figures``'s. See docs/report.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import tyro

from rc_agents.experiments.aggregate import aggregate_table
from rc_agents.experiments.claims import claims_table
from rc_agents.experiments.grouping import FAMILY_TITLES, Group, group_runs, load_runs
from rc_agents.experiments.tables import (
    all_configs_table,
    dm_table,
    family_table,
    runs_table,
    switch_rules_table,
    switch_table,
)


@dataclass
class ReportArgs:
    """Flags of the report."""

    runs: Annotated[str | None, tyro.conf.Positional, tyro.conf.arg(metavar="RUNS_DIR")] = None
    """folder holding run directories (each with config.json and summary.json)."""
    runs_dir: str | None = None
    """the same folder, as a flag (runs/ when neither is given)."""
    out: str = "report"
    """write tables/, figures/ and report.md here."""
    figures: bool = True
    """draw the figures (matplotlib)."""
    bootstrap_reps: int = 2000
    """bootstrap replicates of the aggregate CIs."""
    bootstrap_seed: int = 0
    """seed of the bootstrap (fixed: the aggregate table is reproducible)."""
    window: int | None = None
    """recompute every run's last-window means over this many final steps from its metrics
    (default: its summary.json, the last 50k steps unless the run set --summary-window)."""
    quote_in: str | None = None
    """a page that quotes the tables (docs/results/README.md): each table body that it quotes as
    --out held it before this run is replaced by the new body; a table it does not quote is named."""


TABLES = (
    "td3_dm", "sac_dm", "switch_steps", "switch_rules", *FAMILY_TITLES, "aggregate", "claims",
    "all_configs", "runs",
)  # fmt: skip
TITLES = {
    "td3_dm": "RC-TD3 vs TD3 on DM Control",
    "sac_dm": "RC-SAC vs SAC on DM Control",
    "switch_steps": "Switch steps",
    "switch_rules": "Switch rules replayed on the logged fit losses",
    **FAMILY_TITLES,
    "aggregate": "Aggregate over tasks",
    "claims": "Claims: which differences the seeds support",
    "all_configs": "All configurations",
    "runs": "Every run",
}


def build_tables(groups: list[Group], args: ReportArgs) -> dict[str, str]:
    """Every table that the runs have data for, by name; notes what was skipped."""
    out: dict[str, str | None] = {
        "td3_dm": dm_table(groups, "rc_td3"),
        "sac_dm": dm_table(groups, "rc_sac"),
        "switch_steps": switch_table(groups),
        "switch_rules": switch_rules_table(groups),
        **{family: family_table(groups, family) for family in FAMILY_TITLES},
    }
    try:
        import rliable  # noqa: F401
    except ImportError:
        print('note: aggregate skipped: rliable is not installed (pip install -e ".[report]")')
    else:
        out["aggregate"] = aggregate_table(groups, args.bootstrap_reps, args.bootstrap_seed)
    out["claims"] = claims_table(groups)
    out["all_configs"] = all_configs_table(groups)
    out["runs"] = runs_table(groups)
    return {k: v for k, v in out.items() if v is not None}


def _body(table_file: str) -> str:
    """A table file's text without its ``# Title`` line: what a page quotes."""
    return table_file.split("\n", 2)[2].strip()


def requote(page: Path, previous: dict[str, str], written: dict[str, str]) -> None:
    """Replace in ``page`` each table body quoted as ``previous`` held it by its body in
    ``written``; print the tables the page does not quote (new ones: to quote by hand)."""
    text = page.read_text(encoding="utf-8")
    updated, unquoted = text, []
    for name, table in written.items():
        old, new = previous.get(name), table.strip()
        if old is not None and old in updated:
            updated = updated.replace(old, new)
        elif new not in updated:
            unquoted.append(f"tables/{name}.md")
    if updated != text:
        page.write_text(updated, encoding="utf-8")
        print(f"requoted the changed tables in {page}")
    if unquoted:
        print(f"note: {page} does not quote {', '.join(unquoted)}: quote them by hand")


def main(args: ReportArgs) -> dict[str, str]:
    """Write the tables, figures and report.md; returns the tables by name."""
    runs_dir = Path(args.runs or args.runs_dir or "runs")
    if args.window is not None and args.window <= 0:
        raise SystemExit(f"error: --window must be a positive number of steps, got {args.window}")
    runs = load_runs(runs_dir, args.window)
    if not runs:
        raise SystemExit(f"error: no finished runs (summary.json + config.json) under {runs_dir}")
    try:
        groups = group_runs(runs)
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    out = Path(args.out)
    (out / "tables").mkdir(parents=True, exist_ok=True)
    previous = {}  # the table bodies before this run, which --quote-in looks for in the page
    if args.quote_in is not None:
        previous = {p.stem: _body(p.read_text(encoding="utf-8")) for p in out.glob("tables/*.md")}
    written = build_tables(groups, args)
    for name, text in written.items():
        (out / "tables" / f"{name}.md").write_text(f"# {TITLES[name]}\n\n{text}", encoding="utf-8")
    figure_paths: list[Path] = []
    if args.figures:
        from rc_agents.experiments import figures

        figure_paths = figures.draw_all(groups, out / "figures")
    doc = ["# Results\n", f"{len(runs)} runs in {len(groups)} configurations.\n"]
    for name in TABLES:
        if name in written:
            doc.append(f"## {TITLES[name]}\n\n{written[name]}")
    if figure_paths:
        doc.append("## Figures\n")
        doc += [f"![{p.stem}](figures/{p.name})\n" for p in figure_paths]
    (out / "report.md").write_text("\n".join(doc), encoding="utf-8")
    if args.quote_in is not None:
        requote(Path(args.quote_in), previous, written)
    print(f"{len(runs)} runs in {len(groups)} configurations from {runs_dir}")
    print(f"wrote {out / 'report.md'}, tables: {', '.join(written)}")
    if figure_paths:
        print(f"figures: {', '.join(p.name for p in figure_paths)}")
    return written


if __name__ == "__main__":
    main(tyro.cli(ReportArgs))
