"""The paper's constant-step planner, batched over the robot size factor lam.

One call of :func:`rollout` moves a whole population of robots, one per lam, on one scenario:
each moves ``step`` metres along ``F / |F|`` per step until it is within ``step`` of the goal (the
goal is then the path's last point), its step budget runs out, or the force is exactly zero. The
fitness terms are accumulated along the way with the array kernels of :mod:`vo_gym.core.fitness`,
the direction is :func:`vo_gym.core.forces.direction_xy`, so a rollout returns paths and their
scores in one pass. Finished paths leave the working set, so the cost is proportional to the total
number of points; large batches run in chunks of :attr:`WorkLimits.chunk` rows, so that the memory
stays bounded when paths are not recorded.

:func:`rollout_batch` is the same loop with a robot and a scenario per row (its rows equal
:func:`rollout`'s bit for bit): what a vector env of one-step tuning episodes needs, N configurations
at once.

Real worlds (docs/model.md, "Obstacles on a grid", "Along a global path"): a scenario with ``groups``
(a map's regions, BARN's touching cylinders) or with more circles than :attr:`WorkLimits.index_above`
runs on :class:`_BlockSet`: at each point a row gathers the circles its bucket of the scenario's spatial
index lists (:mod:`vo_gym.core.spatial`: those within reach and the candidates for the nearest one) into
a padded block, and the repulsion sums one push per obstacle over the pairs within ``rho0``
(:func:`vo_gym.core.forces.nearest_of_groups`, ``repulsion_sums``, ``direction_sums``); a scenario of
the paper's kind (at most 32 circles, no groups) takes the loop over every circle below, unchanged.
``guide=`` makes the field's goal a lookahead point on a global path (:class:`_GuideState`, the
progress carried from point to point as :func:`vo_gym.core.global_path.lookahead` defines it).

Contacts are flagged as the pymunk world flags them: a point where the robot overlaps an obstacle,
a straight move between two points that passes through an obstacle inflated by the robot's radius
(:func:`vo_gym.core.geometry.segment_hits_circle`), or a point outside the scenario's ``bounds``.

:class:`Reading` holds the alternative readings of the paper that the reproduction compares (where
the virtual obstacle pushes, the exponent of its strength, the window of ``d``); its default is
docs/model.md's reading. :class:`WorkLimits` holds the caps on one call's work, checked before
anything is allocated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import field as dataclass_field  # RolloutResult has a field named "field"
from functools import cached_property
from typing import NamedTuple

import numpy as np

from vo_gym.core.config import (
    FieldConfig,
    FitnessConfig,
    PlannerConfig,
    RobotConfig,
    check_lambdas,
    check_real,
)
from vo_gym.core.fitness import FitnessTerms, closest_term, combine, safe_values, turn_term, window_term
from vo_gym.core.forces import (
    PUSHES,
    direction_sums,
    direction_xy,
    lambda_weights,
    nearest_of_groups,
    repulsion_sums,
)
from vo_gym.core.geometry import outside_box, segment_hits_circle
from vo_gym.core.global_path import GlobalPath, plan_global_path
from vo_gym.core.scenarios import Scenario, get_scenario

__all__ = [
    "Reading",
    "MODEL_READING",
    "WorkLimits",
    "RolloutResult",
    "rollout",
    "reroll",
    "BatchResult",
    "rollout_batch",
    "DEFAULT_LOOKAHEAD",
    "DEFAULT_SEARCH",
]

_NO_ROWS = np.empty(0, dtype=np.intp)
#: The lookahead distance along a global path (metres; docs/model.md, "Along a global path").
DEFAULT_LOOKAHEAD: float = 0.5
#: How far ahead of its progress a robot's projection onto the path is searched (metres).
DEFAULT_SEARCH: float = 2.0
_PLAN_CACHE: dict[int, tuple] = {}
# the reductions of the loop without the Python wrappers of ndarray.any / .min (a call per step each)
_any = np.logical_or.reduce
_min = np.minimum.reduce
_max = np.maximum.reduce


@dataclass(frozen=True)
class Reading:
    """How the planner reads the paper; the default is docs/model.md's reading.

    Attributes:
        push: where the virtual obstacle pushes the robot, one of
            :data:`vo_gym.core.forces.PUSHES` (``"goal"``: docs/model.md).
        exponent: its strength is ``1 / lam^exponent`` (> 0; docs/model.md: 3).
        window: ``d`` (3.6) over the window A..B (docs/model.md); ``False``: over the whole path.
    """

    push: str = "goal"
    exponent: float = 3.0
    window: bool = True

    def __post_init__(self) -> None:
        if self.push not in PUSHES:
            raise ValueError(f"push must be one of {PUSHES}, got {self.push!r}")
        object.__setattr__(self, "exponent", check_real("exponent", self.exponent, positive=True))
        if not isinstance(self.window, bool):
            raise ValueError(f"window must be True or False, got {self.window!r}")


#: docs/model.md's reading.
MODEL_READING = Reading()


@dataclass(frozen=True)
class WorkLimits:
    """Caps on the work of one :func:`rollout`, checked before anything is allocated.

    Attributes:
        max_budget: the largest step budget per path (steps): a path's time. With the default budget
            factor (10) it refuses a step below 1e-6 of the start-goal distance.
        max_bytes: the largest memory estimate, bytes: the per-row outputs, plus with
            ``record_paths`` the points, ``B * (budget + 2)`` at 40 bytes each (a bound: paths
            usually end long before their budget).
        chunk: rows rolled out together (larger batches run chunk after chunk; > 0): the memory of
            one chunk's arrays.
        index_above: a scenario with more circles than this is rolled out on a spatial index
            (:mod:`vo_gym.core.spatial`): each point reads only the circles within reach and the
            candidates for the nearest one; with fewer (and without ``groups``), every circle at every
            point, as the paper's scenarios always are. The results are the same within rounding.
        block_bytes: the memory of one chunk's gathered circles on the index (about
            ``rows x width x 120`` bytes, ``width`` the index's longest list): a chunk has fewer rows
            when it would exceed it.
    """

    max_budget: int = 10_000_000
    max_bytes: float = 4 * 2**30
    chunk: int = 16384
    index_above: int = 32
    block_bytes: float = 256 * 2**20

    def __post_init__(self) -> None:
        for name in ("max_budget", "chunk"):
            v = check_real(name, getattr(self, name), positive=True, integer=True)
            object.__setattr__(self, name, int(v))
        v = check_real("index_above", self.index_above, nonnegative=True, integer=True)
        object.__setattr__(self, "index_above", int(v))
        object.__setattr__(self, "max_bytes", check_real("max_bytes", self.max_bytes, positive=True))
        object.__setattr__(self, "block_bytes", check_real("block_bytes", self.block_bytes, positive=True))

    def block_chunk(self, width: int) -> int:
        """Rows rolled out together by the many-circle engine when each row gathers up to ``width`` circles a
        step: :attr:`chunk`, fewer if their gathered blocks would exceed :attr:`block_bytes`."""
        return max(1, min(self.chunk, int(self.block_bytes // (_BLOCK_BYTES * max(1, width)))))

    def budget(self, planner: PlannerConfig, step: float, distance: float) -> int:
        """``planner``'s step budget for ``step`` and ``distance``, refused (one line) beyond
        :attr:`max_budget`.

        Checked before the budget is computed, so that a budget too large for a float is refused too.
        """
        raw = planner.max_steps if planner.max_steps is not None else planner.budget_factor * distance / step
        if not raw <= self.max_budget:  # also inf
            shown = raw if isinstance(raw, int) else f"{raw:.3g}"
            need = (
                ""
                if planner.max_steps is not None
                else f" (the step must be >= {planner.budget_factor * distance / self.max_budget:.3g} m "
                "for a "
                f"start-goal distance of {distance:.4g} m, got {step:.3g} m)"
            )
            raise ValueError(
                f"a step budget of {shown} steps exceeds the cap of {self.max_budget}{need}; "
                "pass limits=WorkLimits(max_budget=...) to rollout to go beyond it"
            )
        return planner.budget(distance, step)

    def check(self, batch: int, budget: int, record_paths: bool, extra: float = 0.0) -> None:
        """Raise a one-line ``ValueError`` if ``batch`` paths of up to ``budget`` steps exceed
        :attr:`max_bytes`
        (the budget's own cap is :meth:`budget`'s); ``extra``: more bytes (a spatial index and one chunk's
        gathered circles)."""
        need = 200.0 * batch + (40.0 * batch * (budget + 2) if record_paths else 0.0) + extra
        if need > self.max_bytes:
            hint = "roll out with record_paths=False, or " if record_paths else ""
            raise ValueError(
                f"{batch} paths of up to {budget} steps need up to {need / 2**30:.3g} GiB, beyond the cap "
                f"of {self.max_bytes / 2**30:.3g} GiB; {hint}pass limits=WorkLimits(max_bytes=...) "
                "to rollout "
                "to go beyond it"
            )


def _path_points(record: list, offsets: np.ndarray, appended: np.ndarray, start, goal) -> np.ndarray:
    """The recorded points in path order, ``(n, 2)``; ``start``, ``goal``: complex, shared or per path."""
    n = int(offsets[-1])
    z = np.empty(n, dtype=np.complex128)  # one scatter per step moves x and y together
    starts = offsets[:-1]
    z[starts] = start
    for k, ids, xs, ys in record:
        rows = starts + k if ids is None else starts[ids] + k
        z[rows] = xs + 1j * ys
    z[offsets[1:][appended] - 1] = goal if np.ndim(goal) == 0 else goal[appended]
    return z.view(np.float64).reshape(n, 2)


class _RecordedRows:
    """What every batched rollout's result shares (:class:`RolloutResult`, :class:`BatchResult` and
    :class:`vo_gym.core.drive.DriveResult`): its rows, the points it recorded (``_record``) and where each
    row's lie, its fitness terms.

    Its subclasses are frozen dataclasses with the fields ``reached``, ``n_points``, ``alphapath``, ``d``,
    ``fitness``, ``min_safe`` (a field or a property) and ``_record``.
    """

    def __len__(self) -> int:
        return int(self.reached.shape[0])

    @property
    def has_paths(self) -> bool:
        """Whether the points were recorded (``record_paths=True``)."""
        return self._record is not None

    @cached_property
    def offsets(self) -> np.ndarray:
        """Row ``i``'s points are ``points[offsets[i]:offsets[i + 1]]``; shape ``(len + 1,)``."""
        if self._record is None:
            raise ValueError("this rollout was made with record_paths=False: it holds no points")
        offsets = np.zeros(len(self) + 1, dtype=np.int64)
        np.cumsum(self.n_points, out=offsets[1:])
        return offsets

    @property
    def terms(self) -> FitnessTerms:
        return FitnessTerms(self.alphapath, self.d, self.fitness, self.min_safe, self.reached)

    def _row(self, i: int) -> int:
        """Row ``i`` (negative: from the end) as an index from 0; ``IndexError`` out of range."""
        if not -len(self) <= i < len(self):
            raise IndexError(f"row {i} out of range for a result of {len(self)} rows")
        return i % len(self)


class _DistinctRows:
    """The rows' scenarios and global paths of a result that holds them as the distinct ones and each row's
    index (``distinct_scenarios``, ``scenario_index``; ``distinct_guides``, ``guide_index``: -1 or ``None``
    for straight to the goal): :class:`BatchResult` and :class:`vo_gym.core.drive.DriveResult`."""

    @cached_property
    def guides(self) -> tuple:
        """Each row's global path (``None``: straight to the goal)."""
        if self.guide_index is None:
            return (None,) * len(self)
        return tuple(None if k < 0 else self.distinct_guides[k] for k in self.guide_index.tolist())

    @cached_property
    def scenarios(self) -> tuple[Scenario, ...]:
        """Each row's scenario."""
        return tuple(self.distinct_scenarios[u] for u in self.scenario_index.tolist())


def _distinct_fields(scenarios: tuple, fields: tuple, guides: tuple, lookahead) -> dict:
    """The fields of a :class:`_DistinctRows` result (:class:`BatchResult`, :class:`DriveResult`) that say
    each row's scenario, gains and global path: each argument a pair (the distinct ones, each row's index
    into them); ``lookahead``, one or per row, is ``nan`` for the rows straight to the goal."""
    (u_scs, sc_of), (u_fields, fd_of), (u_guides, gd_of) = scenarios, fields, guides
    return {
        "distinct_scenarios": tuple(u_scs),
        "scenario_index": sc_of,
        "distinct_fields": tuple(u_fields),
        "field_index": fd_of,
        "distinct_guides": tuple(u_guides),
        "guide_index": gd_of,
        "lookahead": np.where(gd_of >= 0, lookahead, np.nan),
    }


def _scored(o, d: np.ndarray, fit: FitnessConfig, lams: np.ndarray) -> dict:
    """The fields that every batched rollout's result takes from its per-row outputs ``o`` (the outcome, the
    length, the last point, the fitness terms), with ``d`` the band term (3.6) per row, the fitness's
    weights ``fit`` and the rows' ``lams``."""
    return {
        "lam": lams,
        "fitness_config": fit,
        "reached": o.reached,
        "collided": o.collided,
        "stuck": o.stuck,
        "steps": o.steps,
        "length": o.length,
        "end": o.end,
        "alphapath": o.alpha,
        "d": d,
        "fitness": np.asarray(combine(o.alpha, d, o.reached, fit), dtype=np.float64),
    }


@dataclass(frozen=True, eq=False)
class _PathRows(_RecordedRows):
    """What :class:`RolloutResult` and :class:`BatchResult` share: the outcome arrays, the rows' points,
    terms and summaries.

    A subclass adds ``_record`` and ``min_clearance``, and says in :meth:`_ends` where its paths start
    and end (complex, shared or one per row).
    """

    lam: np.ndarray
    reached: np.ndarray
    collided: np.ndarray
    stuck: np.ndarray
    steps: np.ndarray
    length: np.ndarray
    end: np.ndarray
    min_safe: np.ndarray
    alphapath: np.ndarray
    d: np.ndarray
    fitness: np.ndarray
    n_points: np.ndarray

    def _ends(self):
        raise NotImplementedError

    def _mode(self, i: int) -> str:
        raise NotImplementedError

    @cached_property
    def points(self) -> np.ndarray:
        """All points, path after path, shape ``(sum of n_points, 2)``.

        The rollout keeps the points in the order it made them (step after step); they are put in
        path order on first access.
        """
        start, goal = self._ends()
        return _path_points(
            self._record, self.offsets, self.reached & (self.n_points > self.steps + 1), start, goal
        )

    def path(self, i: int) -> np.ndarray:
        """The points of path ``i``, shape ``(n_i, 2)``."""
        i = self._row(i)
        return self.points[self.offsets[i] : self.offsets[i + 1]]

    def summary(self, i: int) -> dict[str, float | bool | int]:
        """Plain numbers for path ``i``."""
        return {
            "lambda": float(self.lam[i]),
            "fitness": float(self.fitness[i]),
            "alphapath": float(self.alphapath[i]),
            "d": float(self.d[i]),
            "min_safe": float(self.min_safe[i]),
            "min_clearance": float(self.min_clearance[i]),
            "reached": bool(self.reached[i]),
            "collided": bool(self.collided[i]),
            "steps": int(self.steps[i]),
            "length": float(self.length[i]),
            "mode": self._mode(i),
        }


@dataclass(frozen=True, eq=False)
class RolloutResult(_PathRows):
    """Paths of a batch of lam values on one scenario, with their fitness terms.

    Arrays have shape ``(B,)`` unless stated. Points are stored flat: path ``i`` is
    ``points[offsets[i]:offsets[i + 1]]`` (see :meth:`path`), start and final point included.

    Attributes:
        lam: the robot size factors (``nan`` never appears; classic APF rows have ``lam = inf``).
        reached: the path ends at the goal.
        collided: the robot overlapped an obstacle (``rho_i < R_r``) at a point of the path or on
            a move between two points, or left the scenario's bounds.
        stuck: the path ended on an exact zero of the force (a local minimum).
        steps: constant steps taken (the final shorter move onto the goal not counted).
        length: path length in metres.
        end: the path's last point, shape ``(B, 2)`` (known without recording the paths).
        min_safe, alphapath, d, fitness: see :class:`vo_gym.core.fitness.FitnessTerms`.
        n_points: points of each path, start and final point included.
        planner, reading: what the rollout was made with (for :func:`reroll`).
        guide, lookahead, search: the global path the rollout followed (``None``: straight to the goal,
            the paper's mode), the lookahead distance and the search window (metres).
    """

    scenario: Scenario
    robot: RobotConfig
    field: FieldConfig
    fitness_config: FitnessConfig
    planner: PlannerConfig = PlannerConfig()
    reading: Reading = MODEL_READING
    guide: GlobalPath | None = None
    lookahead: float = DEFAULT_LOOKAHEAD
    search: float = DEFAULT_SEARCH
    # the points in the order the rollout made them: (step, rows or None for all, xs, ys)
    _record: list | None = dataclass_field(default=None, init=False, repr=False)

    def _ends(self):
        return complex(*self.scenario.start), complex(*self.scenario.goal)

    def _mode(self, i: int) -> str:
        return "direct" if self.guide is None else "global-path"

    @property
    def min_clearance(self) -> np.ndarray:
        """The smallest ``min_i rho_i - R_r`` along each path, metres."""
        return self.min_safe + self.robot.margin

    @cached_property
    def paths(self) -> list[np.ndarray]:
        """All paths as a list of ``(n_i, 2)`` arrays."""
        return [self.path(i) for i in range(len(self))]

    def best(self) -> int:
        """Index of the lowest fitness (first on ties); raises if no path reached the goal."""
        if not np.any(np.isfinite(self.fitness)):
            raise ValueError("no path reached the goal: every fitness is +inf")
        return int(np.argmin(self.fitness))


# ---------------------------------------------------------------------------------------------------
# the rollout
# ---------------------------------------------------------------------------------------------------


class _Outputs:
    """The per-path results of a whole batch, filled as paths finish."""

    def __init__(self, B: int) -> None:
        self.reached = np.zeros(B, dtype=bool)
        self.collided = np.zeros(B, dtype=bool)
        self.stuck = np.zeros(B, dtype=bool)
        self.appended = np.zeros(B, dtype=bool)  # the goal was appended as the last point
        self.steps = np.zeros(B, dtype=np.int64)
        self.length = np.zeros(B)
        self.end = np.zeros((B, 2))  # the goal for the paths that reach it: see _Rollout.result
        self.alpha = np.zeros(B)
        self.d_band = np.zeros(B)
        self.min_rho = np.zeros(B)


#: The per-row constants of a rollout, named in the working set (see :class:`_WorkingSet`).
_PARAMS = (
    "step", "R", "margin", "offset_safe", "band", "inband_rho", "near_rho", "goal_x", "goal_y",
    "goal_term", "goal_rho", "goal_hit", "goal_outside", "budget", "box_x0", "box_y0", "box_x1", "box_y1",
)  # fmt: skip


def _rows(v, rows):
    """``v`` at ``rows``: a per-row array indexed, a shared number as it is."""
    return v[rows] if type(v) is np.ndarray else v


def _flag(collided: np.ndarray, rows: np.ndarray, v) -> None:
    """Mark ``rows`` of ``collided`` where the per-row flag ``v`` (> 0) is set, or all of them if a shared
    ``v`` is."""
    if type(v) is np.ndarray:
        collided[rows] |= v[rows] > 0
    elif v:
        collided[rows] = True


class _ChunkStart(NamedTuple):
    """What a chunk's working set starts from, in both engines (:class:`_WorkingSet`, :class:`_BlockSet`):
    the rows' start ``(x, y)`` and weights ``c_field``, ``c_vo``, their rows ``idx`` in the batch, the
    constants shared by every row (``shared``) and those held per row (the names ``per_row``, rows of
    ``par``), whether the bounds' box is per row (``has_box``), and the rows' global paths (``guide``)."""

    x: np.ndarray | float
    y: np.ndarray | float
    c_field: np.ndarray
    c_vo: np.ndarray
    idx: np.ndarray
    shared: dict
    per_row: tuple[str, ...] = ()
    par: np.ndarray | None = None
    has_box: bool = False
    guide: _GuideState | None = None


class _WorkingSet:
    """The unfinished paths of one chunk: named rows of arrays that are dropped together.

    ``state`` holds what a path carries from step to step; ``geo`` the geometry at its current
    point (obstacle-major, so that sums and minima over obstacles are element-wise). Each constant
    of :data:`_PARAMS` (``ws.step``, ``ws.goal_x``, ...) and the obstacles (``ws.cx, ws.cy, ws.rad,
    ws.reach``) is either shared by every row (a number; ``(n, 1)`` columns: always in :func:`rollout`,
    one robot on one scenario) or held per row (the names ``per_row``, rows of ``par``; ``obs``:
    in :func:`rollout_batch`, dropped with the paths); the loop reads them from the working set
    either way.
    """

    STATE = ("x", "y", "c_field", "c_vo", "dir_x", "dir_y", "alpha", "d_band", "min_rho")
    block = False  # the many-circle engine is :class:`_BlockSet`
    guide: _GuideState | None = None

    def __init__(
        self, start: _ChunkStart, n_obs: int, has_radius: bool, obstacles: tuple | np.ndarray
    ) -> None:
        self._start(start, n_obs)
        self.has_radius = has_radius  # else rho is dist: no subtraction
        self.geo = np.empty((0, self.size))
        self.obs_per_row = isinstance(obstacles, np.ndarray)
        self.obs = obstacles  # (4, n, size) when per row: cx, cy, rad, reach
        self.cx, self.cy, self.rad, self.reach = obstacles

    def _start(self, start: _ChunkStart, n_obs: int) -> None:
        """The state at the chunk's start and its constants, shared and per row (both engines)."""
        x, y, c_field, c_vo, idx, shared, per_row, par, has_box, guide = start
        self.guide = guide
        self.state = np.empty((len(self.STATE), idx.size))
        self.state[0] = x
        self.state[1] = y
        self.state[2] = c_field
        self.state[3] = c_vo
        self.state[4:8] = 0.0
        self.state[8] = np.inf
        self.idx = idx  # the rows of the batch (ascending)
        self.size = idx.size
        self.collided = np.zeros(idx.size, dtype=bool)
        self.near: np.ndarray | None = None  # positions of the rows near an obstacle (None: not known)
        self.n_obs = n_obs
        self.__dict__.update(shared)  # the shared constants (with "box" when no constant is per row)
        self.per_row, self.par, self.has_box = per_row, par, has_box  # par: (len(per_row), size)
        if par is not None:
            self._bind_par()
        self._bind_state()

    def _bind_state(self) -> None:
        (self.x, self.y, self.c_field, self.c_vo, self.dir_x, self.dir_y,
         self.alpha, self.d_band, self.min_rho) = self.state  # fmt: skip

    def _bind_par(self) -> None:
        self.__dict__.update(zip(self.per_row, self.par))
        self.box = (self.box_x0, self.box_y0, self.box_x1, self.box_y1) if self.has_box else None

    def _bind_geo(self) -> None:
        n, g = self.n_obs, self.geo
        self.dgx, self.dgy, self.rho_g = g[0], g[1], g[2]
        if self.guide is None:  # the field's goal is the goal (else the guide's lookahead point)
            self.fgx, self.fgy, self.frho = self.dgx, self.dgy, self.rho_g
        if n:
            self.ex, self.ey = g[3 : 3 + n], g[3 + n : 3 + 2 * n]  # centre -> robot, then unit
            self.dist = g[3 + 2 * n : 3 + 3 * n]  # centre distances
            self.rho = g[3 + 3 * n : 3 + 4 * n] if self.has_radius else self.dist  # surface distances
            self.rho_min = self.rho[0] if n == 1 else g[-1]

    def locate(self) -> None:
        """The geometry at the current points."""
        n = self.n_obs
        if self.geo.shape[1] != self.size or not self.geo.shape[0]:  # else rewrite the last step's rows
            rows = 3 + (4 if self.has_radius else 3) * n + (n > 1)  # the last: rho_min when n > 1
            self.geo = np.empty((rows, self.size))
            self._bind_geo()
        x, y, dgx, dgy, rho_g = self.x, self.y, self.dgx, self.dgy, self.rho_g
        np.subtract(self.goal_x, x, out=dgx)
        np.subtract(self.goal_y, y, out=dgy)
        np.multiply(dgx, dgx, out=rho_g)
        rho_g += dgy * dgy
        np.sqrt(rho_g, out=rho_g)
        if n:
            ex, ey, dist = self.ex, self.ey, self.dist
            np.subtract(x, self.cx, out=ex)
            np.subtract(y, self.cy, out=ey)
            np.multiply(ex, ex, out=dist)
            dist += ey * ey
            np.sqrt(dist, out=dist)
            if self.has_radius:
                np.subtract(dist, self.rad, out=self.rho)
            if n > 1:
                self.rho.min(axis=0, out=self.rho_min)
        if self.guide is not None:
            self.guide.update(self)

    def hits(self, sel: np.ndarray, x, y, to_x, to_y) -> np.ndarray:
        """Whether the moves of the positions ``sel`` from ``(x, y)`` to ``(to_x, to_y)`` hit an obstacle."""
        cx, cy, reach = self.obstacles_at(sel)
        hit = segment_hits_circle(x, y, to_x, to_y, cx, cy, reach)
        return hit[0] if self.n_obs == 1 else np.logical_or.reduce(hit, axis=0)

    def obstacles_at(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``cx, cy, reach`` for the positions ``rows`` (the shared columns as they are)."""
        if self.obs_per_row:
            return self.cx[:, rows], self.cy[:, rows], self.reach[:, rows]
        return self.cx, self.cy, self.reach

    def drop(self, done: np.ndarray, *extra: np.ndarray) -> tuple[np.ndarray, ...]:
        """Remove the rows ``done`` (and from each array of ``extra``, which is returned filtered)."""
        keep = ~done
        self.state = self.state[:, keep]
        self.geo = self.geo[:, keep]
        self.idx = self.idx[keep]
        self.size = self.idx.size
        self.collided = self.collided[keep]
        self.near = None
        if self.obs_per_row:
            self.obs = self.obs[:, :, keep]
            self.cx, self.cy, self.rad, self.reach = self.obs
        if self.par is not None:
            self.par = self.par[:, keep]
            self._bind_par()
        self._bind_state()
        self._bind_geo()
        if self.guide is not None:
            self.guide.drop(keep)
            self.fgx, self.fgy, self.frho = self.fgx[keep], self.fgy[keep], self.frho[keep]
        return tuple(a[keep] for a in extra)


# ---------------------------------------------------------------------------------------------------
# many circles: the spatial index and obstacles made of several circles
# ---------------------------------------------------------------------------------------------------

#: Bytes per gathered circle of a row and step in the many-circle engine (ids, centres, offsets,
#: distances, masks and temporaries): what :meth:`WorkLimits.block_chunk` budgets.
_BLOCK_BYTES = 120
#: The index's reach is rounded up to a multiple of this (metres), so that robots of nearby sizes share it.
_REACH_QUANTUM = 0.05
#: Indexes kept per scenario object (see :func:`_scenario_index`), and scenarios kept.
_INDEX_CACHE: dict[int, tuple] = {}
_INDEX_CACHE_SCENARIOS = 1024


def _block_engine(sc: Scenario, lim: WorkLimits) -> bool:
    """Whether ``sc`` is rolled out by the many-circle engine (:class:`_BlockSet`)."""
    return sc.n_obstacles > 0 and (sc.groups is not None or sc.n_obstacles > lim.index_above)


def _reach_key(reach: float) -> float:
    k = math.ceil(reach / _REACH_QUANTUM)
    r = k * _REACH_QUANTUM
    return r if r >= reach else (k + 1) * _REACH_QUANTUM


def _scenario_index(sc: Scenario, reach: float | None, max_bytes: float | None = None):
    """``(order, ids, index)`` of ``sc``: its circles ordered by obstacle id (then their own order), each
    ordered circle's obstacle id, and the :class:`~vo_gym.core.spatial.CircleIndex` of the ordered circles
    for ``reach`` (``None``: one bucket holding every circle). Cached on the scenario object."""
    import weakref

    from vo_gym.core.spatial import CircleIndex, build_index

    key = id(sc)
    entry = _INDEX_CACHE.get(key)
    if entry is None or entry[0]() is not sc:
        if len(_INDEX_CACHE) >= _INDEX_CACHE_SCENARIOS:
            _INDEX_CACHE.pop(next(iter(_INDEX_CACHE)))
        ref = weakref.ref(sc, lambda _r, key=key: _INDEX_CACHE.pop(key, None))
        n = sc.n_obstacles
        if sc.groups is None:
            order, ids = np.arange(n), np.arange(n)
        else:
            order = np.argsort(sc.groups, kind="stable")
            ids = sc.groups[order]
        entry = _INDEX_CACHE[key] = (ref, order, ids, {})
    _, order, ids, indexes = entry
    rkey = None if reach is None else _reach_key(reach)
    if rkey not in indexes:
        n = sc.n_obstacles
        if rkey is None:
            indexes[rkey] = CircleIndex(
                origin=(0.0, 0.0), cell=math.inf, shape=(1, 1), start=np.array([0, n + 1]),
                stop=np.array([n, n + 1]), flat=np.concatenate((np.arange(n), [n, n])), n=n, reach=math.inf,
                width=n,
            )  # fmt: skip
        else:
            indexes[rkey] = build_index(
                sc.centers[order],
                sc.radii[order],
                rkey,
                points=np.vstack((sc.start, sc.goal)),
                max_bytes=max_bytes,
            )
    return order, ids, indexes[rkey]


class _Blocks:
    """The circles of the many-circle engine's scenarios ("worlds") and their indexes, as global arrays.

    Circle ``co[w] + j`` is world ``w``'s ``j``-th circle in obstacle order; circle ``N`` (the last) is the
    sentinel, at :data:`vo_gym.core.spatial.FAR` with radius 0. Bucket ``base[w] + b`` is world ``w``'s
    bucket ``b`` (its last, ``nx * ny``, the empty one for points off its grid). ``world``: per world,
    ``ox, oy, 1 / cell`` (floats) and ``nx, ny, base, co, n`` (ints).
    """

    def __init__(
        self, scenarios: list[Scenario], reaches: list[float | None], max_bytes: float | None = None
    ) -> None:
        from vo_gym.core.spatial import FAR

        cxs, cys, rads, gids, starts, stops, flats = [], [], [], [], [], [], []
        wf = np.zeros((len(scenarios), 3))
        wi = np.zeros((len(scenarios), 5), dtype=np.int64)
        co = base = fo = 0
        self.width = 0
        self.grouped = False
        for w, (sc, reach) in enumerate(zip(scenarios, reaches)):
            order, ids, index = _scenario_index(sc, reach, max_bytes)
            n = sc.n_obstacles
            cxs.append(sc.centers[order, 0])
            cys.append(sc.centers[order, 1])
            rads.append(sc.radii[order])
            gids.append(ids)
            self.grouped |= sc.groups is not None
            starts.append(index.start + fo)
            stops.append(index.stop + fo)
            flats.append(index.flat + co)  # the local sentinel n becomes co + n: fixed below
            ny, nx = index.shape
            wf[w] = (index.origin[0], index.origin[1], 0.0 if math.isinf(index.cell) else 1.0 / index.cell)
            wi[w] = (nx, ny, base, co, n)
            self.width = max(self.width, index.width)
            co += n
            base += len(index.start)
            fo += len(index.flat)
        self.N = co
        self.cx = np.concatenate(cxs + [[FAR]])
        self.cy = np.concatenate(cys + [[FAR]])
        self.rad = np.concatenate(rads + [[0.0]])
        self.gid = np.concatenate(gids + [[-1]]).astype(np.int64)
        self.start = np.concatenate(starts)
        self.stop = np.concatenate(stops)
        flat = np.concatenate(flats)
        # each world's sentinel entries (its own n) point to the global sentinel
        owner_n = np.repeat(wi[:, 4] + wi[:, 3], [len(f) for f in flats])
        flat[flat == owner_n] = co
        self.flat = flat
        self.uniform = bool(self.rad[:-1].size) and bool(np.all(self.rad[:-1] == self.rad[0]))
        self.world_f, self.world_i = wf, wi
        self.nbytes = sum(
            a.nbytes for a in (self.cx, self.cy, self.rad, self.gid, self.start, self.stop, flat)
        )


class _Guides:
    """The global paths of a rollout's guided rows, as global arrays (see :func:`lookahead`'s reference,
    :func:`vo_gym.core.global_path.lookahead`): per path its segments (``a``, ``ab``, ``s0``, ``seg`` and
    ``s0 + seg``, from segment offset ``so``) and its points and arc lengths (from point offset ``po``)."""

    def __init__(self, paths: list) -> None:
        segs, pts, cums = [], [], []
        self.so, self.ns, self.po, self.npts, self.length = [], [], [], [], []
        so = po = 0
        for p in paths:
            pts.append(p.points)
            cums.append(p.cumulative)
            k = len(p.points) - 1
            s0, seg = p.cumulative[:-1], np.diff(p.cumulative)
            a, ab = p.points[:-1], p.points[1:] - p.points[:-1]
            segs.append(np.stack((a[:, 0], a[:, 1], ab[:, 0], ab[:, 1], s0, seg, s0 + seg)))
            self.so.append(so)
            self.ns.append(k)
            self.po.append(po)
            self.npts.append(k + 1)
            self.length.append(p.length)
            so += k
            po += k + 1
        self.ax, self.ay, self.abx, self.aby, self.s0, self.seg, self.end = np.concatenate(segs, axis=1)
        self.seg2 = self.seg * self.seg
        # where both ends of the segments increase along each path (always, but for segments shorter than
        # the rounding of their arc lengths), a window is the run of segments between its two ends
        self.monotone = all(
            bool(np.all(np.diff(self.s0[a : a + k]) > 0) and np.all(np.diff(self.end[a : a + k]) > 0))
            for a, k in zip(self.so, self.ns)
        )
        pts_all = np.concatenate(pts)
        self.px, self.py = pts_all[:, 0].copy(), pts_all[:, 1].copy()
        self.cum = np.concatenate(cums)


class _GuideState:
    """The guided rows of a working set: each row's path (an index into :class:`_Guides`), lookahead
    distance, search window and progress, carried from step to step as
    :func:`vo_gym.core.global_path.lookahead` defines them."""

    def __init__(self, guides: _Guides, path: np.ndarray, distance: np.ndarray, search: np.ndarray) -> None:
        g = guides
        self.g = g
        m = path.size
        # ints: segment offset and count, point offset and count, window start and end, interpolation segment
        so = np.asarray(g.so, dtype=np.int64)[path]
        ns = np.asarray(g.ns, dtype=np.int64)[path]
        po = np.asarray(g.po, dtype=np.int64)[path]
        npts = np.asarray(g.npts, dtype=np.int64)[path]
        self.i = np.stack(
            (so, ns, po, npts, np.zeros(m, np.int64), np.zeros(m, np.int64), np.zeros(m, np.int64))
        )
        # floats: length, distance, search, progress
        self.f = np.stack((np.asarray(g.length)[path], distance, search, np.zeros(m)))

    def drop(self, keep: np.ndarray) -> None:
        self.i = self.i[:, keep]
        self.f = self.f[:, keep]

    def update(self, ws) -> None:
        """The lookahead point of each row at its current position, its progress updated: ``ws.fgx, ws.fgy,
        ws.frho`` (the field's goal offset and distance; the goal's where the point is the robot itself)."""
        g = self.g
        so, ns, po, npts, k0, k1, jp = self.i
        length, dist, search, prog = self.f
        x, y = ws.x, ws.y
        # the window of segments: s0 + seg >= prog and s0 <= prog + search (both ends move forward only)
        while True:
            adv = (k0 < ns - 1) & (g.end[so + k0] < prog)
            if not _any(adv):
                break
            k0 += adv
        np.maximum(k1, k0, out=k1)
        top = prog + search
        while True:
            adv = (k1 < ns - 1) & (g.s0[so + np.minimum(k1 + 1, ns - 1)] <= top)
            if not _any(adv):
                break
            k1 += adv
        span = k1 - k0
        W = int(_max(span)) + 1
        j = _ar(W)
        kg = np.minimum(k0[:, None] + j, k1[:, None])
        kg += so[:, None]
        s0, seg = g.s0[kg], g.seg[kg]
        ax, ay, abx, aby = g.ax[kg], g.ay[kg], g.abx[kg], g.aby[kg]
        pc = prog[:, None]
        lo = np.clip((pc - s0) / seg, 0.0, 1.0)
        hi = np.clip((top[:, None] - s0) / seg, 0.0, 1.0)
        qx, qy = x[:, None], y[:, None]
        t = ((qx - ax) * abx + (qy - ay) * aby) / g.seg2[kg]
        t = np.clip(t, lo, hi)
        d2 = (ax + t * abx - qx) ** 2 + (ay + t * aby - qy) ** 2
        if g.monotone:  # the window: slots 0..span, if its first segment is in it at all
            first = so + k0
            ok = (g.end[first] >= prog) & (g.s0[first] <= top)
            valid = j <= np.where(ok, span, -1)[:, None]
        else:
            valid = j <= span[:, None]
            valid &= g.end[kg] >= pc
            valid &= s0 <= top[:, None]
        np.putmask(d2, ~valid, np.inf)
        k = np.argmin(d2, axis=1)
        rows = np.arange(k.size)
        s_proj = np.maximum(prog, s0[rows, k] + t[rows, k] * seg[rows, k])
        empty = ~np.logical_or.reduce(valid, axis=1)
        if _any(empty):  # no segment in the window: the reference's projection stays at the progress
            s_proj[empty] = prog[empty]
        prog[:] = s_proj
        # the point at arc length s_proj + dist, as np.interp gives it (GlobalPath.point_at)
        s = np.clip(s_proj + dist, 0.0, length)
        last = npts - 2
        while True:
            adv = (jp < last) & (g.cum[po + jp + 1] <= s)
            if not _any(adv):
                break
            jp += adv
        i0 = po + jp
        c0, c1 = g.cum[i0], g.cum[i0 + 1]
        px0, py0 = g.px[i0], g.py[i0]
        lx = (g.px[i0 + 1] - px0) / (c1 - c0) * (s - c0) + px0
        ly = (g.py[i0 + 1] - py0) / (c1 - c0) * (s - c0) + py0
        at = s == c0
        if _any(at):
            lx[at], ly[at] = px0[at], py0[at]
        end = s >= g.cum[po + npts - 1]
        if _any(end):
            lx[end], ly[end] = g.px[po + npts - 1][end], g.py[po + npts - 1][end]
        fgx = lx - x
        fgy = ly - y
        frho = fgx * fgx
        frho += fgy * fgy
        np.sqrt(frho, out=frho)
        on = frho == 0
        if _any(on):  # the robot stands on its lookahead point: the goal instead
            fgx[on], fgy[on], frho[on] = ws.dgx[on], ws.dgy[on], ws.rho_g[on]
        ws.fgx, ws.fgy, ws.frho = fgx, fgy, frho


class _BlockSet(_WorkingSet):
    """The unfinished paths of one chunk on many circles (:class:`_Blocks`): at each point a row gathers its
    bucket's circles into a padded block ``(K, rows)`` (circle-major; padding: the sentinel), and the
    repulsion is summed over the pairs within ``rho0``, one per obstacle (:func:`nearest_of_groups`).
    Points off their world's grid have no circle within reach; their nearest distance is found over all
    of their world's circles."""

    block = True

    def __init__(self, start: _ChunkStart, blocks: _Blocks, world: np.ndarray) -> None:
        self._start(start, blocks.N)
        self.blocks = blocks
        self.world = world
        self.wf = blocks.world_f[world].T.copy()  # (3, m): ox, oy, 1 / cell
        wi = blocks.world_i[world].T.copy()  # (5, m): nx, ny, base, co, n
        self.wi = np.stack((wi[0], wi[1], wi[2], wi[2] + wi[0] * wi[1]))  # nx, ny, base, empty bucket
        self.cols = _ar(blocks.width + 1)

    def locate(self) -> None:
        b = self.blocks
        x, y = self.x, self.y
        self.dgx = dgx = np.subtract(self.goal_x, x)
        self.dgy = dgy = np.subtract(self.goal_y, y)
        self.rho_g = rho_g = dgx * dgx
        rho_g += dgy * dgy
        np.sqrt(rho_g, out=rho_g)
        if self.guide is None:
            self.fgx, self.fgy, self.frho = dgx, dgy, rho_g
        ox, oy, inv = self.wf
        nx, ny, base, empty = self.wi
        fx = x - ox
        fx *= inv
        fy = y - oy
        fy *= inv
        off = (fx < 0) | (fx >= nx) | (fy < 0) | (fy >= ny)
        np.clip(fx, 0, nx - 1, out=fx)
        np.clip(fy, 0, ny - 1, out=fy)
        bk = fy.astype(np.int64)
        bk *= nx
        bk += fx.astype(np.int64)
        bk += base
        any_off = _any(off)
        if any_off:
            bk[off] = empty[off]
        s, e = b.start[bk], b.stop[bk]
        kk = max(1, int(_max(e - s)))
        # the block, circle-major (kk, rows): position j of a row's list, its sentinel beyond the list's end
        pos = self.cols[:kk, None] + s
        np.minimum(pos, e, out=pos)
        self.ids = ids = b.flat[pos]
        self.ex = ex = np.subtract(x, b.cx[ids])
        self.ey = ey = np.subtract(y, b.cy[ids])
        self.d2 = d2 = ex * ex
        d2 += ey * ey
        if b.uniform:  # rho = sqrt(d2) - r is monotone in d2: the nearest from the smallest d2
            self.rho = None
            self.rho_min = rho_min = _min(d2, axis=0)
            np.sqrt(rho_min, out=rho_min)
            rho_min -= b.rad[0]
        else:
            self.rho = rho = np.sqrt(d2)
            rho -= b.rad[ids]
            self.rho_min = _min(rho, axis=0)
        self.off = np.flatnonzero(off) if any_off else _NO_ROWS
        if any_off:
            self._far()
        if self.guide is not None:
            self.guide.update(self)

    def _far(self) -> None:
        """The nearest distance (and unit vector) of the rows off their grid, over their world's circles."""
        b, rows = self.blocks, self.off
        co_n = b.world_i[self.world[rows]][:, 3:5]
        self.far_ux = np.zeros(rows.size)
        self.far_uy = np.zeros(rows.size)
        for key in np.unique(co_n, axis=0):
            sel = np.flatnonzero((co_n == key).all(axis=1))
            r = rows[sel]
            c = slice(int(key[0]), int(key[0] + key[1]))
            ex = np.subtract(self.x[r][:, None], b.cx[c])
            ey = np.subtract(self.y[r][:, None], b.cy[c])
            dist = ex * ex
            dist += ey * ey
            np.sqrt(dist, out=dist)
            rho = dist - b.rad[c]
            k = np.argmin(rho, axis=1)
            a = np.arange(r.size)
            self.rho_min[r] = rho[a, k]
            d = dist[a, k]
            with np.errstate(divide="ignore", invalid="ignore"):
                self.far_ux[sel] = np.where(d > 0, ex[a, k] / d, 0.0)
                self.far_uy[sel] = np.where(d > 0, ey[a, k] / d, 0.0)

    def hits(self, sel: np.ndarray, x, y, to_x, to_y) -> np.ndarray:
        b = self.blocks
        ids = self.ids[:, sel]
        reach = b.rad[ids] + _rows(self.R, sel)
        hit = segment_hits_circle(x, y, to_x, to_y, b.cx[ids], b.cy[ids], reach)
        return np.logical_or.reduce(hit, axis=0)

    def pairs(self, rho0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The (row, circle) pairs within ``rho0``, by row then by circle: their rows, their positions in the
        block (circle-major: ``slot * rows + row``) and their distances ``rho``."""
        b, m = self.blocks, self.size
        d2 = self.d2
        if b.uniform:
            r = b.rad[0]
            lim2 = (rho0 + r) * (rho0 + r) * (1.0 + 1e-12) + 1e-300  # a superset, then rho <= rho0 exactly
            f = np.flatnonzero((d2 <= lim2).T)
            rows, slot = np.divmod(f, d2.shape[0])
            at = slot * m + rows
            rp = np.sqrt(d2.ravel()[at])
            rp -= r
            keep = rp <= rho0
            if not keep.all():
                rows, at, rp = rows[keep], at[keep], rp[keep]
        else:
            f = np.flatnonzero((self.rho <= rho0).T)
            rows, slot = np.divmod(f, d2.shape[0])
            at = slot * m + rows
            rp = self.rho.ravel()[at]
        return rows, at, rp

    def direction_for(self, run):
        fc, floor, push = run.fc, run.pc.rho_floor, run.reading.push
        inv_rho0 = 1.0 / fc.rho0

        def direction(ws: _BlockSet):
            b = ws.blocks
            rows, at, rp = ws.pairs(fc.rho0)
            if b.grouped and rows.size > 1:
                sel = nearest_of_groups(rows, b.gid[ws.ids.ravel()[at]], rp)
                if sel.size < rows.size:
                    rows, at, rp = rows[sel], at[sel], rp[sel]
            dp = np.sqrt(ws.d2.ravel()[at])
            if dp.size and _min(dp) > 0:
                inv = 1.0 / dp
            else:  # on a circle's centre: no direction, no push
                with np.errstate(divide="ignore"):
                    inv = np.where(dp > 0, 1.0 / dp, 0.0)
            ux = ws.ex.ravel()[at] * inv
            uy = ws.ey.ravel()[at] * inv
            sx, sy = repulsion_sums(rows, rp, ux, uy, ws.size, inv_rho0, floor)
            near_x = near_y = None
            if push != "goal":
                a = np.arange(ws.size)
                k = np.argmin(ws.d2 if b.uniform else ws.rho, axis=0)
                d = np.sqrt(ws.d2[k, a])
                with np.errstate(divide="ignore", invalid="ignore"):
                    near_x = np.where(d > 0, ws.ex[k, a] / d, 0.0)
                    near_y = np.where(d > 0, ws.ey[k, a] / d, 0.0)
                if ws.off.size:
                    near_x[ws.off], near_y[ws.off] = ws.far_ux, ws.far_uy
            return direction_sums(
                ws.fgx, ws.fgy, ws.frho, ws.rho_min, sx, sy, ws.c_field, ws.c_vo, fc, floor,
                push=push, near_x=near_x, near_y=near_y,
            )  # fmt: skip

        return direction

    def drop(self, done: np.ndarray, *extra: np.ndarray) -> tuple[np.ndarray, ...]:
        keep = ~done
        self.state = self.state[:, keep]
        self.idx = self.idx[keep]
        self.size = self.idx.size
        self.collided = self.collided[keep]
        self.near = None
        self.world = self.world[keep]
        self.wf = self.wf[:, keep]
        self.wi = self.wi[:, keep]
        for name in ("dgx", "dgy", "rho_g", "rho_min"):
            setattr(self, name, getattr(self, name)[keep])
        for name in ("ids", "ex", "ey", "d2", "rho"):
            v = getattr(self, name)
            if v is not None:
                setattr(self, name, v[:, keep])
        if self.guide is not None:
            self.guide.drop(keep)
            self.fgx, self.fgy, self.frho = self.fgx[keep], self.fgy[keep], self.frho[keep]
        else:
            self.fgx, self.fgy, self.frho = self.dgx, self.dgy, self.rho_g
        if self.off.size:
            pos = np.cumsum(keep) - 1
            kept = keep[self.off]
            self.far_ux, self.far_uy = self.far_ux[kept], self.far_uy[kept]
            self.off = pos[self.off[kept]]
        if self.par is not None:
            self.par = self.par[:, keep]
            self._bind_par()
        self._bind_state()
        return tuple(a[keep] for a in extra)


_AR_CACHE: dict[int, np.ndarray] = {}


def _ar(n: int) -> np.ndarray:
    """``arange(n)`` (int64), shared."""
    a = _AR_CACHE.get(n)
    if a is None:
        a = _AR_CACHE[n] = np.arange(n, dtype=np.int64)
        a.setflags(write=False)
    return a


def _few_direction(ws: _WorkingSet, fc: FieldConfig, rho_floor: float, push: str):
    """The field's direction at the rows of the few-circle working set ``ws`` (its geometry located):
    :func:`vo_gym.core.forces.direction_xy` on every circle; :class:`_Rollout`'s and the
    differential-drive rollout's (:mod:`vo_gym.core.drive`)."""
    if ws.n_obs:
        dist = ws.dist
        if _min(dist, axis=None) > 0:
            inv = 1.0 / dist
        else:  # on an obstacle's centre: no direction, no push
            with np.errstate(divide="ignore"):
                inv = np.where(dist > 0, 1.0 / dist, 0.0)
        ws.ex *= inv  # now the unit vectors from the obstacles to the robot
        ws.ey *= inv
        rho, ux, uy, rho_min = ws.rho, ws.ex, ws.ey, ws.rho_min
    else:
        rho = ux = uy = np.empty((0, ws.size))
        rho_min = None
    return direction_xy(
        ws.fgx, ws.fgy, ws.frho, rho, ux, uy, ws.c_field, ws.c_vo, fc, rho_floor, rho_min=rho_min, push=push
    )


class _Rollout:
    """One rollout's constants and its loop, chunk after chunk (one robot on one scenario)."""

    def __init__(self, sc, robot, fc, fit, pc, reading, record_paths, B, budget):
        self.sc, self.robot, self.fc, self.pc, self.reading = sc, robot, fc, pc, reading
        self.step, self.R, self.budget = robot.step, robot.radius, budget
        self.min_budget = budget
        self.band = fit.band_for(robot) if reading.window else math.inf
        self.w, self.S = fit.w, fit.S
        self.n_obs = sc.n_obstacles
        self.cx = sc.centers[:, 0:1]
        self.cy = sc.centers[:, 1:2]
        self.rad = sc.radii[:, None]
        self.has_radius = bool(np.any(sc.radii > 0))
        self.reach = self.rad + self.R  # centre distances below which the robot overlaps
        self.offset_safe = self.R + robot.margin
        goal_safe = float(safe_values(sc.goal[None], sc.centers, sc.radii, robot)[0])
        self.goal_term = (
            float(window_term(np.array([goal_safe]), self.band, self.w, self.S)[0]) if self.n_obs else 0.0
        )
        self.goal_rho = goal_safe + self.offset_safe  # min_i rho_i at the goal
        self.inband_rho = self.band + self.offset_safe  # safe <= band  <=>  rho_min <= band + R + margin
        self.near_rho = self.R + self.step  # a move can touch an obstacle only from closer than this
        self.near_in_band = self.near_rho <= self.inband_rho  # then the near rows are found in the window
        b = sc.bounds
        self.box = None if b is None else (b[0] + self.R, b[1] + self.R, b[2] - self.R, b[3] - self.R)
        self.goal_outside = self.box is not None and bool(outside_box(sc.goal[0], sc.goal[1], self.box))
        self.params = {
            "step": self.step, "R": self.R, "margin": robot.margin, "offset_safe": self.offset_safe,
            "band": self.band, "inband_rho": self.inband_rho, "near_rho": self.near_rho,
            "goal_x": float(sc.goal[0]), "goal_y": float(sc.goal[1]), "goal_term": self.goal_term,
            "goal_rho": self.goal_rho, "goal_hit": self.goal_rho < self.R, "goal_outside": self.goal_outside,
            "budget": budget, "box": self.box,
        }  # fmt: skip
        self.record = [] if record_paths else None
        self.out = _Outputs(B)
        self.B = B
        self.blocks: _Blocks | None = None  # the many-circle engine's circles (set by rollout)
        self.guides: _Guides | None = None  # the global path (set by rollout)
        self.look = (0.0, 0.0)  # its lookahead distance and search window

    def run(self, c_field: np.ndarray, c_vo: np.ndarray, chunk: int) -> None:
        start_x, start_y = self.sc.start
        obstacles = (self.cx, self.cy, self.rad, self.reach)
        for lo in range(0, self.B, chunk):
            hi = min(lo + chunk, self.B)
            idx = np.arange(lo, hi)
            guide = None
            if self.guides is not None:
                n = hi - lo
                guide = _GuideState(
                    self.guides, np.zeros(n, np.intp), np.full(n, self.look[0]), np.full(n, self.look[1])
                )
            rows = _ChunkStart(start_x, start_y, c_field[lo:hi], c_vo[lo:hi], idx, self.params, guide=guide)
            if self.blocks is not None:
                self._chunk(_BlockSet(rows, self.blocks, np.zeros(hi - lo, np.intp)))
                continue
            self._chunk(_WorkingSet(rows, self.n_obs, self.has_radius, obstacles))

    def _retire(self, ws: _WorkingSet, done: np.ndarray, reach: np.ndarray | None, t: int, *extra):
        """Write the outputs of the rows ``done`` (``reach``: which of them reached; None: stuck), drop
        them."""
        o, di = self.out, ws.idx[done]
        if reach is None:
            o.stuck[di] = True
            o.length[di] = t * _rows(ws.step, done)
            lost = None  # all of them
        else:
            r = reach[done]
            rho_g = ws.rho_g[done]
            o.reached[di] = r
            o.appended[di] = r & (rho_g > 0)
            o.length[di] = t * _rows(ws.step, done) + np.where(r, rho_g, 0.0)
            lost = ~r
        if lost is None or _any(lost):  # the end of a path that reaches the goal is the goal (see result)
            rows = done if lost is None else np.flatnonzero(done)[lost]
            o.end[ws.idx[rows]] = np.stack((ws.x[rows], ws.y[rows]), axis=1)
        o.collided[di] = ws.collided[done]
        o.steps[di] = t
        o.alpha[di] = ws.alpha[done]
        o.d_band[di] = ws.d_band[done]
        o.min_rho[di] = ws.min_rho[done]
        return ws.drop(done, *extra)

    def _score_point(self, ws: _WorkingSet) -> None:
        """Equation (3.5) and the window at the current points; contacts there."""
        if self.n_obs:
            rho_min = ws.rho_min
            np.minimum(ws.min_rho, rho_min, out=ws.min_rho)
            inband = rho_min <= ws.inband_rho  # the window; a collision (rho < R) always lies in it
            near_in_band = self.near_in_band
            ws.near = _NO_ROWS if near_in_band else None
            if _any(inband):
                ib = np.flatnonzero(inband)
                rin = rho_min[ib]
                sb = rin - _rows(ws.offset_safe, ib)
                ws.d_band[ib] += window_term(sb, _rows(ws.band, ib), self.w, self.S)
                ws.collided[ib] |= sb < -_rows(ws.margin, ib)
                if near_in_band:
                    ws.near = ib[rin < _rows(ws.near_rho, ib)]
        if ws.box is not None:
            ws.collided |= outside_box(ws.x, ws.y, ws.box)

    def _swept(self, ws: _WorkingSet, rows: np.ndarray | None = None, dx=None, dy=None) -> None:
        """Flag the rows whose next straight move overlaps an obstacle on the way.

        The move is a step along ``(dx, dy)``, or (without them) onto the goal. Only the rows found
        near an obstacle at this point (``rho_min < R_r + step``) are checked: the others cannot
        reach one within a step. ``rows``: a mask restricting the rows further.
        """
        near = ws.near
        if near is None:  # rows were dropped since the point was scored (or no window to find them in)
            near = ws.near = np.flatnonzero(ws.rho_min < ws.near_rho)
        if not near.size:
            return
        sel = near[~ws.collided[near]] if rows is None else near[~ws.collided[near] & rows[near]]
        if sel.size:
            x, y = ws.x[sel], ws.y[sel]
            if dx is None:
                to_x, to_y = _rows(ws.goal_x, sel), _rows(ws.goal_y, sel)
            else:  # the same arithmetic as the move itself
                step = _rows(ws.step, sel)
                to_x, to_y = x + step * dx[sel], y + step * dy[sel]
            ws.collided[sel[ws.hits(sel, x, y, to_x, to_y)]] = True

    def _arrive(self, ws: _WorkingSet, reach: np.ndarray, t: int) -> None:
        """The final move onto the goal of the rows ``reach``: one more turn, the goal point's terms."""
        ri = reach & (ws.rho_g > 0)  # the goal is appended as the last point
        if not _any(ri):
            return
        if t > 0:
            ws.alpha[ri] += turn_term(ws.dir_x[ri], ws.dir_y[ri], ws.dgx[ri], ws.dgy[ri])
        ws.d_band[ri] += _rows(ws.goal_term, ri)
        ws.min_rho[ri] = np.minimum(ws.min_rho[ri], _rows(ws.goal_rho, ri))
        if self.n_obs:
            self._swept(ws, ri)
            _flag(ws.collided, ri, ws.goal_hit)
        _flag(ws.collided, ri, ws.goal_outside)

    def _direction(self, ws: _WorkingSet):
        return _few_direction(ws, self.fc, self.pc.rho_floor, self.reading.push)

    def _move(self, ws: _WorkingSet, dx: np.ndarray, dy: np.ndarray, t: int) -> None:
        """One constant step along ``(dx, dy)``: the turn term (3.7), the swept contact, the new point."""
        if t > 0:
            ws.alpha += turn_term(ws.dir_x, ws.dir_y, dx, dy)
        ws.dir_x[:] = dx
        ws.dir_y[:] = dy
        if self.n_obs and (ws.near is None or ws.near.size):
            self._swept(ws, None, dx, dy)
        step = ws.step
        ws.x += step * dx
        ws.y += step * dy
        if self.record is not None:
            full = ws.size == self.B
            self.record.append((t + 1, None if full else ws.idx, ws.x.copy(), ws.y.copy()))

    def _chunk(self, ws: _WorkingSet) -> None:
        min_budget = self.min_budget
        locate, score, direction, move = ws.locate, self._score_point, self._direction, self._move
        if ws.block:
            direction = ws.direction_for(self)
        t = 0
        while ws.size:
            locate()
            score(ws)
            reach = ws.rho_g <= ws.step
            done = (reach | (t >= ws.budget)) if t >= min_budget else reach
            if _any(done):
                self._arrive(ws, reach & done, t)
                self._retire(ws, done, reach, t)
                if not ws.size:
                    break
            dx, dy, stuck = direction(ws)
            if _any(stuck):
                dx, dy = self._retire(ws, stuck, None, t, dx, dy)
                if not ws.size:
                    break
            move(ws, dx, dy, t)
            t += 1

    def outputs(self, lams: np.ndarray, fit: FitnessConfig) -> dict:
        """The fields of the :class:`RolloutResult` that the rows' outputs give (:func:`_scored`, the points
        and ``min_safe``)."""
        o = self.out
        o.end[o.reached] = self.sc.goal
        min_safe = o.min_rho - self.offset_safe
        d = o.d_band + (closest_term(min_safe, self.band, self.w, self.S) if self.n_obs else 0.0)
        return {
            "n_points": o.steps + 1 + o.appended,
            "min_safe": min_safe,
            **_scored(o, np.asarray(d, dtype=np.float64) * np.ones(self.B), fit, lams),
        }


class _RowsRollout(_Rollout):
    """The rows ``ids`` of a :func:`rollout_batch`: one group sharing gains and "has obstacles".

    ``values``: each constant of :data:`_PARAMS` per row; a constant equal on every row is shared (a
    number), as are the obstacles when every row has the same ones (``obs`` then ``(4, n, 1)``).
    """

    def __init__(
        self, fc, pc, reading, w, S, out, record, B, ids, values, obs, start, c_field, c_vo, has_box,
        blocks=None, world=None, guides=None, guide_rows=None,
    ):  # fmt: skip
        self.fc, self.pc, self.reading, self.w, self.S = fc, pc, reading, w, S
        self.out, self.record, self.B, self.ids = out, record, B, ids
        self.start, self.c_field, self.c_vo, self.has_box = start, c_field, c_vo, has_box
        # the many-circle engine: the circles and each row's world; the global paths and each row's
        # (path, lookahead distance, search window)
        self.blocks, self.world, self.guides, self.guide_rows = blocks, world, guides, guide_rows
        if blocks is not None:
            obs = np.zeros((4, blocks.N, 1))
        self.n_obs = obs.shape[1]
        self.has_radius = bool(np.any(obs[2] > 0))
        self.near_in_band = bool(np.all(values["near_rho"] <= values["inband_rho"]))
        self.min_budget = float(values["budget"].min())
        self.shared: dict = {}
        per_row = []
        for k in _PARAMS:
            v = values[k]
            if np.all(v == v[0]):
                self.shared[k] = float(v[0])
            else:
                per_row.append(k)
        self.per_row = tuple(per_row)
        self.par = np.stack([values[k] for k in per_row]) if per_row else None
        if not self.per_row:
            box = tuple(self.shared[k] for k in ("box_x0", "box_y0", "box_x1", "box_y1"))
            self.shared["box"] = box if has_box else None
        self.obs = obs
        self.obs_shared = obs.shape[2] == 1

    def run(self, chunk: int) -> None:  # type: ignore[override]
        obs = self.obs
        shared_obs = (obs[0], obs[1], obs[2], obs[3]) if self.obs_shared else None
        for lo in range(0, self.ids.size, chunk):
            s = slice(lo, lo + chunk)
            guide = None
            if self.guides is not None:
                path, dist, search = self.guide_rows
                guide = _GuideState(self.guides, path[s], dist[s], search[s])
            rows = _ChunkStart(
                self.start[s, 0], self.start[s, 1], self.c_field[s], self.c_vo[s], self.ids[s], self.shared,
                self.per_row, None if self.par is None else self.par[:, s].copy(), self.has_box, guide,
            )  # fmt: skip
            if self.blocks is not None:
                self._chunk(_BlockSet(rows, self.blocks, self.world[s]))
                continue
            rows_obs = shared_obs if self.obs_shared else obs[:, :, s].copy()
            self._chunk(_WorkingSet(rows, self.n_obs, self.has_radius, rows_obs))


def _look(lookahead, search) -> tuple[float, float]:
    d = check_real("lookahead", lookahead, positive=True)
    w = check_real("search", search, nonnegative=True)
    return float(d), float(w)


def _guide_path(guide, sc: Scenario, robot: RobotConfig) -> GlobalPath | None:
    """``guide`` (None, a GlobalPath or ``"plan"``) as a global path of ``sc`` (planned paths are cached per
    scenario object, robot radius and margin)."""
    if guide is None or isinstance(guide, GlobalPath):
        return guide
    if isinstance(guide, str) and guide == "plan":
        entry = _PLAN_CACHE.get(id(sc))
        if entry is None or entry[0]() is not sc:
            import weakref

            key = id(sc)
            if len(_PLAN_CACHE) >= _INDEX_CACHE_SCENARIOS:
                _PLAN_CACHE.pop(next(iter(_PLAN_CACHE)))
            entry = _PLAN_CACHE[key] = (weakref.ref(sc, lambda _r, key=key: _PLAN_CACHE.pop(key, None)), {})
        plans = entry[1]
        k = (robot.radius, robot.margin)
        if k not in plans:
            plans[k] = plan_global_path(sc, robot.radius, margin=robot.margin)
        return plans[k]
    raise ValueError(f"guide must be None, 'plan' or a GlobalPath, got {guide!r}")


def _settings(reading, limits, fitness, planner) -> tuple[Reading, WorkLimits, FitnessConfig, PlannerConfig]:
    """The optional arguments of :func:`rollout` and :func:`rollout_batch`, defaulted and checked."""
    rd = MODEL_READING if reading is None else reading
    if not isinstance(rd, Reading):
        raise ValueError(f"reading must be a Reading, got {reading!r}")
    lim = WorkLimits() if limits is None else limits
    if not isinstance(lim, WorkLimits):
        raise ValueError(f"limits must be a WorkLimits, got {limits!r}")
    return rd, lim, fitness or FitnessConfig(), planner or PlannerConfig()


def rollout(
    scenario: Scenario | str,
    robot: RobotConfig,
    lam: np.ndarray | float | None,
    *,
    field: FieldConfig | None = None,
    fitness: FitnessConfig | None = None,
    planner: PlannerConfig | None = None,
    record_paths: bool = True,
    reading: Reading | None = None,
    limits: WorkLimits | None = None,
    guide: GlobalPath | str | None = None,
    lookahead: float = DEFAULT_LOOKAHEAD,
    search: float = DEFAULT_SEARCH,
) -> RolloutResult:
    """Roll out the constant-step planner for every lam in ``lam`` on ``scenario``.

    Args:
        scenario: a :class:`Scenario` or a name/file for :func:`get_scenario`.
        robot: diameter, step and margin.
        lam: robot size factors, each finite and ``>= 0`` (``0`` is the limit of an infinitely
            strong virtual obstacle: straight to the goal). ``None``: the classic APF, without a
            virtual obstacle (one path, reported with ``lam = inf``).
        field: gains; default the scenario's own, else :class:`FieldConfig` defaults.
        fitness: fitness weights; default :class:`FitnessConfig`.
        planner: budget and numerical floor; default :class:`PlannerConfig`.
        record_paths: keep the points (set False when only the scores are needed: the memory is
            then bounded by the chunk size, whatever the batch).
        reading: how to read the paper (default docs/model.md's, :data:`MODEL_READING`).
        limits: the caps on the work (default :class:`WorkLimits`); a request beyond them raises
            a ``ValueError`` before anything is allocated.
        guide: ``None`` (the paper's mode: the field pulls straight to the goal), or a global path to
            follow (docs/model.md, "Along a global path"): a :class:`~vo_gym.core.global_path.GlobalPath`
            from the start to the goal, or ``"plan"`` for :func:`~vo_gym.core.global_path.plan_global_path`
            with the robot's radius and margin (planned once per scenario object and robot size). The
            attraction (3.1) and the virtual obstacle's ``q_g`` (3.4) are then the point ``lookahead``
            metres (> 0) ahead of the robot's projection onto the path, the projection searched within
            ``search`` metres (>= 0) ahead of its progress (:func:`vo_gym.core.global_path.lookahead`);
            reaching, the budget, the fitness and contacts still use the goal.
    """
    sc = get_scenario(scenario)
    if not isinstance(robot, RobotConfig):
        raise ValueError(f"robot must be a RobotConfig, got {robot!r}")
    rd, lim, fit, pc = _settings(reading, limits, fitness, planner)
    fc = field or sc.field_config
    lams = np.array([np.inf]) if lam is None else check_lambdas(lam)
    B = lams.shape[0]
    budget = lim.budget(pc, robot.step, sc.distance)
    path = _guide_path(guide, sc, robot)
    look = _look(lookahead, search) if path is not None else (DEFAULT_LOOKAHEAD, DEFAULT_SEARCH)
    c_field, c_vo = lambda_weights(None if lam is None else lams, rd.exponent)
    run = _Rollout(sc, robot, fc, fit, pc, rd, record_paths, B, budget)
    chunk = lim.chunk
    extra = 0.0
    if _block_engine(sc, lim):
        reach = max(fc.rho0, robot.radius + robot.step) if sc.n_obstacles > lim.index_above else None
        run.blocks = _Blocks([sc], [reach], lim.max_bytes)
        chunk = lim.block_chunk(run.blocks.width)
        extra = run.blocks.nbytes + _BLOCK_BYTES * run.blocks.width * min(B, chunk)
    lim.check(B, budget, record_paths, extra)
    if path is not None:
        run.guides = _Guides([path])
        run.look = look
    run.run(c_field, c_vo, chunk)
    res = RolloutResult(
        **run.outputs(lams, fit),
        guide=path,
        lookahead=look[0],
        search=look[1],
        scenario=sc,
        robot=robot,
        field=fc,
        planner=pc,
        reading=rd,
    )
    object.__setattr__(res, "_record", run.record)
    return res


def reroll(res: RolloutResult, rows: np.ndarray | int) -> RolloutResult:
    """Roll the rows ``rows`` of ``res`` out again, with their paths recorded.

    For a batch rolled out with ``record_paths=False`` (a large grid), this gives the paths of the
    few rows that are printed or plotted (the best, say), with the same scenario, robot, gains,
    fitness, planner and reading; the scores equal those of ``res`` at those rows.
    """
    rows = np.atleast_1d(np.asarray(rows, dtype=np.int64))
    lam = None if np.isinf(res.lam[rows]).all() else res.lam[rows]
    return rollout(
        res.scenario,
        res.robot,
        lam,
        field=res.field,
        fitness=res.fitness_config,
        planner=res.planner,
        reading=res.reading,
        guide=res.guide,
        lookahead=res.lookahead,
        search=res.search,
    )


# ---------------------------------------------------------------------------------------------------
# many robots on many scenarios at once
# ---------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BatchResult(_DistinctRows, _PathRows):
    """The paths of :func:`rollout_batch`: row ``i`` is robot ``robots[i]`` with ``lam[i]`` on
    ``scenarios[i]``.

    The outcome arrays (shape ``(B,)`` unless stated) mean what they mean in :class:`RolloutResult`, and
    row ``i`` equals ``rollout(scenarios[i], robots[i], lam[i])`` (bit for bit: the tests compare them);
    the per-row constants are arrays too (``start``, ``goal``: ``(B, 2)``; ``distance``, ``diameter``,
    ``step``, ``margin``, ``radius``). The rows' scenarios, robots and gains are held as the distinct
    ones and each row's index into them (``scenario_index``, ``robot_index``, ``field_index``; ``scenarios``,
    ``robots``, ``fields``: one per row); so are the
    global paths of the rows rolled out along one (``distinct_guides``, ``guide_index``: -1 for a row
    straight to the goal; ``guides`` one per row; ``lookahead`` and ``search``: ``nan`` for those rows).
    """

    distinct_scenarios: tuple[Scenario, ...]
    scenario_index: np.ndarray
    distinct_robots: tuple[RobotConfig, ...]
    robot_index: np.ndarray
    distinct_fields: tuple[FieldConfig, ...]
    fitness_config: FitnessConfig
    planner: PlannerConfig
    reading: Reading
    start: np.ndarray
    goal: np.ndarray
    distance: np.ndarray
    diameter: np.ndarray
    step: np.ndarray
    margin: np.ndarray
    distinct_guides: tuple = ()
    guide_index: np.ndarray | None = None
    lookahead: np.ndarray | None = None
    search: np.ndarray | None = None
    field_index: np.ndarray | None = None
    _record: list | None = dataclass_field(default=None, init=False, repr=False)

    def _mode(self, i: int) -> str:
        return "direct" if self.guide_index is None or self.guide_index[i] < 0 else "global-path"

    @cached_property
    def robots(self) -> tuple[RobotConfig, ...]:
        """Each row's robot."""
        return tuple(self.distinct_robots[u] for u in self.robot_index.tolist())

    @cached_property
    def fields(self) -> tuple[FieldConfig, ...]:
        """Each row's gains."""
        index = self.scenario_index if self.field_index is None else self.field_index
        return tuple(self.distinct_fields[u] for u in index.tolist())

    @property
    def radius(self) -> np.ndarray:
        """``R_r`` of each row, metres."""
        return 0.5 * self.diameter

    def _ends(self):
        return self.start[:, 0] + 1j * self.start[:, 1], self.goal[:, 0] + 1j * self.goal[:, 1]

    @property
    def min_clearance(self) -> np.ndarray:
        """The smallest ``min_i rho_i - R_r`` along each path, metres."""
        return self.min_safe + self.margin


def _per_row(name: str, value, B: int, convert) -> tuple[list, np.ndarray]:
    """``value`` (one item, or a sequence of ``B``) as its distinct items, converted, and each row's index
    into them."""
    if isinstance(value, (list, tuple)):
        if len(value) != B:
            raise ValueError(
                f"{name} must be one item or a sequence of {B} (one per row), got {len(value)} items"
            )
        if all(v is value[0] for v in value):
            return [convert(value[0])], np.zeros(B, dtype=np.intp)
        seen: dict[int, int] = {}
        items: list = []
        inv = np.empty(B, dtype=np.intp)
        for i, v in enumerate(value):
            k = seen.get(id(v))
            if k is None:
                k = seen[id(v)] = len(items)
                items.append(convert(v))
            inv[i] = k
        return items, inv
    return [convert(value)], np.zeros(B, dtype=np.intp)


def _padded_circles(u_scs: list, members: np.ndarray, n: int, far: float) -> np.ndarray:
    """The circles of each scenario ``u_scs[u]``, ``u`` in ``members``, as ``(3, n, len(u_scs))`` (x, y,
    radius), padded with absent ones at ``(far, far)``, radius 0: from any point a path reaches they are
    farther than rho0 (no repulsion) and than every real obstacle (never the nearest). The other
    scenarios' columns: padding only."""
    obs = np.zeros((3, n, len(u_scs)))
    obs[0:2] = far
    for u in members.tolist():
        sc = u_scs[u]
        k = sc.n_obstacles
        obs[0, :k, u] = sc.centers[:, 0]
        obs[1, :k, u] = sc.centers[:, 1]
        obs[2, :k, u] = sc.radii
    return obs


def _goal_rho(u_scs: list, members: np.ndarray) -> np.ndarray:
    """``min_i rho_i`` at the goal of each scenario ``u_scs[u]``, ``u`` in ``members`` (as rollout_batch's
    rows)."""
    out = np.empty(members.size)
    for w, u in enumerate(members.tolist()):
        sc = u_scs[u]
        out[w] = (np.hypot(sc.goal[0] - sc.centers[:, 0], sc.goal[1] - sc.centers[:, 1]) - sc.radii).min()
    return out


def _row_values(ids, step, R, margin, band, offset_safe, goal, budget, box, goal_outside, fit, goal_rho_min):
    """The constants of :data:`_PARAMS` of the rows ``ids`` (``goal_rho_min``: ``min_i rho_i`` at each row's
    goal), with rollout_batch's arithmetic."""
    Rg, mg, bg = R[ids], margin[ids], band[ids]
    goal_safe = goal_rho_min - Rg - mg
    goal_term = window_term(goal_safe, bg, fit.w, fit.S)
    goal_rho = goal_safe + offset_safe[ids]
    return {
        "step": step[ids], "R": Rg, "margin": mg, "offset_safe": offset_safe[ids], "band": bg,
        "inband_rho": bg + offset_safe[ids], "near_rho": Rg + step[ids], "goal_x": goal[ids, 0],
        "goal_y": goal[ids, 1], "goal_term": goal_term, "goal_rho": goal_rho,
        "goal_hit": (goal_rho < Rg).astype(np.float64),
        "goal_outside": goal_outside[ids].astype(np.float64), "budget": budget[ids], "box_x0": box[0, ids],
        "box_y0": box[1, ids], "box_x1": box[2, ids], "box_y1": box[3, ids],
    }  # fmt: skip


def _row_constants(u_scs: list, sc_of: np.ndarray, u_robs: list, rob_of: np.ndarray) -> dict[str, np.ndarray]:
    """:class:`BatchResult`'s per-row constants: each row's robot's ``diameter``, ``step`` and ``margin``, its
    scenario's ``start`` and ``goal`` ``(B, 2)`` and the ``distance`` between them."""
    rows = {k: np.array([getattr(r, k) for r in u_robs])[rob_of] for k in ("diameter", "step", "margin")}
    for k in ("start", "goal"):
        rows[k] = np.array([getattr(sc, k) for sc in u_scs], dtype=np.float64).reshape(-1, 2)[sc_of]
    (sx, sy), (gx, gy) = rows["start"].T, rows["goal"].T
    rows["distance"] = np.hypot(gx - sx, gy - sy)
    return rows


def _per_row_real(name: str, value, B: int, *, positive: bool) -> np.ndarray:
    """A number or ``(B,)`` numbers, each finite and > 0 (``positive``) or >= 0, as a ``(B,)`` array."""
    try:
        arr = np.asarray(value, dtype=np.float64)
        arr = np.broadcast_to(arr, (B,)).copy() if arr.ndim <= 1 else None
    except (TypeError, ValueError):
        arr = None
    if arr is None:
        raise ValueError(f"{name} must be a number or {B} numbers (one per row), got {value!r}")
    bad = ~np.isfinite(arr) | ((arr <= 0) if positive else (arr < 0))
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(
            f"{name} must be finite and {'> 0' if positive else '>= 0'} (metres), got {arr[i]!r}"
            + (f" at row {i}" if np.ndim(value) else "")
        )
    return arr


def _guide_rows(guide, u_scs, sc_of, u_robs, rob_of, B) -> tuple[list, np.ndarray]:
    """The distinct global paths of the rows and each row's index into them (-1: straight to the goal)."""
    path_of = np.full(B, -1, dtype=np.intp)
    if guide is None:
        return [], path_of
    items = list(guide) if isinstance(guide, (list, tuple)) else None
    if items is not None and len(items) != B:
        raise ValueError(f"guide must be one item or a sequence of {B} (one per row), got {len(items)} items")
    paths: list = []
    seen: dict[tuple, int] = {}
    for i in range(B):
        g = items[i] if items is not None else guide
        if g is None:
            continue
        u, r = int(sc_of[i]), int(rob_of[i])
        key = (id(g), u, r) if isinstance(g, str) else (id(g),)
        k = seen.get(key)
        if k is None:
            k = seen[key] = len(paths)
            paths.append(_guide_path(g, u_scs[u], u_robs[r]))
        path_of[i] = k
    return paths, path_of


def _field_rows(field, u_scs: list, sc_of: np.ndarray, B: int) -> tuple[list, np.ndarray]:
    """The distinct gains of the rows (equal by value) and each row's index into them: ``field`` one for
    every row or a sequence of ``B``, ``None`` (or a ``None`` item) the row's scenario's own."""
    per_row = isinstance(field, (list, tuple))
    if per_row and len(field) != B:
        raise ValueError(
            f"field must be one FieldConfig or a sequence of {B} (one per row), got {len(field)}"
        )
    for f in field if per_row else (field,):
        if f is not None and not isinstance(f, FieldConfig):
            raise ValueError(f"field must be a FieldConfig or None, got {f!r}")
    seen: dict[FieldConfig, int] = {}
    if not per_row:
        u_of = [seen.setdefault(sc.field_config if field is None else field, len(seen)) for sc in u_scs]
        return list(seen), np.asarray(u_of, dtype=np.intp)[sc_of]
    own = [sc.field_config for sc in u_scs]
    of = [seen.setdefault(own[u] if f is None else f, len(seen)) for u, f in zip(sc_of.tolist(), field)]
    return list(seen), np.asarray(of, dtype=np.intp)


def _robot(r) -> RobotConfig:
    if not isinstance(r, RobotConfig):
        raise ValueError(f"robots must be RobotConfig items, got {r!r}")
    return r


def rollout_batch(
    scenarios: Scenario | str | list | tuple,
    robots: RobotConfig | list | tuple,
    lam: np.ndarray | float,
    *,
    field: FieldConfig | None | list | tuple = None,
    fitness: FitnessConfig | None = None,
    planner: PlannerConfig | None = None,
    record_paths: bool = True,
    reading: Reading | None = None,
    limits: WorkLimits | None = None,
    guide: GlobalPath | str | None | list | tuple = None,
    lookahead: float | np.ndarray = DEFAULT_LOOKAHEAD,
    search: float | np.ndarray = DEFAULT_SEARCH,
) -> BatchResult:
    """Roll out row ``i``: robot ``robots[i]`` with ``lam[i]`` on ``scenarios[i]``, every row at once.

    :func:`rollout` generalised to a robot and a scenario per row (a single one of either is shared by
    every row): the loop is the same, with the robot's constants (step, radius, margin, window, box,
    budget) and the obstacles held per row. Rows are rolled out together in groups that share the
    gains (``field``, default each scenario's own) and whether they have obstacles; within a group the
    obstacle lists are padded to the longest one with absent obstacles (radius 0, far beyond every
    path and the influence distance ``rho0``), which add exactly nothing, so that row ``i`` equals
    ``rollout(scenarios[i], robots[i], lam[i], ...)`` bit for bit. The caps of ``limits`` apply to every row
    (the budget) and to the whole batch (the memory).

    Scenarios with many circles or with ``groups`` (BARN's worlds, maps) are not padded: their rows read
    each scenario's spatial index (:attr:`WorkLimits.index_above`), so that a set of hundreds of worlds of
    hundreds of circles (``scenario_set("barn-train")`` with one lam, say) runs in one call with memory
    bounded by the indexes and one chunk's gathered circles.

    ``guide``, ``lookahead``, ``search``: as in :func:`rollout`, one for every row or one per row
    (``guide``: a sequence of ``None``, ``"plan"`` or a global path; ``lookahead`` and ``search``: arrays
    of shape ``(B,)``).

    ``lam``: as in :func:`rollout`, and ``inf`` for a row of the classic APF (``rollout(..., lam=None)``,
    which reports its row with ``lam = inf``). ``field``: one for every row, or a sequence of ``B``
    (``None`` items: the row's scenario's own gains), so that candidates with their own ``eta`` and
    ``rho0`` (a tuner's generation) run in one call; rows are grouped by their gains (equal by value).
    """
    lams = check_lambdas(lam, allow_inf=True)
    B = lams.shape[0]
    u_scs, sc_of = _per_row("scenarios", scenarios, B, get_scenario)
    u_robs, rob_of = _per_row("robots", robots, B, _robot)
    rd, lim, fit, pc = _settings(reading, limits, fitness, planner)
    f_list, field_of = _field_rows(field, u_scs, sc_of, B)
    rows = _row_constants(u_scs, sc_of, u_robs, rob_of)
    start, goal, distance, step, margin = (rows[k] for k in ("start", "goal", "distance", "step", "margin"))
    R = 0.5 * rows["diameter"]
    # the budgets and the caps, row by row as rollout checks them
    if pc.max_steps is not None:
        budget = np.full(B, float(pc.max_steps))
        if pc.max_steps > lim.max_budget:
            lim.budget(pc, float(step[0]), float(distance[0]))
    else:
        raw = pc.budget_factor * distance / step
        over = ~(raw <= lim.max_budget)
        if over.any():
            i = int(np.argmax(over))
            lim.budget(pc, float(step[i]), float(distance[i]))
        budget = np.maximum(1.0, np.ceil(raw))
    need = 200.0 * B + (40.0 * float((budget + 2).sum()) if record_paths else 0.0)
    if need > lim.max_bytes:
        lim.check(B, int(budget.max()), record_paths)
    g_paths, path_of = _guide_rows(guide, u_scs, sc_of, u_robs, rob_of, B)
    look_d = _per_row_real("lookahead", lookahead, B, positive=True)
    look_s = _per_row_real("search", search, B, positive=False)
    # the per-row constants (the same arithmetic as _Rollout's)
    band = (
        (step.copy() if fit.band is None else np.full(B, float(fit.band)))
        if rd.window
        else np.full(B, math.inf)
    )
    offset_safe = R + margin
    n_real_u = np.array([sc.n_obstacles for sc in u_scs], dtype=np.intp)
    bounds_u = np.array(
        [(-np.inf, -np.inf, np.inf, np.inf) if sc.bounds is None else sc.bounds for sc in u_scs]
    )
    has_bounds = np.array([sc.bounds is not None for sc in u_scs])[sc_of]
    box = bounds_u[sc_of].T.copy()  # (4, B)
    box[:2] += np.where(has_bounds, R, 0.0)
    box[2:] -= np.where(has_bounds, R, 0.0)
    goal_outside = has_bounds & outside_box(goal[:, 0], goal[:, 1], box)
    c_field, c_vo = lambda_weights(lams, rd.exponent)
    out = _Outputs(B)
    record = [] if record_paths else None
    # rows are rolled out in groups of the same gains, the same "has obstacles", the same engine (many
    # circles or not) and the same mode (along a global path or not)
    block_u = [_block_engine(sc, lim) for sc in u_scs]
    keys: dict[tuple, int] = {}
    guided = path_of >= 0
    key_of = np.array(
        [
            keys.setdefault((f_list[f], bool(n_real_u[u]), block_u[u], bool(gd)), len(keys))
            for u, f, gd in zip(sc_of.tolist(), field_of.tolist(), guided.tolist())
        ],
        dtype=np.intp,
    )
    blocks_of: dict[int, tuple] = {}
    extra = 0.0
    for (fc, _, block, _), g in keys.items():  # the many-circle groups' indexes, checked before any work
        if not block:
            continue
        ids = np.flatnonzero(key_of == g)
        members, world = np.unique(sc_of[ids], return_inverse=True)
        near = np.zeros(members.size)
        np.maximum.at(near, world, (R + step)[ids])
        reaches = [
            max(fc.rho0, float(near[w])) if u_scs[u].n_obstacles > lim.index_above else None
            for w, u in enumerate(members.tolist())
        ]
        blk = _Blocks([u_scs[u] for u in members.tolist()], reaches, lim.max_bytes)
        blocks_of[g] = (blk, members, world)
        extra += blk.nbytes + _BLOCK_BYTES * blk.width * min(ids.size, lim.block_chunk(blk.width))
    if extra and need + extra > lim.max_bytes:
        lim.check(B, int(budget.max()), record_paths, extra)
    # no point of a path lies farther from the origin than this (a path is at most budget * step long)
    coords = [np.abs(start).max(), np.abs(goal).max()] + [
        np.abs(sc.centers).max() for sc in u_scs if sc.n_obstacles
    ]
    reach_max = float((budget * step).max()) + float(max(coords))
    for (fc, _, block, gd), g in keys.items():
        ids = np.flatnonzero(key_of == g) if len(keys) > 1 else np.arange(B)
        guides = guide_rows = None
        if gd:
            used, local = np.unique(path_of[ids], return_inverse=True)
            guides = _Guides([g_paths[k] for k in used.tolist()])
            guide_rows = (local.astype(np.intp), look_d[ids], look_s[ids])
        if block:
            blk, members, world = blocks_of[g]
            values = _row_values(
                ids, step, R, margin, band, offset_safe, goal, budget, box, goal_outside, fit,
                _goal_rho(u_scs, members)[world],
            )  # fmt: skip
            run = _RowsRollout(
                fc, pc, rd, fit.w, fit.S, out, record, B, ids, values, None, start[ids], c_field[ids],
                c_vo[ids], bool(has_bounds[ids].any()), blocks=blk, world=world, guides=guides,
                guide_rows=guide_rows,
            )  # fmt: skip
            run.run(lim.block_chunk(blk.width))
            continue
        members = np.unique(sc_of[ids])
        n = int(n_real_u[members].max())
        obs_u = _padded_circles(u_scs, members, n, 4.0 * (reach_max + fc.rho0) + 1.0)
        Rg, mg, bg = R[ids], margin[ids], band[ids]
        one = members.size == 1 and bool(np.all(Rg == Rg[0]))  # the same obstacles for every row: shared
        cols = members[:1] if one else sc_of[ids]
        obs = np.empty((4, n, cols.size))
        obs[:3] = obs_u[:, :, cols]
        obs[3] = obs[2] + (Rg[:1] if one else Rg)
        if n:
            gx, gy = goal[ids, 0], goal[ids, 1]
            rho_goal = np.hypot(gx - obs[0], gy - obs[1]) - obs[2]  # (n, rows), broadcast when shared
            goal_safe = rho_goal.min(axis=0) - Rg - mg
            goal_term = window_term(goal_safe, bg, fit.w, fit.S)
        else:
            goal_safe = np.full(ids.size, np.inf)
            goal_term = np.zeros(ids.size)
        goal_rho = goal_safe + offset_safe[ids]
        values = {
            "step": step[ids], "R": Rg, "margin": mg, "offset_safe": offset_safe[ids], "band": bg,
            "inband_rho": bg + offset_safe[ids], "near_rho": Rg + step[ids], "goal_x": goal[ids, 0],
            "goal_y": goal[ids, 1], "goal_term": goal_term, "goal_rho": goal_rho,
            "goal_hit": (goal_rho < Rg).astype(np.float64),
            "goal_outside": goal_outside[ids].astype(np.float64), "budget": budget[ids],
            "box_x0": box[0, ids], "box_y0": box[1, ids], "box_x1": box[2, ids], "box_y1": box[3, ids],
        }  # fmt: skip
        run = _RowsRollout(
            fc,
            pc,
            rd,
            fit.w,
            fit.S,
            out,
            record,
            B,
            ids,
            values,
            obs,
            start[ids],
            c_field[ids],
            c_vo[ids],
            bool(has_bounds[ids].any()),
            guides=guides,
            guide_rows=guide_rows,
        )
        run.run(lim.chunk)
    o = out
    o.end[o.reached] = goal[o.reached]
    min_safe = o.min_rho - offset_safe
    d = o.d_band + closest_term(min_safe, band, fit.w, fit.S)  # 0 where min_safe is inf (no obstacles)
    res = BatchResult(
        distinct_robots=tuple(u_robs),
        robot_index=rob_of,
        planner=pc,
        reading=rd,
        min_safe=min_safe,
        n_points=o.steps + 1 + o.appended,
        **_scored(o, np.asarray(d, dtype=np.float64), fit, lams),
        **_distinct_fields((u_scs, sc_of), (f_list, field_of), (g_paths, path_of), look_d),
        **rows,
        search=np.where(guided, look_s, np.nan),
    )
    object.__setattr__(res, "_record", record)
    return res
