"""Each env's configuration: one frozen, validated dataclass, shared by the env and its native vector env.

As in HighwayEnv, an env's configuration is its class's ``default_config()`` updated by what the env is made
with: ``gym.make(id, **kwargs)``, ``gym.make(id, config={...})`` or ``Env(config=Config(...))``
(:func:`make_config`). Every value is checked once, when the configuration is built (``__post_init__``); a
bad one raises a one-line ``ValueError`` naming it. The configuration is immutable:
``dataclasses.replace(config, lam=0.5)`` gives a changed copy (checked again).

- :class:`VirtualObstacleConfig`: ``vo_gym/VirtualObstacle-v0`` and its native vector env. Besides the
  values, what both envs need of them: the scenario of an episode drawn from a generator
  (:meth:`~VirtualObstacleConfig.draw_scenario`: a random scene, a world of a set such as BARN's, a start
  and a goal on a map; :class:`ScenarioSet`, :class:`MapScenarios`), the step budget of an episode and its
  cap (:meth:`~VirtualObstacleConfig.budget`), the spaces.
- :class:`LambdaTuningConfig`: ``vo_gym/LambdaTuning-v0`` and its native vector env; the robot and scenario
  of an episode drawn from a generator (:meth:`~LambdaTuningConfig.draw_episode`).

Each field's value is the one given, checked (numbers as numbers, dicts of a config's fields as the config
object, dicts as read-only mappings); what the envs derive from the fields (the robot, the scenario, the
generator's options, ...) are attributes computed in ``__post_init__`` (``init=False``), so that
``dataclasses.replace`` derives them again.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np
from gymnasium import spaces

from vo_gym.core import config as _core_config
from vo_gym.core.algorithm2 import DEFAULT_FAILURE_PENALTY
from vo_gym.core.config import FieldConfig, FitnessConfig, PlannerConfig, RobotConfig, check_real, shown
from vo_gym.core.diffdrive import DiffDriveConfig, TrackingConfig
from vo_gym.core.dwa import DWAConfig
from vo_gym.core.generators import (
    check_obstacle_count,
    check_random_arguments,
    max_start_goal_distance,
    moving_scenario,
    random_scenario,
)
from vo_gym.core.paper import DEFAULT_ROBOT
from vo_gym.core.planner import WorkLimits
from vo_gym.core.scenarios import SCENARIO_SETS, Scenario, get_scenario, scenario_names, scenario_set
from vo_gym.sim.guide import DEFAULT_LOOKAHEAD, DEFAULT_SEARCH, GUIDES
from vo_gym.sim.world import Controller

__all__ = [
    "VirtualObstacleConfig",
    "ROBOT_MODELS",
    "CONTROLLERS",
    "ScenarioSet",
    "MapScenarios",
    "MAP_OPTIONS",
    "EpisodeScoring",
    "LambdaTuningConfig",
    "FrozenMapping",
    "make_config",
    "scenario_choices",
    "check_start",
]

#: The scenario names drawn anew at each reset (from the env's generator).
GENERATED = ("random", "moving")
#: The robots of ``VirtualObstacle-v0`` (``robot_model``): the paper's constant step, or a wheeled robot.
ROBOT_MODELS: tuple[str, ...] = ("holonomic", "diff-drive")
#: The controllers of the differential-drive robot (``controller``).
CONTROLLERS: tuple[str, ...] = ("apf", "dwa")

_C = TypeVar("_C")


def scenario_choices() -> list[str]:
    """The scenario names ``VirtualObstacle-v0`` accepts (besides ``barn:<i>``, ``map:<name>``, a
    ``.toml``/``.json``/``.yaml`` file, a Scenario or a list of them)."""
    return [*scenario_names(), *GENERATED, *SCENARIO_SETS]


#: The keys of ``scenario_options`` for a map scenario (:func:`vo_gym.core.maps.map_scenario`'s arguments).
MAP_OPTIONS: tuple[str, ...] = (
    "start",
    "goal",
    "min_clearance",
    "min_distance",
    "unknown_occupied",
    "max_attempts",
)

#: The most scenarios a list or set given as ``scenario`` may hold (BARN has 300 worlds).
MAX_SET = 10_000


@dataclasses.dataclass(frozen=True, eq=False)
class ScenarioSet:
    """Scenarios of which each episode plays one, drawn uniformly from the env's generator (``barn-test``,
    ``barn-train``, or a list given as ``scenario``)."""

    name: str
    scenarios: tuple[Scenario, ...]

    def draw(self, rng: np.random.Generator) -> Scenario:
        return self.scenarios[int(rng.integers(len(self.scenarios)))]

    def __repr__(self) -> str:
        return f"ScenarioSet({self.name!r}, {len(self.scenarios)} scenarios)"


@dataclasses.dataclass(frozen=True, eq=False)
class MapScenarios:
    """A ROS map on which each episode draws a start and a goal (the ones not given), with
    :func:`vo_gym.core.maps.map_scenario` and a seed drawn from the env's generator.

    Attributes:
        name: the scenario's name (``map:depot`` or the YAML's path).
        map: the map's obstacle grid (:class:`vo_gym.core.maps.OccupancyMap`, unknown cells resolved).
        options: ``map_scenario``'s keyword arguments: ``start``, ``goal`` (metres, or None: drawn),
            ``min_clearance``, ``min_distance`` (metres), ``max_attempts``.
    """

    name: str
    map: Any
    options: Mapping[str, Any]

    def draw(self, rng: np.random.Generator) -> Scenario:
        from vo_gym.core.maps import map_scenario

        return map_scenario(self.map, seed=int(rng.integers(2**31)), **self.options)

    @property
    def diagonal(self) -> float:
        xmin, ymin, xmax, ymax = self.map.extent
        return math.hypot(xmax - xmin, ymax - ymin)

    def __repr__(self) -> str:
        return f"MapScenarios({self.name!r})"


def _is_map(spec: Any) -> bool:
    return (isinstance(spec, str) and spec.startswith("map:")) or (
        isinstance(spec, (str, Path)) and Path(spec).suffix.lower() in (".yaml", ".yml")
    )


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


class FrozenMapping(Mapping):
    """A read-only dict (picklable, unlike ``types.MappingProxyType``): a configuration's dict values."""

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[Any, Any] = ()) -> None:
        object.__setattr__(self, "_data", dict(data))

    def __getitem__(self, key: Any) -> Any:
        return self._data[key]

    def __iter__(self) -> Iterator[Any]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only")

    def __hash__(self) -> int:
        return hash(frozenset(self._data.items()))

    def __repr__(self) -> str:
        return repr(self._data)

    def __reduce__(self):
        return (type(self), (self._data,))


def _flag(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def _config_object(cls: type[_C], value: Any, name: str, dicts: bool = True) -> _C | None:
    """A core config object from itself, a dict of its fields (if ``dicts``), or None."""
    if value is None or isinstance(value, cls):
        return value
    if dicts and isinstance(value, Mapping):
        return cls.from_dict(dict(value), where=name)
    also = ", a dict of its fields" if dicts else ""
    raise ValueError(f"{name} must be a {cls.__name__}{also} or None, got {value!r}")


def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


def make_config(
    cls: type[_C], base: _C, config: _C | Mapping[str, Any] | None, overrides: Mapping[str, Any], env: str
) -> _C:
    """The configuration of an env made with ``config`` and keyword arguments ``overrides``.

    ``base`` is the env's ``default_config()``. ``config`` is None (``base``), a ``cls`` (used instead of
    ``base``) or a dict of fields that updates ``base``; ``overrides`` update the result. An unknown name
    raises a ``ValueError`` naming it (``env`` says whose).
    """
    if config is None or isinstance(config, cls):
        cfg, changes = (base if config is None else config), dict(overrides)
    elif isinstance(config, Mapping):
        cfg, changes = base, {**config, **overrides}
    else:
        raise ValueError(f"config must be a {cls.__name__}, a dict of its fields or None, got {config!r}")
    known = [f.name for f in dataclasses.fields(cls) if f.init]
    unknown = sorted(set(changes) - set(known))
    if unknown:
        hint = (
            ": the time limit is gymnasium's, gym.make(..., max_episode_steps=n) or "
            "gymnasium.wrappers.TimeLimit"
            if "max_episode_steps" in unknown
            else ""
        )
        raise ValueError(f"{env}: unknown argument(s) {unknown}; expected some of {sorted(known)}{hint}")
    return dataclasses.replace(cfg, **changes) if changes else cfg


def check_reset_options(options: Any) -> None:
    """A reset's ``options`` (VirtualObstacle-v0's, SceneLambda-v0's) checked: None, or a dict of
    ``"scenario"`` (and ``"scenario_options"`` for a map); the values are checked where they are used."""
    if options is None:
        return
    if not isinstance(options, Mapping):
        raise ValueError(f"options must be a dict or None, got {options!r}")
    unknown = sorted(set(options) - {"scenario", "scenario_options"})
    if unknown:
        raise ValueError(
            f"reset options: unknown key(s) {unknown}; expected 'scenario' (and 'scenario_options' for a map)"
        )


# -- VirtualObstacle-v0 ----------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class VirtualObstacleConfig:
    """The configuration of ``vo_gym/VirtualObstacle-v0``
    (:class:`~vo_gym.sim.envs.virtual_obstacle.VirtualObstacleEnv` and its native vector env). The fields
    are the env's keyword arguments; see the env's docstring.

    The caps (class attributes) bound the work one env may be asked for; a request beyond one is refused
    here, before anything is allocated. To go beyond, raise the class attribute
    (``VirtualObstacleConfig.MAX_BUDGET = 10**7``); the generated scenarios' ``n_obstacles`` is capped by
    :data:`vo_gym.core.generators.MAX_OBSTACLES`. docs/limits.md lists every cap of vo-gym.
    """

    #: the step budget of an episode (control steps): time and the path's memory
    MAX_BUDGET: ClassVar[int] = 1_000_000
    #: physics steps per control step: time per step
    MAX_SUBSTEPS: ClassVar[int] = 1000
    #: lidar beams: time per step and the observation's size
    MAX_LIDAR_BEAMS: ClassVar[int] = 3600
    #: pixels of the rendered square: the frame's memory
    MAX_RENDER_SIZE: ClassVar[int] = 4096
    #: the largest fixed ``lam``: the observation (float32) holds it, and beyond it the virtual obstacle's
    #: weight ``1 / lam**3`` is below 1e-18 (no effect); ``lam=1e300`` put ``inf`` into the observation
    MAX_LAM: ClassVar[float] = 1e6

    scenario: str | Path | Scenario = "paper-a3"
    diameter: float = DEFAULT_ROBOT.diameter
    step: float = DEFAULT_ROBOT.step
    margin: float = DEFAULT_ROBOT.margin
    sensing: str = "lidar"
    lam: float | None = None
    max_steps: int | None = None
    n_obstacles: int = 10
    scenario_options: Mapping[str, Any] | None = None
    field: FieldConfig | None = None
    fitness: FitnessConfig = FitnessConfig()
    planner: PlannerConfig = PlannerConfig()
    lidar_beams: int = 90
    lidar_range: float | None = None
    dt: float = 0.1
    substeps: int = 2
    loops: Mapping[int, Any] | None = None
    loop_speed: float = 0.2
    progress_weight: float = 1.0
    reach_bonus: float = 10.0
    collision_penalty: float = 10.0
    terminate_on_collision: bool = True
    max_goal_distance: float = 10.0
    kernel: str = "fast"
    render_size: int = 600
    virtual_obstacle: bool = True
    guide: str = "direct"
    lookahead: float = DEFAULT_LOOKAHEAD
    lookahead_search: float = DEFAULT_SEARCH
    robot_model: str = "holonomic"
    drive: DiffDriveConfig | Mapping[str, Any] | None = None
    tracking: TrackingConfig | Mapping[str, Any] | None = None
    controller: str = "apf"
    dwa: DWAConfig | Mapping[str, Any] | None = None
    goal_radius: float | None = None

    # derived in __post_init__
    #: the robot (diameter, step, margin)
    robot: RobotConfig = dataclasses.field(init=False, repr=False, compare=False)
    #: λ applied at every step (``lam``; 1 for the classic APF), or None: the action is λ
    fixed_lam: float | None = dataclasses.field(init=False, repr=False, compare=False)
    #: ``scenario`` checked: ``"random"``, ``"moving"``, a Scenario, a :class:`ScenarioSet` or
    #: :class:`MapScenarios`
    scenario_spec: str | Scenario | ScenarioSet | MapScenarios = dataclasses.field(
        init=False, repr=False, compare=False
    )
    #: the generator's keyword arguments (``scenario_options`` with the robot's defaults; the defaults alone
    #: when ``scenario`` is a map, whose options these are)
    generator_options: Mapping[str, Any] = dataclasses.field(init=False, repr=False, compare=False)
    #: ``planner`` with ``max_steps`` applied
    episode_planner: PlannerConfig = dataclasses.field(init=False, repr=False, compare=False)
    #: the lidar's range, metres (``lidar_range``, default ``2 rho0``)
    lidar_max_range: float = dataclasses.field(init=False, repr=False, compare=False)
    #: the differential-drive robot's tracking law (``tracking``) with the APF, else None
    tracking_config: TrackingConfig | None = dataclasses.field(init=False, repr=False, compare=False)
    #: DWA's configuration (``dwa`` over ``DWAConfig.for_robot(drive, robot_radius=R_r)``) with DWA, else None
    dwa_config: DWAConfig | None = dataclasses.field(init=False, repr=False, compare=False)
    #: seconds per env step: ``dt``, or the differential-drive robot's ``drive.period``
    control_period: float = dataclasses.field(init=False, repr=False, compare=False)
    #: (diff-drive) the goal is reached within this of it, metres (``goal_radius``, or its default)
    reach_radius: float = dataclasses.field(init=False, repr=False, compare=False)
    #: how far ahead on a global path the controller aims: ``lookahead``, or DWA's ``local_goal_distance``
    aim_distance: float = dataclasses.field(init=False, repr=False, compare=False)

    @property
    def diff_drive(self) -> bool:
        """Whether the robot is the differential-drive one (``robot_model="diff-drive"``)."""
        return self.robot_model == "diff-drive"

    def __post_init__(self) -> None:
        robot = self._robot_model()
        _set(self, "robot", robot)
        _set(self, "diameter", robot.diameter)
        if not self.diff_drive:  # (the diff-drive robot's step is derived: the field keeps its default)
            _set(self, "step", robot.step)
        _set(self, "margin", robot.margin)
        if self.sensing not in ("lidar", "exact"):
            raise ValueError(f"sensing must be 'lidar' or 'exact', got {self.sensing!r}")
        if self.lam is not None:
            lam = check_real("lam", self.lam, nonnegative=True)
            self._cap("lam", lam, "MAX_LAM", ": the observation holds lam as a float32")
            _set(self, "lam", lam)
        _set(self, "virtual_obstacle", _flag("virtual_obstacle", self.virtual_obstacle))
        # the classic APF: no lam at all, the action is ignored
        # (DWA: likewise, lam plays no part)
        no_lam = self.lam is None and (not self.virtual_obstacle or self.controller == "dwa")
        _set(self, "fixed_lam", 1.0 if no_lam else self.lam)
        _set(self, "field", _config_object(FieldConfig, self.field, "field"))
        _set(self, "fitness", _config_object(FitnessConfig, self.fitness, "fitness") or FitnessConfig())
        _set(self, "planner", _config_object(PlannerConfig, self.planner, "planner") or PlannerConfig())
        planner = self.planner
        if self.max_steps is not None:
            planner = planner.replace(max_steps=self.max_steps)
            _set(self, "max_steps", planner.max_steps)
        _set(self, "episode_planner", planner)
        _set(self, "n_obstacles", check_obstacle_count(self.n_obstacles))
        opts = self.scenario_options
        if opts is not None and not isinstance(opts, Mapping):
            raise ValueError(
                "scenario_options must be a dict (random_scenario's arguments, or a map's start, goal, "
                f"...), got {opts!r}"
            )
        if opts is not None:
            _set(self, "scenario_options", FrozenMapping(opts))
        if self.guide not in GUIDES:
            raise ValueError(f"guide must be one of {list(GUIDES)}, got {self.guide!r}")
        _set(self, "lookahead", check_real("lookahead", self.lookahead, positive=True))
        _set(
            self, "lookahead_search", check_real("lookahead_search", self.lookahead_search, nonnegative=True)
        )
        gen = dict(opts or {}) if not _is_map(self.scenario) else {}
        gen.setdefault("clearance", max(0.5, robot.radius + robot.step))
        # start and goal at least the robot's radius from the walls (0.25 m, the generator's default,
        # for robots up to 0.5 m across), so that every robot fits at the start
        gen.setdefault("wall_clearance", max(0.25, robot.radius))
        _set(self, "generator_options", FrozenMapping(gen))
        if isinstance(self.scenario, list):
            _set(self, "scenario", tuple(self.scenario))  # (a frozen configuration: hashable, immutable)
        _set(self, "scenario_spec", self.check_scenario(self.scenario, "scenario", opts))
        lb = self._count("lidar_beams", "MAX_LIDAR_BEAMS")
        if lb == 0 and self.sensing == "lidar":
            raise ValueError("lidar_beams must be >= 4 with sensing='lidar', got 0")
        if 0 < lb < 4:
            raise ValueError(f"lidar_beams must be >= 4, got {self.lidar_beams!r}")
        _set(self, "lidar_beams", lb)
        if self.lidar_range is None:
            _set(self, "lidar_max_range", 2.0 * (self.field or FieldConfig()).rho0)
        else:
            _set(self, "lidar_range", check_real("lidar_range", self.lidar_range, positive=True))
            _set(self, "lidar_max_range", self.lidar_range)
        dt = check_real("dt", self.dt, positive=True)
        if not math.isfinite(1.0 / dt):  # the robot's velocity is its move over dt
            raise ValueError(f"dt must be large enough for 1 / dt to be finite, got {self.dt!r}")
        _set(self, "dt", dt)
        if not self.diff_drive:
            _set(self, "control_period", dt)
        _set(
            self,
            "aim_distance",
            self.dwa_config.local_goal_distance if self.dwa_config is not None else self.lookahead,
        )
        _set(
            self,
            "substeps",
            self._count("substeps", "MAX_SUBSTEPS", positive=True),
        )
        if self.loops is not None and not isinstance(self.loops, Mapping):
            raise ValueError(f"loops must be a dict {{obstacle index: [[x, y], ...]}}, got {self.loops!r}")
        _set(self, "loops", FrozenMapping(self.loops) if self.loops else None)
        _set(self, "loop_speed", check_real("loop_speed", self.loop_speed, positive=True))
        for name in ("progress_weight", "reach_bonus", "collision_penalty"):
            _set(self, name, check_real(name, getattr(self, name)))
        _set(self, "terminate_on_collision", _flag("terminate_on_collision", self.terminate_on_collision))
        _set(
            self, "max_goal_distance", check_real("max_goal_distance", self.max_goal_distance, positive=True)
        )
        if self.max_goal_distance > _FLOAT32_MAX:  # the observation space's bound is a float32
            raise ValueError(
                f"max_goal_distance must be <= {_FLOAT32_MAX:.4g} (a float32, the observation's type), got "
                f"{self.max_goal_distance!r}"
            )
        if self.kernel not in Controller.KERNELS:
            raise ValueError(f"kernel must be one of {Controller.KERNELS}, got {self.kernel!r}")
        size = self._count("render_size", "MAX_RENDER_SIZE", positive=True)
        if size < 64:
            raise ValueError(f"render_size must be >= 64 pixels, got {self.render_size!r}")
        _set(self, "render_size", size)
        self._check_spec(self.scenario_spec)

    def _robot_model(self) -> RobotConfig:
        """The robot of ``robot_model`` and its options, checked: the paper's constant-step robot, or the
        differential-drive robot (whose ``step`` is ``max_speed * period``, the distance of a period at full
        speed: the goal's reach, the budget and the fitness's band)."""
        if self.robot_model not in ROBOT_MODELS:
            raise ValueError(f"robot_model must be one of {list(ROBOT_MODELS)}, got {self.robot_model!r}")
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {list(CONTROLLERS)}, got {self.controller!r}")
        if not self.diff_drive:
            for name in ("drive", "tracking", "dwa", "goal_radius"):
                if getattr(self, name) is not None:
                    raise ValueError(
                        f"{name} applies to robot_model='diff-drive', got {name}={getattr(self, name)!r} "
                        "with robot_model='holonomic'"
                    )
            if self.controller != "apf":
                raise ValueError(
                    f"controller={self.controller!r} needs robot_model='diff-drive' (the holonomic robot is "
                    "steered by the APF)"
                )
            for name in ("tracking_config", "dwa_config"):
                _set(self, name, None)
            _set(self, "reach_radius", math.nan)
            return RobotConfig(diameter=self.diameter, step=self.step, margin=self.margin)
        drive = _config_object(DiffDriveConfig, self.drive, "drive") or DiffDriveConfig()
        _set(self, "drive", drive)
        step = check_real("step", self.step, positive=True)
        if step != DEFAULT_ROBOT.step:
            raise ValueError(
                f"step applies to the holonomic robot; the diff-drive robot moves up to drive.max_speed * "
                f"drive.period per step (leave step at {DEFAULT_ROBOT.step:g}), got step={self.step!r}"
            )
        dt = check_real("dt", self.dt, positive=True)
        if dt not in (self.__dataclass_fields__["dt"].default, drive.period):
            raise ValueError(
                f"with robot_model='diff-drive' a step lasts drive.period ({drive.period:g} s): leave dt at "
                f"its default or set it equal, got dt={self.dt!r}"
            )
        robot = RobotConfig(diameter=self.diameter, step=drive.max_speed * drive.period, margin=self.margin)
        _set(self, "control_period", drive.period)
        if self.controller == "apf":
            _set(
                self,
                "tracking",
                _config_object(TrackingConfig, self.tracking, "tracking") or TrackingConfig(),
            )
            _set(self, "tracking_config", self.tracking)
            _set(self, "dwa_config", None)
            if self.dwa is not None:
                raise ValueError(
                    f"dwa applies to controller='dwa', got dwa={self.dwa!r} with controller='apf'"
                )
        else:
            if self.tracking is not None:
                raise ValueError("tracking (the tracking law of the APF) does not apply to controller='dwa'")
            if self.lam is not None:
                raise ValueError(
                    f"lam does not apply to controller='dwa' (the action is ignored), got {self.lam!r}"
                )
            if not self.virtual_obstacle:
                raise ValueError(
                    "virtual_obstacle=False (the classic APF) does not apply to controller='dwa'"
                )
            base = DWAConfig.for_robot(drive, robot_radius=robot.radius)
            if isinstance(self.dwa, DWAConfig):
                cfg = self.dwa
            elif isinstance(self.dwa, Mapping):
                _set(self, "dwa", FrozenMapping(self.dwa))
                known = {f.name for f in dataclasses.fields(DWAConfig)}
                unknown = sorted(set(self.dwa) - known)
                if unknown:
                    raise ValueError(f"dwa: unknown field(s) {unknown}; expected some of {sorted(known)}")
                cfg = base.replace(**dict(self.dwa))
            elif self.dwa is None:
                cfg = base
            else:
                raise ValueError(f"dwa must be a DWAConfig, a dict of its fields or None, got {self.dwa!r}")
            _set(self, "tracking_config", None)
            _set(self, "dwa_config", cfg)
        if self.goal_radius is not None:
            _set(self, "goal_radius", check_real("goal_radius", self.goal_radius, positive=True))
            _set(self, "reach_radius", self.goal_radius)
        else:  # as vo_gym.core.drive.drive_rollout: a period at full speed; DWA's shortest trajectory
            reach = robot.step
            if self.dwa_config is not None:
                reach = max(reach, max(0.0, self.dwa_config.min_vel_x) * self.dwa_config.sim_time)
            _set(self, "reach_radius", reach)
        return robot

    def max_budget(self) -> int:
        """The largest step budget of an episode of this configuration (of its scenario; for generated
        scenarios and maps, of the longest start-goal distance they can have)."""
        return self._check_spec(self.scenario_spec)

    def _check_spec(self, spec: Any) -> int:
        """The budget (and the guide's needs) of a checked scenario spec, as far as they are known here;
        returns the largest budget."""
        if isinstance(spec, Scenario):
            budget = self.budget(spec)
            check_start(spec, self.robot.radius)  # when the env is made, not at its first reset
            self.check_guide(spec)
            return budget
        elif isinstance(spec, ScenarioSet):
            budgets = [self.budget(sc) for sc in spec.scenarios]
            for sc in spec.scenarios:
                check_start(sc, self.robot.radius)
                self.check_guide(sc, plan=False)
            return max(budgets, default=0)
        elif isinstance(spec, MapScenarios):  # a start-goal distance is at most the map's diagonal
            return self._check_budget(None, spec.diagonal, spec.name)
        else:  # a generated scenario: its start-goal distance is at most the arena's diagonal
            if self.guide == "global-path" and spec == "moving":
                raise ValueError(
                    "guide='global-path' needs static obstacles (a global path is planned around them at "
                    "reset), got scenario 'moving'"
                )
            return self._check_budget(
                None, 2.0 * math.sqrt(2.0) * float(self.generator_options.get("arena", 3.0))
            )

    def check_guide(self, sc: Scenario, *, plan: bool = True) -> None:
        """With ``guide="global-path"``: refuse a scenario whose obstacles move; with ``plan``, plan its path
        (cached; a start or goal in the inflated obstacles, or no path, raises the planner's error)."""
        if self.guide != "global-path":
            return
        if not sc.is_static:
            raise ValueError(
                "guide='global-path' needs static obstacles (a global path is planned around them at "
                f"reset), got moving obstacles in scenario {sc.name!r}"
            )
        if plan:
            from vo_gym.sim.guide import path_for

            path_for(sc, self.robot)

    def _count(self, name: str, attr: str, *, positive: bool = False) -> int:
        """The field ``name``, a whole number (>= 0, or > 0) at most the cap ``attr``."""
        v = check_real(name, getattr(self, name), positive=positive, nonnegative=not positive, integer=True)
        self._cap(name, v, attr)
        return int(v)

    def _cap(self, name: str, v: float, attr: str, why: str = "") -> None:
        """Refuse the value ``v`` of the field ``name`` above the cap ``attr`` (a class attribute)."""
        cap, value = getattr(self, attr), getattr(self, name)
        if v > cap:
            raise ValueError(
                f"{name} must be <= {cap:g} (VirtualObstacleConfig.{attr}{why}), got {value!r}; "
                f"to go beyond, raise vo_gym.sim.envs.config.VirtualObstacleConfig.{attr}"
            )

    # -- what the envs need --------------------------------------------------------------------------
    def check_scenario(
        self, spec: Any, where: str = "scenario", options: Mapping[str, Any] | None = None
    ) -> str | Scenario | ScenarioSet | MapScenarios:
        """``spec`` checked: a generated name, a Scenario, a :class:`ScenarioSet` or :class:`MapScenarios`.

        ``spec`` is a name (``paper-a3``, ``random``, ``moving``, ``barn:17``, ``barn-test``, ``barn-train``,
        ``map:depot``), a ``.toml``/``.json`` scenario file, a map's ``.yaml`` file, a Scenario, or a list of
        fixed scenarios (names, files, Scenarios, sets; one per episode). ``options`` are a map's (the keys
        of :data:`MAP_OPTIONS`); a generated name is checked by drawing one scenario with the generator's
        options."""
        if isinstance(spec, str) and spec in GENERATED:
            gen = random_scenario if spec == "random" else moving_scenario
            try:
                gen(np.random.default_rng(0), self.n_obstacles, **self.generator_options)
            except TypeError as exc:
                raise ValueError(f"scenario_options: {exc}") from None
            except ValueError as exc:
                raise ValueError(f"scenario_options / n_obstacles: {exc}") from None
            return spec
        if isinstance(spec, Scenario):
            return spec
        if _is_map(spec):
            return self._map_spec(spec, where, options)
        if isinstance(spec, str) and spec in SCENARIO_SETS:
            return ScenarioSet(spec, tuple(scenario_set(spec)))
        if isinstance(spec, (list, tuple)):
            return self._set_spec(spec, where)
        if isinstance(spec, (str, Path)) and (
            Path(spec).suffix.lower() in (".toml", ".json")
            or (isinstance(spec, str) and spec.startswith("barn:"))
        ):
            try:
                return get_scenario(spec)
            except ValueError as exc:
                raise ValueError(f"{where}: {exc}") from None
        if isinstance(spec, str) and spec in scenario_names():
            return get_scenario(spec)
        from vo_gym.core.maps import SHIPPED_MAPS

        raise ValueError(
            f"{where} must be one of {scenario_choices()}, barn:0..barn:299, map:<name> "
            f"({', '.join(SHIPPED_MAPS)}), a .toml/.json/.yaml file, a Scenario or a list of them, "
            f"got {spec!r}"
        )

    def _set_spec(self, items: Sequence[Any], where: str) -> ScenarioSet:
        """A list of fixed scenarios (names, files, Scenarios, sets), flattened into a set."""
        if not items:
            raise ValueError(f"{where} must not be an empty list")
        if len(items) > MAX_SET:
            raise ValueError(f"{where} holds {len(items)} scenarios, more than {MAX_SET:,}")
        out: list[Scenario] = []
        for k, item in enumerate(items):
            if isinstance(item, str) and item in GENERATED:
                raise ValueError(
                    f"{where}[{k}] is {item!r}: a list holds fixed scenarios (names, files, Scenarios), "
                    "not generated ones"
                )
            if _is_map(item) or isinstance(item, (list, tuple)):
                raise ValueError(
                    f"{where}[{k}] is {item!r}: a list holds fixed scenarios (names, files, Scenarios, "
                    "barn-test, barn-train); give a map as the scenario itself"
                )
            got = self.check_scenario(item, f"{where}[{k}]")
            out.extend(got.scenarios if isinstance(got, ScenarioSet) else [got])
            if len(out) > MAX_SET:
                raise ValueError(f"{where} holds more than {MAX_SET:,} scenarios")
        shown = ", ".join(sc.name for sc in out[:3]) + (", ..." if len(out) > 3 else "")
        return ScenarioSet(f"{len(out)} scenarios ({shown})", tuple(out))

    def _map_spec(self, spec: Any, where: str, options: Mapping[str, Any] | None) -> Scenario | MapScenarios:
        """A map and the options of its draws (a Scenario if both start and goal are given)."""
        from vo_gym.core.maps import map_scenario

        name = spec if isinstance(spec, str) and spec.startswith("map:") else str(spec)
        opts = dict(options or {})
        unknown = sorted(set(opts) - set(MAP_OPTIONS))
        if unknown:
            raise ValueError(
                f"scenario_options of the map {name!r}: unknown key(s) {unknown}; expected some of "
                f"{list(MAP_OPTIONS)}"
            )
        robot = self.robot
        # drawn starts and goals keep the robot and its margin clear of the obstacles (the global path needs
        # that much at both ends); map_scenario's own default is 0.3 m
        opts.setdefault("min_clearance", max(0.3, robot.radius + robot.margin))
        source = spec[len("map:") :] if isinstance(spec, str) and spec.startswith("map:") else Path(spec)
        try:
            first = map_scenario(source, seed=0, **opts)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
        grid = first.occupancy  # the obstacle grid, unknown cells resolved (unknown_occupied applied)
        opts.pop("unknown_occupied", None)
        if opts.get("start") is not None and opts.get("goal") is not None:
            return first
        return MapScenarios(name, grid, FrozenMapping(opts))

    def reset_scenario(
        self, options: Mapping[str, Any] | None
    ) -> str | Scenario | ScenarioSet | MapScenarios:
        """The scenario (or its spec) a reset with ``options`` plays: ``options["scenario"]``, checked (with
        ``options["scenario_options"]`` for a map), else the configuration's own."""
        spec = self.scenario_spec
        if options:
            check_reset_options(options)
            opts = options.get("scenario_options")
            if opts is not None and not (isinstance(opts, Mapping) and _is_map(options.get("scenario"))):
                raise ValueError(
                    "reset options: scenario_options apply to a map given as options['scenario'] (map:<name> "
                    f"or a .yaml file) and must be a dict, got {opts!r} with scenario "
                    f"{options.get('scenario')!r}"
                )
            if "scenario" in options:
                spec = self.check_scenario(options["scenario"], "options['scenario']", opts)
                self._check_spec(spec)
        return spec

    def draw_scenario(
        self, rng: np.random.Generator, spec: str | Scenario | ScenarioSet | MapScenarios
    ) -> Scenario:
        """The scenario of an episode: ``spec`` itself, or one drawn from ``rng`` (a generated scenario, a
        world of a set, a start and goal on a map)."""
        if isinstance(spec, Scenario):
            return spec
        if isinstance(spec, (ScenarioSet, MapScenarios)):
            return spec.draw(rng)
        gen = random_scenario if spec == "random" else moving_scenario
        # (the mapping's own dict: a dict unpacks 1 us faster than a Mapping, and the vector env resets often)
        return gen(rng, self.n_obstacles, **self.generator_options._data)

    def budget(self, sc: Scenario) -> int:
        """The step budget of an episode on ``sc``; refused above ``MAX_BUDGET``."""
        return self._check_budget(sc, sc.distance)

    def _check_budget(self, sc: Scenario | None, dist: float, what: str | None = None) -> int:
        planner = self.episode_planner
        step = self.robot.step
        budget = planner.budget(dist, step)
        cap = self.MAX_BUDGET
        if budget > cap:
            if sc is not None:
                where, span = f"scenario {sc.name!r}", f"a start-goal distance of {dist:.4g} m"
            elif what is not None:
                where, span = (
                    f"the map {what!r}",
                    f"start-goal distances up to {dist:.4g} m (the map's diagonal)",
                )
            else:
                where = f"{self.scenario_spec!r} scenarios"
                span = f"start-goal distances up to {dist:.4g} m (the arena's diagonal)"
            how = (
                f"max_steps must be <= {cap:,}"
                if planner.max_steps is not None
                else f"the step must be >= {planner.budget_factor * dist / cap:.3g} m for {span}"
            )
            raise ValueError(
                f"step={step!r} m with max_steps={planner.max_steps!r} gives a budget of {budget:.3g} "
                f"control steps on {where}, above the cap of {cap:,} (VirtualObstacleConfig.MAX_BUDGET): "
                f"{how}; to go beyond, raise VirtualObstacleConfig.MAX_BUDGET"
            )
        return budget

    def action_space(self) -> spaces.Box:
        """λ for a step: ``Box(0, 1, (1,), float32)``."""
        return spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float32)

    def observation_space(self) -> spaces.Box:
        """The beams' ranges over ``lidar_range``, the goal's distance and bearing, the heading, last λ; with
        the differential-drive robot also its linear and angular velocity."""
        n = self.lidar_beams
        lam_high = 1.0 if self.fixed_lam is None else max(1.0, self.fixed_lam)
        lo = [0.0, -math.pi, -math.pi, 0.0]
        hi = [self.max_goal_distance, math.pi, math.pi, lam_high]
        if self.diff_drive:
            d = self.drive
            lo += [d.min_speed, -d.max_turn_rate]
            hi += [d.max_speed, d.max_turn_rate]
        low = np.concatenate((np.zeros(n), lo)).astype(np.float32)
        high = np.concatenate((np.ones(n), hi)).astype(np.float32)
        return spaces.Box(low, high, dtype=np.float32)


# -- LambdaTuning-v0 -------------------------------------------------------------------------------------

#: The ranges of ``randomize=True`` for the robot values not given.
RANDOM_RANGES = {"diameter": (0.2, 0.8), "step": (0.05, 0.4), "margin": (0.0, 0.4)}


def _range(name: str, value: Any) -> tuple[float, float] | float:
    """A fixed value, or a (low, high) pair drawn from uniformly per episode; at most
    :data:`vo_gym.core.config.MAX_ROBOT_LENGTH` (checked here, not when an episode draws it)."""
    if isinstance(value, (tuple, list)):
        if len(value) != 2:
            raise ValueError(f"{name} must be a number or a (low, high) pair, got {shown(value)}")
        lo = check_real(f"{name} low", value[0], nonnegative=True)
        hi = check_real(f"{name} high", value[1], nonnegative=True)
        if lo > hi:
            raise ValueError(f"{name} range must have low <= high, got {shown(value)}")
        if name != "margin" and lo <= 0:
            raise ValueError(f"{name} range must be > 0, got {shown(value)}")
        out: tuple[float, float] | float = (lo, hi)
    else:
        hi = out = check_real(name, value, nonnegative=(name == "margin"), positive=(name != "margin"))
    cap = float(_core_config.MAX_ROBOT_LENGTH)
    if hi > cap:
        raise ValueError(
            f"{name} must be at most {cap:g} m (vo_gym.core.config.MAX_ROBOT_LENGTH: a larger robot is "
            f"almost certainly a unit mistake; raise that constant to go beyond it), got {shown(value)}"
        )
    return out


_ROBOT_KEYS = ("diameter", "step", "margin")
_FLOAT32_MAX = float(np.finfo(np.float32).max)


@dataclasses.dataclass(frozen=True, kw_only=True)
class EpisodeScoring:
    """How the one-step envs (``LambdaTuning-v0``, ``SceneLambda-v0``) score an episode: the planner's path
    at the chosen λ, its fitness, and a failure's penalty (:func:`vo_gym.core.algorithm2.failure_score`).
    Their configurations derive from it; its fields are keyword arguments of both envs."""

    failure_penalty: float = DEFAULT_FAILURE_PENALTY
    collision_blind: bool = False
    fitness: FitnessConfig = FitnessConfig()
    field: FieldConfig | None = None
    planner: PlannerConfig = PlannerConfig()
    record_path: bool = False

    # derived in _check_scoring
    #: how a path through an obstacle scores (:data:`vo_gym.core.algorithm2.COLLISIONS`)
    collisions: str = dataclasses.field(init=False, repr=False, compare=False)

    def _check_scoring(self) -> None:
        """Check the scoring's fields and set :attr:`collisions` (from the subclass's ``__post_init__``)."""
        _set(self, "failure_penalty", check_real("failure_penalty", self.failure_penalty, positive=True))
        for name in ("collision_blind", "record_path"):  # bool("no") would be True
            _set(self, name, _flag(name, getattr(self, name)))
        _set(self, "collisions", "allow" if self.collision_blind else "fail")
        for name, cls, default in (
            ("fitness", FitnessConfig, FitnessConfig()),
            ("field", FieldConfig, None),
            ("planner", PlannerConfig, PlannerConfig()),
        ):
            _set(self, name, _config_object(cls, getattr(self, name), name, dicts=True) or default)


@dataclasses.dataclass(frozen=True)
class LambdaTuningConfig(EpisodeScoring):
    """The configuration of ``vo_gym/LambdaTuning-v0``
    (:class:`~vo_gym.sim.envs.lambda_tuning.LambdaTuningEnv` and its native vector env). The fields are
    the env's keyword arguments; see the env's docstring."""

    scenario: str | Scenario | Sequence[str | Scenario] = "paper-a3"
    diameter: float | tuple[float, float] | None = None
    step: float | tuple[float, float] | None = None
    margin: float | tuple[float, float] | None = None
    randomize: bool = False
    step_le_radius: bool = True
    n_obstacles: int = 10

    # derived in __post_init__
    #: each robot value: a fixed number or the (low, high) range it is drawn from
    ranges: Mapping[str, tuple[float, float] | float] = dataclasses.field(
        init=False, repr=False, compare=False
    )
    #: the scenarios an episode is drawn from: Scenarios and ``"random"``
    scenarios: tuple[Scenario | str, ...] = dataclasses.field(init=False, repr=False, compare=False)
    #: the robot of every episode when no value is a range (checked once, here), else None
    fixed_robot: RobotConfig | None = dataclasses.field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("randomize", "step_le_radius"):  # bool("no") would be True
            _set(self, name, _flag(name, getattr(self, name)))
        ranges = {}
        for k in _ROBOT_KEYS:
            v = getattr(self, k)
            if v is None:
                v = RANDOM_RANGES[k] if self.randomize else getattr(DEFAULT_ROBOT, k)
            ranges[k] = _range(k, v)
            if getattr(self, k) is not None:
                _set(self, k, ranges[k])
        _set(self, "ranges", FrozenMapping(ranges))
        items = list(self.scenario) if isinstance(self.scenario, (list, tuple)) else [self.scenario]
        if not items:
            raise ValueError(
                "scenario must be a name, a Scenario, 'random' or a non-empty list of them, got []"
            )
        _set(
            self,
            "scenarios",
            tuple(s if isinstance(s, str) and s == "random" else get_scenario(s) for s in items),
        )
        if isinstance(self.scenario, list):
            _set(self, "scenario", tuple(self.scenario))
        _set(self, "n_obstacles", check_obstacle_count(self.n_obstacles))
        if any(isinstance(s, str) and s == "random" for s in self.scenarios):
            # the largest robot a random episode may draw must fit the generator's walls (as _draw_scenario
            # asks), checked here rather than at a reset
            d = ranges["diameter"]
            radius = 0.5 * (d[1] if isinstance(d, tuple) else d)
            try:
                check_random_arguments(self.n_obstacles, wall_clearance=max(0.25, radius))
            except ValueError as exc:
                raise ValueError(
                    f"diameter {shown(d)}: a robot of radius {radius:g} m does not fit the random scenarios, "
                    f"whose start and goal keep a robot radius off the walls ({exc})"
                ) from None
        self._check_scoring()
        # the rollouts' step budget (WorkLimits.max_budget), for the worst episode: the smallest step a draw
        # can give over the longest start-goal distance, so that no rollout refuses it later
        step, d = ranges["step"], ranges["diameter"]
        least = step[0] if isinstance(step, tuple) else step
        if isinstance(step, tuple) and self.step_le_radius:
            least = min(least, 0.5 * (d[0] if isinstance(d, tuple) else d))
        for sc in self.scenarios:
            if isinstance(sc, str):  # random scenarios (a wall clearance of at least 0.25 m)
                self.check_budget(least, max_start_goal_distance(), "random scenarios (at most)")
            else:
                self.check_budget(least, sc.distance, f"scenario {sc.name!r}")
        fixed = None
        if not any(isinstance(v, tuple) for v in ranges.values()):  # validated (and warned about) once, here
            fixed = RobotConfig(**ranges)
        _set(self, "fixed_robot", fixed)

    def check_budget(self, step: float, distance: float, what: str) -> None:
        """Refuse (one line) a ``step`` whose rollout step budget for ``distance`` exceeds the cap of
        :class:`vo_gym.core.planner.WorkLimits` (this env's rollouts use the default limits)."""
        limits = WorkLimits()
        try:
            limits.budget(self.planner, step, distance)
        except ValueError:
            how = (
                f"planner.max_steps must be <= {limits.max_budget:,}"
                if self.planner.max_steps is not None
                else f"the step must be >= {self.planner.budget_factor * distance / limits.max_budget:.3g} m"
            )
            raise ValueError(
                f"step {step:.3g} m with planner.max_steps={self.planner.max_steps!r} on {what} "
                f"({distance:.4g} m from start to goal) exceeds the rollouts' step budget of "
                f"{limits.max_budget:,} (vo_gym.core.planner.WorkLimits.max_budget): {how}"
            ) from None

    def _draw(self, rng: np.random.Generator, name: str, radius: float | None = None) -> float:
        v = self.ranges[name]
        if isinstance(v, tuple):
            lo, hi = v
            if name == "step" and self.step_le_radius and radius is not None:
                hi = min(hi, radius)
                lo = min(lo, hi)
            return float(rng.uniform(lo, hi))
        return float(v)

    def _draw_scenario(self, rng: np.random.Generator | None, spec: Any, radius: float) -> Scenario:
        if spec is None:
            items = self.scenarios
            spec = items[0] if len(items) == 1 else items[int(rng.integers(len(items)))]
        if isinstance(spec, str) and spec == "random":
            # start and goal a robot radius off the walls, as VirtualObstacle-v0 draws them
            return random_scenario(rng, self.n_obstacles, wall_clearance=max(0.25, radius))
        return get_scenario(spec)

    def draw_episode(
        self, rng: np.random.Generator | None, options: Mapping[str, Any] | None = None
    ) -> tuple[RobotConfig, Scenario]:
        """The robot and scenario of a new episode, drawn from ``rng`` (``options`` as the env's ``reset``'s).

        ``rng`` may be None when :meth:`draws_nothing` says that nothing is drawn."""
        options = options or {}
        if options:
            unknown = sorted(set(options) - {*_ROBOT_KEYS, "scenario"})
            if unknown:
                raise ValueError(
                    f"reset options: unknown key(s) {unknown}; expected some of diameter, step, margin, "
                    "scenario"
                )
        if self.fixed_robot is not None and not (options and set(_ROBOT_KEYS) & set(options)):
            robot = self.fixed_robot
        else:
            d = options["diameter"] if "diameter" in options else self._draw(rng, "diameter")
            d = check_real("diameter", d, positive=True)
            s = options["step"] if "step" in options else self._draw(rng, "step", 0.5 * d)
            m = options["margin"] if "margin" in options else self._draw(rng, "margin")
            robot = RobotConfig(diameter=d, step=s, margin=m)
        scenario = self._draw_scenario(rng, options.get("scenario"), robot.radius)
        if options:  # (a drawn episode was checked when the env was made)
            self.check_budget(robot.step, scenario.distance, f"scenario {scenario.name!r}")
        return robot, scenario

    def planning(self) -> dict[str, Any]:
        """How an episode's path is planned and scored: the keyword arguments ``field``, ``fitness`` and
        ``planner`` of :func:`vo_gym.core.planner.rollout` and :func:`~vo_gym.core.planner.rollout_batch`."""
        return {"field": self.field, "fitness": self.fitness, "planner": self.planner}

    def draws_nothing(self, options: Mapping[str, Any] | None) -> bool:
        """Whether :meth:`draw_episode` with ``options`` draws nothing from the generator: a fixed episode."""
        options = options or {}
        if self.fixed_robot is None or set(_ROBOT_KEYS) & set(options):
            return False
        if "scenario" in options:
            spec = options["scenario"]
        else:
            spec = self.scenarios[0] if len(self.scenarios) == 1 else "random"
        return not (isinstance(spec, str) and spec == "random")
