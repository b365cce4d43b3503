"""The paper's fitness (equations 3.5 to 3.8, Algorithm 1) of a path ``q_0 .. q_n``.

- ``safe_k = min_i rho_i(q_k) - R_r - margin`` (3.5); Algorithm 1 multiplies negative values by ``w``.
- The window A..B: the positions with ``safe_k <= band``, plus the position of closest approach.
- ``d = sum over the window of (s_k / S)^2`` (3.6).
- ``alphapath = sum_k (astep_k / pi)^2``, ``astep_k`` the turn between consecutive segments (3.7).
- ``F = w1 * alphapath + w2 * d`` (3.8); a path that does not reach the goal has ``F = +inf``.

:func:`path_fitness` scores one path from its points: with :func:`safe_values`, :func:`algorithm1`,
:func:`window_mask` and :func:`turn_angles` it is the reference, the specification. Beside it, one array
kernel (:func:`turn_term`, :func:`window_term` and :func:`closest_term`, with which the batched planner
accumulates the same terms step by step) and one scalar kernel (:class:`FitnessTracker`, one robot moving
in the pymunk world). The tests compare both kernels with the reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vo_gym.core.config import FitnessConfig, RobotConfig
from vo_gym.core.forces import obstacle_geometry

__all__ = [
    "FitnessTerms",
    "algorithm1",
    "safe_values",
    "turn_angles",
    "turn_term",
    "window_term",
    "closest_term",
    "window_mask",
    "path_fitness",
    "combine",
    "FitnessTracker",
]


@dataclass(frozen=True)
class FitnessTerms:
    """The terms of the fitness for one path (floats) or a batch (arrays of shape ``(B,)``).

    Attributes:
        alphapath: equation (3.7).
        d: equation (3.6) over the window.
        fitness: ``w1 * alphapath + w2 * d`` for reached paths, ``+inf`` for the others.
        min_safe: the smallest ``safe`` along the path, metres (negative: inside the margin).
        reached: whether the path reached the goal.
    """

    alphapath: np.ndarray | float
    d: np.ndarray | float
    fitness: np.ndarray | float
    min_safe: np.ndarray | float
    reached: np.ndarray | bool


def algorithm1(safe: np.ndarray, w: float) -> np.ndarray:
    """Algorithm 1: ``safe * w`` where ``safe < 0``, else ``safe``."""
    safe = np.asarray(safe, dtype=np.float64)
    return np.where(safe < 0, w * safe, safe)


def safe_values(points: np.ndarray, centers: np.ndarray, radii: np.ndarray, robot: RobotConfig) -> np.ndarray:
    """Equation (3.5) at each point: ``min_i rho_i - R_r - margin`` (``+inf`` with no obstacles)."""
    points = np.asarray(points, dtype=np.float64)
    if len(radii) == 0:
        return np.full(points.shape[:-1], np.inf)
    rho, _ = obstacle_geometry(points, centers, radii)
    return rho.min(axis=-1) - robot.radius - robot.margin


def turn_angles(points: np.ndarray) -> np.ndarray:
    """Turns between consecutive segments of a path, radians in (-pi, pi], shape ``(n - 1,)``."""
    seg = np.diff(np.asarray(points, dtype=np.float64), axis=0)
    a, b = seg[:-1], seg[1:]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]
    ang = np.arctan2(cross, dot)
    return np.where(ang == -np.pi, np.pi, ang)


def turn_term(prev_x: np.ndarray, prev_y: np.ndarray, new_x: np.ndarray, new_y: np.ndarray) -> np.ndarray:
    """``(astep / pi)^2`` of equation (3.7) for the turn from direction ``prev`` to ``new`` (components).

    The array kernel of :func:`turn_angles` (the batched planner's); directions need not be unit.
    """
    cross = prev_x * new_y
    cross -= prev_y * new_x
    dot = prev_x * new_x
    dot += prev_y * new_y
    a = np.arctan2(cross, dot, out=cross)
    a *= 1.0 / np.pi
    a *= a
    return a


def window_term(safe: np.ndarray, band: float, w: float, S: float) -> np.ndarray:
    """A point's share of ``d`` (3.6) if it lies in the window's band ``safe <= band``, else 0.

    The share is ``(algorithm1(safe) / S)^2``: the array kernel of :func:`algorithm1` and the sum in
    :func:`path_fitness`.
    """
    s = safe * ((1.0 / S) + ((w - 1.0) / S) * (safe < 0))
    return (s * s) * (safe <= band)


def closest_term(min_safe: np.ndarray, band: float, w: float, S: float) -> np.ndarray:
    """The closest approach's share of ``d`` when it lies outside the band (else 0: counted there)."""
    min_safe = np.asarray(min_safe, dtype=np.float64)
    outside = (min_safe > band) & np.isfinite(min_safe)
    return np.where(outside, window_term(np.where(outside, min_safe, 0.0), math.inf, w, S), 0.0)


def window_mask(safe: np.ndarray, band: float) -> np.ndarray:
    """The window A..B: positions with ``safe <= band`` plus the first position of closest approach."""
    safe = np.asarray(safe, dtype=np.float64)
    mask = safe <= band
    if safe.size and np.isfinite(safe).any():
        mask[int(np.argmin(safe))] = True
    return mask


def combine(alphapath, d, reached, cfg: FitnessConfig):
    """Equation (3.8), ``+inf`` where the goal was not reached."""
    f = cfg.w1 * np.asarray(alphapath) + cfg.w2 * np.asarray(d)
    return np.where(reached, f, np.inf)


def path_fitness(
    points: np.ndarray,
    centers: np.ndarray,
    radii: np.ndarray,
    robot: RobotConfig,
    cfg: FitnessConfig | None = None,
    reached: bool = True,
) -> FitnessTerms:
    """The fitness terms of one path ``points`` of shape ``(n, 2)`` (start and goal included)."""
    cfg = cfg or FitnessConfig()
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 2 or len(points) < 1:
        raise ValueError(f"points must be an (n, 2) array with n >= 1, got shape {points.shape}")
    if not np.all(np.isfinite(points)):
        raise ValueError("points must be finite")
    safe = safe_values(points, centers, radii, robot)
    band = cfg.band_for(robot)
    mask = window_mask(safe, band)
    s = algorithm1(safe[mask], cfg.w) / cfg.S
    d = float(np.sum(s * s)) if np.isfinite(safe).all() else 0.0
    alphapath = float(np.sum((turn_angles(points) / np.pi) ** 2))
    fit = float(combine(alphapath, d, reached, cfg))
    return FitnessTerms(alphapath, d, fit, float(safe.min()), bool(reached))


class FitnessTracker:
    """The fitness of a path that grows one point at a time (one robot, as in the pymunk world).

    ``add(point, safe)`` appends a point (``(x, y)``, metres) with its ``safe`` value; :meth:`terms`
    gives the terms of the path so far, equal to :func:`path_fitness` of the same points. The
    increment of :meth:`partial_fitness` between two calls is what
    :class:`vo_gym.sim.wrappers.FitnessReward` pays. It works on Python floats (a call costs about a
    microsecond; this is the env's per-step path) with the formulas of :func:`turn_term`,
    :func:`window_term` and :func:`closest_term`, in the same order.
    """

    __slots__ = (
        "cfg",
        "band",
        "_inv_S",
        "_neg",
        "alphapath",
        "d_band",
        "min_safe",
        "n_points",
        "_last",
        "_dir",
    )

    def __init__(self, robot: RobotConfig, cfg: FitnessConfig | None = None) -> None:
        self.cfg = cfg or FitnessConfig()
        self.band = self.cfg.band_for(robot)
        self._inv_S = 1.0 / self.cfg.S
        self._neg = (self.cfg.w - 1.0) / self.cfg.S
        self.reset()

    def reset(self) -> None:
        self.alphapath = 0.0
        self.d_band = 0.0
        self.min_safe = math.inf
        self.n_points = 0
        self._last: tuple[float, float] | None = None
        self._dir: tuple[float, float] | None = None

    def add(self, point, safe: float) -> None:
        x, y = float(point[0]), float(point[1])
        last = self._last
        if last is not None:
            sx, sy = x - last[0], y - last[1]
            prev = self._dir
            if prev is not None:
                cross = prev[0] * sy - prev[1] * sx
                dot = prev[0] * sx + prev[1] * sy
                a = math.atan2(cross, dot) * (1.0 / math.pi)
                self.alphapath += a * a
            self._dir = (sx, sy)
        self._last = (x, y)
        self.n_points += 1
        safe = float(safe)
        if safe <= self.band and math.isfinite(safe):
            s = safe * (self._inv_S + self._neg * (safe < 0))
            self.d_band += s * s
        if safe < self.min_safe:
            self.min_safe = safe

    def stay(self, safe: float) -> None:
        """The robot stood still (a differential-drive robot turning on the spot, stopped): no point is
        added, but the closest approach takes ``safe`` (obstacles may have moved)."""
        safe = float(safe)
        if safe < self.min_safe:
            self.min_safe = safe

    @property
    def d(self) -> float:
        m = self.min_safe
        if m > self.band and math.isfinite(m):
            s = m * self._inv_S
            return self.d_band + s * s
        return self.d_band

    def partial_fitness(self) -> float:
        """``w1 * alphapath + w2 * d`` of the path so far, as if it ended here (finite)."""
        return self.cfg.w1 * self.alphapath + self.cfg.w2 * self.d

    def terms(self, reached: bool) -> FitnessTerms:
        f = self.partial_fitness() if reached else math.inf
        return FitnessTerms(self.alphapath, self.d, f, self.min_safe, bool(reached))
