"""Confidence intervals for evaluation tables (NumPy only).

- :func:`mean_ci`: a percentile bootstrap of the mean, seeded, so that a table is reproducible.
- :func:`rate_ci`: the Wilson score interval of a success rate.
- :func:`iqm`: the interquartile mean (rliable's aggregate: the mean of the middle 50 %, as
  ``scipy.stats.trim_mean(x, 0.25)``).
- :func:`stratified_bootstrap_ci`: a percentile bootstrap of a statistic of a ``runs x tasks`` score
  matrix, resampling the runs within each task (rliable's stratified bootstrap) and, by default, the
  tasks too (here the tasks are held-out scenarios, themselves a sample).
- :func:`paired_difference_ci`: the mean of a ``runs x seeds`` matrix of paired differences with
  missing pairs (NaN), with the same bootstrap.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["mean_ci", "rate_ci", "iqm", "stratified_bootstrap_ci", "paired_difference_ci", "Z95"]

Z95 = 1.959963984540054


def mean_ci(values, level: float = 0.95, n_boot: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """``(mean, low, high)`` of finite ``values``: the sample mean and a percentile-bootstrap interval.

    Raises ``ValueError`` if a value is NaN or infinite (the caller must decide what a failure
    counts as), or if there are none.
    """
    x = np.asarray(values, dtype=np.float64).ravel()
    if x.size == 0:
        raise ValueError("values must hold at least one number, got none")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"values must be finite, got {x[~np.isfinite(x)][:3].tolist()} among them")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    mean = float(x.mean())
    if x.size == 1:
        return mean, mean, mean
    rng = np.random.default_rng(seed)
    boots = x[rng.integers(0, x.size, size=(n_boot, x.size))].mean(axis=1)
    lo, hi = np.quantile(boots, [(1 - level) / 2, (1 + level) / 2])
    return mean, float(lo), float(hi)


def rate_ci(successes: int, n: int, z: float = Z95) -> tuple[float, float, float]:
    """``(rate, low, high)``: the Wilson score interval for ``successes`` out of ``n`` trials."""
    if n <= 0:
        raise ValueError(f"n must be >= 1, got {n}")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, n={n}], got {successes}")
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return p, max(0.0, centre - half), min(1.0, centre + half)


def iqm(values) -> float:
    """The interquartile mean of finite ``values`` (any shape): the mean after dropping
    ``floor(n / 4)`` values at each end of the sorted ``n`` values (``scipy.stats.trim_mean(x, 0.25)``)."""
    x = np.sort(np.asarray(values, dtype=np.float64).ravel())
    if x.size == 0:
        raise ValueError("values must hold at least one number, got none")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"values must be finite, got {x[~np.isfinite(x)][:3].tolist()} among them")
    k = int(0.25 * x.size)
    return float(x[k : x.size - k].mean())


def _matrix(scores, what: str, allow_nan: bool = False) -> np.ndarray:
    m = np.asarray(scores, dtype=np.float64)
    if m.ndim != 2 or m.shape[0] < 1 or m.shape[1] < 1:
        raise ValueError(f"{what} must be a 2-D runs x tasks array, got shape {m.shape}")
    bad = np.isinf(m) | (np.isnan(m) if not allow_nan else False)
    if np.any(bad):
        raise ValueError(
            f"{what} must be finite{' or NaN' if allow_nan else ''}, got {m[bad][:3].tolist()} among them"
        )
    return m


def _check_boot(level: float, n_boot: int) -> None:
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    if isinstance(n_boot, bool) or not isinstance(n_boot, (int, np.integer)) or n_boot < 1:
        raise ValueError(f"n_boot must be a whole number >= 1, got {n_boot!r}")


def _resamples(m: np.ndarray, n_boot: int, seed: int, resample_tasks: bool):
    """``n_boot`` resampled matrices: runs drawn with replacement within each task (column), and the
    columns themselves drawn with replacement when ``resample_tasks``."""
    rng = np.random.default_rng(seed)
    runs, tasks = m.shape
    for _ in range(n_boot):
        cols = rng.integers(0, tasks, size=tasks) if resample_tasks else np.arange(tasks)
        rows = rng.integers(0, runs, size=(runs, tasks))
        yield m[rows, cols[None, :]]


def stratified_bootstrap_ci(
    scores,
    statistic=None,
    *,
    level: float = 0.95,
    n_boot: int = 2000,
    seed: int = 0,
    resample_tasks: bool = True,
) -> tuple[float, float, float]:
    """``(statistic(scores), low, high)`` for a ``runs x tasks`` matrix of finite scores.

    Each bootstrap replicate draws, for every task, the runs with replacement (rliable's stratified
    bootstrap); with ``resample_tasks`` (default) the tasks are drawn with replacement too, so that
    the interval also covers the sampling of the tasks (held-out scenarios); for independent noise
    that interval is conservative, about sqrt(2) wider than the normal one. ``statistic`` maps a
    matrix to a number (default :func:`iqm`); the interval is the percentile one.
    """
    m = _matrix(scores, "scores")
    _check_boot(level, n_boot)
    stat = iqm if statistic is None else statistic
    value = float(stat(m))
    boots = np.array([stat(r) for r in _resamples(m, n_boot, seed, resample_tasks)], dtype=np.float64)
    lo, hi = np.quantile(boots, [(1 - level) / 2, (1 + level) / 2])
    return value, float(lo), float(hi)


def paired_difference_ci(
    diffs, *, level: float = 0.95, n_boot: int = 2000, seed: int = 0, resample_tasks: bool = True
) -> tuple[float, float, float]:
    """``(mean, low, high)`` of a ``runs x seeds`` matrix of paired differences, NaN where a pair is
    missing (e.g. one of the two did not reach the goal): the mean over the present pairs and the
    bootstrap of :func:`stratified_bootstrap_ci` (replicates without a pair are dropped)."""
    m = _matrix(diffs, "diffs", allow_nan=True)
    _check_boot(level, n_boot)
    if not np.any(np.isfinite(m)):
        raise ValueError("diffs must hold at least one pair (a finite entry), got none")
    value = float(np.nanmean(m))
    boots = []
    for r in _resamples(m, n_boot, seed, resample_tasks):
        ok = np.isfinite(r)
        if ok.any():
            boots.append(r[ok].mean())
    lo, hi = np.quantile(np.asarray(boots), [(1 - level) / 2, (1 + level) / 2])
    return value, float(lo), float(hi)
