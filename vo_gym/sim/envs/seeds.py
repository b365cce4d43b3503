"""The seeds of a vector env's reset: what ``reset(seed=...)`` of the native vector envs gives each env."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def vector_seeds(seed: int | Sequence[int | None] | None, n: int) -> list[int | None]:
    """The seed of each of ``n`` envs: ``None`` for all, ``seed + i`` for an int, or a list of ``n`` seeds
    (Gymnasium's rule for a vector env's reset)."""
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        return [int(seed) + i for i in range(n)]
    if isinstance(seed, Sequence) and not isinstance(seed, str) and len(seed) == n:
        return list(seed)
    raise ValueError(f"seed must be None, an int or a list of {n} seeds, got {seed!r}")
