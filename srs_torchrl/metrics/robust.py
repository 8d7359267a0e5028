"""Robust aggregates (Agarwal et al. 2021, "Deep RL at the edge of the statistical precipice").

* :func:`iqm`: the interquartile mean, the mean of the middle 50% of runs (``scipy.stats.trim_mean``
  with 25% cut at each end), less moved by a few failed runs than the mean, more efficient than
  the median;
* :func:`bootstrap_ci`: a percentile confidence interval by stratified bootstrap. ``nested=False``
  resamples runs with replacement within each stratum (rliable's stratified bootstrap, strata =
  subgoal series here, as rliable's are tasks: the series are held fixed); ``nested=True``
  resamples the series first, then runs within each drawn series, so that the interval also
  carries the between-series variation (the question of the paper is about series);
* :func:`performance_profile`: the fraction of runs whose score is at most ``tau`` (lower is better
  here: episodes to a threshold, steps per episode), with its bootstrap band.

rliable itself is not used: it aggregates scores normalised across tasks, and these tables have
one task per domain; the few lines here are its estimators with our strata.

Example:
    >>> x = np.array([1.0, 2.0, 3.0, 4.0, 100.0, 5.0, 6.0, 7.0])
    >>> float(iqm(x))
    4.5
    >>> lo, hi = bootstrap_ci(x, np.zeros(8, dtype=int), reps=500, seed=0)
    >>> lo < 4.5 < hi
    True
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy import stats

__all__ = ["iqm", "bootstrap_ci", "performance_profile", "profile_band"]


def iqm(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """The interquartile mean along ``axis``."""
    return stats.trim_mean(np.asarray(x, float), 0.25, axis=axis)


def _resample_index(strata: np.ndarray, reps: int, rng: np.random.Generator, nested: bool) -> np.ndarray:
    """``[reps, n]`` indices of a stratified (or two-stage) bootstrap sample of ``n`` values."""
    groups = [np.flatnonzero(strata == s) for s in np.unique(strata)]
    if not nested:
        return np.concatenate([g[rng.integers(0, len(g), (reps, len(g)))] for g in groups], axis=1)
    out = []
    for _ in range(reps):
        picked = rng.integers(0, len(groups), len(groups))
        out.append(np.concatenate([groups[k][rng.integers(0, len(groups[k]), len(groups[k]))] for k in picked]))
    lengths = {len(o) for o in out}
    if len(lengths) > 1:  # unequal series sizes: pad each draw to the first size by resampling it
        n = len(strata)
        out = [o[rng.integers(0, len(o), n)] if len(o) != n else o for o in out]
    return np.stack(out)


def bootstrap_ci(values: np.ndarray, strata: np.ndarray, statistic: Callable = iqm, reps: int = 2000,
                 level: float = 0.95, seed: int = 0, nested: bool = False) -> tuple[float, float]:
    """Percentile interval of ``statistic`` (``f(x, axis=-1)``) over bootstrap samples."""
    values, strata = np.asarray(values, float), np.asarray(strata)
    rng = np.random.default_rng(seed)
    idx = _resample_index(strata, reps, rng, nested and len(np.unique(strata)) > 1)
    boot = statistic(values[idx], axis=-1)
    a = (1 - level) / 2
    return float(np.quantile(boot, a)), float(np.quantile(boot, 1 - a))


def performance_profile(values: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """Fraction of values ``<= tau`` for each ``tau`` (lower is better)."""
    v = np.sort(np.asarray(values, float))
    return np.searchsorted(v, np.asarray(taus, float), side="right") / len(v)


def profile_band(values: np.ndarray, strata: np.ndarray, taus: np.ndarray, reps: int = 500, level: float = 0.95,
                 seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Pointwise stratified-bootstrap band of :func:`performance_profile`."""
    values, strata = np.asarray(values, float), np.asarray(strata)
    rng = np.random.default_rng(seed)
    idx = _resample_index(strata, reps, rng, nested=False)
    samples = values[idx]  # [reps, n]
    frac = (samples[:, :, None] <= np.asarray(taus, float)[None, None, :]).mean(1)
    a = (1 - level) / 2
    return np.quantile(frac, a, axis=0), np.quantile(frac, 1 - a, axis=0)
