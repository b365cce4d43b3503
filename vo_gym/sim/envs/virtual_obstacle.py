"""``vo_gym/VirtualObstacle-v0``: a disc robot in a pymunk world, steered by the APF + virtual obstacle
controller of docs/model.md; the agent chooses the robot size factor lam at every step."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded as _GymResetNeeded

from vo_gym.core.clearance import ScenarioClearance
from vo_gym.core.config import real_array
from vo_gym.core.diffdrive import THETA, V, W, X, Y, make_state, track
from vo_gym.core.diffdrive import step as drive_step
from vo_gym.core.fitness import FitnessTracker
from vo_gym.core.forces import virtual_obstacle_distance, virtual_obstacle_position
from vo_gym.core.scenarios import Scenario
from vo_gym.sim.dwa_fast import dwa_fast
from vo_gym.sim.envs.config import VirtualObstacleConfig, check_start, make_config, scenario_choices
from vo_gym.sim.guide import PathAtlas, lookahead_batch, path_for
from vo_gym.sim.index import IndexAtlas
from vo_gym.sim.sensing import Lidar, LidarReading, exact_directions, exact_geometry, sense_indexed
from vo_gym.sim.world import Controller, World

__all__ = ["VirtualObstacleEnv", "VirtualObstacleConfig", "ResetNeeded", "scenario_choices", "check_start"]

_TWO_PI = 2.0 * math.pi
_SLOT0 = np.zeros(1, dtype=np.int64)  # the one row of a single env's atlases


def _digest_of(sc: Scenario) -> str:
    from vo_gym.sim.index import index_for

    return index_for(sc).digest


class ResetNeeded(_GymResetNeeded, RuntimeError):
    """``step`` was called when there is no episode to continue: call ``reset()`` first.

    A subclass of gymnasium's :class:`gymnasium.error.ResetNeeded` and of ``RuntimeError``.
    """


class VirtualObstacleEnv(gym.Env[np.ndarray, np.ndarray]):
    """
    ## Description

    A disc robot (diameter ``diameter``) moves from a start to a goal among circular obstacles in a
    pymunk world. At every control step the controller of docs/model.md (the paper's artificial potential
    field with a virtual obstacle) turns the sensed obstacle distances into a direction, and the robot
    moves ``step`` metres along it. The agent's only lever is the virtual obstacle's robot size factor
    λ: small λ pushes the robot hard towards the goal (close to, or into, the obstacles), large λ
    lets it detour. With ``lam=x`` the factor is fixed and the env is the paper's planner in a
    physical world: with ``sensing="exact"`` and no contact its path equals
    :func:`vo_gym.core.planner.rollout`'s, point for point.

    Sensing is a laser scanner by default (``sensing="lidar"``: ``lidar_beams`` beams from the robot
    centre, see :mod:`vo_gym.sim.sensing`, including how point obstacles are seen) or the true geometry
    (``sensing="exact"``). The arena walls (random scenarios have them) stop the beams but are not
    obstacles of the field.

    ## Action Space

    ``Box(0.0, 1.0, (1,), float32)``: λ for this step. Values outside [0, 1] are clipped to it; a
    NaN or infinite action raises ``ValueError``. For agents that want actions in [-1, 1] (for
    example stable-baselines3), wrap the env in :class:`vo_gym.sim.wrappers.RescaleLambda`.

    With ``lam=x`` (a number >= 0) λ is fixed to ``x``: the action space is unchanged (so the same
    wrappers and agents work) but the action is ignored entirely, and may even be ``None``.

    On the step where the goal is within ``step`` of the robot, the robot moves onto the goal (the
    planner's last point) whatever the action.

    ## Observation Space

    ``Box(low, high, (N + 4,), float32)`` with ``N = lidar_beams``:

    | Num      | Observation                                                 | Min | Max                 |
    |----------|-------------------------------------------------------------|-----|---------------------|
    | 0 .. N-1 | beam k's range (world angle 2πk/N) / `lidar_range`; 1: none | 0   | 1                   |
    | N        | distance to the goal, m (clipped to `max_goal_distance`)    | 0   | `max_goal_distance` |
    | N + 1    | bearing of the goal from the heading, rad                   | -π  | π                   |
    | N + 2    | heading: direction of the last move (world frame), rad      | -π  | π                   |
    | N + 3    | λ of the last step (0 after reset unless `lam` is fixed)    | 0   | max(1, `lam`)       |

    After a reset the heading points at the goal. The beams are fixed to the robot, which never
    rotates, so they keep their world angles. With ``sensing="exact"``, ``lidar_beams=0`` is allowed
    and leaves the four last entries only.

    With ``robot_model="diff-drive"`` the observation has ``N + 6`` entries: ``N + 2`` is the robot's
    heading θ (the way it faces, not the last move's direction; the beams keep their world angles), and two
    more follow:

    | Num   | Observation                                  | Min                    | Max                   |
    |-------|----------------------------------------------|------------------------|-----------------------|
    | N + 4 | linear velocity v after the last period, m/s | `drive.min_speed`      | `drive.max_speed`     |
    | N + 5 | angular velocity ω after the period, rad/s   | -`drive.max_turn_rate` | `drive.max_turn_rate` |

    One step is then one control period (``drive.period``): the controller (``controller="apf"``: the
    APF's direction through the tracking law; ``"dwa"``: the Dynamic Window Approach, which ignores the
    action) gives ``(v, ω)``, the core's :func:`vo_gym.core.diffdrive.step` integrates the pose and pymunk
    moves the disc there with contacts as for the holonomic robot; ``info["state"]`` holds
    ``(x, y, θ, v, ω)``. docs/env.md, "The differential-drive robot", gives the options.

    ## Rewards

    Per step: ``progress_weight * (d_before - d_after) / step`` (the progress towards the goal, in
    steps: about +1 for a step straight at it), plus ``reach_bonus`` on the step that reaches the
    goal, minus ``collision_penalty`` on a step with a contact. The terms are in ``info["reward_terms"]``.
    :class:`vo_gym.sim.wrappers.FitnessReward` replaces this reward by minus the increment of the paper's
    fitness.

    ## Starting State

    The robot at the scenario's start, at rest, heading for the goal. ``scenario="random"`` draws a
    new scenario at each reset from the env's random generator (``n_obstacles`` circles of radius
    0.1 to 0.4 m in a 6 m square arena with walls; start and goal free and at least 3 m apart);
    ``"moving"`` does the same with half of the obstacles moving (bouncing off the walls). Start and goal
    keep at least ``max(0.25, R_r)`` metres from the walls (``scenario_options["wall_clearance"]``), so
    that every robot fits. Both are
    reproducible from ``reset(seed=...)``. ``reset(options={"scenario": s})`` uses ``s`` (a name, a
    ``.toml``/``.json`` file or a :class:`vo_gym.core.scenarios.Scenario`) for that episode only.

    ## Episode End

    Terminated when the robot reaches the goal (``info["reached"]``), touches an obstacle or a wall
    (``info["collided"]``; unless ``terminate_on_collision=False``, in which case the contact is
    resolved, see :meth:`vo_gym.sim.world.World.move_to`, and the episode goes on), or the force is
    exactly zero (``info["stuck"]``, a local minimum of the field: the robot cannot move). Truncated when the
    steps (every move but the final one onto the goal) reach the planner's budget (``PlannerConfig.budget``:
    ten times the start-goal distance over ``step`` by default; ``max_steps`` sets it) without the goal in
    reach. A time limit on the calls of ``step`` is gymnasium's: ``gym.make(..., max_episode_steps=n)`` wraps
    the env in ``TimeLimit``, which ends the episode without ``info["path"]`` (the path is
    ``env.unwrapped.path``).

    A ``step`` after the episode ended, before the first reset or after a reset that raised raises
    :class:`ResetNeeded`.

    ## Info

    At every step (and after reset): ``reached``, ``collided`` (this step), ``stuck``, ``contacts``
    (pymunk contact events so far), ``safe`` (equation 3.5 at the new position, metres: the distance
    to the nearest obstacle surface minus the radius and the margin; ``inf`` without obstacles),
    ``min_safe``, the fitness terms of the path so far ``alphapath``, ``d`` and
    ``partial_fitness = w1 alphapath + w2 d`` (finite), ``fitness`` (the paper's F: ``+inf`` until the
    goal is reached, as in the paper), ``lam``, ``steps`` (constant steps so far), ``distance_to_goal``,
    ``time`` (seconds) and ``reward_terms`` (a dict of the reward's terms, which sum to the reward).
    On the last step of an episode the env ends itself, also ``path``: the robot's positions from the
    start, a tuple of ``(x, y)`` pairs (``np.asarray`` makes it ``(n, 2)``; a tuple and not an array
    so that Gymnasium's vector envs can stack the infos of episodes of different lengths). The path
    so far is always ``env.unwrapped.path``. Every entry has the same type at every step (bools,
    ints, floats, the dict of floats), as Gymnasium's and SB3's vector envs need.

    For moving obstacles ``safe`` uses the obstacles' positions at the time of each point.

    ## Arguments

    ```python
    gym.make("vo_gym/VirtualObstacle-v0", scenario="paper-a3", lam=0.48, sensing="exact")
    ```

    - ``scenario``: ``"paper-a1"``, ``"paper-a2"``, ``"paper-a3"`` (default), ``"random"``, ``"moving"``,
      a scenario file or a :class:`~vo_gym.core.scenarios.Scenario`.
    - ``diameter``, ``step``, ``margin``: the robot (metres; :class:`~vo_gym.core.config.RobotConfig`;
      default the paper's first robot, :data:`vo_gym.core.paper.DEFAULT_ROBOT`).
    - ``sensing``: ``"lidar"`` (default) or ``"exact"``; ``lidar_beams`` (90), ``lidar_range``
      (metres; default ``2 rho0`` = 4 m, beyond which no obstacle can change the virtual obstacle).
    - ``lam``: None (the action is λ) or a fixed λ >= 0.
    - ``render_mode``: None, ``"human"`` or ``"rgb_array"``; ``render_size`` (pixels, 600).
    - ``max_steps`` (the planner budget of constant steps).
    - ``n_obstacles`` (10) and ``scenario_options`` (keyword arguments of
      :func:`vo_gym.core.generators.random_scenario`) for generated scenarios.
    - ``field``, ``fitness``, ``planner``: :class:`~vo_gym.core.config.FieldConfig` (default: the
      scenario's), :class:`~vo_gym.core.config.FitnessConfig`, :class:`~vo_gym.core.config.PlannerConfig`,
      or dicts of fields.
    - ``dt`` (seconds per control step, 0.1), ``substeps`` (physics steps per control step, 2),
      ``loops``/``loop_speed`` (waypoint loops of moving obstacles, :class:`vo_gym.sim.world.ObstacleMotion`).
    - ``progress_weight`` (1), ``reach_bonus`` (10), ``collision_penalty`` (10), ``terminate_on_collision``.
    - ``max_goal_distance``: the observation's bound on the goal distance, metres (10).
    - ``kernel``: ``"fast"`` (default) or ``"core"``, see :class:`vo_gym.sim.world.Controller`.
    - ``virtual_obstacle``: ``False`` gives the classic APF, without a virtual obstacle (the core
      planner's ``lam=None``); λ then plays no part and the action is ignored (``info["lam"]`` is 1).

    The arguments are the fields of :class:`~vo_gym.sim.envs.config.VirtualObstacleConfig`; the env is
    made from ``default_config()`` updated by a ``config`` (a ``VirtualObstacleConfig`` or a dict of
    its fields) and then by the keyword arguments: ``gym.make(id, lam=0.48)``, ``gym.make(id,
    config={"lam": 0.48})`` and ``VirtualObstacleEnv(config=VirtualObstacleConfig(lam=0.48))`` are
    the same env (``env.config``). Every argument is checked once, by the configuration (``loops``
    against each episode's scenario, at reset); a bad one raises ``ValueError`` naming it. Work is
    bounded by the configuration's caps (``VirtualObstacleConfig.MAX_BUDGET``, ``MAX_SUBSTEPS``,
    ``MAX_LIDAR_BEAMS``, ``MAX_RENDER_SIZE``) and the generator's (``n_obstacles`` <=
    ``vo_gym.core.generators.MAX_OBSTACLES``; docs/limits.md): a request beyond one raises
    ``ValueError`` before anything is allocated.

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scenario: str | Scenario | None = None,
        *,
        config: VirtualObstacleConfig | Mapping[str, Any] | None = None,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        # -- configuration
        if scenario is not None:
            kwargs["scenario"] = scenario
        self.config = cfg = make_config(
            VirtualObstacleConfig, self.default_config(), config, kwargs, type(self).__name__
        )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / cfg.dt))}
        self.robot = cfg.robot
        self._offset_safe = cfg.robot.radius + cfg.robot.margin  # safe = rho - this
        self._n_beams = cfg.lidar_beams
        self._obs_size = cfg.lidar_beams + (6 if cfg.diff_drive else 4)

        # -- spaces
        self.action_space = cfg.action_space()
        self.observation_space = cfg.observation_space()

        # -- the sensor and the renderer
        self.lidar = Lidar(cfg.lidar_beams, cfg.lidar_max_range) if cfg.lidar_beams else None
        self._renderer = None

        # -- the episode (each set anew by reset)
        self.scenario: Scenario | None = None
        self.world: World | None = None
        self.field_config = None  # the episode's field: the configuration's, else the scenario's
        self.controller: Controller | None = None
        self.fitness_tracker: FitnessTracker | None = None
        self.budget = 0  # the planner's step budget
        self.steps = 0  # the planner's count: every move but the final one onto the goal
        self.reached = False
        self.stuck = False
        self.last_lam = 0.0
        self.heading = 0.0  # the direction of the last move, radians
        self._path: list[tuple[float, float]] = []
        self._gx = self._gy = 0.0  # the goal
        self._rho_g = 0.0  # the distance to the goal
        # what is sensed at the robot's position (_sense)
        self._reading: LidarReading | None = None
        self._rho: list[float] = []  # the true distance to each obstacle's surface
        # the controller's rows: the sensed distances and unit vectors (rho, ux, uy), one entry per obstacle
        self._rows: tuple[list[float], list[float], list[float]] = ([], [], [])
        self._safe = math.inf
        self._rho_min = math.inf  # the smallest true distance (what the world's contact check needs)
        self._obs: np.ndarray | None = None  # the next observation, its beams written by _sense
        # a scenario with many circles or groups is sensed through its index (vo_gym.sim.index): the atlas of
        # that one index, the kernel's per-call arrays, the field's rho0
        self._atlas: IndexAtlas | None = None
        self._krows: tuple[np.ndarray, np.ndarray, np.ndarray] = (np.zeros((1, 0)),) * 3  # rho, ux, uy
        # the global path (guide="global-path"): the path, its atlas, the progress along it, the point aimed
        # at
        self.global_path = None
        self._paths: PathAtlas | None = None
        self._progress = np.zeros(1)
        self._aim = np.zeros(2)
        self._lx = self._ly = 0.0
        # the differential-drive robot (robot_model="diff-drive"): its state x, y, theta, v, w, and what DWA
        # reads of the obstacles
        self.state: np.ndarray | None = None
        self._clearance: ScenarioClearance | None = None
        self._clear_rows: tuple | None = None
        self._done = True
        self._why_done = "reset() was never called"

    @classmethod
    def default_config(cls) -> VirtualObstacleConfig:
        """The whole configuration an env starts from (the defaults of every argument); a subclass may
        return another (``dataclasses.replace(super().default_config(), ...)``)."""
        return VirtualObstacleConfig()

    # -- gymnasium API -----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        # until this reset succeeds there is no episode to step (not even the previous one)
        self._done = True
        self._why_done = "the last reset() raised an error"
        super().reset(seed=seed)
        cfg = self.config
        spec = cfg.reset_scenario(options)
        sc = cfg.draw_scenario(self.np_random, spec)
        robot = self.robot
        check_start(sc, robot.radius)
        cfg.check_guide(sc, plan=False)
        path = path_for(sc, robot) if cfg.guide == "global-path" else None
        self.scenario = sc
        self.world = self._world_for(sc)
        fc = cfg.field or sc.field_config
        self.field_config = fc
        self.controller = Controller(
            fc, cfg.planner.rho_floor, cfg.kernel, virtual_obstacle=cfg.virtual_obstacle
        )
        self.fitness_tracker = FitnessTracker(robot, cfg.fitness)
        self.budget = cfg.budget(sc)
        if self.lidar is not None:
            self.lidar.set_walls(sc.bounds)
        if self.world.index is not None:
            self._atlas = IndexAtlas()
            self._atlas.slot(self.world.index)
            self._bounds = np.array(
                [sc.bounds or (-math.inf, -math.inf, math.inf, math.inf)], dtype=np.float64
            )
            self._rho0 = np.array([fc.rho0])
            n_groups = self.world.index.n_groups
            self._group_range = np.empty(n_groups)
            self._group_beam = np.empty(n_groups, dtype=np.intp)
            self._scan = np.empty((1, self._n_beams))
        else:
            self._atlas = None
        self.global_path = path
        if path is not None:
            self._paths = PathAtlas()
            self._paths.slot(path)
            self._progress = np.zeros(1)
        self._gx = float(sc.goal[0])
        self._gy = float(sc.goal[1])
        self.steps = 0
        self.reached = False
        self.stuck = False
        self.last_lam = 0.0 if cfg.fixed_lam is None else cfg.fixed_lam
        px, py = self.world.position
        self._path = [(px, py)]
        self._sense(px, py)
        self._aim_at(px, py)
        self.fitness_tracker.add((px, py), self._safe)
        dgx, dgy = self._gx - px, self._gy - py
        self.heading = math.atan2(dgy, dgx)
        self._rho_g = math.sqrt(dgx * dgx + dgy * dgy)
        if cfg.diff_drive:  # at rest, facing the goal (numpy's arctan2, as the native vector env's)
            self.state = make_state(px, py, np.arctan2(dgy, dgx))
            self.heading = float(self.state[THETA])
            if cfg.controller == "dwa":
                self._dwa_reset(sc)
        self._done = False
        obs = self._observation()
        info = self._info(False, {"progress": 0.0, "reach": 0.0, "collision": 0.0})
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action):
        if self._done:
            raise ResetNeeded(f"{self._why_done}: call reset() first")
        lam = self.config.fixed_lam
        if lam is None:
            lam = self._action_lam(action)
        rho_g_before = self._rho_g
        contact = self._simulate_drive(lam) if self.config.diff_drive else self._simulate(lam)
        rewards = self._rewards(rho_g_before, contact)
        terminated = self._is_terminated(contact)
        truncated = not terminated and self._is_truncated()
        self._end(terminated, truncated)
        obs, info = self._observation(), self._info(contact, rewards)
        if self._done:
            info["path"] = tuple(self._path)
        if self.render_mode == "human":
            self.render()
        return obs, float(sum(rewards.values())), terminated, truncated, info

    # -- the pieces of a step ----------------------------------------------------------------------
    def _field_direction(
        self, px: float, py: float, dgx: float, dgy: float, rho_g: float, lam: float
    ) -> tuple[float, float, bool]:
        """The controller's unit direction at ``(px, py)``, ``(dgx, dgy)`` and ``rho_g`` the goal's offset and
        distance, attracted to the point ahead on the global path if there is one (and not on it). On an
        exact zero of the force (``stuck``) the robot cannot move: ``stuck`` is set and ``reached`` cleared
        (the planner ends the path there)."""
        if self.global_path is not None:
            ax, ay = self._lx - px, self._ly - py
            rho_a = math.sqrt(ax * ax + ay * ay)
            if rho_a > 0.0:
                dgx, dgy, rho_g = ax, ay, rho_a
        dx, dy, stuck = self.controller.direction(dgx, dgy, rho_g, self._rows, lam)
        if stuck:
            self.stuck = True
            self.reached = False
        return dx, dy, stuck

    def _simulate(self, lam: float) -> bool:
        """One control step at ``lam``: the controller's direction, the world's move, the sensing.

        On the step where the goal is within ``step``, the target is the goal itself. Returns
        whether the robot touched an obstacle or a wall; sets ``stuck`` on an exact zero of the force
        (then the robot does not move).
        """
        world = self.world
        px, py = world.px, world.py
        dgx, dgy = self._gx - px, self._gy - py
        rho_g = math.sqrt(dgx * dgx + dgy * dgy)
        step_len = self.robot.step
        final = rho_g <= step_len
        self.last_lam = lam
        if final:
            tx, ty = self._gx, self._gy
        else:
            dx, dy, stuck = self._field_direction(px, py, dgx, dgy, rho_g, lam)
            if stuck:
                return False
            tx, ty = px + step_len * dx, py + step_len * dy
        contact = world.move_to(tx, ty, self._rho, self._rho_min)
        nx, ny = world.px, world.py
        if not final or contact:  # the planner's count: every move but the one onto the goal
            self.steps += 1
        self._path.append((nx, ny))
        self._sense(nx, ny)
        if self.global_path is not None:
            self._aim_at(nx, ny)
        self.fitness_tracker.add((nx, ny), self._safe)
        mx, my = nx - px, ny - py
        if mx != 0.0 or my != 0.0:
            self.heading = math.atan2(my, mx)
        self.reached = final and not contact
        ngx, ngy = self._gx - nx, self._gy - ny
        self._rho_g = math.sqrt(ngx * ngx + ngy * ngy)
        return contact

    def _simulate_drive(self, lam: float) -> bool:
        """One control period of the differential-drive robot (``robot_model="diff-drive"``): the
        controller's command (the APF's direction through the tracking law, or DWA's), the state after one
        period (:func:`vo_gym.core.diffdrive.step`: the dynamic window, the exact arc), the disc moved there
        in pymunk along the chord with contacts as the holonomic robot's, the sensing. Returns whether the
        robot touched an obstacle or a wall; sets ``stuck`` on an exact zero of the APF's field (the robot
        does not move)."""
        cfg = self.config
        world = self.world
        s = self.state
        px, py = world.px, world.py
        self.last_lam = lam
        dgx, dgy = self._gx - px, self._gy - py
        rho_g = math.sqrt(dgx * dgx + dgy * dgy)
        if cfg.controller == "apf":
            dx, dy, stuck = self._field_direction(px, py, dgx, dgy, rho_g, lam)
            if stuck:
                return False
            v_cmd, w_cmd = track(s, np.array((dx, dy)), cfg.drive, cfg.tracking_config, goal_distance=rho_g)
        else:
            v_cmd, w_cmd = self._dwa_command(px, py)
        new = drive_step(s, v_cmd, w_cmd, cfg.drive)
        contact = world.move_to(float(new[X]), float(new[Y]), self._rho, self._rho_min)
        nx, ny = world.px, world.py
        if contact:  # pymunk's position; the heading and velocities as commanded
            new[X], new[Y] = nx, ny
        self.state = new
        self.steps += 1
        self._path.append((nx, ny))
        self._sense(nx, ny)
        if self.global_path is not None:
            self._aim_at(nx, ny)
        if nx != px or ny != py:
            self.fitness_tracker.add((nx, ny), self._safe)
        else:  # no new point of the path (a turn on the spot, a stop)
            self.fitness_tracker.stay(self._safe)
        self.heading = float(new[THETA])
        ngx, ngy = self._gx - nx, self._gy - ny
        self._rho_g = math.sqrt(ngx * ngx + ngy * ngy)
        self.reached = not contact and self._rho_g <= cfg.reach_radius
        return contact

    def _dwa_reset(self, sc: Scenario) -> None:
        """What DWA reads of the episode's obstacles (:class:`vo_gym.core.clearance.ScenarioClearance`): a
        distance field of static many-circle obstacles, else the exact distances to the circles (at their
        current positions: :meth:`_dwa_command` updates them), and the walls."""
        self._clearance = ScenarioClearance()
        self._clear_rows = self._clearance.rows_for([sc])

    def _dwa_command(self, px: float, py: float) -> tuple[float, float]:
        """DWA's ``(v, w)`` now (:func:`vo_gym.core.dwa.dwa_command`'s decision, compiled:
        :func:`vo_gym.sim.dwa_fast.dwa_fast`, a batch of one): along the global path with the point
        ``local_goal_distance`` ahead as its local goal, or straight to the goal."""
        cfg = self.config
        cl = self._clearance
        slot, field, circles, bounds = self._clear_rows
        if not field[0] and self.world.cx:  # the circles where they are now
            circles = np.array((self.world.cx, self.world.cy, self.world.radii.tolist()))[:, None, :]
        cl.set((slot, field, circles, bounds))
        goal = np.array((self._gx, self._gy))
        path = local = None
        if self.global_path is not None:
            path = [self.global_path.points]
            ax, ay = self._lx - px, self._ly - py
            if ax == 0.0 and ay == 0.0:  # on the lookahead point: the goal instead
                ax, ay = self._gx - px, self._gy - py
            local = np.array(((px + ax, py + ay),))
        v, w, _ = dwa_fast(self.state[None], cfg.dwa_config, goal, path, cl, local_goal=local)
        return v[0], w[0]

    def _rewards(self, rho_g_before: float, contact: bool) -> dict[str, float]:
        """The reward's terms (they sum to the reward): progress towards the goal in steps, the bonus
        for reaching it, the penalty for a contact."""
        # (floats: the weights are checked floats, the distances Python floats)
        cfg = self.config
        return {
            "progress": cfg.progress_weight * (rho_g_before - self._rho_g) / self.robot.step,
            "reach": cfg.reach_bonus if self.reached else 0.0,
            "collision": -cfg.collision_penalty if contact else 0.0,
        }

    def _is_terminated(self, contact: bool) -> bool:
        """The goal reached, a local minimum of the field, or a contact (if contacts end episodes)."""
        return bool(self.reached or self.stuck or (contact and self.config.terminate_on_collision))

    def _is_truncated(self) -> bool:
        """Out of budget (unless the goal is in reach for the final move: one attempt; the differential-drive
        robot has no final move)."""
        if self.config.diff_drive:
            return self.steps >= self.budget
        return self.steps >= self.budget and (self._rho_g > self.robot.step or self.steps > self.budget)

    def _end(self, terminated: bool, truncated: bool) -> None:
        if terminated or truncated:
            self._done = True
            self._why_done = "the episode has ended"

    # -- internals ---------------------------------------------------------------------------------
    def _action_lam(self, action: Any) -> float:
        if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":  # the usual case
            v = float(action[0])
            if v == v and -math.inf < v < math.inf:
                return 0.0 if v < 0.0 else 1.0 if v > 1.0 else v
        expected = "an array of shape (1,) holding lam in [0, 1]"
        if action is None:
            raise ValueError(
                f"action must be {expected}, got None (only an env made with a fixed lam=... ignores the "
                "action)"
            )
        a = real_array("action", action, what=expected)  # a complex lam or a boolean is refused
        if a.shape not in ((), (1,)):
            raise ValueError(f"action must be {expected}, got shape {a.shape}")
        v = float(a.reshape(-1)[0])
        if not math.isfinite(v):
            raise ValueError(f"action (lam) must be finite, got {v!r}")
        return 0.0 if v < 0.0 else 1.0 if v > 1.0 else v

    def _sense(self, px: float, py: float) -> None:
        """Geometry and sensing at the robot's new position (with the lidar, one compiled call that also
        writes the next observation's beams)."""
        world = self.world
        lidar = self.lidar
        if self._atlas is not None:
            self._sense_indexed(px, py)
            return
        if lidar is not None:
            obs = self._obs = np.empty(self._obs_size, dtype=np.float32)
            self._reading, rho, srho, ux, uy = lidar.sense_robot(px, py, world.cxy, world.radii, obs)
            if self.config.sensing == "exact":
                ex, ey, dist = lidar.geometry[:3].tolist()
                ux, uy = exact_directions(ex, ey, dist)
                srho = rho
        else:
            ex, ey, dist, rho = exact_geometry(px, py, world.cxy[0], world.cxy[1], world.radii)
            ux, uy = exact_directions(ex, ey, dist)
            srho = rho
            self._reading = None
        self._rho = rho
        self._rows = (srho, ux, uy)
        self._rho_min = min(rho) if rho else math.inf
        self._safe = self._rho_min - self._offset_safe

    def _sense_indexed(self, px: float, py: float) -> None:
        """:meth:`_sense` through the scenario's index (:func:`vo_gym.sim.sensing.sense_indexed`, a batch of
        one): the scan, the smallest true distance, and one controller row per obstacle (group) within
        ``rho0`` plus the nearest, which give the controller the direction of every obstacle (the others push
        with zero)."""
        lidar = self.lidar
        exact = self.config.sensing == "exact"
        safe = np.empty(1)
        counts = np.empty(1, dtype=np.int64)
        rows = self._krows
        reading = lidar is not None and not exact
        scan = self._scan
        while True:
            need = sense_indexed(
                self._atlas, _SLOT0, _SLOT0, np.array([px]), np.array([py]), self._bounds, self._rho0, exact,
                lidar, scan, safe, *rows, counts,
                self._group_range if reading else None, self._group_beam if reading else None,
            )  # fmt: skip
            if need <= rows[0].shape[1]:
                break
            rows = self._krows = tuple(np.empty((1, 2 * need)) for _ in range(3))
        k = int(counts[0])
        self._rows = tuple(r[0, :k].tolist() for r in rows)
        self._rho = None
        self._rho_min = float(safe[0])
        self._safe = self._rho_min - self._offset_safe
        if lidar is not None:
            obs = self._obs = np.empty(self._obs_size, dtype=np.float32)
            np.divide(scan[0], lidar.max_range, out=obs[: self._n_beams], casting="unsafe")
            if reading:
                self._reading = LidarReading(
                    scan[0].copy(), self._group_range.copy(), self._group_beam.copy()
                )
            else:
                self._reading = LidarReading(scan[0].copy(), [], [])
        else:
            self._reading = None

    def _aim_at(self, px: float, py: float) -> None:
        """With a global path: the robot's progress along it, and the point it aims at from ``(px, py)``
        (:func:`vo_gym.sim.guide.lookahead_batch`, the core's ``lookahead``)."""
        if self.global_path is None:
            return
        cfg = self.config
        aim = self._aim
        lookahead_batch(
            self._paths, _SLOT0, np.array([px]), np.array([py]), self._progress, cfg.aim_distance,
            cfg.lookahead_search, aim[0:1], aim[1:2], self._progress,
        )  # fmt: skip
        self._lx, self._ly = float(aim[0]), float(aim[1])

    def _world_for(self, sc: Scenario) -> World:
        """The episode's world: the last one restarted when it holds the same static obstacles and bounds (a
        map's episodes: building thousands of pymunk circles costs tens of milliseconds), else a new one."""
        cfg = self.config
        old = self.world
        if (
            old is not None
            and old.index is not None
            and old.is_static
            and sc.is_static
            and cfg.loops is None
            and old.scenario.bounds == sc.bounds
            and (old.scenario is sc or (old.index.digest == _digest_of(sc)))
        ):
            old.restart(float(sc.start[0]), float(sc.start[1]), 0.0, sc)
            return old
        return World(
            sc, self.robot, dt=cfg.control_period, substeps=cfg.substeps, loops=cfg.loops,
            loop_speed=cfg.loop_speed,
        )  # fmt: skip

    def _observation(self) -> np.ndarray:
        n = self._n_beams
        obs = self._obs  # the beams are written by _sense, once per position (a new array each time)
        self._obs = None
        if obs is None:
            obs = np.empty(self._obs_size, dtype=np.float32)
            if n:
                np.divide(self._reading.ranges, self.lidar.max_range, out=obs[:n], casting="unsafe")
        px, py = self.world.px, self.world.py
        dgx, dgy = self._gx - px, self._gy - py
        rho_g = self._rho_g
        cap = self.config.max_goal_distance
        obs[n] = rho_g if rho_g < cap else cap
        h = self.heading
        obs[n + 1] = math.remainder(math.atan2(dgy, dgx) - h, _TWO_PI) if rho_g > 0 else 0.0
        obs[n + 2] = h
        obs[n + 3] = self.last_lam
        if self.state is not None:
            obs[n + 4] = self.state[V]
            obs[n + 5] = self.state[W]
        return obs

    def _info(self, contact: bool, terms: dict[str, float]) -> dict[str, Any]:
        ft = self.fitness_tracker
        alphapath = ft.alphapath
        d = ft.d
        cfg = self.config.fitness
        partial = cfg.w1 * alphapath + cfg.w2 * d
        world = self.world
        # one type per entry at every step (Gymnasium's vector envs stack infos into arrays typed by
        # the first value they see): every value below is already a bool, an int or a Python float
        # (the tests check it), so nothing is converted
        info = {
            "reached": self.reached,
            "collided": contact,
            "stuck": self.stuck,
            "contacts": world.contacts,
            "safe": self._safe,
            "min_safe": ft.min_safe,
            "alphapath": alphapath,
            "d": d,
            "partial_fitness": partial,
            "fitness": partial if self.reached else math.inf,
            "lam": self.last_lam,
            "steps": self.steps,
            "distance_to_goal": self._rho_g,
            "time": world.time,
            "reward_terms": terms,
        }
        if self.global_path is not None:
            info["lookahead"] = np.array((self._lx, self._ly))
        if self.state is not None and self.config.diff_drive:
            info["state"] = self.state.copy()
        return info

    @property
    def path(self) -> np.ndarray:
        """The robot's positions so far in this episode, shape ``(n, 2)`` (metres)."""
        return np.array(self._path, dtype=np.float64).reshape(-1, 2)

    @property
    def reading(self) -> LidarReading | None:
        """The last lidar scan (None without a lidar)."""
        return self._reading

    def virtual_obstacle(self) -> np.ndarray | None:
        """Where the virtual obstacle stands now (docs/model.md), from the sensed distances; None if at
        infinity."""
        if self.world is None or not self.config.virtual_obstacle or self.config.controller == "dwa":
            return None
        q = np.array(self.world.position)
        goal = np.array((self._lx, self._ly) if self.global_path is not None else (self._gx, self._gy))
        rho_g = float(np.hypot(*(goal - q)))
        if rho_g == 0 or not self._rows[0]:
            return None
        rho_vo = virtual_obstacle_distance(rho_g, min(self._rows[0]))
        if not np.isfinite(rho_vo):
            return None
        return virtual_obstacle_position(q, goal, rho_vo)

    # -- rendering ---------------------------------------------------------------------------------
    def render(self):
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                "You can specify the render_mode at initialization, "
                'e.g. gym.make("vo_gym/VirtualObstacle-v0", render_mode="rgb_array")'
            )
            return None
        if self.world is None:
            raise RuntimeError("call reset() before render()")
        from vo_gym.sim.rendering import Renderer, view_of

        if self._renderer is None:
            size = self.config.render_size
            self._renderer = Renderer(size, size, human=self.render_mode == "human")
        frame = view_of(self)
        if self.render_mode == "human":
            self._renderer.show(frame, self.metadata["render_fps"])
            return None
        return self._renderer.rgb_array(frame)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- pickling ----------------------------------------------------------------------------------
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state
