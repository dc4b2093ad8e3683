"""The report's intervals and tests against textbook values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gpnav.evaluation.statistics import fisher_p, holm, t_interval, welch_p, wilson_interval


def test_wilson_interval_of_8_of_10() -> None:
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)


def test_wilson_interval_at_the_ends_and_without_trials() -> None:
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson_interval(10, 10)
    assert lo == pytest.approx(0.7225, abs=1e-4) and hi == 1.0
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_t_interval_of_one_to_five() -> None:
    # mean 3, s = sqrt(2.5), t(0.975, 4) = 2.7764: 3 -+ 2.7764 * 1.5811 / sqrt(5)
    lo, hi = t_interval([1.0, 2.0, 3.0, 4.0, 5.0])
    assert lo == pytest.approx(1.0368, abs=1e-4) and hi == pytest.approx(4.9632, abs=1e-4)
    assert t_interval([2.0, 2.0, 2.0]) == (2.0, 2.0)
    assert all(math.isnan(v) for v in t_interval([1.0]))


def test_fisher_exact_on_the_lady_tasting_tea() -> None:
    # Fisher's own table: 3 of 4 cups told right each way, two-sided p = 34/70
    assert fisher_p(3, 4, 1, 4) == pytest.approx(34 / 70, rel=1e-12)
    # 10/10 against 0/10: only the two extreme tables of C(20, 10) are as extreme
    assert fisher_p(10, 10, 0, 10) == pytest.approx(2 / math.comb(20, 10), rel=1e-12)
    assert fisher_p(5, 10, 5, 10) == pytest.approx(1.0)
    assert math.isnan(fisher_p(1, 0, 2, 3))


def test_welch_t_test_on_the_textbook_samples() -> None:
    # the first worked example of Welch's t test on Wikipedia: t = -2.46, df = 24.99, p = 0.021
    a = [27.5, 21.0, 19.0, 23.6, 17.0, 17.9, 16.9, 20.1, 21.9, 22.6, 23.1, 19.6, 19.0, 21.7, 21.4]
    b = [27.1, 22.0, 20.8, 23.4, 23.4, 23.5, 25.8, 22.0, 24.8, 20.2, 21.9, 22.1, 22.9, 20.5, 24.4]
    assert welch_p(a, b) == pytest.approx(0.02138, abs=1e-5)
    assert math.isnan(welch_p([1.0], [2.0, 3.0]))
    assert math.isnan(welch_p([4.0, 4.0], [5.0, 5.0]))  # no spread: undefined, not p = 0
    assert 0.0 < welch_p([4.0, 4.0], [5.0, 5.5]) < 1.0


def test_holm_on_a_small_family() -> None:
    # sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1; then running maximum
    adjusted = holm([0.01, 0.04, 0.03, 0.005])
    np.testing.assert_allclose(adjusted, [0.03, 0.06, 0.06, 0.02])
    np.testing.assert_allclose(holm([0.01, math.nan, 0.04]), [0.02, math.nan, 0.04])
    np.testing.assert_allclose(holm([0.6, 0.9]), [1.0, 1.0])
    assert holm([]).size == 0
