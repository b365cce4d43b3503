"""Confidence intervals for evaluation tables (NumPy only).

- :func:`mean_ci`: a percentile bootstrap of the mean, seeded, so that a table is reproducible.
- :func:`rate_ci`: the Wilson score interval of a success rate.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["mean_ci", "rate_ci", "Z95"]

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
