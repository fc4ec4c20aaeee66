"""The claims table and the separation rule behind it and behind the tables' bold marks."""

from __future__ import annotations

import numpy as np
import pytest

from rc_agents.experiments import claims, grouping, separation, tables
from tests.agents.test_report import dmc_pair, write_run

S = grouping.Stat


def test_bootstrap_interval_matches_a_direct_resampling():
    a, b = [1.0, 2.0, 4.0], [10.0, 11.0, 15.0, 9.0]
    rng = np.random.default_rng(0)
    ia = rng.integers(0, 3, (2000, 3))
    ib = rng.integers(0, 4, (2000, 4))
    diffs = np.array(b)[ib].mean(1) - np.array(a)[ia].mean(1)
    expected = np.quantile(diffs, [0.025, 0.975])
    assert separation.bootstrap_interval(a, b) == pytest.approx(tuple(expected))
    low, high = separation.bootstrap_interval(a, b)
    assert low < np.mean(b) - np.mean(a) < high
    with pytest.raises(ValueError, match="at least one value"):
        separation.bootstrap_interval([], b)


def test_verdicts():
    # too few seeds wins over everything: two seeds a side are never called separated
    assert separation.verdict(S.of([0, 0]), S.of([100, 100])) == "too few seeds"
    assert separation.verdict(S.of([0, 0, 0]), S.of([100, 100])) == "too few seeds"
    assert separation.verdict(S.of([0, 1, 2]), S.of([100, 101, 102])) == "separated"
    # touching bands overlap (1 + 1 = 3 − 1)
    assert separation.verdict(S(1, 1, 4), S(3, 1, 4)) == "overlapping"
    assert separation.verdict(S(1, 1, 4), S(3.01, 1, 4)) == "separated"  # no values: bands alone
    # bands apart (10 − 0 > 3.33 + 5.77) but a side resamples to all its 10s 1 time in 27: the
    # interval reaches 0
    a, b = S.of([0, 0, 10]), S.of([10, 10, 10])
    assert separation.bands_apart(a, b)
    assert separation.bootstrap_interval(a.values, b.values)[0] <= 0
    assert separation.verdict(a, b) == "overlapping"


def test_bold_marks_follow_the_verdict():
    # two seeds a side: the higher mean is underlined, never bold, however far apart
    assert tables.marks(S.of([0, 1]), S.of([100, 101])) == ("", "u")
    assert tables.marks(S.of([0, 0, 10]), S.of([10, 10, 10])) == ("", "u")
    assert tables.marks(S.of([0, 1, 2]), S.of([100, 101, 102])) == ("", "b")


def test_claims_pair_the_baseline_with_every_configuration_and_rc_with_its_variants(tmp_path):
    dmc_pair(tmp_path, "finger-spin", 1.0, base=[-80, -81, -79], rc=[300, 320, 310])
    for seed, value in enumerate([100, 120, 140, 160], 1):
        write_run(
            tmp_path, f"ramp_{seed}", seed=seed, transition="ramp", ramp_steps=100_000,
            late={"task": value, "action": 0.0}, switched_at=40_000,
        )  # fmt: skip
    for seed in (1, 2):
        write_run(
            tmp_path, f"never_{seed}", seed=seed, curriculum="static", static_step=10**9,
            late={"task": 50.0 + seed, "action": 0.0},
        )  # fmt: skip
    table = claims.claims_table(grouping.group_runs(grouping.load_runs(tmp_path)))
    rows = [
        [c.strip() for c in line.strip("|").split(" | ")]
        for line in table.splitlines()
        if line.startswith("| finger-spin |")
    ]
    compared = [(r[3], r[5]) for r in rows if r[2] == "return (report w_c)"]
    # the never-switching run is compared with the baseline only
    assert compared == [
        ("TD3", "RC-TD3"),
        ("TD3", "RC-TD3, ramp 100k"),
        ("TD3", "TD3 on r_b"),
        ("RC-TD3", "RC-TD3, ramp 100k"),
    ]
    by_pair = {(r[3], r[5], r[2]): r for r in rows}
    rc = by_pair[("TD3", "RC-TD3", "return (report w_c)")]
    assert rc[4] == "-80.0 ± 1.0 (n=3)" and rc[6] == "310.0 ± 10.0 (n=3)"
    assert rc[7].startswith("390.0 [") and rc[8] == "separated"
    ramp = by_pair[("RC-TD3", "RC-TD3, ramp 100k", "return (report w_c)")]
    assert ramp[6] == "130.0 ± 25.8 (n=4)" and ramp[8] == "separated"
    assert by_pair[("TD3", "TD3 on r_b", "return (report w_c)")][8] == "too few seeds"
    assert "sample std (n − 1)" in table
    assert claims.claims_table(grouping.group_runs(grouping.load_runs(tmp_path / "none"))) is None
