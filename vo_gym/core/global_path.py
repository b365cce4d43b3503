"""A global path on a grid, and the distance field it is planned on.

A local planner (the APF with its virtual obstacle) is normally run along a global path: its goal is a
point some way ahead on the path rather than the final goal. This module makes that path:

1. :func:`distance_field` rasterises a scenario's obstacles onto a grid of a stated resolution (default
   :data:`DEFAULT_RESOLUTION`, 0.05 m): a cell is an obstacle when its centre lies in a circle, or
   holds a circle's centre (so that points and circles thinner than a cell are kept); for a scenario
   made from a map (``Scenario.occupancy``), when its centre lies in an obstacle cell of the map or
   off the map. It then takes the Euclidean distance transform of the free space
   (``scipy.ndimage.distance_transform_edt``): the clearance of a free cell is the distance from its
   centre to the nearest obstacle cell's centre minus half a cell, about the distance to the nearest
   obstacle surface (within a cell of it); obstacle cells have 0. :meth:`DistanceField.clearance_at`
   looks it up between cell centres (bilinear). The arena's ``bounds`` are not obstacles here.
2. :func:`plan_global_path` blocks every cell whose clearance is below the robot's radius plus a
   margin (the inflated obstacles), finds the shortest 8-connected path between the start's and the
   goal's cells with scikit-image's ``MCP_Geometric`` (diagonal moves cost sqrt(2) cells; optionally
   each cell costs more near obstacles, like a costmap's inflation), pulls it taut (a straight
   shortcut replaces a stretch of the path when it crosses no blocked cell and costs no more; passes
   in both directions let the corners slide along the obstacles, which removes most of the 8-connected
   grid's excess length, up to 8 %), and resamples it at a stated spacing (default
   :data:`DEFAULT_SPACING`). The path keeps the inflation from the obstacles on the grid, cell by cell:
   in the plane, to within about a cell of it.
3. :func:`lookahead` is the reference of the point a robot aims at: the point of the path a given
   distance ahead of the robot's projection onto it, the projection searched forward from the robot's
   progress so that progress never goes back.

Bounded: a grid holds at most :data:`MAX_GRID_CELLS` cells (refused up front). A start or goal inside
the inflated obstacles, or no path between them, raises a one-line ``ValueError`` naming it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from vo_gym.core.config import check_real
from vo_gym.core.scenarios import Scenario, get_scenario

__all__ = [
    "DistanceField",
    "GlobalPath",
    "distance_field",
    "plan_global_path",
    "lookahead",
    "DEFAULT_RESOLUTION",
    "DEFAULT_SPACING",
    "DEFAULT_PAD",
    "MAX_GRID_CELLS",
    "MAX_PATH_POINTS",
]

#: The side of a grid cell when the scenario has no map of its own (metres).
DEFAULT_RESOLUTION: float = 0.05
#: The spacing of a global path's points (metres).
DEFAULT_SPACING: float = 0.1
#: How far the grid reaches beyond the start, the goal and the obstacles of a scenario without bounds
#: (metres; the planner adds twice the inflation).
DEFAULT_PAD: float = 1.0
#: The most cells of one grid (4 million: a 100 m square at 0.05 m).
MAX_GRID_CELLS: int = 4_000_000
#: The most points a global path may hold (a path across a 1 km map at 1 cm spacing): the cap on a path
#: given to :func:`vo_gym.core.dwa.dwa_command`.
MAX_PATH_POINTS: int = 100_000


@dataclass(frozen=True, eq=False)
class DistanceField:
    """A scenario's obstacles on a grid and the clearance of every cell.

    Attributes:
        values: clearance of each cell in metres, float64 (ny, nx), row 0 at the lowest y; 0 on obstacles.
        obstacles: the obstacle cells, bool (ny, nx).
        resolution: the side of a cell, metres.
        origin: ``(x, y)`` of the lower-left corner of cell (0, 0).
    """

    values: np.ndarray
    obstacles: np.ndarray
    resolution: float
    origin: tuple[float, float]

    @property
    def shape(self) -> tuple[int, int]:
        return self.values.shape  # type: ignore[return-value]

    def cell_to_world(self, rows: Any, cols: Any) -> tuple[np.ndarray, np.ndarray]:
        """The centres ``(x, y)`` of cells ``(rows, cols)``."""
        h = self.resolution
        return self.origin[0] + (np.asarray(cols) + 0.5) * h, self.origin[1] + (np.asarray(rows) + 0.5) * h

    def world_to_cell(self, x: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
        """The cells ``(rows, cols)`` holding the points ``(x, y)`` (outside the grid: indices outside it)."""
        h = self.resolution
        rows = np.floor((np.asarray(y, dtype=np.float64) - self.origin[1]) / h).astype(np.int64)
        cols = np.floor((np.asarray(x, dtype=np.float64) - self.origin[0]) / h).astype(np.int64)
        return rows, cols

    def clearance_at(self, x: Any, y: Any) -> np.ndarray:
        """The clearance at points ``(x, y)`` (arrays broadcast): bilinear between cell centres, the
        nearest cell's beyond the outer centres (and beyond the grid)."""
        from scipy import ndimage

        x, y = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        h = self.resolution
        coords = np.stack(((y.ravel() - self.origin[1]) / h - 0.5, (x.ravel() - self.origin[0]) / h - 0.5))
        ny, nx = self.values.shape
        coords[0] = np.clip(coords[0], 0, ny - 1)
        coords[1] = np.clip(coords[1], 0, nx - 1)
        out = ndimage.map_coordinates(self.values, coords, order=1, mode="nearest")
        return out.reshape(x.shape)


@dataclass(frozen=True, eq=False)
class GlobalPath:
    """A path from the start to the goal.

    Attributes:
        points: (n, 2) metres, ``points[0]`` the start and ``points[-1]`` the goal: the path's corners,
            and between them points at most ``spacing`` apart (each straight stretch cut into equal steps).
        cumulative: (n,) arc length from the start to each point, metres; ``cumulative[-1] == length``.
        length: the path's length, metres.
        inflation: the robot's radius plus margin it keeps from the obstacles (metres, on the grid).
        resolution: the grid's cell, metres.
    """

    points: np.ndarray
    cumulative: np.ndarray
    length: float
    inflation: float
    resolution: float

    def point_at(self, s: Any) -> np.ndarray:
        """The points at arc lengths ``s`` (clipped to ``0..length``), shape ``s.shape + (2,)``."""
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.length)
        return np.stack(
            (
                np.interp(s, self.cumulative, self.points[:, 0]),
                np.interp(s, self.cumulative, self.points[:, 1]),
            ),
            axis=-1,
        )


# ---------------------------------------------------------------------------------------------------
# the grid
# ---------------------------------------------------------------------------------------------------


def _extent(sc: Scenario, pad: float) -> tuple[float, float, float, float]:
    if sc.bounds is not None:
        return sc.bounds
    pts = [sc.start[None], sc.goal[None]]
    if sc.n_obstacles:
        pts += [sc.centers - sc.radii[:, None], sc.centers + sc.radii[:, None]]
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0) - pad, allp.max(axis=0) + pad
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


def _rasterise(sc: Scenario, resolution: float, pad: float) -> tuple[np.ndarray, tuple[float, float]]:
    """The scenario's obstacle cells on a grid of ``resolution`` over its extent."""
    h = resolution
    xmin, ymin, xmax, ymax = _extent(sc, pad)
    fx, fy = (xmax - xmin) / h, (ymax - ymin) / h
    if fx * fy > MAX_GRID_CELLS:
        raise ValueError(
            f"the grid of scenario {sc.name!r} at resolution {h:g} m would have {fx:.0f} x {fy:.0f} cells, "
            f"more than {MAX_GRID_CELLS:,} (vo_gym.core.global_path.MAX_GRID_CELLS): use a coarser resolution"
        )
    nx, ny = max(1, math.ceil(fx - 1e-9)), max(1, math.ceil(fy - 1e-9))
    xs = xmin + (np.arange(nx) + 0.5) * h
    ys = ymin + (np.arange(ny) + 0.5) * h
    if sc.occupancy is not None:
        grid = sc.occupancy
        rows, cols = np.broadcast_arrays(*grid.world_to_cell(xs[None, :], ys[:, None]))
        inside = (rows >= 0) & (rows < grid.height) & (cols >= 0) & (cols < grid.width)
        mask = np.ones((ny, nx), dtype=bool)  # off the map: an obstacle
        mask[inside] = grid.data[rows[inside], cols[inside]] >= 100
        return mask, (xmin, ymin)
    mask = np.zeros((ny, nx), dtype=bool)
    for (cx, cy), r in zip(sc.centers.tolist(), sc.radii.tolist()):
        c0, c1 = max(0, math.floor((cx - r - xmin) / h)), min(nx, math.ceil((cx + r - xmin) / h) + 1)
        r0, r1 = max(0, math.floor((cy - r - ymin) / h)), min(ny, math.ceil((cy + r - ymin) / h) + 1)
        if c0 < c1 and r0 < r1:
            dx = xs[c0:c1][None, :] - cx
            dy = ys[r0:r1][:, None] - cy
            mask[r0:r1, c0:c1] |= dx * dx + dy * dy <= r * r
        col, row = math.floor((cx - xmin) / h), math.floor((cy - ymin) / h)
        if 0 <= col < nx and 0 <= row < ny:
            mask[row, col] = True  # the cell holding the centre: points and thin circles are kept
    return mask, (xmin, ymin)


def distance_field(
    scenario: str | Scenario, resolution: float | None = None, *, pad: float = DEFAULT_PAD
) -> DistanceField:
    """The scenario's obstacles on a grid and the clearance of each cell (see the module's docstring).

    ``resolution``: the cell's side in metres (``None``: the map's own for a scenario made from a map,
    else :data:`DEFAULT_RESOLUTION`). The grid covers the scenario's ``bounds``, or, without bounds, its
    start, goal and obstacles with ``pad`` metres around them.
    """
    from scipy import ndimage

    sc = get_scenario(scenario)
    if resolution is None:
        resolution = sc.occupancy.resolution if sc.occupancy is not None else DEFAULT_RESOLUTION
    h = check_real("resolution", resolution, positive=True)
    pad = check_real("pad", pad, nonnegative=True)
    mask, origin = _rasterise(sc, h, pad)
    if mask.any():
        values = np.maximum(ndimage.distance_transform_edt(~mask) * h - 0.5 * h, 0.0)
    else:
        values = np.full(mask.shape, np.inf)
    values[mask] = 0.0
    for arr in (values, mask):
        arr.setflags(write=False)
    return DistanceField(values=values, obstacles=mask, resolution=h, origin=origin)


# ---------------------------------------------------------------------------------------------------
# the planner
# ---------------------------------------------------------------------------------------------------


def _end_cell(
    label: str, q: np.ndarray, field: DistanceField, blocked: np.ndarray, inflation: float, why: str
) -> tuple[int, int]:
    rows, cols = field.world_to_cell(q[0], q[1])
    row, col = int(rows), int(cols)
    ny, nx = field.shape
    if not (0 <= row < ny and 0 <= col < nx):
        raise ValueError(f"{label} {q.tolist()} lies outside the planner's grid")
    if blocked[row, col]:
        c = float(field.values[row, col])
        raise ValueError(
            f"{label} {q.tolist()} lies inside the obstacles inflated by {inflation:g} m ({why}): its "
            f"clearance on the grid is {c:.3g} m, {inflation - c:.3g} m short"
        )
    return row, col


def _line_integral(
    p: np.ndarray, q: np.ndarray, field: DistanceField, costs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The cost of the straight move from ``p`` to ``q`` as it goes: fractions ``t`` of the move where it
    crosses a grid line (0 and 1 included) and the cost accumulated up to each, a cell's cost times the
    length of the move inside it (inf from a blocked cell on, or off the grid)."""
    h = field.resolution
    g0 = (p - field.origin) / h  # grid coordinates: cell i spans [i, i + 1)
    d = (q - field.origin) / h - g0
    ts = [np.array([0.0, 1.0])]
    for axis in (0, 1):
        if d[axis] != 0.0:
            lo, hi = sorted((g0[axis], g0[axis] + d[axis]))
            k = np.arange(math.floor(lo) + 1, math.ceil(hi))  # the grid lines strictly between
            ts.append((k - g0[axis]) / d[axis])
    t = np.sort(np.clip(np.concatenate(ts), 0.0, 1.0))
    dt = np.diff(t)
    mid = t[:-1] + 0.5 * dt
    cols = np.floor(g0[0] + mid * d[0]).astype(np.int64)
    rows = np.floor(g0[1] + mid * d[1]).astype(np.int64)
    ny, nx = costs.shape
    inside = (rows >= 0) & (rows < ny) & (cols >= 0) & (cols < nx)
    c = np.full(len(dt), np.inf)
    c[inside] = costs[rows[inside], cols[inside]]
    c[dt < 1e-9] = 0.0  # two grid lines crossed at once (through a corner): no cell in between
    length = math.hypot(q[0] - p[0], q[1] - p[1])
    return t, np.concatenate(([0.0], np.cumsum(c * dt) * length))


def _segment_cost(p: np.ndarray, q: np.ndarray, field: DistanceField, costs: np.ndarray) -> float:
    """The cost of the straight move from ``p`` to ``q`` (:func:`_line_integral`). For a move between the
    centres of neighbouring cells it is ``MCP_Geometric``'s cost of the move (the mean of the two cells'
    costs times its length)."""
    return float(_line_integral(p, q, field, costs)[1][-1])


def _pull(points: np.ndarray, reach: np.ndarray, field: DistanceField, costs: np.ndarray) -> np.ndarray:
    """One pass of string pulling: from each kept point, jump to a far point of the path that a straight
    move reaches at no more cost than the path's own stretch (``reach``: the cumulative cost). The jump is
    found by doubling it while the move qualifies, then bisecting (every move kept is checked)."""

    def ok(i: int, j: int) -> bool:
        c = _segment_cost(points[i], points[j], field, costs)
        return math.isfinite(c) and c <= (reach[j] - reach[i]) * (1 + 1e-9) + 1e-12

    keep = [0]
    i, n = 0, len(points)
    while i < n - 1:
        good, step = i + 1, 1  # a move to the next point is the path itself
        while good + step < n and ok(i, good + step):
            good += step
            step *= 2
        bad = min(good + step, n)  # the first jump that failed (or the path's end)
        while bad - good > 1:
            mid = (good + bad) // 2
            if ok(i, mid):
                good = mid
            else:
                bad = mid
        keep.append(good)
        i = good
    return points[keep]


def _densify(
    points: np.ndarray, step: float, field: DistanceField, costs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The polyline cut every ``step`` (its corners kept), and the cost accumulated along it to each point."""
    out, reach, total = [points[:1]], [np.zeros(1)], 0.0
    for a, b in zip(points[:-1], points[1:]):
        n = max(1, math.ceil(math.hypot(*(b - a)) / step - 1e-9))
        f = np.arange(1, n + 1) / n
        t, cum = _line_integral(a, b, field, costs)
        out.append(a + f[:, None] * (b - a))
        reach.append(total + np.interp(f, t, cum))
        total += float(cum[-1])
    return np.vstack(out), np.concatenate(reach)


def _taut(
    points: np.ndarray, reach: np.ndarray, field: DistanceField, costs: np.ndarray, passes: int = 4
) -> np.ndarray:
    """Pull a grid path taut: one pass along the cell path, then passes in alternate directions along the
    previous result cut every half cell, so that the corners slide along the obstacles towards the taut
    string (at most ``passes`` more; none raises the cost)."""
    pts = _pull(points, reach, field, costs)
    for k in range(passes):
        backward = k % 2 == 0
        dense, cost = _densify(pts[::-1] if backward else pts, 0.5 * field.resolution, field, costs)
        new = _pull(dense, cost, field, costs)
        new = new[::-1] if backward else new
        if len(new) == len(pts) and np.allclose(new, pts, rtol=0.0, atol=1e-9):
            break
        pts = new
    return pts


def _resample(points: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """The polyline with its vertices kept and each segment cut into equal pieces of at most ``spacing``;
    the points and their arc lengths."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    keep = np.concatenate(([True], seg > 0))
    points, seg = points[keep], seg[seg > 0]
    out = [points[:1]]
    for a, b, length in zip(points[:-1], points[1:], seg):
        t = np.arange(1, math.ceil(length / spacing - 1e-9) + 1) / max(1, math.ceil(length / spacing - 1e-9))
        out.append(a + t[:, None] * (b - a))
    pts = np.vstack(out)
    pts[-1] = points[-1]
    return pts, np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))))


def plan_global_path(
    scenario: str | Scenario,
    robot_radius: float,
    *,
    margin: float = 0.0,
    resolution: float | None = None,
    spacing: float = DEFAULT_SPACING,
    near_cost: float = 0.0,
    cost_scaling: float = 3.0,
    taut: bool = True,
    field: DistanceField | None = None,
) -> GlobalPath:
    """The shortest path from the scenario's start to its goal that keeps ``robot_radius + margin`` from
    every obstacle, on the grid of :func:`distance_field` (see the module's docstring).

    Args:
        scenario: a Scenario or a name.
        robot_radius, margin: the inflation is their sum (metres, > 0).
        resolution: the grid's cell (``None``: the map's own, or :data:`DEFAULT_RESOLUTION`).
        spacing: the distance between the returned points (at most; equal steps), metres.
        near_cost: 0 (the default) for the shortest path; above 0, a free cell of clearance ``c`` costs
            ``1 + near_cost * exp(-cost_scaling * (c - inflation))`` per metre instead of 1, so that the
            path keeps away from obstacles where that is cheap (a costmap's inflation; ``cost_scaling``
            in 1/m, 3.0 being nav2's default ``cost_scaling_factor``).
        taut: pull the grid path taut (straight shortcuts where they cross no blocked cell and cost no
            more); ``False`` keeps the 8-connected cell path.
        field: a distance field of this scenario to plan on (from :func:`distance_field`), so that several
            plans on one scenario share it; ``resolution`` is then the field's.
    """
    from skimage.graph import MCP_Geometric

    sc = get_scenario(scenario)
    radius = check_real("robot_radius", robot_radius, nonnegative=True)
    margin = check_real("margin", margin, nonnegative=True)
    inflation = radius + margin
    if not inflation > 0:
        raise ValueError(f"robot_radius + margin must be > 0, got {robot_radius!r} + {margin!r}")
    spacing = check_real("spacing", spacing, positive=True)
    near_cost = check_real("near_cost", near_cost, nonnegative=True)
    cost_scaling = check_real("cost_scaling", cost_scaling, positive=True)
    if field is None:
        res = None if resolution is None else check_real("resolution", resolution, positive=True)
        field = distance_field(sc, res, pad=DEFAULT_PAD + 2 * inflation)
    elif not isinstance(field, DistanceField):
        raise ValueError(f"field must be a DistanceField or None, got {type(field).__name__}")
    h = field.resolution
    blocked = field.values < inflation
    why = f"robot radius {radius:g} m + margin {margin:g} m"
    start = _end_cell("start", sc.start, field, blocked, inflation, why)
    goal = _end_cell("goal", sc.goal, field, blocked, inflation, why)
    with np.errstate(over="ignore"):
        costs = np.where(
            blocked, np.inf, 1.0 + near_cost * np.exp(-cost_scaling * (field.values - inflation))
        )
    mcp = MCP_Geometric(costs, fully_connected=True, sampling=(h, h))
    cumulative, _ = mcp.find_costs([start], [goal])
    if not np.isfinite(cumulative[goal]):
        raise ValueError(
            f"no path from the start {sc.start.tolist()} to the goal {sc.goal.tolist()} of scenario "
            f"{sc.name!r} keeps {inflation:g} m ({why}) from the obstacles, on a grid of {h:g} m"
        )
    cells = np.asarray(mcp.traceback(goal))
    if len(cells) == 1:  # the start and the goal share a cell
        cells = np.vstack((cells, cells))
    xs, ys = field.cell_to_world(cells[:, 0], cells[:, 1])
    points = np.column_stack((xs, ys))
    points[0], points[-1] = sc.start, sc.goal  # both lie in their (free) cells
    if taut and len(points) > 2:
        points = _taut(points, cumulative[cells[:, 0], cells[:, 1]], field, costs)
    pts, cum = _resample(points, spacing)
    for arr in (pts, cum):
        arr.setflags(write=False)
    return GlobalPath(points=pts, cumulative=cum, length=float(cum[-1]), inflation=inflation, resolution=h)


# ---------------------------------------------------------------------------------------------------
# following it
# ---------------------------------------------------------------------------------------------------


def lookahead(
    path: GlobalPath, position: Any, progress: Any, distance: Any, *, search: float = 2.0
) -> tuple[np.ndarray, np.ndarray]:
    """The point of ``path`` that lies ``distance`` metres ahead of each robot's projection onto it.

    The projection is the nearest point of the path among those with arc length in
    ``[progress, progress + search]`` (the first on ties), so that a robot's progress never decreases
    and the path's later stretches, where it passes by again, are not taken for its present one.

    Args:
        path: the global path.
        position: robot positions, (m, 2) or (2,).
        progress: each robot's arc length so far (m,) or a scalar, in ``0..path.length``.
        distance: the lookahead distance, >= 0 (m,) or a scalar; the point is clipped to the goal.
        search: how far ahead of ``progress`` the projection is searched (metres, >= 0).

    Returns:
        ``(points, progress)``: the lookahead points (m, 2) and the new progress (m,); (2,) and a float
        for a single position.
    """
    single = np.ndim(position) == 1
    q = np.atleast_2d(np.asarray(position, dtype=np.float64))
    if q.ndim != 2 or q.shape[1] != 2 or not np.all(np.isfinite(q)):
        raise ValueError(f"position must be finite, of shape (2,) or (m, 2), got shape {np.shape(position)}")
    m = len(q)
    try:
        prog = np.broadcast_to(np.asarray(progress, dtype=np.float64), (m,))
        dist = np.broadcast_to(np.asarray(distance, dtype=np.float64), (m,))
    except ValueError:
        raise ValueError(f"progress and distance must be scalars or of shape ({m},)") from None
    if not np.all(np.isfinite(prog)) or np.any(prog < 0) or np.any(prog > path.length * (1 + 1e-12)):
        raise ValueError(f"progress must lie in 0..{path.length:g} (the path's length), got {progress!r}")
    if not np.all(np.isfinite(dist)) or np.any(dist < 0):
        raise ValueError(f"distance must be finite and >= 0, got {distance!r}")
    search = check_real("search", search, nonnegative=True)
    a, b = path.points[:-1], path.points[1:]
    s0, seg = path.cumulative[:-1], np.diff(path.cumulative)
    # the window's arc lengths as fractions of each segment, (m, k)
    lo = np.clip((prog[:, None] - s0) / seg, 0.0, 1.0)
    hi = np.clip((prog[:, None] + search - s0) / seg, 0.0, 1.0)
    in_window = (s0 + seg >= prog[:, None]) & (s0 <= prog[:, None] + search)
    ab = b - a
    t = ((q[:, None, :] - a) * ab).sum(axis=-1) / (seg * seg)
    t = np.clip(t, lo, hi)
    foot = a + t[..., None] * ab
    d2 = ((foot - q[:, None, :]) ** 2).sum(axis=-1)
    d2 = np.where(in_window, d2, np.inf)
    k = np.argmin(d2, axis=1)
    rows = np.arange(m)
    s_proj = np.maximum(prog, s0[k] + t[rows, k] * seg[k])
    points = path.point_at(s_proj + dist)
    if single:
        return points[0], float(s_proj[0])
    return points, s_proj
