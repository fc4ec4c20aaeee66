"""The claims table: every comparison the results pages state, with what the seeds allow.

In each cell (algo, task, settings, ``w_c``) every configuration is compared with the baseline
(RC vs baseline, a base subset vs the full reward) and every variant of the curriculum with the
paper's RC (a ramp, a static switch, a reset, a decomposed critic vs the hard auto switch). Each
row gives both sides' mean ± sample std over seeds with n, the bootstrap 95 % interval of the
difference of the means (``separation.bootstrap_interval``) and the verdict of
``separation.verdict``: *separated*, *overlapping* or *too few seeds*. The tables' bold marks
follow the same verdict, and tests/test_results.py fails on a bold ± figure in the pages that this
table does not call separated.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Iterator

from rc_agents.experiments import separation
from rc_agents.experiments.grouping import (
    ALGO_NAMES,
    Group,
    Labels,
    Run,
    Stat,
    base_return,
    family_name,
    partitions,
    variant_order,
)
from rc_agents.experiments.tables import markdown_table, num, pm

CLAIM_METRICS: tuple[tuple[str, str | Callable[[Run], float | None], int], ...] = (
    ("return (report w_c)", "return_report_last", 1),
    ("r_b", base_return, 1),
    ("success rate", "success_rate_last", 3),
)
"""(name, summary key or function of a run, decimals) of the compared metrics; a metric is
compared where both sides have it."""


def pairs(labels: Labels, algo: str) -> Iterator[tuple[Group, Group]]:
    """The compared pairs (A, B) of one partition, cell by cell: the baseline against every other
    configuration, then the paper's RC (auto switch, hard, scalar critic, no reset) against every
    other curriculum variant."""
    rc_name = ALGO_NAMES.get(algo, ("", algo))[1]
    cells: dict[tuple, list[Group]] = defaultdict(list)
    for g in labels.groups:
        cells[(g.env_id, labels.context(g), g.w_c)].append(g)
    for key in sorted(cells, key=lambda k: (k[0], k[1], k[2])):
        members = sorted(cells[key], key=lambda g: (variant_order(g), labels.variant(g)))
        baseline = next((g for g in members if g.is_baseline), None)
        rc = next((g for g in members if labels.variant(g) == rc_name), None)
        if baseline is not None:
            yield from ((baseline, g) for g in members if g is not baseline)
        if rc is not None:
            yield from (
                (rc, g)
                for g in members
                if g is not rc and not g.is_baseline and not g.never_switches
            )


def claim_row(
    labels: Labels,
    a: Group,
    b: Group,
    metric: str,
    fn: str | Callable[[Run], float | None],
    digits: int,
) -> list[str]:
    """One comparison of one metric as a table row, or an empty list where a side lacks it."""
    sa, sb = a.stat(fn), b.stat(fn)
    if sa is None or sb is None:
        return []
    diff = num(sb.mean - sa.mean, digits)
    if min(sa.n, sb.n) > 1:
        low, high = separation.bootstrap_interval(sa.values, sb.values)
        diff += f" [{num(low, digits)}, {num(high, digits)}]"
    task = f"{a.task} ({labels.context(a)})" if labels.context(a) else a.task
    return [
        task,
        f"{a.w_c:g}",
        metric,
        labels.variant(a),
        side(sa, digits),
        labels.variant(b),
        side(sb, digits),
        diff,
        separation.verdict(sa, sb),
    ]


def side(stat: Stat, digits: int) -> str:
    """``mean ± std (n=k)``, the mean alone for one seed."""
    text = num(stat.mean, digits) if stat.n < 2 else pm(stat.mean, stat.std, digits)
    return f"{text} (n={stat.n})"


def claims_table(groups: list[Group]) -> str | None:
    """Every comparison of the runs, per algo and family (see the module's docstring), or None
    where no configuration has another to be compared with."""
    sections = []
    for (algo, family), labels in partitions(groups).items():
        rows = []
        for a, b in pairs(labels, algo):
            for metric, fn, digits in CLAIM_METRICS:
                row = claim_row(labels, a, b, metric, fn, digits)
                if row:
                    rows.append(row)
        if rows:
            rc_name = ALGO_NAMES.get(algo, ("", algo))[1]
            header = ["task", "w_c", "metric", "A", "A: mean ± std", "B", "B: mean ± std"]
            header += ["B − A [95 % CI]", "verdict"]
            sections.append(
                f"### {rc_name}, {family_name(family)}\n\n" + markdown_table(header, rows)
            )
    if not sections:
        return None
    return (
        f"Each comparison of two configurations of a cell: mean ± sample std (n − 1) over seeds "
        f"of each run's mean over its last-window episodes, n seeds a side; B − A with the "
        f"percentile bootstrap 95 % interval of the difference of the means (seeds resampled "
        f"within each side, {separation.BOOTSTRAP_REPS} replicates, seed 0; none with one seed "
        f"a side). *separated*: "
        f"{separation.MIN_SEEDS}+ seeds a side, the ±std bands apart and the interval clear of 0; "
        f"*too few seeds*: a side has fewer than {separation.MIN_SEEDS}; *overlapping* otherwise. "
        f"r_b is the base group alone, whatever the phase-0 subset.\n\n" + "\n".join(sections)
    )
