"""Confidence intervals of the evaluation tables (vo_gym.agents.stats)."""

import math

import numpy as np
import pytest

from vo_gym.agents.stats import iqm, mean_ci, paired_difference_ci, rate_ci, stratified_bootstrap_ci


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


# -- interquartile mean and the stratified bootstrap ---------------------------------------------------


def test_iqm_is_the_mean_of_the_middle_half():
    # 8 values: drop 2 at each end, mean of 3, 4, 5, 6
    assert iqm([8, 1, 7, 2, 6, 3, 5, 4]) == 4.5
    # 10 values: int(2.5) = 2 dropped at each end, so the middle 6: (3 + ... + 8) / 6
    assert iqm(np.arange(1, 11)) == pytest.approx(5.5)
    # an outlier in the top quarter does not move it; a matrix is flattened
    assert iqm([[1, 2, 3, 1000]]) == 2.5
    # fewer than 4 values: nothing to trim, the mean
    assert iqm([1.0, 2.0, 6.0]) == 3.0


def test_iqm_agrees_with_scipys_trimmed_mean():
    from scipy.stats import trim_mean

    rng = np.random.default_rng(5)
    for n in (1, 3, 4, 7, 50, 601):
        x = rng.lognormal(size=n)
        assert iqm(x) == pytest.approx(trim_mean(x, 0.25))


@pytest.mark.parametrize("statistic", [mean_ci, iqm])
@pytest.mark.parametrize(
    "bad, match",
    [
        ([], "at least one"),
        ([1.0, np.nan], "finite"),
        ([np.nan], "finite"),
        ([np.inf], "finite"),
        ([1.0, np.inf], "finite"),
    ],
)
def test_mean_ci_and_iqm_refuse_empty_and_non_finite_values(statistic, bad, match):
    with pytest.raises(ValueError, match=match):
        statistic(bad)


def test_stratified_bootstrap_interval_holds_the_true_value_and_the_statistic():
    rng = np.random.default_rng(0)
    scores = 2.0 + rng.normal(size=(5, 300))  # runs x tasks, true mean and IQM 2
    v, lo, hi = stratified_bootstrap_ci(scores, seed=1)
    assert v == pytest.approx(iqm(scores))
    assert lo < 2.0 < hi and lo < v < hi
    m, mlo, mhi = stratified_bootstrap_ci(scores, lambda x: float(np.mean(x)), seed=1)
    assert m == pytest.approx(scores.mean()) and mlo < 2.0 < mhi
    # runs resampled within each task: about the normal interval of the mean, 1.96 sd / sqrt(n) a side;
    # tasks resampled too: conservative, about sqrt(2) wider for independent noise
    normal = 2 * 1.96 / math.sqrt(scores.size)
    _, rlo, rhi = stratified_bootstrap_ci(scores, lambda x: float(np.mean(x)), seed=1, resample_tasks=False)
    assert rhi - rlo == pytest.approx(normal * math.sqrt(4 / 5), rel=0.15)
    assert mhi - mlo == pytest.approx(normal * math.sqrt(2), rel=0.15)
    # seeded
    assert stratified_bootstrap_ci(scores, seed=1) == (v, lo, hi)


def test_stratified_bootstrap_resamples_runs_within_tasks_only_when_asked():
    # every task has the same values across runs: resampling the runs alone changes nothing
    scores = np.tile(np.arange(10.0), (3, 1))
    v, lo, hi = stratified_bootstrap_ci(scores, lambda x: float(np.mean(x)), resample_tasks=False)
    assert v == lo == hi == 4.5
    # resampling the tasks too gives an interval around the mean
    v, lo, hi = stratified_bootstrap_ci(scores, lambda x: float(np.mean(x)))
    assert lo < 4.5 < hi


def test_paired_difference_is_the_mean_over_the_present_pairs():
    d = np.array([[1.0, np.nan, -1.0, 2.0], [np.nan, 0.0, 3.0, np.nan]])
    mean, lo, hi = paired_difference_ci(d, seed=0)
    assert mean == pytest.approx(1.0)  # (1 - 1 + 2 + 0 + 3) / 5
    assert -1.0 <= lo <= mean <= hi <= 3.0
    # a single run: the ordinary bootstrap of the pairs
    one = np.array([[-0.5, -0.4, -0.6, -0.5]])
    m, lo, hi = paired_difference_ci(one)
    assert m == pytest.approx(-0.5) and hi < 0


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.zeros(3), "2-D"),
        (np.full((2, 2), np.nan), "at least one pair"),
        (np.array([[1.0, np.inf]]), "finite"),
    ],
)
def test_paired_difference_refuses_bad_matrices(bad, match):
    with pytest.raises(ValueError, match=match):
        paired_difference_ci(bad)


def test_bootstrap_settings_are_checked():
    with pytest.raises(ValueError, match="level"):
        stratified_bootstrap_ci(np.ones((2, 2)), level=1.5)
    with pytest.raises(ValueError, match="n_boot"):
        stratified_bootstrap_ci(np.ones((2, 2)), n_boot=0)
    with pytest.raises(ValueError, match="scores must be finite"):
        stratified_bootstrap_ci(np.array([[1.0, np.nan]]))
