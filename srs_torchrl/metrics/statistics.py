"""The paper's statistical comparisons (scipy / statsmodels), plus a censoring-aware one."""
from __future__ import annotations

import itertools
import math
import warnings

import numpy as np
from scipy import stats
from statsmodels.stats.multitest import multipletests

__all__ = ["one_way_anova", "pairwise_t_tests", "kaplan_meier", "logrank_tests"]


def _finite(x) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    return x[np.isfinite(x)]


def _no_value(name: str) -> str:
    return f"{name} has no value (no run reached the threshold)"


def one_way_anova(groups: dict[str, np.ndarray]) -> dict:
    """One-way ANOVA across all the methods of ``groups``, on their finite values.

    The family is complete or the test is not given: a method without a finite value (no run
    reached the threshold) is never dropped to test the others, since an ANOVA over fewer
    methods is another test. ``F``/``p`` are then None, ``untestable`` names each method that
    prevents the test with its reason, and ``note`` says it in words (report.md prints it).

    Examples:
        >>> r = one_way_anova({"a": [1.0, 2.0, 3.0], "b": [4.0, 5.0, 6.0]})
        >>> round(r["F"], 3), round(r["p"], 4), r["note"]
        (13.5, 0.0213, None)
        >>> one_way_anova({"a": [1.0, 2.0], "b": [float("nan")] * 2, "c": [3.0, 5.0]})["note"]
        'ANOVA over a, b, c not computed: b has no value (no run reached the threshold)'
    """
    samples = {name: _finite(v) for name, v in groups.items()}
    untestable = {name: _no_value(name) for name, x in samples.items() if not x.size}
    out = {"F": None, "p": None, "methods": list(groups), "untestable": untestable, "note": None}
    n, k = sum(x.size for x in samples.values()), len(samples)
    reason = None
    if k < 2:
        reason = "needs >= 2 methods"
    elif untestable:
        reason = "; ".join(untestable.values())
    elif n - k < 1:
        reason = f"too few runs ({n} values for {k} methods leave no degree of freedom within methods)"
    elif all(np.ptp(x) == 0 for x in samples.values()):
        # no variance within any method: F is 0/0 or x/0, not a test
        reason = "no variance within any method (every run of a method has the same value)"
    if reason is None:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", "Precision loss occurred", RuntimeWarning)  # as in pairwise_t_tests
            res = stats.f_oneway(*samples.values())
        out.update(F=float(res.statistic), p=float(res.pvalue))
    else:
        out["note"] = f"ANOVA over {', '.join(groups)} not computed: {reason}"
    return out


def _pair_reason(a: str, b: str, x: np.ndarray, y: np.ndarray) -> str | None:
    """Why a Student's t-test of ``x`` against ``y`` cannot be made; None when it can."""
    missing = [_no_value(name) for name, v in ((a, x), (b, y)) if not v.size]
    if missing:
        return "; ".join(missing)
    if x.size + y.size < 3:
        return "too few runs (1 value each: no variance to pool)"
    if np.ptp(x) == 0 and np.ptp(y) == 0:
        return "no variance within either method"
    return None


def pairwise_t_tests(groups: dict[str, np.ndarray], correction: str | None = "holm") -> list[dict]:
    """Student's t-tests (equal variances) between every pair of methods, on their finite values.

    ``correction="holm"`` adds Holm-Bonferroni adjusted p-values (the four-rooms analysis) over
    the full family of pairs: a pair that cannot be tested (``p`` None, ``note`` the reason) counts
    as p = 1 there, so the others are adjusted for every comparison the table makes.
    ``None`` reports the raw ones (the pinball analysis).

    Examples:
        >>> rows = pairwise_t_tests({"a": [1.0, 2.0, 3.0], "b": [4.0, 5.0, 6.0], "c": [1.0, 2.0, 4.0]})
        >>> [(r["a"], r["b"], round(r["p_adjusted"], 4)) for r in rows]
        [('a', 'b', 0.0639), ('a', 'c', 0.7676), ('b', 'c', 0.1294)]
        >>> rows = pairwise_t_tests({"a": [1.0, 2.0, 3.0], "b": [float("nan")] * 3, "c": [4.0, 5.0, 6.0]})
        >>> [(r["a"], r["b"], r["p_adjusted"] and round(r["p_adjusted"], 4), r["note"]) for r in rows]
        [('a', 'b', None, 'b has no value (no run reached the threshold)'), ('a', 'c', 0.0639, None), \
('b', 'c', None, 'b has no value (no run reached the threshold)')]
    """
    rows = []
    for a, b in itertools.combinations(groups, 2):
        x, y = _finite(groups[a]), _finite(groups[b])
        row = {"a": a, "b": b, "t": None, "p": None, "mean_a": float(x.mean()) if x.size else None,
               "mean_b": float(y.mean()) if y.size else None, "note": _pair_reason(a, b, x, y)}
        if row["note"] is None:
            with warnings.catch_warnings():
                # a constant sample (every run capped at the budget) is exact, not a loss of precision
                warnings.filterwarnings("ignore", "Precision loss occurred", RuntimeWarning)
                res = stats.ttest_ind(x, y, equal_var=True)
            row.update(t=float(res.statistic), p=float(res.pvalue))
        rows.append(row)
    if correction and rows:
        family = [1.0 if r["p"] is None else r["p"] for r in rows]  # an untestable pair: p = 1
        for r, adj in zip(rows, multipletests(family, method=correction)[1]):
            r["p_adjusted"] = None if r["p"] is None else float(adj)
    return rows


def _censored(times, horizon: float) -> stats.CensoredData:
    t = np.asarray(times, dtype=float)
    reached = np.isfinite(t)
    return stats.CensoredData(uncensored=t[reached], right=np.full(int((~reached).sum()), float(horizon)))


def kaplan_meier(times, horizon: float) -> tuple[np.ndarray, np.ndarray]:
    """Kaplan-Meier estimate of P(not yet reached the threshold) over episodes.

    ``times`` holds each run's time to threshold, NaN for runs that never reached it within
    ``horizon`` episodes (right-censored there).

    Examples:
        >>> t, s = kaplan_meier([1.0, 2.0, float("nan")], horizon=5)
        >>> t.tolist(), [round(float(v), 3) for v in s]
        ([1.0, 2.0, 5.0], [0.667, 0.333, 0.333])
    """
    res = stats.ecdf(_censored(times, horizon))
    return res.sf.quantiles, res.sf.probabilities


def logrank_tests(groups: dict[str, np.ndarray], horizon: float) -> list[dict]:
    """Pairwise log-rank tests of time to threshold, with never-reaching runs censored.

    Examples:
        >>> rows = logrank_tests({"a": [1.0, 2.0, 3.0, 2.0], "b": [5.0, float("nan"), 6.0, 7.0]}, horizon=10)
        >>> rows[0]["p"] < 0.05
        True
    """
    rows = []
    for a, b in itertools.combinations(groups, 2):
        x, y = np.asarray(groups[a], float), np.asarray(groups[b], float)
        row = {"a": a, "b": b, "statistic": None, "p": None, "note": None}
        if not (np.isfinite(x).any() or np.isfinite(y).any()):
            row["note"] = f"no run of {a} or {b} reached the threshold"
        else:
            res = stats.logrank(_censored(x, horizon), _censored(y, horizon))
            p = float(res.pvalue)
            if math.isnan(p):
                row["note"] = "the log-rank statistic is undefined (no variance)"
            else:
                row.update(statistic=float(res.statistic), p=p)
        rows.append(row)
    return rows
