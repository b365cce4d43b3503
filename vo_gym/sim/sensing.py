"""Sensing: what the robot knows of the obstacles around it.

Two sensors, both at the robot centre ``(px, py)``, for circular obstacles (centre, radius ``r >= 0``;
the paper's obstacles are points, ``r = 0``):

- :func:`exact_geometry` (``sensing="exact"``): the true distances ``rho_i = |q - c_i| - r_i`` and the
  unit vectors from each centre towards the robot, computed with the floating-point operations of
  the core planner (:func:`vo_gym.core.planner.rollout`), so that the pymunk world and the planner trace
  the same path bit for bit.
- :class:`Lidar` (``sensing="lidar"``, the default): a planar laser scanner of ``n_beams`` beams.

The laser model
---------------
Beam ``k`` points at the world-frame angle ``theta_k = 2 pi k / n_beams`` (the robot is a disc that
never rotates, so a scanner fixed to it keeps its orientation) and has a divergence equal to the
angular resolution: it covers the sector ``[theta_k - w/2, theta_k + w/2]``, ``w = 2 pi / n_beams``,
so that the beams tile the full circle with no gap. A beam returns its first echo, the distance to
the nearest surface point inside its sector, up to ``max_range`` (``max_range`` means no return).
Consequences:

- Every obstacle within range is seen by the beam whose sector contains its centre direction
  (unless a nearer surface in that sector hides it), at its true distance ``|q - c| - r``: the nearest
  point of a circle lies in the direction of its centre. Points (``r = 0``) need no special rule:
  they are seen like any other obstacle, at their distance, by one beam (two on a sector boundary).
- The obstacle distances of the field (``rho_i``) are what the beams measure: for each obstacle the
  smallest return among the beams whose first echo is that obstacle; its direction (``grad rho_i``)
  is the opposite of that beam's axis, at most ``w/2`` off the true one (2 degrees with the default 90
  beams). An obstacle hidden at its centre direction is measured by its nearest unhidden sector;
  one hidden everywhere, or beyond ``max_range``, is absent from the field.
- The returns are the limit of many thin rays per sector: :func:`pymunk_scan` casts such rays with
  pymunk's segment queries, and the tests compare the two.

Walls. The arena's walls (if it has bounds) end the beams and appear in the scan, but they are not
obstacles of the potential field (docs/model.md's obstacles are circles): they never give a ``rho``.

Speed. A scan is the envs' hot path. :meth:`Lidar.scan_batch` is the one kernel, for a batch of
robots (each among its own obstacles): the single env calls it with a batch of one
(:meth:`Lidar.sense`), the native vector env with all its robots. Its body, ``_scan_kernel``, is
compiled with numba (``@njit(cache=True)``), which removes numpy's per-call overhead at a batch of
one: per robot and obstacle in range, only the sectors within its angular half-width of its centre
direction are computed, in loops. The first call ever compiles it (about 1.5 s) and writes the
machine code to numba's cache (``__pycache__`` beside this file, or ``NUMBA_CACHE_DIR``); each new
process then loads it on its first call (about 0.4 s, numba's start-up included).

Lengths are in metres, angles in radians.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numba import njit

from vo_gym.core.config import check_real

__all__ = [
    "Lidar",
    "LidarReading",
    "exact_geometry",
    "exact_directions",
    "exact_geometry_batch",
    "exact_directions_batch",
    "pymunk_scan",
]

_BIG = 1e12  # "no wall in this sector": a range far beyond any max_range, never inf nor NaN


def exact_geometry(
    px: float, py: float, cx: Sequence[float], cy: Sequence[float], radii: Sequence[float]
) -> tuple[list[float], list[float], list[float], list[float]]:
    """The true geometry of the obstacles seen from ``(px, py)``.

    Returns lists ``(ex, ey, dist, rho)``: ``e = q - c`` (from the centres to the robot),
    ``dist = |e|`` and ``rho = dist - r`` (negative inside an obstacle). The operations are the core
    planner's (``sqrt(ex * ex + ey * ey)``), so the results are bit-identical to it.
    """
    sqrt = math.sqrt
    ex = [px - x for x in cx]
    ey = [py - y for y in cy]
    dist = [sqrt(a * a + b * b) for a, b in zip(ex, ey)]
    rho = [d - r for d, r in zip(dist, radii)]
    return ex, ey, dist, rho


def exact_directions(
    ex: Sequence[float], ey: Sequence[float], dist: Sequence[float]
) -> tuple[list[float], list[float]]:
    """Unit vectors from the obstacle centres towards the robot (zero where the robot is on a centre).

    ``e * (1 / |e|)``, as the core planner computes them.
    """
    ux, uy = [], []
    for a, b, d in zip(ex, ey, dist):
        inv = 1.0 / d if d > 0 else 0.0
        ux.append(a * inv)
        uy.append(b * inv)
    return ux, uy


def exact_geometry_batch(
    px: np.ndarray, py: np.ndarray, cx: np.ndarray, cy: np.ndarray, radii: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`exact_geometry` of ``m`` robots at ``(px, py)`` (shape ``(m,)``) among their obstacles.

    ``cx, cy, radii`` have shape ``(m, n)`` (each robot its own obstacles); the results too, with
    the same floating-point operations as :func:`exact_geometry`.
    """
    ex = px[:, None] - cx
    ey = py[:, None] - cy
    dist = np.sqrt(ex * ex + ey * ey)
    return ex, ey, dist, dist - radii


def exact_directions_batch(
    ex: np.ndarray, ey: np.ndarray, dist: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`exact_directions` on arrays (any shape): ``e * (1 / |e|)``, zero where ``|e| = 0``."""
    with np.errstate(divide="ignore"):
        inv = np.where(dist > 0, 1.0 / dist, 0.0)
    return ex * inv, ey * inv


class LidarReading:
    """One scan.

    Attributes:
        ranges: the first echo of each beam in metres, shape ``(n_beams,)``; ``max_range`` where the
            beam returns nothing.
        obstacle_range: the sensed ``rho_i`` of each obstacle in metres (a list of length ``n``);
            ``inf`` for the obstacles that no beam sees.
        obstacle_beam: the beam that measured each obstacle (``-1`` when unseen).
    """

    __slots__ = ("ranges", "obstacle_range", "obstacle_beam")

    def __init__(self, ranges: np.ndarray, obstacle_range: list[float], obstacle_beam: list[int]) -> None:
        self.ranges = ranges
        self.obstacle_range = obstacle_range
        self.obstacle_beam = obstacle_beam

    @property
    def seen(self) -> np.ndarray:
        """Mask of the obstacles that some beam sees."""
        return np.asarray(self.obstacle_beam, dtype=np.intp) >= 0


class Lidar:
    """A planar laser scanner at the robot centre: ``n_beams`` beams tiling the full circle.

    Args:
        n_beams: number of beams (>= 4); beam ``k`` points at ``2 pi k / n_beams`` (world frame) and
            covers the sector of width ``2 pi / n_beams`` around it.
        max_range: the largest distance a beam returns, metres (> 0).

    See the module's docstring for the model.
    """

    def __init__(self, n_beams: int = 90, max_range: float = 4.0) -> None:
        n = check_real("lidar_beams", n_beams, positive=True, integer=True)
        if n < 4:
            raise ValueError(f"lidar_beams must be >= 4, got {n_beams!r}")
        self.n_beams = int(n)
        self.max_range = check_real("lidar_range", max_range, positive=True)
        self.width = 2.0 * math.pi / self.n_beams  #: angular width of a beam's sector, radians
        self._half = 0.5 * self.width
        self._per_rad = self.n_beams / (2.0 * math.pi)
        self._cos_half = math.cos(self._half)
        self._sin_half = math.sin(self._half)
        k = np.arange(self.n_beams)
        self.angles = k * self.width
        self.cos = np.cos(self.angles)
        self.sin = np.sin(self.angles)
        self._cos = self.cos.tolist()
        self._sin = self.sin.tolist()
        # for the walls: over each sector, the largest component of a unit vector along +x, -x, +y,
        # -y; a wall at perpendicular distance d ahead is at d / that (the nearest point of the wall
        # in the sector), or nowhere in the sector if it is <= 0
        lo = self.angles - self._half
        comps = []
        for axis in (0.0, math.pi, 0.5 * math.pi, -0.5 * math.pi):
            # the angle of the sector nearest to the axis direction
            off = np.mod(axis - lo + math.pi, 2 * math.pi) - math.pi  # axis relative to the sector start
            inside = (off >= 0) & (off <= self.width)
            best = np.where(inside, 0.0, np.minimum(np.abs(off), np.abs(off - self.width)))
            comps.append(np.cos(np.minimum(best, math.pi)))
        c = np.array(comps)
        inv = np.where(c > 1e-12, 1.0 / np.where(c > 1e-12, c, 1.0), _BIG)
        # a fifth row, times 1, clips the ranges to max_range in the same reduction
        self._inv_wall = np.vstack((inv, np.full(self.n_beams, self.max_range)))
        self._bounds: tuple[float, float, float, float] | None = None
        self._empty = [self.max_range] * self.n_beams
        self._kernel_args = (self.n_beams, float(self.max_range), self.cos, self.sin)
        self._kernel_args += (self._cos_half, self._sin_half, self._per_rad, self._half)

    def __repr__(self) -> str:
        return f"Lidar(n_beams={self.n_beams}, max_range={self.max_range})"

    # -- the arena ---------------------------------------------------------------------------------
    def set_walls(self, bounds: tuple[float, float, float, float] | None) -> None:
        """The arena's walls ``(xmin, ymin, xmax, ymax)`` (or None): set once per episode."""
        self._bounds = None if bounds is None else tuple(float(b) for b in bounds)  # type: ignore[assignment]

    def wall_ranges(self, px: float, py: float) -> list[float]:
        """Each beam's nearest wall point in metres, clipped to ``[0, max_range]``."""
        b = self._bounds
        if b is None:
            return list(self._empty)
        return self.wall_ranges_batch(np.array([px]), np.array([py]), np.array([b]))[0].tolist()

    def wall_ranges_batch(self, px: np.ndarray, py: np.ndarray, bounds: np.ndarray) -> np.ndarray:
        """:meth:`wall_ranges` of ``m`` robots at ``(px, py)`` (shape ``(m,)``), each in its arena.

        ``bounds`` has shape ``(m, 4)`` (rows ``xmin, ymin, xmax, ymax``; ``-inf, -inf, inf, inf``
        for a robot without walls). Returns the ranges, shape ``(m, n_beams)``, in ``[0, max_range]``.
        """
        # a wall at perpendicular distance d ahead is d / (the sector's largest component along it)
        # away (or nowhere in the sector); the fifth row of _inv_wall clips the ranges to max_range
        d = np.stack((bounds[:, 2] - px, px - bounds[:, 0], bounds[:, 3] - py, py - bounds[:, 1]), axis=1)
        np.maximum(d, 0.0, out=d)
        out = (self._inv_wall[:4] * d[:, :, None]).min(axis=1)
        return np.minimum(out, self._inv_wall[4], out=out)

    # -- the scan ----------------------------------------------------------------------------------
    def scan(
        self,
        ex: Sequence[float],
        ey: Sequence[float],
        dist: Sequence[float],
        rho: Sequence[float],
        radii: Sequence[float],
        walls: Sequence[float] | None = None,
    ) -> LidarReading:
        """Scan, given the obstacles' true geometry from :func:`exact_geometry`.

        The simulator knows the geometry; the reading is what the beams would measure of it.
        ``walls`` are the beams' wall ranges (:meth:`wall_ranges`), or none.
        """
        return self.sense(ex, ey, dist, rho, radii, walls)[0]

    def sense(
        self,
        ex: Sequence[float],
        ey: Sequence[float],
        dist: Sequence[float],
        rho: Sequence[float],
        radii: Sequence[float],
        walls: Sequence[float] | None = None,
    ) -> tuple[LidarReading, list[float], list[float], list[float]]:
        """Scan, then return ``(reading, rho, ux, uy)`` of the seen obstacles (the controller's input).

        One robot: :meth:`scan_batch` with a batch of one.
        """
        g = np.array((ex, ey, dist, rho, radii), dtype=np.float64).reshape(5, 1, len(rho))
        ranges, ob_range, ob_beam = self.scan_batch(
            g[0], g[1], g[2], g[3], g[4], None if walls is None else np.array(walls, dtype=np.float64).reshape(1, -1)
        )
        obr = ob_range[0].tolist()
        obb = ob_beam[0].tolist()
        srho, ux, uy = [], [], []
        cos, sin = self._cos, self._sin
        for v, k in zip(obr, obb):
            if k >= 0:
                srho.append(v)
                ux.append(-cos[k])
                uy.append(-sin[k])
        return LidarReading(ranges[0], obr, obb), srho, ux, uy

    def directions(self, ob_beam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors from the sensed obstacles towards the robot: minus their beams' axes (0 if unseen)."""
        seen = ob_beam >= 0
        k = np.where(seen, ob_beam, 0)
        return np.where(seen, -self.cos[k], 0.0), np.where(seen, -self.sin[k], 0.0)

    def scan_batch(
        self,
        ex: np.ndarray,
        ey: np.ndarray,
        dist: np.ndarray,
        rho: np.ndarray,
        radii: np.ndarray,
        walls: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The scan of ``m`` robots at once: the one kernel of the laser model (the module's docstring).

        Args:
            ex, ey, dist, rho: the true geometry of :func:`exact_geometry_batch`, shape ``(m, n)``
                (robot major); an obstacle slot with ``rho = inf`` is absent (padding).
            radii: the obstacles' radii, shape ``(m, n)``.
            walls: the beams' wall ranges (:meth:`wall_ranges_batch`), shape ``(m, n_beams)``, or None.

        Returns ``(ranges, obstacle_range, obstacle_beam)``: the first echo of each beam ``(m,
        n_beams)``, the sensed ``rho_i`` of each obstacle ``(m, n)`` (``inf`` if unseen) and the beam
        that measured it (``-1`` if unseen). Only the sectors that each obstacle meets are computed
        (in ``_scan_kernel``, compiled by numba; the inputs are converted to C-ordered float64).
        """
        m = rho.shape[0]
        if walls is None:
            scan = np.full((m, self.n_beams), self.max_range)
        else:
            scan = np.array(walls, dtype=np.float64).reshape(m, self.n_beams)
        f, f8 = np.ascontiguousarray, np.float64
        ob_range, ob_beam = _scan_kernel(
            f(ex, f8), f(ey, f8), f(dist, f8), f(rho, f8), f(radii, f8), scan, *self._kernel_args
        )
        return scan, ob_range, ob_beam


@njit(cache=True)
def _scan_kernel(
    ex, ey, dist, rho, radii, scan, n_beams, max_range, cos, sin, cos_half, sin_half, per_rad, half
):  # pragma: no cover - compiled (numba); its results are tested through Lidar.scan_batch
    """The laser model (the module's docstring) of ``m`` robots; ``scan`` holds the walls' ranges and
    receives the first echoes. Returns ``(obstacle_range, obstacle_beam)``.

    Per robot: the sectors that each obstacle in range meets get the first hit of its circle along
    the sector's nearest edge (the central sector, which holds the centre direction, its ``rho``);
    then an obstacle is seen by its central sector if it is the first echo there, else by the sector
    of its smallest return among those where it is the first echo (ties: the last, on the +1 side).
    """
    m, n = rho.shape
    ob_range = np.full((m, n), np.inf)
    ob_beam = np.full((m, n), -1, dtype=np.intp)
    k0s = np.empty(n, dtype=np.intp)
    k1s = np.empty(n, dtype=np.intp)
    kcs = np.empty(n, dtype=np.intp)
    hit = np.empty(n, dtype=np.bool_)  # in range: on the scan
    for q in range(m):
        inside = -1
        for i in range(n):
            if rho[q, i] <= 0.0:
                inside = i
                break
        if inside >= 0:
            # a sensor inside an obstacle: every beam reads 0 and only that obstacle (the first) is seen
            for k in range(n_beams):
                scan[q, k] = 0.0
            phi = math.atan2(-ey[q, inside], -ex[q, inside])
            ob_range[q, inside] = 0.0
            ob_beam[q, inside] = int(np.rint(phi * per_rad)) % n_beams
            continue
        # the first echoes: each obstacle in range on the sectors it meets
        for i in range(n):
            rh = rho[q, i]
            hit[i] = False
            if not (rh < max_range):  # out of range (or padding: inf)
                continue
            gx = -ex[q, i]  # from the robot to the centre
            gy = -ey[q, i]
            r = radii[q, i]
            t = math.atan2(gy, gx) * per_rad
            kc = int(np.rint(t))  # the central sector
            # the sectors closer than asin(r / d) + w / 2 to the centre direction meet the circle
            a = (math.asin(r / dist[q, i]) + half) * per_rad
            k0 = int(math.ceil(t - a))
            k1 = int(math.floor(t + a))
            k0s[i], k1s[i], kcs[i] = k0, k1, kc
            hit[i] = True
            for k in range(k0, k1 + 1):
                kk = k % n_beams
                v = _sector_hit(gx, gy, r, rh, kc, k, kk, cos, sin, cos_half, sin_half)
                if v < scan[q, kk]:
                    scan[q, kk] = v
        # who is seen: the first echo at its centre direction, else at its smallest first echo
        for i in range(n):
            if not hit[i]:
                continue
            kc = kcs[i]
            rh = rho[q, i]
            kcn = kc % n_beams
            if rh <= scan[q, kcn]:
                ob_range[q, i] = rh
                ob_beam[q, i] = kcn
                continue
            gx = -ex[q, i]
            gy = -ey[q, i]
            r = radii[q, i]
            best = np.inf
            kb = -1
            for k in range(k0s[i], k1s[i] + 1):
                kk = k % n_beams
                v = _sector_hit(gx, gy, r, rh, kc, k, kk, cos, sin, cos_half, sin_half)
                if v <= scan[q, kk] and v <= best:
                    best = v
                    kb = kk
            if best < np.inf:
                ob_range[q, i] = best
                ob_beam[q, i] = kb
    return ob_range, ob_beam


@njit(cache=True, inline="always")
def _sector_hit(gx, gy, r, rh, kc, k, kk, cos, sin, cos_half, sin_half):  # pragma: no cover - compiled
    """The first hit of the circle (centre ``g`` from the robot, radius ``r``) in sector ``kk``: ``rh``
    in the central sector ``kc``, else along the sector's nearest edge (``inf`` if that edge misses)."""
    if k == kc:
        return rh
    cb = cos[kk]
    sb = sin[kk]
    # with alpha the angle from the centre direction to the axis and de = |alpha| - w/2 the angle to
    # the sector's nearest edge: d cos(alpha), d sin|alpha|, then d sin(de) and d cos(de)
    dca = cb * gx + sb * gy
    dsa = abs(sb * gx - cb * gy)
    sd = dsa * cos_half - dca * sin_half
    dc = dca * cos_half + dsa * sin_half
    h = r * r - sd * sd
    if h < 0.0:
        return np.inf
    return dc - math.sqrt(h)


def pymunk_scan(
    space: Any, px: float, py: float, lidar: Lidar, rays_per_beam: int = 1, shape_filter: Any = None
) -> np.ndarray:
    """The beams cast with pymunk's segment queries, ``rays_per_beam`` thin rays across each sector.

    Each beam's value is the smallest first hit among its rays (``lidar.max_range`` if none); the
    rays are spread evenly over the sector, edges included (one ray: the axis). As the number of
    rays grows this tends to :meth:`Lidar.scan`'s value from above. Slow (one query per ray): for
    checks. Shapes that ``shape_filter`` rejects are ignored; the robot's own shape must be filtered
    out, for example with ``pymunk.ShapeFilter(group=...)`` of the robot's group.
    """
    import pymunk

    flt = shape_filter if shape_filter is not None else pymunk.ShapeFilter()
    R = lidar.max_range
    out = np.full(lidar.n_beams, R)
    m = int(rays_per_beam)
    offsets = [0.0] if m <= 1 else list(np.linspace(-0.5 * lidar.width, 0.5 * lidar.width, m))
    for k in range(lidar.n_beams):
        best = R
        for off in offsets:
            ang = float(lidar.angles[k]) + off
            end = (px + R * math.cos(ang), py + R * math.sin(ang))
            hit = space.segment_query_first((px, py), end, 0.0, flt)
            if hit is not None:
                best = min(best, hit.alpha * R)
        out[k] = best
    return out
