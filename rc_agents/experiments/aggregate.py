"""rliable's aggregates over tasks: the interquartile mean of normalised returns and the
probability that RC beats the baseline, with stratified-bootstrap CIs (the ``report`` extra).

Scores are ``rc_agents.experiments.scores``'s normalised returns at the report weight, one matrix
(runs x tasks) per side of the complete baseline / RC comparisons (``score_matrices``);
``aggregate_table`` is the report's ``tables/aggregate.md``.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from typing import Any

import numpy as np

from rc_agents.experiments.grouping import (
    ALGO_NAMES,
    MISSING,
    Comparison,
    Group,
    comparisons,
    family_name,
)
from rc_agents.experiments.tables import markdown_table, num


def probability_of_improvement(scores_x: np.ndarray, scores_y: np.ndarray) -> float:
    """P(X > Y) per task (ties count half), averaged over tasks: rliable's
    ``metrics.probability_of_improvement`` (Mann-Whitney U / (n_x n_y)) without a scipy call per
    task, so that thousands of bootstrap replicates take a second.
    """
    x, y = scores_x[:, None, :], scores_y[None, :, :]
    per_task = np.mean((x > y) + 0.5 * (x == y), axis=(0, 1))
    return float(np.mean(per_task))


@dataclass(frozen=True)
class Aggregate:
    """rliable estimates over tasks: point value and 95% CI of each."""

    iqm_baseline: tuple[float, float, float]
    iqm_rc: tuple[float, float, float]
    improvement: tuple[float, float, float]
    """probability that RC scores higher than the baseline on a task, averaged over tasks."""


def aggregate(baseline: np.ndarray, rc: np.ndarray, reps: int = 2000, seed: int = 0) -> Aggregate:
    """IQM of both score matrices (runs x tasks) and P(RC > baseline), stratified bootstrap CIs.

    Deterministic for a given ``seed``. Needs the ``report`` extra (rliable).
    """
    from rliable import library as rly
    from rliable import metrics

    def iqm(scores: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(scores)])

    # rliable draws its resamples from numpy's global RNG (np.random.choice), whatever
    # random_state says: seed it for each estimate and restore it afterwards.
    state = np.random.get_state()  # noqa: NPY002
    try:
        np.random.seed(seed)  # noqa: NPY002
        points, cis = rly.get_interval_estimates({"baseline": baseline, "rc": rc}, iqm, reps=reps)
        np.random.seed(seed)  # noqa: NPY002
        p_point, p_ci = rly.get_interval_estimates(
            {"rc>baseline": (rc, baseline)}, probability_of_improvement, reps=reps
        )
    finally:
        np.random.set_state(state)  # noqa: NPY002

    def triple(point: Any, ci: Any) -> tuple[float, float, float]:
        ci = np.asarray(ci, dtype=np.float64).reshape(-1)
        return float(np.asarray(point).reshape(-1)[0]), float(ci[0]), float(ci[-1])

    return Aggregate(
        iqm_baseline=triple(points["baseline"], cis["baseline"]),
        iqm_rc=triple(points["rc"], cis["rc"]),
        improvement=triple(p_point["rc>baseline"], p_ci["rc>baseline"]),
    )


def score_matrices(comps: list[Comparison]) -> tuple[np.ndarray, np.ndarray] | None:
    """Normalised scores (seeds x tasks) of the baselines and RCs of complete comparisons.

    Each matrix keeps the lowest seed count over the tasks (runs sorted by seed), since rliable
    needs one number of runs per task. None if a score is undefined, nothing is complete or a side
    keeps a single run (a bootstrap of one run per task has no spread to give an interval).
    """
    complete = [c for c in comps if c.baseline is not None and c.rc is not None]
    columns: tuple[list[list[float]], list[list[float]]] = ([], [])
    for c in complete:
        for side, group in zip(columns, (c.baseline, c.rc), strict=True):
            assert group is not None
            norm = group.normalised()
            if norm is None:
                return None
            side.append(group.values(norm))
    if not complete or not all(all(col) for col in columns):
        return None
    base, rc = (np.array([col[: min(map(len, cols))] for col in cols]).T for cols in columns)
    if min(len(base), len(rc)) < 2:
        return None
    return base, rc


def aggregate_table(groups: list[Group], reps: int, seed: int) -> str | None:
    """rliable's IQM and probability of improvement over tasks per algo, family and w_c."""
    sets: dict[tuple, list[Comparison]] = defaultdict(list)
    for c in comparisons(groups):
        sets[(c.algo, family_name(c.family), c.context, c.rc_label, c.w_c)].append(c)
    rows = []
    for (algo, family, context, rc_label, w_c), comps in sorted(sets.items()):
        matrices = score_matrices(comps)
        if matrices is None:
            continue
        agg = aggregate(*matrices, reps=reps, seed=seed)
        base_name, rc_name = ALGO_NAMES.get(algo, ("baseline", algo))
        rows.append(
            [
                family,
                f"{rc_name} vs {base_name}",
                "; ".join(x for x in (context, rc_label) if x) or MISSING,
                f"{w_c:g}",
                str(matrices[0].shape[1]),
                f"{matrices[0].shape[0]} / {matrices[1].shape[0]}",
                *(_ci(v) for v in (agg.iqm_baseline, agg.iqm_rc, agg.improvement)),
            ]
        )
    if not rows:
        return None
    header = ["family", "algo", "settings", "w_c", "tasks", "seeds (baseline / RC)"]
    header += ["IQM baseline", "IQM RC", "P(RC > baseline)"]
    return (
        "Over tasks, on normalised returns at the report weight (0 worst, 1 best; see "
        "docs/report.md): interquartile mean of the runs and the probability that RC beats the "
        f"baseline on a task, with 95% stratified-bootstrap CIs ({reps} replicates, seed {seed}) "
        "[rliable]. The bootstrap takes one number of runs per task: where the tasks have "
        "different seed counts, each task contributes its lowest-numbered seeds up to the "
        "smallest count (the *seeds* column); a configuration with a single seed on a side has "
        "no row.\n\n" + markdown_table(header, rows)
    )


def _ci(value: tuple[float, float, float]) -> str:
    return f"{num(value[0], 3)} [{num(value[1], 3)}, {num(value[2], 3)}]"
