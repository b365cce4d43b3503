"""A spatial index of a scenario's circles: what the planner reads at a point, so that far circles cost
nothing.

The planner needs, at each point ``q`` of a path, (a) every circle within ``reach`` of ``q`` (its repulsion
(3.2) acts within ``rho0``, a contact can happen within ``R_r + step``), and (b) the exact distance to the
nearest circle, however far (the virtual obstacle's (3.4), the fitness's (3.5) and its closest approach).
:class:`CircleIndex` is a uniform grid of square buckets over the circles' extent; bucket ``b`` lists, in
increasing circle order:

- every circle ``i`` whose surface may lie within ``reach`` of a point of the bucket: ``L_i <= reach``
  with ``L_i = dist(bucket, c_i) - r_i``, the smallest ``rho_i`` over the bucket;
- every circle that may be the nearest at a point of the bucket: ``L_i <= U`` with ``U = min_j H_j``,
  ``H_j = maxdist(bucket, c_j) - r_j``, the largest ``rho_j`` over the bucket (the nearest circle at a
  point ``q`` has ``rho(q) <= H_j`` for every ``j``, and ``rho(q) >= L``).

Both with a tolerance of :data:`TOLERANCE` metres, so that rounding cannot drop a circle. Far from the
circles the second set is a thin shell of candidates; near them the first set holds it. Outside the grid,
which reaches ``reach`` (plus :data:`PAD`) beyond every circle, no circle is within ``reach``: a point there
only needs the nearest distance, which :meth:`CircleIndex.buckets` flags for the caller to compute over
every circle.

The lists are stored flat (CSR), each followed by one entry of the sentinel ``n`` (a circle at
:data:`FAR` of radius 0, beyond every path), so that a padded block of ``K`` entries per point is one
gather: positions ``min(start + j, stop)``. Built with SciPy's KD-tree in bounded memory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["CircleIndex", "build_index", "TOLERANCE", "PAD", "FAR", "MAX_BUCKETS", "ENTRY_BYTES"]

#: Circles within this much (metres) beyond a bound are kept (rounding of the distances).
TOLERANCE: float = 1e-9
#: How far (metres) the grid reaches beyond ``reach`` around the circles, the start and the goal.
PAD: float = 1.0
#: The sentinel's coordinates: far beyond every point a path reaches (and its squares finite).
FAR: float = 1e100
#: The most buckets of one index (the bucket is enlarged beyond it).
MAX_BUCKETS: int = 1_000_000
#: The memory of one candidate while an index is built (bytes): its Python int in the KD-tree's lists, its
#: id, bucket and two distances in numpy arrays, and their temporaries.
ENTRY_BYTES: float = 160.0


@dataclass(frozen=True, eq=False)
class CircleIndex:
    """Buckets of circles on a uniform grid (see the module's docstring).

    Attributes:
        origin: ``(x, y)`` of the lower-left corner of bucket (0, 0).
        cell: the buckets' side, metres.
        shape: ``(ny, nx)`` buckets; bucket ``(row, col)`` is number ``row * nx + col``.
        start, stop: bucket ``b`` lists ``flat[start[b]:stop[b]]``, and ``flat[stop[b]]`` is the sentinel;
            one more bucket at the end, number ``ny * nx``, is empty (for points outside the grid).
        flat: the circle numbers, int64, with sentinel entries ``n``.
        n: the number of circles.
        reach: the distance within which every circle is listed.
        width: the longest list (entries, the sentinel not counted).
    """

    origin: tuple[float, float]
    cell: float
    shape: tuple[int, int]
    start: np.ndarray
    stop: np.ndarray
    flat: np.ndarray
    n: int
    reach: float
    width: int

    @property
    def nbytes(self) -> int:
        return int(self.start.nbytes + self.stop.nbytes + self.flat.nbytes)

    def buckets(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The bucket of each point, and a mask of the points off the grid (their bucket: the empty one)."""
        ny, nx = self.shape
        fx = (np.asarray(x) - self.origin[0]) * (1.0 / self.cell)
        fy = (np.asarray(y) - self.origin[1]) * (1.0 / self.cell)
        out = ~((fx >= 0) & (fx < nx) & (fy >= 0) & (fy < ny))
        col = np.clip(fx, 0, nx - 1).astype(np.int64)
        row = np.clip(fy, 0, ny - 1).astype(np.int64)
        b = row * nx + col
        b[out] = ny * nx
        return b, out


def _rect_distances(cx, cy, x0, y0, cell) -> tuple[np.ndarray, np.ndarray]:
    """The smallest and largest distance from the points ``(cx, cy)`` to the squares
    ``[x0, x0 + cell] x [y0, y0 + cell]``."""
    x1, y1 = x0 + cell, y0 + cell
    dx = np.maximum(np.maximum(x0 - cx, cx - x1), 0.0)
    dy = np.maximum(np.maximum(y0 - cy, cy - y1), 0.0)
    fx = np.maximum(np.abs(cx - x0), np.abs(cx - x1))
    fy = np.maximum(np.abs(cy - y0), np.abs(cy - y1))
    return np.hypot(dx, dy), np.hypot(fx, fy)


def build_index(
    centers: np.ndarray,
    radii: np.ndarray,
    reach: float,
    *,
    points: np.ndarray | None = None,
    cell: float | None = None,
    pad: float = PAD,
    max_bytes: float | None = None,
) -> CircleIndex:
    """The index of ``n >= 1`` circles for ``reach`` (metres, > 0; see the module's docstring).

    Args:
        centers, radii: the circles, ``(n, 2)`` and ``(n,)``.
        reach: every circle whose surface lies within ``reach`` of a point is listed at it.
        points: more points the grid covers (the start and goal), ``(k, 2)``.
        cell: the buckets' side (default ``reach / 2``, enlarged to keep at most :data:`MAX_BUCKETS`).
        pad: how far beyond ``reach`` the grid extends around the circles and ``points``.
        max_bytes: refuse (one line) an index whose construction would need more memory than this (bytes;
            ``None``: no cap), counted before the lists are gathered (about :data:`ENTRY_BYTES` per entry of
            a bucket's candidates): the planner passes its ``WorkLimits.max_bytes``.
    """
    from scipy.spatial import cKDTree

    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    n = len(radii)
    if n == 0:
        raise ValueError("build_index needs at least one circle")
    reach = float(reach)
    if not (math.isfinite(reach) and reach > 0):
        raise ValueError(f"reach must be finite and > 0, got {reach!r}")
    lo = (centers - radii[:, None]).min(axis=0)
    hi = (centers + radii[:, None]).max(axis=0)
    if points is not None and len(points):
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        lo, hi = np.minimum(lo, p.min(axis=0)), np.maximum(hi, p.max(axis=0))
    lo = lo - (reach + pad)
    hi = hi + (reach + pad)
    h = float(cell) if cell is not None else 0.5 * reach
    span = hi - lo
    while (math.ceil(span[0] / h) * math.ceil(span[1] / h)) > MAX_BUCKETS:
        h *= 1.5
    nx, ny = max(1, math.ceil(span[0] / h)), max(1, math.ceil(span[1] / h))
    nb = nx * ny
    rows, cols = np.divmod(np.arange(nb), nx)
    x0 = lo[0] + cols * h
    y0 = lo[1] + rows * h
    half = 0.5 * math.sqrt(2.0) * h
    tree = cKDTree(centers)
    mid = np.column_stack((x0 + 0.5 * h, y0 + 0.5 * h))
    dnear, inear = tree.query(mid)
    # an upper bound of U (the nearest circle's largest distance over the bucket), then every circle that
    # can be listed lies within this of the bucket's centre
    u_bound = dnear + half - radii[inear]
    r_max = float(radii.max())
    radius = np.maximum(reach, u_bound) + half + r_max + 2 * TOLERANCE
    if max_bytes is not None and float(nb) * n * ENTRY_BYTES > max_bytes:
        # the candidates counted before they are gathered (a count costs no memory)
        total = int(np.sum(tree.query_ball_point(mid, radius, return_length=True)))
        need = total * ENTRY_BYTES + nb * 64.0
        if need > max_bytes:
            raise ValueError(
                f"the spatial index of {n} circles would gather {total} candidates over {nb} buckets, about "
                f"{need / 2**30:.3g} GiB, beyond the cap of {max_bytes / 2**30:.3g} GiB; pass "
                "limits=WorkLimits(max_bytes=...) to rollout to go beyond it"
            )
    lists = tree.query_ball_point(mid, radius, return_sorted=True)
    counts = np.fromiter((len(v) for v in lists), dtype=np.int64, count=nb)
    ids = np.fromiter((i for v in lists for i in v), dtype=np.int64, count=int(counts.sum()))
    owner = np.repeat(np.arange(nb), counts)
    low, high = _rect_distances(centers[ids, 0], centers[ids, 1], x0[owner], y0[owner], h)
    low -= radii[ids]
    high -= radii[ids]
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    nonempty = counts > 0
    u = np.full(nb, np.inf)
    u[nonempty] = np.minimum.reduceat(high, starts[nonempty])
    keep = (low <= reach + TOLERANCE) | (low <= u[owner] + TOLERANCE)
    kept = np.bincount(owner[keep], minlength=nb)
    # CSR with a sentinel entry after each list, and the empty bucket at the end
    stride = kept + 1
    start = np.zeros(nb + 1, dtype=np.int64)
    start[1:] = np.cumsum(stride)
    flat = np.full(int(start[-1]) + 1, n, dtype=np.int64)
    dest = start[owner[keep]] + (
        np.cumsum(keep)[keep] - 1 - np.concatenate(([0], np.cumsum(kept)))[owner[keep]]
    )
    flat[dest] = ids[keep]
    stop = start[:-1] + kept
    start_all = np.concatenate((start[:-1], [start[-1]]))
    stop_all = np.concatenate((stop, [start[-1]]))
    for arr in (start_all, stop_all, flat):
        arr.setflags(write=False)
    return CircleIndex(
        origin=(float(lo[0]), float(lo[1])),
        cell=h,
        shape=(ny, nx),
        start=start_all,
        stop=stop_all,
        flat=flat,
        n=n,
        reach=reach,
        width=int(kept.max()) if nb else 0,
    )
