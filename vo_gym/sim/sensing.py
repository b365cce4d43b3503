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

Speed. Sensing is the envs' hot path. It is compiled with numba (``@njit()``), which removes
numpy's per-call overhead at a batch of one and the temporaries of a batch of many. Each formula is
written once, for one robot (``_geometry_row``: the geometry, ``_walls_row``: the walls' ranges,
``_scan_row``: the scan; per obstacle in range only the sectors within its angular half-width of its
centre direction are computed); the entry points only chain them and loop over robots:

- :meth:`Lidar.sense_robot`: one robot's geometry, walls and scan in one call (the single env's step);
- :meth:`Lidar.sense_batch`: walls, scan and directions of a batch (the native vector env);
- :func:`exact_geometry_batch`, :meth:`Lidar.wall_ranges_batch`, :meth:`Lidar.scan_batch`: the pieces
  alone, for a batch (:func:`exact_geometry`, :meth:`Lidar.wall_ranges` and :meth:`Lidar.sense` with a
  batch of one).

The first call ever compiles them (a few seconds) and writes the machine code to numba's cache
(``__pycache__`` beside this file, or ``NUMBA_CACHE_DIR``); each new process then loads it on its first
calls (numba's start-up included, well under a second).

Lengths are in metres, angles in radians.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from vo_gym.core.config import check_real
from vo_gym.sim.jit import njit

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
_NO_WALLS = np.array([-math.inf, -math.inf, math.inf, math.inf])  # the bounds of an arena without walls


def exact_geometry(
    px: float, py: float, cx: Sequence[float], cy: Sequence[float], radii: Sequence[float]
) -> tuple[list[float], list[float], list[float], list[float]]:
    """The true geometry of the obstacles seen from ``(px, py)``.

    Returns lists ``(ex, ey, dist, rho)``: ``e = q - c`` (from the centres to the robot),
    ``dist = |e|`` and ``rho = dist - r`` (negative inside an obstacle). The operations are the core
    planner's (``sqrt(ex * ex + ey * ey)``), so the results are bit-identical to it.
    :func:`exact_geometry_batch` with a batch of one.
    """
    cx = np.asarray(cx, dtype=np.float64).reshape(1, -1)
    g = exact_geometry_batch(
        np.array([px], dtype=np.float64),
        np.array([py], dtype=np.float64),
        cx,
        np.asarray(cy, dtype=np.float64).reshape(1, -1),
        np.asarray(radii, dtype=np.float64).reshape(1, -1),
    )
    ex, ey, dist, rho = (a[0].tolist() for a in g)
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

    ``cx, cy, radii`` have shape ``(m, n)`` (each robot its own obstacles); the results too (four
    views of one new block), with the core planner's floating-point operations (compiled by numba).
    """
    cx, cy = _f64(cx), _f64(cy)
    if cx.ndim != 2:
        raise ValueError(f"cx must have shape (m, n), got {cx.shape}")
    m = cx.shape[0]
    px, py = _f64(px), _f64(py)
    _check_shape("px", px, (m,))
    _check_shape("py", py, (m,))
    _check_shape("cy", cy, cx.shape)
    radii = _f64(np.broadcast_to(radii, cx.shape))
    out = np.empty((4, *cx.shape))
    _geometry_kernel(px, py, cx, cy, radii, out)
    return out[0], out[1], out[2], out[3]


def exact_directions_batch(ex: np.ndarray, ey: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`exact_directions` on arrays (any shape): ``e * (1 / |e|)``, zero where ``|e| = 0``."""
    with np.errstate(divide="ignore"):
        inv = np.where(dist > 0, 1.0 / dist, 0.0)
    return ex * inv, ey * inv


class LidarReading:
    """One scan.

    Attributes:
        ranges: the first echo of each beam in metres, shape ``(n_beams,)``; ``max_range`` where the
            beam returns nothing.
        obstacle_range: the sensed ``rho_i`` of each obstacle in metres (a list of length ``n``; for a
            scenario sensed through an index, one per obstacle group, :func:`sense_indexed`); ``inf`` for
            the obstacles that no beam sees.
        obstacle_beam: the beam that measured each obstacle (``-1`` when unseen).

    The two lists may be given as arrays: they are turned into lists when first read.
    """

    __slots__ = ("ranges", "_range", "_beam")

    def __init__(
        self,
        ranges: np.ndarray,
        obstacle_range: list[float] | np.ndarray,
        obstacle_beam: list[int] | np.ndarray,
    ) -> None:
        self.ranges = ranges
        self._range = obstacle_range
        self._beam = obstacle_beam

    @property
    def obstacle_range(self) -> list[float]:
        if not isinstance(self._range, list):
            self._range = self._range.tolist()
        return self._range

    @property
    def obstacle_beam(self) -> list[int]:
        if not isinstance(self._beam, list):
            self._beam = self._beam.tolist()
        return self._beam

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
        # the kernels' tables: rows cos, sin, then for the walls, over each sector, 1 / the largest
        # component of a unit vector along +x, -x, +y, -y (_BIG where that is <= 0): a wall at
        # perpendicular distance d ahead is d times that away (the nearest point of the wall in the
        # sector), or nowhere in the sector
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
        self._table = np.ascontiguousarray(np.vstack((self.cos, self.sin, inv)))
        self._params = np.array(
            [self.max_range, math.cos(self._half), math.sin(self._half), self._per_rad, self._half]
        )
        self._bounds: tuple[float, float, float, float] | None = None
        self._bounds_row = _NO_WALLS.copy()  # the kernels' form of the walls (infinite: none)
        self._geo = np.empty(
            (8, 0)
        )  # sense_robot's output: ex, ey, dist, rho, ranges, the seen ones' rho, ux, uy
        self._beam = np.empty(0, dtype=np.intp)
        self._scratch = np.empty(self.n_beams, dtype=np.float32)

    def __repr__(self) -> str:
        return f"Lidar(n_beams={self.n_beams}, max_range={self.max_range})"

    # -- the arena ---------------------------------------------------------------------------------
    def set_walls(self, bounds: tuple[float, float, float, float] | None) -> None:
        """The arena's walls ``(xmin, ymin, xmax, ymax)`` (or None): set once per episode."""
        self._bounds = None if bounds is None else tuple(float(b) for b in bounds)  # type: ignore[assignment]
        self._bounds_row = np.array(_NO_WALLS if bounds is None else self._bounds, dtype=np.float64)

    def wall_ranges(self, px: float, py: float) -> list[float]:
        """Each beam's nearest wall point in metres, clipped to ``[0, max_range]`` (from
        :meth:`set_walls`)."""
        out = np.empty((1, self.n_beams))
        _walls_kernel(
            np.array([px], dtype=np.float64),
            np.array([py], dtype=np.float64),
            self._bounds_row.reshape(1, 4),
            out,
            self._table,
            self._params,
        )
        return out[0].tolist()

    def wall_ranges_batch(self, px: np.ndarray, py: np.ndarray, bounds: np.ndarray) -> np.ndarray:
        """:meth:`wall_ranges` of ``m`` robots at ``(px, py)`` (shape ``(m,)``), each in its arena.

        ``bounds`` has shape ``(m, 4)`` (rows ``xmin, ymin, xmax, ymax``; ``-inf, -inf, inf, inf``
        for a robot without walls). Returns the ranges, shape ``(m, n_beams)``, in ``[0, max_range]``.
        """
        px, py, bounds = _f64(px), _f64(py), _f64(bounds)
        m = px.shape[0]
        _check_shape("px", px, (m,))
        _check_shape("py", py, (m,))
        _check_shape("bounds", bounds, (m, 4))
        out = np.empty((m, self.n_beams))
        _walls_kernel(px, py, bounds, out, self._table, self._params)
        return out

    # -- the scan ----------------------------------------------------------------------------------
    def scan(self, ex, ey, dist, rho, radii, walls=None) -> LidarReading:
        """Scan, given the obstacles' true geometry from :func:`exact_geometry` (the arguments of
        :meth:`sense`).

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
            g[0],
            g[1],
            g[2],
            g[3],
            g[4],
            None if walls is None else np.array(walls, dtype=np.float64).reshape(1, -1),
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

    def sense_robot(
        self, px: float, py: float, cxy: np.ndarray, radii: np.ndarray, obs: np.ndarray | None = None
    ) -> tuple[LidarReading, list[float], list[float], list[float], list[float]]:
        """One robot's geometry, walls (:meth:`set_walls`) and scan in one compiled call (the single env's
        step).

        ``cxy`` holds the obstacles' centres, shape ``(2, n)`` (rows x and y), ``radii`` shape ``(n,)``,
        both C-ordered float64. Returns ``(reading, rho, srho, ux, uy)``: the reading, the true
        distances ``rho`` of :func:`exact_geometry` (bit for bit) and the seen obstacles' ``rho, ux,
        uy`` (as :meth:`sense`). Afterwards :attr:`geometry` holds ``ex, ey, dist, rho`` (rows). If
        ``obs`` (float32, at least ``n_beams`` long) is given, its first ``n_beams`` entries receive
        ``ranges / max_range``.
        """
        n = radii.shape[0]
        geo = self._geo
        if geo.shape[1] != n:
            geo = self._geo = np.empty((8, n))
            self._beam = np.empty(n, dtype=np.intp)
        beam = self._beam
        scan = np.empty(self.n_beams)
        seen = _robot_kernel(
            px,
            py,
            cxy,
            radii,
            self._bounds_row,
            geo,
            beam,
            scan,
            self._scratch if obs is None else obs,
            self._table,
            self._params,
        )
        rho, obr = geo[3:5].tolist()
        srho, ux, uy = geo[5:8, :seen].tolist()
        return LidarReading(scan, obr, beam.tolist()), rho, srho, ux, uy

    @property
    def geometry(self) -> np.ndarray:
        """``ex, ey, dist, rho`` (rows, shape ``(4, n)``) of the last :meth:`sense_robot`: a view, overwritten
        by the next."""
        return self._geo[:4]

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
        """The scan of ``m`` robots at once: the laser model (the module's docstring).

        Args:
            ex, ey, dist, rho: the true geometry of :func:`exact_geometry_batch`, shape ``(m, n)``
                (robot major); an obstacle slot with ``rho = inf`` is absent (padding).
            radii: the obstacles' radii, shape ``(m, n)``.
            walls: the beams' wall ranges (:meth:`wall_ranges_batch`), shape ``(m, n_beams)``, or None.

        Returns ``(ranges, obstacle_range, obstacle_beam)``: the first echo of each beam ``(m,
        n_beams)``, the sensed ``rho_i`` of each obstacle ``(m, n)`` (``inf`` if unseen) and the beam
        that measured it (``-1`` if unseen). Only the sectors that each obstacle meets are computed
        (compiled by numba; the inputs are converted to C-ordered float64).
        """
        m = rho.shape[0]
        if walls is None:
            scan = np.full((m, self.n_beams), self.max_range)
        else:
            scan = np.array(walls, dtype=np.float64).reshape(m, self.n_beams)
        ex, ey, dist, rho, radii = _f64(ex), _f64(ey), _f64(dist), _f64(rho), _f64(radii)
        ob_range = np.empty(rho.shape)
        ob_beam = np.empty(rho.shape, dtype=np.intp)
        _scan_kernel(ex, ey, dist, rho, radii, scan, ob_range, ob_beam, self._table, self._params)
        return scan, ob_range, ob_beam

    def sense_batch(
        self,
        px: np.ndarray,
        py: np.ndarray,
        bounds: np.ndarray,
        ex: np.ndarray,
        ey: np.ndarray,
        dist: np.ndarray,
        rho: np.ndarray,
        radii: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``scan_batch(ex, ey, dist, rho, radii, wall_ranges_batch(px, py, bounds))`` and ``directions``
        of its ``obstacle_beam``, in one compiled call (the same numbers).

        Shapes: ``px, py`` ``(m,)``, ``bounds`` ``(m, 4)``, the rest ``(m, n)``. Returns ``(ranges,
        obstacle_range, obstacle_beam, ux, uy)``.
        """
        px, py, bounds = _f64(px), _f64(py), _f64(bounds)
        ex, ey, dist, rho, radii = _f64(ex), _f64(ey), _f64(dist), _f64(rho), _f64(radii)
        m, n = rho.shape
        _check_shape("px", px, (m,))
        _check_shape("py", py, (m,))
        _check_shape("bounds", bounds, (m, 4))
        scan = np.empty((m, self.n_beams))
        ob_range = np.empty((m, n))
        ob_beam = np.empty((m, n), dtype=np.intp)
        ux = np.empty((m, n))
        uy = np.empty((m, n))
        _sense_kernel(
            px,
            py,
            bounds,
            ex,
            ey,
            dist,
            rho,
            radii,
            scan,
            ob_range,
            ob_beam,
            ux,
            uy,
            self._table,
            self._params,
        )
        return scan, ob_range, ob_beam, ux, uy


def _f64(a: Any) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def _check_shape(name: str, a: np.ndarray, shape: tuple[int, ...]) -> None:
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")


# ---------------------------------------------------------------------------------------------------
# the compiled kernels (numba). Each formula is written once, in a function for one robot (_geometry_row,
# _walls_row, _scan_row); the entry points below only loop over robots and chain them. The ``tab``
# argument is Lidar._table (rows cos, sin, then the walls' inverse components along +x, -x, +y, -y),
# ``par`` Lidar._params (max_range, cos(w/2), sin(w/2), n_beams / 2 pi, w/2).
# Where an index is known to be >= 0 but numba cannot tell (a sector after wrapping, a circle from a
# list), it is cast to an unsigned integer: a signed index is checked for a negative value (and wrapped) at
# every access, which costs in the hot loops and keeps a loop from vectorising.
# ---------------------------------------------------------------------------------------------------


@njit(inline="always")
def _geometry(px, py, cx, cy, r):  # pragma: no cover - compiled
    """``e = q - c``, ``dist = sqrt(ex * ex + ey * ey)``, ``rho = dist - r`` of one circle: the core
    planner's operations."""
    a = px - cx
    b = py - cy
    d = math.sqrt(a * a + b * b)
    return a, b, d, d - r


@njit(inline="always")
def _geometry_row(px, py, cx, cy, radii, ex, ey, dist, rho):  # pragma: no cover - compiled
    """:func:`_geometry` of every circle."""
    for i in range(cx.shape[0]):
        ex[i], ey[i], dist[i], rho[i] = _geometry(px, py, cx[i], cy[i], radii[i])


@njit(inline="always")
def _walls_row(px, py, b, tab, max_range, out):  # pragma: no cover - compiled
    """Each beam's nearest point of the walls ``b = (xmin, ymin, xmax, ymax)``, clipped to ``[0, max_range]``.

    A wall at perpendicular distance ``d >= 0`` ahead is ``d / c`` away in a sector, ``c`` the
    sector's largest component along the wall's normal (``tab[2:6]`` holds ``1 / c``, or a huge
    number where ``c <= 0``); infinite bounds give ``max_range``.
    """
    d0 = b[2] - px
    d1 = px - b[0]
    d2 = b[3] - py
    d3 = py - b[1]
    d0 = d0 if not d0 < 0.0 else 0.0
    d1 = d1 if not d1 < 0.0 else 0.0
    d2 = d2 if not d2 < 0.0 else 0.0
    d3 = d3 if not d3 < 0.0 else 0.0
    for k in range(out.shape[0]):
        v = tab[2, k] * d0
        w = tab[3, k] * d1
        v = v if v <= w else w
        w = tab[4, k] * d2
        v = v if v <= w else w
        w = tab[5, k] * d3
        v = v if v <= w else w
        out[k] = v if v <= max_range else max_range


@njit(inline="always")
def _wrap(k, n):  # pragma: no cover - compiled
    """``k % n`` for ``-n <= k < 2 n`` (a sector index), without a division."""
    if k < 0:
        return k + n
    if k >= n:
        return k - n
    return k


@njit(inline="always")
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


@njit(inline="always")
def _inside_reading(ex_i, ey_i, scan, par):  # pragma: no cover - compiled
    """A sensor inside an obstacle (centre ``-e`` from the robot): every beam reads 0; returns the beam of
    that obstacle, which alone is seen (at 0)."""
    n_beams = scan.shape[0]
    for k in range(n_beams):
        scan[k] = 0.0
    phi = math.atan2(-ey_i, -ex_i)
    return int(np.rint(phi * par[3])) % n_beams


@njit(inline="always")
def _span(gx, gy, r, d, per_rad, half):  # pragma: no cover - compiled
    """The sectors a circle meets (centre ``g`` from the robot at distance ``d``, radius ``r``): its central
    sector ``kc`` (the one that holds the centre direction) and the span ``k0..k1`` of those closer than
    ``asin(r / d) + w / 2`` to the centre direction (indices before wrapping)."""
    t = math.atan2(gy, gx) * per_rad
    a = (math.asin(r / d) + half) * per_rad
    return int(np.rint(t)), int(math.ceil(t - a)), int(math.floor(t + a))


@njit(inline="always")
def _echo_span(gx, gy, r, rh, kc, k0, k1, scan, cos, sin, par):  # pragma: no cover - compiled
    """A circle in range (surface ``rh`` away) on the sectors ``k0..k1`` it meets (:func:`_span`):
    ``scan[k] = min(scan[k], its first hit in k)``. ``cos, sin``: the beams' axes (the first rows of
    ``Lidar._table``)."""
    n_beams = scan.shape[0]
    cos_half, sin_half = par[1], par[2]
    for k in range(k0, k1 + 1):
        kk = np.uint64(_wrap(k, n_beams))
        v = _sector_hit(gx, gy, r, rh, kc, k, kk, cos, sin, cos_half, sin_half)
        if v < scan[kk]:
            scan[kk] = v


@njit(inline="always")
def _seen_by(gx, gy, r, rh, k0, k1, kc, scan, cos, sin, par):  # pragma: no cover - compiled
    """How a circle on the scan (as :func:`_echo_span` left it) is seen once every first echo is there:
    ``(range, beam)``, the first echo at its centre direction, else its smallest first echo (ties: the
    last, on the +1 side); ``(inf, -1)`` where it is nowhere the first echo."""
    n_beams = scan.shape[0]
    cos_half, sin_half = par[1], par[2]
    kcn = _wrap(kc, n_beams)
    if rh <= scan[kcn]:
        return rh, kcn
    best = np.inf
    kb = -1
    for k in range(k0, k1 + 1):
        kk = _wrap(k, n_beams)
        uk = np.uint64(kk)
        v = _sector_hit(gx, gy, r, rh, kc, k, uk, cos, sin, cos_half, sin_half)
        if v <= scan[uk] and v <= best:
            best = v
            kb = kk
    return best, kb


@njit(inline="always")
def _scan_row(ex, ey, dist, rho, radii, scan, ob_range, ob_beam, tab, par, ks):  # pragma: no cover - compiled
    """The laser model (the module's docstring) for one robot; ``scan`` holds the walls' ranges and
    receives the first echoes, ``ob_range`` and ``ob_beam`` the obstacles' (``ks``: scratch ``(4, n)``).

    The sectors that each obstacle in range meets get the first hit of its circle along the sector's
    nearest edge (the central sector, which holds the centre direction, its ``rho``); then an
    obstacle is seen by its central sector if it is the first echo there, else by the sector of its
    smallest return among those where it is the first echo (ties: the last, on the +1 side).
    """
    n = rho.shape[0]
    cos = tab[0]
    sin = tab[1]
    max_range = par[0]
    for i in range(n):
        ob_range[i] = np.inf
        ob_beam[i] = -1
    for i in range(n):
        if rho[i] <= 0.0:
            # a sensor inside an obstacle: every beam reads 0 and only that obstacle (the first) is seen
            ob_range[i] = 0.0
            ob_beam[i] = _inside_reading(ex[i], ey[i], scan, par)
            return
    # the first echoes: each obstacle in range on the sectors it meets
    for i in range(n):
        rh = rho[i]
        ks[3, i] = 0  # not on the scan
        if not (rh < max_range):  # out of range (or padding: inf)
            continue
        gx = -ex[i]  # from the robot to the centre
        gy = -ey[i]
        r = radii[i]
        kc, k0, k1 = _span(gx, gy, r, dist[i], par[3], par[4])
        _echo_span(gx, gy, r, rh, kc, k0, k1, scan, cos, sin, par)
        ks[0, i], ks[1, i], ks[2, i], ks[3, i] = k0, k1, kc, 1
    # who is seen: the first echo at its centre direction, else at its smallest first echo
    for i in range(n):
        if ks[3, i] == 0:
            continue
        v, kb = _seen_by(-ex[i], -ey[i], radii[i], rho[i], ks[0, i], ks[1, i], ks[2, i], scan, cos, sin, par)
        if kb >= 0:
            ob_range[i] = v
            ob_beam[i] = kb


@njit()
def _geometry_kernel(px, py, cx, cy, radii, out):  # pragma: no cover - compiled
    """:func:`exact_geometry_batch`: ``out[0..3]`` receive ``ex, ey, dist, rho``, shape ``(m, n)`` each."""
    for q in range(cx.shape[0]):
        _geometry_row(px[q], py[q], cx[q], cy[q], radii[q], out[0, q], out[1, q], out[2, q], out[3, q])


@njit()
def _walls_kernel(px, py, bounds, out, tab, par):  # pragma: no cover - compiled
    """:meth:`Lidar.wall_ranges_batch` into ``out`` ``(m, n_beams)``."""
    for q in range(px.shape[0]):
        _walls_row(px[q], py[q], bounds[q], tab, par[0], out[q])


@njit()
def _scan_kernel(ex, ey, dist, rho, radii, scan, ob_range, ob_beam, tab, par):  # pragma: no cover - compiled
    """:meth:`Lidar.scan_batch`: ``scan`` holds the walls' ranges and receives the first echoes."""
    ks = np.empty((4, rho.shape[1]), dtype=np.intp)
    for q in range(rho.shape[0]):
        _scan_row(ex[q], ey[q], dist[q], rho[q], radii[q], scan[q], ob_range[q], ob_beam[q], tab, par, ks)


@njit()
def _sense_kernel(
    px, py, bounds, ex, ey, dist, rho, radii, scan, ob_range, ob_beam, ux, uy, tab, par
):  # pragma: no cover - compiled
    """:meth:`Lidar.sense_batch`: the walls, the scan and the seen obstacles' directions of ``m`` robots."""
    ks = np.empty((4, rho.shape[1]), dtype=np.intp)
    cos = tab[0]
    sin = tab[1]
    for q in range(rho.shape[0]):
        _walls_row(px[q], py[q], bounds[q], tab, par[0], scan[q])
        _scan_row(ex[q], ey[q], dist[q], rho[q], radii[q], scan[q], ob_range[q], ob_beam[q], tab, par, ks)
        for i in range(rho.shape[1]):
            k = ob_beam[q, i]
            if k >= 0:
                ux[q, i] = -cos[k]
                uy[q, i] = -sin[k]
            else:
                ux[q, i] = 0.0
                uy[q, i] = 0.0


@njit()
def _robot_kernel(px, py, cxy, radii, bounds, geo, beam, scan, obs, tab, par):  # pragma: no cover - compiled
    """:meth:`Lidar.sense_robot`: one robot's geometry (``geo[0..3]``), walls and scan (``scan``,
    ``geo[4]``, ``beam``), the seen obstacles' ``rho, ux, uy`` packed in ``geo[5..7]`` and
    ``obs[:n_beams] = scan / max_range``. Returns the number of seen obstacles."""
    n = radii.shape[0]
    _geometry_row(px, py, cxy[0], cxy[1], radii, geo[0], geo[1], geo[2], geo[3])
    max_range = par[0]
    _walls_row(px, py, bounds, tab, max_range, scan)
    ks = np.empty((4, n), dtype=np.intp)
    _scan_row(geo[0], geo[1], geo[2], geo[3], radii, scan, geo[4], beam, tab, par, ks)
    cos = tab[0]
    sin = tab[1]
    seen = 0
    for i in range(n):
        k = beam[i]
        if k >= 0:
            geo[5, seen] = geo[4, i]
            geo[6, seen] = -cos[k]
            geo[7, seen] = -sin[k]
            seen += 1
    for k in range(scan.shape[0]):
        obs[k] = scan[k] / max_range
    return seen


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


# ---------------------------------------------------------------------------------------------------
# many obstacles: sensing through a bucket grid (vo_gym.sim.index), per obstacle group
# ---------------------------------------------------------------------------------------------------

_NO_TABLE = np.zeros((6, 0))
_BINS = 64  # the bins of the range in which the indexed scan lists the circles by distance
# an obstacle's nearest circle before any is found: above every circle index, so that the first circle found
# wins the comparison "nearer, or as near with a lower index" (its distance is inf until then)
_UNSET = np.iinfo(np.int64).max
_NO_PARAMS = np.array([math.inf, 1.0, 0.0, 1.0, 0.0])


def sense_indexed(
    atlas: Any,
    robots: np.ndarray,
    slots: np.ndarray,
    px: np.ndarray,
    py: np.ndarray,
    bounds: np.ndarray,
    rho0: np.ndarray,
    exact: bool,
    lidar: Lidar | None,
    scan: np.ndarray,
    safe: np.ndarray,
    rows_rho: np.ndarray,
    rows_ux: np.ndarray,
    rows_uy: np.ndarray,
    counts: np.ndarray,
    group_range: np.ndarray | None = None,
    group_beam: np.ndarray | None = None,
) -> int:
    """Sensing of the robots ``robots`` (indices into the other arrays, int64) among static circles grouped
    into obstacles, through a bucket grid; the others' entries are left alone.

    Robot ``q`` at ``(px[q], py[q])`` is on the scenario of row ``slots[q]`` of ``atlas``
    (:class:`vo_gym.sim.index.IndexAtlas`), in the arena ``bounds[q]`` (``(m, 4)``, infinite for none), with
    the field's ``rho0[q]``. The circles are visited ring of cells by ring of cells outward from the robot
    (with the laser, the rings within its range at once, as one square of cells row by row), and the walk
    stops as soon as no farther circle can change what is computed, which is exactly what the per-circle
    functions give over all of them (where two obstacles tie for the nearest, the lowest is the nearest):

    - ``safe[q]``: ``min_i rho_i`` over every circle (``exact_geometry``'s arithmetic);
    - ``scan[q]`` (with ``lidar``): the laser model over every circle in range (the walls, then the first
      echoes; the walk stops once every beam's echo is nearer than the next ring);
    - the controller's rows, ``counts[q]`` of them in ``rows_rho[q], rows_ux[q], rows_uy[q]`` (the rest
      ``inf, 0, 0``): one per obstacle (group) whose distance is at most ``rho0[q]``, in increasing order
      of the groups, then, if the nearest obstacle lies beyond ``rho0[q]``, that one (its push is zero,
      its distance sets the virtual obstacle's, eq. 3.4). With ``exact``, an obstacle's distance is its
      nearest circle's and its direction the unit vector from that circle's centre
      (:func:`vo_gym.core.forces.group_geometry`, with :func:`exact_directions`' arithmetic); with the
      laser, its distance is the smallest return among the beams whose first echo is one of its circles
      and its direction minus that beam's axis (ties: the lowest circle index). Summed in this order the
      repulsion is the sum over every obstacle (the others add exact zeros).
    - ``group_range``, ``group_beam`` (one robot; length ``G`` of its scenario): each obstacle's sensed
      distance and beam (``inf`` and ``-1`` if unseen), as :class:`LidarReading` holds them.

    Returns the most rows a robot needed; where that exceeds ``rows_rho.shape[1]`` the rows of that robot
    are incomplete and the caller calls again with more. Robots on one scenario are best listed together
    (its circles stay in the cache): the native vector env lists them by scenario.

    How (each step gives what the per-circle functions give, bit for bit): with the laser, the cells within
    its reach are walked as one square cut to a disc, row by row, the circles of a row read side by side
    (``IndexAtlas.packed``) in a loop the compiler vectorises (:func:`_geometry`); every visited circle's
    sectors (:func:`_span`'s, from the polynomial angle where its rounding is sure) and the bin of its
    distance are computed in a second vectorised loop; then the circles are visited nearest first (a list
    per bin of distance), those already hidden behind nearer echoes skipped (:func:`_hidden`), the others
    echoed; last, each echoed circle's reading. The kernel is compiled without Python's checks of a
    division by zero (``error_model="numpy"``; none can occur), which would keep the loops from vectorising.
    """
    if lidar is None:
        tab, par, use_lidar = _NO_TABLE, _NO_PARAMS, False
    else:
        tab, par, use_lidar = lidar._table, lidar._params, True
    if group_range is None:
        group_range = np.empty(0)
        group_beam = np.empty(0, dtype=np.intp)
    return int(
        _indexed_kernel(
            robots,
            px,
            py,
            slots,
            bounds,
            rho0,
            bool(exact),
            use_lidar,
            atlas.cx,
            atlas.cy,
            atlas.gid,
            atlas.items,
            atlas.packed,
            atlas.cell_start,
            atlas.fpar,
            atlas.ipar,
            scan,
            safe,
            rows_rho,
            rows_ux,
            rows_uy,
            counts,
            group_range,
            group_beam,
            tab,
            par,
            max(atlas.max_groups, 1),
            max(atlas.max_circles, 1),
        )  # fmt: skip
    )


#: a bound on the error of :func:`_poly_atan2`, radians (Abramowitz and Stegun 4.4.49 state 1e-5; with the
#: coefficients rounded as they print them the largest error on [0, 1] is 1.149e-5, at 0.396); in sectors
#: it is ``_ATAN_ERROR * n_beams / 2 pi``, and the margins of _span_fast are three times that
_ATAN_ERROR = 1.2e-5
#: asin's series to x^13, ``sum_n (2n)! / (4^n (n!)^2 (2n + 1)) x^(2n + 1)``: for ``0 <= x <= 1/2`` it is
#: within _ASIN_ERROR of asin (the next term, 143/10240 x^15, over 1 - x^2: 5.7e-7), well within the
#: margins that _ATAN_ERROR sets
_ASIN = (1.0, 1.0 / 6.0, 3.0 / 40.0, 5.0 / 112.0, 35.0 / 1152.0, 63.0 / 2816.0, 231.0 / 13312.0)
_ASIN_ERROR = 6e-7


@njit(inline="always")
def _poly_atan2(y, x):  # pragma: no cover - compiled
    """``atan2(y, x)`` within :data:`_ATAN_ERROR` (Abramowitz and Stegun 4.4.49 on the octants),
    ``(x, y) != 0``. (Written with selects rather than branches: a loop over many points runs without a
    branch to mispredict.)"""
    ax = abs(x)
    ay = abs(y)
    steep = ax < ay
    z = (ax if steep else ay) / (ay if steep else ax)
    t = z * (
        0.9998660 + z * z * (-0.3302995 + z * z * (0.1801410 + z * z * (-0.0851330 + z * z * 0.0208351)))
    )
    t = 0.5 * math.pi - t if steep else t
    t = math.pi - t if x < 0.0 else t
    return -t if y < 0.0 else t


@njit(inline="always")
def _hidden(k0, m, rho_i, scan):  # pragma: no cover - compiled
    """Whether every beam whose sector meets a circle (surface ``rho_i > 0`` away; its sectors ``k0 .. k0 +
    m`` of :func:`_span`, ``0 <= k0 < n_beams``, wrapped; every sector where ``m >= n_beams``) already has an
    echo nearer than ``rho_i``: then the circle changes no echo and is nowhere the first echo (its every hit
    is at least ``rho_i`` away, and echoes only get nearer)."""
    n_beams = scan.shape[0]
    if m >= n_beams:  # every beam
        for kk in range(n_beams):
            if not scan[kk] < rho_i:
                return False
        return True
    for j in range(m + 1):
        kk = k0 + j
        kk = kk - n_beams if kk >= n_beams else kk
        if not scan[np.uint64(kk)] < rho_i:
            return False
    return True


@njit(inline="always")
def _asin_series(x):  # pragma: no cover - compiled
    """``asin(x)`` within :data:`_ASIN_ERROR` for ``0 <= x <= 1/2`` (its series to ``x^13``)."""
    z = x * x
    s = z * (_ASIN[5] + z * _ASIN[6])
    return x * (1.0 + z * (_ASIN[1] + z * (_ASIN[2] + z * (_ASIN[3] + z * (_ASIN[4] + s)))))


@njit(inline="always")
def _span_fast(u, r, d, per_rad, half, margin):  # pragma: no cover - compiled
    """:func:`_span`'s ``(kc, k0, k1)`` from ``u``, the centre's sector within ``margin / 3``
    (:func:`_poly_atan2`), and whether they are sure: where ``x = r / d <= 1/2`` and ``u``, and ``u`` minus
    and plus the half-width (``asin(x)`` from its series, :data:`_ASIN_ERROR`), lie farther than ``margin``
    from where their rounding changes, the rounded values are those of the exact ``t`` and ``a``; else
    (about one circle in a hundred on BARN's worlds) they are to be taken from :func:`_span` itself. (No
    branch: the circles' spans are computed in one loop, which the compiler vectorises.)"""
    x = r / d
    a = (_asin_series(x) + half) * per_rad
    lo = u - a
    hi = u + a
    sure = (
        (x <= 0.5)
        & (abs(u - math.floor(u) - 0.5) > margin)
        & (abs(lo - math.floor(lo + 0.5)) > margin)
        & (abs(hi - math.floor(hi + 0.5)) > margin)
    )
    return int(math.floor(u + 0.5)), int(math.ceil(lo)), int(math.floor(hi)), sure


@njit(inline="always")
def _sort_head(a, n):  # pragma: no cover - compiled
    """``a[:n]`` sorted in place: an insertion sort up to 32 entries (a few dozen), numpy's sort beyond."""
    if n <= 32:
        for i in range(1, n):
            v = a[i]
            j = i - 1
            while j >= 0 and a[j] > v:
                a[j + 1] = a[j]
                j -= 1
            a[j + 1] = v
    else:
        a[:n] = np.sort(a[:n])


@njit(inline="always")
def _before(v, i, w, j):  # pragma: no cover - compiled
    """Whether ``(v, i)`` comes before ``(w, j)``: nearer, or as near with a lower index (every tie of the
    indexed scan is broken so: the nearest circle, an obstacle's nearest circle, the nearest obstacle)."""
    return v < w or (v == w and i < j)


@njit(inline="always")
def _list_once(grp, circ, listed, n):  # pragma: no cover - compiled
    """``listed[:n]`` with obstacle ``grp`` appended the first time it is found (``circ[grp]`` still
    :data:`_UNSET`); returns the new ``n``."""
    if circ[grp] == _UNSET:
        listed[n] = grp
        return n + 1
    return n


@njit(error_model="numpy")
def _circles_of(x, y, packed, items, coff, p0, ge, gi, e0, e1):  # pragma: no cover - compiled
    """Entries ``e0 .. e1 - 1`` of ``ge`` (rows ex, ey, dist, rho, r) and ``gi``: the circles ``p0 ..`` of
    ``packed`` as :func:`_geometry` gives them for the robot at ``(x, y)``, and their indices. (A
    function of its own: the compiler vectorises its loop, which it does not inside the kernel; its indices
    are unsigned, as a signed index that may be negative would wrap at every access and keep the loop from
    vectorising.)"""
    pk_x, pk_y, pk_r = packed[0], packed[1], packed[2]
    g_ex, g_ey, g_dist, g_rho, g_r = ge[0], ge[1], ge[2], ge[3], ge[4]
    ue0 = np.uint64(e0)
    up0 = np.uint64(p0)
    for t in range(np.uint64(e1 - e0)):
        e = ue0 + t
        p = up0 + t
        g_ex[e], g_ey[e], g_dist[e], g_rho[e] = _geometry(x, y, pk_x[p], pk_y[p], pk_r[p])
        g_r[e] = pk_r[p]
        gi[e] = coff + items[p]


@njit()
def _nearest_in(x, y, packed, items, cell_start, coff, celloff, nx, ny, ci, cj, k):  # pragma: no cover
    """The nearest of the circles in the square of cells ``ci - k .. ci + k`` by ``cj - k .. cj + k`` (of the
    scenario at ``coff, celloff``) to ``(x, y)``, as :func:`_circles_of` computes their distances:
    ``(rho, index)`` (ties: the lowest index), ``(inf, -1)`` for none."""
    best = np.inf
    best_c = -1
    for j in range(max(cj - k, 0), min(cj + k, ny - 1) + 1):
        row = celloff + j * nx
        p0 = coff + cell_start[row + max(ci - k, 0)]
        for p in range(p0, coff + cell_start[row + min(ci + k, nx - 1) + 1]):
            rh = _geometry(x, y, packed[0, p], packed[1, p], packed[2, p])[3]
            g = coff + items[p]
            if _before(rh, g, best, best_c):
                best = rh
                best_c = g
    return best, best_c


@njit(inline="always")
def _exact_row(x, y, cx, cy, g, rho, out_rho, out_ux, out_uy, k):  # pragma: no cover - compiled
    """Row ``k``: distance ``rho`` and the unit vector from circle ``g`` towards the robot
    (``e * (1 / |e|)``)."""
    a = x - cx[g]
    b = y - cy[g]
    d = math.sqrt(a * a + b * b)
    inv = 1.0 / d if d > 0 else 0.0
    out_rho[k] = rho
    out_ux[k] = a * inv
    out_uy[k] = b * inv


@njit(error_model="numpy")  # (no division by zero: its checks would keep loops from vectorising)
def _indexed_kernel(
    robots, px, py, slots, bounds, rho0, exact, use_lidar, cx, cy, gid, items, packed, cell_start, fpar,
    ipar, scan, safe, rows_rho, rows_ux, rows_uy, counts, group_range, group_beam, tab, par, max_groups,
    max_circles,
):  # pragma: no cover - compiled  # fmt: skip
    """:func:`sense_indexed`."""
    K = rows_rho.shape[1]
    n_beams = scan.shape[1]
    max_range, per_rad, half = par[0], par[3], par[4]
    margin = 3.0 * _ATAN_ERROR * per_rad + 1e-9
    cos = tab[0]
    sin = tab[1]
    # per obstacle: the exact nearest circle (gbest, gcirc) and the laser's smallest return (lbest, lcirc,
    # lbeam), _UNSET and inf until one is found; touched and seen list which entries are set, so that only
    # those are reset after each robot
    gbest = np.full(max_groups, np.inf)
    gcirc = np.full(max_groups, _UNSET, dtype=np.int64)
    lbest = np.full(max_groups, np.inf)
    lcirc = np.full(max_groups, _UNSET, dtype=np.int64)
    lbeam = np.full(max_groups, -1, dtype=np.int64)
    touched = np.empty(max_groups, dtype=np.int64)
    seen = np.empty(max_groups, dtype=np.int64)
    # the circles the walk visits, as exact_geometry gives them (rows ex, ey, dist, rho, r), their indices,
    # their sectors (_span's k0, k1, kc), and the bins of their distances
    ge = np.empty((5, max_circles))
    g_ex, g_ey, g_dist, g_rho, g_r = ge[0], ge[1], ge[2], ge[3], ge[4]
    gi = np.empty(max_circles, dtype=np.int64)
    ks = np.empty((3, max_circles), dtype=np.intp)
    sure = np.empty(max_circles, dtype=np.bool_)
    t_bin = np.empty(max_circles, dtype=np.int64)
    order = np.empty(max_circles, dtype=np.int64)
    nxt = np.empty(max_circles, dtype=np.int64)
    bins = np.empty(_BINS + 1, dtype=np.int64)  # the first circle of each bin's list (-1: none)
    need = 0
    for o_q in range(robots.shape[0]):
        q = robots[o_q]
        s = slots[q]
        coff, celloff, nx, ny = ipar[s, 0], ipar[s, 1], ipar[s, 2], ipar[s, 3]
        x0, y0, cell, rmax = fpar[s, 0], fpar[s, 1], fpar[s, 2], fpar[s, 3]
        x = px[q]
        y = py[q]
        sc = scan[q]
        r0 = rho0[q]
        if use_lidar:
            _walls_row(x, y, bounds[q], tab, max_range, sc)
        fx = min(max((x - x0) / cell, -1e12), 1e12)
        fy = min(max((y - y0) / cell, -1e12), 1e12)
        ci = int(math.floor(fx))
        cj = int(math.floor(fy))
        edge = min(fx - ci, ci + 1 - fx, fy - cj, cj + 1 - fy) * cell  # to the robot's cell's sides
        k_first = max(0, -ci, ci - (nx - 1), -cj, cj - (ny - 1))
        k_last = max(ci, nx - 1 - ci, cj, ny - 1 - cj)
        best = np.inf
        best_c = -1
        inside = -1
        n_c = 0
        n_e = 0
        nt = 0
        # the laser visits every ring whose lo is below its range: those are walked at once, as the square of
        # rings k_first..k_box, row after row (each row's circles lie one after the other in items)
        k_box = -1
        if use_lidar:
            k_box = min(int(math.floor(min((max_range + rmax - edge) / cell, 1e12))) + 1, k_last)
            while k_box > 0 and not ((k_box - 1) * cell + edge - rmax < max_range):
                k_box -= 1
            while k_box < k_last and k_box * cell + edge - rmax < max_range:
                k_box += 1
        # the square's rows are cut to the cells that reach within rc of the robot (a disc): the circles of
        # the others lie beyond the laser's range and rho0, and are only wanted for the nearest (best) if it
        # is not nearer than all of them (then the square is walked again for it alone)
        reach = max(max_range, r0) if exact else max_range
        tol = 1e-9 * (1.0 + abs(x) + abs(y) + reach + rmax)
        rc = reach + rmax + tol
        cut = False
        for k in range(max(k_first, k_box), k_last + 1):
            if k > 0 and k > k_box:
                # the centres of ring k lie at least k - 1 cells and the robot's distance to its own cell's
                # sides away: their rho is at least lo
                lo = (k - 1) * cell + edge - rmax
                if not (lo < best or lo <= 0.0 or (exact and lo <= r0) or (use_lidar and lo < max_range)):
                    break
            whole = k == k_box or k == 0  # every cell of the square, else ring k's
            for j in range(max(cj - k, 0), min(cj + k, ny - 1) + 1):
                row = celloff + j * nx
                if whole or j == cj - k or j == cj + k:  # the cells ci - k .. ci + k of the row
                    i_a = max(ci - k, 0)
                    i_b = min(ci + k, nx - 1)
                    n_seg = 1
                    if k == k_box and k > 0:
                        dy = max(y0 + j * cell - tol - y, y - (y0 + (j + 1) * cell + tol), 0.0)
                        hw = math.sqrt(max(rc * rc - dy * dy, 0.0)) + tol
                        c_lo = int(math.floor(min(max((x - hw - x0) / cell, -1e12), 1e12)))
                        c_hi = int(math.floor(min(max((x + hw - x0) / cell, -1e12), 1e12)))
                        if dy >= rc or c_lo > i_a or c_hi < i_b:
                            cut = True
                            i_a = max(i_a, c_lo)
                            i_b = min(i_b, c_hi)
                            if dy >= rc or i_a > i_b:
                                continue
                else:  # a row between: the ring's two side cells
                    n_seg = 2
                for sg in range(n_seg):
                    if n_seg == 2:
                        i_a = i_b = ci - k if sg == 0 else ci + k
                        if i_a < 0 or i_a >= nx:
                            continue
                    # the cells' circles lie side by side in packed: their geometry in one loop without a
                    # branch (vectorised), then what each changes
                    p0 = coff + cell_start[row + i_a]
                    e0 = n_c
                    n_c += coff + cell_start[row + i_b + 1] - p0
                    _circles_of(x, y, packed, items, coff, p0, ge, gi, e0, n_c)
                    for e in range(e0, n_c):
                        rh = g_rho[e]
                        g = gi[e]
                        if _before(rh, g, best, best_c):
                            best = rh
                            best_c = g
                        if exact and rh <= r0:
                            grp = gid[g]
                            nt = _list_once(grp, gcirc, touched, nt)
                            if _before(rh, g, gbest[grp], gcirc[grp]):
                                gbest[grp] = rh
                                gcirc[grp] = g
            if cut and not best < rc - rmax - tol:  # (the circles cut off are at least rc - rmax away)
                best, best_c = _nearest_in(x, y, packed, items, cell_start, coff, celloff, nx, ny, ci, cj, k)
                cut = False
        if use_lidar and best <= 0.0:  # the sensor inside a circle: the lowest such (each one was visited)
            for e in range(n_c):
                if g_rho[e] <= 0.0 and (inside < 0 or gi[e] < inside):
                    inside = gi[e]
        if use_lidar and inside < 0 and n_c:
            # the first echoes, nearest circles first (a list of the circles in each of _BINS bins of the
            # range), skipping those already hidden, until every beam has an echo nearer than the next bin
            w = _BINS / max_range
            for i in range(n_c):  # the circles' sectors and bins, in one loop
                u = _poly_atan2(-g_ey[i], -g_ex[i]) * per_rad
                kc, k0, k1, sure[i] = _span_fast(u, g_r[i], g_dist[i], per_rad, half, margin)
                ks[0, i], ks[1, i], ks[2, i] = k0, k1, kc
                t_bin[i] = int(min(g_rho[i] * w, _BINS))  # (_BINS: beyond the range, never visited)
            for i in range(n_c):  # the unsure sectors from _span (about one circle in a hundred; in a loop of
                # their own, which keeps the bins' loop below small)
                if not sure[i] and t_bin[i] < _BINS:
                    kc, k0, k1 = _span(-g_ex[i], -g_ey[i], g_r[i], g_dist[i], per_rad, half)
                    ks[0, i], ks[1, i], ks[2, i] = k0, k1, kc
            for t in range(_BINS + 1):
                bins[t] = -1
            n_e = 0  # the circles on the scan, listed at the start of order
            for i in range(n_c - 1, -1, -1):  # (a list per bin, in the order of the circles)
                t = t_bin[i]
                nxt[i] = bins[t]
                bins[t] = i
            k_open = 0
            for t in range(_BINS):
                if bins[t] < 0:
                    continue
                if t % 8 == 0 and t and not sc[k_open] >= t / w:
                    # every eighth of the range, once the beam last found without an echo nearer than this
                    # has one: is there still such a beam? If not, every circle left is hidden
                    k_open = -1
                    for kb in range(n_beams):
                        if sc[kb] >= t / w:
                            k_open = kb
                            break
                    if k_open < 0:
                        break
                i = bins[t]
                while i >= 0:
                    ui = np.uint64(i)
                    rh = g_rho[ui]
                    k0 = ks[0, ui]
                    k1 = ks[1, ui]
                    kw = k0 + n_beams if k0 < 0 else k0
                    if not _hidden(kw + n_beams if kw < 0 else kw, k1 - k0, rh, sc):  # (k0 >= -2 n_beams)
                        _echo_span(-g_ex[ui], -g_ey[ui], g_r[ui], rh, ks[2, ui], k0, k1, sc, cos, sin, par)
                        order[n_e] = i
                        n_e += 1
                    i = nxt[ui]
        safe[q] = best
        # the laser's readings per obstacle
        ns = 0
        if use_lidar:
            if inside >= 0:
                kb = _inside_reading(x - cx[inside], y - cy[inside], sc, par)
                grp = gid[inside]
                seen[0] = grp
                ns = 1
                lbest[grp] = 0.0
                lcirc[grp] = inside
                lbeam[grp] = kb
            else:
                for o in range(n_e):
                    i = np.uint64(order[o])
                    v, kb = _seen_by(
                        -g_ex[i], -g_ey[i], g_r[i], g_rho[i], ks[0, i], ks[1, i], ks[2, i], sc, cos, sin, par
                    )
                    if kb < 0:
                        continue
                    g = gi[i]
                    grp = np.uint64(gid[np.uint64(g)])
                    ns = _list_once(grp, lcirc, seen, ns)
                    if _before(v, g, lbest[grp], lcirc[grp]):
                        lbest[grp] = v
                        lcirc[grp] = g
                        lbeam[grp] = kb
        # the controller's rows
        cnt = 0
        rr = rows_rho[q]
        ru = rows_ux[q]
        rv = rows_uy[q]
        if exact:
            _sort_head(touched, nt)
            for t in range(nt):
                grp = touched[t]
                if cnt < K:
                    _exact_row(x, y, cx, cy, gcirc[grp], gbest[grp], rr, ru, rv, cnt)
                cnt += 1
            if best > r0 and best_c >= 0:
                if cnt < K:
                    _exact_row(x, y, cx, cy, best_c, best, rr, ru, rv, cnt)
                cnt += 1
        else:
            nw = 0
            for t in range(ns):  # the seen obstacles within rho0, in the order of the groups
                if lbest[seen[t]] <= r0:
                    touched[nw] = seen[t]
                    nw += 1
            if nw == 0 and ns:  # none within rho0: the nearest seen one alone (ties: the lowest obstacle)
                near_g = seen[0]
                for t in range(1, ns):
                    if _before(lbest[seen[t]], seen[t], lbest[near_g], near_g):
                        near_g = seen[t]
                touched[0] = near_g
                nw = 1
            _sort_head(touched, nw)
            for t in range(nw):
                grp = touched[t]
                if cnt < K:
                    rr[cnt] = lbest[grp]
                    ru[cnt] = -cos[lbeam[grp]]
                    rv[cnt] = -sin[lbeam[grp]]
                cnt += 1
        for t in range(cnt, K):
            rr[t] = np.inf
            ru[t] = 0.0
            rv[t] = 0.0
        counts[q] = cnt
        if cnt > need:
            need = cnt
        if group_range.shape[0]:
            for t in range(group_range.shape[0]):
                group_range[t] = np.inf
                group_beam[t] = -1
            for t in range(ns):
                grp = seen[t]
                group_range[grp] = lbest[grp]
                group_beam[grp] = lbeam[grp]
        # reset the scratch
        for t in range(nt):
            grp = touched[t]
            gbest[grp] = np.inf
            gcirc[grp] = _UNSET
        for t in range(ns):
            grp = seen[t]
            lbest[grp] = np.inf
            lcirc[grp] = _UNSET
            lbeam[grp] = -1
    return need
