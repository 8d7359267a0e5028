"""Series-level tests, robust aggregates and the unachievable-subgoal flags, against hand computations."""
from __future__ import annotations

import csv
from importlib import resources

import numpy as np
import pytest
from scipy import stats

from srs_torchrl.metrics.nested import series_level_tests, unit_means
from srs_torchrl.metrics.robust import bootstrap_ci, iqm, performance_profile, profile_band


def nested_sample(rng, effect: float, series_sd: float, runs: int = 30, series: int = 10, offset: float = 0.0):
    s = np.repeat(np.arange(series), runs)
    return offset + effect + np.repeat(rng.normal(0, series_sd, series), runs) + rng.normal(0, 1, series * runs), s


def test_series_level_tests_on_unit_means_by_hand():
    rng = np.random.default_rng(1)
    (xa, sa), (xb, sb) = nested_sample(rng, 0.0, 2.0), nested_sample(rng, 0.5, 2.0)
    rows = series_level_tests({"a": (xa, sa), "b": (xb, sb)})
    ma = np.array([xa[sa == k].mean() for k in range(10)])
    mb = np.array([xb[sb == k].mean() for k in range(10)])
    welch = stats.ttest_ind(ma, mb, equal_var=False)
    assert rows[0]["p_welch"] == pytest.approx(welch.pvalue) and rows[0]["units_a"] == 10
    # balanced random-intercept model: the REML effect is the difference of the grand means, and its
    # Wald statistic the pooled t of the series means
    assert rows[0]["effect"] == pytest.approx(xb.mean() - xa.mean(), rel=1e-6)
    pooled = stats.ttest_ind(mb, ma, equal_var=True).statistic
    z = rows[0]["effect"] / (rows[0]["effect"] / stats.norm.isf(rows[0]["p_mixed"] / 2))
    assert abs(z) == pytest.approx(abs(pooled), rel=1e-3)


def test_a_run_level_effect_from_one_series_does_not_survive():
    """Runs of a series are not independent: a 3-unit shift of 2 of 10 series gives a tiny run-level
    p, and no series-level evidence."""
    rng = np.random.default_rng(2)
    xa, sa = nested_sample(rng, 0.0, 0.3, runs=100)
    xb, sb = nested_sample(rng, 0.0, 0.3, runs=100)
    xb[np.isin(sb, [2, 6])] += 3.0
    assert stats.ttest_ind(xa, xb).pvalue < 1e-6
    row = series_level_tests({"a": (xa, sa), "b": (xb, sb)})[0]
    assert row["p_welch"] > 0.05 and row["p_mixed"] > 0.05


def test_base_learner_runs_are_their_own_units_and_holm_covers_the_family():
    rng = np.random.default_rng(3)
    x, s = nested_sample(rng, 0.0, 1.0)
    base = rng.normal(5.0, 1.0, 50)
    means, ids = unit_means(base, np.full(50, -1))
    assert len(means) == 50 and np.array_equal(ids, np.arange(50))
    rows = series_level_tests({"a": (x, s), "b": nested_sample(rng, 0.2, 1.0), "base": (base, np.full(50, -1))})
    assert [(r["a"], r["b"]) for r in rows] == [("a", "b"), ("a", "base"), ("b", "base")]
    raw = [r["p_welch"] for r in rows]
    from statsmodels.stats.multitest import multipletests

    assert [r["p_welch_holm"] for r in rows] == pytest.approx(list(multipletests(raw, method="holm")[1]))
    assert rows[1]["p_welch"] < 1e-3 and rows[1]["units_b"] == 50


def test_iqm_and_its_intervals():
    x = np.array([9.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 1000.0, 10.0, 11.0])
    middle = np.sort(x)[3:9]
    assert iqm(x) == pytest.approx(middle.mean())
    lo, hi = bootstrap_ci(x, np.zeros(12, dtype=int), seed=4)
    assert lo <= iqm(x) <= hi and (lo, hi) == bootstrap_ci(x, np.zeros(12, dtype=int), seed=4)
    # between-series spread: resampling series widens the interval; runs-within-series does not see it
    rng = np.random.default_rng(5)
    v, s = nested_sample(rng, 0.0, 5.0)
    within, across = bootstrap_ci(v, s), bootstrap_ci(v, s, nested=True)
    assert (across[1] - across[0]) > 3 * (within[1] - within[0])


def test_performance_profile_is_the_empirical_distribution():
    v = np.array([3.0, 1.0, 2.0, 2.0])
    assert performance_profile(v, [0.5, 1, 2, 2.5, 3]).tolist() == [0.0, 0.25, 0.75, 0.75, 1.0]
    lo, hi = profile_band(np.arange(100.0), np.zeros(100, dtype=int), np.array([49.5]), reps=200)
    assert lo[0] < 0.5 < hi[0]
    # strata held fixed: series 0-4 lie wholly below tau, 5-9 above, so every resample gives 0.5
    lo, hi = profile_band(np.arange(100.0), np.repeat(np.arange(10), 10), np.array([49.5]), reps=200)
    assert lo[0] == hi[0] == 0.5


def _shipped(name: str):
    path = resources.files("srs_torchrl") / "data" / "pinball" / name
    with path.open() as f:
        return list(csv.DictReader(f))


def test_shipped_pinball_random_series_flags():
    from srs_torchrl.envs.pinball_map import PinballMap
    from srs_torchrl.shaping.feasibility import pinball_flags, unachievable_series

    rows = _shipped("random_subgoals.csv")
    by = {}
    for r in rows:
        by.setdefault(int(r["series"]), []).append((float(r["x"]), float(r["y"])))
    flags = pinball_flags(PinballMap.standard("simple"), by, 0.04)
    assert [(f.series, f.order, f.centre_free, f.reachable) for f in flags] == [
        (2, 1, False, True), (6, 1, False, False), (8, 2, False, False)]
    assert unachievable_series(flags) == [2, 6, 8]
    human = {}
    for r in _shipped("human_subgoals.csv"):
        human.setdefault(int(r["series"]), []).append((float(r["x"]), float(r["y"])))
    assert pinball_flags(PinballMap.standard("simple"), human, 0.04) == []


def test_fourrooms_flags_name_states_outside_the_free_cells():
    from srs_torchrl.shaping.feasibility import flags_from_rows

    env_cfg = {"name": "fourrooms", "layout": None, "start": 0, "goal": None, "slip": 0.0, "slip_mode": "sutton",
               "goal_reward": 1.0, "max_steps": 1000}
    ok = flags_from_rows(env_cfg, [{"series": 0, "order": 1, "state": 25}, {"series": 0, "order": 2, "state": 62}])
    assert ok == []
    bad = flags_from_rows(env_cfg, [{"series": 3, "order": 1, "state": 104}])
    assert [(f.series, f.order, f.centre_free) for f in bad] == [(3, 1, False)] and "not a free cell" in bad[0].why
