"""The report's tables as markdown, from grouped runs (``rc_agents.experiments.grouping``).

- ``dm_table``: the appendix layout (tab:td3_dm / tab:sac_dm), baseline and RC per ``w_c``, mean ±
  std over seeds of ``return_report_last``, the paper's values beside ours;
- ``switch_table``: the auto switch step per task and ``w_c`` (k steps), with the paper's;
- ``switch_rules_table``: every auto rule replayed on the logged fit losses
  (``rc_agents.experiments.switch_replay``);
- ``family_table``: a task family's return, r_b, r_c and success rate per ``w_c`` (robot, highway,
  PushT);
- ``all_configs_table``: every configuration (static switches, reset ablations, ...);
- ``runs_table``: every run, one row a seed.

Each returns the table with its caption, or None where the runs have no data for it. The
aggregate over tasks (rliable) is ``rc_agents.experiments.aggregate``'s.
"""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Iterable, Iterator

from rc_agents.experiments import paper_results, separation, switch_replay
from rc_agents.experiments.grouping import (
    ALGO_NAMES,
    FAMILY_METRICS,
    MISSING,
    Comparison,
    Group,
    Labels,
    Run,
    Stat,
    base_return,
    comparisons,
    constraint_return,
    family_name,
    k_steps,
    partitions,
    show_value,
    task_name,
    variant_order,
)


def num(x: float, digits: int = 0) -> str:
    """Fixed-point ``x`` without a negative zero."""
    return f"{round(x, digits) + 0.0:.{digits}f}"


def pm(mean: float, std: float, digits: int = 0) -> str:
    """``mean ± std`` in fixed point."""
    return f"{num(mean, digits)} ± {num(std, digits)}"


def cell(stat: Stat | None, digits: int = 0, n: int | None = None) -> str:
    """``mean ± std`` (the mean alone for one seed), with ``(n=k)`` where the seed count is not
    ``n``."""
    if stat is None:
        return MISSING
    text = num(stat.mean, digits) if stat.n < 2 else pm(stat.mean, stat.std, digits)
    return text if n is None or stat.n == n else f"{text} (n={stat.n})"


def marks(a: Stat | None, b: Stat | None) -> tuple[str, str]:
    """The paper's marks of two cells: ``u`` on the higher mean, ``b`` (instead) where the two
    are separated (``separation.verdict``: 3+ seeds a side, the ±std bands apart and, with the
    seeds' values, the bootstrap interval of the difference clear of 0); ``""`` otherwise and on
    ties."""
    if a is None or b is None or a.mean == b.mean:
        return "", ""
    mark = "b" if separation.verdict(a, b) == separation.SEPARATED else "u"
    return (mark, "") if a.mean > b.mean else ("", mark)


def marked(text: str, mark: str) -> str:
    """Markdown of a mark: bold or underlined."""
    return {"b": f"**{text}**", "u": f"<u>{text}</u>"}.get(mark, text)


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _common_n(groups: Iterable[Group | None]) -> int | None:
    counts = [len(g.runs) for g in groups if g is not None]
    return max(set(counts), key=lambda c: (counts.count(c), c)) if counts else None


def _report_w_c(groups: Iterable[Group]) -> str:
    return " / ".join(sorted({show_value(g.spec.get("report_w_c", MISSING)) for g in groups}))


def _window(groups: Iterable[Group]) -> str:
    windows = sorted({int(g.settings.get("summary_window", 50_000)) for g in groups})
    return " / ".join(k_steps(w) for w in windows)


def dm_table(groups: list[Group], algo: str) -> str | None:
    """The appendix table of ``algo`` on DM Control (tab:td3_dm / tab:sac_dm), or None where no
    task has a baseline run (a folder of curriculum variants alone compares nothing here)."""
    comps = [c for c in comparisons(groups) if c.algo == algo and c.family == "dmc"]
    if not any(c.baseline is not None for c in comps):
        return None
    base_name, rc_name = ALGO_NAMES.get(algo, ("baseline", algo))
    paper = paper_results.DM_RETURNS.get(algo, {})
    paper_wcs = {w for cells in paper.values() for w in cells}
    w_cs = sorted({c.w_c for c in comps})
    n = _common_n(g for c in comps for g in (c.baseline, c.rc))
    header = ["task"]
    for w in w_cs:
        header += [f"{base_name} w_c={w:g}", f"{rc_name} w_c={w:g}"]
        if w in paper_wcs:
            header += [f"paper {base_name} w_c={w:g}", f"paper {rc_name} w_c={w:g}"]
    by_row: dict[tuple[str, str], dict[float, Comparison]] = defaultdict(dict)
    for c in comps:
        by_row[(c.row, c.task)][c.w_c] = c
    rows = []
    for (row_name, task), per_wc in sorted(by_row.items()):
        row = [row_name]
        for w in w_cs:
            c = per_wc.get(w)
            b = c.baseline.stat("return_report_last") if c and c.baseline else None
            r = c.rc.stat("return_report_last") if c and c.rc else None
            mb, mr = marks(b, r)
            row += [marked(cell(b, 0, n), mb), marked(cell(r, 0, n), mr)]
            if w in paper_wcs:
                cells = paper.get(task, {}).get(w)
                if cells is None:
                    row += [MISSING, MISSING]
                else:
                    pb, pr = (Stat(m, s, paper_results.SEEDS) for m, s in cells)
                    mb, mr = marks(pb, pr)
                    row += [marked(cell(pb), mb), marked(cell(pr), mr)]
        rows.append(row)
    all_groups = [g for c in comps for g in (c.baseline, c.rc) if g is not None]
    return (
        f"Episode return at the report weight w_c = {_report_w_c(all_groups)} by training w_c: "
        f"mean ± std over seeds "
        f"({n} per cell unless marked n=) of each run's mean over the episodes that ended in its "
        f"last {_window(all_groups)} steps. <u>Underlined</u>: the higher mean; **bold**: "
        f"separated in the claims table (3+ seeds a side, the ±std bands apart, the bootstrap "
        f"interval of the difference clear of 0; the paper's values by their bands). Paper: "
        f"its appendix table ({paper_results.SEEDS} seeds, 2M steps).\n\n"
        + markdown_table(header, rows)
    )


def switch_mark(switched: int, seeds: int) -> str:
    """The paper's marks of seeds that switched: none if all, * 3/4, † 2/4, else ``(k/n)``."""
    if switched == seeds:
        return ""
    return {(3, 4): " *", (2, 4): " †"}.get((switched, seeds), f" ({switched}/{seeds})")


def switch_cell(steps: list[float], seeds: int, by_deadline: int = 0) -> str:
    """Mean ± std of the switch steps in k steps, with the mark of how many seeds switched and
    how many of them only at their deadline."""
    if not steps:
        return f"never (0/{seeds})"
    stat = Stat.of(s / 1000 for s in steps)
    assert stat is not None
    digits = 0 if all(s % 1000 == 0 for s in steps) else 1  # 2250: "2.2", not "2"
    deadline = f" ({by_deadline} at the deadline)" if by_deadline else ""
    return cell(stat, digits) + switch_mark(len(steps), seeds) + deadline


def why_no_switch(run: Run) -> str:
    """Why an auto run never switched: the notes its config recorded at start (checks that could
    never pass), else where its last check stood against its threshold."""
    config = json.loads((run.path / "config.json").read_text(encoding="utf-8"))
    if config.get("notes"):
        return "; ".join(config["notes"])
    checks = [r for r in run.metrics("iteration") if r.get("fit_loss") is not None]
    if not checks:
        return "no check was offered a fit loss"
    last, patience = checks[-1], run.settings.get("switch_patience", 20)
    threshold = last.get("threshold")
    against = "" if threshold is None else f" against Γ = {threshold:.4g}"
    return (
        f"its rule did not fire: at the last check J = {last['fit_loss']:.4g}{against}, "
        f"{last.get('below', 0)} of {patience} consecutive checks below"
    )


def switch_table(groups: list[Group]) -> str | None:
    """Auto switch steps per algo, task and w_c (tab:autoswitch), or None without auto runs."""
    sections, with_paper = [], False
    for (algo, family), labels in partitions(groups).items():
        rc = [g for g in labels.groups if g.is_rc]
        if not rc:
            continue
        _, rc_name = ALGO_NAMES.get(algo, ("", algo))
        paper = paper_results.SWITCH_STEPS_K.get(algo, {}) if family == "dmc" else {}
        with_paper = with_paper or bool(paper)
        w_cs = sorted({g.w_c for g in rc})
        header = ["task"]
        for w in w_cs:
            header += [f"w_c={w:g}"] + ([f"paper w_c={w:g}"] if paper else [])
        by_row: dict[tuple[str, str], dict[float, Group]] = defaultdict(dict)
        for g in rc:
            by_row[(labels.row(g), g.task)][g.w_c] = g
        rows = []
        for (row_name, task), per_wc in sorted(by_row.items()):
            row = [row_name]
            for w in w_cs:
                g = per_wc.get(w)
                row.append(
                    MISSING
                    if g is None
                    else switch_cell(g.switch_steps(), len(g.runs), g.deadline_switches())
                )
                if paper:
                    p = paper.get(task, {}).get(w)
                    mark = "" if p is None else switch_mark(p[2], paper_results.SEEDS)
                    row.append(MISSING if p is None else pm(p[0], p[1]) + mark)
            rows.append(row)
        unswitched = [
            f"- `{run.path.name}`: {why_no_switch(run)}"
            for g in rc
            for run in g.runs
            if run.summary.get("switch_step") is None
        ]
        why = "\nNever switched:\n\n" + "\n".join(unswitched) + "\n" if unswitched else ""
        sections.append(
            f"### {rc_name}, {family_name(family)}: switch step [k steps]\n\n"
            + markdown_table(header, rows)
            + why
        )
    if not sections:
        return None
    return (
        "Env step of the automatic switch to the full reward, mean ± std over the seeds that "
        "switched; * = 3 of 4 seeds switched, † = 2 of 4, (k/n) otherwise."
        + (" Paper: its switch-step table (DM Control)." if with_paper else "")
        + "\n\n"
        + "\n".join(sections)
    )


def configurations(groups: list[Group]) -> Iterator[tuple[Labels, Group]]:
    """Every group with its partition's labels, in the order of the configuration tables: by
    algo and family, then task, settings, ``w_c`` and variant."""
    for labels in partitions(groups).values():
        for g in sorted(
            labels.groups,
            key=lambda g: (g.env_id, labels.context(g), g.w_c, variant_order(g), labels.variant(g)),
        ):
            yield labels, g


def all_configs_table(groups: list[Group]) -> str:
    """Every configuration, one row each (static switches, resets, budgets, env kwargs...)."""
    rows = []
    for labels, g in configurations(groups):
        norm = g.normalised()
        switched = g.switch_steps()
        rows.append(
            [
                g.algo,
                g.task,
                labels.context(g) or MISSING,
                f"{g.w_c:g}",
                labels.variant(g),
                str(len(g.runs)),
                cell(g.stat("return_report_last"), 1, len(g.runs)),
                cell(g.stat("return_base_last"), 1, len(g.runs)),
                cell(g.stat(norm), 3, len(g.runs)) if norm else MISSING,
                MISSING if g.is_baseline else f"{len(switched)}/{len(g.runs)}",
                cell(Stat.of(s / 1000 for s in switched), 1),
            ]
        )
    header = ["algo", "task", "settings", "w_c", "variant", "seeds", "return (report w_c)"]
    header += ["phase-0 return", "normalised", "switched", "switch step [k]"]
    return (
        f"Every configuration of the runs (one row each; seeds averaged, nothing else): "
        f"mean ± sample std over seeds of the last-{_window(groups)}-steps means. *settings*: the "
        f"flags that tell the configurations of an algorithm apart. *phase-0 return*: the return "
        f"of the reward phase 0 trains on — r_b, plus w_c times the subset's terms where phase 0 "
        f"trains on a subset (r_gpv, ...); r_b alone is in the family and runs tables.\n\n"
        + markdown_table(header, rows)
    )


def runs_table(groups: list[Group]) -> str:
    """Every run, one row each, in the order of the configurations table: the per-seed numbers
    behind its means (the success rate where the runs report one)."""
    with_success = any(
        r.summary.get("success_rate_last") is not None for g in groups for r in g.runs
    )
    rows = []
    for labels, g in configurations(groups):
        for run in g.runs:
            switch = run.summary.get("switch_step")
            row = [
                g.algo,
                g.task,
                labels.context(g) or MISSING,
                f"{g.w_c:g}",
                labels.variant(g),
                MISSING if run.seed is None else str(run.seed),
                *(
                    MISSING if v is None else num(v, 1)
                    for v in (
                        run.summary.get("return_report_last"),
                        base_return(run),
                        constraint_return(run),
                    )
                ),
            ]
            if with_success:
                rate = run.summary.get("success_rate_last")
                row.append(MISSING if rate is None else num(rate, 3))
            row.append(MISSING if switch is None else num(switch / 1000, 1))
            rows.append(row)
    header = ["algo", "task", "settings", "w_c", "variant", "seed", "return (report w_c)", "r_b"]
    header += ["r_c"] + (["success rate"] if with_success else []) + ["switch step [k]"]
    return (
        f"Every run (one row each): its means over the episodes that ended in its last {_window(groups)} "
        f"steps; r_b and r_c are the base and constraint returns (r_c before w_c).\n\n"
        + markdown_table(header, rows)
    )


def weighted_sum_text(weights: dict[str, float]) -> str:
    """``{"goal": 1, "progress": 0.25}`` -> ``goal + 0.25 progress``."""
    return " + ".join(name if w == 1 else f"{w:g} {name}" for name, w in weights.items())


def group_text(groups: list[Group], group: str) -> str:
    """The spec group (``base`` or ``constraint``) of ``groups`` as a weighted sum; per task
    (``task: ...; task: ...``) where the tasks' specs differ, as highway's and racetrack's do."""
    per_task = {g.task: weighted_sum_text(g.spec.get(group, {})) for g in groups}
    if len(set(per_task.values())) == 1:
        return next(iter(per_task.values()))
    return "; ".join(f"{task}: {text}" for task, text in sorted(per_task.items()))


def robot_switch_rows(labels: Labels, algo: str) -> list[list[str]]:
    """The auto switch step of an algo's RC groups pooled over w_c (per :meth:`Labels.qualifier`:
    differing settings, phases and switch rule), with the paper's robot value beside it."""
    by_context: dict[str, list[float]] = defaultdict(list)
    for g in labels.groups:
        if g.is_rc:
            by_context[labels.qualifier(g)] += [s / 1000 for s in g.switch_steps()]
    paper = paper_results.ROBOT_SWITCH_STEPS_K.get(algo)
    rows = []
    for context, steps in sorted(by_context.items()):
        if steps:
            name = ALGO_NAMES.get(algo, ("", algo))[1] + (f" ({context})" if context else "")
            rows.append([name, cell(Stat.of(steps)), MISSING if paper is None else pm(*paper)])
    return rows


def family_table(groups: list[Group], family: str) -> str | None:
    """One task family per algo, variant and w_c: the return at the report weight, r_b, r_c and
    the success rate (for the robot, the paper's robot figure as numbers, and its switch steps)."""
    rows, pooled, members = [], [], []
    for (algo, fam), labels in partitions(groups).items():
        if fam != family:
            continue
        members += labels.groups
        for g in sorted(
            labels.groups,
            key=lambda g: (g.task, labels.context(g), variant_order(g), labels.variant(g), g.w_c),
        ):
            n, norm = len(g.runs), g.normalised()
            row = [g.task, labels.variant(g), labels.context(g) or MISSING, f"{g.w_c:g}", str(n)]
            row += [cell(g.stat(metric), digits, n) for _, metric, digits in FAMILY_METRICS]
            row.append(cell(g.stat(norm), 3, n) if norm else MISSING)
            row.append(switch_cell(g.switch_steps(), n) if g.curriculum == "auto" else MISSING)
            rows.append(row)
        if family == "robot":
            pooled += robot_switch_rows(labels, algo)
    if not rows:
        return None
    header = ["task", "variant", "settings", "w_c", "seeds"]
    header += [name for name, _, _ in FAMILY_METRICS]
    header += ["normalised", "switch step [k]"]
    text = (
        f"Mean ± std over seeds of each run's means over its last {_window(members)} steps: the "
        f"return at the report weight w_c = {_report_w_c(members)}, r_b = the base group alone "
        f"({group_text(members, 'base')}), r_c = the constraint terms "
        f"({group_text(members, 'constraint')}, before w_c), the success rate.\n\n"
        + markdown_table(header, rows)
    )
    if pooled:
        text += "\nAuto switch step over all w_c [k steps]:\n\n"
        text += markdown_table(["algo", "ours", "paper"], pooled)
    return text


def switch_rules_table(groups: list[Group]) -> str | None:
    """When each auto rule would have fired on every run that trained on r_b first
    (``rc_agents.experiments.switch_replay``)."""
    logged = [
        switch_replay.LoggedRun(
            name=run.path.name,
            algo=run.algo,
            family=run.family,
            task=task_name(str(run.settings["env_id"])),
            seed=run.seed,
            settings=run.settings,
            spec=run.spec,
            iterations=run.metrics("iteration"),
        )  # fmt: skip
        for g in groups
        if not g.is_baseline
        for run in g.runs
    ]
    return switch_replay.replay_table(logged)
