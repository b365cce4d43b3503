"""The paper's constant-step planner, batched over the robot size factor lam.

One call of :func:`rollout` moves a whole population of robots, one per lam, on one scenario:
each moves ``step`` metres along ``F / |F|`` per step until it is within ``step`` of the goal (the
goal is then the path's last point), its step budget runs out, or the force is exactly zero. The
fitness terms are accumulated along the way with the formulas of :mod:`vo_gym.core.fitness`, so a
rollout returns paths and their scores in one pass. Finished paths leave the working set, so the
cost is proportional to the total number of points.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from vo_gym.core.config import FieldConfig, FitnessConfig, PlannerConfig, RobotConfig, check_lambdas
from vo_gym.core.fitness import FitnessTerms, closest_term, combine, safe_values, turn_term, window_term
from vo_gym.core.forces import direction_xy, lambda_weights
from vo_gym.core.scenarios import Scenario, get_scenario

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
        alphapath, d, fitness, min_safe: see :class:`vo_gym.core.fitness.FitnessTerms`.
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
    w, S_norm = fit.w, fit.S
    budget = pc.budget(sc.distance, step)
    centers, radii = sc.centers, sc.radii
    n_obs = radii.shape[0]
    goal = sc.goal
    gx, gy = float(goal[0]), float(goal[1])
    offset_safe = R + robot.margin
    goal_safe = float(safe_values(goal[None], centers, radii, robot)[0])
    goal_term = float(window_term(np.array([goal_safe]), band, w, S_norm)[0]) if n_obs else 0.0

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

    # The working set. State rows live in one array, so that dropping finished paths is one
    # fancy-indexing pass; per-step geometry lives in another (obstacle-major rows), for the same
    # reason. Rows: position, lam weights, previous direction, alpha, d-in-band, min over the path
    # of min_i rho_i.
    S = np.empty((9, B))
    S[0], S[1] = sc.start
    S[2] = c_field
    S[3] = c_vo
    S[4:8] = 0.0
    S[8] = np.inf
    idx = np.arange(B)
    collided = np.zeros(B, dtype=bool)
    record: list[tuple[np.ndarray | None, np.ndarray, np.ndarray]] = []
    cx = centers[:, 0:1]
    cy = centers[:, 1:2]
    rad = radii[:, None]
    has_radius = bool(np.any(radii > 0))
    n_geo = 3 + (4 if has_radius else 3) * n_obs
    goal_rho = goal_safe + offset_safe  # min_i rho_i at the goal
    inband_rho = band + offset_safe  # safe <= band  <=>  rho_min <= band + R + margin
    t = 0

    def finish(mask: np.ndarray, reach: np.ndarray | None, rho_g: np.ndarray) -> None:
        di = idx[mask]
        if reach is not None:
            r = reach[mask]
            out_reached[di] = r
            out_append[di] = r & (rho_g[mask] > 0)
            out_length[di] = t * step + np.where(r, rho_g[mask], 0.0)
        else:
            out_stuck[di] = True
            out_length[di] = t * step
        out_collided[di] = collided[mask]
        out_steps[di] = t
        out_alpha[di] = S[6, mask]
        out_dband[di] = S[7, mask]
        out_min_safe[di] = S[8, mask] - offset_safe

    while idx.size:
        m = idx.size
        px, py, cf, cv, prx, pry, alpha, dband, min_rho = S
        # geometry at the current points q_t (each already a point of its path)
        W = np.empty((n_geo, m))
        dgx = np.subtract(gx, px, out=W[0])
        dgy = np.subtract(gy, py, out=W[1])
        rho_g = np.multiply(dgx, dgx, out=W[2])
        rho_g += dgy * dgy
        np.sqrt(rho_g, out=rho_g)
        if n_obs:
            ex = np.subtract(px, cx, out=W[3 : 3 + n_obs])
            ey = np.subtract(py, cy, out=W[3 + n_obs : 3 + 2 * n_obs])
            dist = np.multiply(ex, ex, out=W[3 + 2 * n_obs : 3 + 3 * n_obs])
            dist += ey * ey
            np.sqrt(dist, out=dist)
            rho = np.subtract(dist, rad, out=W[3 + 3 * n_obs :]) if has_radius else dist
            rho_min = rho[0] if n_obs == 1 else rho.min(axis=0)
            np.minimum(min_rho, rho_min, out=min_rho)
            inband = rho_min <= inband_rho  # the window; a collision (rho < R) always lies in it
            if inband.any():
                sb = rho_min[inband] - offset_safe
                dband[inband] += window_term(sb, band, w, S_norm)
                collided[inband] |= sb < -robot.margin
        reach = rho_g <= step
        done = (reach | (t >= budget)) if t >= budget else reach
        if done.any():
            ri = reach & (rho_g > 0)  # the goal is appended as the last point
            if ri.any():
                if t > 0:  # the final move onto the goal makes one more turn
                    alpha[ri] += turn_term(np.stack((prx[ri], pry[ri]), 1), np.stack((dgx[ri], dgy[ri]), 1))
                dband[ri] += goal_term
                min_rho[ri] = np.minimum(min_rho[ri], goal_rho)
                if goal_rho < R:
                    collided[ri] = True
            finish(done, reach, rho_g)
            keep = ~done
            idx = idx[keep]
            if not idx.size:
                break
            S = S[:, keep]
            W = W[:, keep]
            collided = collided[keep]
            px, py, cf, cv, prx, pry, alpha, dband, min_rho = S
            dgx, dgy, rho_g = W[0], W[1], W[2]
            if n_obs:
                ex = W[3 : 3 + n_obs]
                ey = W[3 + n_obs : 3 + 2 * n_obs]
                dist = W[3 + 2 * n_obs : 3 + 3 * n_obs]
                rho = W[3 + 3 * n_obs :] if has_radius else dist
                rho_min = rho[0] if n_obs == 1 else rho.min(axis=0)
        if n_obs:
            if dist.min() > 0:
                inv = 1.0 / dist
            else:  # on an obstacle's centre: no direction, no push
                with np.errstate(divide="ignore"):
                    inv = np.where(dist > 0, 1.0 / dist, 0.0)
            ex *= inv  # now the unit vectors from the obstacles to the robot
            ey *= inv
            dx, dy, stuck = direction_xy(dgx, dgy, rho_g, rho, ex, ey, cf, cv, fc, pc.rho_floor, rho_min=rho_min)
        else:
            no = np.empty((0, m))
            dx, dy, stuck = direction_xy(dgx, dgy, rho_g, no, no, no, cf, cv, fc, pc.rho_floor)
        if stuck.any():
            finish(stuck, None, rho_g)
            keep = ~stuck
            idx = idx[keep]
            if not idx.size:
                break
            S = S[:, keep]
            collided = collided[keep]
            dx, dy = dx[keep], dy[keep]
            px, py, cf, cv, prx, pry, alpha, dband, min_rho = S
        if t > 0:
            cross = prx * dy
            cross -= pry * dx
            dot = prx * dx
            dot += pry * dy
            a = np.arctan2(cross, dot, out=cross)
            a *= 1.0 / np.pi
            a *= a
            alpha += a
        prx[:] = dx
        pry[:] = dy
        px += step * dx
        py += step * dy
        t += 1
        if record_paths:
            record.append((None if idx.size == B else idx, px.copy(), py.copy()))

    d = out_dband + (closest_term(out_min_safe, band, w, S_norm) if n_obs else 0.0)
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
