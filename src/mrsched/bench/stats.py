"""Statistics across seeds: mean with a t-interval, and paired comparisons (t-test, Wilcoxon) of two schedulers."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats


@dataclass(frozen=True)
class Interval:
    """A mean over seeds with its two-sided confidence interval (t distribution, n − 1 degrees of freedom)."""

    mean: float
    low: float
    high: float
    n: int

    @property
    def half_width(self) -> float:
        return (self.high - self.low) / 2.0


def t_interval(values: Sequence[float], confidence: float = 0.95) -> Interval:
    """Mean of ``values`` and its t confidence interval; the interval is NaN with fewer than two values."""
    x = np.asarray(values, dtype=float)
    n = int(x.size)
    if n == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    m = float(x.mean())
    if n < 2:
        return Interval(m, math.nan, math.nan, n)
    se = float(x.std(ddof=1)) / math.sqrt(n)
    h = float(stats.t.ppf(0.5 + confidence / 2.0, n - 1)) * se
    return Interval(m, m - h, m + h, n)


@dataclass(frozen=True)
class Paired:
    """``a − b`` paired by seed: mean difference, its t-interval, paired t-test and Wilcoxon signed-rank p-values."""

    diff: Interval
    t: float
    p_t: float
    p_wilcoxon: float
    wins: int  # seeds where a < b (a better, lower is better for every metric here)
    mde: float = math.nan  # smallest mean difference this many seeds detect (two-sided 5 %, power 80 %)


def paired(a: Sequence[float], b: Sequence[float], confidence: float = 0.95) -> Paired:
    """Compare ``a`` and ``b`` measured on the same seeds (same order); NaN where a test is undefined."""
    x = np.asarray(a, dtype=float)
    y = np.asarray(b, dtype=float)
    if x.shape != y.shape:
        raise ValueError(f"paired samples differ in length: {x.size} vs {y.size}")
    d = x - y
    ci = t_interval(d, confidence)
    t_stat, p_t = math.nan, math.nan
    p_w = math.nan
    if d.size >= 2 and float(np.std(d, ddof=1)) > 0:
        res = stats.ttest_rel(x, y)
        t_stat, p_t = float(res.statistic), float(res.pvalue)
    if d.size >= 2 and np.any(d != 0):
        p_w = float(stats.wilcoxon(x, y).pvalue)
    return Paired(ci, t_stat, p_t, p_w, int(np.sum(d < 0)), detectable_effect(d))


def detectable_effect(diff: Sequence[float], alpha: float = 0.05, power: float = 0.8) -> float:
    """The smallest true mean difference a paired t-test on ``diff`` detects with ``power`` at level ``alpha``.

    (t_{1−α/2, n−1} + t_{power, n−1}) · sd(diff) / √n, the usual normal-approximation formula with t quantiles;
    NaN with fewer than two pairs.
    """
    d = np.asarray(diff, dtype=float)
    n = int(d.size)
    if n < 2:
        return math.nan
    q = float(stats.t.ppf(1.0 - alpha / 2.0, n - 1)) + float(stats.t.ppf(power, n - 1))
    return q * float(d.std(ddof=1)) / math.sqrt(n)


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm–Bonferroni adjusted p-values over one family (statsmodels' ``multipletests``); NaNs stay NaN, uncounted.

    The adjusted p controls the family-wise error rate: a claim is significant at 5 % over the family if its
    adjusted p is below 0.05. The family is whatever the caller passes, so callers state it.
    """
    from statsmodels.stats.multitest import multipletests

    p = np.asarray(pvalues, dtype=float)
    out = np.full(p.shape, math.nan)
    ok = ~np.isnan(p)
    if ok.any():
        out[ok] = multipletests(p[ok], method="holm")[1]
    return [float(x) for x in out]


@dataclass(frozen=True)
class Equivalence:
    """TOST of a paired mean difference against ± ``margin``: equivalent when both one-sided tests reject."""

    margin: float  # absolute, in the metric's unit
    p: float  # max of the two one-sided p-values (NaN if undefined)
    low90: float  # the 90 % t-interval of the mean difference: equivalence at 5 % ⇔ it lies inside ± margin
    high90: float

    @property
    def equivalent(self) -> bool:
        return not math.isnan(self.p) and self.p < 0.05


def tost(diff: Sequence[float], margin: float) -> Equivalence:
    """Two one-sided paired t-tests (Schuirmann): H0 mean ≤ −margin and H0 mean ≥ +margin, each at 5 %."""
    d = np.asarray(diff, dtype=float)
    if not (margin > 0) or d.size < 2 or float(d.std(ddof=1)) == 0:
        ci = t_interval(d, 0.90)
        return Equivalence(float(margin), math.nan, ci.low, ci.high)
    lo = stats.ttest_1samp(d, -margin, alternative="greater").pvalue
    hi = stats.ttest_1samp(d, margin, alternative="less").pvalue
    ci = t_interval(d, 0.90)
    return Equivalence(float(margin), float(max(lo, hi)), ci.low, ci.high)


def jain(values: Sequence[float]) -> float:
    """Jain's fairness index (Σx)² / (n Σx²): 1 when all are equal, 1/n when one takes everything; NaN if all 0."""
    x = np.asarray([v for v in values if not math.isnan(float(v))], dtype=float)
    s2 = float(np.sum(x * x))
    if x.size == 0 or s2 == 0:
        return math.nan
    return float(np.sum(x)) ** 2 / (x.size * s2)
