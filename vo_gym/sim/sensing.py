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

Speed. A scan is the env's hot path. It runs on Python floats: per obstacle only the sectors
within its angular half-width of its centre direction are computed, and the work is a few dozen
arithmetic operations per obstacle, where numpy's per-call overhead would cost ten times as much
for arrays of ten obstacles. The walls, a fixed cost per beam, use numpy.

Lengths are in metres, angles in radians.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from vo_gym.core.config import check_real

__all__ = ["Lidar", "LidarReading", "exact_geometry", "exact_directions", "pymunk_scan"]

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
        xmin, ymin, xmax, ymax = b
        d = np.array(
            (
                (max(xmax - px, 0.0),),
                (max(px - xmin, 0.0),),
                (max(ymax - py, 0.0),),
                (max(py - ymin, 0.0),),
                (1.0,),
            )
        )
        return np.minimum.reduce(self._inv_wall * d, axis=0).tolist()

    # -- the scan ----------------------------------------------------------------------------------
    def scan(
        self,
        ex: Sequence[float],
        ey: Sequence[float],
        dist: Sequence[float],
        rho: Sequence[float],
        radii: Sequence[float],
        walls: list[float] | None = None,
    ) -> LidarReading:
        """Scan, given the obstacles' true geometry from :func:`exact_geometry`.

        The simulator knows the geometry; the reading is what the beams would measure of it.
        ``walls`` are the beams' wall ranges (:meth:`wall_ranges`, a list this call may modify), or none.
        """
        return self._scan(ex, ey, dist, rho, radii, walls)[0]

    def sense(
        self,
        ex: Sequence[float],
        ey: Sequence[float],
        dist: Sequence[float],
        rho: Sequence[float],
        radii: Sequence[float],
        walls: list[float] | None = None,
    ) -> tuple[LidarReading, list[float], list[float], list[float]]:
        """Scan, then return ``(reading, rho, ux, uy)`` of the seen obstacles (the controller's input)."""
        return self._scan(ex, ey, dist, rho, radii, walls)

    def _scan(
        self,
        ex: Sequence[float],
        ey: Sequence[float],
        dist: Sequence[float],
        rho: Sequence[float],
        radii: Sequence[float],
        walls: list[float] | None,
    ) -> tuple[LidarReading, list[float], list[float], list[float]]:
        n_beams = self.n_beams
        max_range = self.max_range
        scan = list(self._empty) if walls is None else walls
        n = len(rho)
        ob_range = [math.inf] * n
        ob_beam = [-1] * n
        width, half, per_rad = self.width, self._half, self._per_rad
        atan2, asin, sin, cos, sqrt = math.atan2, math.asin, math.sin, math.cos, math.sqrt
        floor, ceil = math.floor, math.ceil
        central = []
        for i in range(n):
            rh = rho[i]
            if rh >= max_range:
                continue
            phi = atan2(-ey[i], -ex[i])  # the centre's direction from the robot
            kc = round(phi * per_rad)
            if rh <= 0.0:  # the sensor is inside the obstacle: every beam reads 0, nothing else is seen
                ob_range = [math.inf] * n
                ob_beam = [-1] * n
                ob_range[i] = 0.0
                ob_beam[i] = kc % n_beams
                return self._reading([0.0] * n_beams, ob_range, ob_beam)
            d = dist[i]
            r = radii[i]
            kcn = kc % n_beams
            if rh < scan[kcn]:
                scan[kcn] = rh
            central.append((i, kc, rh, phi, d, r))
            if r <= 0.0:
                continue
            a = asin(r / d) + half  # the sectors closer than this to phi meet the circle
            r2 = r * r
            for k in range(ceil((phi - a) * per_rad), floor((phi + a) * per_rad) + 1):
                if k == kc:
                    continue
                de = abs(k * width - phi) - half  # from phi to the sector's nearest edge
                if de <= 0.0:
                    v = rh
                else:
                    sd = d * sin(de)
                    h = r2 - sd * sd
                    if h < 0.0:
                        continue
                    v = d * cos(de) - sqrt(h)
                kk = k % n_beams
                if v < scan[kk]:
                    scan[kk] = v
        for i, kc, rh, phi, d, r in central:
            kcn = kc % n_beams
            if rh <= scan[kcn]:
                ob_range[i] = rh
                ob_beam[i] = kcn
            elif r > 0.0:
                self._hidden(i, kc, phi, d, r, scan, ob_range, ob_beam)
        return self._reading(scan, ob_range, ob_beam)

    def _reading(
        self, scan: list[float], ob_range: list[float], ob_beam: list[int]
    ) -> tuple[LidarReading, list[float], list[float], list[float]]:
        srho, ux, uy = [], [], []
        cos, sin = self._cos, self._sin
        for v, k in zip(ob_range, ob_beam):
            if k >= 0:
                srho.append(v)
                ux.append(-cos[k])
                uy.append(-sin[k])
        return LidarReading(np.array(scan), ob_range, ob_beam), srho, ux, uy

    def _hidden(
        self,
        i: int,
        kc: int,
        phi: float,
        d: float,
        r: float,
        scan: list[float],
        ob_range: list[float],
        ob_beam: list[int],
    ) -> None:
        """Obstacle ``i`` is hidden in its central sector: its smallest return where it comes first.

        Its returns grow with the distance from the central sector on either side, so the first
        sector where it comes first, on each side, is that side's smallest.
        """
        width, half, n_beams = self.width, self._half, self.n_beams
        r2 = r * r
        best, best_k = math.inf, -1
        for sign in (1, -1):
            k = kc + sign
            while True:
                de = abs(k * width - phi) - half
                if de <= 0.0:
                    v = d - r
                else:
                    sd = d * math.sin(de)
                    h = r2 - sd * sd
                    if h < 0.0 or de > 0.5 * math.pi:
                        break
                    v = d * math.cos(de) - math.sqrt(h)
                kk = k % n_beams
                if v <= scan[kk]:
                    if v < best:
                        best, best_k = v, kk
                    break
                k += sign
        if best_k >= 0:
            ob_range[i] = best
            ob_beam[i] = best_k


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
