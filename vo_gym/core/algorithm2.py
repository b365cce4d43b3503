"""The paper's tuner, Algorithm 2 (evaluate lam on a grid over [0, 1], keep the minimum of F), and the
finite failure score that every tuner minimises (:func:`penalised_fitness`).

The whole grid is rolled out in one batched planner call (:func:`vo_gym.core.planner.rollout`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vo_gym.core.config import FieldConfig, FitnessConfig, PlannerConfig, RobotConfig, check_real
from vo_gym.core.global_path import GlobalPath
from vo_gym.core.planner import (
    DEFAULT_LOOKAHEAD,
    DEFAULT_SEARCH,
    BatchResult,
    RolloutResult,
    reroll,
    rollout,
    rollout_batch,
)
from vo_gym.core.scenarios import Scenario, get_scenario

__all__ = [
    "lambda_grid",
    "algorithm2",
    "GridResult",
    "algorithm2_batch",
    "GridBatch",
    "algorithm2_set",
    "SetResult",
    "penalised_fitness",
    "failure_score",
    "acceptable",
    "remaining_distance",
    "check_collisions",
    "COLLISIONS",
    "DEFAULT_FAILURE_PENALTY",
    "MAX_GRID_POINTS",
]

#: The fitness charged for a path that does not reach the goal (see :func:`penalised_fitness`).
DEFAULT_FAILURE_PENALTY: float = 1000.0


#: The most points :func:`lambda_grid` makes: resolution 1e-6 on [0, 1]. The grid is rolled out in
#: chunks, but every point's score is kept (about 100 bytes each). Raise it to go beyond.
MAX_GRID_POINTS: int = 1_000_001

#: How a path that overlaps an obstacle (``RolloutResult.collided``) is scored: ``"fail"`` (the
#: default: it is a failure, like a path that does not arrive) or ``"allow"`` (the paper's
#: collision-blind reading: only its F counts).
COLLISIONS = ("fail", "allow")


def check_collisions(collisions: str) -> str:
    """``collisions`` checked against :data:`COLLISIONS`."""
    if collisions not in COLLISIONS:
        raise ValueError(f"collisions must be one of {', '.join(COLLISIONS)}, got {collisions!r}")
    return collisions


def acceptable(res: RolloutResult | BatchResult, collisions: str = "fail") -> np.ndarray:
    """Which paths count as successes, shape ``(B,)``: reached, and (``collisions="fail"``) collision-free."""
    if check_collisions(collisions) == "allow":
        return np.asarray(res.reached, dtype=bool)
    return res.reached & ~res.collided


def _constants(res: RolloutResult | BatchResult, rows: np.ndarray):
    """The goal, start-goal distance and robot radius of ``rows`` (one each for a :class:`RolloutResult`;
    per row for a :class:`~vo_gym.core.planner.BatchResult` or a rollout of the differential-drive robot,
    :class:`vo_gym.core.drive.DriveResult`, whose radius is one for every row)."""
    if isinstance(res, RolloutResult):
        return res.scenario.goal, res.scenario.distance, res.robot.radius
    radius = np.broadcast_to(np.asarray(res.radius, dtype=np.float64), (len(res),))
    return res.goal[rows], res.distance[rows], radius[rows]


def remaining_distance(res: RolloutResult | BatchResult) -> np.ndarray:
    """Distance from each path's last point to the goal, metres, shape ``(B,)`` (0 when it arrived).

    Uses the rollout's final points (``end``) when it has them, else its recorded points. ``res`` may
    also be a :class:`~vo_gym.core.planner.BatchResult` (a goal per row).
    """
    out = np.zeros(len(res))
    lost = np.flatnonzero(~res.reached)
    if lost.size:
        final = getattr(res, "end", None)  # the planner's final points, known without the paths
        if final is not None:
            last = np.asarray(final)[lost][:, :2]  # a DriveResult's end is the state (x, y, theta, v, w)
        else:
            last = res.points[res.offsets[lost + 1] - 1]
        out[lost] = np.hypot(*(last - _constants(res, lost)[0]).T)
    return out


def failure_score(
    fitness: np.ndarray,
    reached: np.ndarray,
    collided: np.ndarray,
    remaining: np.ndarray,
    distance: np.ndarray | float,
    min_clearance: np.ndarray,
    radius: np.ndarray | float,
    penalty: float = DEFAULT_FAILURE_PENALTY,
    collisions: str = "fail",
) -> np.ndarray:
    """:func:`penalised_fitness` of paths given by their outcomes, arrays of shape ``(B,)``: the one formula.

    ``fitness`` (F, ``inf`` where not reached), ``reached``, ``collided``, ``remaining`` (metres from each
    path's last point to the goal; read only where not reached), ``distance`` (the start-goal distance),
    ``min_clearance`` (the smallest ``min_i rho_i - R_r`` along the path; read only where collided) and
    ``radius`` (``R_r``), one number or one per path. Any maker of paths uses it: the core planner's
    rollouts (:func:`penalised_fitness`) and the pymunk world's episodes (``vo_gym/SceneLambda-v0`` on
    moving obstacles).
    """
    reached = np.asarray(reached, dtype=bool)
    collided = np.asarray(collided, dtype=bool)
    ok = reached if check_collisions(collisions) == "allow" else reached & ~collided
    out = np.where(ok, np.minimum(fitness, penalty), penalty)
    if not ok.all():
        fail = np.flatnonzero(~ok)
        frac = np.zeros(fail.size)
        missed = ~reached[fail]
        if missed.any():
            rows = fail[missed]
            frac[missed] = np.asarray(remaining, dtype=np.float64)[rows] / _rows_of(distance, rows)
        if collisions == "fail":
            hit = collided[fail]
            depth = np.maximum(-np.asarray(min_clearance)[fail], 0.0) / _rows_of(radius, fail)
            frac = np.where(hit, np.maximum(frac, depth), frac)
        out[fail] = penalty * (1.0 + np.minimum(frac, 1.0))
    return out


def _rows_of(value: np.ndarray | float, rows: np.ndarray):
    """``value[rows]``, or ``value`` itself when it is one number for every row."""
    return value if np.ndim(value) == 0 else np.asarray(value)[rows]


def penalised_fitness(
    res: RolloutResult | BatchResult,
    penalty: float = DEFAULT_FAILURE_PENALTY,
    collisions: str = "fail",
    *,
    remaining: np.ndarray | None = None,
) -> np.ndarray:
    """A finite stand-in for F, shape ``(B,)``: what tuners minimise and what the env's reward negates.

    - A success (see :func:`acceptable`): ``min(F, penalty)`` (F itself unless it exceeds the penalty).
    - A failure: ``penalty * (1 + min(max(r / D, c / R_r), 1))``. ``r`` is the distance from the
      path's last point to the goal (0 when it arrived) and ``D`` the start-goal distance; ``c`` is,
      for a path that overlaps an obstacle (``collided``, counted with ``collisions="fail"``), how
      deep it went, ``R_r - min_i rho_i`` (its ``-min_clearance``, 0 when the overlap lies between
      two path points), and ``R_r`` the robot's radius. Every failure therefore scores between
      ``penalty`` and ``2 * penalty``, worse than any success, and a failure that ends nearer the
      goal, or collides less deeply, scores better, which gives local searches (CMA-ES) a slope to
      follow out of a region where every lam fails, instead of a flat plateau.

    ``collisions="allow"`` is the paper's collision-blind score: a colliding path that arrives counts
    with its F. ``remaining``: the paths' final distances to the goal (default
    :func:`remaining_distance`, which needs the points or final positions of the paths that did not
    arrive). ``res`` may also be a :class:`~vo_gym.core.planner.BatchResult` (its rows' own goals, distances
    and radii) or a :class:`vo_gym.core.drive.DriveResult`. The formula is :func:`failure_score`'s.
    """
    if remaining is None:
        remaining = remaining_distance(res) if not np.all(res.reached) else np.zeros(len(res))
    if isinstance(res, RolloutResult):
        distance, radius = res.scenario.distance, res.robot.radius
    else:  # a BatchResult or a DriveResult: per-row distances (a DriveResult's radius is one number)
        distance, radius = res.distance, res.radius
    return failure_score(
        res.fitness, res.reached, res.collided, remaining, distance, res.min_clearance, radius, penalty,
        collisions,
    )  # fmt: skip


def lambda_grid(resolution: float = 0.01, low: float = 0.0, high: float = 1.0) -> np.ndarray:
    """Grid points ``low, low + resolution, ..., high`` (``high`` included; rounded to the resolution);
    at most :data:`MAX_GRID_POINTS`."""
    r = check_real("resolution", resolution, positive=True)
    lo = check_real("low", low, nonnegative=True)
    hi = check_real("high", high, nonnegative=True)
    if hi <= lo:
        raise ValueError(f"high must be > low, got low={lo} and high={hi}")
    if r > hi - lo:
        raise ValueError(f"resolution must be at most high - low = {hi - lo}, got {r}")
    count = (hi - lo) / r + 1e-9
    if count >= MAX_GRID_POINTS:
        raise ValueError(
            f"a grid of resolution {r:g} over [{lo:g}, {hi:g}] has {math.floor(count) + 1:.4g} points, more "
            f"than the cap of {MAX_GRID_POINTS} (vo_gym.core.algorithm2.MAX_GRID_POINTS; resolution 1e-6 on "
            "[0, 1]): coarsen the resolution, or raise the cap to go beyond it"
        )
    n = int(math.floor(count)) + 1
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
        """The best lam's path (rolled out again when the grid was rolled out without paths)."""
        if self.rollout.has_paths:
            return self.rollout.path(self.index)

        return reroll(self.rollout, self.index).path(0)


def algorithm2(
    robot: RobotConfig,
    scenario: Scenario | str = "paper-a3",
    *,
    resolution: float = 0.01,
    field: FieldConfig | None = None,
    fitness: FitnessConfig | None = None,
    planner: PlannerConfig | None = None,
    collision_blind: bool = False,
    record_paths: bool = True,
    guide: GlobalPath | str | None = None,
    lookahead: float = DEFAULT_LOOKAHEAD,
    search: float = DEFAULT_SEARCH,
) -> GridResult:
    """Algorithm 2: roll out every lam of :func:`lambda_grid` on ``scenario``, keep the minimum F.

    By default a path that overlaps an obstacle (``collided``) is not a candidate: the result is the
    lowest F among the paths that reach the goal without a collision. ``collision_blind=True`` is the
    paper's own choice, the lowest F among every path that reaches the goal.

    ``record_paths=False`` keeps only the scores of the grid (a fine grid's paths need far more memory
    than its scores); :attr:`GridResult.best_path` then rolls the best lam out again.

    ``guide``, ``lookahead``, ``search``: roll out along a global path (:func:`vo_gym.core.planner.rollout`).

    Raises ``ValueError`` when no lam of the grid qualifies.
    """
    grid = lambda_grid(resolution)
    res = rollout(
        get_scenario(scenario),
        robot,
        grid,
        field=field,
        fitness=fitness,
        planner=planner,
        record_paths=record_paths,
        guide=guide,
        lookahead=lookahead,
        search=search,
    )
    ok = acceptable(res, "allow" if collision_blind else "fail")
    if not ok.any():
        if res.reached.any():
            raise ValueError(
                f"every lam in [0, 1] that reaches the goal of scenario {res.scenario.name!r} with {robot} "
                "collides with an obstacle (collision_blind=True, --collision-blind on the command line, "
                "keeps the paper's collision-blind choice)"
            )
        raise ValueError(
            f"no lam in [0, 1] reaches the goal of scenario {res.scenario.name!r} with {robot}: "
            "every fitness is +inf"
        )
    F = np.where(ok, res.fitness, np.inf)
    i = int(np.argmin(F))
    return GridResult(lam=float(grid[i]), index=i, grid=grid, rollout=res)


@dataclass(frozen=True)
class GridBatch:
    """The outcome of :func:`algorithm2_batch`: Algorithm 2 for each of C robot configurations.

    Attributes:
        lam: the best lam of each configuration, shape ``(C,)`` (``nan`` where no lam qualifies).
        index: its position in ``grid`` (``-1`` where none qualifies).
        fitness: its F (``inf`` where none qualifies).
        grid: the lam values evaluated (the same for every configuration).
        rollout: the batched rollout, configuration ``c``'s lam ``k`` at row ``c * len(grid) + k``.
    """

    lam: np.ndarray
    index: np.ndarray
    fitness: np.ndarray
    grid: np.ndarray
    rollout: BatchResult

    @property
    def found(self) -> np.ndarray:
        """Which configurations have a qualifying lam."""
        return self.index >= 0


def algorithm2_batch(
    robots: RobotConfig | list | tuple,
    scenarios: Scenario | str | list | tuple = "paper-a3",
    *,
    resolution: float = 0.01,
    field: FieldConfig | None = None,
    fitness: FitnessConfig | None = None,
    planner: PlannerConfig | None = None,
    collision_blind: bool = False,
    record_paths: bool = False,
    guide: GlobalPath | str | None | Sequence[GlobalPath | str | None] = None,
    lookahead: float = DEFAULT_LOOKAHEAD,
    search: float = DEFAULT_SEARCH,
) -> GridBatch:
    """:func:`algorithm2` for many configurations (robot ``i`` on scenario ``i``, or one scenario for all) at
    once.

    Every configuration's grid is rolled out in one :func:`vo_gym.core.planner.rollout_batch` call
    (``C * len(grid)`` rows), and each configuration keeps the lowest F among its qualifying lam, as
    :func:`algorithm2` does (the same lam, bit for bit). A configuration where no lam qualifies gets
    ``lam = nan`` instead of an error (see :attr:`GridBatch.found`). ``guide``, ``lookahead``, ``search``:
    along a global path, as in :func:`vo_gym.core.planner.rollout_batch` (one for all, or one per
    configuration).
    """
    robs = list(robots) if isinstance(robots, (list, tuple)) else [robots]
    C = len(robs)
    if C == 0:
        raise ValueError("robots must hold at least one RobotConfig, got none")
    scs = list(scenarios) if isinstance(scenarios, (list, tuple)) else [scenarios] * C
    if len(scs) != C:
        raise ValueError(f"scenarios must be one scenario or one per robot ({C}), got {len(scs)}")
    grid = lambda_grid(resolution)
    G = grid.size
    per = isinstance(guide, (list, tuple))
    if per and len(guide) != C:
        raise ValueError(f"guide must be one item or one per robot ({C}), got {len(guide)}")
    res = rollout_batch(
        [sc for sc in scs for _ in range(G)], [r for r in robs for _ in range(G)], np.tile(grid, C),
        field=field, fitness=fitness, planner=planner, record_paths=record_paths,
        guide=[g for g in guide for _ in range(G)] if per else guide,
        lookahead=np.repeat(np.broadcast_to(np.asarray(lookahead, dtype=np.float64), (C,)), G),
        search=np.repeat(np.broadcast_to(np.asarray(search, dtype=np.float64), (C,)), G),
    )  # fmt: skip
    ok = acceptable(res, "allow" if collision_blind else "fail").reshape(C, G)
    F = np.where(ok, res.fitness.reshape(C, G), np.inf)
    index = np.where(ok.any(axis=1), np.argmin(F, axis=1), -1)
    rows = np.arange(C)
    best = np.where(index >= 0, F[rows, np.maximum(index, 0)], np.inf)
    lam = np.where(index >= 0, grid[np.maximum(index, 0)], np.nan)
    return GridBatch(lam=lam, index=index, fitness=best, grid=grid, rollout=res)


@dataclass(frozen=True)
class SetResult:
    """The outcome of :func:`algorithm2_set`: one robot, a lam grid, a set of S scenarios.

    Attributes:
        lam: the best single lam for the whole set: the lowest mean :func:`penalised_fitness` over the
            scenarios (the smallest such lam on ties).
        index: its position in ``grid``.
        grid: the lam values evaluated, shape ``(G,)``.
        score: the mean penalised fitness of each lam over the set, ``(G,)``.
        success: the fraction of the set on which each lam succeeds (:func:`acceptable`), ``(G,)``.
        per_scenario: Algorithm 2 on each scenario alone (its own best lam; ``rollout`` holds every row,
            scenario ``s``'s lam ``k`` at row ``s * G + k``).
    """

    lam: float
    index: int
    grid: np.ndarray
    score: np.ndarray
    success: np.ndarray
    per_scenario: GridBatch


def algorithm2_set(
    robot: RobotConfig,
    scenarios: str | Path | Scenario | Iterable[str | Path | Scenario],
    *,
    resolution: float = 0.01,
    field: FieldConfig | None = None,
    fitness: FitnessConfig | None = None,
    planner: PlannerConfig | None = None,
    collision_blind: bool = False,
    penalty: float = DEFAULT_FAILURE_PENALTY,
    guide: GlobalPath | str | None | Sequence[GlobalPath | str | None] = None,
    lookahead: float = DEFAULT_LOOKAHEAD,
    search: float = DEFAULT_SEARCH,
) -> SetResult:
    """Algorithm 2 over a set of scenarios (``scenario_set("barn-train")``, say) in one batched call: every
    lam of the grid on every scenario (:func:`algorithm2_batch`), each scenario's own best lam, and the best
    single lam for the set (the lowest mean :func:`penalised_fitness`, so that a lam that fails on some
    scenarios is charged for them). ``scenarios``: a spec for :func:`vo_gym.core.scenarios.scenario_set` or
    a sequence of scenarios; ``guide``: as in :func:`algorithm2_batch` (``"plan"``: each scenario's global
    path for the robot).
    """
    from vo_gym.core.scenarios import scenario_set

    scs = scenario_set(scenarios)
    if not scs:
        raise ValueError(f"scenarios must hold at least one scenario, got {scenarios!r}")
    penalty = check_real("penalty", penalty, positive=True)
    out = algorithm2_batch(
        [robot] * len(scs), scs, resolution=resolution, field=field, fitness=fitness, planner=planner,
        collision_blind=collision_blind, guide=guide, lookahead=lookahead, search=search,
    )  # fmt: skip
    collisions = "allow" if collision_blind else "fail"
    G = out.grid.size
    pen = penalised_fitness(out.rollout, penalty, collisions).reshape(len(scs), G)
    ok = acceptable(out.rollout, collisions).reshape(len(scs), G)
    score = pen.mean(axis=0)
    i = int(np.argmin(score))
    return SetResult(
        lam=float(out.grid[i]), index=i, grid=out.grid, score=score, success=ok.mean(axis=0), per_scenario=out
    )
