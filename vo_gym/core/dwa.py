"""The Dynamic Window Approach (Fox, Burgard and Thrun 1997) for the differential-drive robot of
:mod:`vo_gym.core.diffdrive`, with the parameters of ROS's base_local_planner (BARN's values as defaults).

One decision, for each robot (docs/model.md, "The Dynamic Window Approach"):

1. **The window.** The velocities reachable in one control period ``T = 1 / controller_frequency`` from
   the current ``(v, w)`` under ``acc_lim_x`` and ``acc_lim_theta``, intersected with ``[min_vel_x,
   max_vel_x]`` and ``[-max_vel_theta, max_vel_theta]`` (:func:`vo_gym.core.diffdrive.reachable`).
2. **The samples.** ``vx_samples`` speeds evenly spaced over the window's ``v`` range, fastest first,
   times ``1 + vtheta_samples`` turn rates: the straight sample (the rate nearest to 0 in the window)
   first, then ``vtheta_samples`` rates evenly spaced over the window's ``w`` range. With
   ``in_place_rotations``, one more row: the slowest reachable speed (0, a rotation in place, whenever
   the robot can stop in one period) with each rate raised to at least ``min_in_place_vel_theta`` in
   size (clipped back into the window; a zero rate there is standing still and is not a sample).
3. **The trajectories.** Each sample is held for ``sim_time``: an exact arc, sampled at ``K = ceil(v_max
   sim_time / sim_granularity)`` equal time steps (:attr:`DWAConfig.points`), so that consecutive points
   are at most ``sim_granularity`` apart (``v_max`` the largest speed of the limits; the disc's
   rotation in place needs no angular granularity).
4. **Admissible**: no point of the trajectory (after the start) comes closer to an obstacle than the
   robot's radius: ``clearance(point) >= robot_radius`` everywhere.
5. **The cost** of an admissible trajectory, lowest best (base_local_planner's, with ``meter_scoring``)::

       pdist_scale * (distance of its end from the global path, m)
     + gdist_scale * (distance of its end from the local goal, m)
     + occdist_scale * (the costmap's inflation cost of its closest approach, 0..252)
     - speed_scale * v / max_vel_x

   The local goal is the path point ``local_goal_distance`` along the path beyond the robot's nearest
   point on it (the final goal without a path; the path term is then 0), or the caller's
   (``local_goal=``: a lookahead point the caller carries along the path with the robot's progress). The
   inflation cost of a clearance ``c`` is ``252 exp(-cost_scaling_factor (c - robot_radius))`` for
   ``c <= inflation_radius``, else 0 (:func:`inflation_cost`).
6. **The choice**: the admissible moving sample of lowest cost (ties go to the earlier sample: the
   faster speed, then the straight rate, then the smaller rate). A rotation in place replaces it when
   the rotation costs no more (its end is the start, so it costs what staying costs) or when no moving
   sample is admissible; of the admissible rotations, the one whose forward point (``heading_lookahead``
   ahead of its end, along its final heading) ends nearest the local goal (ties: the earlier), as
   base_local_planner chooses among rotations.
7. **No admissible sample** (the fallback): with ``escape_vel < 0``, back up straight at ``escape_vel``
   (as near to it as the window allows) if that trajectory is admissible (base_local_planner's escape);
   otherwise, or with ``escape_vel = 0`` (the default: the robot of :class:`DiffDriveConfig` does not
   reverse), stop: the reachable ``(v, w)`` nearest to ``(0, 0)``.

:func:`dwa_command` is the kernel, vectorised over robots x samples x trajectory points (robots in
chunks of bounded memory); :func:`dwa_reference` the same decision for one robot in plain Python loops,
the specification the kernel is tested against.

``clearance`` is the caller's: a function ``clearance(x, y)`` that returns, for arrays of positions of
any shape, the distance (metres) from each position to the nearest obstacle's surface (negative inside
one). A distance field with bilinear lookup or the exact distance to circles both fit. With
``indexed=True`` it is called as ``clearance(x, y, rows)`` where ``rows`` (integers, one per slice along
the first axis of ``x``) says which robot of the call each slice belongs to, for robots in different
worlds.

Units: metres, seconds, radians. Only NumPy is imported.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vo_gym.core import global_path
from vo_gym.core.config import _Config, check_real
from vo_gym.core.diffdrive import THETA, DiffDriveConfig, V, W, X, Y, arc_pose, check_state, reachable
from vo_gym.core.geometry import segment_distance_sq

__all__ = [
    "DWAConfig",
    "MAX_SAMPLES",
    "MAX_TRAJECTORY_WORK",
    "INFLATION_MAX_COST",
    "dynamic_window",
    "inflation_cost",
    "dwa_command",
    "dwa_reference",
]

#: The most speeds or turn rates a :class:`DWAConfig` may sample.
MAX_SAMPLES: int = 1000
#: The most trajectory points (samples times points per trajectory) one robot's decision may cost.
MAX_TRAJECTORY_WORK: int = 10_000_000
#: The largest inflation cost of an admissible point (costmap_2d's cost just outside the inscribed radius).
INFLATION_MAX_COST: float = 252.0
#: The elements of one chunk's arrays (robots are processed in chunks of about this many points).
_CHUNK_POINTS = 1 << 17


def _check_bool(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


@dataclass(frozen=True)
class DWAConfig(_Config):
    """The parameters of the Dynamic Window Approach; the defaults are BARN's base_local_planner.

    Names follow ROS's base_local_planner where it has the parameter. Robot and window:

    Attributes:
        max_vel_x: the largest speed sampled, m/s (> 0); BARN 0.5.
        min_vel_x: the smallest speed sampled, m/s, in ``[-max_vel_x, max_vel_x]``; BARN 0.1.
        max_vel_theta: the largest turn rate sampled in either direction, rad/s (> 0); BARN 1.57.
        min_in_place_vel_theta: the smallest turn rate of a rotation in place, rad/s (>= 0,
            <= max_vel_theta); BARN 0.314.
        in_place_rotations: whether rotations in place are sampled (base_local_planner samples them for
            a non-holonomic robot).
        escape_vel: the speed of the fallback's backing up, m/s (<= 0; 0: no backing up, the robot
            stops). BARN sets -0.5; the default robot of :class:`DiffDriveConfig` does not reverse.
        acc_lim_x: the linear acceleration limit, m/s^2 (> 0); BARN 10.
        acc_lim_theta: the angular acceleration limit, rad/s^2 (> 0); BARN 20.
        controller_frequency: decisions per second, Hz (> 0); the window spans ``1 / controller_frequency``;
            BARN 20.

    Forward simulation:

    Attributes:
        sim_time: how long each sample is held, s (> 0); BARN 2.
        sim_granularity: the largest distance between consecutive points of a trajectory, m (> 0);
            BARN 0.02 (base_local_planner's default 0.025).
        vx_samples: speeds sampled (1..1000); BARN 6.
        vtheta_samples: turn rates sampled besides the straight one (1..1000); BARN 20.

    Scoring:

    Attributes:
        pdist_scale: weight of the end point's distance from the path, per metre (>= 0); BARN 0.75.
        gdist_scale: weight of the end point's distance from the local goal, per metre (>= 0); BARN 1.
        occdist_scale: weight of the inflation cost (0..252) of the closest approach (>= 0); BARN 0.1.
        heading_lookahead: how far ahead of a rotation's end pose its forward point lies, m (>= 0), to
            choose among rotations in place; BARN 0.325.
        speed_scale: weight of the speed ``v / max_vel_x`` as a reward (>= 0); 0, as in ROS, where the
            goal distance alone rewards progress (Fox et al.'s velocity term otherwise).
        local_goal_distance: how far along the path beyond the robot's nearest point the local goal
            lies, m (> 0). ROS takes the last path point inside its local costmap (BARN's is 10 m wide)
            and measures the goal distance through the costmap's free cells; the goal distance here is
            a straight line, which a far local goal on a winding path would pull off the path, so the
            default 1 m is the trajectories' reach at full speed (``max_vel_x * sim_time``).
        robot_radius: the robot as a disc, m (> 0); 0.215, half the Jackal's 0.43 m width.
        inflation_radius: the clearance beyond which a point costs nothing, m (>= 0); BARN 0.30.
        cost_scaling_factor: the decay of the inflation cost, 1/m (>= 0); costmap_2d's default 10.
    """

    max_vel_x: float = 0.5
    min_vel_x: float = 0.1
    max_vel_theta: float = 1.57
    min_in_place_vel_theta: float = 0.314
    in_place_rotations: bool = True
    escape_vel: float = 0.0
    acc_lim_x: float = 10.0
    acc_lim_theta: float = 20.0
    controller_frequency: float = 20.0
    sim_time: float = 2.0
    sim_granularity: float = 0.02
    vx_samples: int = 6
    vtheta_samples: int = 20
    pdist_scale: float = 0.75
    gdist_scale: float = 1.0
    occdist_scale: float = 0.1
    heading_lookahead: float = 0.325
    speed_scale: float = 0.0
    local_goal_distance: float = 1.0
    robot_radius: float = 0.215
    inflation_radius: float = 0.30
    cost_scaling_factor: float = 10.0

    def __post_init__(self) -> None:
        positive = (
            "max_vel_x",
            "max_vel_theta",
            "acc_lim_x",
            "acc_lim_theta",
            "controller_frequency",
            "sim_time",
            "sim_granularity",
            "local_goal_distance",
            "robot_radius",
        )
        nonnegative = (
            "min_in_place_vel_theta",
            "pdist_scale",
            "gdist_scale",
            "occdist_scale",
            "heading_lookahead",
            "speed_scale",
            "inflation_radius",
            "cost_scaling_factor",
        )
        for name in positive:
            object.__setattr__(self, name, check_real(name, getattr(self, name), positive=True))
        for name in nonnegative:
            object.__setattr__(self, name, check_real(name, getattr(self, name), nonnegative=True))
        for name in ("vx_samples", "vtheta_samples"):
            n = int(check_real(name, getattr(self, name), positive=True, integer=True))
            if n > MAX_SAMPLES:
                raise ValueError(
                    f"{name} must be at most {MAX_SAMPLES} (vo_gym.core.dwa.MAX_SAMPLES), got {n}"
                )
            object.__setattr__(self, name, n)
        object.__setattr__(
            self, "in_place_rotations", _check_bool("in_place_rotations", self.in_place_rotations)
        )
        lo = check_real("min_vel_x", self.min_vel_x)
        if not -self.max_vel_x <= lo <= self.max_vel_x:
            raise ValueError(
                f"min_vel_x must lie in [-max_vel_x, max_vel_x] = [{-self.max_vel_x:g}, {self.max_vel_x:g}] "
                f"m/s, got {self.min_vel_x!r}"
            )
        object.__setattr__(self, "min_vel_x", lo)
        if self.min_in_place_vel_theta > self.max_vel_theta:
            raise ValueError(
                f"min_in_place_vel_theta must be at most max_vel_theta ({self.max_vel_theta:g} rad/s), "
                f"got {self.min_in_place_vel_theta!r}"
            )
        esc = check_real("escape_vel", self.escape_vel)
        if esc > 0:
            raise ValueError(
                f"escape_vel must be <= 0 (backing up; 0: stop instead), got {self.escape_vel!r}"
            )
        object.__setattr__(self, "escape_vel", esc)
        work = self.samples_per_robot * self.points
        if work > MAX_TRAJECTORY_WORK:
            raise ValueError(
                f"sim_time / sim_granularity ({self.sim_time:g} / {self.sim_granularity:g}) with "
                f"{self.vx_samples} x {self.vtheta_samples} samples asks {work:,} trajectory points per "
                f"decision; expected at most {MAX_TRAJECTORY_WORK:,} (vo_gym.core.dwa.MAX_TRAJECTORY_WORK)"
            )

    @property
    def period(self) -> float:
        """The control period ``1 / controller_frequency``, s: the span of the dynamic window."""
        return 1.0 / self.controller_frequency

    @property
    def points(self) -> int:
        """``K``, the points of each trajectory after its start (equal time steps of ``sim_time / K``)."""
        vmax = max(self.max_vel_x, abs(self.min_vel_x), abs(self.escape_vel))
        return max(1, math.ceil(vmax * self.sim_time / self.sim_granularity - 1e-9))

    @property
    def samples_per_robot(self) -> int:
        """The samples of one decision: ``(vx_samples + in_place_rotations) x (1 + vtheta_samples)``."""
        return (self.vx_samples + int(self.in_place_rotations)) * (1 + self.vtheta_samples)

    @classmethod
    def for_robot(cls, robot: DiffDriveConfig, **changes: Any) -> DWAConfig:
        """A configuration whose limits are ``robot``'s (speed, turn rate, accelerations, period), so that
        :func:`vo_gym.core.diffdrive.step` executes exactly the chosen ``(v, w)``; ``min_vel_x`` is the
        default 0.1 m/s raised to the robot's ``min_speed`` if that is larger; ``changes`` override."""
        base = {
            "max_vel_x": robot.max_speed,
            "min_vel_x": min(max(cls.min_vel_x, robot.min_speed), robot.max_speed),
            "max_vel_theta": robot.max_turn_rate,
            "min_in_place_vel_theta": min(cls.min_in_place_vel_theta, robot.max_turn_rate),
            "acc_lim_x": robot.accel,
            "acc_lim_theta": robot.turn_accel,
            "controller_frequency": 1.0 / robot.period,
        }
        base.update(changes)
        return cls(**base)


def dynamic_window(state: Any, cfg: DWAConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The dynamic window of each robot: ``(v_lo, v_hi, w_lo, w_hi)``, each of the state's batch shape."""
    s = check_state(state)
    v_lo, v_hi = reachable(s[..., V], cfg.min_vel_x, cfg.max_vel_x, cfg.acc_lim_x, cfg.period)
    w_lo, w_hi = reachable(s[..., W], -cfg.max_vel_theta, cfg.max_vel_theta, cfg.acc_lim_theta, cfg.period)
    return v_lo, v_hi, w_lo, w_hi


def inflation_cost(c: Any, cfg: DWAConfig) -> np.ndarray:
    """The inflation cost of clearances ``c`` (metres): ``252 exp(-cost_scaling_factor (c - robot_radius))``
    for ``c <= inflation_radius``, else 0 (costmap_2d's inflation, with the robot's radius as its
    inscribed radius; below that radius a point is a collision, which this function does not judge)."""
    c = np.asarray(c, dtype=np.float64)
    cost = INFLATION_MAX_COST * np.exp(-cfg.cost_scaling_factor * (c - cfg.robot_radius))
    return np.where(c <= cfg.inflation_radius, cost, 0.0)


# ---------------------------------------------------------------------------------------------------
# arguments
# ---------------------------------------------------------------------------------------------------


def _goals(goal: Any, n: int, name: str = "goal") -> np.ndarray:
    try:
        g = np.asarray(goal, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a point [x, y] or an (N, 2) array, got {goal!r}") from exc
    if g.shape == (2,):
        g = g[None, :]
    elif g.shape != (n, 2):
        raise ValueError(f"{name} must have shape (2,) or ({n}, 2) for {n} robots, got shape {g.shape}")
    if not np.isfinite(g).all():
        raise ValueError(f"{name} must be finite, got {g.tolist()!r}")
    return g


def _one_path(p: Any, name: str) -> np.ndarray:
    try:
        arr = np.asarray(p, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an (M, 2) array of points, got {p!r}") from exc
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 1:
        raise ValueError(f"{name} must be an (M, 2) array of points, M >= 1, got shape {arr.shape}")
    cap = global_path.MAX_PATH_POINTS  # read at the call, so that raising it takes effect
    if arr.shape[0] > cap:
        raise ValueError(
            f"{name} must hold at most {cap:,} points (vo_gym.core.global_path.MAX_PATH_POINTS), got "
            f"{arr.shape[0]:,}"
        )
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got a value {arr[~np.isfinite(arr)][0]!r}")
    return arr


def _paths(path: Any, goals: np.ndarray, n: int) -> np.ndarray | None:
    """The polylines, shape ``(1 or n, M, 2)``: each path with its goal appended (so that every path ends
    at the goal; a repeated point adds nothing), shorter ones padded with their last point."""
    if path is None:
        return None
    try:
        arr = np.asarray(path, dtype=np.float64)
    except (TypeError, ValueError):  # ragged: one path per robot
        arr = None
    if arr is not None and arr.ndim == 2:
        paths = [_one_path(arr, "path")]
    elif (arr is not None and arr.ndim == 3) or (
        arr is None and isinstance(path, Sequence) and not isinstance(path, (str, bytes))
    ):
        if len(path) != n:
            raise ValueError(f"path must hold one (M, 2) array per robot ({n}), got {len(path)}")
        paths = [_one_path(p, f"path[{i}]") for i, p in enumerate(path)]
    else:
        raise ValueError(
            f"path must be None, an (M, 2) array shared by the robots, or a sequence of {n} such arrays, "
            f"got {path!r}"
        )
    m = max(len(p) for p in paths) + 1
    rows = max(len(paths), len(goals))
    out = np.empty((rows, m, 2))
    for i in range(rows):
        p = paths[i if len(paths) > 1 else 0]
        out[i, : len(p)] = p
        out[i, len(p) :] = goals[i if len(goals) > 1 else 0]
    return out


def _local_goals(px: np.ndarray, py: np.ndarray, poly: np.ndarray, lookahead: float) -> np.ndarray:
    """The point ``lookahead`` along each polyline beyond the robot's nearest point on it, ``(n, 2)``."""
    a = poly[:, :-1]
    d = poly[:, 1:] - a
    ll = d[..., 0] ** 2 + d[..., 1] ** 2  # (p, M-1)
    seg = np.sqrt(ll)
    cum = np.concatenate([np.zeros((len(poly), 1)), np.cumsum(seg, axis=1)], axis=1)  # (p, M)
    ex = px[:, None] - a[..., 0]
    ey = py[:, None] - a[..., 1]
    safe = np.where(ll > 0, ll, 1.0)
    t = np.where(ll > 0, np.clip((ex * d[..., 0] + ey * d[..., 1]) / safe, 0.0, 1.0), 0.0)
    qx = ex - t * d[..., 0]
    qy = ey - t * d[..., 1]
    near = np.argmin(qx * qx + qy * qy, axis=1)  # the first nearest segment
    rows = np.arange(len(px))
    prow = rows if len(poly) > 1 else np.zeros_like(rows)
    target = cum[prow, near] + t[rows, near] * seg[prow, near] + lookahead
    j = np.clip((cum[prow] <= target[:, None]).sum(axis=1) - 1, 0, poly.shape[1] - 2)
    segj = seg[prow, j]
    u = np.where(segj > 0, np.clip((target - cum[prow, j]) / np.where(segj > 0, segj, 1.0), 0.0, 1.0), 0.0)
    return a[prow, j] + u[:, None] * d[prow, j]


def _path_window(
    px: np.ndarray, py: np.ndarray, reach: np.ndarray, poly: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The segments of each robot's polyline that can be nearest to a point within ``reach`` of the
    robot: segment indices ``(n, M - 1)``, those first (in path order), and their count per robot.

    A point ``p`` within ``reach`` of the robot lies within ``d0 + reach`` of the path (``d0`` the
    robot's distance to it), so its nearest segment lies within ``d0 + 2 reach`` of the robot; segments
    farther away are left out, which leaves every distance unchanged.
    """
    a = poly[:, :-1]
    b = poly[:, 1:]
    d = np.sqrt(segment_distance_sq(a[..., 0], a[..., 1], b[..., 0], b[..., 1], px[:, None], py[:, None]))
    keep = d <= (d.min(axis=1) + 2.0 * reach + 1e-9)[:, None]
    return np.argsort(~keep, axis=1, kind="stable"), keep.sum(axis=1)


def _polyline_distance(ex: np.ndarray, ey: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``(m, ...)`` to the segments ``a b`` of shape ``(m, W, 2)``, row by row."""
    shape = (len(a),) + (1,) * (ex.ndim - 1) + (a.shape[1],)
    d2 = segment_distance_sq(
        a[..., 0].reshape(shape),
        a[..., 1].reshape(shape),
        b[..., 0].reshape(shape),
        b[..., 1].reshape(shape),
        ex[..., None],
        ey[..., None],
    )
    return np.sqrt(d2.min(axis=-1))


def _call_clearance(
    clearance: Callable, x: np.ndarray, y: np.ndarray, rows: np.ndarray, indexed: bool
) -> np.ndarray:
    c = clearance(x, y, rows) if indexed else clearance(x, y)
    c = np.asarray(c, dtype=np.float64)
    if c.shape != x.shape:
        raise ValueError(
            f"clearance(x, y) must return an array of the shape of x {x.shape}, got shape {c.shape}"
        )
    return c


def _check_common(state: Any, cfg: DWAConfig, clearance: Any) -> np.ndarray:
    if not isinstance(cfg, DWAConfig):
        raise ValueError(f"cfg must be a DWAConfig, got {type(cfg).__name__}")
    if not callable(clearance):
        raise ValueError(f"clearance must be a function clearance(x, y) -> distances, got {clearance!r}")
    return check_state(state)


# ---------------------------------------------------------------------------------------------------
# the kernel
# ---------------------------------------------------------------------------------------------------


def _robot_chunks(n: int, per_robot: int) -> list[slice]:
    """Slices of ``range(n)`` of about ``_CHUNK_POINTS / per_robot`` robots each (bounded memory)."""
    step = max(1, _CHUNK_POINTS // max(1, per_robot))
    return [slice(lo, min(n, lo + step)) for lo in range(0, n, step)]


def _fractions(n: int, single: float) -> np.ndarray:
    return np.array([single]) if n == 1 else np.arange(n) / (n - 1)


def dwa_command(
    state: Any,
    cfg: DWAConfig,
    goal: Any,
    path: Any,
    clearance: Callable[..., Any],
    *,
    indexed: bool = False,
    local_goal: Any = None,
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """DWA's velocity command for each robot (the module's docstring gives the method step by step).

    Args:
        state: ``(N, 5)`` or ``(5,)`` (:func:`vo_gym.core.diffdrive.make_state`).
        cfg: the parameters.
        goal: the final goal, ``(2,)`` for all robots or ``(N, 2)``.
        path: the global path: ``None`` (head for the goal), an ``(M, 2)`` array of points shared by the
            robots, or a sequence of N such arrays (lengths may differ). The goal is appended to each.
        clearance: ``clearance(x, y)``: distances to the nearest obstacle surface at positions of any
            shape (``clearance(x, y, rows)`` with ``indexed=True``; see the module's docstring).
        local_goal: ``None`` (the local goal from the path, step 5), or each robot's local goal, ``(2,)``
            or ``(N, 2)``, given by the caller (a lookahead point carried along the path with the robot's
            progress, :func:`vo_gym.core.global_path.lookahead`); the path still gives the path term.

    Returns:
        ``(v, w, info)``: the command (arrays of the state's batch shape) and ``info``, a dict of arrays
        with the robot first: ``cost`` (the chosen sample's cost; inf in a fallback), ``admissible``
        (how many samples were), ``fallback`` (no admissible sample), ``escape`` (the fallback backs
        up), ``min_clearance`` (along the chosen trajectory, or at the robot for a stop) and
        ``local_goal`` (``(N, 2)``).
    """
    s = _check_common(state, cfg, clearance)
    indexed = _check_bool("indexed", indexed)
    batch = s.shape[:-1]
    S = s.reshape(-1, 5)
    n = len(S)
    goals = _goals(goal, n)
    poly = _paths(path, goals, n)
    px, py = S[:, X], S[:, Y]
    if local_goal is not None:
        local = np.broadcast_to(_goals(local_goal, n, "local_goal"), (n, 2)).copy()
    elif poly is None:
        local = np.broadcast_to(goals, (n, 2)).copy()
    else:
        local = np.empty((n, 2))
        for sl in _robot_chunks(n, poly.shape[1]):
            local[sl] = _local_goals(
                px[sl], py[sl], poly[sl] if len(poly) > 1 else poly, cfg.local_goal_distance
            )

    # the window and the samples of every robot: speeds (n, rows) and rates (n, rows, C), in tie-break order
    R = cfg.vx_samples
    C = 1 + cfg.vtheta_samples
    rows_all = R + int(cfg.in_place_rotations)
    reach_v = cfg.acc_lim_x * cfg.period
    v0, w0 = S[:, V], S[:, W]
    v_lo, v_hi = reachable(v0, cfg.min_vel_x, cfg.max_vel_x, cfg.acc_lim_x, cfg.period)
    w_lo, w_hi = reachable(w0, -cfg.max_vel_theta, cfg.max_vel_theta, cfg.acc_lim_theta, cfg.period)
    vs = np.empty((n, rows_all))
    vs[:, :R] = v_hi[:, None] - (v_hi - v_lo)[:, None] * _fractions(R, 0.0)
    ws = np.empty((n, rows_all, C))
    ws[:, 0, 0] = np.clip(0.0, w_lo, w_hi)
    ws[:, 0, 1:] = w_lo[:, None] + (w_hi - w_lo)[:, None] * _fractions(cfg.vtheta_samples, 0.5)
    ws[:, 1:R] = ws[:, :1]
    usable = np.ones((n, rows_all, C), dtype=bool)
    if cfg.in_place_rotations:
        vs[:, R] = np.clip(0.0, v0 - reach_v, v0 + reach_v)
        wf = ws[:, 0]
        ws[:, R] = np.clip(
            np.sign(wf) * np.maximum(np.abs(wf), cfg.min_in_place_vel_theta), w_lo[:, None], w_hi[:, None]
        )
        usable[:, R] = ws[:, R] != 0.0  # standing still is not a rotation in place

    K = cfg.points
    t = np.arange(1, K + 1) * (cfg.sim_time / K)
    t_end = float(t[-1])
    if poly is not None and cfg.pdist_scale and n:
        window = np.empty((n, poly.shape[1] - 1), dtype=np.intp)
        counts = np.empty(n, dtype=np.intp)
        reach = np.abs(vs).max(axis=1) * t_end
        for sl in _robot_chunks(n, poly.shape[1]):
            window[sl], counts[sl] = _path_window(
                px[sl], py[sl], reach[sl], poly[sl] if len(poly) > 1 else poly
            )
        seg_a, seg_b = poly[:, :-1], poly[:, 1:]
        prow = np.arange(n) if len(poly) > 1 else np.zeros(n, dtype=np.intp)
        width = int(counts.max())
    else:
        window = None
        width = 0
    chunk = max(1, _CHUNK_POINTS // (rows_all * C * max(K, width)))

    v_out = np.empty(n)
    w_out = np.empty(n)
    cost_out = np.empty(n)
    adm_out = np.empty(n, dtype=np.int64)
    cmin_out = np.empty(n)
    for lo in range(0, n, chunk):
        sl = slice(lo, min(n, lo + chunk))
        idx = np.arange(sl.start, sl.stop)
        m = len(idx)
        x0, y0, th0 = S[sl, X], S[sl, Y], S[sl, THETA]
        vc, wc = vs[sl], ws[sl]
        # the arcs with the speed factored out: x_k = x0 + v (t_k sinc(w t_k / 2) cos(theta + w t_k / 2))
        half = wc[:, 0, :, None] * (0.5 * t)  # (m, C, K)
        chord = t * np.sinc(half / np.pi)  # numpy's sinc is sin(pi u) / (pi u)
        half += th0[:, None, None]
        XX = np.multiply(vc[:, :R, None, None], (chord * np.cos(half))[:, None])  # (m, R, C, K)
        XX += x0[:, None, None, None]
        YY = np.multiply(vc[:, :R, None, None], (chord * np.sin(half))[:, None])
        YY += y0[:, None, None, None]
        cmin = np.empty((m, rows_all, C))
        cmin[:, :R] = _call_clearance(clearance, XX, YY, idx, indexed).min(axis=-1)
        ex = np.empty((m, rows_all, C))
        ey = np.empty((m, rows_all, C))
        ex[:, :R] = XX[..., -1]
        ey[:, :R] = YY[..., -1]
        if cfg.in_place_rotations:
            # a rotation in place stays at the start (its clearance is the start's); a robot too fast to
            # stop in one period moves along its arc
            v_ip = vc[:, R]
            wi = wc[:, R]
            he = wi * (0.5 * t_end)
            ce = t_end * np.sinc(he / np.pi)
            he += th0[:, None]
            ex[:, R] = x0[:, None] + v_ip[:, None] * (ce * np.cos(he))
            ey[:, R] = y0[:, None] + v_ip[:, None] * (ce * np.sin(he))
            cmin[:, R] = _call_clearance(clearance, x0, y0, idx, indexed)[:, None]
            moving = np.flatnonzero(v_ip != 0.0)
            if moving.size:
                hm = wi[moving, :, None] * (0.5 * t)
                cm = t * np.sinc(hm / np.pi)
                hm += th0[moving, None, None]
                xm = x0[moving, None, None] + v_ip[moving, None, None] * (cm * np.cos(hm))
                ym = y0[moving, None, None] + v_ip[moving, None, None] * (cm * np.sin(hm))
                cmin[moving, R] = _call_clearance(clearance, xm, ym, idx[moving], indexed).min(axis=-1)
        if np.isnan(cmin).any():
            raise ValueError(
                "clearance returned NaN at a trajectory point; expected a distance at every position"
            )
        ok = usable[sl] & (cmin >= cfg.robot_radius)
        # the cost: the end point's distances from the local goal and the path, the closest approach
        cost = cfg.gdist_scale * np.hypot(ex - local[sl, 0, None, None], ey - local[sl, 1, None, None])
        if window is not None:
            rows_p = prow[sl, None]
            cols_p = window[sl, : int(counts[sl].max())]  # the chunk's segments that can be nearest
            cost += cfg.pdist_scale * _polyline_distance(ex, ey, seg_a[rows_p, cols_p], seg_b[rows_p, cols_p])
        if cfg.occdist_scale:
            cost += cfg.occdist_scale * inflation_cost(cmin, cfg)
        if cfg.speed_scale:
            cost -= cfg.speed_scale * (vc / cfg.max_vel_x)[:, :, None]
        cost = np.where(ok, cost, np.inf)
        r = np.arange(m)
        forward = cost[:, :R].reshape(m, -1)
        best = np.argmin(forward, axis=1)  # the first of the lowest cost
        if cfg.in_place_rotations:
            # a rotation replaces the best forward sample when it costs no more (or none is admissible);
            # among the rotations, the one whose forward point ends nearest the local goal
            heading = th0[:, None] + wc[:, R] * t_end
            look = np.hypot(
                ex[:, R] + cfg.heading_lookahead * np.cos(heading) - local[sl, 0, None],
                ey[:, R] + cfg.heading_lookahead * np.sin(heading) - local[sl, 1, None],
            )
            look = np.where(ok[:, R], look, np.inf)
            turn = np.argmin(look, axis=1)
            rotate = ok[:, R].any(axis=1) & (cost[r, R, turn] <= forward[r, best])
            best = np.where(rotate, R * C + turn, best)
        flat = cost.reshape(m, -1)
        v_out[sl] = vc[r, best // C]
        w_out[sl] = wc.reshape(m, -1)[r, best]
        cost_out[sl] = flat[r, best]
        adm_out[sl] = ok.reshape(m, -1).sum(axis=1)
        cmin_out[sl] = cmin.reshape(m, -1)[r, best]

    fallback = adm_out == 0
    escape = np.zeros(n, dtype=bool)
    if fallback.any():
        f = np.flatnonzero(fallback)
        x0, y0, th0, vf = S[f, X], S[f, Y], S[f, THETA], v0[f]
        w_stop = np.clip(0.0, w_lo[f], w_hi[f])
        v_stop = np.clip(0.0, vf - reach_v, vf + reach_v)
        c_here = _call_clearance(clearance, x0, y0, f, indexed)
        v_f, w_f, c_f = v_stop, w_stop, c_here
        if cfg.escape_vel < 0:
            v_e = np.clip(cfg.escape_vel, vf - reach_v, vf + reach_v)
            ex_, ey_, _ = arc_pose(x0[:, None], y0[:, None], th0[:, None], v_e[:, None], w_stop[:, None], t)
            c_e = _call_clearance(clearance, ex_, ey_, f, indexed).min(axis=1)
            if np.isnan(c_e).any():
                raise ValueError(
                    "clearance returned NaN at a trajectory point; expected a distance at every position"
                )
            esc = c_e >= cfg.robot_radius
            escape[f] = esc
            v_f = np.where(esc, v_e, v_stop)
            c_f = np.where(esc, c_e, c_here)
        v_out[f] = v_f
        w_out[f] = w_f
        cmin_out[f] = c_f
    info = {
        "cost": cost_out,
        "admissible": adm_out,
        "fallback": fallback,
        "escape": escape,
        "min_clearance": cmin_out,
        "local_goal": local,
    }
    return v_out.reshape(batch), w_out.reshape(batch), info


# ---------------------------------------------------------------------------------------------------
# the reference: one robot, plain Python
# ---------------------------------------------------------------------------------------------------


def dwa_reference(
    state: Any,
    cfg: DWAConfig,
    goal: Any,
    path: Any,
    clearance: Callable[..., Any],
    *,
    local_goal: Any = None,
) -> tuple[float, float, dict[str, Any]]:
    """:func:`dwa_command` for one robot (``state`` of shape ``(5,)``), written as loops over the samples
    and the trajectory points; ``clearance`` is called on one point at a time. Slow; the specification."""
    s = _check_common(state, cfg, clearance)
    if s.shape != (5,):
        raise ValueError(f"state must have shape (5,) (one robot), got shape {s.shape}")
    x, y, th, v, w = (float(a) for a in s)
    gx, gy = (float(a) for a in _goals(goal, 1)[0])

    def clear(px: float, py: float) -> float:
        c = float(np.asarray(clearance(np.float64(px), np.float64(py)), dtype=np.float64))
        if math.isnan(c):
            raise ValueError(
                "clearance returned NaN at a trajectory point; expected a distance at every position"
            )
        return c

    # the local goal: walk along the path (the goal appended) from the robot's nearest point
    if path is None:
        poly = None
        lgx, lgy = gx, gy
    else:
        poly = [tuple(map(float, p)) for p in _one_path(path, "path")] + [(gx, gy)]
        best_d, best_s = math.inf, 0.0
        walked = 0.0
        for (ax, ay), (bx, by) in zip(poly[:-1], poly[1:]):
            dx, dy = bx - ax, by - ay
            seg = math.hypot(dx, dy)
            u = 0.0 if seg == 0 else min(1.0, max(0.0, ((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy)))
            dist = (x - ax - u * dx) ** 2 + (y - ay - u * dy) ** 2
            if dist < best_d:
                best_d, best_s = dist, walked + u * seg
            walked += seg
        target = best_s + cfg.local_goal_distance
        lgx, lgy = poly[-1]
        walked = 0.0
        for (ax, ay), (bx, by) in zip(poly[:-1], poly[1:]):
            seg = math.hypot(bx - ax, by - ay)
            if seg > 0 and walked + seg > target:
                u = (target - walked) / seg
                lgx, lgy = ax + u * (bx - ax), ay + u * (by - ay)
                break
            walked += seg
    if local_goal is not None:
        lgx, lgy = (float(a) for a in _goals(local_goal, 1, "local_goal")[0])

    def path_distance(px: float, py: float) -> float:
        best = math.inf
        for (ax, ay), (bx, by) in zip(poly[:-1], poly[1:]):
            dx, dy = bx - ax, by - ay
            ll = dx * dx + dy * dy
            u = 0.0 if ll == 0 else min(1.0, max(0.0, ((px - ax) * dx + (py - ay) * dy) / ll))
            best = min(best, math.hypot(px - ax - u * dx, py - ay - u * dy))
        return best

    # the window and the samples, in the order of the tie-break
    T = cfg.period
    reach_v = cfg.acc_lim_x * T
    v_lo, v_hi = (float(a) for a in reachable(v, cfg.min_vel_x, cfg.max_vel_x, cfg.acc_lim_x, T))
    w_lo, w_hi = (float(a) for a in reachable(w, -cfg.max_vel_theta, cfg.max_vel_theta, cfg.acc_lim_theta, T))
    nv, nw = cfg.vx_samples, cfg.vtheta_samples
    speeds = [v_hi] if nv == 1 else [v_hi - (v_hi - v_lo) * (i / (nv - 1)) for i in range(nv)]
    straight = min(max(0.0, w_lo), w_hi)
    rates = [straight] + (
        [w_lo + (w_hi - w_lo) * 0.5]
        if nw == 1
        else [w_lo + (w_hi - w_lo) * (j / (nw - 1)) for j in range(nw)]
    )
    samples = [(sv, sw) for sv in speeds for sw in rates]
    if cfg.in_place_rotations:
        v_ip = min(max(0.0, v - reach_v), v + reach_v)
        for sw in rates:
            r = 0.0 if sw == 0 else math.copysign(max(abs(sw), cfg.min_in_place_vel_theta), sw)
            samples.append((v_ip, min(max(r, w_lo), w_hi)))

    K = cfg.points
    dt = cfg.sim_time / K
    best = None  # the best forward sample: (cost, v, w, closest approach)
    turn = None  # the best rotation in place: (forward point's goal distance, cost, v, w, closest approach)
    admissible = 0
    for i, (sv, sw) in enumerate(samples):
        rotation = i >= nv * len(rates)
        if rotation and sw == 0.0:
            continue  # standing still is not a rotation in place
        cmin = math.inf
        for k in range(1, K + 1):
            px, py, _ = (float(a) for a in arc_pose(x, y, th, sv, sw, k * dt))
            cmin = min(cmin, clear(px, py))
        if cmin < cfg.robot_radius:
            continue
        admissible += 1
        cost = cfg.gdist_scale * math.hypot(px - lgx, py - lgy)
        if poly is not None:
            cost += cfg.pdist_scale * path_distance(px, py)
        if cmin <= cfg.inflation_radius:
            cost += (
                cfg.occdist_scale
                * INFLATION_MAX_COST
                * math.exp(-cfg.cost_scaling_factor * (cmin - cfg.robot_radius))
            )
        cost -= cfg.speed_scale * sv / cfg.max_vel_x
        if not rotation:
            if best is None or cost < best[0]:
                best = (cost, sv, sw, cmin)
            continue
        heading = th + sw * (K * dt)
        look = math.hypot(
            px + cfg.heading_lookahead * math.cos(heading) - lgx,
            py + cfg.heading_lookahead * math.sin(heading) - lgy,
        )
        if turn is None or look < turn[0]:
            turn = (look, cost, sv, sw, cmin)
    if turn is not None and (best is None or turn[1] <= best[0]):
        best = turn[1:]

    info: dict[str, Any] = {
        "admissible": admissible,
        "local_goal": (lgx, lgy),
        "fallback": best is None,
        "escape": False,
    }
    if best is not None:
        cost, sv, sw, cmin = best
        info.update(cost=cost, min_clearance=cmin)
        return sv, sw, info
    # the fallback: back up straight if allowed and admissible, else stop
    sw = min(max(0.0, w_lo), w_hi)
    sv = min(max(0.0, v - reach_v), v + reach_v)
    cmin = clear(x, y)
    if cfg.escape_vel < 0:
        ve = min(max(cfg.escape_vel, v - reach_v), v + reach_v)
        ce = math.inf
        for k in range(1, K + 1):
            px, py, _ = (float(a) for a in arc_pose(x, y, th, ve, sw, k * dt))
            ce = min(ce, clear(px, py))
        if ce >= cfg.robot_radius:
            sv, cmin = ve, ce
            info["escape"] = True
    info.update(cost=math.inf, min_clearance=cmin)
    return sv, sw, info
