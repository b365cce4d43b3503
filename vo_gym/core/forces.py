"""The potential field of docs/model.md: attraction (3.1), repulsion (3.2), the virtual obstacle (3.3, 3.4).

All functions work on arrays: robot positions of shape ``(..., 2)``, obstacle distances of shape
``(..., n)``. Lengths are in metres. The controller used by the planner and by the pymunk world is
:func:`step_direction`; it is written so that ``lam = 0`` (the limit of a virtual obstacle of
infinite strength) and large ``lam`` give finite, NaN-free directions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from vo_gym.core.config import FieldConfig

__all__ = [
    "obstacle_geometry",
    "attraction",
    "repulsion",
    "virtual_obstacle_distance",
    "virtual_obstacle_position",
    "virtual_obstacle_magnitude",
    "virtual_obstacle_force",
    "total_force",
    "lambda_weights",
    "step_direction",
    "direction_xy",
    "direction_scalar",
    "attractive_potential",
    "repulsive_potential",
]


def obstacle_geometry(
    q: np.ndarray, centers: np.ndarray, radii: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Distances to obstacle surfaces and the unit vectors from each centre towards the robot.

    Args:
        q: robot positions, shape ``(..., 2)``.
        centers: obstacle centres, shape ``(n, 2)``; radii: shape ``(n,)``.

    Returns:
        ``rho`` of shape ``(..., n)`` (``|q - c_i| - r_i``, negative inside an obstacle) and
        ``grad`` of shape ``(..., n, 2)`` (zero where the robot stands on a centre).
    """
    q = np.asarray(q, dtype=np.float64)
    diff = q[..., None, :] - np.asarray(centers, dtype=np.float64)
    dist = np.hypot(diff[..., 0], diff[..., 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        grad = np.where(dist[..., None] > 0, diff / dist[..., None], 0.0)
    return dist - np.asarray(radii, dtype=np.float64), grad


def attraction(q: np.ndarray, goal: np.ndarray, zeta: float = 1.0) -> np.ndarray:
    """Equation (3.1): ``zeta * (q_g - q_r)``, shape ``(..., 2)``."""
    return zeta * (np.asarray(goal, dtype=np.float64) - np.asarray(q, dtype=np.float64))


def _repulsion_magnitude(rho: np.ndarray, eta: float, rho0: float, rho_floor: float) -> np.ndarray:
    """``eta (1/rho - 1/rho0) / rho^2`` where ``rho <= rho0``, else 0 (``rho`` floored)."""
    inv = 1.0 / np.maximum(rho, rho_floor)
    # a multiplication by the mask is several times faster than np.where here (the hot path)
    return (eta * (inv - 1.0 / rho0) * inv * inv) * (rho <= rho0)


def repulsion(
    rho: np.ndarray,
    grad: np.ndarray,
    eta: float = 1.0,
    rho0: float = 2.0,
    rho_floor: float = 1e-6,
    *,
    per_obstacle: bool = False,
) -> np.ndarray:
    """Equation (3.2) summed over obstacles (or per obstacle with ``per_obstacle=True``).

    ``rho`` has shape ``(..., n)`` and ``grad`` ``(..., n, 2)``. Distances below ``rho_floor`` are
    raised to it, so that a robot on or inside an obstacle is pushed out by a large finite force.
    """
    f = _repulsion_magnitude(np.asarray(rho, dtype=np.float64), eta, rho0, rho_floor)[..., None] * grad
    return f if per_obstacle else f.sum(axis=-2)


def virtual_obstacle_distance(rho_g: np.ndarray, rho_min: np.ndarray) -> np.ndarray:
    """Equation (3.4): ``(rho_g + min_i rho_i) / 2`` (``min`` over no obstacles is infinity)."""
    return 0.5 * (np.asarray(rho_g, dtype=np.float64) + np.asarray(rho_min, dtype=np.float64))


def virtual_obstacle_position(q: np.ndarray, goal: np.ndarray, rho_vo: np.ndarray) -> np.ndarray:
    """Where the virtual obstacle stands: ``rho_vo`` behind the robot, on the goal-robot line.

    ``q_vo = q_r - rho_vo * (q_g - q_r) / rho_g``: on the far side of the robot from the goal, so
    that its repulsion pushes the robot towards the goal.
    """
    q = np.asarray(q, dtype=np.float64)
    dg = np.asarray(goal, dtype=np.float64) - q
    rho_g = np.hypot(dg[..., 0], dg[..., 1])
    return q - np.asarray(rho_vo)[..., None] * dg / rho_g[..., None]


def virtual_obstacle_magnitude(rho_vo: np.ndarray, eta: float = 1.0, rho0: float = 2.0) -> np.ndarray:
    """The virtual obstacle's strength before the ``1 / lam^3`` scaling.

    ``eta (1/rho_vo - 1/rho0) / rho_vo^2`` where ``rho_vo <= rho0``, else 0 (``rho_vo > 0``).
    """
    rho_vo = np.asarray(rho_vo, dtype=np.float64)
    if np.any(rho_vo <= 0):
        raise ValueError(f"rho_vo must be > 0, got {rho_vo!r}")
    inv = 1.0 / rho_vo
    return (eta * (inv - 1.0 / rho0) * inv * inv) * (rho_vo <= rho0)


def virtual_obstacle_force(
    q: np.ndarray,
    goal: np.ndarray,
    rho_min: np.ndarray,
    lam: np.ndarray,
    eta: float = 1.0,
    rho0: float = 2.0,
) -> np.ndarray:
    """Equation (3.3) as docs/model.md reads it: ``(eta / lam^3)(1/rho_vo - 1/rho0)(1/rho_vo^2) u_g``.

    ``u_g`` is the unit vector from the robot to the goal. ``lam`` must be > 0 here: the force is
    unbounded as ``lam -> 0``; :func:`step_direction` handles that limit.
    """
    lam = np.asarray(lam, dtype=np.float64)
    if np.any(~np.isfinite(lam)) or np.any(lam <= 0):
        raise ValueError(
            f"lam must be finite and > 0 for the force itself, got {lam!r}; the lam = 0 limit is "
            "handled by step_direction"
        )
    q = np.asarray(q, dtype=np.float64)
    dg = np.asarray(goal, dtype=np.float64) - q
    rho_g = np.hypot(dg[..., 0], dg[..., 1])
    rho_vo = virtual_obstacle_distance(rho_g, rho_min)
    mag = virtual_obstacle_magnitude(rho_vo, eta, rho0) / lam**3
    return mag[..., None] * dg / rho_g[..., None]


def total_force(
    q: np.ndarray,
    goal: np.ndarray,
    centers: np.ndarray,
    radii: np.ndarray,
    lam: np.ndarray | None,
    field: FieldConfig | None = None,
    rho_floor: float = 1e-6,
) -> np.ndarray:
    """``F_att + sum_i f_i + F_vo`` at positions ``q`` (``lam=None``: classic APF, no virtual obstacle)."""
    fc = field or FieldConfig()
    rho, grad = obstacle_geometry(q, centers, radii)
    f = attraction(q, goal, fc.zeta) + repulsion(rho, grad, fc.eta, fc.rho0, rho_floor)
    if lam is None:
        return f
    rho_min = rho.min(axis=-1) if rho.shape[-1] else np.full(rho.shape[:-1], np.inf)
    return f + virtual_obstacle_force(q, goal, rho_min, lam, fc.eta, fc.rho0)


def lambda_weights(lam: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Per-lam weights ``(c_field, c_vo)`` with ``F / |F| = normalise(c_field G + c_vo k u_g)``.

    ``G`` is attraction plus repulsion, ``k u_g`` the virtual obstacle before its ``1/lam^3``. For
    ``lam < 1`` the force is multiplied by ``lam^3`` (``c_field = lam^3, c_vo = 1``), for ``lam >= 1``
    left as it is (``c_field = 1, c_vo = 1/lam^3``): both finite for every ``lam >= 0``, and the
    direction is unchanged because the factor is positive. ``lam=None`` gives the classic APF.
    """
    if lam is None:
        return np.ones(1), np.zeros(1)
    lam = np.asarray(lam, dtype=np.float64)
    small = lam < 1.0
    with np.errstate(divide="ignore", over="ignore"):
        c_field = np.where(small, lam**3, 1.0)
        c_vo = np.where(small, 1.0, 1.0 / np.where(small, 1.0, lam) ** 3)
    return c_field, c_vo


def _field_xy(dgx, dgy, rho, ux, uy, scale, field: FieldConfig, rho_floor: float):
    """``scale * (zeta dg + sum_i f_i)`` on split components (obstacle-major ``rho, ux, uy``)."""
    inv_rho0 = 1.0 / field.rho0
    gx = (scale * field.zeta) * dgx
    gy = (scale * field.zeta) * dgy
    for j in range(rho.shape[0]):
        inv = np.maximum(rho[j], rho_floor)
        np.divide(1.0, inv, out=inv)
        mag = inv - inv_rho0
        np.maximum(mag, 0.0, out=mag)
        mag *= inv
        mag *= inv
        mag *= scale * field.eta
        gx += mag * ux[j]
        gy += mag * uy[j]
    return gx, gy


def direction_xy(
    dgx: np.ndarray,
    dgy: np.ndarray,
    rho_g: np.ndarray,
    rho: np.ndarray,
    ux: np.ndarray,
    uy: np.ndarray,
    c_field: np.ndarray,
    c_vo: np.ndarray,
    field: FieldConfig,
    rho_floor: float = 1e-6,
    *,
    rho_min: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`step_direction` on split components, obstacle-major: the planner's hot path.

    ``dgx, dgy, rho_g`` have shape ``(m,)``; ``rho, ux, uy`` shape ``(n, m)`` (obstacle first, so
    that sums and minima over obstacles are element-wise); ``rho_min`` may be passed when the
    caller has it. Returns ``(dx, dy, stuck)``.
    """
    fc = field
    inv_rho0 = 1.0 / fc.rho0
    n = rho.shape[0]
    # In place, one obstacle row at a time: np.where and reductions over a short axis are several
    # times slower. ``max(1/rho - 1/rho0, 0)`` equals ``(1/rho - 1/rho0) * (rho <= rho0)``.
    # the virtual obstacle, before its 1/lam^3: k = eta (1/rho_vo - 1/rho0) / rho_vo^2 / rho_g
    if n:
        if rho_min is None:
            rho_min = rho[0] if n == 1 else rho.min(axis=0)
        rho_vo = rho_g + rho_min
        rho_vo *= 0.5
        if rho_vo.min() < rho_floor:  # only possible inside an obstacle
            np.maximum(rho_vo, rho_floor, out=rho_vo)
        inv = np.divide(1.0, rho_vo, out=rho_vo)
        k = inv - inv_rho0
        np.maximum(k, 0.0, out=k)
        k *= inv
        k *= inv
    else:
        k = np.zeros_like(rho_g)
    k *= c_vo
    if fc.eta != 1.0:
        k *= fc.eta
    k /= rho_g
    # c_field * F = c_field * (zeta dg + sum f_i) + k dg
    ce = c_field * fc.eta if fc.eta != 1.0 else c_field
    coef = c_field * fc.zeta if fc.zeta != 1.0 else c_field.copy()
    coef += k
    dx = coef * dgx
    dy = coef * dgy
    for j in range(n):
        inv = np.maximum(rho[j], rho_floor)
        np.divide(1.0, inv, out=inv)
        mag = inv - inv_rho0
        np.maximum(mag, 0.0, out=mag)
        mag *= inv
        mag *= inv
        mag *= ce
        dx += mag * ux[j]
        dy += mag * uy[j]
    norm = dx * dx
    norm += dy * dy
    stuck = norm == 0
    if stuck.any():
        # lam = 0 with the virtual obstacle out of range: the limit is the plain field.
        lim = stuck & (c_field == 0)
        if lim.any():
            gx, gy = _field_xy(dgx[lim], dgy[lim], rho[:, lim], ux[:, lim], uy[:, lim], 1.0, fc, rho_floor)
            dx[lim] = gx
            dy[lim] = gy
            norm = dx * dx + dy * dy
            stuck = norm == 0
        norm[stuck] = np.inf
    np.sqrt(norm, out=norm)
    np.divide(1.0, norm, out=norm)
    dx *= norm
    dy *= norm
    return dx, dy, stuck


def _add_repulsion(
    dx: float, dy: float, rho: Sequence[float], ux: Sequence[float], uy: Sequence[float],
    scale: float, inv_rho0: float, rho_floor: float,
) -> tuple[float, float]:
    """``(dx, dy) + scale * sum_i (1/rho_i - 1/rho0) / rho_i^2 * u_i``, obstacle by obstacle, in order."""
    for r, vx, vy in zip(rho, ux, uy):
        inv = 1.0 / (r if r > rho_floor else rho_floor)
        mag = inv - inv_rho0
        if mag > 0.0:
            mag *= inv
            mag *= inv
            mag *= scale
            dx += mag * vx
            dy += mag * vy
    return dx, dy


def direction_scalar(
    dgx: float,
    dgy: float,
    rho_g: float,
    rho: Sequence[float],
    ux: Sequence[float],
    uy: Sequence[float],
    c_field: float,
    c_vo: float,
    fc: FieldConfig,
    rho_floor: float,
) -> tuple[float, float, bool]:
    """:func:`direction_xy` for one robot, in the same order of operations, on Python floats.

    ``rho, ux, uy`` are sequences of the ``n`` sensed obstacles. Per call it is several times faster
    than the array version for one robot (the pymunk world's hot path); tests check that both give
    the same directions.
    """
    eta = fc.eta
    inv_rho0 = 1.0 / fc.rho0
    # the virtual obstacle, before its 1/lam^3: k = eta (1/rho_vo - 1/rho0) / rho_vo^2 / rho_g
    if rho:
        rho_vo = rho_g + min(rho)
        rho_vo *= 0.5
        if rho_vo < rho_floor:  # only possible inside an obstacle
            rho_vo = rho_floor
        inv = 1.0 / rho_vo
        k = inv - inv_rho0
        if k < 0.0:
            k = 0.0
        k *= inv
        k *= inv
    else:
        k = 0.0
    k *= c_vo
    if eta != 1.0:
        k *= eta
    k /= rho_g
    # c_field * F = c_field * (zeta dg + sum f_i) + k dg
    ce = c_field * eta if eta != 1.0 else c_field
    coef = c_field * fc.zeta if fc.zeta != 1.0 else c_field
    coef += k
    dx, dy = _add_repulsion(coef * dgx, coef * dgy, rho, ux, uy, ce, inv_rho0, rho_floor)
    norm = dx * dx
    norm += dy * dy
    if norm == 0.0 and c_field == 0.0:
        # lam = 0 with the virtual obstacle out of range: the limit is the plain field
        dx, dy = _add_repulsion(fc.zeta * dgx, fc.zeta * dgy, rho, ux, uy, eta, inv_rho0, rho_floor)
        norm = dx * dx + dy * dy
    if norm == 0.0:
        return 0.0, 0.0, True
    norm = 1.0 / math.sqrt(norm)
    return dx * norm, dy * norm, False


def step_direction(
    dg: np.ndarray,
    rho_g: np.ndarray,
    rho: np.ndarray,
    grad: np.ndarray,
    c_field: np.ndarray,
    c_vo: np.ndarray,
    field: FieldConfig,
    rho_floor: float = 1e-6,
) -> tuple[np.ndarray, np.ndarray]:
    """The controller: the unit direction of ``F_att + sum f_i + F_vo`` from sensed distances.

    Args:
        dg: ``q_g - q_r``, shape ``(m, 2)``; ``rho_g`` its norm (> 0), shape ``(m,)``.
        rho: distances to the obstacles' surfaces, ``(m, n)``; ``grad`` unit vectors from the
            obstacles to the robot, ``(m, n, 2)``. With a laser these are what the beams measure.
        c_field, c_vo: from :func:`lambda_weights`, shape ``(m,)`` or broadcastable.
        field: the gains; rho_floor: see :class:`vo_gym.core.config.PlannerConfig`.

    Returns:
        ``(direction, stuck)``: unit vectors ``(m, 2)`` and a mask of positions where the force is
        exactly zero (a local minimum; the direction there is zero).
    """
    dg = np.asarray(dg, dtype=np.float64)
    rho = np.asarray(rho, dtype=np.float64)
    grad = np.asarray(grad, dtype=np.float64)
    m = dg.shape[0]
    cf = np.broadcast_to(np.asarray(c_field, dtype=np.float64), (m,))
    cv = np.broadcast_to(np.asarray(c_vo, dtype=np.float64), (m,))
    dx, dy, stuck = direction_xy(
        dg[:, 0], dg[:, 1], np.asarray(rho_g, dtype=np.float64), rho.T, grad[..., 0].T,
        grad[..., 1].T, cf, cv, field, rho_floor,
    )
    return np.stack((dx, dy), axis=-1), stuck


def attractive_potential(q: np.ndarray, goal: np.ndarray, zeta: float = 1.0) -> np.ndarray:
    """``0.5 zeta |q_g - q_r|^2``, whose negative gradient is (3.1)."""
    dg = np.asarray(goal, dtype=np.float64) - np.asarray(q, dtype=np.float64)
    return 0.5 * zeta * (dg[..., 0] ** 2 + dg[..., 1] ** 2)


def repulsive_potential(rho: np.ndarray, eta: float = 1.0, rho0: float = 2.0) -> np.ndarray:
    """``0.5 eta (1/rho - 1/rho0)^2`` where ``rho <= rho0``, else 0, summed over the last axis.

    Its negative gradient is (3.2). Infinite at ``rho = 0``.
    """
    rho = np.asarray(rho, dtype=np.float64)
    with np.errstate(divide="ignore"):
        u = np.where(rho <= rho0, 0.5 * eta * (1.0 / rho - 1.0 / rho0) ** 2, 0.0)
    return u.sum(axis=-1)
