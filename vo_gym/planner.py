"""The paper's constant-step planner, batched over the robot size factor lam.

One call of :func:`rollout` moves a whole population of robots, one per lam, on one scenario:
each moves ``step`` metres along ``F / |F|`` per step until it is within ``step`` of the goal (the
goal is then the path's last point), its step budget runs out, or the force is exactly zero. The
fitness terms are accumulated along the way with the formulas of :mod:`vo_gym.fitness`, so a
rollout returns paths and their scores in one pass. Finished paths leave the working set, so the
cost is proportional to the total number of points.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .config import FieldConfig, FitnessConfig, PlannerConfig, RobotConfig, check_lambdas
from .fitness import FitnessTerms, closest_term, combine, safe_values, turn_term, window_term
from .forces import direction_xy, lambda_weights
from .scenarios import Scenario, get_scenario

__all__ = ["RolloutResult", "rollout"]


@dataclass(frozen=True, eq=False)
class RolloutResult:
    """Paths of a batch of lam values on one scenario, with their fitness terms.

    Arrays have shape ``(B,)`` unless stated. Points are stored flat: path ``i`` is
    ``points[offsets[i]:offsets[i + 1]]`` (see :meth:`path`), start and final point included.

    Attributes:
        lam: the robot size factors (``nan`` never appears; classic APF rows have ``lam = inf``).
        reached: the path ends at the goal.
        collided: at some point of the path the robot overlapped an obstacle (``rho_i < R_r``).
        stuck: the path ended on an exact zero of the force (a local minimum).
        steps: constant steps taken (the final shorter move onto the goal not counted).
        length: path length in metres.
        min_clearance: the smallest ``min_i rho_i - R_r`` along the path, metres.
        alphapath, d, fitness, min_safe: see :class:`vo_gym.fitness.FitnessTerms`.
    """

    scenario: Scenario
    robot: RobotConfig
    field: FieldConfig
    fitness_config: FitnessConfig
    lam: np.ndarray
    reached: np.ndarray
    collided: np.ndarray
    stuck: np.ndarray
    steps: np.ndarray
    length: np.ndarray
    min_safe: np.ndarray
    alphapath: np.ndarray
    d: np.ndarray
    fitness: np.ndarray
    n_points: np.ndarray
    _record: list | None = None

    @cached_property
    def offsets(self) -> np.ndarray:
        """Path ``i`` is ``points[offsets[i]:offsets[i + 1]]``; shape ``(B + 1,)``."""
        if self._record is None:
            raise ValueError("this rollout was made with record_paths=False: it holds no points")
        offsets = np.zeros(len(self) + 1, dtype=np.int64)
        np.cumsum(self.n_points, out=offsets[1:])
        return offsets

    @cached_property
    def points(self) -> np.ndarray:
        """All points, path after path, shape ``(sum of n_points, 2)``.

        The rollout keeps the points in the order it made them (step after step); they are put in
        path order on first access.
        """
        offsets = self.offsets
        n = int(offsets[-1])
        z = np.empty(n, dtype=np.complex128)  # one scatter per step moves x and y together
        starts = offsets[:-1]
        z[starts] = complex(*self.scenario.start)
        for k, (ids, xs, ys) in enumerate(self._record, start=1):
            rows = starts + k if ids is None else starts[ids] + k
            z[rows] = xs + 1j * ys
        appended = self.reached & (self.n_points > self.steps + 1)
        z[offsets[1:][appended] - 1] = complex(*self.scenario.goal)
        return z.view(np.float64).reshape(n, 2)

    def __len__(self) -> int:
        return int(self.lam.shape[0])

    n_points: np.ndarray = None  # type: ignore[assignment]

    @property
    def min_clearance(self) -> np.ndarray:
        return self.min_safe + self.robot.margin

    @property
    def terms(self) -> FitnessTerms:
        return FitnessTerms(self.alphapath, self.d, self.fitness, self.min_safe, self.reached)

    def path(self, i: int) -> np.ndarray:
        """The points of path ``i``, shape ``(n_i, 2)``."""
        if not -len(self) <= i < len(self):
            raise IndexError(f"path index {i} out of range for a batch of {len(self)}")
        i %= len(self)
        return self.points[self.offsets[i] : self.offsets[i + 1]]

    @cached_property
    def paths(self) -> list[np.ndarray]:
        """All paths as a list of ``(n_i, 2)`` arrays."""
        return [self.path(i) for i in range(len(self))]

    def best(self) -> int:
        """Index of the lowest fitness (first on ties); raises if no path reached the goal."""
        if not np.any(np.isfinite(self.fitness)):
            raise ValueError("no path reached the goal: every fitness is +inf")
        return int(np.argmin(self.fitness))

    def summary(self, i: int) -> dict[str, float | bool | int]:
        """Plain numbers for path ``i``."""
        return {
            "lambda": float(self.lam[i]),
            "fitness": float(self.fitness[i]),
            "alphapath": float(self.alphapath[i]),
            "d": float(self.d[i]),
            "min_safe": float(self.min_safe[i]),
            "min_clearance": float(self.min_clearance[i]),
            "reached": bool(self.reached[i]),
            "collided": bool(self.collided[i]),
            "steps": int(self.steps[i]),
            "length": float(self.length[i]),
        }


def rollout(
    scenario: Scenario | str,
    robot: RobotConfig,
    lam: np.ndarray | float | None,
    *,
    field: FieldConfig | None = None,
    fitness: FitnessConfig | None = None,
    planner: PlannerConfig | None = None,
    record_paths: bool = True,
) -> RolloutResult:
    """Roll out the constant-step planner for every lam in ``lam`` on ``scenario``.

    Args:
        scenario: a :class:`Scenario` or a name/file for :func:`get_scenario`.
        robot: diameter, step and margin.
        lam: robot size factors, each finite and ``>= 0`` (``0`` is the limit of an infinitely
            strong virtual obstacle: straight to the goal). ``None``: the classic APF, without a
            virtual obstacle (one path, reported with ``lam = inf``).
        field: gains; default the scenario's own, else :class:`FieldConfig` defaults.
        fitness: fitness weights; default :class:`FitnessConfig`.
        planner: budget and numerical floor; default :class:`PlannerConfig`.
        record_paths: keep the points (set False when only the scores are needed).
    """
    sc = get_scenario(scenario)
    if not isinstance(robot, RobotConfig):
        raise ValueError(f"robot must be a RobotConfig, got {robot!r}")
    fc = field or sc.field_config
    fit = fitness or FitnessConfig()
    pc = planner or PlannerConfig()
    if lam is None:
        lams = np.array([np.inf])
        c_field, c_vo = lambda_weights(None)
    else:
        lams = check_lambdas(lam)
        c_field, c_vo = lambda_weights(lams)
    B = lams.shape[0]
    step = robot.step
    R = robot.radius
    band = fit.band_for(robot)
    w, S = fit.w, fit.S
    budget = pc.budget(sc.distance, step)
    centers, radii = sc.centers, sc.radii
    n_obs = radii.shape[0]
    goal = sc.goal
    gx, gy = float(goal[0]), float(goal[1])
    offset_safe = R + robot.margin
    goal_safe = float(safe_values(goal[None], centers, radii, robot)[0])
    goal_term = float(window_term(np.array([goal_safe]), band, w, S)[0]) if n_obs else 0.0

    # per-path outputs
    out_reached = np.zeros(B, dtype=bool)
    out_collided = np.zeros(B, dtype=bool)
    out_stuck = np.zeros(B, dtype=bool)
    out_steps = np.zeros(B, dtype=np.int64)
    out_length = np.zeros(B)
    out_min_safe = np.zeros(B)
    out_alpha = np.zeros(B)
    out_dband = np.zeros(B)
    out_append = np.zeros(B, dtype=bool)

    # the working set (obstacle-major arrays: shape (n_obs, m))
    idx = np.arange(B)
    px = np.full(B, float(sc.start[0]))
    py = np.full(B, float(sc.start[1]))
    cf = np.broadcast_to(c_field, (B,)).copy()
    cv = np.broadcast_to(c_vo, (B,)).copy()
    prx = np.zeros(B)
    pry = np.zeros(B)
    alpha = np.zeros(B)
    dband = np.zeros(B)
    min_safe = np.full(B, np.inf)
    collided = np.zeros(B, dtype=bool)
    record: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    cx = centers[:, 0:1]
    cy = centers[:, 1:2]
    rad = radii[:, None]
    has_radius = bool(np.any(radii > 0))
    empty = np.zeros((0, B))
    rho = ux = uy = empty
    t = 0

    def finish(mask: np.ndarray, *, reached: np.ndarray | None, extra: np.ndarray | None) -> None:
        di = idx[mask]
        if reached is not None:
            out_reached[di] = reached[mask]
            out_append[di] = extra[mask]
        out_stuck[di] = reached is None
        out_collided[di] = collided[mask]
        out_steps[di] = t
        out_length[di] = t * step + (0.0 if reached is None else np.where(reached[mask], rho_g[mask], 0.0))
        out_min_safe[di] = min_safe[mask]
        out_alpha[di] = alpha[mask]
        out_dband[di] = dband[mask]

    while idx.size:
        # geometry at the current points q_t (each already a point of its path)
        dgx = gx - px
        dgy = gy - py
        rho_g = np.sqrt(dgx * dgx + dgy * dgy)
        if n_obs:
            ex = px - cx
            ey = py - cy
            dist = np.sqrt(ex * ex + ey * ey)
            rho = dist - rad if has_radius else dist
            rho_min = rho[0] if n_obs == 1 else rho.min(axis=0)
            safe = rho_min - offset_safe
            np.minimum(min_safe, safe, out=min_safe)
            inband = safe <= band  # the window; a collision (rho < R) always lies in it
            if inband.any():
                sb = safe[inband]
                dband[inband] += window_term(sb, band, w, S)
                collided[inband] |= rho_min[inband] < R
        reach = rho_g <= step
        done = reach | (t >= budget) if t >= budget else reach
        if done.any():
            ri = reach & (rho_g > 0)  # the goal is appended as the last point
            if ri.any():
                if t > 0:  # the final move onto the goal makes one more turn
                    alpha[ri] += turn_term(np.stack((prx[ri], pry[ri]), 1), np.stack((dgx[ri], dgy[ri]), 1))
                dband[ri] += goal_term
                min_safe[ri] = np.minimum(min_safe[ri], goal_safe)
                if goal_safe + robot.margin < 0:
                    collided[ri] = True
            finish(done, reached=reach, extra=ri)
            keep = ~done
            idx, px, py, cf, cv, prx, pry = idx[keep], px[keep], py[keep], cf[keep], cv[keep], prx[keep], pry[keep]
            alpha, dband, min_safe, collided = alpha[keep], dband[keep], min_safe[keep], collided[keep]
            dgx, dgy, rho_g = dgx[keep], dgy[keep], rho_g[keep]
            if not idx.size:
                break
            if n_obs:
                ex, ey, dist, rho, rho_min = ex[:, keep], ey[:, keep], dist[:, keep], rho[:, keep], rho_min[keep]
        if n_obs:
            if dist.min() > 0:
                inv = 1.0 / dist
            else:  # on an obstacle's centre: no direction, no push
                with np.errstate(divide="ignore"):
                    inv = np.where(dist > 0, 1.0 / dist, 0.0)
            ux = ex * inv
            uy = ey * inv
        else:
            rho = ux = uy = empty[:, : idx.size]
        dx, dy, stuck = direction_xy(
            dgx, dgy, rho_g, rho, ux, uy, cf, cv, fc, pc.rho_floor, rho_min=rho_min if n_obs else None
        )
        if stuck.any():
            finish(stuck, reached=None, extra=None)
            keep = ~stuck
            idx, px, py, cf, cv, prx, pry = idx[keep], px[keep], py[keep], cf[keep], cv[keep], prx[keep], pry[keep]
            alpha, dband, min_safe, collided = alpha[keep], dband[keep], min_safe[keep], collided[keep]
            dx, dy = dx[keep], dy[keep]
            if not idx.size:
                break
        if t > 0:
            cross = prx * dy - pry * dx
            dot = prx * dx + pry * dy
            a = np.arctan2(cross, dot)
            a *= 1.0 / np.pi
            alpha += a * a
        prx, pry = dx, dy
        px = px + step * dx
        py = py + step * dy
        t += 1
        if record_paths:
            record.append((None if idx.size == B else idx, px, py))

    d = out_dband + (closest_term(out_min_safe, band, w, S) if n_obs else 0.0)
    fitness_values = combine(out_alpha, d, out_reached, fit)

    return RolloutResult(
        scenario=sc,
        robot=robot,
        field=fc,
        fitness_config=fit,
        lam=lams,
        reached=out_reached,
        collided=out_collided,
        stuck=out_stuck,
        steps=out_steps,
        length=out_length,
        min_safe=out_min_safe,
        alphapath=out_alpha,
        d=np.asarray(d, dtype=np.float64) * np.ones(B),
        fitness=np.asarray(fitness_values, dtype=np.float64),
        n_points=out_steps + 1 + out_append,
        _record=record if record_paths else None,
    )
