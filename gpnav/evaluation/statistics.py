"""Intervals and tests for the report's tables: small pure functions of counts and samples.

Success rates get the Wilson score interval; means the Student t interval (the sample standard
deviation, ddof = 1). Two methods' success counts are compared with Fisher's exact test, their
path lengths with Welch's t test; a family of p-values is adjusted with Holm's step-down method.
Where a quantity cannot be computed from what is given (no trials, one value, no spread in
either sample) the functions return NaN rather than a number that would look like evidence.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np

CONFIDENCE = 0.95
ALPHA = 0.05


def _z(confidence: float) -> float:
    from scipy.stats import norm

    return float(norm.ppf(0.5 + confidence / 2))


def wilson_interval(
    successes: int, trials: int, confidence: float = CONFIDENCE
) -> tuple[float, float]:
    """The Wilson score interval of a success rate ``successes / trials``; NaNs for no trials."""
    if trials <= 0:
        return math.nan, math.nan
    z = _z(confidence)
    p = successes / trials
    denom = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    lo = 0.0 if successes == 0 else centre - half  # the bounds are exact at 0 and at n
    hi = 1.0 if successes == trials else centre + half
    return lo, hi


def t_interval(values: Sequence[float], confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The Student t interval of the mean of ``values``; NaNs for fewer than two values."""
    from scipy.stats import t

    x = np.asarray(values, dtype=float)
    if x.size < 2:
        return math.nan, math.nan
    mean = float(np.mean(x))
    half = float(t.ppf(0.5 + confidence / 2, x.size - 1)) * float(np.std(x, ddof=1))
    half /= math.sqrt(x.size)
    return mean - half, mean + half


def fisher_p(successes_a: int, trials_a: int, successes_b: int, trials_b: int) -> float:
    """Two-sided p of Fisher's exact test that two success rates are equal; NaN without trials."""
    from scipy.stats import fisher_exact

    if trials_a <= 0 or trials_b <= 0:
        return math.nan
    table = [[successes_a, trials_a - successes_a], [successes_b, trials_b - successes_b]]
    return float(fisher_exact(table, alternative="two-sided").pvalue)


def welch_p(a: Sequence[float], b: Sequence[float]) -> float:
    """Two-sided p of Welch's t test that two means are equal; NaN for fewer than two values in
    a sample or no spread in either (the test is then undefined)."""
    from scipy.stats import ttest_ind

    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.size < 2 or y.size < 2 or (np.ptp(x) == 0 and np.ptp(y) == 0):
        return math.nan
    with warnings.catch_warnings():  # nearly equal values: scipy warns, the p stands
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(ttest_ind(x, y, equal_var=False).pvalue)


def holm(p_values: Sequence[float]) -> np.ndarray:
    """Holm's step-down adjustment of a family of p-values, in their order; NaNs (comparisons not
    made) stay NaN and do not count in the family."""
    p = np.asarray(p_values, dtype=float)
    out = np.full(p.shape, np.nan)
    tested = np.flatnonzero(np.isfinite(p))
    if tested.size == 0:
        return out
    order = tested[np.argsort(p[tested], kind="stable")]
    scaled = p[order] * (tested.size - np.arange(tested.size))
    out[order] = np.minimum(1.0, np.maximum.accumulate(scaled))
    return out
