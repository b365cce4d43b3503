"""The potential field of docs/model.md: attraction (3.1), repulsion (3.2), the virtual obstacle (3.3, 3.4).

Three layers, each equation written once in each:

- The reference: one short function per equation (:func:`attraction`, :func:`repulsion`,
  :func:`virtual_obstacle_distance`, :func:`virtual_obstacle_force`, ...) and the controller built
  from them, :func:`reference_direction`. They are the specification; they work on arrays of
  positions ``(..., 2)`` and distances ``(..., n)`` and favour clarity over speed.
- The array kernel :func:`direction_xy`: the same controller on split components for a batch of
  robots, the batched planner's hot path (and :func:`step_direction`, a shape adapter of it).
- The scalar kernel :func:`direction_scalar`: the same controller for one robot on Python floats,
  the pymunk world's hot path.

The tests compare both kernels with the reference on random inputs and edge cases. The kernels
also follow the alternative readings that the reproduction compares (``push`` and the strength
exponent of :func:`lambda_weights`); docs/model.md's reading is the default everywhere.

``lam = 0`` (the limit of a virtual obstacle of infinite strength) and large ``lam`` give finite,
NaN-free directions. Lengths are in metres.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from vo_gym.core.config import FieldConfig

__all__ = [
    "PUSHES",
    "obstacle_geometry",
    "group_geometry",
    "attraction",
    "repulsion_magnitude",
    "repulsion",
    "virtual_obstacle_distance",
    "virtual_obstacle_position",
    "virtual_obstacle_magnitude",
    "virtual_obstacle_force",
    "total_force",
    "lambda_weights",
    "reference_direction",
    "step_direction",
    "direction_xy",
    "nearest_of_groups",
    "repulsion_sums",
    "direction_sums",
    "direction_scalar",
    "attractive_potential",
    "repulsive_potential",
]

#: Where the virtual obstacle pushes the robot: ``"goal"`` (docs/model.md: it stands behind the robot
#: on the goal line) or ``"obstacle"`` (an alternative reading: behind the robot on the line from the
#: nearest obstacle, so that it pushes the robot towards that obstacle; for the reproduction only).
PUSHES = ("goal", "obstacle")


def _check_push(push: str) -> str:
    if push not in PUSHES:
        raise ValueError(f"push must be one of {PUSHES}, got {push!r}")
    return push


# ---------------------------------------------------------------------------------------------------
# the reference: one function per equation
# ---------------------------------------------------------------------------------------------------


def obstacle_geometry(
    q: np.ndarray, centers: np.ndarray, radii: np.ndarray, groups: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Distances to obstacle surfaces and the unit vectors from each centre towards the robot.

    Args:
        q: robot positions, shape ``(..., 2)``.
        centers: obstacle centres, shape ``(n, 2)``; radii: shape ``(n,)``.
        groups: ``None`` (each circle is an obstacle), or the obstacle id of each circle, shape ``(n,)``
            (``Scenario.groups``): see :func:`group_geometry`.

    Returns:
        ``rho`` of shape ``(..., n)`` (``|q - c_i| - r_i``, negative inside an obstacle) and
        ``grad`` of shape ``(..., n, 2)`` (zero where the robot stands on a centre); with ``groups``,
        one column per obstacle instead of per circle.
    """
    q = np.asarray(q, dtype=np.float64)
    diff = q[..., None, :] - np.asarray(centers, dtype=np.float64)
    dist = np.hypot(diff[..., 0], diff[..., 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        grad = np.where(dist[..., None] > 0, diff / dist[..., None], 0.0)
    rho = dist - np.asarray(radii, dtype=np.float64)
    return (rho, grad) if groups is None else group_geometry(rho, grad, groups)


def group_geometry(rho: np.ndarray, grad: np.ndarray, groups: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-circle geometry to per-obstacle geometry, for obstacles made of several circles.

    An obstacle ``j`` is the union of the circles with ``groups == j`` (docs/model.md, "Obstacles on a
    grid"): ``rho_j = min_{i in j} rho_i``, and ``grad rho_j`` is the unit vector from the nearest circle's
    centre to the robot (the first of the group on ties). ``rho`` ``(..., n)`` and ``grad`` ``(..., n, 2)``
    are :func:`obstacle_geometry`'s per circle; the result has one column per distinct id, in increasing
    order of the ids. The repulsion (3.2) of the field then sums one push per obstacle; the minimum of
    (3.4) and (3.5) is the same over obstacles as over circles.
    """
    ids, index = np.unique(np.asarray(groups), return_inverse=True)
    rho = np.asarray(rho, dtype=np.float64)
    out_rho = np.empty(rho.shape[:-1] + (len(ids),))
    out_grad = np.empty(rho.shape[:-1] + (len(ids), 2))
    for j in range(len(ids)):
        members = np.flatnonzero(index == j)
        nearest = members[np.argmin(rho[..., members], axis=-1)]  # (...,): the nearest circle of the group
        out_rho[..., j] = np.take_along_axis(rho, nearest[..., None], axis=-1)[..., 0]
        out_grad[..., j, :] = np.take_along_axis(grad, nearest[..., None, None], axis=-2)[..., 0, :]
    return out_rho, out_grad


def attraction(q: np.ndarray, goal: np.ndarray, zeta: float = 1.0) -> np.ndarray:
    """Equation (3.1): ``zeta * (q_g - q_r)``, shape ``(..., 2)``."""
    return zeta * (np.asarray(goal, dtype=np.float64) - np.asarray(q, dtype=np.float64))


def repulsion_magnitude(
    rho: np.ndarray, eta: float = 1.0, rho0: float = 2.0, rho_floor: float = 1e-6
) -> np.ndarray:
    """The size of equation (3.2): ``eta (1/rho - 1/rho0) / rho^2`` where ``rho <= rho0``, else 0.

    Distances below ``rho_floor`` are raised to it, so that a robot on or inside an obstacle is
    pushed out by a large finite force. The virtual obstacle (3.3) has the same size at ``rho_vo``.
    """
    rho = np.asarray(rho, dtype=np.float64)
    inv = 1.0 / np.maximum(rho, rho_floor)
    return np.where(rho <= rho0, eta * (inv - 1.0 / rho0) * inv * inv, 0.0)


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

    ``rho`` has shape ``(..., n)`` and ``grad`` ``(..., n, 2)``; see :func:`repulsion_magnitude`.
    """
    f = repulsion_magnitude(rho, eta, rho0, rho_floor)[..., None] * grad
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
    """The virtual obstacle's strength before the ``1 / lam^3`` scaling (``rho_vo > 0``).

    Equation (3.3): :func:`repulsion_magnitude` at the virtual obstacle's distance ``rho_vo``.
    """
    rho_vo = np.asarray(rho_vo, dtype=np.float64)
    if np.any(rho_vo <= 0):
        raise ValueError(f"rho_vo must be > 0, got {rho_vo!r}")
    return repulsion_magnitude(rho_vo, eta, rho0, 0.0)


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
    unbounded as ``lam -> 0``; :func:`reference_direction` and the kernels handle that limit.
    """
    lam = np.asarray(lam, dtype=np.float64)
    if np.any(~np.isfinite(lam)) or np.any(lam <= 0):
        raise ValueError(
            f"lam must be finite and > 0 for the force itself, got {lam!r}; the lam = 0 limit is "
            "handled by the step direction"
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
    *,
    groups: np.ndarray | None = None,
) -> np.ndarray:
    """``F_att + sum_i f_i + F_vo`` at positions ``q`` (``lam=None``: classic APF, no virtual obstacle).

    ``groups``: the obstacle id of each circle (``Scenario.groups``), one push per obstacle; ``None``: one
    per circle."""
    fc = field or FieldConfig()
    rho, grad = obstacle_geometry(q, centers, radii, groups)
    f = attraction(q, goal, fc.zeta) + repulsion(rho, grad, fc.eta, fc.rho0, rho_floor)
    if lam is None:
        return f
    rho_min = rho.min(axis=-1) if rho.shape[-1] else np.full(rho.shape[:-1], np.inf)
    return f + virtual_obstacle_force(q, goal, rho_min, lam, fc.eta, fc.rho0)


def lambda_weights(lam: np.ndarray | None, exponent: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """Per-lam weights ``(c_field, c_vo)`` with ``F / |F| = normalise(c_field G + c_vo k u)``.

    ``G`` is attraction plus repulsion, ``k u`` the virtual obstacle before its ``1/lam^exponent``
    (docs/model.md: ``exponent = 3``; 1 and 2 are alternative readings of eq. 3.3). For ``lam < 1``
    the force is multiplied by ``lam^exponent`` (``c_field = lam^exponent, c_vo = 1``), for
    ``lam >= 1`` left as it is (``c_field = 1, c_vo = 1/lam^exponent``): both finite for every
    ``lam >= 0``, and the direction is unchanged because the factor is positive. ``lam=None`` gives
    the classic APF.
    """
    if lam is None:
        return np.ones(1), np.zeros(1)
    lam = np.asarray(lam, dtype=np.float64)
    p = float(exponent)
    small = lam < 1.0
    with np.errstate(divide="ignore", over="ignore"):
        c_field = np.where(small, lam**p, 1.0)
        c_vo = np.where(small, 1.0, 1.0 / np.where(small, 1.0, lam) ** p)
    return c_field, c_vo


def reference_direction(
    q: np.ndarray,
    goal: np.ndarray,
    centers: np.ndarray,
    radii: np.ndarray,
    lam: np.ndarray | None,
    field: FieldConfig | None = None,
    rho_floor: float = 1e-6,
    *,
    push: str = "goal",
    exponent: float = 3.0,
    groups: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The controller written from the equations: the unit direction of ``F_att + sum f_i + F_vo``.

    ``q`` has shape ``(m, 2)``; no position may be on the goal, where the direction to the goal
    is undefined (the planner stops within a step of it). ``lam`` has shape ``(m,)`` or is ``None``
    (the classic APF). The force is scaled by the positive factor of :func:`lambda_weights`, which does
    not change its direction; at ``lam = 0`` with the virtual obstacle out of range (``rho_vo >
    rho0``) the limit is the plain field ``G``. The virtual obstacle's distance is floored at
    ``rho_floor`` like the obstacles'. Returns ``(direction (m, 2), stuck (m,))``; ``stuck`` marks an
    exactly zero force (the direction there is 0). ``groups``: as in :func:`total_force`.
    """
    fc = field or FieldConfig()
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    rho, grad = obstacle_geometry(q, centers, radii, groups)
    dg = np.asarray(goal, dtype=np.float64) - q
    rho_g = np.hypot(dg[:, 0], dg[:, 1])
    if np.any(rho_g == 0):
        raise ValueError(
            f"q must not be on the goal {np.asarray(goal).tolist()}, got it at index {int(np.argmin(rho_g))}"
        )
    g = attraction(q, goal, fc.zeta) + repulsion(rho, grad, fc.eta, fc.rho0, rho_floor)
    c_field, c_vo = lambda_weights(lam, exponent)
    if rho.shape[1]:
        nearest = np.argmin(rho, axis=1)
        rho_min = rho[np.arange(len(q)), nearest]
        rho_vo = np.maximum(virtual_obstacle_distance(rho_g, rho_min), rho_floor)  # (3.4)
        k = repulsion_magnitude(rho_vo, fc.eta, fc.rho0, rho_floor)  # (3.3) before 1/lam^3
        u = dg / rho_g[:, None] if _check_push(push) == "goal" else -grad[np.arange(len(q)), nearest]
    else:
        k, u = np.zeros(len(q)), np.zeros_like(q)
    f = np.asarray(c_field)[:, None] * g + (np.asarray(c_vo) * k)[:, None] * u
    norm = np.hypot(f[:, 0], f[:, 1])
    limit = (norm == 0) & (np.asarray(c_field) == 0)
    f = np.where(limit[:, None], g, f)
    norm = np.hypot(f[:, 0], f[:, 1])
    stuck = norm == 0
    return np.where(stuck[:, None], 0.0, f / np.where(stuck, 1.0, norm)[:, None]), stuck


# ---------------------------------------------------------------------------------------------------
# the array kernel (the batched planner)
# ---------------------------------------------------------------------------------------------------


def _magnitude(rho: np.ndarray, inv_rho0: float, rho_floor: float, *, scratch: bool = False) -> np.ndarray:
    """:func:`repulsion_magnitude` with ``eta = 1``, in place (in ``rho`` itself if it is ``scratch``).

    ``max(1/rho - 1/rho0, 0)`` equals ``(1/rho - 1/rho0) * (rho <= rho0)``; np.where is slower here.
    """
    inv = np.maximum(rho, rho_floor, out=rho if scratch else None)
    np.divide(1.0, inv, out=inv)
    mag = inv - inv_rho0
    np.maximum(mag, 0.0, out=mag)
    mag *= inv
    mag *= inv
    return mag


def _add_repulsion_xy(dx, dy, rho, ux, uy, scale, inv_rho0: float, rho_floor: float) -> None:
    """``(dx, dy) += scale * sum_i f_i / eta`` in place, one obstacle row at a time."""
    for j in range(rho.shape[0]):
        mag = _magnitude(rho[j], inv_rho0, rho_floor)
        mag *= scale
        dx += mag * ux[j]
        dy += mag * uy[j]


def _unit(
    dx: np.ndarray,
    dy: np.ndarray,
    c_field: np.ndarray,
    plain: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(dx, dy) / |(dx, dy)|`` in place, and ``stuck``, where the force is exactly zero (``(0, 0)`` stays).

    Where it is zero with ``c_field == 0`` (lam = 0 with the virtual obstacle out of range) the limit is the
    plain field: ``plain(lim)`` gives its components at those positions, which replace ``dx, dy`` there.
    """
    norm = dx * dx
    norm += dy * dy
    stuck = norm == 0
    if np.logical_or.reduce(stuck):  # stuck.any() without its Python wrapper (the hot path)
        lim = stuck & (c_field == 0)
        if lim.any():
            dx[lim], dy[lim] = plain(lim)
            norm = dx * dx + dy * dy
            stuck = norm == 0
        norm[stuck] = np.inf
    np.sqrt(norm, out=norm)
    np.divide(1.0, norm, out=norm)
    dx *= norm
    dy *= norm
    return dx, dy, stuck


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
    push: str = "goal",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`reference_direction` on split components, obstacle-major: the planner's hot path.

    ``dgx, dgy, rho_g`` (``q_g - q_r`` and its norm, > 0: never on the goal) have shape ``(m,)``; ``rho, ux,
    uy`` shape ``(n, m)`` (obstacle first, so that sums and minima over obstacles are element-wise);
    ``rho_min`` may be passed when the caller has it. ``c_field, c_vo`` come from
    :func:`lambda_weights`; ``push`` is one of :data:`PUSHES`. Returns ``(dx, dy, stuck)``.
    """
    fc = field
    inv_rho0 = 1.0 / fc.rho0
    n = rho.shape[0]
    # the virtual obstacle, before its 1/lam^3: k = eta (1/rho_vo - 1/rho0) / rho_vo^2 (3.3, 3.4)
    if n:
        if rho_min is None:
            rho_min = rho[0] if n == 1 else rho.min(axis=0)
        rho_vo = rho_g + rho_min
        rho_vo *= 0.5
        k = _magnitude(rho_vo, inv_rho0, rho_floor, scratch=True)
    else:
        k = np.zeros_like(rho_g)
    k *= c_vo
    if fc.eta != 1.0:
        k *= fc.eta
    # c_field * F = c_field * (zeta dg + sum f_i) + k u
    coef = c_field * fc.zeta if fc.zeta != 1.0 else c_field
    if push == "goal" or _check_push(push) == "goal":  # u = dg / rho_g
        k /= rho_g
        coef = coef + k
        dx = coef * dgx
        dy = coef * dgy
    else:  # u: from the robot towards the nearest obstacle's centre
        dx = coef * dgx
        dy = coef * dgy
        if n:
            near = np.argmin(rho, axis=0), np.arange(rho.shape[1])
            dx -= k * ux[near]
            dy -= k * uy[near]
    _add_repulsion_xy(
        dx, dy, rho, ux, uy, c_field * fc.eta if fc.eta != 1.0 else c_field, inv_rho0, rho_floor
    )

    def plain(lim: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        gx = fc.zeta * dgx[lim]
        gy = fc.zeta * dgy[lim]
        _add_repulsion_xy(gx, gy, rho[:, lim], ux[:, lim], uy[:, lim], fc.eta, inv_rho0, rho_floor)
        return gx, gy

    return _unit(dx, dy, c_field, plain)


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
    """:func:`direction_xy` on position-major arrays (a shape adapter, not another kernel).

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
        dg[:, 0],
        dg[:, 1],
        np.asarray(rho_g, dtype=np.float64),
        rho.T,
        grad[..., 0].T,
        grad[..., 1].T,
        cf,
        cv,
        field,
        rho_floor,
    )
    return np.stack((dx, dy), axis=-1), stuck


# ---------------------------------------------------------------------------------------------------
# the pair kernel (the batched planner on many circles, with groups)
# ---------------------------------------------------------------------------------------------------


def nearest_of_groups(rows: np.ndarray, groups: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """Which pairs are their obstacle's nearest circle: :func:`group_geometry`'s choice on pairs.

    ``rows``, ``groups``, ``rho`` (shape ``(p,)``) describe pairs (robot, circle) sorted by robot, and
    within a robot by circle, the circles of one obstacle being consecutive (the caller orders circles by
    obstacle id, then by their own order). Returns the positions of the pairs whose ``rho`` is the
    smallest of their (robot, obstacle) run, the first of the run on ties.
    """
    p = rows.shape[0]
    if p < 2:
        return np.arange(p)
    new = np.empty(p, dtype=bool)
    new[0] = True
    np.not_equal(rows[1:], rows[:-1], out=new[1:])
    new[1:] |= groups[1:] != groups[:-1]
    if new.all():  # each run is one pair
        return np.arange(p)
    starts = np.flatnonzero(new)
    low = np.minimum.reduceat(rho, starts)
    lengths = np.diff(starts, append=p)
    is_min = rho == np.repeat(low, lengths)
    cand = np.flatnonzero(is_min)
    # each run holds at least one candidate (its minimum): its first is the one after those of earlier runs
    before = np.cumsum(is_min)[starts]
    before -= is_min[starts]
    return cand[before]


def repulsion_sums(
    rows: np.ndarray,
    rho: np.ndarray,
    ux: np.ndarray,
    uy: np.ndarray,
    m: int,
    inv_rho0: float,
    rho_floor: float,
) -> tuple[np.ndarray, np.ndarray]:
    """``sum_j f_j / eta`` (3.2) per robot from pairs (robot ``rows``, obstacle distance ``rho``, unit vector
    ``ux, uy``), summed in the pairs' order; ``(sx, sy)`` of shape ``(m,)``. Pairs beyond ``rho0`` add 0."""
    mag = _magnitude(np.array(rho, dtype=np.float64), inv_rho0, rho_floor, scratch=True)
    return (
        np.bincount(rows, weights=mag * ux, minlength=m),
        np.bincount(rows, weights=mag * uy, minlength=m),
    )


def direction_sums(
    dgx: np.ndarray,
    dgy: np.ndarray,
    rho_g: np.ndarray,
    rho_min: np.ndarray,
    sx: np.ndarray,
    sy: np.ndarray,
    c_field: np.ndarray,
    c_vo: np.ndarray,
    field: FieldConfig,
    rho_floor: float = 1e-6,
    *,
    push: str = "goal",
    near_x: np.ndarray | None = None,
    near_y: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`direction_xy` with the repulsion given as its sum: the planner's kernel on many circles.

    ``sx, sy``: ``sum_j f_j / eta`` per robot (:func:`repulsion_sums`, one term per obstacle, or per group
    with :func:`nearest_of_groups`); ``rho_min``: the distance to the nearest obstacle (``inf``: none);
    ``near_x, near_y``: the unit vector from the nearest obstacle towards the robot (for
    ``push="obstacle"`` only). The rest as in :func:`direction_xy`. Returns ``(dx, dy, stuck)``.
    """
    fc = field
    inv_rho0 = 1.0 / fc.rho0
    rho_vo = rho_g + rho_min
    rho_vo *= 0.5
    k = _magnitude(rho_vo, inv_rho0, rho_floor, scratch=True)
    k *= c_vo
    if fc.eta != 1.0:
        k *= fc.eta
    coef = c_field * fc.zeta if fc.zeta != 1.0 else c_field
    scale = c_field * fc.eta if fc.eta != 1.0 else c_field
    if push == "goal" or _check_push(push) == "goal":
        k /= rho_g
        coef = coef + k
        dx = coef * dgx
        dy = coef * dgy
    else:
        dx = coef * dgx
        dy = coef * dgy
        dx -= k * near_x
        dy -= k * near_y
    dx += scale * sx
    dy += scale * sy
    return _unit(
        dx,
        dy,
        c_field,
        lambda lim: (fc.zeta * dgx[lim] + fc.eta * sx[lim], fc.zeta * dgy[lim] + fc.eta * sy[lim]),
    )


# ---------------------------------------------------------------------------------------------------
# the scalar kernel (one robot in the pymunk world)
# ---------------------------------------------------------------------------------------------------


_X, _Y = (1.0,), (0.0,)  # the unit vector (1, 0) as one-obstacle sequences


def _add_repulsion(
    dx: float,
    dy: float,
    rho: Sequence[float],
    ux: Sequence[float],
    uy: Sequence[float],
    scale: float,
    inv_rho0: float,
    rho_floor: float,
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
    """:func:`direction_xy` for one robot (``push="goal"``), in the same order of operations, on floats.

    ``rho, ux, uy`` are sequences of the ``n`` sensed obstacles; ``rho_g > 0`` (never on the goal). Per call
    it is several times faster than the array version for one robot (the pymunk world's hot path); tests check
    that both give the same directions.
    """
    eta = fc.eta
    inv_rho0 = 1.0 / fc.rho0
    # the virtual obstacle, before its 1/lam^3: k = eta (1/rho_vo - 1/rho0) / rho_vo^2 / rho_g, the
    # repulsion's size at rho_vo (3.3, 3.4): one more "obstacle" for the loop, along (1, 0)
    k = 0.0
    if rho:
        k = _add_repulsion(0.0, 0.0, ((rho_g + min(rho)) * 0.5,), _X, _Y, 1.0, inv_rho0, rho_floor)[0]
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


# ---------------------------------------------------------------------------------------------------
# potentials (for Figure A1 and the tests)
# ---------------------------------------------------------------------------------------------------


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
