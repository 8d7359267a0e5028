"""Every test family is complete: no method is dropped silently, Holm counts every pair."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from srs_torchrl.metrics.statistics import logrank_tests, one_way_anova, pairwise_t_tests

NAN = math.nan
# issue 15, defect 2: NRS never reached the threshold
GROUPS = {"HSRS": [10.0, 12.0, 14.0], "NRS": [NAN, NAN, NAN], "SARSA": [11.0, 13.0, 15.0]}


def test_anova_never_drops_a_method_and_says_which_one():
    r = one_way_anova(GROUPS)
    # the old code gave F = 0.375, p = 0.573: an ANOVA over HSRS and SARSA presented as over 3
    assert r["F"] is None and r["p"] is None
    assert list(r["untestable"]) == ["NRS"] and "NRS" in r["note"] and "no run reached" in r["note"]


def test_holm_adjusts_over_the_full_family_of_pairs():
    rows = {(r["a"], r["b"]): r for r in pairwise_t_tests(GROUPS, correction="holm")}
    raw = stats.ttest_ind([10, 12, 14], [11, 13, 15]).pvalue
    hs = rows["HSRS", "SARSA"]
    assert hs["p"] == pytest.approx(raw)
    # 3 pairs, the two untestable ones at p = 1: the smallest p is multiplied by 3 (capped at 1)
    assert hs["p_adjusted"] == pytest.approx(min(1.0, 3 * raw)) and hs["p_adjusted"] != pytest.approx(raw)
    for pair in (("HSRS", "NRS"), ("NRS", "SARSA")):
        assert rows[pair]["p"] is None and rows[pair]["p_adjusted"] is None and "NRS" in rows[pair]["note"]


def test_holm_with_a_small_p_counts_the_untestable_pairs():
    groups = {"a": [1.0, 2.0, 3.0], "b": [NAN] * 3, "c": [7.0, 8.0, 9.0]}
    rows = pairwise_t_tests(groups)
    raw = stats.ttest_ind([1, 2, 3], [7, 8, 9]).pvalue
    assert rows[1]["p_adjusted"] == pytest.approx(3 * raw)


def test_a_method_with_one_run_is_tested_not_dropped():
    groups = {"a": [1.0, 2.0, 3.0], "b": [4.0], "c": [7.0, 8.0, 12.0]}
    r = one_way_anova(groups)
    assert r["F"] == pytest.approx(stats.f_oneway(*map(np.array, groups.values())).statistic)
    assert pairwise_t_tests(groups)[0]["p"] == pytest.approx(stats.ttest_ind([1, 2, 3], [4]).pvalue)


def test_degenerate_samples_are_named_not_tested():
    r = one_way_anova({"a": [1.0, 1.0], "b": [1.0, 1.0]})
    assert r["F"] is None and "no variance" in r["note"]
    row = pairwise_t_tests({"a": [5.0, 5.0], "b": [5.0, 5.0]})[0]
    assert row["p"] is None and "no variance" in row["note"]
    lr = logrank_tests({"a": [NAN, NAN], "b": [NAN, NAN]}, horizon=10)[0]
    assert lr["p"] is None and "no run of a or b" in lr["note"]
