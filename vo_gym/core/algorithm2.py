"""The paper's tuner, Algorithm 2 (evaluate lam on a grid over [0, 1], keep the minimum of F), and the
finite failure score that every tuner minimises (:func:`penalised_fitness`).

The whole grid is rolled out in one batched planner call (:func:`vo_gym.core.planner.rollout`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vo_gym.core.config import FieldConfig, FitnessConfig, PlannerConfig, RobotConfig, check_real
from vo_gym.core.planner import RolloutResult, rollout
from vo_gym.core.scenarios import Scenario, get_scenario

__all__ = ["lambda_grid", "algorithm2", "GridResult", "penalised_fitness", "DEFAULT_FAILURE_PENALTY"]

#: The fitness charged for a path that does not reach the goal (see :func:`penalised_fitness`).
DEFAULT_FAILURE_PENALTY: float = 1000.0


def penalised_fitness(res: RolloutResult, penalty: float = DEFAULT_FAILURE_PENALTY) -> np.ndarray:
    """A finite stand-in for F, shape ``(B,)``: what tuners minimise and what the env's reward negates.

    - A path that reaches the goal: ``min(F, penalty)`` (F itself unless it exceeds the penalty).
    - A path that does not (``F = +inf``): ``penalty * (1 + min(r / D, 1))``, with ``r`` the distance
      from its last point to the goal and ``D`` the start-goal distance. Every failure therefore
      scores between ``penalty`` and ``2 * penalty``, worse than any path that arrives, and a failure
      that ends nearer the goal scores better, which gives local searches (CMA-ES) a slope to follow
      out of a region where every lam fails, instead of a flat plateau.

    ``res`` must have been rolled out with ``record_paths=True`` when some path failed.
    """
    reached = res.reached
    out = np.where(reached, np.minimum(res.fitness, penalty), penalty)
    if not reached.all():
        fail = np.flatnonzero(~reached)
        last = res.points[res.offsets[fail + 1] - 1]
        remaining = np.hypot(*(last - res.scenario.goal).T)
        out[fail] = penalty * (1.0 + np.minimum(remaining / res.scenario.distance, 1.0))
    return out



def lambda_grid(resolution: float = 0.01, low: float = 0.0, high: float = 1.0) -> np.ndarray:
    """Grid points ``low, low + resolution, ..., high`` (``high`` included; rounded to the resolution)."""
    r = check_real("resolution", resolution, positive=True)
    lo = check_real("low", low, nonnegative=True)
    hi = check_real("high", high, nonnegative=True)
    if hi <= lo:
        raise ValueError(f"high must be > low, got low={lo} and high={hi}")
    if r > hi - lo:
        raise ValueError(f"resolution must be at most high - low = {hi - lo}, got {r}")
    n = int(np.floor((hi - lo) / r + 1e-9)) + 1
    grid = lo + r * np.arange(n)
    # keep the printed values exact: 0.48, not 0.48000000000000004
    decimals = max(0, int(np.ceil(-np.log10(r))) + 2)
    return np.round(grid, decimals)


@dataclass(frozen=True)
class GridResult:
    """The outcome of Algorithm 2.

    Attributes:
        lam: the best lam (lowest F; the smallest such lam on ties).
        index: its position in ``grid``.
        grid: the lam values evaluated.
        rollout: the batched rollout of the whole grid (fitness terms and paths).
    """

    lam: float
    index: int
    grid: np.ndarray
    rollout: RolloutResult

    @property
    def fitness(self) -> float:
        return float(self.rollout.fitness[self.index])

    def summary(self) -> dict:
        """Plain numbers of the best lam: ``lambda, fitness, alphapath, d, min_safe, reached, ...``."""
        return self.rollout.summary(self.index)

    @property
    def best_path(self) -> np.ndarray:
        return self.rollout.path(self.index)


def algorithm2(
    robot: RobotConfig,
    scenario: Scenario | str = "paper-a3",
    *,
    resolution: float = 0.01,
    field: FieldConfig | None = None,
    fitness: FitnessConfig | None = None,
    planner: PlannerConfig | None = None,
) -> GridResult:
    """Algorithm 2: roll out every lam of :func:`lambda_grid` on ``scenario``, keep the minimum F.

    Raises ``ValueError`` when no lam of the grid reaches the goal.
    """
    grid = lambda_grid(resolution)
    res = rollout(get_scenario(scenario), robot, grid, field=field, fitness=fitness, planner=planner)
    if not np.isfinite(res.fitness).any():
        raise ValueError(
            f"no lam in [0, 1] reaches the goal of scenario {res.scenario.name!r} with {robot}: "
            "every fitness is +inf"
        )
    i = res.best()
    return GridResult(lam=float(grid[i]), index=i, grid=grid, rollout=res)
