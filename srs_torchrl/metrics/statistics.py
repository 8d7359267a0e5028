"""The paper's statistical comparisons (scipy / statsmodels), plus a censoring-aware one."""
from __future__ import annotations

import itertools
import math

import numpy as np
from scipy import stats
from statsmodels.stats.multitest import multipletests

__all__ = ["one_way_anova", "pairwise_t_tests", "kaplan_meier", "logrank_tests"]


def _finite(x) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    return x[np.isfinite(x)]


def one_way_anova(groups: dict[str, np.ndarray]) -> dict:
    """One-way ANOVA across methods on the runs that reached the threshold.

    Examples:
        >>> r = one_way_anova({"a": [1.0, 2.0, 3.0], "b": [4.0, 5.0, 6.0]})
        >>> round(r["F"], 3), round(r["p"], 4)
        (13.5, 0.0213)
    """
    samples = [_finite(v) for v in groups.values()]
    samples = [s for s in samples if s.size]
    if len(samples) < 2 or any(s.size < 2 for s in samples):
        return {"F": None, "p": None, "note": "needs >= 2 methods with >= 2 runs that reached the threshold"}
    res = stats.f_oneway(*samples)
    return {"F": float(res.statistic), "p": float(res.pvalue)}


def pairwise_t_tests(groups: dict[str, np.ndarray], correction: str | None = "holm") -> list[dict]:
    """Student's t-tests (equal variances) between every pair of methods.

    ``correction="holm"`` adds Holm-Bonferroni adjusted p-values (the four-rooms analysis);
    ``None`` reports the raw ones (the pinball analysis).

    Examples:
        >>> rows = pairwise_t_tests({"a": [1.0, 2.0, 3.0], "b": [4.0, 5.0, 6.0], "c": [1.0, 2.0, 4.0]})
        >>> [(r["a"], r["b"], round(r["p_adjusted"], 4)) for r in rows]
        [('a', 'b', 0.0639), ('a', 'c', 0.7676), ('b', 'c', 0.1294)]
    """
    rows = []
    for a, b in itertools.combinations(groups, 2):
        x, y = _finite(groups[a]), _finite(groups[b])
        if x.size < 2 or y.size < 2:
            rows.append({"a": a, "b": b, "t": None, "p": None, "mean_a": None, "mean_b": None})
            continue
        res = stats.ttest_ind(x, y, equal_var=True)
        rows.append({"a": a, "b": b, "t": float(res.statistic), "p": float(res.pvalue),
                     "mean_a": float(x.mean()), "mean_b": float(y.mean())})
    ps = [r["p"] for r in rows if r["p"] is not None]
    if correction and ps:
        adjusted = iter(multipletests(ps, method=correction)[1])
        for r in rows:
            r["p_adjusted"] = float(next(adjusted)) if r["p"] is not None else None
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
        if not (np.isfinite(x).any() or np.isfinite(y).any()):
            rows.append({"a": a, "b": b, "statistic": None, "p": None})
            continue
        res = stats.logrank(_censored(x, horizon), _censored(y, horizon))
        p = float(res.pvalue)
        rows.append({"a": a, "b": b, "statistic": float(res.statistic), "p": None if math.isnan(p) else p})
    return rows
