"""Confidence intervals of the evaluation tables (vo_gym.agents.stats)."""

import math

import numpy as np
import pytest
from vo_gym.agents.stats import mean_ci, rate_ci


def test_mean_ci_is_the_sample_mean_with_an_interval_around_it():
    x = np.array([1.0, 2.0, 3.0, 4.0, 10.0])
    m, lo, hi = mean_ci(x, seed=3)
    assert m == pytest.approx(4.0)
    assert lo < m < hi
    # a percentile bootstrap stays within the range of the data
    assert 1.0 <= lo and hi <= 10.0
    # seeded: the same interval twice, another seed another (close) one
    assert mean_ci(x, seed=3) == (m, lo, hi)
    assert mean_ci(x, seed=4)[1:] != (lo, hi)


def test_mean_ci_of_constant_values_and_of_one_value_is_degenerate():
    assert mean_ci([2.5] * 7) == (2.5, 2.5, 2.5)
    assert mean_ci([1.25]) == (1.25, 1.25, 1.25)


def test_mean_ci_narrows_with_more_data():
    rng = np.random.default_rng(0)
    small = mean_ci(rng.normal(size=20))
    large = mean_ci(rng.normal(size=2000))
    assert (large[2] - large[1]) < 0.5 * (small[2] - small[1])
    # the interval of a large normal sample is close to mean +- 1.96 sd / sqrt(n)
    assert large[2] - large[1] == pytest.approx(2 * 1.96 / math.sqrt(2000), rel=0.15)


@pytest.mark.parametrize(
    "bad, match", [([], "at least one"), ([1.0, np.nan], "finite"), ([np.inf], "finite")]
)
def test_mean_ci_refuses_empty_and_non_finite_values(bad, match):
    with pytest.raises(ValueError, match=match):
        mean_ci(bad)


def test_mean_ci_refuses_a_bad_level():
    with pytest.raises(ValueError, match="level"):
        mean_ci([1.0, 2.0], level=1.5)


def test_rate_ci_is_the_wilson_interval():
    p, lo, hi = rate_ci(5, 10)
    assert p == 0.5
    assert (lo, hi) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    p, lo, hi = rate_ci(0, 20)
    assert p == 0.0 and lo == 0.0 and hi == pytest.approx(0.1611, abs=1e-4)
    p, lo, hi = rate_ci(20, 20)
    assert p == 1.0 and hi == 1.0 and lo == pytest.approx(0.8389, abs=1e-4)


@pytest.mark.parametrize("successes, n, match", [(1, 0, "n must"), (-1, 5, "successes"), (6, 5, "successes")])
def test_rate_ci_refuses_impossible_counts(successes, n, match):
    with pytest.raises(ValueError, match=match):
        rate_ci(successes, n)
