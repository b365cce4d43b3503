"""The paper's Algorithm 2 as a tuner: every point of a grid, the lowest score wins.

:mod:`vo_gym.core.algorithm2` holds the algorithm itself (:func:`~vo_gym.core.algorithm2.lambda_grid`,
:func:`~vo_gym.core.algorithm2.algorithm2`, :class:`~vo_gym.core.algorithm2.GridResult`, re-exported
here); :class:`GridTuner` puts it behind the tuner interface of :mod:`vo_gym.agents.tuning.base`, so that it
scores an :class:`~vo_gym.agents.tuning.objective.Objective` (several scenarios, several parameters, the
same failure rule as every other tuner). On one scenario with lam alone, it picks the lam that
:func:`~vo_gym.core.algorithm2.algorithm2` picks.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vo_gym.agents.tuning.base import Recorder, Tuner
from vo_gym.agents.tuning.objective import Objective
from vo_gym.core.algorithm2 import MAX_GRID_POINTS, GridResult, algorithm2, lambda_grid
from vo_gym.core.config import check_real

__all__ = ["GridTuner", "GridResult", "algorithm2", "lambda_grid", "CHUNK"]

#: Candidates per batched evaluation (one planner call over every scenario each, or several of at most
#: :data:`vo_gym.agents.tuning.objective.MAX_ROWS_PER_CALL` rows).
CHUNK = 16384


class GridTuner(Tuner):
    """The paper's Algorithm 2 behind the tuner interface: every point of a grid, lowest score wins.

    With lam alone the grid is :func:`vo_gym.core.algorithm2.lambda_grid` over lam's bounds, with
    ``resolution`` (when given; the budget must then hold the whole grid) or ``budget`` points
    (default 101: resolution 0.01 on [0, 1], the values ``vo-gym tune`` has always used). With
    several parameters it is the full factorial grid of ``floor(budget ** (1 / P))`` points per
    axis (log-spaced for log-scale parameters; default 11 per axis). Points are evaluated in
    ascending order (lam varying fastest), so ties go to the smallest lam, as in Algorithm 2.
    Deterministic: the seed is ignored.
    """

    name = "grid"

    def __init__(
        self, *, seed: int | None = None, progress: bool = False, resolution: float | None = None
    ) -> None:
        super().__init__(seed=None, progress=progress)
        self.resolution = None if resolution is None else check_real("resolution", resolution, positive=True)

    def default_budget(self, n_params: int) -> int:
        if n_params == 1 and self.resolution is not None:
            return 1 << 62  # the grid's own size (checked in points())
        return 101 if n_params == 1 else 11**n_params

    def points(self, objective: Objective, budget: int) -> np.ndarray:
        """The grid, ``(N, P)`` with ``N <= budget``."""
        p0 = objective.params[0]
        if objective.dim == 1:
            if self.resolution is not None:
                g = lambda_grid(self.resolution, p0.low, p0.high)
                if len(g) > budget:
                    raise ValueError(
                        f"a grid of resolution {self.resolution} has {len(g)} points, more than the "
                        f"budget of {budget} evaluations: raise --budget or coarsen --resolution"
                    )
                return g[:, None]
            if budget < 2:
                return np.array([[p0.x0]])
            return lambda_grid((p0.high - p0.low) / (budget - 1), p0.low, p0.high)[:budget, None]
        n = int(math.floor(budget ** (1.0 / objective.dim) + 1e-9))
        if n < 2:
            raise ValueError(
                f"a grid over {objective.dim} parameters needs a budget of at least {2**objective.dim} "
                f"(2 points per axis), got {budget}"
            )
        if n**objective.dim > MAX_GRID_POINTS:
            raise ValueError(
                f"a grid of {n} points per axis over {objective.dim} parameters has {n**objective.dim:.4g} "
                f"points, more than the cap of {MAX_GRID_POINTS} (vo_gym.core.algorithm2.MAX_GRID_POINTS): "
                "lower the budget, or raise the cap to go beyond it"
            )
        axes = [p.from_unit(np.linspace(0.0, 1.0, n)) for p in objective.params]
        mesh = np.meshgrid(*axes[::-1], indexing="ij")  # the first parameter (lam) varies fastest
        return np.stack([m.reshape(-1) for m in mesh[::-1]], axis=1)

    def _recorder(self, objective: Objective, budget: int) -> Recorder:
        self._points = self.points(objective, budget)
        return Recorder(objective, len(self._points), progress=self.progress, desc=self.name)

    def _run(self, objective: Objective, recorder: Recorder) -> dict[str, Any]:
        pts = self._points
        for i in range(0, len(pts), CHUNK):
            recorder.evaluate(pts[i : i + CHUNK])
        return {"grid_points": len(pts)}
