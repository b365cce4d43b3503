"""Many obstacles: a uniform bucket grid over a static scenario's circles, built once per scenario.

BARN's worlds hold 181 to 365 cylinders and a ROS map thousands of circles (:mod:`vo_gym.core.maps`:
a circle per boundary cell, grouped by region), while a robot's sensing, its controller and its contacts
only concern what lies within a few metres. :class:`ObstacleIndex` buckets the circles by their centres
into square cells (about two circles a cell on average; a cell is at least twice the largest radius), so
that the circles within a distance of a point are found by visiting the cells around it. It also holds
the obstacles' groups (``Scenario.groups``) as dense ranks ``0..G-1`` in increasing order of the ids (the
order of :func:`vo_gym.core.forces.group_geometry`'s columns; without groups every circle is its own
obstacle, rank = index).

- :func:`index_for` gives the index of a scenario, built once per distinct set of circles and groups
  (a content digest: the scenarios a map draws its start and goal on share one) and kept in a bounded
  per-process cache (:data:`CACHE_SIZE`).
- :func:`uses_index` says which scenarios the envs handle through an index: static ones with groups,
  or with at least :data:`INDEX_MIN_CIRCLES` circles. Smaller circle scenarios keep the per-obstacle
  arrays they always had (bit for bit the same episodes).
- :meth:`ObstacleIndex.near` lists the circles whose surface lies within a distance of a point, in
  increasing index order (the pymunk world's contact checks, the vector env's contact screen);
  :class:`IndexAtlas` concatenates several indices for the sensing kernels of a batch of robots on
  different scenarios (:func:`vo_gym.sim.sensing.sense_indexed`).

The query kernel is compiled with numba (:func:`vo_gym.sim.jit.njit`).
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict
from typing import Any

import numpy as np

from vo_gym.core.scenarios import Scenario
from vo_gym.sim.jit import njit

__all__ = [
    "ObstacleIndex",
    "IndexAtlas",
    "index_for",
    "uses_index",
    "swept_hits",
    "INDEX_MIN_CIRCLES",
    "CACHE_SIZE",
]

#: Static scenarios with at least this many circles (or with groups) are sensed through an index.
INDEX_MIN_CIRCLES: int = 64
#: The most indices kept per process (BARN's 300 worlds fit).
CACHE_SIZE: int = 512
#: The most cells of one index, per circle (the cell grows beyond).
_CELLS_PER_CIRCLE = 4


def uses_index(scenario: Scenario) -> bool:
    """Whether the envs sense ``scenario`` through an :class:`ObstacleIndex`: a static scenario with groups,
    or with at least :data:`INDEX_MIN_CIRCLES` circles."""
    n = scenario.n_obstacles
    return (scenario.groups is not None or n >= INDEX_MIN_CIRCLES) and n > 0 and scenario.is_static


def _digest(centers: np.ndarray, radii: np.ndarray, groups: np.ndarray | None) -> str:
    h = hashlib.blake2b(digest_size=20)
    for arr in (centers, radii):
        h.update(np.ascontiguousarray(arr, dtype=np.float64).tobytes())
    h.update(b"-" if groups is None else np.ascontiguousarray(groups, dtype=np.int64).tobytes())
    return h.hexdigest()


class ObstacleIndex:
    """The bucket grid of a set of static circles (see the module's docstring).

    Args:
        centers: ``(n, 2)`` metres, ``n >= 1``; radii: ``(n,)``, each >= 0.
        groups: the obstacle id of each circle (``Scenario.groups``), or None (each circle its own).

    Attributes (read-only arrays):
        cx, cy, r: the circles, float64 ``(n,)``.
        gid: each circle's obstacle as a rank ``0..G-1`` (increasing with the ids), int64 ``(n,)``.
        group_ids: the ids of the ranks, ``(G,)``.
        items: the circle indices cell after cell, increasing within a cell, int64 ``(n,)``;
        packed: the circles' ``x, y, r`` in the order of ``items`` (rows of a float64 ``(3, n)``), so that the
            circles of a row of cells lie side by side;
        cell_start: ``items[cell_start[c]:cell_start[c + 1]]`` are the circles of cell ``c = j * nx + i``
            (column ``i``, row ``j``), int64 ``(nx * ny + 1,)``.
        x0, y0: the lower-left corner of cell (0, 0); cell: the side of a cell; rmax: the largest radius;
        nx, ny: the grid's columns and rows; n: the circles; n_groups: ``G``.
        digest: a digest of the circles and groups (the cache's key).
    """

    def __init__(self, centers: Any, radii: Any, groups: Any = None) -> None:
        c = np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 2)
        r = np.ascontiguousarray(radii, dtype=np.float64).reshape(-1)
        n = len(r)
        if n == 0 or c.shape[0] != n:
            raise ValueError(
                f"an ObstacleIndex needs n >= 1 centres and as many radii, got {c.shape} and {r.shape}"
            )
        if groups is None:
            ids, gid = np.arange(n, dtype=np.int64), np.arange(n, dtype=np.int64)
        else:
            ids, gid = np.unique(np.asarray(groups, dtype=np.int64), return_inverse=True)
            gid = gid.astype(np.int64).reshape(n)
        self.digest = _digest(c, r, None if groups is None else np.asarray(groups))
        self.n = n
        self.n_groups = int(len(ids))
        self.cx = np.ascontiguousarray(c[:, 0])
        self.cy = np.ascontiguousarray(c[:, 1])
        self.r = r.copy()
        self.gid = np.ascontiguousarray(gid)
        self.group_ids = ids
        self.rmax = float(r.max())
        x0, y0 = float(self.cx.min()), float(self.cy.min())
        w, h = float(self.cx.max()) - x0, float(self.cy.max()) - y0
        # about two circles a cell over the circles' box, at least twice the largest radius, and at most
        # _CELLS_PER_CIRCLE cells per circle (a long thin row of circles)
        cell = max(2.0 * self.rmax, math.sqrt(2.0 * w * h / n), max(w, h) / (_CELLS_PER_CIRCLE * n), 1e-3)
        while (math.floor(w / cell) + 1) * (math.floor(h / cell) + 1) > _CELLS_PER_CIRCLE * n + 16:
            cell *= 1.25
        self.cell = cell
        self.x0, self.y0 = x0, y0
        self.nx = int(math.floor(w / cell)) + 1
        self.ny = int(math.floor(h / cell)) + 1
        ci = np.clip(np.floor((self.cx - x0) / cell).astype(np.int64), 0, self.nx - 1)
        cj = np.clip(np.floor((self.cy - y0) / cell).astype(np.int64), 0, self.ny - 1)
        cells = cj * self.nx + ci
        self.items = np.argsort(cells, kind="stable").astype(np.int64)  # by cell, then by index
        counts = np.bincount(cells, minlength=self.nx * self.ny)
        self.cell_start = np.concatenate(([0], np.cumsum(counts))).astype(np.int64)
        self.packed = np.stack([self.cx[self.items], self.cy[self.items], self.r[self.items]])
        for arr in (
            self.cx,
            self.cy,
            self.r,
            self.gid,
            self.group_ids,
            self.items,
            self.packed,
            self.cell_start,
        ):
            arr.setflags(write=False)
        self._params = np.array([x0, y0, cell, self.rmax])
        self._ints = np.array([self.nx, self.ny], dtype=np.int64)

    def __repr__(self) -> str:
        return (
            f"ObstacleIndex({self.n} circles, {self.n_groups} obstacles, {self.nx} x {self.ny} cells of "
            f"{self.cell:.3g} m)"
        )

    def near(self, x: float, y: float, d: float) -> np.ndarray:
        """The circles whose surface lies closer than ``d`` to ``(x, y)`` (``|q - c| - r < d``, computed as
        :func:`vo_gym.sim.sensing.exact_geometry` computes it), in increasing index order (int64)."""
        out = np.empty(self.n, dtype=np.int64)
        k = _near_kernel(
            float(x), float(y), float(d), self.cx, self.cy, self.r, self.items, self.cell_start,
            self._params, self._ints, out,
        )  # fmt: skip
        return np.sort(out[:k])

    def near_batch(self, px: np.ndarray, py: np.ndarray, d: float) -> list[np.ndarray]:
        """:meth:`near` for each point ``(px[i], py[i])``: a list of index arrays."""
        return [self.near(x, y, d) for x, y in zip(np.asarray(px).tolist(), np.asarray(py).tolist())]


@njit()
def _near_kernel(x, y, d, cx, cy, r, items, cell_start, par, ints, out):  # pragma: no cover - compiled
    """The circles with ``sqrt(a * a + b * b) - r < d`` (``a, b = x - c``) into ``out``; returns how many
    (in cell order: the caller sorts them)."""
    x0, y0, cell, rmax = par[0], par[1], par[2], par[3]
    nx, ny = ints[0], ints[1]
    reach = d + rmax
    if not reach > 0.0:
        return 0
    lo_i = max(int(math.floor((x - reach - x0) / cell)), 0)
    hi_i = min(int(math.floor((x + reach - x0) / cell)), nx - 1)
    lo_j = max(int(math.floor((y - reach - y0) / cell)), 0)
    hi_j = min(int(math.floor((y + reach - y0) / cell)), ny - 1)
    k = 0
    for j in range(lo_j, hi_j + 1):
        for i in range(lo_i, hi_i + 1):
            c = j * nx + i
            for s in range(cell_start[c], cell_start[c + 1]):
                q = items[s]
                a = x - cx[q]
                b = y - cy[q]
                if math.sqrt(a * a + b * b) - r[q] < d:
                    out[k] = q
                    k += 1
    return k


_cache: OrderedDict[str, ObstacleIndex] = OrderedDict()


def index_for(scenario: Scenario) -> ObstacleIndex:
    """The :class:`ObstacleIndex` of ``scenario``'s circles and groups, from the per-process cache (built on
    the first request; at most :data:`CACHE_SIZE` kept, the least recently used dropped)."""
    key = _digest(scenario.centers, scenario.radii, scenario.groups)
    index = _cache.get(key)
    if index is None:
        index = ObstacleIndex(scenario.centers, scenario.radii, scenario.groups)
        _cache[key] = index
        while len(_cache) > CACHE_SIZE:
            _cache.popitem(last=False)
    else:
        _cache.move_to_end(key)
    return index


class IndexAtlas:
    """Several :class:`ObstacleIndex` concatenated, for kernels that sense robots on different scenarios in
    one call: circle arrays (``cx, cy, r, gid``) and cell arrays (``items``, ``packed``, ``cell_start``) one
    index after the other, and per index ``fpar`` (``x0, y0, cell, rmax``) and ``ipar`` (the offsets of its
    circles and its cells, ``nx``, ``ny``, its number of obstacles, its number of circles). :meth:`slot` adds
    an index (once) and returns its row; the arrays are rebuilt when one is added (rarely: once per distinct
    scenario)."""

    def __init__(self) -> None:
        self._slots: dict[str, int] = {}
        self.indices: list[ObstacleIndex] = []
        self._rebuild()

    def __len__(self) -> int:
        return len(self.indices)

    def slot(self, index: ObstacleIndex) -> int:
        """The row of ``index`` (added if new)."""
        s = self._slots.get(index.digest)
        if s is None:
            s = self._slots[index.digest] = len(self.indices)
            self.indices.append(index)
            self._rebuild()
        return s

    def _rebuild(self) -> None:
        ix = self.indices
        cat = lambda name, dtype: (  # noqa: E731
            np.concatenate([getattr(i, name) for i in ix]).astype(dtype) if ix else np.zeros(0, dtype)
        )
        self.cx, self.cy, self.r = cat("cx", np.float64), cat("cy", np.float64), cat("r", np.float64)
        self.gid, self.items = cat("gid", np.int64), cat("items", np.int64)
        self.cell_start = cat("cell_start", np.int64)
        self.packed = np.concatenate([i.packed for i in ix], axis=1) if ix else np.zeros((3, 0))
        self.fpar = np.array([[i.x0, i.y0, i.cell, i.rmax] for i in ix], dtype=np.float64).reshape(-1, 4)
        ipar = np.zeros((len(ix), 6), dtype=np.int64)
        circ = cells = 0
        for k, i in enumerate(ix):
            ipar[k] = (circ, cells, i.nx, i.ny, i.n_groups, i.n)
            circ += i.n
            cells += len(i.cell_start)
        self.ipar = ipar
        self.max_groups = max((i.n_groups for i in ix), default=0)
        self.max_circles = max((i.n for i in ix), default=0)


_TINY = float(np.finfo(np.float64).tiny)


def swept_hits(
    atlas: IndexAtlas,
    slots: np.ndarray,
    px: np.ndarray,
    py: np.ndarray,
    tx: np.ndarray,
    ty: np.ndarray,
    grow: float,
    reach: float,
) -> np.ndarray:
    """For ``m`` robots, robot ``q`` moving from ``(px[q], py[q])`` to ``(tx[q], ty[q])`` among the static
    circles of row ``slots[q]`` of ``atlas``: whether the move passes closer than ``r + grow`` to a circle's
    centre (:func:`vo_gym.core.geometry.segment_hits_circle`'s test, in its operations), among the circles
    whose surface lies within ``reach`` of the start (no other can be hit when ``reach >= grow + |move|``)."""
    out = np.zeros(len(px), dtype=bool)
    if len(px):
        _swept_kernel(
            np.ascontiguousarray(px, dtype=np.float64), np.ascontiguousarray(py, dtype=np.float64),
            np.ascontiguousarray(tx, dtype=np.float64), np.ascontiguousarray(ty, dtype=np.float64),
            np.ascontiguousarray(slots, dtype=np.int64), float(grow), float(reach), _TINY,
            atlas.cx, atlas.cy, atlas.r, atlas.items, atlas.cell_start, atlas.fpar, atlas.ipar, out,
        )  # fmt: skip
    return out


@njit()
def _swept_kernel(
    px, py, tx, ty, slots, grow, d, tiny, cx, cy, r, items, cell_start, fpar, ipar, out
):  # pragma: no cover
    """:func:`swept_hits`."""
    for q in range(px.shape[0]):
        s = slots[q]
        coff, celloff, nx, ny = ipar[s, 0], ipar[s, 1], ipar[s, 2], ipar[s, 3]
        x0, y0, cell, rmax = fpar[s, 0], fpar[s, 1], fpar[s, 2], fpar[s, 3]
        x = px[q]
        y = py[q]
        wx = tx[q] - x
        wy = ty[q] - y
        ww = wx * wx + wy * wy
        den = -(ww if ww >= tiny else tiny)
        span = d + rmax
        lo_i = max(int(math.floor((x - span - x0) / cell)), 0)
        hi_i = min(int(math.floor((x + span - x0) / cell)), nx - 1)
        lo_j = max(int(math.floor((y - span - y0) / cell)), 0)
        hi_j = min(int(math.floor((y + span - y0) / cell)), ny - 1)
        hit = False
        for j in range(lo_j, hi_j + 1):
            for i in range(lo_i, hi_i + 1):
                c = celloff + j * nx + i
                for p in range(cell_start[c], cell_start[c + 1]):
                    g = coff + items[coff + p]
                    ex = x - cx[g]
                    ey = y - cy[g]
                    if math.sqrt(ex * ex + ey * ey) - r[g] >= d:
                        continue
                    sv = ex * wx + ey * wy
                    sv /= den
                    sv = sv if sv > 0.0 else 0.0
                    sv = sv if sv < 1.0 else 1.0
                    qx = ex + sv * wx
                    qy = ey + sv * wy
                    reach = r[g] + grow
                    if qx * qx + qy * qy < reach * reach:
                        hit = True
                        break
                if hit:
                    break
            if hit:
                break
        out[q] = hit
