"""The differential-drive robot rolled out in batches: N rows (a start state, a scenario and a controller's
parameters each; rows on different worlds) stepped one control period at a time (docs/model.md, "The
differential-drive robot rolled out").

:func:`drive_rollout` is to the wheeled robot of :mod:`vo_gym.core.diffdrive` what
:func:`vo_gym.core.planner.rollout_batch` is to the paper's holonomic robot. Each period, for every row
still running, at once:

1. **The geometry** at the robot's position, with the batched planner's engines
   (:mod:`vo_gym.core.planner`): every circle for a scenario of the paper's kind (at most
   :attr:`~vo_gym.core.planner.WorkLimits.index_above` circles, no groups), else the circles the
   scenario's spatial index (:mod:`vo_gym.core.spatial`) lists at the point; the distance to the goal and,
   along a global path, the robot's progress and its lookahead point (the planner's semantics,
   :func:`vo_gym.core.global_path.lookahead`).
2. **The point is scored**: the fitness terms of the path (:mod:`vo_gym.core.fitness`, the paper's F on the
   robot's positions; a period in which the robot did not move adds no point), and its contacts.
3. **The end**: a row ends when the robot's disc overlaps an obstacle or leaves the arena (``collided``:
   at this point or on the move that led here), else when its centre lies within ``goal_radius`` of the
   goal (``reached``), else when its budget of periods is spent (``timed_out``); an APF row whose field
   is exactly zero ends ``stuck`` (the robot would stand there until the time runs out).
4. **The controller** gives ``(v, w)``: ``"apf"``, the field's direction at the robot
   (:func:`vo_gym.core.forces.direction_xy` or, on the index, ``direction_sums``: the APF with its virtual
   obstacle at ``lam``, or the classic APF at ``lam = inf``), attracted to the goal or to the lookahead
   point, turned into commands by the tracking law (:func:`vo_gym.core.diffdrive.track`); ``"dwa"``,
   :func:`vo_gym.core.dwa.dwa_command` on the scenario's clearance (:mod:`vo_gym.core.clearance`: exact
   distances to few circles, a distance field of many; the walls), along the global path with the
   lookahead point ``DWAConfig.local_goal_distance`` ahead as its local goal.
5. **The motion**: :func:`vo_gym.core.diffdrive.step` (the dynamic window, the exact arc). **The swept
   contact** of the move is tested on its chord (:func:`vo_gym.core.geometry.segment_hits_circle`, the
   pymunk world's test): the arc of one period lies within its sagitta ``2 (v / w) sin^2(w T / 4) <= v T |w
   T| / 8`` of its chord, 0.25 mm at BARN's limits (0.025 m per period, 0.0785 rad per period), so a
   contact is missed only by a disc that comes within 0.25 mm of an obstacle; the chord is what the envs'
   pymunk world moves the disc along, so that the envs and this rollout agree on contacts.

Rows are rolled out in groups that share the controller's configuration (the field's gains, a DWA
configuration), the geometry engine and the mode (along a global path or not), group after group, each in
chunks of bounded memory; within a group nothing loops over rows. :class:`DriveResult` holds per row what
:class:`vo_gym.core.planner.BatchResult` holds (outcome, periods, time, path, length, clearance, the
fitness terms) and the controller's compute time per decision.

Units: metres, seconds, radians. Only NumPy (and what the planner's engines use) is imported.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from dataclasses import field as dataclass_field
from functools import cached_property
from types import SimpleNamespace
from typing import Any

import numpy as np

from vo_gym.core.clearance import ScenarioClearance, uses_field
from vo_gym.core.config import FieldConfig, FitnessConfig, PlannerConfig, RobotConfig, check_real
from vo_gym.core.diffdrive import THETA, DiffDriveConfig, TrackingConfig, V, X, Y, check_state, make_state
from vo_gym.core.diffdrive import step as drive_step
from vo_gym.core.diffdrive import track as track_law
from vo_gym.core.dwa import DWAConfig, dwa_command
from vo_gym.core.fitness import closest_term, turn_term, window_term
from vo_gym.core.forces import lambda_weights
from vo_gym.core.geometry import outside_box
from vo_gym.core.global_path import GlobalPath
from vo_gym.core.planner import (
    _BLOCK_BYTES,
    DEFAULT_LOOKAHEAD,
    DEFAULT_SEARCH,
    MODEL_READING,
    WorkLimits,
    _block_engine,
    _Blocks,
    _BlockSet,
    _ChunkStart,
    _distinct_fields,
    _DistinctRows,
    _few_direction,
    _guide_rows,
    _Guides,
    _GuideState,
    _padded_circles,
    _per_row,
    _RecordedRows,
    _scored,
    _WorkingSet,
)
from vo_gym.core.scenarios import Scenario, get_scenario

__all__ = [
    "CONTROLLERS",
    "OUTCOMES",
    "DEFAULT_RADIUS",
    "DEFAULT_MARGIN",
    "DriveResult",
    "drive_rollout",
    "robot_config",
]

#: The controllers of :func:`drive_rollout`.
CONTROLLERS: tuple[str, ...] = ("apf", "dwa")
#: BARN's outcomes (:meth:`DriveResult.outcome`).
OUTCOMES: tuple[str, ...] = ("succeeded", "collided", "timeout")
#: The robot as a disc: half the Jackal's 0.43 m width (BARN's robot), metres.
DEFAULT_RADIUS: float = 0.215
#: The clearance the fitness (3.5) and a planned global path keep beyond the radius, metres.
DEFAULT_MARGIN: float = 0.05


def robot_config(robot: DiffDriveConfig, radius: float, margin: float) -> RobotConfig:
    """The paper's :class:`~vo_gym.core.config.RobotConfig` of a differential-drive robot, what the fitness
    and the global path read: diameter ``2 radius``, margin ``margin``, and as its ``step`` the distance the
    robot covers in one period at full speed, ``max_speed * period`` (the fitness's window band, the goal
    radius and the period budget)."""
    return RobotConfig(diameter=2.0 * radius, step=robot.max_speed * robot.period, margin=margin)


# ---------------------------------------------------------------------------------------------------
# the result
# ---------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class DriveResult(_DistinctRows, _RecordedRows):
    """The rows of a :func:`drive_rollout`; arrays have shape ``(N,)`` unless stated.

    Attributes:
        controller: ``"apf"`` or ``"dwa"``.
        robot: the limits; ``radius``, ``margin``: the disc and the fitness's margin (metres).
        reached: the robot's centre came within ``goal_radius`` of the goal without a contact.
        collided: the disc overlapped an obstacle (at a point or on a move) or left the arena's bounds.
        stuck: (APF) the field was exactly zero; timed_out: the budget ran out.
        steps: periods driven; time: ``steps * period``, seconds.
        length: the distance driven, ``sum |v| T`` over the periods (the arcs' lengths), metres.
        min_clearance: the smallest distance from the disc to an obstacle over the path's points,
            ``min rho - radius`` (metres; ``inf`` with no obstacles); min_safe: ``min_clearance - margin``.
        alphapath, d, fitness: the paper's terms of the path (:class:`vo_gym.core.fitness.FitnessTerms`; F is
            ``inf`` unless reached), on its points without the repeats of periods in which it stood still.
        decision_time: the controller's mean compute time per decision of the row, seconds (its share of
            the batched calls: the call's time over its rows).
        fallbacks: (DWA) the decisions with no admissible trajectory.
        budget: the periods allowed; goal_radius: metres.
        start, end: the first and the last state, ``(N, 5)`` (:data:`vo_gym.core.diffdrive.STATE_FIELDS`).
        goal: ``(N, 2)``.
        lam: (APF) the robot size factor (``inf``: the classic APF); ``nan`` for DWA.
        n_points: the states recorded per row, ``steps + 1``.
        distinct_scenarios, scenario_index: the rows' scenarios as the distinct ones and an index.
        distinct_fields, field_index; distinct_dwa, dwa_index: the controllers' configurations likewise
            (-1 where a row has none).
        distinct_guides, guide_index: the global paths (-1: straight to the goal).
        lookahead: each row's lookahead distance along its global path (``nan`` straight to the goal).
    """

    controller: str
    robot: DiffDriveConfig
    radius: float
    margin: float
    tracking: TrackingConfig
    fitness_config: FitnessConfig
    reached: np.ndarray
    collided: np.ndarray
    stuck: np.ndarray
    timed_out: np.ndarray
    steps: np.ndarray
    length: np.ndarray
    min_rho: np.ndarray
    alphapath: np.ndarray
    d: np.ndarray
    fitness: np.ndarray
    decision_time: np.ndarray
    fallbacks: np.ndarray
    budget: np.ndarray
    goal_radius: np.ndarray
    start: np.ndarray
    end: np.ndarray
    goal: np.ndarray
    lam: np.ndarray
    distinct_scenarios: tuple[Scenario, ...]
    scenario_index: np.ndarray
    distinct_fields: tuple[FieldConfig, ...]
    field_index: np.ndarray
    distinct_dwa: tuple[DWAConfig, ...]
    dwa_index: np.ndarray
    distinct_guides: tuple[GlobalPath, ...]
    guide_index: np.ndarray
    lookahead: np.ndarray
    _record: list | None = dataclass_field(default=None, repr=False)

    @property
    def time(self) -> np.ndarray:
        """Seconds driven: ``steps * period``."""
        return self.steps * self.robot.period

    @property
    def n_points(self) -> np.ndarray:
        return self.steps + 1

    @property
    def distance(self) -> np.ndarray:
        """Each row's distance from its start to its goal, metres (what the tuners' failure score,
        :func:`vo_gym.core.algorithm2.penalised_fitness`, divides the remaining distance by)."""
        return np.hypot(self.goal[:, 0] - self.start[:, X], self.goal[:, 1] - self.start[:, Y])

    @property
    def min_clearance(self) -> np.ndarray:
        """``min rho - radius`` over the path's points, metres."""
        return self.min_rho - self.radius

    @property
    def min_safe(self) -> np.ndarray:
        """Equation (3.5)'s smallest ``safe`` over the path, ``min_clearance - margin``."""
        return self.min_rho - self.radius - self.margin

    @cached_property
    def states(self) -> np.ndarray:
        """Every recorded state, row after row, ``(sum of n_points, 5)``: the start and each period's end."""
        off = self.offsets
        out = np.empty((int(off[-1]), 5))
        out[off[:-1]] = self.start
        for t, ids, s in self._record:
            out[off[ids] + t] = s
        return out

    @property
    def points(self) -> np.ndarray:
        """Every recorded position, row after row, ``(sum of n_points, 2)``."""
        return self.states[:, :2]

    def path(self, i: int) -> np.ndarray:
        """The positions of row ``i``, ``(n_i, 2)``: its start and the end of each period."""
        return self.poses(i)[:, :2]

    def poses(self, i: int) -> np.ndarray:
        """The states of row ``i``, ``(n_i, 5)``."""
        i = self._row(i)
        return self.states[self.offsets[i] : self.offsets[i + 1]]

    def outcome(self, i: int) -> str:
        """BARN's outcome of row ``i``: ``succeeded``, ``collided`` or ``timeout`` (a stuck APF counts as a
        timeout: the robot would stand still until the time runs out)."""
        if self.reached[i]:
            return "succeeded"
        return "collided" if self.collided[i] else "timeout"

    def mode(self, i: int) -> str:
        """``direct`` or ``global-path``."""
        return "direct" if self.guide_index[i] < 0 else "global-path"

    def summary(self, i: int) -> dict[str, Any]:
        """Plain numbers for row ``i``."""
        return {
            "controller": self.controller,
            "mode": self.mode(i),
            "outcome": self.outcome(i),
            "reached": bool(self.reached[i]),
            "collided": bool(self.collided[i]),
            "stuck": bool(self.stuck[i]),
            "steps": int(self.steps[i]),
            "time": float(self.time[i]),
            "length": float(self.length[i]),
            "min_clearance": float(self.min_clearance[i]),
            "fitness": float(self.fitness[i]),
            "alphapath": float(self.alphapath[i]),
            "d": float(self.d[i]),
            "decision_time": float(self.decision_time[i]),
            "fallbacks": int(self.fallbacks[i]),
            "lambda": float(self.lam[i]),
        }


# ---------------------------------------------------------------------------------------------------
# arguments
# ---------------------------------------------------------------------------------------------------


def _is_rows(value: Any) -> bool:
    return isinstance(value, (list, tuple))


def _count(name: str, value: Any, counts: dict[str, int], *, array: bool = False) -> None:
    """Note the row count a per-row argument asks for (a list or tuple; with ``array``, a 1-D array too)."""
    if _is_rows(value):
        counts[name] = len(value)
    elif array and value is not None and np.ndim(value) >= 1:
        counts[name] = int(np.shape(value)[0])


def _per_row_array(name: str, value: Any, N: int, unit: str = "") -> np.ndarray:
    """A number or ``N`` numbers as an ``(N,)`` float array of its own (``unit``: said in the message)."""
    try:
        arr = np.asarray(value, dtype=np.float64)
        ok = arr.ndim == 0 or arr.shape == (N,)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"{name} must be a number or {N} numbers ({unit}one per row), got {value!r}")
    return np.broadcast_to(arr, (N,)).copy()


def _per_row_values(name: str, value: Any, N: int, *, positive: bool, allow_inf: bool = False) -> np.ndarray:
    arr = _per_row_array(name, value, N)
    bad = np.isnan(arr) | (np.isinf(arr) if not allow_inf else (arr == -np.inf))
    bad |= (arr <= 0) if positive else (arr < 0)
    if bad.any():
        i = int(np.argmax(bad))
        what = "> 0" if positive else ">= 0"
        raise ValueError(
            f"{name} must be {'' if allow_inf else 'finite and '}{what}, got {arr[i]!r}"
            + (f" at row {i}" if np.ndim(value) else "")
        )
    return arr


def _per_row_angles(value: Any, N: int) -> np.ndarray:
    arr = _per_row_array("heading", value, N, "radians, ")
    if not np.isfinite(arr).all():
        raise ValueError(f"heading must be finite, got {arr[~np.isfinite(arr)][0]!r}")
    return arr


def _config(name: str, value: Any, cls: type):
    """``value`` as a ``cls`` configuration: itself, a dict of its fields, or ``None`` (the defaults)."""
    if value is None:
        return cls()
    if isinstance(value, Mapping):
        return cls.from_dict(dict(value), where=name)
    if not isinstance(value, cls):
        raise ValueError(f"{name} must be a {cls.__name__}, a dict of its fields or None, got {value!r}")
    return value


def _budgets(robot, planner, lim, distance, max_periods, time_limit) -> np.ndarray:
    if max_periods is not None and time_limit is not None:
        raise ValueError(f"give max_periods or time_limit, not both (got {max_periods!r} and {time_limit!r})")
    if max_periods is not None:
        raw = np.full(distance.shape, check_real("max_periods", max_periods, positive=True, integer=True))
    elif time_limit is not None:
        t = check_real("time_limit", time_limit, positive=True)
        raw = np.full(distance.shape, math.ceil(t / robot.period - 1e-9))
    else:
        raw = np.ceil(planner.budget_factor * distance / (robot.max_speed * robot.period))
    over = ~(raw <= lim.max_budget)
    if over.any():
        i = int(np.argmax(over))
        raise ValueError(
            f"a budget of {raw[i]:.3g} periods (row {i}) exceeds the cap of {lim.max_budget} "
            "(WorkLimits.max_budget); give a smaller max_periods or time_limit, or pass "
            "limits=WorkLimits(max_budget=...)"
        )
    return np.maximum(raw, 1.0).astype(np.int64)


# ---------------------------------------------------------------------------------------------------
# the loop
# ---------------------------------------------------------------------------------------------------


class _Out:
    """The per-row outputs of a whole rollout, filled as rows end."""

    def __init__(self, N: int) -> None:
        self.reached = np.zeros(N, dtype=bool)
        self.collided = np.zeros(N, dtype=bool)
        self.stuck = np.zeros(N, dtype=bool)
        self.timed_out = np.zeros(N, dtype=bool)
        self.steps = np.zeros(N, dtype=np.int64)
        self.length = np.zeros(N)
        self.min_rho = np.full(N, np.inf)
        self.alpha = np.zeros(N)
        self.d_band = np.zeros(N)
        self.dec_time = np.zeros(N)
        self.fallbacks = np.zeros(N, dtype=np.int64)
        self.end = np.zeros((N, 5))


class _Group:
    """One group of rows (the same controller configuration, engine and mode): its constants."""

    def __init__(self, **kw: Any) -> None:
        self.__dict__.update(kw)


class _Rows:
    """What the rows of a chunk carry from period to period, dropped together (names as attributes)."""

    NAMES = (
        "S", "goal", "budget", "radius", "alpha", "d_band", "min_rho", "lastx", "lasty", "dirx", "diry",
        "has_dir", "collided", "length", "dec", "fallbacks", "live", "active",
    )  # fmt: skip

    def __init__(self, **arrays: np.ndarray) -> None:
        self.__dict__.update(arrays)

    def drop(self, ws: _WorkingSet, done: np.ndarray, *extra: np.ndarray) -> tuple[np.ndarray, ...]:
        """Drop the rows ``done`` here and from the working set ``ws`` (``extra``: returned filtered)."""
        names = [k for k in self.NAMES if getattr(self, k, None) is not None]
        got = ws.drop(done, *(getattr(self, k) for k in names), *extra)
        self.__dict__.update(zip(names, got[: len(names)]))
        keep = ~done
        if getattr(self, "box", None) is not None:
            self.box = self.box[:, keep]
        if getattr(self, "paths", None) is not None:
            self.paths = [p for p, k in zip(self.paths, keep.tolist()) if k]
        return got[len(names) :]

    def retire(self, out: _Out, done: np.ndarray, t: int, *, stuck: bool = False) -> None:
        """Write the outputs of the rows ``done``."""
        rows = self.live[done]
        c, r = self.collided[done], (self.reached[done] if not stuck else False)
        out.collided[rows] = c
        out.reached[rows] = r
        out.timed_out[rows] = False if stuck else ~(c | r)
        out.stuck[rows] = stuck
        out.steps[rows] = t
        out.length[rows] = self.length[done]
        out.min_rho[rows] = self.min_rho[done]
        out.alpha[rows] = self.alpha[done]
        out.d_band[rows] = self.d_band[done]
        out.dec_time[rows] = self.dec[done] / max(t, 1)
        out.fallbacks[rows] = self.fallbacks[done]
        out.end[rows] = self.S[done]


def _run_chunk(g: _Group, ids: np.ndarray, out: _Out, record: list | None) -> None:
    """Roll the rows ``ids`` of group ``g`` out to their ends."""
    m = ids.size
    S = g.state[ids].copy()  # (m, 5)
    goal = g.goal[ids]
    per_row = ("goal_x", "goal_y")
    par = np.stack((goal[:, 0], goal[:, 1]))
    guide = None
    if g.guides is not None:
        guide = _GuideState(g.guides, g.guide_row[ids], g.look[ids], np.full(m, g.search))
    direction = None
    shared = {"R": g.R} if g.block else {}
    rows = _ChunkStart(S[:, X], S[:, Y], g.c_field[ids], g.c_vo[ids], ids, shared, per_row, par, guide=guide)
    if g.block:
        ws = _BlockSet(rows, g.blocks, g.world[ids])
        if g.controller == "apf":
            direction = ws.direction_for(g.run)
    else:
        obs = g.obs if g.obs.shape[2] == 1 else g.obs[:, :, ids]
        shared_obs = (obs[0], obs[1], obs[2], obs[3]) if obs.shape[2] == 1 else obs.copy()
        ws = _WorkingSet(rows, g.n_obs, g.has_radius, shared_obs)
    c = _Rows(
        S=S, goal=goal, budget=g.budget[ids], radius=g.goal_radius[ids], alpha=np.zeros(m),
        d_band=np.zeros(m), min_rho=np.full(m, np.inf), lastx=S[:, X].copy(), lasty=S[:, Y].copy(),
        dirx=np.zeros(m), diry=np.zeros(m), has_dir=np.zeros(m, dtype=bool),
        collided=np.zeros(m, dtype=bool), length=np.zeros(m), dec=np.zeros(m),
        fallbacks=np.zeros(m, dtype=np.int64), live=ids, active=np.arange(m),
    )  # fmt: skip
    c.box = g.box[:, ids] if g.has_box else None  # (4, m): the bounds shrunk by the radius
    c.paths = None
    clearance = None
    if g.controller == "dwa":
        if g.guides is not None:
            c.paths = [g.guide_points[k] for k in g.guide_row[ids].tolist()]
        cl = g.clearance
        cl.set(tuple(a[:, ids] if a.ndim == 3 else a[ids] for a in g.clear_rows))

        def clearance(x, y, rows):
            return cl(x, y, c.active[rows])

    R, off_safe = g.R, g.R + g.margin
    band, fw, fS = g.band, g.fit.w, g.fit.S
    rob, tc = g.robot, g.tracking
    T = rob.period
    t = 0
    while True:
        ws.locate()
        S = c.S
        x, y = S[:, X], S[:, Y]
        rho_min = ws.rho_min if ws.n_obs else np.full(x.size, np.inf)
        # the point: a new one where the robot moved (or the start)
        if t == 0:
            new = np.ones(x.size, dtype=bool)
        else:
            sx, sy = x - c.lastx, y - c.lasty
            new = (sx != 0.0) | (sy != 0.0)
            if new.any():
                c.alpha += np.where(new & c.has_dir, turn_term(c.dirx, c.diry, sx, sy), 0.0)
                c.dirx = np.where(new, sx, c.dirx)
                c.diry = np.where(new, sy, c.diry)
                c.has_dir |= new
        if ws.n_obs and new.any():
            safe = rho_min - off_safe
            finite = np.isfinite(safe)
            share = window_term(np.where(finite, safe, 0.0), band, fw, fS)
            c.d_band += np.where(new & finite, share, 0.0)
        c.lastx, c.lasty = x.copy(), y.copy()
        np.minimum(c.min_rho, rho_min, out=c.min_rho)
        if ws.n_obs:
            c.collided |= rho_min < R
        if c.box is not None:
            c.collided |= outside_box(x, y, c.box)
        c.reached = (ws.rho_g <= c.radius) & ~c.collided
        done = c.collided | c.reached | (t >= c.budget)
        if done.any():
            c.retire(out, done, t)
            c.drop(ws, done)
            if not c.live.size:
                return
        n_live = c.live.size
        S = c.S
        # the controller
        t0 = time.perf_counter()
        if g.controller == "apf":
            if g.block:
                dx, dy, stuck = direction(ws)
            else:
                dx, dy, stuck = _few_direction(ws, g.fc, g.rho_floor, "goal")
            if stuck.any():
                c.retire(out, stuck, t, stuck=True)
                dx, dy = c.drop(ws, stuck, dx, dy)
                if not c.live.size:
                    return
            S = c.S
            v_cmd, w_cmd = track_law(S, np.stack((dx, dy), axis=1), rob, tc, goal_distance=ws.rho_g)
        else:
            local = None
            if g.guides is not None:  # the lookahead point, DWAConfig.local_goal_distance ahead
                local = np.stack((S[:, X] + ws.fgx, S[:, Y] + ws.fgy), axis=1)
            v_cmd, w_cmd, info = dwa_command(
                S, g.dwa, c.goal, c.paths, clearance, indexed=True, local_goal=local
            )
            c.fallbacks += info["fallback"]
        c.dec += (time.perf_counter() - t0) / n_live  # the call's time, shared by the rows it served
        # the motion and its swept contact (on the chord), for the rows that can reach an obstacle
        S1 = drive_step(S, v_cmd, w_cmd, rob)
        if ws.n_obs:
            chord = np.hypot(S1[:, X] - S[:, X], S1[:, Y] - S[:, Y])
            near = np.flatnonzero(~c.collided & (ws.rho_min < R + chord))
            if near.size:
                hit = ws.hits(near, S[near, X], S[near, Y], S1[near, X], S1[near, Y])
                c.collided[near[hit]] = True
        c.length += np.abs(S1[:, V]) * T
        c.S = S1
        t += 1
        ws.state[0] = S1[:, X]
        ws.state[1] = S1[:, Y]
        if record is not None:
            record.append((t, c.live.copy(), S1.copy()))


# ---------------------------------------------------------------------------------------------------
# the rollout
# ---------------------------------------------------------------------------------------------------


def drive_rollout(
    scenarios: Scenario | str | Sequence[Scenario | str],
    controller: str = "apf",
    *,
    lam: Any = None,
    robot: DiffDriveConfig | Mapping[str, Any] | None = None,
    radius: float = DEFAULT_RADIUS,
    margin: float = DEFAULT_MARGIN,
    tracking: TrackingConfig | Mapping[str, Any] | None = None,
    field: FieldConfig | Sequence[FieldConfig] | None = None,
    dwa: DWAConfig | Mapping[str, Any] | Sequence[DWAConfig | Mapping[str, Any]] | None = None,
    guide: GlobalPath | str | None | Sequence[GlobalPath | str | None] = None,
    lookahead: float | np.ndarray = DEFAULT_LOOKAHEAD,
    search: float = DEFAULT_SEARCH,
    state: Any = None,
    heading: Any = None,
    goal_radius: float | np.ndarray | None = None,
    max_periods: int | None = None,
    time_limit: float | None = None,
    fitness: FitnessConfig | None = None,
    planner: PlannerConfig | None = None,
    record_paths: bool = True,
    clearance_resolution: float | None = None,
    limits: WorkLimits | None = None,
) -> DriveResult:
    """Roll out N differential-drive robots, one per row, each period at once (see the module's docstring).

    Per-row arguments take one value for every row or a sequence (a list or tuple; for numbers, also an
    array) of N, one per row; N is their common length (1 if none is a sequence).

    Args:
        scenarios: a Scenario or a name (:func:`vo_gym.core.scenarios.get_scenario`), or one per row.
        controller: ``"apf"`` (the field and the tracking law) or ``"dwa"``
            (:func:`vo_gym.core.dwa.dwa_command`).
        lam: (APF) the robot size factor per row, each >= 0; ``inf`` or ``None`` (every row): the classic
            APF, without a virtual obstacle.
        robot: the limits and the period (:class:`~vo_gym.core.diffdrive.DiffDriveConfig`, BARN's Jackal by
            default), shared by every row.
        radius: the disc, metres (BARN's Jackal: 0.215); margin: the clearance beyond it that the fitness
            (3.5) and a planned global path keep (metres).
        tracking: (APF) the tracking law's gains (:class:`~vo_gym.core.diffdrive.TrackingConfig`).
        field: (APF) the gains, one or per row; default each scenario's own.
        dwa: (DWA) the configuration, one or per row: a :class:`~vo_gym.core.dwa.DWAConfig`, or a dict of
            its fields changed from ``DWAConfig.for_robot(robot, robot_radius=radius)`` (the default).
        guide: ``None`` (straight to the goal), ``"plan"`` (:func:`vo_gym.core.global_path.plan_global_path`
            for ``radius`` and ``margin``) or a :class:`~vo_gym.core.global_path.GlobalPath`; one or per row.
            Along it the APF is attracted to the point ``lookahead`` metres (one or per row) ahead of the
            robot's projection, searched within ``search`` metres of its progress (the batched planner's
            semantics); DWA reads it as its path and the point ``local_goal_distance`` ahead as its local
            goal.
        state: the start states, ``(N, 5)`` or ``(5,)`` (:func:`vo_gym.core.diffdrive.make_state`); default
            the scenario's start at rest, heading at the goal (``heading``: another heading, radians, one or
            per row).
        goal_radius: a row succeeds when the robot's centre comes within this of the goal (metres, one or
            per row). Default, for the APF ``max_speed * period``, the distance of one period at full speed
            (the planner's "within a step of the goal"; there is no final jump onto the goal); for DWA the
            length of its shortest trajectory, ``min_vel_x * sim_time`` (0.2 m with BARN's values), since
            every trajectory it samples would overshoot a goal nearer than about half of that, and it
            stops (ROS's planner stops within its ``xy_goal_tolerance``). BARN counts 1 m.
        max_periods, time_limit: the budget, in periods or in seconds (at most one); default the planner's
            rule, ``ceil(budget_factor * distance / (max_speed * period))`` (``planner.budget_factor``, 10).
        fitness: the fitness's weights (:class:`~vo_gym.core.config.FitnessConfig`; its band is, by default,
            the period's full-speed distance).
        planner: ``budget_factor`` and ``rho_floor`` (:class:`~vo_gym.core.config.PlannerConfig`).
        record_paths: keep every state (``DriveResult.path``); without, the memory is bounded by the chunks.
        clearance_resolution: (DWA) the cell of the distance fields of scenarios of many circles
            (:data:`vo_gym.core.clearance.CLEARANCE_RESOLUTION` by default).
        limits: the caps on the work (:class:`vo_gym.core.planner.WorkLimits`: the budget, the memory, the
            chunks, the spatial index's threshold).
    """
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {list(CONTROLLERS)}, got {controller!r}")
    rob = _config("robot", robot, DiffDriveConfig)
    R = check_real("radius", radius, positive=True)
    mg = check_real("margin", margin, nonnegative=True)
    paper_robot = robot_config(rob, R, mg)
    tc = _config("tracking", tracking, TrackingConfig)
    fit = fitness or FitnessConfig()
    if not isinstance(fit, FitnessConfig):
        raise ValueError(f"fitness must be a FitnessConfig or None, got {fitness!r}")
    pc = planner or PlannerConfig()
    if not isinstance(pc, PlannerConfig):
        raise ValueError(f"planner must be a PlannerConfig or None, got {planner!r}")
    lim = WorkLimits() if limits is None else limits
    if not isinstance(lim, WorkLimits):
        raise ValueError(f"limits must be a WorkLimits, got {limits!r}")
    if not isinstance(record_paths, bool):
        raise ValueError(f"record_paths must be True or False, got {record_paths!r}")
    if controller == "dwa" and lam is not None:
        raise ValueError(f"lam applies to the APF only, got lam={lam!r} with controller='dwa'")
    if controller == "apf" and dwa is not None:
        raise ValueError(
            "dwa applies to controller='dwa' only, got a dwa configuration with controller='apf'"
        )
    if controller == "dwa" and field is not None:
        raise ValueError("field applies to controller='apf' only")
    # the number of rows
    counts: dict[str, int] = {}
    _count("scenarios", scenarios, counts)
    _count("lam", lam, counts, array=True)
    _count("field", field, counts)
    _count("dwa", dwa, counts)
    _count("guide", guide, counts)
    _count("lookahead", lookahead, counts, array=True)
    _count("heading", heading, counts, array=True)
    _count("goal_radius", goal_radius, counts, array=True)
    if state is not None and np.ndim(state) == 2:
        counts["state"] = int(np.shape(state)[0])
    lengths = set(counts.values())
    if len(lengths) > 1:
        raise ValueError(f"the per-row arguments must have one length, got {counts}")
    N = lengths.pop() if lengths else 1
    if N < 1:
        raise ValueError(f"a rollout needs at least one row, got {counts}")
    u_scs, sc_of = _per_row("scenarios", scenarios, N, get_scenario)
    start_sc = np.array([sc.start for sc in u_scs], dtype=np.float64).reshape(-1, 2)[sc_of]
    goal = np.array([sc.goal for sc in u_scs], dtype=np.float64).reshape(-1, 2)[sc_of]
    # the start states
    if state is not None:
        if heading is not None:
            raise ValueError("give state or heading, not both")
        S0 = check_state(state)
        S0 = np.broadcast_to(S0, (N, 5)).copy() if S0.ndim == 1 else S0.copy()
        S0[:, THETA] = make_state(S0[:, X], S0[:, Y], S0[:, THETA])[:, THETA]
    else:
        if heading is None:
            th = np.arctan2(goal[:, 1] - start_sc[:, 1], goal[:, 0] - start_sc[:, 0])
        else:
            th = _per_row_angles(heading, N)
        S0 = make_state(start_sc[:, 0], start_sc[:, 1], th)
    distance = np.hypot(goal[:, 0] - S0[:, X], goal[:, 1] - S0[:, Y])
    budget = _budgets(rob, pc, lim, distance, max_periods, time_limit)
    g_rad = None if goal_radius is None else _per_row_values("goal_radius", goal_radius, N, positive=True)
    need = 200.0 * N + (48.0 * float((budget + 1).sum()) if record_paths else 0.0)
    if need > lim.max_bytes:
        lim.check(N, int(budget.max()), record_paths)
    # the controllers' parameters
    if controller == "apf":
        if lam is None:
            lams = np.full(N, np.inf)
        else:
            lams = _per_row_values("lam", lam, N, positive=False, allow_inf=True)
        with np.errstate(divide="ignore", over="ignore"):
            c_field, c_vo = lambda_weights(lams, MODEL_READING.exponent)
        if field is not None:
            for f in field if _is_rows(field) else [field]:
                if not isinstance(f, FieldConfig):
                    raise ValueError(f"field must be a FieldConfig, one or per row, got {f!r}")
            u_fields, fd_of = _per_row("field", field, N, lambda f: f)
        else:
            u_fields = list(dict.fromkeys(sc.field_config for sc in u_scs))
            fd_of = np.array([u_fields.index(u_scs[u].field_config) for u in sc_of.tolist()], dtype=np.intp)
        u_dwa, dw_of = [], np.full(N, -1, dtype=np.intp)
    else:
        lams = np.full(N, np.nan)
        c_field, c_vo = np.ones(N), np.zeros(N)
        base = DWAConfig.for_robot(rob, robot_radius=R)

        def to_dwa(v):
            if v is None:
                return base
            if isinstance(v, DWAConfig):
                return v
            if isinstance(v, Mapping):
                return base.replace(**dict(v)) if v else base
            raise ValueError(
                f"dwa must be a DWAConfig, a dict of its fields or None, one or per row, got {v!r}"
            )

        u_dwa, dw_of = _per_row("dwa", dwa, N, to_dwa)
        u_fields, fd_of = [], np.full(N, -1, dtype=np.intp)
    if g_rad is None:  # one period at full speed; DWA's shortest trajectory (it cannot settle closer)
        g_rad = np.full(N, rob.max_speed * rob.period)
        if controller == "dwa":
            shortest = np.array([max(0.0, c.min_vel_x) * c.sim_time for c in u_dwa])[dw_of]
            g_rad = np.maximum(g_rad, shortest)
    # the global paths
    look = _per_row_values("lookahead", lookahead, N, positive=True)
    srch = check_real("search", search, nonnegative=True)
    g_paths, gd_of = _guide_rows(guide, u_scs, sc_of, [paper_robot], np.zeros(N, dtype=np.intp), N)
    if controller == "dwa":  # DWA's lookahead is its local goal distance
        look = np.array([u_dwa[k].local_goal_distance for k in dw_of.tolist()])
    band = fit.band_for(paper_robot)
    has_bounds_u = np.array([sc.bounds is not None for sc in u_scs])
    bounds_u = np.array(
        [(-np.inf, -np.inf, np.inf, np.inf) if sc.bounds is None else sc.bounds for sc in u_scs]
    ).reshape(-1, 4)
    box = bounds_u[sc_of].T.copy()
    hb = has_bounds_u[sc_of]
    box[:2] += np.where(hb, R, 0.0)
    box[2:] -= np.where(hb, R, 0.0)
    out = _Out(N)
    record: list | None = [] if record_paths else None
    # the groups: the controller's configuration, the engine, the mode (and for DWA the clearance's kind)
    block_u = [_block_engine(sc, lim) for sc in u_scs]
    field_u = [uses_field(sc) for sc in u_scs]
    has_obs_u = [sc.n_obstacles > 0 for sc in u_scs]
    keys: dict[tuple, list[int]] = {}
    for i in range(N):
        u = int(sc_of[i])
        key = (int(fd_of[i]), int(dw_of[i]), block_u[u], has_obs_u[u], field_u[u], bool(gd_of[i] >= 0))
        keys.setdefault(key, []).append(i)
    coords = [np.abs(S0[:, :2]).max(), np.abs(goal).max()] + [
        np.abs(sc.centers).max() for sc in u_scs if sc.n_obstacles
    ]
    reach_max = float((budget * rob.max_speed * rob.period).max()) + float(max(coords))
    step_len = rob.max_speed * rob.period
    clear = clear_rows = None
    if controller == "dwa":
        clear = ScenarioClearance(clearance_resolution)
        slot, fld, circles, bnds = clear.rows_for(u_scs)  # per distinct scenario, then per row
        clear_rows = (slot[sc_of], fld[sc_of], circles[:, sc_of], bnds[sc_of])
    for (fk, dk, block, has_obs, _, guided), rows in keys.items():
        ids = np.array(rows, dtype=np.intp)
        fc = u_fields[fk] if fk >= 0 else FieldConfig()
        grp = _Group(
            controller=controller, robot=rob, tracking=tc, fit=fit, band=band, R=R, margin=mg,
            rho_floor=pc.rho_floor, fc=fc, dwa=u_dwa[dk] if dk >= 0 else None, limits=lim, block=block,
            state=S0, goal=goal, budget=budget, goal_radius=g_rad, c_field=c_field, c_vo=c_vo, box=box,
            has_box=bool(hb[ids].any()), search=srch, look=look, guides=None, guide_row=None,
            run=SimpleNamespace(fc=fc, pc=pc, reading=MODEL_READING),
        )  # fmt: skip
        if guided:
            used, local = np.unique(gd_of[ids], return_inverse=True)
            grp.guides = _Guides([g_paths[k] for k in used.tolist()])
            grp.guide_row = np.zeros(N, dtype=np.intp)
            grp.guide_row[ids] = local
            grp.guide_points = [g_paths[k].points for k in used.tolist()]
        if controller == "dwa":
            grp.clearance, grp.clear_rows = clear, clear_rows
        chunk = lim.chunk
        if block:
            members, world = np.unique(sc_of[ids], return_inverse=True)
            reach_need = R + step_len if controller == "dwa" else max(fc.rho0, R + step_len)
            reaches = [
                reach_need if u_scs[u].n_obstacles > lim.index_above else None for u in members.tolist()
            ]
            grp.blocks = _Blocks([u_scs[u] for u in members.tolist()], reaches)
            grp.world = np.zeros(N, dtype=np.intp)
            grp.world[ids] = world
            chunk = lim.block_chunk(grp.blocks.width)
            extra = grp.blocks.nbytes + _BLOCK_BYTES * grp.blocks.width * min(ids.size, chunk)
            if need + extra > lim.max_bytes:
                lim.check(N, int(budget.max()), record_paths, extra)
        else:
            members = np.unique(sc_of[ids])
            n = int(max(u_scs[u].n_obstacles for u in members.tolist()))
            obs_u = _padded_circles(u_scs, members, n, 4.0 * (reach_max + fc.rho0) + 1.0)
            cols = members[:1] if members.size == 1 else sc_of  # each row its scenario's (ids' are read)
            obs = np.empty((4, n, cols.size))
            obs[:3] = obs_u[:, :, cols]
            obs[3] = obs[2] + R
            grp.obs = obs
            grp.n_obs = n if has_obs else 0
            grp.has_radius = bool(np.any(obs[2] > 0))
        for lo in range(0, ids.size, chunk):
            _run_chunk(grp, ids[lo : lo + chunk], out, record)
    min_safe = out.min_rho - R - mg
    d = out.d_band + closest_term(min_safe, band, fit.w, fit.S)
    return DriveResult(
        controller=controller,
        robot=rob,
        radius=R,
        margin=mg,
        tracking=tc,
        timed_out=out.timed_out,
        min_rho=out.min_rho,
        decision_time=out.dec_time,
        fallbacks=out.fallbacks,
        budget=budget,
        goal_radius=g_rad,
        start=S0,
        goal=goal,
        distinct_dwa=tuple(u_dwa),
        dwa_index=dw_of,
        _record=record,
        **_scored(out, np.asarray(d, dtype=np.float64), fit, lams),
        **_distinct_fields((u_scs, sc_of), (u_fields, fd_of), (g_paths, gd_of), look),
    )
