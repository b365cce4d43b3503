"""The pymunk world: a disc robot among circular obstacles, and the APF + virtual obstacle controller.

- :class:`ObstacleMotion`: where the obstacles are at time ``t`` (static, straight lines that bounce
  off the arena's bounds, or closed loops through waypoints at constant speed). The motion is a
  closed-form function of time, so it is exact, reproducible and costs nothing to rewind.
- :class:`World`: a fresh ``pymunk.Space`` per episode with a dynamic disc robot (radius ``R_r``,
  infinite moment of inertia: it never rotates), circles on the space's static body for the static
  obstacles, kinematic bodies for the moving ones and static segments for the arena's walls. No gravity,
  no damping.
  :meth:`World.move_to` runs one control step: it sets the robot's velocity so that the ``substeps``
  physics steps carry it to the target, and counts contacts with a pymunk 7 collision handler
  (``space.on_collision``).
- :class:`Controller`: docs/model.md's step direction ``F / |F|`` from sensed distances and directions.

Exactness. pymunk integrates ``p += v dt`` in floating point, which would drift from the
controller's target ``q + s F/|F|`` by about 1e-17 m per sub-step. When no contact happened during a
control step the robot is put exactly on the target, so that with exact sensing the world traces the
core planner's path bit for bit; after a contact the position is pymunk's, with any overlap left
removed in closed form (:meth:`World._resolve`: out of the obstacles, inside the arena), so that a
robot the field keeps pushing into a wall or an obstacle never sinks through it.

No tunnelling. Besides pymunk's contacts (detected at the end of each sub-step), every control step
is checked in closed form with the core's :mod:`vo_gym.core.geometry` (the planner's own test, so that
the env and the planner agree on ``collided``): the smallest distance between the robot's straight
move and each obstacle's (straight, over one step) move, and the robot against the walls. A robot
that grazes an obstacle between two sub-steps is therefore still reported in contact; with
``step <= R_r`` (the paper's assumption) no obstacle can be crossed unseen.

The controller. :meth:`Controller.direction` is :func:`vo_gym.core.forces.direction_xy` for one robot.
With ``kernel="core"`` it calls that function itself (bit for bit the planner's arithmetic); with
``kernel="fast"`` (the default) it evaluates the same formula, in the same order, on Python floats:
one robot is a few dozen numbers, on which numpy's per-call overhead is ten times the arithmetic.
The two agree to rounding (the tests compare them on random inputs, edge cases and whole
episodes, and the env's paths against the planner's to 1e-9); the fast kernel must follow any
change of formula in ``direction_xy``.

Units: metres, seconds, radians.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pymunk

from vo_gym.core.config import FieldConfig, RobotConfig, check_real
from vo_gym.core.forces import direction_scalar, direction_xy, lambda_weights
from vo_gym.core.geometry import outside_box, segment_hits_circle
from vo_gym.core.scenarios import Scenario
from vo_gym.sim.index import ObstacleIndex, index_for, uses_index

__all__ = ["ObstacleMotion", "World", "Controller", "ROBOT", "OBSTACLE", "WALL"]

#: pymunk collision types
ROBOT, OBSTACLE, WALL = 1, 2, 3

#: metres: with an index, World._resolve works on the circles within this of where a pass starts (and
#: looks them up again once the robot has moved half of it)
_RESOLVE_REACH = 1.0

# the setters of pymunk's Body.velocity and Body.position properties, called directly on the per-step
# path: the same as ``body.velocity = v`` without pymunk's generic ``__setattr__`` (half the cost)
_set_velocity = pymunk.Body.velocity.fset
_set_position = pymunk.Body.position.fset


# ---------------------------------------------------------------------------------------------------
# obstacle motion
# ---------------------------------------------------------------------------------------------------


class ObstacleMotion:
    """Closed-form motion of the obstacles of a scenario.

    Args:
        centers: initial centres ``(n, 2)`` in metres; radii: ``(n,)``.
        velocities: ``(n, 2)`` in m/s. An obstacle with a nonzero velocity and no loop moves in a
            straight line; with ``bounds`` it bounces elastically off the walls (its surface touches
            the wall at the bounce).
        bounds: the arena ``(xmin, ymin, xmax, ymax)`` or None.
        loops: ``{i: [[x, y], ...]}``: obstacle ``i`` goes round the closed polyline from its centre
            through the waypoints and back, at the speed ``|velocities[i]|`` (or ``loop_speed`` if
            that is zero).
        loop_speed: the default speed of loops in m/s (> 0).
    """

    def __init__(
        self,
        centers: np.ndarray,
        radii: np.ndarray,
        velocities: np.ndarray,
        bounds: tuple[float, float, float, float] | None = None,
        loops: Mapping[int, Sequence[Sequence[float]]] | None = None,
        loop_speed: float = 0.2,
    ) -> None:
        self.centers = np.array(centers, dtype=np.float64).reshape(-1, 2)
        self.radii = np.array(radii, dtype=np.float64).reshape(-1)
        n = self.radii.shape[0]
        self.velocities = np.array(velocities, dtype=np.float64).reshape(n, 2)
        self.bounds = bounds
        loop_speed = check_real("loop_speed", loop_speed, positive=True)
        self._loops: dict[int, tuple[np.ndarray, np.ndarray, float]] = {}
        for key, pts in (loops or {}).items():
            if isinstance(key, bool) or not isinstance(key, (int, np.integer)) or not 0 <= int(key) < n:
                raise ValueError(f"loops: keys must be obstacle indices in [0, {n}), got {key!r}")
            i = int(key)
            try:
                way = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"loops[{i}] must be a list of [x, y] waypoints, got {pts!r}") from exc
            if way.shape[0] < 1 or not np.all(np.isfinite(way)):
                raise ValueError(f"loops[{i}] must hold at least one finite waypoint, got {pts!r}")
            ring = np.vstack((self.centers[i], way, self.centers[i]))
            seg = np.hypot(*np.diff(ring, axis=0).T)
            if seg.sum() <= 0:
                raise ValueError(f"loops[{i}]: the waypoints all coincide with the obstacle's centre")
            speed = float(np.hypot(*self.velocities[i])) or loop_speed
            self._loops[i] = (ring, np.concatenate(([0.0], np.cumsum(seg))), speed)
        moving = np.hypot(self.velocities[:, 0], self.velocities[:, 1]) > 0
        for i in self._loops:
            moving[i] = True
        self.moving = np.flatnonzero(moving)
        self._line = np.array([i for i in self.moving if i not in self._loops], dtype=np.intp)
        if bounds is not None and self._line.size:
            xmin, ymin, xmax, ymax = bounds
            r = self.radii[self._line]
            self._lo = np.stack((xmin + r, ymin + r), axis=1)
            self._hi = np.stack((xmax - r, ymax - r), axis=1)
            c = self.centers[self._line]
            if np.any(self._hi < self._lo) or np.any(c < self._lo - 1e-9) or np.any(c > self._hi + 1e-9):
                bad = int(
                    self._line[np.argmax(np.any((c < self._lo - 1e-9) | (c > self._hi + 1e-9), axis=1))]
                )
                raise ValueError(
                    f"moving obstacle {bad} (center {self.centers[bad].tolist()}, radius "
                    f"{self.radii[bad]}) does not fit inside the bounds {tuple(bounds)}"
                )
        # speeds bound how far an obstacle moves in a step (for the no-tunnelling check)
        self.speeds = np.hypot(self.velocities[:, 0], self.velocities[:, 1])
        for i, (_, _, sp) in self._loops.items():
            self.speeds[i] = sp
        # positions_xy()'s constants, on Python floats: per straight-line obstacle (i, centre, velocity,
        # and with bounds lo and span = hi - lo of its centre, per axis), per loop its ring and lengths
        self._cx0 = self.centers[:, 0].tolist()
        self._cy0 = self.centers[:, 1].tolist()
        lines = []
        for j, i in enumerate(self._line.tolist()):
            row = [i, *self.centers[i].tolist(), *self.velocities[i].tolist()]
            if bounds is not None:
                lo = self._lo[j].tolist()
                row += [lo[0], lo[1], *(self._hi[j] - self._lo[j]).tolist()]
            lines.append(tuple(row))
        self._lines = lines
        self._loop_lists = {
            i: (ring.tolist(), cum.tolist(), speed) for i, (ring, cum, speed) in self._loops.items()
        }

    @property
    def is_static(self) -> bool:
        return self.moving.size == 0

    def positions(self, t: float) -> np.ndarray:
        """Centres at time ``t`` (seconds), shape ``(n, 2)``; a new array."""
        xs, ys = self.positions_xy(t)
        out = np.empty((len(xs), 2))
        out[:, 0] = xs
        out[:, 1] = ys
        return out

    def positions_xy(self, t: float) -> tuple[list[float], list[float]]:
        """:meth:`positions` as two new lists, of the x and the y of the centres.

        On Python floats (a few obstacles: numpy's per-call overhead would be most of the time): a
        line ``c + v t``, folded into ``[lo, lo + span]`` with bounds (the elastic bounces: with ``u =
        (c + v t - lo) mod 2 span``, ``lo + u`` while ``u <= span``, else ``lo + 2 span - u``; a zero
        span stays at ``lo``); a loop at arc length ``speed t`` modulo its length, interpolated on its
        segment.
        """
        xs = self._cx0.copy()
        ys = self._cy0.copy()
        if self.moving.size == 0:
            return xs, ys
        for row in self._lines:
            i, cx, cy, vx, vy = row[:5]
            x = cx + vx * t
            y = cy + vy * t
            if len(row) > 5:
                lox, loy, sx, sy = row[5:]
                if sx > 0:
                    u = (x - lox) % (2.0 * sx)
                    x = lox + (u if u <= sx else 2.0 * sx - u)
                else:
                    x = lox
                if sy > 0:
                    u = (y - loy) % (2.0 * sy)
                    y = loy + (u if u <= sy else 2.0 * sy - u)
                else:
                    y = loy
            xs[i] = x
            ys[i] = y
        for i, (ring, cum, speed) in self._loop_lists.items():
            s = (speed * t) % cum[-1]
            k = min(bisect_right(cum, s) - 1, len(cum) - 2)
            seg = cum[k + 1] - cum[k]
            f = 0.0 if seg == 0 else (s - cum[k]) / seg
            a, b = ring[k], ring[k + 1]
            xs[i] = a[0] + f * (b[0] - a[0])
            ys[i] = a[1] + f * (b[1] - a[1])
        return xs, ys


# ---------------------------------------------------------------------------------------------------
# the world
# ---------------------------------------------------------------------------------------------------


class World:
    """A pymunk space holding one scenario: the robot, the obstacles and the walls.

    Args:
        scenario: start, goal, obstacles (and their velocities and bounds).
        robot: the robot's size (its radius is half the diameter).
        dt: duration of a control step in seconds (> 0); the robot's speed is ``step / dt``.
        substeps: physics steps per control step (>= 1).
        loops, loop_speed: waypoint loops of moving obstacles (see :class:`ObstacleMotion`).

    The robot starts at the scenario's start; ``time`` is 0.
    """

    #: metres between the robot and what it touched after a contact is resolved (see :meth:`_resolve`)
    CLEARANCE = 1e-9

    def __init__(
        self,
        scenario: Scenario,
        robot: RobotConfig,
        *,
        dt: float = 0.1,
        substeps: int = 2,
        loops: Mapping[int, Sequence[Sequence[float]]] | None = None,
        loop_speed: float = 0.2,
    ) -> None:
        self.scenario = scenario
        self.robot = robot
        self.dt = check_real("dt", dt, positive=True)
        self.substeps = int(check_real("substeps", substeps, positive=True, integer=True))
        self.motion = ObstacleMotion(
            scenario.centers, scenario.radii, scenario.velocities, scenario.bounds, loops, loop_speed
        )
        self.radii = self.motion.radii
        self.radius = robot.radius
        #: the bucket grid of a scenario with many circles or groups (vo_gym.sim.index.uses_index), else None:
        #: the contact checks and their resolution then visit the circles near the robot only
        self.index: ObstacleIndex | None = index_for(scenario) if uses_index(scenario) else None
        self.px = float(scenario.start[0])
        self.py = float(scenario.start[1])
        self.time = 0.0
        self.contacts = 0  #: contact events (pymunk ``begin``) so far
        self.wall_contacts = 0
        self._build()

    # -- construction (pymunk pickles and copies the space, its handlers included) ----------------------
    def _build(self) -> None:
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.damping = 1.0  # pymunk's damping is the velocity kept per second: 1 = none
        space.collision_slop = 1e-4  # metres of overlap tolerated by the solver (default 0.1 is huge here)
        self.space = space
        self._add_robot()
        self._set_xy(*self.motion.positions_xy(self.time))
        self._kinematic: list[tuple[int, pymunk.Body]] = []
        self.obstacle_shapes: list[pymunk.Circle] = []
        moving = set(self.motion.moving.tolist())
        static = space.static_body
        for i, (x, y, r) in enumerate(zip(self.cx, self.cy, self.radii.tolist())):
            if i in moving:
                ob = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
                ob.position = (x, y)
                sh = pymunk.Circle(ob, r)
                space.add(ob, sh)
                self._kinematic.append((i, ob))
            else:  # static obstacles: circles on the space's static body, offset to their centres
                sh = pymunk.Circle(static, r, offset=(x, y))
                space.add(sh)
            sh.collision_type = OBSTACLE
            self.obstacle_shapes.append(sh)
        self.wall_shapes: list[pymunk.Segment] = []
        b = self.scenario.bounds
        if b is not None:
            xmin, ymin, xmax, ymax = b
            corners = [(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)]
            for k in range(4):
                seg = pymunk.Segment(static, corners[k], corners[(k + 1) % 4], 0.0)
                seg.collision_type = WALL
                space.add(seg)
                self.wall_shapes.append(seg)
        space.on_collision(ROBOT, OBSTACLE, begin=self._begin, pre_solve=self._touching)
        space.on_collision(ROBOT, WALL, begin=self._begin_wall, pre_solve=self._touching)
        self._touch = False
        # per-episode constants of the no-tunnelling check
        self._reach = (self.radius + self.radii).tolist()  # centre distances below which they overlap
        self._radii_list = self.radii.tolist()
        prune = self.radius + self.motion.speeds * self.dt  # + the robot's move: out of reach beyond
        self._prune = prune.tolist()
        self._prune_max = float(prune.max()) if prune.size else 0.0
        self._sub_dt = self.dt / self.substeps
        self._inv_dt = 1.0 / self.dt
        if b is not None:
            R = self.radius
            self._box = (b[0] + R, b[1] + R, b[2] - R, b[3] - R)
        else:
            self._box = None

    def _add_robot(self) -> None:
        body = pymunk.Body(1.0, float("inf"))
        body.position = (self.px, self.py)
        shape = pymunk.Circle(body, self.radius)  # friction and elasticity: pymunk's defaults, 0
        shape.collision_type = ROBOT
        shape.filter = pymunk.ShapeFilter(group=1)
        self.space.add(body, shape)
        self.body = body
        self.shape = shape

    def restart(self, x: float, y: float, time: float = 0.0, scenario: Scenario | None = None) -> None:
        """The world of a static scenario made new without building its obstacles again: a new robot body at
        ``(x, y)``, the time ``time``, no contacts counted; ``scenario`` (one with the same obstacles and
        bounds, another start or goal) replaces the world's. pymunk then steps it as a space built anew
        (the robot's old body and shape, and so every contact pair they had, are removed; the obstacles and
        walls are the same shapes in the same spatial index): a world of thousands of circles costs tens of
        milliseconds to build, a restart microseconds."""
        if not self.is_static:
            raise ValueError("restart() needs a world whose obstacles do not move")
        if scenario is not None:
            self.scenario = scenario
        self.space.remove(self.body, self.shape)
        self.px, self.py = float(x), float(y)
        self.time = float(time)
        self.contacts = 0
        self.wall_contacts = 0
        self._touch = False
        self._add_robot()

    def _set_centers(self, centers: np.ndarray) -> None:
        """The obstacles' centres, shape ``(n, 2)``."""
        self._set_xy(centers[:, 0].tolist(), centers[:, 1].tolist())

    def _set_xy(self, cx: list[float], cy: list[float]) -> None:
        """The obstacles' centres, as lists of their x and y: ``cx``, ``cy``, ``cxy`` (rows x and y, for the
        lidar) and ``centers`` (``(n, 2)``, a view of ``cxy``)."""
        self.cx = cx  #: current obstacle centres (lists, metres)
        self.cy = cy
        self.cxy = np.array((cx, cy), dtype=np.float64).reshape(2, len(cx))
        self.centers = self.cxy.T

    # -- the collision handler ---------------------------------------------------------------------
    def _begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        self.contacts += 1
        self._touch = True

    def _begin_wall(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        self.contacts += 1
        self.wall_contacts += 1
        self._touch = True

    def _touching(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        self._touch = True

    # -- stepping ----------------------------------------------------------------------------------
    @property
    def position(self) -> tuple[float, float]:
        """The robot centre in metres."""
        return self.px, self.py

    @property
    def is_static(self) -> bool:
        return self.motion.is_static

    def move_to(
        self, tx: float, ty: float, rho: Sequence[float] | None = None, rho_min: float | None = None
    ) -> bool:
        """One control step: drive the robot towards ``(tx, ty)`` for ``dt`` seconds.

        ``rho`` (optional) are the obstacles' true surface distances at the current position, used
        to skip the closed-form contact check for the obstacles out of reach; with an :attr:`index`,
        ``rho_min`` (optional) is the smallest of them, and the check visits the circles within reach
        only (the same circles, in the same order, as the per-obstacle check). Returns whether the
        robot touched an obstacle or a wall during the step (pymunk's contacts or the closed-form
        check). Without contact the robot ends exactly on the target; after one, where pymunk put it
        less any overlap (:meth:`_resolve`).
        """
        px, py = self.px, self.py
        self._touch = False
        inv_dt = self._inv_dt
        body = self.body
        _set_velocity(body, ((tx - px) * inv_dt, (ty - py) * inv_dt))
        t1 = self.time + self.dt
        new_xy = None
        if self._kinematic:
            new_xy = ncx, ncy = self.motion.positions_xy(t1)
            cx, cy = self.cx, self.cy
            for i, ob in self._kinematic:
                ox, oy = cx[i], cy[i]
                _set_position(ob, (ox, oy))
                _set_velocity(ob, ((ncx[i] - ox) * inv_dt, (ncy[i] - oy) * inv_dt))
        space = self.space
        h = self._sub_dt
        for _ in range(self.substeps):
            space.step(h)
        contact = self._touch or self._swept_contact(px, py, tx, ty, rho, new_xy, rho_min)
        if new_xy is not None:
            self._set_xy(*new_xy)
        if contact:
            p = self.body.position
            x, y = self._resolve(float(p.x), float(p.y), tx - px, ty - py)
            _set_position(body, (x, y))
            self.px, self.py = x, y
        else:
            _set_position(body, (tx, ty))
            self.px, self.py = tx, ty
        self.time = t1
        return bool(contact)

    def _swept_contact(
        self,
        px: float,
        py: float,
        tx: float,
        ty: float,
        rho: Sequence[float] | None,
        new_xy: tuple[list[float], list[float]] | None,
        rho_min: float | None = None,
    ) -> bool:
        """Closed-form check: does the robot's move overlap an obstacle (or leave the arena) on the way?

        ``new_xy``: the obstacles' centres at the end of the step (lists of x and y), None if static."""
        box = self._box
        if box is not None and outside_box(tx, ty, box):
            return True  # the arena is convex: a move between two points inside it stays inside
        if not self._reach:
            return False
        mx, my = tx - px, ty - py
        move = math.sqrt(mx * mx + my * my)
        cx, cy = self.cx, self.cy
        if rho is None:
            if self.index is not None:  # static: the circles with rho < R_r + move, in index order
                if rho_min is not None and rho_min >= self._prune_max + move:
                    return False
                reach = self._reach
                for i in self.index.near(px, py, self._prune_max + move).tolist():
                    if segment_hits_circle(px, py, tx, ty, cx[i], cy[i], reach[i]):
                        return True
                return False
            rho = [math.hypot(px - x, py - y) - r for x, y, r in zip(cx, cy, self.radii.tolist())]
        if min(rho) >= self._prune_max + move:
            return False
        prune, reach = self._prune, self._reach
        for i, v in enumerate(rho):
            if v >= prune[i] + move:
                continue
            ox, oy = cx[i], cy[i]
            if new_xy is not None:
                vx, vy = new_xy[0][i] - ox, new_xy[1][i] - oy
            else:
                vx = vy = 0.0
            # relative to the obstacle the robot moves from p to p + m - v: the core's swept test (for
            # a static obstacle the very segment the planner tests, so that both agree on contacts)
            if segment_hits_circle(px, py, tx - vx, ty - vy, ox, oy, reach[i]):
                return True
        return False

    def _resolve(self, x: float, y: float, mx: float, my: float) -> tuple[float, float]:
        """The end of a step with a contact: pymunk's position ``(x, y)``, put back inside the arena and
        out of the obstacles (at their new positions).

        pymunk resolves a contact over several sub-steps, and a robot the field keeps pushing into a
        wall or an obstacle sinks in a little more at every control step until its centre crosses the
        wall or the obstacle (and pymunk pushes it out on the far side). So every overlap left at the
        end of a step is removed in closed form: the robot is moved radially out of each obstacle it
        overlaps, to ``r + R_r`` plus ``CLEARANCE`` (against its move ``(mx, my)`` if it stands on the
        centre). Where that would take it through a wall (an obstacle pressing it against the wall)
        it slides along the wall instead, out of the obstacle's way; in a corner it stays in the
        arena (the walls win). Passes repeat until nothing moves (at most eight). With
        ``step <= R_r`` the robot's centre therefore never enters an obstacle nor leaves the arena.
        """
        eps = self.CLEARANCE
        R = self.radius
        box = self._box
        if box is not None:
            lo_x, lo_y, hi_x, hi_y = box[0] + eps, box[1] + eps, box[2] - eps, box[3] - eps
        at = None  # (with an index) where the circles of the pass were looked up
        for _ in range(8):
            moved = False
            if self.index is None:
                circles = zip(self.cx, self.cy, self._radii_list)
            else:  # the circles that can touch the robot within _RESOLVE_REACH of where the pass starts
                if at is None or math.hypot(x - at[0], y - at[1]) > 0.5 * _RESOLVE_REACH:
                    at, near = (x, y), self._circles_near(x, y, R + _RESOLVE_REACH)
                circles = near
            for ox, oy, r in circles:
                dx, dy = x - ox, y - oy
                reach = r + R
                d2 = dx * dx + dy * dy
                if d2 >= reach * reach:
                    continue
                moved = True
                out = reach + eps
                dist = math.sqrt(d2)
                if dist > 0.0:
                    ux, uy = dx / dist, dy / dist
                else:
                    norm = math.hypot(mx, my)
                    ux, uy = (-mx / norm, -my / norm) if norm > 0 else (1.0, 0.0)
                nx, ny = ox + out * ux, oy + out * uy
                if box is not None:
                    if not lo_x <= nx <= hi_x:  # through a side wall: along it, out of the obstacle
                        nx = min(max(nx, lo_x), hi_x)
                        h = out * out - (nx - ox) ** 2
                        if h > 0.0:
                            ny = oy + math.copysign(math.sqrt(h), dy if dy != 0.0 else uy or 1.0)
                    elif not lo_y <= ny <= hi_y:  # through the top or the bottom wall
                        ny = min(max(ny, lo_y), hi_y)
                        h = out * out - (ny - oy) ** 2
                        if h > 0.0:
                            nx = ox + math.copysign(math.sqrt(h), dx if dx != 0.0 else ux or 1.0)
                x, y = nx, ny
            if box is not None:
                cx = min(max(x, lo_x), hi_x)
                cy = min(max(y, lo_y), hi_y)
                if cx != x or cy != y:
                    moved = True
                    x, y = cx, cy
            if not moved:
                return x, y
        # squeezed (between obstacles, or an obstacle and a wall): the passes undo each other
        return self._nearest_free(x, y)

    def _overlaps(self, x: float, y: float) -> bool:
        """Whether a robot centred at ``(x, y)`` overlaps an obstacle (at the current centres) or a wall."""
        box = self._box
        if box is not None and not (box[0] <= x <= box[2] and box[1] <= y <= box[3]):
            return True
        R = self.radius
        circles = (
            zip(self.cx, self.cy, self._radii_list)
            if self.index is None
            else self._circles_near(x, y, R + 1e-9)
        )
        for ox, oy, r in circles:
            dx, dy = x - ox, y - oy
            if dx * dx + dy * dy < (r + R) * (r + R):
                return True
        return False

    def _nearest_free(self, x: float, y: float) -> tuple[float, float]:
        """The free position nearest to ``(x, y)``: the robot clear of every obstacle and inside the arena.

        The free region is the arena shrunk by ``R_r`` less the discs of radius ``r + R_r`` round the
        obstacles; its point nearest to ``(x, y)`` lies on its boundary: the projection onto a circle
        or a side of the box, or a vertex (two circles, a circle and a side, a corner). Every such
        candidate of the obstacles near ``(x, y)`` is tried; the nearest free one wins. If none is
        free (a robot walled in), ``(x, y)`` is kept.
        """
        eps = self.CLEARANCE
        R = self.radius
        box = self._box
        near = []
        reach_max = R + (max(self._radii_list) if self._radii_list else 0.0)
        circles = (
            zip(self.cx, self.cy, self._radii_list)
            if self.index is None
            else self._circles_near(x, y, R + 4.0 * reach_max + 1e-9)
        )
        for ox, oy, r in circles:
            if math.hypot(x - ox, y - oy) < r + R + 4.0 * reach_max:
                near.append((ox, oy, r + R + eps))
        cands: list[tuple[float, float]] = []
        lines: list[tuple[int, float]] = []  # (axis, value): x = value (axis 0) or y = value (axis 1)
        if box is not None:
            lo_x, lo_y, hi_x, hi_y = box[0] + eps, box[1] + eps, box[2] - eps, box[3] - eps
            cx, cy = min(max(x, lo_x), hi_x), min(max(y, lo_y), hi_y)
            cands += [(cx, cy), (lo_x, cy), (hi_x, cy), (cx, lo_y), (cx, hi_y)]
            cands += [(lo_x, lo_y), (lo_x, hi_y), (hi_x, lo_y), (hi_x, hi_y)]
            lines = [(0, lo_x), (0, hi_x), (1, lo_y), (1, hi_y)]
        for k, (ox, oy, rho) in enumerate(near):
            d = math.hypot(x - ox, y - oy)
            ux, uy = ((x - ox) / d, (y - oy) / d) if d > 0 else (1.0, 0.0)
            cands.append((ox + rho * ux, oy + rho * uy))
            for axis, v in lines:  # the circle against a side of the box
                off = v - (ox if axis == 0 else oy)
                h = rho * rho - off * off
                if h > 0:
                    h = math.sqrt(h)
                    c = oy if axis == 0 else ox
                    for w in (c - h, c + h):
                        cands.append((v, w) if axis == 0 else (w, v))
            for px2, py2, rho2 in near[k + 1 :]:  # two circles
                dx, dy = px2 - ox, py2 - oy
                dd = math.hypot(dx, dy)
                if dd == 0 or dd >= rho + rho2 or dd <= abs(rho - rho2):
                    continue
                a = (rho * rho - rho2 * rho2 + dd * dd) / (2 * dd)
                h = math.sqrt(max(rho * rho - a * a, 0.0))
                mx, my = ox + a * dx / dd, oy + a * dy / dd
                cands.append((mx - h * dy / dd, my + h * dx / dd))
                cands.append((mx + h * dy / dd, my - h * dx / dd))
        best, best_d = (x, y), math.inf
        for qx, qy in cands:
            d = (qx - x) ** 2 + (qy - y) ** 2
            if d < best_d and not self._overlaps(qx, qy):
                best, best_d = (qx, qy), d
        return best

    def _circles_near(self, x: float, y: float, d: float) -> list[tuple[float, float, float]]:
        """``(x, y, r)`` of the circles whose surface lies within ``d`` of ``(x, y)``, in index order (an
        indexed, static world)."""
        cx, cy, r = self.cx, self.cy, self._radii_list
        return [(cx[i], cy[i], r[i]) for i in self.index.near(x, y, d).tolist()]

    def touching(self) -> bool:
        """Whether the robot overlaps an obstacle or a wall now (pymunk shape query)."""
        return bool(self.space.shape_query(self.shape))


# ---------------------------------------------------------------------------------------------------
# the controller
# ---------------------------------------------------------------------------------------------------


class Controller:
    """docs/model.md's controller for one robot: the unit direction of ``F_att + sum f_i + F_vo``.

    Args:
        field: the gains (``zeta``, ``eta``, ``rho0``).
        rho_floor: distances are floored to this inside the repulsion (see
            :class:`vo_gym.core.config.PlannerConfig`).
        kernel: ``"fast"`` (:func:`vo_gym.core.forces.direction_scalar`, on Python floats) or ``"core"``
            (:func:`vo_gym.core.forces.direction_xy`, on arrays).
        virtual_obstacle: ``False`` for the classic APF (no virtual obstacle; lam is ignored).
    """

    KERNELS = ("fast", "core")

    def __init__(
        self,
        field: FieldConfig,
        rho_floor: float = 1e-6,
        kernel: str = "fast",
        *,
        virtual_obstacle: bool = True,
    ) -> None:
        if kernel not in self.KERNELS:
            raise ValueError(f"kernel must be one of {self.KERNELS}, got {kernel!r}")
        self.field = field
        self.rho_floor = float(rho_floor)
        self.kernel = kernel
        self._lam: float | None = None
        self._weights = (1.0, 1.0)
        self.virtual_obstacle = bool(virtual_obstacle)

    def weights(self, lam: float) -> tuple[float, float]:
        """``(c_field, c_vo)`` of :func:`vo_gym.core.forces.lambda_weights` for one ``lam >= 0``."""
        if not self.virtual_obstacle:
            return 1.0, 0.0  # the classic APF (lambda_weights(None))
        if lam != self._lam:
            if self.kernel == "core":
                cf, cv = lambda_weights(np.array([lam]))
                self._weights = (float(cf[0]), float(cv[0]))
            # numpy's power, as in lambda_weights: its cube may differ from Python's by one ulp
            elif lam < 1.0:
                self._weights = (float(np.power(lam, 3.0)), 1.0)
            else:
                self._weights = (1.0, 1.0 / float(np.power(lam, 3.0)))
            self._lam = lam
        return self._weights

    def direction(
        self, dgx: float, dgy: float, rho_g: float, rows: tuple[Sequence[float], ...], lam: float
    ) -> tuple[float, float, bool]:
        """The unit step direction ``(dx, dy)`` and whether the force is exactly zero (stuck).

        ``dgx, dgy`` is ``q_g - q_r`` and ``rho_g`` its norm (> 0); ``rows`` is ``(rho, ux, uy)``, the
        sensed distances of the obstacles and the unit vectors from them towards the robot (sequences of
        length ``n``, one entry per obstacle).
        """
        rho, ux, uy = rows
        c_field, c_vo = self.weights(lam)
        if self.kernel == "core":
            col = lambda v: np.asarray(v, dtype=np.float64).reshape(-1, 1)  # noqa: E731
            dx, dy, stuck = direction_xy(
                np.array([dgx]),
                np.array([dgy]),
                np.array([rho_g]),
                col(rho),
                col(ux),
                col(uy),
                np.array([c_field]),
                np.array([c_vo]),
                self.field,
                self.rho_floor,
            )
            return float(dx[0]), float(dy[0]), bool(stuck[0])
        return direction_scalar(dgx, dgy, rho_g, rho, ux, uy, c_field, c_vo, self.field, self.rho_floor)
