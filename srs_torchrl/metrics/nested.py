"""Tests that respect how runs are nested in subgoal series.

HSRS, RSRS and NRS runs come in groups: 100 runs share one participant's (or one random) series,
and the paper's question is about series, not runs. Run-level t-tests treat the 100 runs of a
series as 100 independent samples and overstate the evidence whenever series differ. Two
series-level analyses, beside the run-level ones:

* Welch's t-test on the unit means: a unit is a subgoal series for a shaped method and a run for
  the base learner (whose runs share no series), so HSRS vs RSRS compares 10 means with 10;
* a linear mixed model per pair, ``value ~ method + (1 | unit)`` (statsmodels ``MixedLM``, REML),
  the method's fixed effect tested by its Wald z; units are nested in methods (a participant's
  series under HSRS and under NRS are separate units: the two methods' runs share a file, not a
  learner).

Holm-Bonferroni adjusts each family (one threshold's pairs), as the run-level tables do.

Example:
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> series_effect = np.repeat(rng.normal(0, 5, 10), 20)  # 10 series x 20 runs, one method
    >>> rows = series_level_tests({"a": (series_effect + rng.normal(0, 1, 200), np.repeat(np.arange(10), 20)),
    ...                            "b": (series_effect + rng.normal(0.5, 1, 200), np.repeat(np.arange(10), 20))})
    >>> rows[0]["units_a"], rows[0]["p_welch"] > 0.05, rows[0]["p_mixed"] > 0.05
    (10, True, True)
"""
from __future__ import annotations

import itertools
import warnings

import numpy as np
from scipy import stats
from statsmodels.stats.multitest import multipletests

__all__ = ["unit_means", "series_level_tests"]


def unit_means(values: np.ndarray, series: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each unit's mean and the per-value unit ids: one unit per series label ``>= 0``, one per
    value where the label is ``-1`` (runs of the base learner, which use no series).

    Example:
        >>> unit_means(np.array([1.0, 3.0, 5.0, 7.0]), np.array([0, 0, -1, -1]))
        (array([2., 5., 7.]), array([0, 0, 1, 2]))
    """
    values, series = np.asarray(values, float), np.asarray(series)
    ids = np.empty(len(values), dtype=int)
    labels = sorted({int(s) for s in series if s >= 0})
    index = {s: i for i, s in enumerate(labels)}
    lone = np.flatnonzero(series < 0)
    for i, s in enumerate(series):
        if s >= 0:
            ids[i] = index[int(s)]
    ids[lone] = len(labels) + np.arange(len(lone))
    means = np.array([values[ids == u].mean() for u in range(len(labels) + len(lone))])
    return means, ids


def _mixed_p(x: np.ndarray, ux: np.ndarray, y: np.ndarray, uy: np.ndarray) -> tuple[float | None, float | None, str | None]:
    """The method effect (b - a) and its Wald p in ``value ~ method + (1 | unit)``."""
    import statsmodels.api as sm
    from statsmodels.tools.sm_exceptions import ConvergenceWarning

    endog = np.concatenate([x, y])
    exog = sm.add_constant(np.concatenate([np.zeros(len(x)), np.ones(len(y))]))
    groups = np.concatenate([ux, uy + ux.max() + 1])
    if np.ptp(endog) == 0:
        return None, None, "every value is the same"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            fit = sm.MixedLM(endog, exog, groups=groups).fit(reml=True)
        except (np.linalg.LinAlgError, ValueError) as e:  # e.g. a sample with no spread within or between units
            return None, None, f"not fitted ({e})"
    text = " ".join(str(w.message).lower() for w in caught
                    if issubclass(w.category, (ConvergenceWarning, RuntimeWarning, UserWarning)))
    kinds = [what for key, what in (("converge", "did not converge"), ("singular", "singular series covariance"),
                                     ("boundary", "series variance at the boundary (about 0)")) if key in text]
    note = ", ".join(kinds) or None
    if not np.isfinite(fit.pvalues[1]):
        return float(fit.params[1]), None, note or "no finite p"
    return float(fit.params[1]), float(fit.pvalues[1]), note


def series_level_tests(groups: dict[str, tuple[np.ndarray, np.ndarray]], correction: str = "holm") -> list[dict]:
    """Every pair of ``{label: (values, series labels)}``: Welch on unit means, and the mixed model.

    NaN values (a run that never reached the threshold, where the caller did not cap it) are
    dropped before the units are formed.
    """
    clean = {}
    for label, (v, s) in groups.items():
        v, s = np.asarray(v, float), np.asarray(s)
        keep = np.isfinite(v)
        clean[label] = (v[keep], s[keep])
    rows = []
    for a, b in itertools.combinations(clean, 2):
        (x, sx), (y, sy) = clean[a], clean[b]
        row = {"a": a, "b": b, "units_a": 0, "units_b": 0, "t_welch": None, "p_welch": None, "effect": None,
               "p_mixed": None, "note": None}
        if not len(x) or not len(y):
            row["note"] = f"{a if not len(x) else b} has no value"
            rows.append(row)
            continue
        mx, ux = unit_means(x, sx)
        my, uy = unit_means(y, sy)
        row.update(units_a=len(mx), units_b=len(my))
        if len(mx) > 1 and len(my) > 1 and (np.ptp(mx) > 0 or np.ptp(my) > 0):
            res = stats.ttest_ind(mx, my, equal_var=False)
            row.update(t_welch=float(res.statistic), p_welch=float(res.pvalue))
        else:
            row["note"] = "fewer than 2 units or constant unit means: no Welch test"
        effect, p, note = _mixed_p(x, ux, y, uy)
        row.update(effect=effect, p_mixed=p)
        if note:
            row["note"] = "; ".join(filter(None, [row["note"], f"mixed model: {note}"]))
        rows.append(row)
    for key in ("p_welch", "p_mixed"):
        family = [1.0 if r[key] is None else r[key] for r in rows]
        if rows:
            for r, adj in zip(rows, multipletests(family, method=correction)[1]):
                r[f"{key}_holm"] = None if r[key] is None else float(adj)
    return rows
