"""``vo_gym/VirtualObstacle-v0``: a disc robot in a pymunk world, steered by the APF + virtual obstacle
controller of docs/model.md; the agent chooses the robot size factor lam at every step."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded as _GymResetNeeded

from vo_gym.core.config import FieldConfig, FitnessConfig, PlannerConfig, RobotConfig, check_real
from vo_gym.core.fitness import FitnessTracker
from vo_gym.core.forces import virtual_obstacle_distance, virtual_obstacle_position
from vo_gym.core.generators import moving_scenario, random_scenario
from vo_gym.core.paper import DEFAULT_ROBOT
from vo_gym.core.scenarios import Scenario, get_scenario, scenario_names
from vo_gym.sim.sensing import Lidar, LidarReading, exact_directions, exact_geometry
from vo_gym.sim.world import Controller, World

__all__ = ["VirtualObstacleEnv", "ResetNeeded", "scenario_choices", "check_start"]

_GENERATED = ("random", "moving")


class ResetNeeded(_GymResetNeeded, RuntimeError):
    """``step`` was called when there is no episode to continue: call ``reset()`` first.

    A subclass of gymnasium's :class:`gymnasium.error.ResetNeeded` and of ``RuntimeError``.
    """


def scenario_choices() -> list[str]:
    """The scenario names the env accepts (besides a ``.toml``/``.json`` file or a Scenario)."""
    return [*scenario_names(), *_GENERATED]
_PI = math.pi
_TWO_PI = 2.0 * math.pi


def check_start(sc: Scenario, R: float) -> None:
    """Raise a ``ValueError`` unless a robot of radius ``R`` (metres) fits at ``sc``'s start: clear of every
    obstacle and inside the bounds."""
    rho_start = np.hypot(*(sc.start - sc.centers).T) - sc.radii if sc.n_obstacles else np.zeros(0)
    if sc.n_obstacles and rho_start.min() < R:
        i = int(np.argmin(rho_start))
        raise ValueError(
            f"scenario {sc.name!r}: the robot (radius {R} m) at the start {sc.start.tolist()} overlaps "
            f"obstacle {i} (center {sc.centers[i].tolist()}, radius {sc.radii[i]}): expected at least "
            f"{R} m of free space around the start"
        )
    if sc.bounds is not None:
        xmin, ymin, xmax, ymax = sc.bounds
        x, y = sc.start
        if not (xmin + R <= x <= xmax - R and ymin + R <= y <= ymax - R):
            raise ValueError(
                f"scenario {sc.name!r}: the robot (radius {R} m) at the start {sc.start.tolist()} does "
                f"not fit inside the bounds {sc.bounds}"
            )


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

    | Num       | Observation                                                   | Min   | Max                  |
    |-----------|---------------------------------------------------------------|-------|----------------------|
    | 0 .. N-1  | range of beam k (at the world angle 2πk/N) / `lidar_range`; 1 = no return | 0 | 1        |
    | N         | distance to the goal, metres (clipped to `max_goal_distance`) | 0     | `max_goal_distance`  |
    | N + 1     | bearing of the goal from the heading, radians                 | -π    | π                    |
    | N + 2     | heading: direction of the last move in the world frame, rad   | -π    | π                    |
    | N + 3     | λ applied at the last step (0 after reset unless `lam` is fixed) | 0  | max(1, `lam`)        |

    After a reset the heading points at the goal. The beams are fixed to the robot, which never
    rotates, so they keep their world angles. With ``sensing="exact"``, ``lidar_beams=0`` is allowed
    and leaves the four last entries only.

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
    resolved, see :meth:`vo_gym.sim.world.World.move_to`, and the episode goes on), or the force is exactly zero (``info["stuck"]``, a local
    minimum of the field: the robot cannot move). Truncated when the steps (every move but the final
    one onto the goal) reach the planner's budget (``PlannerConfig.budget``: ten times the start-goal
    distance over ``step`` by default; ``max_steps`` sets it) without the goal in reach, or after ``max_episode_steps``
    calls of ``step`` if that is given (``gym.make(..., max_episode_steps=n)`` adds gymnasium's
    ``TimeLimit`` instead, which ends the episode without ``info["path"]``).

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
    - ``max_episode_steps``, ``max_steps`` (the planner budget of constant steps).
    - ``n_obstacles`` (10) and ``scenario_options`` (keyword arguments of
      :func:`vo_gym.core.generators.random_scenario`) for generated scenarios.
    - ``field``, ``fitness``, ``planner``: :class:`~vo_gym.core.config.FieldConfig` (default: the scenario's),
      :class:`~vo_gym.core.config.FitnessConfig`, :class:`~vo_gym.core.config.PlannerConfig`, or dicts of fields.
    - ``dt`` (seconds per control step, 0.1), ``substeps`` (physics steps per control step, 2),
      ``loops``/``loop_speed`` (waypoint loops of moving obstacles, :class:`vo_gym.sim.world.ObstacleMotion`).
    - ``progress_weight`` (1), ``reach_bonus`` (10), ``collision_penalty`` (10), ``terminate_on_collision``.
    - ``max_goal_distance``: the observation's bound on the goal distance, metres (10).
    - ``kernel``: ``"fast"`` (default) or ``"core"``, see :class:`vo_gym.sim.world.Controller`.
    - ``virtual_obstacle``: ``False`` gives the classic APF, without a virtual obstacle (the core
      planner's ``lam=None``); λ then plays no part and the action is ignored (``info["lam"]`` is 1).

    Every argument is checked (``loops`` against each episode's scenario, at reset); a bad one
    raises ``ValueError`` naming it. Work is bounded: ``substeps`` <= ``MAX_SUBSTEPS`` (1000),
    ``lidar_beams`` <= ``MAX_LIDAR_BEAMS`` (3600), ``n_obstacles`` <= ``MAX_OBSTACLES`` (1000),
    ``render_size`` <= ``MAX_RENDER_SIZE`` (4096 pixels), ``dt`` >= ``MIN_DT`` (1e-6 s), and the
    episode's step budget <= ``MAX_BUDGET`` (10^6 control steps; with the default budget of ten times
    the start-goal distance over the step, a step of at least 1e-5 of that distance). A request beyond
    a cap raises ``ValueError`` before anything is allocated; to go beyond, raise the class attribute
    (``VirtualObstacleEnv.MAX_BUDGET = ...``).

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    #: caps on the work one env may be asked for (see "Arguments"); raise them to go beyond
    MAX_BUDGET = 1_000_000
    MAX_SUBSTEPS = 1000
    MAX_LIDAR_BEAMS = 3600
    MAX_OBSTACLES = 1000
    MAX_RENDER_SIZE = 4096
    MIN_DT = 1e-6

    def __init__(
        self,
        scenario: str | Scenario = "paper-a3",
        *,
        diameter: float = DEFAULT_ROBOT.diameter,
        step: float = DEFAULT_ROBOT.step,
        margin: float = DEFAULT_ROBOT.margin,
        sensing: str = "lidar",
        lam: float | None = None,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        max_steps: int | None = None,
        n_obstacles: int = 10,
        scenario_options: Mapping[str, Any] | None = None,
        field: FieldConfig | Mapping[str, Any] | None = None,
        fitness: FitnessConfig | Mapping[str, Any] | None = None,
        planner: PlannerConfig | Mapping[str, Any] | None = None,
        lidar_beams: int = 90,
        lidar_range: float | None = None,
        dt: float = 0.1,
        substeps: int = 2,
        loops: Mapping[int, Any] | None = None,
        loop_speed: float = 0.2,
        progress_weight: float = 1.0,
        reach_bonus: float = 10.0,
        collision_penalty: float = 10.0,
        terminate_on_collision: bool = True,
        max_goal_distance: float = 10.0,
        kernel: str = "fast",
        render_size: int = 600,
        virtual_obstacle: bool = True,
    ) -> None:
        self.robot = RobotConfig(diameter=diameter, step=step, margin=margin)
        if sensing not in ("lidar", "exact"):
            raise ValueError(f"sensing must be 'lidar' or 'exact', got {sensing!r}")
        self.sensing = sensing
        self.lam = None if lam is None else check_real("lam", lam, nonnegative=True)
        if not isinstance(virtual_obstacle, (bool, np.bool_)):
            raise ValueError(f"virtual_obstacle must be True or False, got {virtual_obstacle!r}")
        self.use_virtual_obstacle = bool(virtual_obstacle)
        if not self.use_virtual_obstacle and self.lam is None:
            self.lam = 1.0  # the classic APF: no lam at all, the action is ignored
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.max_episode_steps = (
            None
            if max_episode_steps is None
            else int(check_real("max_episode_steps", max_episode_steps, positive=True, integer=True))
        )
        self.field = _config(FieldConfig, field, "field")
        self.fitness_config = _config(FitnessConfig, fitness, "fitness") or FitnessConfig()
        self.planner = _config(PlannerConfig, planner, "planner") or PlannerConfig()
        if max_steps is not None:
            self.planner = self.planner.replace(max_steps=max_steps)
        self.n_obstacles = int(check_real("n_obstacles", n_obstacles, nonnegative=True, integer=True))
        self._cap("n_obstacles", n_obstacles, self.MAX_OBSTACLES, "MAX_OBSTACLES")
        if scenario_options is not None and not isinstance(scenario_options, Mapping):
            raise ValueError(
                f"scenario_options must be a dict of random_scenario arguments, got {scenario_options!r}"
            )
        opts = dict(scenario_options or {})
        opts.setdefault("clearance", max(0.5, self.robot.radius + self.robot.step))
        # start and goal at least the robot's radius from the walls (0.25 m, the generator's default,
        # for robots up to 0.5 m across), so that every robot fits at the start
        opts.setdefault("wall_clearance", max(0.25, self.robot.radius))
        self.scenario_options = opts
        self.scenario_spec = self._check_scenario_spec(scenario, "scenario")
        lb = check_real("lidar_beams", lidar_beams, nonnegative=True, integer=True)
        self._cap("lidar_beams", lidar_beams, self.MAX_LIDAR_BEAMS, "MAX_LIDAR_BEAMS")
        if lb == 0 and sensing == "lidar":
            raise ValueError("lidar_beams must be >= 4 with sensing='lidar', got 0")
        rho0 = (self.field or FieldConfig()).rho0
        lr = 2.0 * rho0 if lidar_range is None else lidar_range
        self.lidar = Lidar(int(lb), lr) if lb else None
        if self.lidar is None:
            check_real("lidar_range", lr, positive=True)
        self.dt = check_real("dt", dt, positive=True)
        if self.dt < self.MIN_DT:
            raise ValueError(
                f"dt must be >= {self.MIN_DT} s (VirtualObstacleEnv.MIN_DT), got {dt!r}; lower "
                "VirtualObstacleEnv.MIN_DT to go below it"
            )
        self.substeps = int(check_real("substeps", substeps, positive=True, integer=True))
        self._cap("substeps", substeps, self.MAX_SUBSTEPS, "MAX_SUBSTEPS")
        if loops is not None and not isinstance(loops, Mapping):
            raise ValueError(f"loops must be a dict {{obstacle index: [[x, y], ...]}}, got {loops!r}")
        self.loops = dict(loops) if loops else None
        self.loop_speed = check_real("loop_speed", loop_speed, positive=True)
        self.progress_weight = check_real("progress_weight", progress_weight)
        self.reach_bonus = check_real("reach_bonus", reach_bonus)
        self.collision_penalty = check_real("collision_penalty", collision_penalty)
        if not isinstance(terminate_on_collision, (bool, np.bool_)):
            raise ValueError(f"terminate_on_collision must be True or False, got {terminate_on_collision!r}")
        self.terminate_on_collision = bool(terminate_on_collision)
        self.max_goal_distance = check_real("max_goal_distance", max_goal_distance, positive=True)
        if kernel not in Controller.KERNELS:
            raise ValueError(f"kernel must be one of {Controller.KERNELS}, got {kernel!r}")
        self.kernel = kernel
        self.render_size = int(check_real("render_size", render_size, positive=True, integer=True))
        if self.render_size < 64:
            raise ValueError(f"render_size must be >= 64 pixels, got {render_size!r}")
        self._cap("render_size", render_size, self.MAX_RENDER_SIZE, "MAX_RENDER_SIZE")
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / self.dt))}

        self.action_space = spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float32)
        n_beams = self.lidar.n_beams if self.lidar else 0
        self._n_beams = n_beams
        lam_high = 1.0 if self.lam is None else max(1.0, self.lam)
        low = np.concatenate((np.zeros(n_beams), [0.0, -_PI, -_PI, 0.0])).astype(np.float32)
        high = np.concatenate((np.ones(n_beams), [self.max_goal_distance, _PI, _PI, lam_high])).astype(
            np.float32
        )
        self.observation_space = spaces.Box(low, high, dtype=np.float32)

        self.world: World | None = None
        self.scenario: Scenario | None = None
        self._renderer = None
        self._done = True
        self._why_done = "reset() was never called"
        self._path: list[tuple[float, float]] = []
        self._obs: np.ndarray | None = None  # the next observation, its beams written by _sense
        if isinstance(self.scenario_spec, Scenario):
            self._check_budget(self.scenario_spec)
        else:  # a generated scenario: its start-goal distance is at most the arena's diagonal
            a = float(self.scenario_options.get("arena", 3.0))
            self._check_budget(None, distance=2.0 * math.sqrt(2.0) * a)

    # -- configuration helpers ---------------------------------------------------------------------
    @classmethod
    def default_config(cls) -> dict[str, Any]:
        """The keyword arguments and their defaults."""
        import inspect

        sig = inspect.signature(cls.__init__)
        return {k: p.default for k, p in sig.parameters.items() if k != "self"}

    def _cap(self, name: str, value: Any, cap: float, attr: str) -> None:
        """Refuse ``value`` above ``cap`` (the class attribute ``attr``), before anything is allocated."""
        if float(value) > cap:
            raise ValueError(
                f"{name} must be <= {cap:g} (VirtualObstacleEnv.{attr}), got {value!r}; to go beyond, "
                f"raise VirtualObstacleEnv.{attr}"
            )

    def _check_budget(self, sc: Scenario | None, distance: float | None = None) -> int:
        """The step budget of an episode on ``sc``; refused above ``MAX_BUDGET``."""
        dist = sc.distance if sc is not None else distance
        step = self.robot.step
        budget = self.planner.budget(dist, step)
        if budget > self.MAX_BUDGET:
            where = f"scenario {sc.name!r}" if sc is not None else f"{self.scenario_spec!r} scenarios"
            need = self.planner.budget_factor * dist / self.MAX_BUDGET
            span = (
                f"a start-goal distance of {dist:.4g} m"
                if sc is not None
                else f"start-goal distances up to {dist:.4g} m (the arena's diagonal)"
            )
            how = (
                f"max_steps must be <= {self.MAX_BUDGET:,}"
                if self.planner.max_steps is not None
                else f"the step must be >= {need:.3g} m for {span}"
            )
            raise ValueError(
                f"step={step!r} m with max_steps={self.planner.max_steps!r} gives a budget of {budget:.3g} "
                f"control steps on {where}, above the cap of {self.MAX_BUDGET:,} "
                f"(VirtualObstacleEnv.MAX_BUDGET): {how}; to go beyond, raise VirtualObstacleEnv.MAX_BUDGET"
            )
        return budget

    def _check_scenario_spec(self, spec: Any, where: str) -> str | Scenario:
        if isinstance(spec, str) and spec in _GENERATED:
            gen = random_scenario if spec == "random" else moving_scenario
            try:
                gen(np.random.default_rng(0), self.n_obstacles, **self.scenario_options)
            except TypeError as exc:
                raise ValueError(f"scenario_options: {exc}") from None
            except ValueError as exc:
                raise ValueError(f"scenario_options / n_obstacles: {exc}") from None
            return spec
        if isinstance(spec, Scenario):
            return spec
        if isinstance(spec, (str, Path)) and Path(spec).suffix.lower() in (".toml", ".json"):
            try:
                return get_scenario(spec)
            except ValueError as exc:
                raise ValueError(f"{where}: {exc}") from None
        if isinstance(spec, str) and spec in scenario_names():
            return get_scenario(spec)
        raise ValueError(
            f"{where} must be one of {scenario_choices()}, a .toml/.json scenario file or a Scenario, "
            f"got {spec!r}"
        )

    def _make_scenario(self, spec: str | Scenario) -> Scenario:
        if isinstance(spec, Scenario):
            return spec
        gen = random_scenario if spec == "random" else moving_scenario
        return gen(self.np_random, self.n_obstacles, **self.scenario_options)

    def _reset_spec(self, options: Mapping[str, Any] | None) -> str | Scenario:
        """The scenario (or its name) a reset with ``options`` plays: ``options["scenario"]``, checked, else
        the env's own."""
        spec = self.scenario_spec
        if options:
            if not isinstance(options, Mapping):
                raise ValueError(f"options must be a dict, got {options!r}")
            unknown = sorted(set(options) - {"scenario"})
            if unknown:
                raise ValueError(f"reset options: unknown key(s) {unknown}; expected 'scenario'")
            if "scenario" in options:
                spec = self._check_scenario_spec(options["scenario"], "options['scenario']")
        return spec

    # -- gymnasium API -----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        # until this reset succeeds there is no episode to step (not even the previous one)
        self._done = True
        self._why_done = "the last reset() raised an error"
        super().reset(seed=seed)
        sc = self._make_scenario(self._reset_spec(options))
        robot = self.robot
        R = robot.radius
        check_start(sc, R)
        self.scenario = sc
        self.world = World(
            sc, robot, dt=self.dt, substeps=self.substeps, loops=self.loops, loop_speed=self.loop_speed
        )
        fc = self.field or sc.field_config
        self.field_config = fc
        self.controller = Controller(fc, self.planner.rho_floor, self.kernel, virtual_obstacle=self.use_virtual_obstacle)
        self.fitness_tracker = FitnessTracker(robot, self.fitness_config)
        self.budget = self._check_budget(sc)
        if self.lidar is not None:
            self.lidar.set_walls(sc.bounds)
        self._radii = sc.radii.tolist()
        self._walled = sc.bounds is not None
        self._gx = float(sc.goal[0])
        self._gy = float(sc.goal[1])
        self._offset_safe = R + robot.margin
        self.steps = 0
        self.env_steps = 0
        self.reached = False
        self.stuck = False
        self.last_lam = 0.0 if self.lam is None else self.lam
        px, py = self.world.position
        self._path = [(px, py)]
        self._sense(px, py)
        self.fitness_tracker.add((px, py), self._safe)
        dgx, dgy = self._gx - px, self._gy - py
        self.heading = math.atan2(dgy, dgx)
        self._rho_g = math.sqrt(dgx * dgx + dgy * dgy)
        self._done = False
        obs = self._observation()
        info = self._info(False, {"progress": 0.0, "reach": 0.0, "collision": 0.0})
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action):
        if self._done:
            raise ResetNeeded(f"{self._why_done}: call reset() first")
        lam = self.lam if self.lam is not None else self._action_lam(action)
        rho_g_before = self._rho_g
        contact = self._simulate(lam)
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
        self.env_steps += 1
        if final:
            tx, ty = self._gx, self._gy
        else:
            dx, dy, stuck = self.controller.direction(dgx, dgy, rho_g, self._c_rho, self._c_ux, self._c_uy, lam)
            if stuck:  # an exact zero of the force: the robot cannot move (the planner ends the path here)
                self.stuck = True
                self.reached = False
                return False
            tx, ty = px + step_len * dx, py + step_len * dy
        contact = world.move_to(tx, ty, self._rho)
        nx, ny = world.px, world.py
        if not final or contact:  # the planner's count: every move but the one onto the goal
            self.steps += 1
        self._path.append((nx, ny))
        self._sense(nx, ny)
        self.fitness_tracker.add((nx, ny), self._safe)
        mx, my = nx - px, ny - py
        if mx != 0.0 or my != 0.0:
            self.heading = math.atan2(my, mx)
        self.reached = final and not contact
        ngx, ngy = self._gx - nx, self._gy - ny
        self._rho_g = math.sqrt(ngx * ngx + ngy * ngy)
        return contact

    def _rewards(self, rho_g_before: float, contact: bool) -> dict[str, float]:
        """The reward's terms (they sum to the reward): progress towards the goal in steps, the bonus
        for reaching it, the penalty for a contact."""
        # (floats: the weights are checked floats, the distances Python floats)
        return {
            "progress": self.progress_weight * (rho_g_before - self._rho_g) / self.robot.step,
            "reach": self.reach_bonus if self.reached else 0.0,
            "collision": -self.collision_penalty if contact else 0.0,
        }

    def _is_terminated(self, contact: bool) -> bool:
        """The goal reached, a local minimum of the field, or a contact (if contacts end episodes)."""
        return bool(self.reached or self.stuck or (contact and self.terminate_on_collision))

    def _is_truncated(self) -> bool:
        """Out of budget (unless the goal is in reach for the final move: one attempt), or out of calls."""
        if self.steps >= self.budget and (self._rho_g > self.robot.step or self.steps > self.budget):
            return True
        return self.max_episode_steps is not None and self.env_steps >= self.max_episode_steps

    def _end(self, terminated: bool, truncated: bool) -> None:
        if terminated or truncated:
            self._done = True
            self._why_done = "the episode has ended"

    # -- internals ---------------------------------------------------------------------------------
    def _action_lam(self, action: Any) -> float:
        if type(action) is np.ndarray and action.shape == (1,):  # the usual case, fast
            v = float(action[0])
            if v == v and -math.inf < v < math.inf:
                return 0.0 if v < 0.0 else 1.0 if v > 1.0 else v
        expected = "an array of shape (1,) holding lam in [0, 1]"
        if action is None:
            raise ValueError(
                f"action must be {expected}, got None (only an env made with a fixed lam=... ignores the action)"
            )
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"action must be {expected}, got {action!r}") from exc
        if a.size != 1:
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
        if lidar is not None:
            obs = self._obs = np.empty(self._n_beams + 4, dtype=np.float32)
            self._reading, rho, srho, ux, uy = lidar.sense_robot(px, py, world.cxy, world.radii, obs)
            if self.sensing == "exact":
                ex, ey, dist = lidar.geometry[:3].tolist()
                ux, uy = exact_directions(ex, ey, dist)
                srho = rho
        else:
            ex, ey, dist, rho = exact_geometry(px, py, world.cxy[0], world.cxy[1], world.radii)
            ux, uy = exact_directions(ex, ey, dist)
            srho = rho
            self._reading = None
        self._rho = rho
        self._c_rho, self._c_ux, self._c_uy = srho, ux, uy
        self._safe = min(rho) - self._offset_safe if rho else math.inf

    def _observation(self) -> np.ndarray:
        n = self._n_beams
        obs = self._obs  # the beams are written by _sense, once per position (a new array each time)
        self._obs = None
        if obs is None:
            obs = np.empty(n + 4, dtype=np.float32)
            if n:
                np.divide(self._reading.ranges, self.lidar.max_range, out=obs[:n], casting="unsafe")
        px, py = self.world.px, self.world.py
        dgx, dgy = self._gx - px, self._gy - py
        rho_g = self._rho_g
        obs[n] = rho_g if rho_g < self.max_goal_distance else self.max_goal_distance
        h = self.heading
        obs[n + 1] = math.remainder(math.atan2(dgy, dgx) - h, _TWO_PI) if rho_g > 0 else 0.0
        obs[n + 2] = h
        obs[n + 3] = self.last_lam
        return obs

    def _info(self, contact: bool, terms: dict[str, float]) -> dict[str, Any]:
        ft = self.fitness_tracker
        alphapath = ft.alphapath
        d = ft.d
        cfg = self.fitness_config
        partial = cfg.w1 * alphapath + cfg.w2 * d
        world = self.world
        # one type per entry at every step (Gymnasium's vector envs stack infos into arrays typed by
        # the first value they see): every value below is already a bool, an int or a Python float
        # (the tests check it), so nothing is converted
        return {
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

    @property
    def path(self) -> np.ndarray:
        """The robot's positions so far in this episode, shape ``(n, 2)`` (metres)."""
        return np.array(self._path, dtype=np.float64).reshape(-1, 2)

    @property
    def reading(self) -> LidarReading | None:
        """The last lidar scan (None without a lidar)."""
        return getattr(self, "_reading", None)

    def virtual_obstacle(self) -> np.ndarray | None:
        """Where the virtual obstacle stands now (docs/model.md), from the sensed distances; None if at infinity."""
        if self.world is None or not self.use_virtual_obstacle:
            return None
        q = np.array(self.world.position)
        goal = np.array((self._gx, self._gy))
        rho_g = float(np.hypot(*(goal - q)))
        if rho_g == 0 or not self._c_rho:
            return None
        rho_vo = virtual_obstacle_distance(rho_g, min(self._c_rho))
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
            self._renderer = Renderer(self.render_size, self.render_size, human=self.render_mode == "human")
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

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)


def _config(cls, value, name: str):
    """A config object from itself, a dict of its fields, or None."""
    if value is None or isinstance(value, cls):
        return value
    if isinstance(value, Mapping):
        return cls.from_dict(dict(value), where=name)
    raise ValueError(f"{name} must be a {cls.__name__}, a dict of its fields or None, got {value!r}")
