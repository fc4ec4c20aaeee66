"""When two configurations' results are told apart: the one rule behind the claims table and the
tables' bold marks.

Two sets of per-seed results are *separated* where each has at least ``MIN_SEEDS`` seeds, their
mean ± std bands (sample std) do not overlap (touching bands overlap), and, where the per-seed
values are known, the bootstrap 95 % interval of the difference of the means excludes 0. With fewer
seeds on a side the verdict is *too few seeds*, otherwise *overlapping*.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rc_agents.experiments.grouping import Stat

MIN_SEEDS = 3
"""seeds a side below which no difference is called separated."""
BOOTSTRAP_REPS = 2000
"""bootstrap replicates of the interval of a difference (fixed seed: tables are reproducible)."""

SEPARATED, OVERLAPPING, TOO_FEW = "separated", "overlapping", "too few seeds"


def bootstrap_interval(
    a: Sequence[float], b: Sequence[float], reps: int = BOOTSTRAP_REPS, seed: int = 0
) -> tuple[float, float]:
    """The percentile bootstrap 95 % interval of ``mean(b) − mean(a)``: the seeds of each side
    resampled with replacement, independently, ``reps`` times."""
    if not a or not b:
        raise ValueError("a bootstrap interval needs at least one value on each side")
    rng = np.random.default_rng(seed)
    xa, xb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    means_a = xa[rng.integers(0, len(xa), (reps, len(xa)))].mean(axis=1)
    means_b = xb[rng.integers(0, len(xb), (reps, len(xb)))].mean(axis=1)
    low, high = np.quantile(means_b - means_a, [0.025, 0.975])
    return float(low), float(high)


def bands_apart(a: Stat, b: Stat) -> bool:
    """Whether the mean ± std bands of ``a`` and ``b`` do not overlap (touching bands overlap)."""
    hi, lo = (a, b) if a.mean >= b.mean else (b, a)
    return hi.mean - hi.std > lo.mean + lo.std


def verdict(a: Stat, b: Stat) -> str:
    """``separated``, ``overlapping`` or ``too few seeds`` (see the module's docstring)."""
    if min(a.n, b.n) < MIN_SEEDS:
        return TOO_FEW
    if not bands_apart(a, b):
        return OVERLAPPING
    if a.values and b.values:
        low, high = bootstrap_interval(a.values, b.values)
        if low <= 0 <= high:
            return OVERLAPPING
    return SEPARATED
