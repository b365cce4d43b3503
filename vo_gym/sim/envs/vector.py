"""The native vector env of ``vo_gym/VirtualObstacle-v0``: N robots stepped as numpy arrays.

``gym.make_vec("vo_gym/VirtualObstacle-v0", num_envs=N, vectorization_mode="vector_entry_point", **kwargs)``
returns a :class:`VirtualObstacleVectorEnv`. It behaves as N :class:`VirtualObstacleEnv` made with the same
``kwargs`` and seeded ``seed + i``, in a ``gymnasium.vector.SyncVectorEnv``: the same batched spaces,
observations, rewards, terminations, truncations, infos (with Gymnasium's ``_key`` masks) and
autoreset (Gymnasium's default next-step mode, ``metadata["autoreset_mode"]``; ``autoreset_mode=
"SameStep"`` is also accepted, with ``final_obs`` and ``final_info`` as Gymnasium's sync env gives them).
The tests compare the two, step by step, with exact and lidar sensing, static and moving obstacles,
collisions, reaching and truncation.

How it stays equal to the pymunk env. The single env's world is a pymunk space, but as long as
nothing touches, its robot moves exactly onto the controller's target and its obstacles follow the
closed-form motion of :class:`vo_gym.sim.world.ObstacleMotion`. This env computes the same with
arrays: the obstacles' bounces, the controller (:func:`vo_gym.core.forces.direction_xy`, the core's
array kernel), the sensing (:func:`vo_gym.sim.sensing.exact_geometry_batch` and
:meth:`vo_gym.sim.sensing.Lidar.sense_batch`, the kernels the single env runs with a batch of one) and
the fitness terms (:func:`vo_gym.core.fitness.turn_term`, :func:`~vo_gym.core.fitness.window_term`,
:func:`~vo_gym.core.fitness.closest_term`). A move that may touch (the world's swept tests of
:mod:`vo_gym.core.geometry`, the robot's move against each obstacle's and the target against the
arena's walls, within ``CONTACT_TOLERANCE`` of contact; the swept test runs only on the robots whose
nearest obstacle is within their move plus their fastest obstacle's, the others cannot touch) is handed
to a pymunk :class:`vo_gym.sim.world.World` rebuilt in the same state, which resolves it exactly as the
single env does. Contacts end episodes here, so this happens at most once
per episode; ``terminate_on_collision=False`` (pymunk resolving contact after contact over an
episode) is refused, as are waypoint ``loops`` and rendering: use
``gym.make_vec(..., vectorization_mode="sync")`` for those.

Speed. Next-step autoresets run at the start of the step (their robots' actions are ignored; the new
robots are sensed in the step's one batch); past half of the robots, sensing and the fitness terms run
on whole arrays (the others' values come out unchanged) rather than on gathered subsets. The new
scenarios come from :func:`vo_gym.core.generators.random_scenario`, one per robot from its own generator.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from vo_gym.core.clearance import ScenarioClearance
from vo_gym.core.config import FieldConfig, real_array
from vo_gym.core.diffdrive import THETA, V, W, X, Y, make_state, track
from vo_gym.core.diffdrive import step as drive_step
from vo_gym.core.fitness import closest_term, turn_term, window_term
from vo_gym.core.forces import direction_xy, lambda_weights
from vo_gym.core.geometry import outside_box, segment_hits_circle
from vo_gym.core.scenarios import Scenario
from vo_gym.sim.dwa_fast import dwa_fast
from vo_gym.sim.envs.config import ScenarioSet, VirtualObstacleConfig, check_start
from vo_gym.sim.envs.native import NativeVectorEnv, vector_seeds
from vo_gym.sim.guide import PathAtlas, lookahead_batch, path_for
from vo_gym.sim.index import IndexAtlas, index_for, swept_hits, uses_index
from vo_gym.sim.sensing import Lidar, exact_directions_batch, exact_geometry_batch, sense_indexed
from vo_gym.sim.world import ObstacleMotion, World

__all__ = ["VirtualObstacleVectorEnv"]

_PI = math.pi
_TWO_PI = 2.0 * math.pi
#: the pymunk worlds of indexed scenarios kept for their contact moves (the oldest dropped beyond)
_WORLDS_KEPT = 512


class VirtualObstacleVectorEnv(NativeVectorEnv):
    """``num_envs`` VirtualObstacle envs stepped together as arrays (see the module's docstring).

    Args:
        num_envs: the number of robots (>= 1).
        autoreset_mode: ``"NextStep"`` (default, Gymnasium's) or ``"SameStep"``.
        max_episode_steps: truncate each episode after this many steps, as gymnasium's ``TimeLimit`` does
            to each single env of ``gym.make_vec(..., vectorization_mode="sync", max_episode_steps=n)``
            (``gym.make_vec`` passes it to a ``vector_entry_point``); None: no time limit.
        config, **kwargs: the configuration, as :class:`vo_gym.sim.envs.virtual_obstacle.VirtualObstacleEnv`
            takes it (:class:`~vo_gym.sim.envs.config.VirtualObstacleConfig`).
    """

    #: metres: a move that comes this close to touching is handed to pymunk (see the module's docstring)
    CONTACT_TOLERANCE = 1e-7

    def _setup(self) -> None:
        # -- configuration
        cfg = self.config
        if not cfg.terminate_on_collision:
            raise ValueError(
                "terminate_on_collision=False is not supported by the native vector env (pymunk resolves "
                "every contact): use gym.make_vec(..., vectorization_mode='sync')"
            )
        if cfg.loops:
            raise ValueError(
                "loops (waypoint loops of moving obstacles) are not supported by the native vector env: use "
                "gym.make_vec(..., vectorization_mode='sync')"
            )
        self.robot = cfg.robot

        # -- spaces
        self.single_observation_space = cfg.observation_space()
        self.single_action_space = cfg.action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

        # -- the sensor (its kernels run on all the robots at once)
        self.lidar = Lidar(cfg.lidar_beams, cfg.lidar_max_range) if cfg.lidar_beams else None
        self._n_beams = cfg.lidar_beams
        # ranges / max_range as ranges * (1 / max_range), the same numbers where max_range is a power of two
        # (the default 4 m): a multiplication is twice as fast as a division
        mr = cfg.lidar_max_range if self.lidar is not None else 1.0
        self._inv_range = 1.0 / mr if math.frexp(mr)[0] == 0.5 else None

        # -- state (the per-robot arrays: _alloc)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._scenarios: list[Scenario | None] = [None] * self.num_envs
        self._fields: list[FieldConfig] = []  # the distinct field configurations in use
        self._field_of = np.zeros(self.num_envs, dtype=np.intp)  # each robot's, an index into _fields
        self._default_field = -1  # the index of FieldConfig() in _fields, once there
        self._slots = -1
        self._started = False
        # robots on scenarios with many circles or groups (vo_gym.sim.index.uses_index) are sensed through
        # their scenario's index, a row of _atlas, and their contact moves go to a pymunk world kept per
        # scenario (restarted in the robot's state); their obstacle slots stay empty
        self._atlas = IndexAtlas()
        self._worlds: dict[tuple, World] = {}
        self._any_indexed = False
        # the global paths (guide="global-path"), each robot's row of _paths, its progress, its aim
        self._paths = PathAtlas()
        self._guided = cfg.guide == "global-path"
        spec = cfg.scenario_spec
        if isinstance(spec, str):
            n = cfg.n_obstacles
        elif isinstance(spec, Scenario):
            n = 0 if uses_index(spec) else spec.n_obstacles
        elif isinstance(spec, ScenarioSet):
            n = max((0 if uses_index(sc) else sc.n_obstacles for sc in spec.scenarios), default=0)
        else:
            n = 0
        self._alloc(n)

    @classmethod
    def default_config(cls) -> VirtualObstacleConfig:
        """The configuration the env starts from, as :meth:`VirtualObstacleEnv.default_config`."""
        return VirtualObstacleConfig()

    # -- state -------------------------------------------------------------------------------------
    def _alloc(self, n: int) -> None:
        """(Re)allocate the per-obstacle arrays for ``n`` slots per robot, keeping the robots' state."""
        N = self.num_envs
        if self._slots < 0:
            z = lambda: np.zeros(N)  # noqa: E731
            self.px, self.py, self.gx, self.gy = z(), z(), z(), z()
            self.time, self.heading, self.last_lam, self.rho_g, self.safe = z(), z(), z(), z(), z()
            self.alphapath, self.d_band, self.min_safe = z(), z(), np.full(N, math.inf)
            self.lastx, self.lasty, self.dirx, self.diry = z(), z(), z(), z()
            self.has_dir = np.zeros(N, dtype=bool)
            self.steps = np.zeros(N, dtype=np.int64)
            self.env_steps = np.zeros(N, dtype=np.int64)
            self.budget = np.zeros(N, dtype=np.int64)
            self.contacts = np.zeros(N, dtype=np.int64)
            self.reached = np.zeros(N, dtype=bool)
            self.stuck = np.zeros(N, dtype=bool)
            self.done = np.zeros(N, dtype=bool)
            self.bounds = np.tile(np.array([-math.inf, -math.inf, math.inf, math.inf]), (N, 1))
            self.ranges = np.full((N, self._n_beams), self.lidar.max_range if self.lidar else 0.0)
            self._pbuf = np.zeros((N, 64, 2))  # each robot's path so far: _plen points
            self._plen = np.zeros(N, dtype=np.intp)
            self._n_moving = np.zeros(N, dtype=np.int64)
            self.vmax = z()  # each robot's fastest obstacle, m/s
            self.indexed = np.zeros(N, dtype=bool)  # sensed through an index
            self._islot = np.zeros(N, dtype=np.int64)  # its row of _atlas
            self._rho0 = z()  # its field's rho0
            self._rows_n = np.zeros(N, dtype=np.int64)  # how many controller rows its sensing gave
            self._pslot = np.zeros(N, dtype=np.int64)  # its global path's row of _paths
            self.progress, self.aim_x, self.aim_y = z(), z(), z()
            # the differential-drive robots: their states (x, y, theta, v, w), each one's global path, and
            # what DWA reads (each robot's distance field slot, whether it reads one)
            self.state = np.zeros((N, 5))
            self._gpaths: list = [None] * N
            self._clearance = ScenarioClearance()
            self._dwa_slot = np.zeros(N, dtype=np.intp)
            self._dwa_field = np.zeros(N, dtype=bool)
        old = self._slots
        if n <= old:
            return
        keep = max(old, 0)

        def grow(name: str, fill: float, dtype=np.float64) -> None:
            a = np.full((N, n), fill, dtype=dtype)
            if keep:
                a[:, :keep] = getattr(self, name)
            setattr(self, name, a)

        for name in ("c0x", "c0y", "vx", "vy", "cx", "cy", "radii", "lox", "loy", "spx", "spy"):
            grow(name, 0.0)
        grow("pad", math.inf)  # 0 in the slots of real obstacles, inf in the empty ones
        grow("line", False, bool)  # moving in a straight line
        grow("fold", False, bool)  # ... and bouncing off the arena's walls
        grow("rho", math.inf)
        self._slots = n
        self._grow_rows(n)

    def _grow_rows(self, k: int) -> None:
        """The controller's input arrays (``c_rho``, ``c_ux``, ``c_uy``) with at least ``k`` columns: the
        obstacle slots, or an indexed robot's rows (absent rows: ``inf, 0, 0``)."""
        old = self.c_rho.shape[1] if hasattr(self, "c_rho") else -1
        if k <= old:
            return
        old = max(old, 0)
        N = self.num_envs
        for name, fill in (("c_rho", math.inf), ("c_ux", 0.0), ("c_uy", 0.0)):
            a = np.full((N, k), fill)
            if old:
                a[:, :old] = getattr(self, name)
            setattr(self, name, a)

    # -- gymnasium API -----------------------------------------------------------------------------
    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        """Reset every robot (seeds ``seed + i``, or a list of seeds, or None); ``options`` as the single
        env's."""
        N = self.num_envs
        seeds = vector_seeds(seed, N)
        spec = self.config.reset_scenario(options)
        if seeds[0] is not None and isinstance(seed, (int, np.integer)):
            super().reset(seed=int(seed))  # the vector env's own np_random, as Gymnasium's envs seed it
        self._reset_ids(np.arange(N), seeds, spec)
        self._started = True
        no = np.zeros(N, dtype=bool)
        zero = np.zeros(N)
        infos = self._infos(
            no, {"progress": zero, "reach": zero, "collision": zero}, np.ones(N, dtype=bool), no
        )
        return self._observations(), infos

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        N = self.num_envs
        cfg = self.config
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            resetting = self.done.copy()
        else:
            resetting = np.zeros(N, dtype=bool)
        active = ~resetting
        lam = self._lam(actions, active)  # (checked before anything changes)
        reset_ids = np.flatnonzero(resetting)
        if reset_ids.size:  # next-step autoreset: these robots start a new episode, their action ignored;
            # reset first, they are sensed with the others (a masked step leaves them as reset)
            self._reset_ids(reset_ids, None, cfg.scenario_spec, sense=False)
        px, py = self.px.copy(), self.py.copy()
        dgx, dgy = self.gx - px, self.gy - py
        rho_g0 = np.sqrt(dgx * dgx + dgy * dgy)
        step_len = cfg.robot.step
        drive = cfg.diff_drive
        final = rho_g0 <= step_len if not drive else np.zeros(N, dtype=bool)
        self.last_lam = np.where(active, lam, self.last_lam)
        self.env_steps += active
        if drive:  # the differential-drive robot: its state after one period (the target: its position)
            new, stuck = self._drive(px, py, dgx, dgy, rho_g0, lam, active)
            tx, ty = new[:, X].copy(), new[:, Y].copy()
        else:
            # the controller (for the robots that are not on their final move), attracted to the goal or,
            # with a global path, to the point ahead on it
            dx, dy, stuck = self._apf(px, py, dgx, dgy, rho_g0, lam)
            stuck &= active & ~final
            tx = np.where(final, self.gx, px + step_len * dx)
            ty = np.where(final, self.gy, py + step_len * dy)
        moving = active & ~stuck
        self.stuck |= stuck
        # the world: obstacles at t + dt, the move, contacts (handed to pymunk)
        t1 = self.time + cfg.control_period
        if self._n_moving.any():
            nx_c, ny_c = self._centers(t1)
        else:
            nx_c, ny_c = self.cx, self.cy
        maybe = self._maybe_contact(px, py, tx, ty, nx_c, ny_c, moving)
        contact = np.zeros(N, dtype=bool)
        nx, ny = tx.copy(), ty.copy()
        for i in np.flatnonzero(maybe).tolist():
            contact[i], nx[i], ny[i], self.contacts[i] = self._pymunk_move(i, float(tx[i]), float(ty[i]))
        self.px = np.where(moving, nx, px)
        self.py = np.where(moving, ny, py)
        self.time = np.where(moving, t1, self.time)
        if self._n_moving.any():
            mv = moving[:, None]
            self.cx = np.where(mv, nx_c, self.cx)
            self.cy = np.where(mv, ny_c, self.cy)
        self.steps += moving & (~final | contact)
        if drive:  # the new states, at pymunk's positions after a contact
            new[:, X], new[:, Y] = self.px, self.py
            self.state = np.where(moving[:, None], new, self.state)
        ids = np.flatnonzero(moving)
        sensed = np.flatnonzero(moving | resetting) if reset_ids.size else ids
        self._sense(sensed)
        if self._guided:
            self._aim(sensed)
        mx, my = self.px - px, self.py - py
        if drive:  # a period without a move (a turn on the spot, a stop) adds no point to the fitness
            moved = moving & ((mx != 0.0) | (my != 0.0))
            self._add_points(np.flatnonzero(moved), moved)
            stayed = moving & ~moved
            if stayed.any():
                self.min_safe = np.where(stayed, np.minimum(self.min_safe, self.safe), self.min_safe)
        else:
            self._add_points(ids, moving)
        self._append_points(ids)
        if reset_ids.size:
            self._window(reset_ids)  # the first point's share of d
        ngx, ngy = self.gx - self.px, self.gy - self.py
        if drive:
            self.heading = np.where(moving, self.state[:, THETA], self.heading)
            self.rho_g = np.where(moving, np.sqrt(ngx * ngx + ngy * ngy), self.rho_g)
            arrived = ~contact & (self.rho_g <= cfg.reach_radius)
            self.reached = np.where(active & ~stuck, arrived, self.reached & ~active)
        else:
            turned = moving & ((mx != 0.0) | (my != 0.0))
            self.heading = np.where(turned, np.arctan2(my, mx), self.heading)
            self.reached = np.where(active & ~stuck, final & ~contact, self.reached & ~active)
            self.rho_g = np.where(moving, np.sqrt(ngx * ngx + ngy * ngy), self.rho_g)
        # rewards, ends
        progress = cfg.progress_weight * (rho_g0 - self.rho_g) / step_len
        reach = np.where(self.reached, cfg.reach_bonus, 0.0)
        collision = np.where(contact, -cfg.collision_penalty, 0.0)
        rewards = progress + reach + collision
        terminated = active & (self.reached | self.stuck | contact)
        over = self.steps >= self.budget
        if not drive:  # (the holonomic robot's final move onto the goal: one attempt beyond the budget)
            over &= (self.rho_g > step_len) | (self.steps > self.budget)
        truncated = active & ~terminated & over
        if self.max_episode_steps is not None:  # gymnasium's TimeLimit: also on a step that terminates
            truncated |= active & (self.env_steps >= self.max_episode_steps)
        ended = terminated | truncated
        self.done = np.where(active, ended, self.done)
        rewards = np.where(active, rewards, 0.0)
        everyone = np.ones(N, dtype=bool)
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            if ended.any():  # same-step autoreset: the ended episodes' last step goes to final_obs/final_info
                terms = {"progress": progress, "reach": reach, "collision": collision}
                final_obs = np.full(N, None, dtype=object)
                last = self._observations()
                done_ids = np.flatnonzero(ended)
                for i in done_ids.tolist():
                    final_obs[i] = last[i]
                final_info = self._infos(contact, terms, ended, ended)
                self._reset_ids(done_ids, None, cfg.scenario_spec)
                contact = contact & ~ended
                progress, reach, collision = (np.where(ended, 0.0, x) for x in (progress, reach, collision))
            terms = {"progress": progress, "reach": reach, "collision": collision}
            infos = self._infos(contact, terms, everyone, np.zeros(N, dtype=bool))
            if ended.any():
                infos["final_obs"], infos["_final_obs"] = final_obs, ended.copy()
                infos["final_info"], infos["_final_info"] = final_info, ended.copy()
        else:
            if reset_ids.size:  # (reset at the start of the step)
                progress, reach, collision = (
                    np.where(resetting, 0.0, x) for x in (progress, reach, collision)
                )
            terms = {"progress": progress, "reach": reach, "collision": collision}
            infos = self._infos(contact, terms, everyone, ended)
        return self._observations(), rewards, terminated, truncated, infos

    # -- reset -------------------------------------------------------------------------------------

    def _reset_ids(
        self, ids: np.ndarray, seeds: list[int | None] | None, spec: str | Scenario, sense: bool = True
    ) -> None:
        """New episodes for the robots ``ids`` (seeded from ``seeds`` if given); ``sense=False`` leaves their
        sensing and their first point's share of ``d`` (:meth:`_window`) to the caller."""
        cfg = self.config
        robot = cfg.robot
        R = robot.radius
        rngs = self._rngs
        scs = []
        for j, i in enumerate(ids.tolist()):
            if seeds is not None and (seeds[j] is not None or rngs[i] is None):
                rngs[i], _ = seeding.np_random(seeds[j])
            elif rngs[i] is None:
                rngs[i], _ = seeding.np_random()
            scs.append(cfg.draw_scenario(rngs[i], spec))
        K = len(scs)
        indexed = [uses_index(sc) for sc in scs]
        any_indexed = any(indexed)
        counts = [0 if ix else sc.n_obstacles for sc, ix in zip(scs, indexed)] if any_indexed else None
        if counts is None:
            counts = [sc.n_obstacles for sc in scs]
        self._alloc(max(counts, default=0))
        n = self._slots
        if K and min(counts) == n and not any_indexed:  # every scenario fills the slots (generated: always)
            C = np.array([sc.centers for sc in scs]).reshape(K, n, 2)
            V = np.array([sc.velocities for sc in scs]).reshape(K, n, 2)
            radii = np.array([sc.radii for sc in scs]).reshape(K, n)
            pad = np.zeros((K, n))
        else:
            C, V = np.zeros((K, n, 2)), np.zeros((K, n, 2))
            radii, pad = np.zeros((K, n)), np.full((K, n), math.inf)
            for j, (sc, k) in enumerate(zip(scs, counts)):
                if k:
                    C[j, :k], V[j, :k], radii[j, :k], pad[j, :k] = sc.centers, sc.velocities, sc.radii, 0.0
        start = np.array([sc.start for sc in scs]).reshape(K, 2)
        goal = np.array([sc.goal for sc in scs]).reshape(K, 2)
        no_bounds = (-math.inf, -math.inf, math.inf, math.inf)
        bounds = np.array([no_bounds if sc.bounds is None else sc.bounds for sc in scs]).reshape(K, 4)
        # check_start on all of them at once (the same arithmetic); the first that fails raises its error
        rho_start = np.hypot(start[:, None, 0] - C[..., 0], start[:, None, 1] - C[..., 1]) - radii + pad
        bad = (
            (rho_start < R).any(axis=1)
            | ~(bounds[:, 0] + R <= start[:, 0])
            | ~(start[:, 0] <= bounds[:, 2] - R)
            | ~(bounds[:, 1] + R <= start[:, 1])
            | ~(start[:, 1] <= bounds[:, 3] - R)
        )
        if bad.any() or any_indexed:
            for j in np.flatnonzero(bad | np.array(indexed, dtype=bool)).tolist():
                check_start(scs[j], R)  # (an indexed scenario's circles are not in the slots: checked here)
        # the moving obstacles' fit in the arena (ObstacleMotion) and the step budgets (VirtualObstacleConfig.
        # budget), each checked where it may fail, robot by robot as the single env would
        planner = cfg.episode_planner
        moving = (V != 0.0).any(axis=(1, 2)) & np.isfinite(bounds[:, 0])
        if planner.max_steps is not None:
            b = np.full(K, float(planner.max_steps))
        else:
            dist = np.hypot(goal[:, 0] - start[:, 0], goal[:, 1] - start[:, 1])
            b = np.maximum(np.ceil(planner.budget_factor * dist / robot.step), 1.0)
        over = b > cfg.MAX_BUDGET
        for j in np.flatnonzero(moving | over).tolist():
            sc = scs[j]
            if moving[j]:
                ObstacleMotion(sc.centers, sc.radii, sc.velocities, sc.bounds)  # checks that they fit
            if over[j]:
                cfg.budget(sc)  # raises its error
        budget = b.astype(np.int64)
        # the field configuration of each (an index into _fields)
        if cfg.field is not None:
            fields = [self._field_index(cfg.field)] * K
        else:
            if self._default_field < 0:
                self._default_field = self._field_index(FieldConfig())
            d = self._default_field
            fields = [d if sc.gains is None else self._field_index(sc.gains) for sc in scs]
        self._field_of[ids] = fields
        for i, sc in zip(ids.tolist(), scs):
            self._scenarios[i] = sc
        if any_indexed or self._any_indexed:  # (robots on slotted scenarios only: nothing to do)
            for i, sc, ix in zip(ids.tolist(), scs, indexed):
                if ix:
                    self._islot[i] = self._atlas.slot(index_for(sc))
            self._any_indexed = True
            self.indexed[ids] = indexed
            self._rho0[ids] = [self._fields[f].rho0 for f in fields]
        if self._guided:
            for i, sc in zip(ids.tolist(), scs):
                cfg.check_guide(sc, plan=False)
                self._gpaths[i] = path_for(sc, robot)
                self._pslot[i] = self._paths.slot(self._gpaths[i])
            self.progress[ids] = 0.0
        if cfg.dwa_config is not None:
            slot, field, _, _ = self._clearance.rows_for(scs)
            self._dwa_slot[ids], self._dwa_field[ids] = slot, field
        speeds = np.hypot(V[..., 0], V[..., 1])
        line = speeds > 0  # moving in a straight line
        self.vmax[ids] = speeds.max(axis=1) if n else 0.0
        self.c0x[ids], self.c0y[ids] = C[..., 0], C[..., 1]
        self.cx[ids], self.cy[ids] = C[..., 0], C[..., 1]
        self.vx[ids], self.vy[ids] = V[..., 0], V[..., 1]
        self.radii[ids], self.pad[ids] = radii, pad
        self.line[ids] = line
        self.fold[ids] = line & np.isfinite(bounds[:, :1])  # ... bouncing off the walls
        self._n_moving[ids] = line.sum(axis=1)
        # (infinite bounds give lo = -inf and span = inf - -inf = inf, no NaN: never folded)
        lox, loy = bounds[:, :1] + radii, bounds[:, 1:2] + radii
        self.lox[ids], self.loy[ids] = lox, loy
        self.spx[ids], self.spy[ids] = (bounds[:, 2:3] - radii) - lox, (bounds[:, 3:4] - radii) - loy
        self.bounds[ids] = bounds
        self.budget[ids] = budget
        self.px[ids], self.py[ids] = start[:, 0], start[:, 1]
        self.gx[ids], self.gy[ids] = goal[:, 0], goal[:, 1]
        self._plen[ids] = 0
        self._append_points(ids)
        self.time[ids] = 0.0
        self.steps[ids] = 0
        self.env_steps[ids] = 0
        self.contacts[ids] = 0
        self.reached[ids] = False
        self.stuck[ids] = False
        self.done[ids] = False
        self.last_lam[ids] = 0.0 if cfg.fixed_lam is None else cfg.fixed_lam
        self.alphapath[ids] = 0.0
        self.d_band[ids] = 0.0
        self.min_safe[ids] = math.inf
        self.has_dir[ids] = False
        self.lastx[ids], self.lasty[ids] = self.px[ids], self.py[ids]
        if sense:
            self._sense(ids)
            if self._guided:
                self._aim(ids)
            self._window(ids)
        dgx, dgy = self.gx[ids] - self.px[ids], self.gy[ids] - self.py[ids]
        self.heading[ids] = np.arctan2(dgy, dgx)
        self.rho_g[ids] = np.sqrt(dgx * dgx + dgy * dgy)
        if cfg.diff_drive:  # at rest, facing the goal
            self.state[ids] = make_state(self.px[ids], self.py[ids], self.heading[ids])
            self.heading[ids] = self.state[ids, THETA]

    # -- the pieces of a step ----------------------------------------------------------------------
    def _lam(self, actions: Any, active: np.ndarray) -> np.ndarray:
        lam = self.config.fixed_lam
        if lam is not None:
            return np.full(self.num_envs, lam)
        expected = f"an array of shape ({self.num_envs}, 1) holding lam"
        a = real_array("actions", actions, what=expected)  # a complex lam or a boolean is refused
        if a.shape not in ((self.num_envs, 1), (self.num_envs,)):  # as the single env: no (1, N)
            raise ValueError(
                f"actions must be an array of shape ({self.num_envs}, 1) holding lam, got shape {a.shape}"
            )
        a = a.reshape(-1)
        bad = active & ~np.isfinite(a)
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(f"actions (lam) must be finite, got {a[i]!r} for env {i}")
        return np.clip(np.where(active, a, 0.0), 0.0, 1.0)

    def _apf(self, px, py, dgx, dgy, rho_g0, lam):
        """The APF's direction for every robot, attracted to the goal or, with a global path, to the point
        ahead on it."""
        if self._guided:
            ax, ay = self.aim_x - px, self.aim_y - py
            rho_a = np.sqrt(ax * ax + ay * ay)
            use = rho_a > 0.0
            return self._direction(
                np.where(use, ax, dgx), np.where(use, ay, dgy), np.where(use, rho_a, rho_g0), lam
            )
        return self._direction(dgx, dgy, rho_g0, lam)

    def _drive(self, px, py, dgx, dgy, rho_g0, lam, active):
        """The differential-drive robots' states after one period (the active ones; the others' unchanged)
        and the APF robots stuck on an exact zero of the field: the APF's direction through the tracking
        law (:func:`vo_gym.core.diffdrive.track`), or DWA's command (:func:`vo_gym.core.dwa.dwa_command`'s
        decision, compiled: :func:`vo_gym.sim.dwa_fast.dwa_fast`; one call for every robot, each reading its
        own scenario's obstacles), then
        :func:`vo_gym.core.diffdrive.step`."""
        cfg = self.config
        S = self.state
        new = S.copy()
        if cfg.controller == "apf":
            dx, dy, stuck = self._apf(px, py, dgx, dgy, rho_g0, lam)
            stuck &= active
            go = np.flatnonzero(active & ~stuck)
            if go.size:
                direction = np.stack((dx[go], dy[go]), axis=1)
                v, w = track(S[go], direction, cfg.drive, cfg.tracking_config, goal_distance=rho_g0[go])
        else:
            stuck = np.zeros(self.num_envs, dtype=bool)
            go = np.flatnonzero(active)
            if go.size:
                v, w = self._dwa(go, px, py)
        if go.size:
            new[go] = drive_step(S[go], v, w, cfg.drive)
        return new, stuck

    def _dwa(self, ids: np.ndarray, px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """DWA's commands of the robots ``ids``, as the single env's (``VirtualObstacleEnv._dwa_command``): a
        distance field of each indexed or many-circle scenario, else the exact distances to the robot's
        circles where they are now; the walls."""
        cfg = self.config
        r = np.where(self.pad[ids] == 0.0, self.radii[ids], -np.inf)
        circles = np.stack((self.cx[ids], self.cy[ids], r))
        self._clearance.set((self._dwa_slot[ids], self._dwa_field[ids], circles, self.bounds[ids]))
        goal = np.stack((self.gx[ids], self.gy[ids]), axis=1)
        path = local = None
        if self._guided:
            path = [self._gpaths[i].points for i in ids.tolist()]
            x, y = px[ids], py[ids]
            ax, ay = self.aim_x[ids] - x, self.aim_y[ids] - y
            on = (ax == 0.0) & (ay == 0.0)  # on the lookahead point: the goal instead
            if on.any():
                ax = np.where(on, goal[:, 0] - x, ax)
                ay = np.where(on, goal[:, 1] - y, ay)
            local = np.stack((x + ax, y + ay), axis=1)
        v, w, _ = dwa_fast(self.state[ids], cfg.dwa_config, goal, path, self._clearance, local_goal=local)
        return v, w

    def _direction(self, dgx, dgy, rho_g, lam):
        """The controller (:func:`vo_gym.core.forces.direction_xy`) for every robot; ``rho_g = 0`` is
        harmless."""
        cfg = self.config
        if cfg.virtual_obstacle:
            c_field, c_vo = lambda_weights(lam)
        else:
            c_field, c_vo = np.ones(self.num_envs), np.zeros(self.num_envs)
        safe_rho_g = np.where(rho_g > 0, rho_g, 1.0)
        rho_floor = cfg.planner.rho_floor
        groups = np.unique(self._field_of) if len(self._fields) > 1 else np.zeros(1, dtype=np.intp)
        c_rho, c_ux, c_uy = self.c_rho, self.c_ux, self.c_uy
        if self._any_indexed:  # only the columns in use (an indexed robot's rows beyond its count are absent)
            w = max(self._slots, int(self._rows_n.max()))
            if w < c_rho.shape[1]:
                c_rho, c_ux, c_uy = c_rho[:, :w], c_ux[:, :w], c_uy[:, :w]
        if groups.size == 1:
            return direction_xy(
                dgx,
                dgy,
                safe_rho_g,
                c_rho.T.copy(),
                c_ux.T.copy(),
                c_uy.T.copy(),
                c_field,
                c_vo,
                self._fields[int(groups[0])],
                rho_floor,
            )
        dx, dy, stuck = np.zeros(self.num_envs), np.zeros(self.num_envs), np.zeros(self.num_envs, dtype=bool)
        for g in groups.tolist():
            m = self._field_of == g
            rx, ry, rs = direction_xy(
                dgx[m],
                dgy[m],
                safe_rho_g[m],
                c_rho[m].T.copy(),
                c_ux[m].T.copy(),
                c_uy[m].T.copy(),
                c_field[m],
                c_vo[m],
                self._fields[g],
                rho_floor,
            )
            dx[m], dy[m], stuck[m] = rx, ry, rs
        return dx, dy, stuck

    def _field_index(self, fc: FieldConfig) -> int:
        for k, f in enumerate(self._fields):
            if f == fc:
                return k
        self._fields.append(fc)
        return len(self._fields) - 1

    def _centers(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The obstacles' centres at times ``t`` (:meth:`vo_gym.sim.world.ObstacleMotion.positions`)."""
        out = []
        for c0, v, lo, span in (
            (self.c0x, self.vx, self.lox, self.spx),
            (self.c0y, self.vy, self.loy, self.spy),
        ):
            p = c0 + v * t[:, None]
            with np.errstate(invalid="ignore", divide="ignore"):
                u = np.mod(p - lo, 2.0 * span)
                folded = lo + np.where(u <= span, u, 2.0 * span - u)
            folded = np.where(span > 0, folded, lo)
            out.append(np.where(self.fold, folded, np.where(self.line, p, c0)))
        return out[0], out[1]

    def _maybe_contact(self, px, py, tx, ty, ncx, ncy, moving) -> np.ndarray:
        """The ``moving`` robots whose move may touch an obstacle or a wall: the world's closed-form tests
        (:mod:`vo_gym.core.geometry`) with the obstacles and walls grown by ``CONTACT_TOLERANCE``."""
        cfg = self.config
        R = cfg.robot.radius
        tol = self.CONTACT_TOLERANCE
        b = self.bounds
        grow = R + tol
        out = outside_box(tx, ty, (b[:, 0] + grow, b[:, 1] + grow, b[:, 2] - grow, b[:, 3] - grow))
        out &= moving
        if self._slots:
            # relative to each obstacle (moving from its centre now to the next) the robot moves from
            # p to p + m - v: the swept test of World._swept_contact. A robot farther from every obstacle
            # (rho, from safe) than its move plus its fastest obstacle's cannot come within reach (the
            # triangle inequality; 1e-6 m covers the rounding): the test runs on the others only.
            off = R + cfg.robot.margin
            near = moving & (self.safe + off <= grow + cfg.robot.step + self.vmax * cfg.control_period + 1e-6)
            if self._any_indexed:
                near &= ~self.indexed  # (their slots are empty)
            idx = np.flatnonzero(near)
            if idx.size:
                cx, cy = self.cx[idx], self.cy[idx]
                bx = tx[idx, None] - (ncx[idx] - cx)
                by = ty[idx, None] - (ncy[idx] - cy)
                reach = np.where(
                    self.pad[idx] == 0.0, self.radii[idx] + grow, 0.0
                )  # empty slots: never closer than 0
                hit = segment_hits_circle(px[idx, None], py[idx, None], bx, by, cx, cy, reach).any(axis=1)
                out[idx] |= hit
        if self._any_indexed:  # the indexed robots' static circles near their start, through the index
            off = R + cfg.robot.margin
            near = moving & self.indexed & (self.safe + off <= grow + cfg.robot.step + 1e-6)
            idx = np.flatnonzero(near)
            if idx.size:
                out[idx] |= swept_hits(
                    self._atlas, self._islot[idx], px[idx], py[idx], tx[idx], ty[idx], grow,
                    grow + cfg.robot.step + 1e-6,
                )  # fmt: skip
        return out

    def _pymunk_move(self, i: int, tx: float, ty: float) -> tuple[bool, float, float, int]:
        """The move of robot ``i`` in a pymunk world rebuilt in its state: ``(contact, x, y, contacts)``."""
        cfg = self.config
        sc = self._scenarios[i]
        if self.indexed[i]:  # the scenario's world, kept and restarted in the robot's state
            key = (index_for(sc).digest, sc.bounds)
            world = self._worlds.get(key)
            if world is None:
                if len(self._worlds) >= _WORLDS_KEPT:
                    self._worlds.pop(next(iter(self._worlds)))
                world = self._worlds[key] = World(sc, cfg.robot, dt=cfg.control_period, substeps=cfg.substeps)
            world.restart(float(self.px[i]), float(self.py[i]), float(self.time[i]))
            off = cfg.robot.radius + cfg.robot.margin
            contact = world.move_to(tx, ty, None, float(self.safe[i]) + off)
            return bool(contact), world.px, world.py, int(world.contacts)
        world = World(sc, cfg.robot, dt=cfg.control_period, substeps=cfg.substeps, loop_speed=cfg.loop_speed)
        world.time = float(self.time[i])
        world.px, world.py = float(self.px[i]), float(self.py[i])
        world.body.position = (world.px, world.py)
        k = self._scenarios[i].n_obstacles
        world._set_centers(np.stack((self.cx[i, :k], self.cy[i, :k]), axis=1))
        contact = world.move_to(tx, ty, self.rho[i, :k].tolist())
        return bool(contact), world.px, world.py, int(world.contacts)

    def _sense(self, ids: np.ndarray) -> None:
        """Geometry, ``safe`` and the sensors' readings (the controller's input) at the robots' positions.

        Past half of the robots it senses them all (the others' readings, of unchanged positions, come out
        the same) to spare the gathers and scatters of a subset."""
        if ids.size == 0:
            return
        if self._any_indexed and self.indexed.any():
            ix = self.indexed[ids]
            if ix.any():
                self._sense_indexed(ids[ix])
            if not ix.all():
                self._sense_slots(ids[~ix])
            return
        self._sense_slots(ids, whole=2 * ids.size > self.num_envs)

    def _sense_indexed(self, ids: np.ndarray) -> None:
        """:meth:`_sense` of robots on indexed scenarios (:func:`vo_gym.sim.sensing.sense_indexed`, in place,
        the robots of one scenario one after the other)."""
        cfg = self.config
        robots = ids[np.argsort(self._islot[ids], kind="stable")] if len(self._atlas) > 1 else ids
        while True:
            need = sense_indexed(
                self._atlas, robots, self._islot, self.px, self.py, self.bounds, self._rho0,
                cfg.sensing == "exact", self.lidar, self.ranges, self.safe, self.c_rho, self.c_ux, self.c_uy,
                self._rows_n,
            )  # fmt: skip
            if need <= self.c_rho.shape[1]:
                break
            self._grow_rows(max(need, 2 * self.c_rho.shape[1]))
        self.safe[ids] -= cfg.robot.radius + cfg.robot.margin

    def _sense_slots(self, ids: np.ndarray, whole: bool = False) -> None:
        """:meth:`_sense` of robots whose obstacles are in their slots (``whole``: sense every robot, the
        others' readings coming out unchanged, to spare the gathers and scatters of a subset)."""
        cfg = self.config
        sl = slice(None) if whole else ids
        px, py = self.px[sl], self.py[sl]
        radii = self.radii[sl]
        ex, ey, dist, rho = exact_geometry_batch(px, py, self.cx[sl], self.cy[sl], radii)
        rho += self.pad[sl]
        self.rho[sl] = rho
        off = cfg.robot.radius + cfg.robot.margin
        if self._slots:
            safe = np.ascontiguousarray(rho.T).min(axis=0)  # (much faster than rho.min(axis=1), the same)
            safe -= off
            self.safe[sl] = safe
        else:
            self.safe[sl] = math.inf
        lidar = self.lidar
        k = self._slots
        narrow = (
            self.c_rho.shape[1] == k
        )  # (else an indexed robot needed more columns: the slots are the first)
        if cfg.sensing == "exact":
            if lidar is not None:
                walls = lidar.wall_ranges_batch(px, py, self.bounds[sl])
                self.ranges[sl] = lidar.scan_batch(ex, ey, dist, rho, radii, walls)[0]
            ux, uy = exact_directions_batch(ex, ey, dist)
            if narrow:
                self.c_rho[sl], self.c_ux[sl], self.c_uy[sl] = rho, ux, uy
            else:
                self.c_rho[sl, :k], self.c_ux[sl, :k], self.c_uy[sl, :k] = rho, ux, uy
        else:
            ranges, ob_range, _, ux, uy = lidar.sense_batch(px, py, self.bounds[sl], ex, ey, dist, rho, radii)
            if isinstance(sl, slice) and narrow:  # every robot: keep the new arrays (no one else holds them)
                self.ranges, self.c_rho, self.c_ux, self.c_uy = ranges, ob_range, ux, uy
            elif narrow:
                self.ranges[sl] = ranges
                self.c_rho[sl], self.c_ux[sl], self.c_uy[sl] = ob_range, ux, uy
            else:
                self.ranges[sl] = ranges
                self.c_rho[sl, :k], self.c_ux[sl, :k], self.c_uy[sl, :k] = ob_range, ux, uy
        if self._any_indexed:
            self._rows_n[sl] = 0

    def _aim(self, ids: np.ndarray) -> None:
        """With a global path: the robots' progress along their paths and the points they aim at
        (:func:`vo_gym.sim.guide.lookahead_batch`, the core's ``lookahead``)."""
        if ids.size == 0:
            return
        cfg = self.config
        m = ids.size
        ax, ay, prog = np.empty(m), np.empty(m), np.empty(m)
        lookahead_batch(
            self._paths, self._pslot[ids], self.px[ids], self.py[ids], self.progress[ids], cfg.aim_distance,
            cfg.lookahead_search, ax, ay, prog,
        )  # fmt: skip
        self.aim_x[ids], self.aim_y[ids], self.progress[ids] = ax, ay, prog

    def _append_points(self, ids: np.ndarray) -> None:
        """Append the robots' positions to their paths."""
        if ids.size == 0:
            return
        at = self._plen[ids]
        cap = self._pbuf.shape[1]
        if int(at.max()) >= cap:
            grown = np.zeros((self.num_envs, 2 * cap, 2))
            grown[:, :cap] = self._pbuf
            self._pbuf = grown
        self._pbuf[ids, at, 0] = self.px[ids]
        self._pbuf[ids, at, 1] = self.py[ids]
        self._plen[ids] = at + 1

    def _window(self, ids: np.ndarray, mask: np.ndarray | None = None) -> None:
        """The new points' share of the fitness term ``d`` and the closest approach so far, for the robots
        ``ids`` (or, given their ``mask``, on all the arrays: the others add 0 and keep their minimum)."""
        cfg = self.config.fitness
        band = cfg.band_for(self.robot)
        safe = self.safe if mask is not None else self.safe[ids]
        finite = np.isfinite(safe)
        share = window_term(np.where(finite, safe, 0.0), band, cfg.w, cfg.S)
        if mask is None:
            self.d_band[ids] += np.where(finite, share, 0.0)
            self.min_safe[ids] = np.minimum(self.min_safe[ids], safe)
        else:
            self.d_band += np.where(finite & mask, share, 0.0)
            self.min_safe = np.where(mask, np.minimum(self.min_safe, safe), self.min_safe)

    def _add_points(self, ids: np.ndarray, mask: np.ndarray) -> None:
        """The fitness of the paths grown by the new positions of the robots ``ids`` (``mask``), as
        :class:`FitnessTracker.add`; past half of the robots on all the arrays (the others unchanged)."""
        if ids.size == 0:
            return
        if 2 * ids.size <= self.num_envs:
            x, y = self.px[ids], self.py[ids]
            sx, sy = x - self.lastx[ids], y - self.lasty[ids]
            hd = self.has_dir[ids]
            turn = turn_term(self.dirx[ids], self.diry[ids], sx, sy)
            self.alphapath[ids] += np.where(hd, turn, 0.0)
            self.dirx[ids], self.diry[ids] = sx, sy
            self.has_dir[ids] = True
            self.lastx[ids], self.lasty[ids] = x, y
            self._window(ids)
            return
        x, y = self.px, self.py
        sx, sy = x - self.lastx, y - self.lasty
        turn = turn_term(self.dirx, self.diry, sx, sy)
        self.alphapath += np.where(mask & self.has_dir, turn, 0.0)
        self.dirx, self.diry = np.where(mask, sx, self.dirx), np.where(mask, sy, self.diry)
        self.has_dir |= mask
        self.lastx, self.lasty = np.where(mask, x, self.lastx), np.where(mask, y, self.lasty)
        self._window(ids, mask)

    def _observations(self) -> np.ndarray:
        n = self._n_beams
        drive = self.config.diff_drive
        obs = np.empty((self.num_envs, n + (6 if drive else 4)), dtype=np.float32)
        if n:
            if self._inv_range is not None:
                np.multiply(self.ranges, self._inv_range, out=obs[:, :n], casting="unsafe")
            else:
                np.divide(self.ranges, self.lidar.max_range, out=obs[:, :n], casting="unsafe")
        rho_g = self.rho_g
        obs[:, n] = np.minimum(rho_g, self.config.max_goal_distance)
        x = np.arctan2(self.gy - self.py, self.gx - self.px) - self.heading
        # math.remainder(x, 2 pi) for |x| < 2 pi, exactly (the subtractions are exact)
        x = np.where(x > _PI, x - _TWO_PI, np.where(x < -_PI, x + _TWO_PI, x))
        obs[:, n + 1] = np.where(rho_g > 0, x, 0.0)
        obs[:, n + 2] = self.heading
        obs[:, n + 3] = self.last_lam
        if drive:
            obs[:, n + 4] = self.state[:, V]
            obs[:, n + 5] = self.state[:, W]
        return obs

    def _infos(self, contact, terms, mask, ended) -> dict[str, Any]:
        """The single env's info entries as arrays, each with its mask ``_key`` (``mask``)."""
        cfg = self.config.fitness
        band = cfg.band_for(self.robot)
        d = self.d_band + closest_term(self.min_safe, band, cfg.w, cfg.S)
        partial = cfg.w1 * self.alphapath + cfg.w2 * d
        values = {
            "reached": self.reached.copy(),
            "collided": np.asarray(contact, dtype=bool).copy(),
            "stuck": self.stuck.copy(),
            "contacts": self.contacts.copy(),
            "safe": self.safe.copy(),
            "min_safe": self.min_safe.copy(),
            "alphapath": self.alphapath.copy(),
            "d": d,
            "partial_fitness": partial,
            "fitness": np.where(self.reached, partial, math.inf),
            "lam": self.last_lam.copy(),
            "steps": self.steps.copy(),
            "distance_to_goal": self.rho_g.copy(),
            "time": self.time.copy(),
        }
        if self._guided:
            values["lookahead"] = np.stack((self.aim_x, self.aim_y), axis=1)
        if self.config.diff_drive:
            values["state"] = self.state.copy()
        infos: dict[str, Any] = {}
        full = bool(mask.all())
        zero = np.zeros(())
        for key, v in values.items():
            m = mask if v.ndim == 1 else mask[:, None]
            infos[key] = v if full else np.where(m, v, zero.astype(v.dtype))
            infos["_" + key] = mask.copy()
        rt: dict[str, Any] = {}
        for key, v in terms.items():
            rt[key] = np.array(v, dtype=np.float64) if full else np.where(mask, v, 0.0)
            rt["_" + key] = mask.copy()
        infos["reward_terms"], infos["_reward_terms"] = rt, mask.copy()
        if ended.any():
            path = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(ended).tolist():
                seg = self._pbuf[i, : self._plen[i]]
                path[i] = tuple(
                    zip(seg[:, 0].tolist(), seg[:, 1].tolist())
                )  # the single env's tuple of (x, y)
            infos["path"], infos["_path"] = path, ended.copy()
        return infos

    @property
    def scenarios(self) -> list[Scenario | None]:
        """The scenario of each robot's episode."""
        return list(self._scenarios)

    def paths(self) -> list[np.ndarray]:
        """Each robot's positions so far in its episode, arrays of shape ``(n, 2)`` (metres)."""
        return [self._pbuf[i, : self._plen[i]].copy() for i in range(self.num_envs)]
