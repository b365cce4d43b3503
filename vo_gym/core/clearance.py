"""Clearance: the distance from positions to the nearest obstacle surface, as the Dynamic Window Approach
reads it (:mod:`vo_gym.core.dwa`'s ``clearance(x, y)``; docs/model.md, "The Dynamic Window Approach").

DWA scores thousands of trajectory points per decision, so what it reads must be cheap per point. Two
kinds, chosen per scenario by :func:`uses_field` (the batched planner's rule for its spatial index,
:attr:`vo_gym.core.planner.WorkLimits.index_above`):

- **Few circles** (at most 32, no groups: the paper's scenarios, random scenes): the exact distance,
  ``min_i (|q - c_i| - r_i)`` (:func:`circle_clearance`, one pass per circle).
- **Many static circles or a map** (BARN's worlds, ROS maps): a distance field of the obstacles
  (:func:`vo_gym.core.global_path.distance_field` at :data:`CLEARANCE_RESOLUTION`, 0.025 m, or the map's
  own cells), read between cell centres by bilinear interpolation (:class:`FieldAtlas`, which holds the
  fields of many scenarios and reads each position in its own robot's field in one gather). On BARN's
  cylinders the field reads within about half a cell of the exact distance (docs/model.md).

The arena's walls (``Scenario.bounds``) count as obstacles for DWA (:func:`box_clearance`): the clearance
is the smaller of the obstacles' and the walls'. :class:`ScenarioClearance` puts the three together for
a batch of robots on different scenarios (``clearance(x, y, rows)``, DWA's ``indexed=True`` call), the
same numbers for one robot as for many.

Units: metres. Only NumPy (and SciPy, through the distance field) is used.
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vo_gym.core.config import check_real
from vo_gym.core.global_path import distance_field
from vo_gym.core.scenarios import Scenario

__all__ = [
    "CLEARANCE_RESOLUTION",
    "FIELD_CACHE_SIZE",
    "ClearanceGrid",
    "uses_field",
    "circle_clearance",
    "box_clearance",
    "clearance_field",
    "FieldAtlas",
    "ScenarioClearance",
]

#: The cell of the distance field DWA reads on a scenario of many circles (metres).
CLEARANCE_RESOLUTION: float = 0.025
#: The most distance fields kept per process (BARN's 300 worlds fit: 0.6 MB each at 0.025 m).
FIELD_CACHE_SIZE: int = 320
#: Scenarios with more circles than this (or with groups) are read through a distance field: the batched
#: planner's :attr:`vo_gym.core.planner.WorkLimits.index_above`.
_FIELD_ABOVE = 32


@dataclass(frozen=True, eq=False)
class ClearanceGrid:
    """A distance field as DWA reads it: :class:`vo_gym.core.global_path.DistanceField`'s values stored as
    float32 (half the memory; the values are rounded by at most 1e-7 of themselves), read by bilinear
    interpolation in float64.

    Attributes:
        values: clearance of each cell, metres, float32 ``(ny, nx)``, row 0 at the lowest y (read-only).
        origin: ``(x, y)`` of the lower-left corner of cell (0, 0).
        resolution: the side of a cell, metres.
    """

    values: np.ndarray
    origin: tuple[float, float]
    resolution: float

    def at(self, x: Any, y: Any) -> np.ndarray:
        """The clearance at positions ``(x, y)`` (arrays of one shape): :class:`FieldAtlas`'s lookup."""
        atlas = FieldAtlas()
        return atlas.lookup(x, y, atlas.slot(self))


_fields: OrderedDict[tuple, ClearanceGrid] = OrderedDict()


def uses_field(scenario: Scenario) -> bool:
    """Whether DWA reads ``scenario``'s obstacles through a distance field (static obstacles with groups, or
    more than 32 circles), rather than as exact distances to its circles (whose moving ones the envs read
    at their current positions)."""
    n = scenario.n_obstacles
    many = scenario.groups is not None or n > _FIELD_ABOVE or scenario.occupancy is not None
    return n > 0 and many and scenario.is_static


def circle_clearance(x: Any, y: Any, cx: Any, cy: Any, r: Any) -> np.ndarray:
    """The exact distance from positions ``(x, y)`` to the nearest of the circles, ``min_i (hypot(x - cx_i,
    y - cy_i) - r_i)`` (negative inside one; ``inf`` with no circle).

    ``cx, cy, r``: shape ``(n,)`` (circles shared by every position) or ``(m, n)`` (circles per row:
    position ``x[k, ...]`` reads row ``k``; a radius of ``-inf`` is an absent circle). The minimum is taken
    circle by circle, in order.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    cx, cy, r = (np.asarray(a, dtype=np.float64) for a in (cx, cy, r))
    out = np.full(np.broadcast_shapes(x.shape, y.shape), np.inf)
    n = cx.shape[-1]
    per_row = cx.ndim == 2
    tail = (1,) * (out.ndim - 1)
    for j in range(n):
        if per_row:
            ox, oy, rj = (a[:, j].reshape((-1,) + tail) for a in (cx, cy, r))
        else:
            ox, oy, rj = cx[j], cy[j], r[j]
        d = np.hypot(x - ox, y - oy)
        d -= rj
        np.minimum(out, d, out=out)
    return out


def box_clearance(x: Any, y: Any, bounds: Any) -> np.ndarray:
    """The distance from positions ``(x, y)`` to the nearest wall of ``bounds = (xmin, ymin, xmax, ymax)``
    (negative outside; ``inf`` for ``None`` or infinite bounds). ``bounds``: ``(4,)`` shared or ``(m, 4)``
    per row of ``x``."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if bounds is None:
        return np.full(np.broadcast_shapes(x.shape, y.shape), np.inf)
    b = np.asarray(bounds, dtype=np.float64)
    if b.ndim == 2:
        b = b.reshape((b.shape[0],) + (1,) * (max(x.ndim, y.ndim) - 1) + (4,))
    out = x - b[..., 0]
    np.minimum(out, b[..., 2] - x, out=out)
    np.minimum(out, y - b[..., 1], out=out)
    np.minimum(out, b[..., 3] - y, out=out)
    return out


def _key(sc: Scenario, resolution: float) -> tuple:
    h = hashlib.blake2b(digest_size=20)
    for arr in (sc.centers, sc.radii):
        h.update(np.ascontiguousarray(arr, dtype=np.float64).tobytes())
    h.update(b"-" if sc.groups is None else np.ascontiguousarray(sc.groups, dtype=np.int64).tobytes())
    if sc.occupancy is not None:
        grid = sc.occupancy
        h.update(np.ascontiguousarray(grid.data).tobytes())
        h.update(repr((grid.resolution, tuple(grid.origin))).encode())
    if sc.bounds is None:  # the grid's extent then depends on the start and the goal
        h.update(np.concatenate((sc.start, sc.goal)).tobytes())
    return (h.hexdigest(), sc.bounds, resolution)


def clearance_field(scenario: Scenario, resolution: float | None = None) -> ClearanceGrid:
    """The distance field DWA reads on ``scenario`` (:func:`vo_gym.core.global_path.distance_field` at
    ``resolution``: default :data:`CLEARANCE_RESOLUTION`, or the map's own cells for a scenario made from
    a map; its values as float32, :class:`ClearanceGrid`), built once per distinct obstacles, bounds and
    resolution (a per-process cache of :data:`FIELD_CACHE_SIZE` fields)."""
    if resolution is None:
        resolution = scenario.occupancy.resolution if scenario.occupancy is not None else CLEARANCE_RESOLUTION
    h = float(check_real("resolution", resolution, positive=True))
    key = _key(scenario, h)
    hit = _fields.get(key)
    if hit is not None:
        _fields.move_to_end(key)
        return hit
    df = distance_field(scenario, h)
    values = df.values.astype(np.float32)
    values.setflags(write=False)
    field = ClearanceGrid(values=values, origin=df.origin, resolution=df.resolution)
    _fields[key] = field
    while len(_fields) > FIELD_CACHE_SIZE:
        _fields.popitem(last=False)
    return field


class FieldAtlas:
    """Distance fields of several scenarios, read by bilinear interpolation in one gather.

    :meth:`slot` adds a field (a :class:`ClearanceGrid` or a :class:`~vo_gym.core.global_path.DistanceField`,
    once per object) and gives its number; :meth:`lookup` reads positions, each in the field of its slot.
    The value at a position is :meth:`vo_gym.core.global_path.DistanceField.clearance_at`'s: bilinear
    between cell centres, the nearest cell's beyond the outer centres (the same numbers to rounding; the
    tests compare them). The values are held as float32.
    """

    def __init__(self) -> None:
        self._ids: dict[int, int] = {}
        self._fields: list[Any] = []
        self._values = np.zeros(0, dtype=np.float32)
        self._used = 0
        # per slot: ox, oy, 1 / h (floats); nx, ny, offset (ints)
        self._f = np.zeros((0, 3))
        self._i = np.zeros((0, 3), dtype=np.int64)

    def __len__(self) -> int:
        return len(self._fields)

    @property
    def nbytes(self) -> int:
        return int(self._values.nbytes)

    def slot(self, field: Any) -> int:
        """The slot of ``field`` (added on its first call)."""
        k = self._ids.get(id(field))
        if k is not None and self._fields[k] is field:
            return k
        v = np.ascontiguousarray(field.values, dtype=np.float32).ravel()
        need = self._used + v.size
        if need > self._values.size:  # amortised growth: the fields of a set of worlds arrive one by one
            grown = np.empty(max(need, 2 * self._values.size), dtype=np.float32)
            grown[: self._used] = self._values[: self._used]
            self._values = grown
        self._values[self._used : need] = v
        ny, nx = field.values.shape
        k = len(self._fields)
        self._f = np.vstack((self._f, [[field.origin[0], field.origin[1], 1.0 / field.resolution]]))
        self._i = np.vstack((self._i, np.array([[nx, ny, self._used]], dtype=np.int64)))
        self._used = need
        self._fields.append(field)
        self._ids[id(field)] = k
        return k

    def lookup(self, x: Any, y: Any, slots: Any) -> np.ndarray:
        """The clearance at positions ``(x, y)`` (arrays of one shape), position ``x[k, ...]`` read in the
        field of ``slots[k]`` (``slots``: one slot per index of the first axis, or a single int)."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        slots = np.asarray(slots, dtype=np.intp)
        tail = (1,) * (x.ndim - 1)
        if slots.ndim:
            slots = slots.reshape((-1,) + tail)
        ox, oy, inv = (self._f[slots, c] for c in range(3))
        nx, ny, off = (self._i[slots, c] for c in range(3))
        gx = (x - ox) * inv
        gx -= 0.5
        gy = (y - oy) * inv
        gy -= 0.5
        np.clip(gx, 0.0, nx - 1, out=gx)
        np.clip(gy, 0.0, ny - 1, out=gy)
        i0 = np.minimum(gx.astype(np.intp), np.maximum(nx - 2, 0))
        j0 = np.minimum(gy.astype(np.intp), np.maximum(ny - 2, 0))
        fx = gx - i0
        fy = gy - j0
        k = j0 * nx
        k += i0
        k += off
        dx = np.minimum(nx - 1, 1)  # one column: the same cell
        dy = np.where(ny > 1, nx, 0)
        f = self._values
        v00 = f[k]
        v10 = f[k + dx]
        k += dy
        v01 = f[k]
        v11 = f[k + dx]
        a = np.subtract(v10, v00, dtype=np.float64)  # (float32 values, float64 arithmetic)
        a *= fx
        a += v00
        b = np.subtract(v11, v01, dtype=np.float64)
        b *= fx
        b += v01
        b -= a
        b *= fy
        b += a
        return b


class ScenarioClearance:
    """DWA's ``clearance(x, y, rows)`` for robots on different scenarios (docs/model.md, "The Dynamic
    Window Approach"): per robot, the smaller of the walls' clearance (:func:`box_clearance`) and its
    obstacles', a distance field (:class:`FieldAtlas`, for a scenario :func:`uses_field` says so) or the
    exact distance to its circles (:func:`circle_clearance`).

    ``set_rows(scenarios)`` gives the robots of the next calls, one scenario each; ``moving`` (optional,
    per robot): circles read exactly in addition, ``(cx, cy, r)`` of shape ``(m, k)`` (absent ones with
    ``r = -inf``), the moving obstacles at their current positions in the envs. ``resolution``: the fields'
    cell (:func:`clearance_field`).
    """

    def __init__(self, resolution: float | None = None) -> None:
        self.resolution = resolution
        self.atlas = FieldAtlas()
        self._set(np.zeros(0, dtype=np.intp), np.zeros(0, dtype=bool), np.zeros((0, 0)), None)

    def rows_for(self, scenarios: Sequence[Scenario]) -> tuple:
        """What :meth:`set` needs for robots on ``scenarios`` (in order): their field slots, whether they read
        a field, their circles padded to the most of them (``r = -inf`` where absent), their bounds."""
        m = len(scenarios)
        field = np.zeros(m, dtype=bool)
        slot = np.zeros(m, dtype=np.intp)
        counts = []
        for k, sc in enumerate(scenarios):
            if uses_field(sc):
                field[k] = True
                slot[k] = self.atlas.slot(clearance_field(sc, self.resolution))
                counts.append(0)
            else:
                counts.append(sc.n_obstacles)
        n = max(counts, default=0)
        circles = np.zeros((3, m, n))
        circles[2] = -np.inf
        for k, (sc, c) in enumerate(zip(scenarios, counts)):
            if c:
                circles[0, k, :c], circles[1, k, :c], circles[2, k, :c] = (
                    sc.centers[:, 0],
                    sc.centers[:, 1],
                    sc.radii,
                )
        bounds = np.array(
            [
                (-math.inf, -math.inf, math.inf, math.inf) if sc.bounds is None else sc.bounds
                for sc in scenarios
            ],
            dtype=np.float64,
        ).reshape(m, 4)
        return slot, field, circles, bounds

    def set(self, rows: tuple, moving: tuple | None = None) -> None:
        """The robots of the next calls: :meth:`rows_for`'s tuple (possibly indexed by robot), and the moving
        circles per robot (or None)."""
        slot, field, circles, bounds = rows
        self._set(slot, field, circles, bounds, moving)

    def _set(self, slot, field, circles, bounds, moving=None) -> None:
        self.slot, self.field, self.circles, self.bounds, self.moving = slot, field, circles, bounds, moving
        self._walls = bounds is not None and bool(np.isfinite(bounds).any())
        self._any_field = bool(field.any())
        self._all_field = bool(field.all()) if field.size else False

    def __call__(self, x: Any, y: Any, rows: Any) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        rows = np.asarray(rows, dtype=np.intp).reshape(-1)
        if self._all_field:
            out = self.atlas.lookup(x, y, self.slot[rows])
        elif not self._any_field:
            c = self.circles
            out = circle_clearance(x, y, c[0, rows], c[1, rows], c[2, rows])
        else:
            out = np.empty(x.shape)
            f = self.field[rows]
            if f.any():
                out[f] = self.atlas.lookup(x[f], y[f], self.slot[rows[f]])
            if not f.all():
                c = self.circles
                r = rows[~f]
                out[~f] = circle_clearance(x[~f], y[~f], c[0, r], c[1, r], c[2, r])
        if self.moving is not None:
            mx, my, mr = self.moving
            np.minimum(out, circle_clearance(x, y, mx[rows], my[rows], mr[rows]), out=out)
        if self._walls:
            np.minimum(out, box_clearance(x, y, self.bounds[rows]), out=out)
        return out
